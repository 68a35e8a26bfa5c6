//! A robot as a program meets it: a built-in one (generated code) or a model file (its
//! derivation evaluated directly, no compile step), with parameters and a slope.

mod symbolic;

pub use symbolic::SymbolicRobot;

use crate::error::{Error, NotHzd};
use biped_codegen::RobotSpec;
use biped_codegen::mechanics::{Mechanics, derive};
use biped_model::{FleetVisitor, MODEL_FILES, ModelFile, PassiveVisitor, Passively, RobotVisitor};
use biped_runtime::hzd::{VirtualConstraints, check_admissible, unactuated_coordinate};
use biped_runtime::{OnSlope, Robot, SlopeError};
use nalgebra::SVector;
use std::path::Path;
use std::sync::{Arc, OnceLock};

/// A validated model: built in, or read from a model file. Its derivation is done once, when
/// first needed, and shared by every robot built from it.
#[derive(Debug)]
pub struct Model {
    built_in: Option<ModelFile>,
    spec: RobotSpec,
    mechanics: OnceLock<Result<Arc<Mechanics>, biped_codegen::SpecError>>,
}

impl Model {
    /// The built-in robot `name`, or else the model file at path `name`.
    pub fn resolve(name: &str) -> Result<Self, Error> {
        if let Some(model) = Self::built_in(name) {
            return model;
        }
        if !Path::new(name).exists() {
            return Err(Error::UnknownModel { name: name.to_owned(), available: built_in_names() });
        }
        Self::from_file(name)
    }

    /// The built-in robot `name`, if there is one.
    pub fn built_in(name: &str) -> Option<Result<Self, Error>> {
        let file = MODEL_FILES.iter().find(|m| m.name == name)?;
        Some(RobotSpec::parse(file.source, file.path).map(|spec| Self::new(Some(*file), spec)).map_err(Error::from))
    }

