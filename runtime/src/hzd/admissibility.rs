//! Whether a robot can walk under HZD control at all: its motors act in independent directions
//! and its outputs can be steered by them (`H0 D^-1 B` invertible somewhere).

use super::VirtualConstraints;
use nalgebra::{DMatrix, SVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Configurations tried, seeded and uniform in `[-1.5, 1.5]` per coordinate.
const CONFIGURATIONS: usize = 8;

/// Singular values below this fraction of the largest count as zero.
const RANK_TOLERANCE: f64 = 1e-9;

/// Why a robot's virtual constraints cannot be enforced.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AdmissibilityError {
    /// `B` has lower rank than the number of motors.
    #[error(
        "its {motors} motors do not act in {motors} independent directions (B has rank {rank}), so more than one degree of freedom is unactuated"
    )]
    DependentMotors {
        /// Motors.
        motors: usize,
        /// The rank of `B` found.
        rank: usize,
        /// Where.
        q: Vec<f64>,
    },
    /// The decoupling matrix is singular wherever it was tried.
    #[error(
        "the decoupling matrix H0 D^-1 B of its outputs is singular at every one of the {tried} configurations tried, so no torque can steer them (an output that the motors cannot move independently?)"
    )]
    SingularDecoupling {
        /// Configurations tried.
        tried: usize,
    },
}

/// Checks, at seeded configurations, that `B` has full column rank and that the decoupling
/// matrix `H0 D^-1 B` is invertible at one of them at least (it may be singular at some
/// poses and regular on the gait).
pub fn check_admissible<R, const N: usize, const M: usize, const NE: usize>(robot: &R) -> Result<(), AdmissibilityError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let h0 = DMatrix::from_fn(M, N, |i, j| robot.output_matrix()[(i, j)]);
    let mut singular = 0;
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_ad41);
    for _ in 0..CONFIGURATIONS {
        let q = SVector::<f64, N>::from_fn(|_, _| rng.random_range(-1.5..1.5));
        let b = DMatrix::from_fn(N, M, |i, j| robot.input_matrix(&q)[(i, j)]);
        let b_rank = rank(&b);
        if b_rank < M {
            return Err(AdmissibilityError::DependentMotors { motors: M, rank: b_rank, q: q.iter().copied().collect() });
        }
        let d = DMatrix::from_fn(N, N, |i, j| robot.mass_matrix(&q)[(i, j)]);
        // A mass matrix that cannot be inverted here says nothing about the outputs.
        let Some(d_inv) = d.try_inverse() else { continue };
        if rank(&(&h0 * d_inv * b)) < M {
            singular += 1;
        }
    }
    if singular == CONFIGURATIONS {
        return Err(AdmissibilityError::SingularDecoupling { tried: CONFIGURATIONS });
    }
    Ok(())
}

/// The numerical rank (NaN entries give rank 0).
fn rank(a: &DMatrix<f64>) -> usize {
    let sv = a.clone().svd(false, false).singular_values;
    let largest = sv.max();
    if !largest.is_finite() {
        return 0;
    }
    sv.iter().filter(|s| **s > RANK_TOLERANCE * largest.max(1e-300)).count()
}
