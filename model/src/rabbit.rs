//! RABBIT, the five-link biped with knees: torso, femurs, tibias and point feet, with motors at hips and knees.
//!
//! Generated from `model/robots/rabbit.toml` by `cargo xtask gen`.

/// The generated functions (flat straight-line code; do not edit by hand).
#[rustfmt::skip]
#[deny(warnings)]
#[allow(clippy::let_and_return, clippy::approx_constant)]
pub mod generated;

pub use generated::{Constants, Params};

/// The model file this module is generated from.
pub const MODEL_FILE: crate::ModelFile = crate::ModelFile {
    name: generated::NAME,
    path: "model/robots/rabbit.toml",
    source: include_str!("../robots/rabbit.toml"),
};

crate::generated_robot!(
    /// RABBIT, the five-link biped with knees: torso, femurs, tibias and point feet, with motors at hips and knees.
    Rabbit,
    generated,
    hzd
);
