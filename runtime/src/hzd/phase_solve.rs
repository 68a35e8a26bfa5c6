//! The control law solved for the phase's acceleration alone: with a constant `B` and one
//! degree of underactuation (`N = M + 1`), `u` and `ddq` follow from one scalar equation
//! instead of the mass matrix's factors and the decoupling matrix's inverse.
//!
//! In the coordinates `z = [H0; c] ddq` (the outputs' and the phase's accelerations) the law's
//! `J ddq = a` (`J = H0 - beta c`, `beta = b'(s) / span`, `a = -(w + KD L_f h + KP h)`) reads
//! `z_top = a + beta z_N`. The unactuated row of the flow, `b_perp D ddq = b_perp (-C dq - G)`
//! (`b_perp B = 0`), then leaves `z_N` alone:
//!
//! `z_N = (b_perp (-C dq - G) - g_top a) / delta`, `g = b_perp D [H0; c]^-1`,
//! `delta = g_top beta + g_N = b_perp D q'(theta)`,
//!
//! and `u = B^+ (D ddq + C dq + G)`. `delta` is the zero dynamics' inertia: the decoupling
//! matrix is singular exactly where it vanishes (with `D` positive definite and `B` of full
//! rank), so this is the same law, solved with one division. Where `delta` is small against
//! its terms, or a steep gait makes `z_top` cancel, the caller takes the full law, which judges
//! the decoupling matrix itself.

use crate::linalg::product;
use nalgebra::{DMatrix, SMatrix, SVector};

/// The constants of the phase solve for one robot and output choice.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PhaseSolve<const N: usize, const M: usize> {
    /// `[H0; c]^-1`: from the outputs' and the phase's accelerations to `ddq`.
    stacked_inverse: SMatrix<f64, N, N>,
    /// `b_perp`, with `b_perp B = 0`: the flow's unactuated combination of rows.
    unactuated: SVector<f64, N>,
    /// `B^+ = (B^T B)^-1 B^T`: the torques from `B u`.
    left_inverse: SMatrix<f64, M, N>,
}

/// The largest amplification of rounding, `2^(1/2) (1 + |beta|^2) |g| / |delta|`, that the
/// phase solve takes on; past it the full law, whose condition test decides whether the state
/// is singular. `|g| |[beta; 1]| / |delta|` is one over the cosine between the two, the
/// amplification in `z_N`; `z_top = a + beta z_N` multiplies it by up to `1 + |beta|` (a steep
/// gait's target accelerations cancel there), which the bound covers within a factor of
/// `2^(1/2)`. Typical gaits: 10 to 100.
pub(crate) const AMPLIFICATION_CEILING: f64 = 1e6;

/// Full column rank, with singular values within `1e10` of each other (the same bound the full
/// law puts on its decoupling matrix).
fn well_conditioned(matrix: DMatrix<f64>) -> bool {
    let singular_values = matrix.singular_values();
    singular_values.min() > 1e-10 * singular_values.max()
}

impl<const N: usize, const M: usize> PhaseSolve<N, M> {
    /// The constants for the outputs and phase `stacked = [H0; c]` and a constant `B`; `None`
    /// unless `N = M + 1`, `[H0; c]` is invertible and `B` has full rank.
    pub(crate) fn new(stacked: &SMatrix<f64, N, N>, input_matrix: &SMatrix<f64, N, M>) -> Option<Self> {
        if N != M + 1 {
            return None;
        }
        let columns = DMatrix::from_fn(N, M, |i, j| input_matrix[(i, j)]);
        if !well_conditioned(DMatrix::from_fn(N, N, |i, j| stacked[(i, j)])) || !well_conditioned(columns.clone()) {
            return None;
        }
        let stacked_inverse = stacked.try_inverse()?;
        let left_inverse = (input_matrix.transpose() * input_matrix).try_inverse()? * input_matrix.transpose();
        // The cofactors of B's rows: b_perp B = det [B, B] = 0, and b_perp is nonzero at full
        // rank (exact zeros and ones for B = [I; 0]).
        let unactuated = SVector::<f64, N>::from_fn(|i, _| {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            sign * columns.clone().remove_row(i).determinant()
        });
        Some(Self { stacked_inverse, unactuated, left_inverse })
    }

