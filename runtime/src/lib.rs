//! `biped-runtime`: what a generated planar biped model is used for at run time.
//!
//! The [`Robot`] trait is what generated models implement. [`dynamics`] turns it into the
//! swing-phase flow, [`impact`] into the impact map, and [`simulate()`] runs the hybrid system
//! with the integrator of [`ode`] under any [`Controller`]. The runtime knows nothing of code
//! generation or of any particular robot.

pub mod controller;
pub mod dynamics;
pub mod ground;
pub mod hzd;
pub mod impact;
pub mod linalg;
pub mod ode;
pub mod optimize;
pub mod parallel;
pub mod passive;
mod robot;
pub mod robustness;
pub mod scalar;
pub mod simulate;
pub mod variational;

pub use controller::{ControlError, Controller, UserError, ZeroTorque};
pub use dynamics::{DynamicsError, forward_dynamics};
pub use ground::{FlatGround, OnSlope, RoughGround, SlopeError, StepHeights, Terrain};
pub use impact::{DEFAULT_FRICTION, Impact, ImpactError, InvalidImpact, impact_map};
pub use robot::{DynamicsTerms, Robot, StepKinematics};
pub use scalar::Real;
pub use simulate::{Fall, Outcome, SimConfig, Simulation, StepRecord, simulate};