    /// A model file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(Error::reading(path))?;
        Self::from_source(&text, &path.display().to_string())
    }

    /// A model file's text; `file` names it in error messages.
    pub fn from_source(text: &str, file: &str) -> Result<Self, Error> {
        Ok(Self::new(None, RobotSpec::parse(text, file)?))
    }

    fn new(built_in: Option<ModelFile>, spec: RobotSpec) -> Self {
        Self { built_in, spec, mechanics: OnceLock::new() }
    }

    /// The validated model file.
    pub fn spec(&self) -> &RobotSpec {
        &self.spec
    }

    /// The robot's name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// Whether it runs on generated code.
    pub fn is_built_in(&self) -> bool {
        self.built_in.is_some()
    }

    /// The symbolic derivation (derived on first use).
    pub fn mechanics(&self) -> Result<Arc<Mechanics>, Error> {
        Ok(self.mechanics.get_or_init(|| derive(&self.spec).map(Arc::new)).clone()?)
    }

    /// Parameter values: the model's defaults with `overrides` (name, value) applied, checked
    /// (finite, masses positive, inertias not negative).
    pub fn parameters(&self, overrides: &[(String, f64)]) -> Result<Vec<f64>, Error> {
        let mut values = self.spec.default_parameters();
        for (name, value) in overrides {
            let Some(i) = self.spec.parameters.iter().position(|p| p.name == *name) else {
                let available: Vec<_> = self.spec.parameters.iter().map(|p| p.name.as_str()).collect();
                let hint = biped_codegen::did_you_mean(name, available.iter().copied());
                return Err(Error::UnknownParameter {
                    model: self.spec.name.clone(),
                    name: name.clone(),
                    available: available.join(", "),
                    hint,
                });
            };
            values[i] = *value;
        }
        self.spec.check_parameters(&values).map_err(|message| Error::InvalidParameters { model: self.spec.name.clone(), message })?;
        Ok(values)
    }

    /// The parameters that set gravity (those its expression in the model file names): a
    /// model error varies the robot, not the planet.
    pub fn gravity_parameters(&self) -> Vec<usize> {
        fn collect(e: &biped_codegen::spec::Expr, found: &mut Vec<usize>) {
            use biped_codegen::spec::Expr;
            match e {
                Expr::Parameter(i) => found.push(*i),
                Expr::Number(_) | Expr::Coordinate(_) => {}
                Expr::Neg(a) | Expr::Call(_, a) => collect(a, found),
                Expr::Binary(_, a, b) => {
                    collect(a, found);
                    collect(b, found);
                }
            }
        }
        let mut found = Vec::new();
        collect(&self.spec.gravity, &mut found);
        found.sort_unstable();
        found.dedup();
        found
    }

    /// Runs `visitor` with this robot on ground of slope `slope` (rad, positive downhill):
    /// generated code for a built-in one, the symbolic expressions for a model file.
    pub fn visit<V: RobotVisitor>(&self, parameters: &[f64], slope: f64, visitor: V) -> Result<V::Output, Error> {
        let visitor = Sloped { slope, inner: visitor };
        let output = match &self.built_in {
            Some(file) => biped_model::visit(file.name, parameters, visitor)?,
            None => symbolic::visit(self.mechanics()?, parameters, &self.spec, visitor)?,
        };
        Ok(output?)
    }

    /// Runs `visitor` with this robot built once for each of `parameter_sets`, all on ground
    /// of slope `slope`: a plant whose parameters differ from its controller's model.
    pub fn visit_fleet<V: FleetVisitor>(&self, parameter_sets: &[Vec<f64>], slope: f64, visitor: V) -> Result<V::Output, Error> {
        let visitor = SlopedFleet { slope, inner: visitor };
        let output = match &self.built_in {
            Some(file) => biped_model::visit_fleet(file.name, parameter_sets, visitor)?,
            None => symbolic::visit_fleet(self.mechanics()?, parameter_sets, &self.spec, visitor)?,
        };
        Ok(output?)
    }

    /// Runs `visitor` with this robot's symbolic model (generated code has no parameter
    /// derivatives) on ground of slope `slope`: first at `parameters`, then carrying the
    /// derivative in each parameter in turn (jet direction 0), in model-file order.
    pub fn visit_differentiated<V: FleetVisitor>(&self, parameters: &[f64], slope: f64, visitor: V) -> Result<V::Output, Error> {
        let visitor = SlopedFleet { slope, inner: visitor };
        Ok(symbolic::visit_differentiated(self.mechanics()?, parameters, &self.spec, visitor)??)
    }

    /// Runs a passive `visitor` with this robot on level ground (it applies slopes itself);
    /// model files without motors qualify.
    pub fn visit_passive<V: PassiveVisitor>(&self, parameters: &[f64], visitor: V) -> Result<V::Output, Error> {
        match &self.built_in {
            Some(file) => Ok(biped_model::visit(file.name, parameters, Passively(visitor))?),
            None => symbolic::visit_passive(self.mechanics()?, parameters, &self.spec, visitor),
        }
    }

    /// Refuses, saying why, a model that cannot walk under HZD: no `[hzd]` section, more than
    /// one unactuated degree of freedom, motors that do not act independently, or outputs
    /// whose decoupling matrix is singular wherever tried ([`check_admissible`]).
    pub fn require_hzd(&self) -> Result<(), Error> {
        let refuse = |reason| Error::NotHzd { model: self.spec.name.clone(), reason };
        if self.spec.hzd.is_none() {
            return Err(refuse(NotHzd::NoHzdSection));
        }
        let (coordinates, actuators) = (self.spec.coordinates.len(), self.spec.actuators.len());
        if coordinates != actuators + 1 {
            return Err(refuse(NotHzd::Underactuation { coordinates, actuators }));
        }
        self.visit(&self.spec.default_parameters(), 0.0, Admissible)?.map_err(|e| refuse(e.into()))
    }

    /// The one coordinate no motor acts on, if there is exactly one.
    pub fn unactuated_coordinate(&self) -> Result<Option<usize>, Error> {
        self.visit_passive(&self.spec.default_parameters(), Unactuated)
    }

    /// Checks that a state vector (`what` names it) has one finite value per coordinate.
    pub fn check_state(&self, what: &str, values: &[f64]) -> Result<(), StateError> {
        let n = self.spec.coordinates.len();
        if values.len() != n {
            // Velocities are named after their coordinates: dq1, dq2, ...
            let prefix = if what.trim_start_matches('-').starts_with("dq") { "d" } else { "" };
            let names: Vec<String> = self.spec.coordinates.iter().map(|c| format!("{prefix}{c}")).collect();
            return Err(StateError::Length { what: what.to_owned(), expected: n, coordinates: names.join(", "), got: values.len() });
        }
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(StateError::NonFinite { what: what.to_owned(), index, value: values[index] });
        }
        Ok(())
    }

    /// The entry of `[q; dq]` that `name` names: a coordinate for `q`, `d` + a coordinate for
    /// `dq`.
    pub fn state_entry(&self, name: &str) -> Result<usize, StateError> {
        let coordinates = &self.spec.coordinates;
        if let Some(i) = coordinates.iter().position(|c| c == name) {
            return Ok(i);
        }
        match name.strip_prefix('d').and_then(|n| coordinates.iter().position(|c| c == n)) {
            Some(i) => Ok(coordinates.len() + i),
            None => {
                let names: Vec<String> = coordinates.iter().cloned().chain(coordinates.iter().map(|c| format!("d{c}"))).collect();
                let hint = biped_codegen::did_you_mean(name, names.iter().map(String::as_str));
                Err(StateError::UnknownEntry { name: name.to_owned(), coordinates: coordinates.join(", "), hint })
            }
        }
    }
}

