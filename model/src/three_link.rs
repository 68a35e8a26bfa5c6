//! The paper's planar three-link biped: two straight legs with point feet, a hip mass and a torso, with two hip motors.
//!
//! Generated from `model/robots/three_link.toml` by `cargo xtask gen`.

/// The generated functions (flat straight-line code; do not edit by hand).
#[rustfmt::skip]
#[deny(warnings)]
#[allow(clippy::let_and_return, clippy::approx_constant)]
pub mod generated;

pub use generated::{Constants, Params};

/// The model file this module is generated from.
pub const MODEL_FILE: crate::ModelFile = crate::ModelFile {
    name: generated::NAME,
    path: "model/robots/three_link.toml",
    source: include_str!("../robots/three_link.toml"),
};

crate::generated_robot!(
    /// The paper's planar three-link biped: two straight legs with point feet, a hip mass and a torso, with two hip motors.
    ThreeLink,
    generated,
    hzd
);
