//! What can go wrong loading a robot, a design problem or a gait file.

use biped_codegen::SpecError;
use biped_model::VisitError;
use biped_runtime::SlopeError;
use biped_runtime::hzd::{AdmissibilityError, AnalysisError, GaitError};
use biped_runtime::passive::PassiveError;
use biped_runtime::robustness::FixedPointError;
use biped_runtime::variational::DerivativeError;
use std::path::PathBuf;

/// An error of the `biped` library; each variant says what failed and where.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{action} {path}: {source}")]
    Io {
        /// "reading" or "writing".
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// An error in a model file (or an expression of a problem file), located by line and column.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// Neither a built-in robot's name nor a path to a model file.
    #[error("`{name}` is neither a built-in model ({available}) nor a model file")]
    UnknownModel {
        /// What was asked for.
        name: String,
        /// The built-in robots.
        available: String,
    },
    /// A parameter override names no parameter of the model.
    #[error("model `{model}` has no parameter `{name}` (it has {available}){hint}")]
    UnknownParameter {
        /// The model.
        model: String,
        /// The unknown name.
        name: String,
        /// Its parameters.
        available: String,
        /// "; did you mean `...`?" when a parameter is close, else empty.
        hint: String,
    },
    /// Parameter values the model cannot take (a non-finite value, a mass not positive, ...).
    #[error("model `{model}`: {message}")]
    InvalidParameters {
        /// The model.
        model: String,
        /// What is wrong, naming the parameter or body.
        message: String,
    },
    /// A built-in robot could not be built.
    #[error(transparent)]
    Visit(#[from] VisitError),
    /// The slope is out of range.
    #[error(transparent)]
    Slope(#[from] SlopeError),
    /// A model file whose shape no symbolic robot is compiled for.
    #[error(
        "model files given by path are evaluated for {supported}; this one has {coordinates} coordinates and {actuators} actuators: generate its code with `cargo xtask gen --model`"
    )]
    UnsupportedShape {
        /// Its coordinates.
        coordinates: usize,
        /// Its actuators.
        actuators: usize,
        /// The shapes that are.
        supported: &'static str,
    },
    /// The model cannot walk under HZD control.
    #[error("model `{model}`: {reason}")]
    NotHzd {
        /// The model.
        model: String,
        /// Why not.
        reason: NotHzd,
    },
    /// A design-problem file is wrong.
    #[error(transparent)]
    Problem(#[from] crate::problem::ProblemError),
    /// A gait file is wrong.
    #[error(transparent)]
    GaitFile(#[from] crate::gait_file::GaitFileError),
    /// A gait's coefficients are wrong.
    #[error(transparent)]
    Gait(#[from] GaitError),
    /// A design gave no stable gait.
    #[error(transparent)]
    Design(#[from] crate::design::DesignFailure),
    /// A gait's analysis failed.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// A gait's exact derivatives could not be taken.
    #[error(transparent)]
    Derivative(#[from] DerivativeError),
    /// A state vector does not fit the model.
    #[error(transparent)]
    State(#[from] crate::StateError),
    /// A simulation of the passive robot was asked for without a start state.
    #[error("the passive robot needs a start state (q, and dq or zero velocities)")]
    MissingStart,
    /// A gait has no fixed point to start from or measure distances from.
    #[error(transparent)]
    FixedPoint(#[from] FixedPointError),
    /// The passive gait could not be found.
    #[error(transparent)]
    Passive(#[from] PassiveError),
    /// A push point the model cannot take.
    #[error(transparent)]
    PushPoint(#[from] crate::push_point::PushPointError),
    /// A push that cannot be tried (a phase outside [0, 1), a gait that fails unpushed).
    #[error(transparent)]
    Push(#[from] biped_runtime::robustness::PushError),
    /// A basin slice that cannot be computed (its axes, grid or ranges).
    #[error(transparent)]
    Basin(#[from] biped_runtime::robustness::BasinError),
}

/// Why a model cannot walk under HZD control.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NotHzd {
    /// It has no `[hzd]` section.
    #[error("it has no [hzd] section: it needs a phase variable and one output per actuator to walk under HZD")]
    NoHzdSection,
    /// Not exactly one unactuated degree of freedom.
    #[error(
        "it has {coordinates} coordinates and {actuators} motors: HZD needs exactly one unactuated degree of freedom, this model has {}",
        coordinates.saturating_sub(*actuators)
    )]
    Underactuation {
        /// Coordinates.
        coordinates: usize,
        /// Motors.
        actuators: usize,
    },
    /// The motors or outputs fail the numerical check.
    #[error(transparent)]
    Admissibility(#[from] AdmissibilityError),
}

impl Error {
    /// An I/O error while reading `path`.
    pub(crate) fn reading(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { action: "reading", path, source }
    }

    /// An I/O error while writing `path`.
    pub(crate) fn writing(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { action: "writing", path, source }
    }
}