    /// `(u, ddq)` from the mass matrix `D`, the flow's `-C dq - G` (`bias`), the outputs'
    /// target accelerations `a` and `beta = b'(s) / span`; `None` where rounding could be
    /// amplified past [`AMPLIFICATION_CEILING`] or a result is not finite (the caller then
    /// takes the full law).
    #[inline(always)]
    pub(crate) fn solve(
        &self,
        mass_matrix: &SMatrix<f64, N, N>,
        bias: &SVector<f64, N>,
        target: &SVector<f64, M>,
        beta: &SVector<f64, M>,
    ) -> Option<(SVector<f64, M>, SVector<f64, N>)> {
        let Self { stacked_inverse, unactuated, left_inverse } = self;
        // D is symmetric: b_perp D is D b_perp.
        let row = product(mass_matrix, unactuated);
        let g = SVector::<f64, N>::from_fn(|j, _| (0..N).fold(0.0, |sum, i| sum + row[i] * stacked_inverse[(i, j)]));
        let delta = (0..M).fold(g[M], |sum, i| sum + g[i] * beta[i]);
        let steepness = 1.0 + beta.norm_squared();
        // A NaN anywhere fails the comparison, and the full law reports it.
        let bounded = delta * delta * AMPLIFICATION_CEILING * AMPLIFICATION_CEILING > 2.0 * steepness * steepness * g.norm_squared();
        if !bounded {
            return None;
        }
        let unactuated_force = (0..N).fold(0.0, |sum, i| sum + unactuated[i] * bias[i]);
        let phase_acceleration = (0..M).fold(unactuated_force, |sum, i| sum - g[i] * target[i]) / delta;
        let z = SVector::<f64, N>::from_fn(|i, _| if i < M { target[i] + beta[i] * phase_acceleration } else { phase_acceleration });
        let ddq = product(stacked_inverse, &z);
        let u = product(left_inverse, &(product(mass_matrix, &ddq) - bias));
        u.iter().chain(ddq.iter()).all(|x| x.is_finite()).then_some((u, ddq))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hzd::surface::stacked;
    use nalgebra::DVector;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// One law to solve: a positive definite `D`, outputs `H0`, a phase row `c`, a constant
    /// full-rank `B` (not of the form `[I; 0]`), `-C dq - G`, the outputs' target
    /// accelerations and `beta`.
    struct Case<const N: usize, const M: usize> {
        mass_matrix: SMatrix<f64, N, N>,
        output_matrix: SMatrix<f64, M, N>,
        phase_row: SMatrix<f64, 1, N>,
        input_matrix: SMatrix<f64, N, M>,
        bias: SVector<f64, N>,
        target: SVector<f64, M>,
        beta: SVector<f64, M>,
    }

    fn random_case<const N: usize, const M: usize>(rng: &mut ChaCha8Rng) -> Case<N, M> {
        let mut entry = || rng.random_range(-1.0..1.0);
        let a = SMatrix::<f64, N, N>::from_fn(|_, _| entry());
        Case {
            mass_matrix: a * a.transpose() + SMatrix::identity() * 0.5,
            output_matrix: SMatrix::from_fn(|_, _| entry()),
            phase_row: SMatrix::from_fn(|_, _| entry()),
            input_matrix: SMatrix::from_fn(|_, _| entry()),
            bias: SVector::from_fn(|_, _| entry() * 10.0),
            target: SVector::from_fn(|_, _| entry() * 10.0),
            beta: SVector::from_fn(|_, _| entry() * 3.0),
        }
    }

    impl<const N: usize, const M: usize> Case<N, M> {
        fn phase_solve(&self) -> PhaseSolve<N, M> {
            PhaseSolve::new(&self.stacked(), &self.input_matrix).expect("a solvable shape")
        }

        fn stacked(&self) -> SMatrix<f64, N, N> {
            stacked(&self.output_matrix, &self.phase_row)
        }

        fn solve(&self) -> Option<(SVector<f64, M>, SVector<f64, N>)> {
            self.phase_solve().solve(&self.mass_matrix, &self.bias, &self.target, &self.beta)
        }

        /// The law as the saddle-point system it is, `[D, -B; J, 0] [ddq; u] = [bias; target]`.
        fn saddle_point_system(&self) -> DMatrix<f64> {
            let jacobian = self.output_matrix - self.beta * self.phase_row;
            DMatrix::from_fn(N + M, N + M, |i, j| match (i < N, j < N) {
                (true, true) => self.mass_matrix[(i, j)],
                (true, false) => -self.input_matrix[(i, j - N)],
                (false, true) => jacobian[(i - N, j)],
                (false, false) => 0.0,
            })
        }

        /// The saddle-point system solved by LU on all `N + M` unknowns at once.
        fn saddle_point(&self) -> (SVector<f64, M>, SVector<f64, N>) {
            let rhs = DVector::from_fn(N + M, |i, _| if i < N { self.bias[i] } else { self.target[i - N] });
            let x = self.saddle_point_system().lu().solve(&rhs).expect("a regular system");
            (SVector::from_fn(|i, _| x[N + i]), SVector::from_fn(|i, _| x[i]))
        }

        /// The saddle-point system's 2-norm condition number: a stable solve's relative error
        /// is a modest multiple of it times the rounding unit.
        fn condition(&self) -> f64 {
            let singular_values = self.saddle_point_system().singular_values();
            singular_values.max() / singular_values.min()
        }

        /// `delta = b_perp D q'(theta)` and the amplification bound of the phase solve.
        fn delta(&self) -> (f64, f64) {
            let stacked = self.stacked();
            let tangent =
                stacked.try_inverse().expect("invertible") * SVector::<f64, N>::from_fn(|i, _| if i < M { self.beta[i] } else { 1.0 });
            let row = self.phase_solve().unactuated.transpose() * self.mass_matrix;
            let g = row * stacked.try_inverse().expect("invertible");
            let delta = (row * tangent)[0];
            (delta, 2f64.sqrt() * (1.0 + self.beta.norm_squared()) * g.norm() / delta.abs())
        }
    }

    fn relative<const R: usize>(a: &SVector<f64, R>, b: &SVector<f64, R>) -> f64 {
        (a - b).norm() / b.norm()
    }

    fn check_against_the_saddle_point<const N: usize, const M: usize>(seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut worst = 0.0_f64;
        for _ in 0..200 {
            let case = random_case::<N, M>(&mut rng);
            let (_, amplification) = case.delta();
            let Some((u, ddq)) = case.solve() else {
                assert!(amplification >= AMPLIFICATION_CEILING * (1.0 - 1e-9), "refused at amplification {amplification:e}");
                continue;
            };
            let (u_ref, ddq_ref) = case.saddle_point();
            let condition = case.condition();
            let error = relative(&u, &u_ref).max(relative(&ddq, &ddq_ref));
            assert!(
                error < 100.0 * f64::EPSILON * condition,
                "N = {N}: error {error:e} against the saddle-point solve, condition {condition:e}"
            );
            worst = worst.max(error);
        }
        assert!(worst > 0.0, "the two solves are different arithmetic");
    }

    #[test]
    fn the_phase_solve_equals_the_saddle_point_system_it_replaces() {
        check_against_the_saddle_point::<2, 1>(1);
        check_against_the_saddle_point::<3, 2>(2);
        check_against_the_saddle_point::<5, 4>(3);
        check_against_the_saddle_point::<7, 6>(4);
    }

    #[test]
    fn a_vanishing_zero_dynamics_inertia_is_left_to_the_full_law() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut case = random_case::<5, 4>(&mut rng);
        // delta is affine in beta: move beta_0 to where delta vanishes, then off by steps.
        let (delta, _) = case.delta();
        case.beta[0] += 1.0;
        let (shifted, _) = case.delta();
        let root = case.beta[0] - 1.0 - delta / (shifted - delta);
        case.beta[0] = root;
        let (_, amplification) = case.delta();
        assert!(amplification > 1e12);
        assert_eq!(case.solve(), None);
        let mut solved = 0;
        for offset in [1e-9, 1e-7, 1e-5, 1e-3, 1e-1] {
            case.beta[0] = root + offset;
            let (_, amplification) = case.delta();
            assert_eq!(case.solve().is_some(), amplification < AMPLIFICATION_CEILING, "amplification {amplification:e}");
            if let Some((u, ddq)) = case.solve() {
                let (u_ref, ddq_ref) = case.saddle_point();
                let error = relative(&u, &u_ref).max(relative(&ddq, &ddq_ref));
                assert!(error < 100.0 * f64::EPSILON * case.condition(), "error {error:e} at amplification {amplification:e}");
                solved += 1;
            }
        }
        assert!((1..5).contains(&solved), "both sides of the ceiling: {solved} of 5 solved");
    }

