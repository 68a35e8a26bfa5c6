//! A user's own robot, generated from `my_biped.toml` in `build.rs` through the codegen API
//! and driven by the runtime as a library. The README explains the steps.

/// The generated functions of `my_biped.toml`.
#[allow(clippy::let_and_return, clippy::approx_constant, clippy::type_complexity)]
pub mod generated {
    include!(concat!(env!("OUT_DIR"), "/my_biped.rs"));
}

biped_model::generated_robot!(
    /// The robot of `my_biped.toml`.
    MyBiped,
    generated,
    hzd
);
