//! `biped` as a library: everything the `biped` command can do, for programs of their own
//! (the Python package, the web app, a user's crate).
//!
//! It joins the three lower crates: [`biped_codegen`] reads and derives model files,
//! [`biped_model`] holds the built-in robots' generated code, [`biped_runtime`] simulates,
//! controls and designs gaits. On top it adds what they leave to files: a [`Model`] (a
//! built-in robot or a model file, run on generated code or on its symbolic derivation), design
//! [`Problem`] files, [`GaitFile`]s, and the stick figure of a robot ([`Skeleton`]).
//!
//! ```
//! use biped::prelude::*;
//!
//! let model = Model::resolve("three_link")?;
//! let problem = Problem::built_in(model.spec())?;
//! assert_eq!(problem.problem.speed, 0.8);
//! # Ok::<(), biped::Error>(())
//! ```

pub mod analysis;
pub mod design;
mod error;
pub mod export;
pub mod gait_file;
mod inertia;
mod model;
pub mod passive;
pub mod problem;
pub mod push_point;
pub mod robustness;
pub mod simulation;
mod skeleton;
pub mod urdf;
pub mod walker;

pub use error::{Error, NotHzd};
pub use gait_file::GaitFile;
pub use model::{Model, StateError, SymbolicRobot};
pub use problem::{InitialGuess, Problem, ProblemError};
pub use skeleton::{LimbPose, Skeleton, Torso};

pub use biped_codegen as codegen;
pub use biped_model as model_code;
pub use biped_runtime as runtime;

/// One `use` line for the common path: robots, gaits, design, analysis, simulation.
pub mod prelude {
    pub use crate::{Error, GaitFile, Model, Problem, SymbolicRobot};
    pub use biped_model::compass_gait::CompassGait;
    pub use biped_model::rabbit::Rabbit;
    pub use biped_model::three_link::ThreeLink;
    pub use biped_model::{PassiveVisitor, RobotVisitor};
    pub use biped_runtime::hzd::design::{DesignStart, DesignedGait, GaitProblem, design_gait};
    pub use biped_runtime::hzd::poincare::{FullOrderPoincare, PoincareConfig, full_order_poincare};
    pub use biped_runtime::hzd::{
        DEFAULT_NODES, Gains, Gait, GaitAnalysis, HzdController, VirtualConstraints, ZeroDynamics, analyze_gait, analyze_zero_dynamics,
        impact_invariant_gait,
    };
    pub use biped_runtime::optimize::SqpConfig;
    pub use biped_runtime::simulate::{Change, Perturbation, distance_to_fixed_point, observed_contraction, perturb, simulate_on};
    pub use biped_runtime::{
        ControlError, Controller, DEFAULT_FRICTION, FlatGround, OnSlope, Outcome, Robot, RoughGround, SimConfig, Simulation, StepHeights,
        Terrain, ZeroTorque, impact_map, simulate,
    };
}