    #[test]
    fn unsolvable_shapes_and_ranks_are_refused_and_b_of_relative_angles_is_exact() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let case = random_case::<5, 4>(&mut rng);
        let mut rank_three = case.input_matrix;
        rank_three.set_column(3, &(case.input_matrix.column(0) * 2.0));
        assert!(PhaseSolve::new(&case.stacked(), &rank_three).is_none());
        let mut parallel = case.phase_row;
        parallel.set_row(0, &case.output_matrix.row(1));
        assert!(PhaseSolve::new(&stacked(&case.output_matrix, &parallel), &case.input_matrix).is_none());
        let two_unactuated = random_case::<5, 3>(&mut rng);
        assert!(PhaseSolve::new(&two_unactuated.stacked(), &two_unactuated.input_matrix).is_none());
        // B = [I; 0]: b_perp is the last unit row and B^+ = [I, 0], exactly.
        let relative_angles = SMatrix::<f64, 5, 4>::from_fn(|i, j| if i == j { 1.0 } else { 0.0 });
        let solve = PhaseSolve::new(&case.stacked(), &relative_angles).expect("solvable");
        assert_eq!(solve.unactuated, SVector::<f64, 5>::from_fn(|i, _| if i == 4 { 1.0 } else { 0.0 }));
        assert_eq!(solve.left_inverse, relative_angles.transpose());
    }
}
