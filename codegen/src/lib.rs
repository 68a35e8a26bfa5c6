//! `biped-codegen`: from a model file to flat Rust for a planar biped's equations of motion.
//!
//! The pipeline is [`spec`] (parse and validate the TOML model) → [`mechanics`] (Lagrange
//! formalism in the [`symbolic`] engine) → [`tape`] (hoisting, factoring and common
//! subexpressions) → [`emit`] (Rust through `quote!` and `prettyplease`).

pub mod emit;
pub mod mechanics;
pub mod spec;
pub mod symbolic;
pub mod tape;

pub use emit::{FunctionReport, Generated};
pub use spec::{RobotSpec, SpecError, did_you_mean};

/// Parses, derives and emits a model file in one call (what `build.rs` scripts use).
/// `file` names the model in error messages and in the generated header, which says that the
/// build script regenerates the code.
pub fn generate_from_source(text: &str, file: &str) -> Result<Generated, SpecError> {
    generate_with_header(text, file, "the build script regenerates this code from it")
}

/// How the built-in robots' checked-in code is made again, as its header says.
pub const XTASK_REGENERATE: &str = "then run `cargo xtask gen`";

/// [`generate_from_source`], with `regenerate` telling the reader of the header how the code
/// is made again (`cargo xtask gen` writes "run `cargo xtask gen`").
pub fn generate_with_header(text: &str, file: &str, regenerate: &str) -> Result<Generated, SpecError> {
    let spec = RobotSpec::parse(text, file)?;
    let mut mech = mechanics::derive(&spec)?;
    Ok(emit::generate(&spec, &mut mech, file, regenerate))
}
