//! `biped-runtime`: what a generated planar biped model is used for at run time.
//!
//! The [`Robot`] trait is what generated models implement; [`dynamics`] turns it into the
//! swing-phase flow. The runtime knows nothing of code generation or of any particular robot.

pub mod dynamics;
pub mod linalg;
mod robot;

pub use dynamics::{DynamicsError, forward_dynamics};
pub use robot::{DynamicsTerms, Robot};
