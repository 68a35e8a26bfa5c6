//! Shared helpers of the integration tests and benchmarks: seeded inputs, finite
//! differences, and access to every built-in robot. The README's library example runs as
//! this crate's doc test.
#![doc = include_str!("../../README.md")]

pub mod browser;

use biped_codegen::RobotSpec;
use biped_codegen::mechanics::{self, Mechanics};
use biped_model::{MODEL_FILES, ModelFile, RobotVisitor};
use nalgebra::{SMatrix, SVector};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

/// The workspace root.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ is inside the workspace").to_path_buf()
}

/// A reproducible generator, seeded from a label so each test has its own stream.
pub fn seeded(label: &str) -> StdRng {
    let seed = label.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3));
    StdRng::seed_from_u64(seed)
}

/// A random vector with entries uniform in `[-scale, scale]`.
pub fn random_vector<const N: usize>(rng: &mut StdRng, scale: f64) -> SVector<f64, N> {
    SVector::from_fn(|_, _| rng.random_range(-scale..=scale))
}

/// A built-in model with its validated spec and symbolic derivation.
pub struct Derived {
    /// The model file.
    pub file: ModelFile,
    /// Its validated spec.
    pub spec: RobotSpec,
    /// Its symbolic derivation.
    pub mechanics: Mechanics,
}

/// Every built-in model, derived symbolically.
pub fn derived_models() -> Vec<Derived> {
    MODEL_FILES
        .iter()
        .map(|&file| {
            let spec = RobotSpec::parse(file.source, file.path).expect("built-in model files are valid");
            let mechanics = mechanics::derive(&spec).expect("built-in models derive");
            Derived { file, spec, mechanics }
        })
        .collect()
}

/// Runs `visitor` with every built-in robot at its default parameters.
pub fn for_each_robot<V: RobotVisitor<Output = ()> + Clone>(visitor: V) {
    for file in MODEL_FILES {
        let spec = RobotSpec::parse(file.source, file.path).expect("built-in model files are valid");
        biped_model::visit(file.name, &spec.default_parameters(), visitor.clone()).expect("built-in robot");
    }
}

/// Central difference of a matrix-valued function along `direction`.
pub fn directional_derivative<const N: usize, const R: usize, const C: usize>(
    f: impl Fn(&SVector<f64, N>) -> SMatrix<f64, R, C>,
    x: &SVector<f64, N>,
    direction: &SVector<f64, N>,
    h: f64,
) -> SMatrix<f64, R, C> {
    (f(&(x + direction * h)) - f(&(x - direction * h))) / (2.0 * h)
}

/// `max |a - b| / (1 + max |b|)`, a relative error that tolerates entries near zero.
pub fn relative_error<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
    (a - b).abs().max() / (1.0 + b.abs().max())
}

/// A walking gait of the three-link robot built from the paper's initial guess (section
/// VIII.B.4, coefficients 2-4 of each output): `theta- = q1- = -0.3925` so that the swing
/// foot is on the ground at `q2- = 0.785` (errata 7), and the torso row leaned 0.5 rad
/// forward, without which the zero dynamics have no periodic orbit. Coefficients 0 and 1
/// follow from impact invariance.
pub fn walking_gait() -> biped_runtime::hzd::Gait<2> {
    use nalgebra::Vector2;
    let draft = biped_runtime::hzd::Gait {
        alpha: vec![Vector2::zeros(), Vector2::zeros(), Vector2::new(0.436, 2.64), Vector2::new(0.70, 2.90), Vector2::new(0.785, 2.99)],
        theta_plus: 0.0,
        theta_minus: -0.785 / 2.0,
    };
    biped_runtime::hzd::impact_invariant_gait(&biped_model::three_link::ThreeLink::default(), &draft).expect("the gait completes")
}

/// RABBIT's gait as `model/problems/rabbit.toml` designs it.
pub fn rabbit_gait() -> biped_runtime::hzd::Gait<4> {
    let p = biped::Problem::for_built_in("rabbit").expect("the problem file");
    let initial = p.initial.start().expect("the guess");
    biped_runtime::hzd::design::design_gait(&biped_model::rabbit::Rabbit::default(), &p.problem, &initial, &Default::default())
        .expect("designs")
        .gait
}

/// The paper's initial guess (section VIII.B.4), as `model/problems/three_link.toml` gives
/// it: coefficients 2-4 of the q2 and q3 rows, `q1- = -20 deg` and the phase rate
/// `dq1- = -210 deg/s`.
pub fn paper_guess() -> biped_runtime::hzd::design::DesignStart<2> {
    let p = biped::Problem::for_built_in("three_link").expect("the three-link problem file");
    p.initial.start().expect("two outputs")
}

/// The three-link design problem of `model/problems/three_link.toml` at `speed`.
pub fn three_link_problem(speed: f64) -> biped_runtime::hzd::design::GaitProblem {
    let p = biped::Problem::for_built_in("three_link").expect("the three-link problem file");
    biped_runtime::hzd::design::GaitProblem { speed, ..p.problem }
}

/// The paper's guess and `count - 1` seeded perturbations of it: every free Bezier
/// coefficient, `theta-` and the phase rate scaled by `1 + u`, `u` uniform in `[-scale, scale]`.
pub fn perturbed_paper_guesses(count: usize, scale: f64) -> Vec<biped_runtime::hzd::design::DesignStart<2>> {
    let mut rng = seeded("design robustness");
    (0..count)
        .map(|k| {
            let mut start = paper_guess();
            if k > 0 {
                for column in &mut start.columns {
                    for v in column.iter_mut() {
                        *v *= 1.0 + rng.random_range(-scale..=scale);
                    }
                }
                start.theta_minus *= 1.0 + rng.random_range(-scale..=scale);
                start.dtheta_minus *= 1.0 + rng.random_range(-scale..=scale);
            }
            start
        })
        .collect()
}
