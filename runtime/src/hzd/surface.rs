//! The zero-dynamics surface of a gait: `q(theta)` and its derivatives, and the coefficients
//! that make the surface invariant under the impact.

use super::{Gait, GaitError, VirtualConstraints};
use crate::Real;
use crate::impact::impact_map;
use crate::linalg::constant_product;
use nalgebra::{SMatrix, SVector};

/// A point of the surface `h(q) = 0` at phase `theta`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint<const N: usize, T = f64> {
    /// The phase.
    pub theta: T,
    /// `s = (theta - theta+) / (theta- - theta+)`.
    pub s: T,
    /// `q(theta)`.
    pub q: SVector<T, N>,
    /// `dq/dtheta`: on the surface `dq = q'(theta) dtheta`.
    pub dq_dtheta: SVector<T, N>,
    /// `d2q/dtheta2`: on the surface `ddq = q' ddtheta + q'' dtheta^2`.
    pub d2q_dtheta2: SVector<T, N>,
}

/// `[H0; c]`, which maps `q` to the outputs and the phase (`N = M + 1`).
pub(crate) fn stacked<const N: usize, const M: usize>(
    output_matrix: &SMatrix<f64, M, N>,
    phase_row: &SMatrix<f64, 1, N>,
) -> SMatrix<f64, N, N> {
    SMatrix::from_fn(|i, j| if i < M { output_matrix[(i, j)] } else { phase_row[(0, j)] })
}

/// Solves `[H0; c] x = [top; bottom]`.
fn solve_stacked<T: Real, const N: usize, const M: usize>(inverse: &SMatrix<f64, N, N>, top: &SVector<T, M>, bottom: T) -> SVector<T, N> {
    let rhs = SVector::<T, N>::from_fn(|i, _| if i < M { top[i] } else { bottom });
    constant_product(inverse, &rhs)
}

/// The surface of one gait, with `[H0; c]^-1` computed once.
pub(crate) struct Surface<'a, R, const N: usize, const M: usize, const NE: usize, T = f64> {
    pub(crate) robot: &'a R,
    pub(crate) gait: &'a Gait<M, T>,
    inverse: SMatrix<f64, N, N>,
}

impl<'a, R, T: Real, const N: usize, const M: usize, const NE: usize> Surface<'a, R, N, M, NE, T>
where
    R: VirtualConstraints<N, M, NE>,
{
    pub(crate) fn new(robot: &'a R, gait: &'a Gait<M, T>) -> Option<Self> {
        let inverse = stacked(&robot.output_matrix(), &robot.phase_row()).try_inverse()?;
        Some(Self { robot, gait, inverse })
    }

    /// Control points of `row q(s) + offset` as a scalar Bezier polynomial of the same degree:
    /// `q` is linear in `b(s)` and in `theta`, which is linear in `s` (its control points are
    /// `theta+ + (k / n) (theta- - theta+)`).
    pub(crate) fn linear_function(&self, row: &[f64], offset: f64) -> Vec<SVector<T, 1>> {
        let n = self.gait.degree();
        let row = SVector::<f64, N>::from_fn(|j, _| row.get(j).copied().unwrap_or(0.0));
        let weights = row.transpose() * self.inverse;
        (0..=n)
            .map(|k| {
                let theta = self.gait.phase_at(k as f64 / n as f64);
                let rhs = SVector::<T, N>::from_fn(|i, _| {
                    if i < M { self.gait.alpha[k][i] - self.robot.output_offset()[i] } else { theta - self.robot.phase_offset() }
                });
                SVector::<T, 1>::new(constant_product(&weights, &rhs)[0] + offset)
            })
            .collect()
    }

    /// `q(theta)` alone.
    pub(crate) fn configuration(&self, theta: T) -> SVector<T, N> {
        let b = self.gait.bezier_value(self.gait.phase_fraction(theta));
        solve_stacked(&self.inverse, &(b - self.robot.output_offset().map(T::from)), theta - self.robot.phase_offset())
    }

    /// `q(theta)` from `H0 q + y0 = b(s)` and `c q + theta0 = theta`, with `q'` and `q''`.
    pub(crate) fn at(&self, theta: T) -> SurfacePoint<N, T> {
        let s = self.gait.phase_fraction(theta);
        let b = self.gait.bezier(s);
        let span = self.gait.span();
        let q = solve_stacked(&self.inverse, &(b.value - self.robot.output_offset().map(T::from)), theta - self.robot.phase_offset());
        let dq_dtheta = solve_stacked(&self.inverse, &(b.first / span), T::one());
        let d2q_dtheta2 = solve_stacked(&self.inverse, &(b.second / (span * span)), T::zero());
        SurfacePoint { theta, s, q, dq_dtheta, d2q_dtheta2 }
    }
}

/// Completes a gait so that its zero-dynamics surface is invariant under the impact (the
/// book's HZD conditions): from the last two coefficient columns and `theta-`, sets column 0
/// to `H0 q+ + y0`, `theta+` to `theta(q+)`, and column 1 so that the post-impact velocity is
/// tangent to the surface. Columns 2 and up are kept.
pub fn impact_invariant_gait<R, T: Real, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    gait: &Gait<M, T>,
) -> Result<Gait<M, T>, GaitError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let degree = gait.degree();
    if degree < 2 {
        return Err(GaitError::DegreeTooLow { coefficients: degree + 1, minimum_degree: 2 });
    }
    let inverse = stacked(&robot.output_matrix(), &robot.phase_row()).try_inverse().ok_or(GaitError::SurfaceUndefined)?;
    let last = gait.alpha[degree];
    let q_minus = solve_stacked(&inverse, &(last - robot.output_offset().map(T::from)), gait.theta_minus - robot.phase_offset());
    let q_plus = constant_product(&robot.relabel_matrix(), &q_minus);
    let theta_plus = robot.phase(&q_plus);
    let span = gait.theta_minus - theta_plus;
    if span.value() == 0.0 || !span.value().is_finite() {
        return Err(GaitError::EmptyPhaseRange { theta: theta_plus.value() });
    }
    // q'(theta-) with b'(1) = degree (alpha_M - alpha_{M-1}), then its image under the impact.
    let slope = (last - gait.alpha[degree - 1]) * (T::from(degree as f64) / span);
    let dq_minus = solve_stacked(&inverse, &slope, T::one());
    let impact = impact_map(robot, &q_minus, &dq_minus, f64::INFINITY).map_err(GaitError::ImpactMap)?;
    let w = impact.dq_plus;
    let phase_rate = constant_product(&robot.phase_row(), &w)[0];
    if phase_rate.value().abs() < 1e-12 {
        return Err(GaitError::PhaseStalls);
    }
    let mut alpha = gait.alpha.clone();
    alpha[0] = robot.outputs(&q_plus);
    alpha[1] = alpha[0] + constant_product(&robot.output_matrix(), &w) * (span / (phase_rate * degree as f64));
    let completed = Gait { alpha, theta_plus, theta_minus: gait.theta_minus };
    completed.validate()?;
    Ok(completed)
}