/// A state vector that does not fit the model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateError {
    /// The wrong number of values.
    #[error("{what} needs {expected} values ({coordinates}), got {got}")]
    Length {
        /// What the vector is.
        what: String,
        /// The model's coordinates.
        expected: usize,
        /// Their names.
        coordinates: String,
        /// Values given.
        got: usize,
    },
    /// A NaN or infinity.
    #[error("{what} holds a non-finite value ({value}) at position {index}")]
    NonFinite {
        /// What the vector is.
        what: String,
        /// Its position.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A name that is neither a coordinate nor `d` + a coordinate.
    #[error("`{name}` is neither a coordinate ({coordinates}) nor d<coordinate>{hint}")]
    UnknownEntry {
        /// The name given.
        name: String,
        /// The model's coordinates.
        coordinates: String,
        /// A suggestion (`; did you mean ...?`), or empty.
        hint: String,
    },
}

/// The names of the built-in robots, for messages.
pub(crate) fn built_in_names() -> String {
    MODEL_FILES.iter().map(|m| m.name).collect::<Vec<_>>().join(", ")
}

/// A visitor that sees the robot on a slope.
struct Sloped<V> {
    slope: f64,
    inner: V,
}

impl<V: RobotVisitor> RobotVisitor for Sloped<V> {
    type Output = Result<V::Output, SlopeError>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        Ok(self.inner.visit(&OnSlope::new(robot, self.slope)?))
    }
}

/// A fleet visitor that sees every robot on a slope.
struct SlopedFleet<V> {
    slope: f64,
    inner: V,
}

impl<V: FleetVisitor> FleetVisitor for SlopedFleet<V> {
    type Output = Result<V::Output, SlopeError>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robots: &[R]) -> Self::Output {
        let sloped = robots.iter().map(|r| OnSlope::new(r, self.slope)).collect::<Result<Vec<_>, _>>()?;
        Ok(self.inner.visit(&sloped))
    }
}

struct Admissible;

impl RobotVisitor for Admissible {
    type Output = Result<(), biped_runtime::hzd::AdmissibilityError>;
    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        check_admissible(robot)
    }
}

struct Unactuated;

impl PassiveVisitor for Unactuated {
    type Output = Option<usize>;
    fn visit<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Option<usize> {
        unactuated_coordinate(robot, &SVector::zeros())
    }
}
