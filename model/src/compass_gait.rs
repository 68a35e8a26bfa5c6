//! The compass gait: two straight legs and a hip mass, with one hip motor.
//!
//! Generated from `model/robots/compass_gait.toml` by `cargo xtask gen`.

/// The generated functions (flat straight-line code; do not edit by hand).
#[rustfmt::skip]
#[deny(warnings)]
#[allow(clippy::let_and_return, clippy::approx_constant)]
pub mod generated;

pub use generated::{Constants, Params};

/// The model file this module is generated from.
pub const MODEL_FILE: crate::ModelFile = crate::ModelFile {
    name: generated::NAME,
    path: "model/robots/compass_gait.toml",
    source: include_str!("../robots/compass_gait.toml"),
};

crate::generated_robot!(
    /// The compass gait: two straight legs and a hip mass, with one hip motor.
    CompassGait,
    generated,
    hzd
);
