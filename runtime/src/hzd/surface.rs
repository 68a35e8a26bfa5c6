//! The zero-dynamics surface of a gait: `q(theta)` and its derivatives, and the coefficients
//! that make the surface invariant under the impact.

use super::{Gait, GaitError, VirtualConstraints};
use crate::impact::impact_map;
use nalgebra::{SMatrix, SVector};

/// A point of the surface `h(q) = 0` at phase `theta`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint<const N: usize> {
    /// The phase.
    pub theta: f64,
    /// `s = (theta - theta+) / (theta- - theta+)`.
    pub s: f64,
    /// `q(theta)`.
    pub q: SVector<f64, N>,
    /// `dq/dtheta`: on the surface `dq = q'(theta) dtheta`.
    pub dq_dtheta: SVector<f64, N>,
}

/// `[H0; c]`, which maps `q` to the outputs and the phase.
fn stacked<R, const N: usize, const M: usize, const NE: usize>(robot: &R) -> SMatrix<f64, N, N>
where
    R: VirtualConstraints<N, M, NE> + ?Sized,
{
    let (h0, c) = (robot.output_matrix(), robot.phase_row());
    SMatrix::from_fn(|i, j| if i < M { h0[(i, j)] } else { c[(0, j)] })
}

/// Solves `[H0; c] x = [top; bottom]`.
fn solve_stacked<const N: usize, const M: usize>(inverse: &SMatrix<f64, N, N>, top: &SVector<f64, M>, bottom: f64) -> SVector<f64, N> {
    let rhs = SVector::<f64, N>::from_fn(|i, _| if i < M { top[i] } else { bottom });
    inverse * rhs
}

/// The surface of one gait, with `[H0; c]^-1` computed once.
pub(crate) struct Surface<'a, R, const N: usize, const M: usize, const NE: usize> {
    pub(crate) robot: &'a R,
    pub(crate) gait: &'a Gait<M>,
    inverse: SMatrix<f64, N, N>,
}

impl<'a, R, const N: usize, const M: usize, const NE: usize> Surface<'a, R, N, M, NE>
where
    R: VirtualConstraints<N, M, NE>,
{
    pub(crate) fn new(robot: &'a R, gait: &'a Gait<M>) -> Option<Self> {
        let inverse = stacked(robot).try_inverse()?;
        Some(Self { robot, gait, inverse })
    }

    /// Control points of `row q(s) + offset` as a scalar Bezier polynomial of the same degree:
    /// `q` is linear in `b(s)` and in `theta`, which is linear in `s` (its control points are
    /// `theta+ + (k / n) (theta- - theta+)`).
    pub(crate) fn linear_function(&self, row: &[f64], offset: f64) -> Vec<SVector<f64, 1>> {
        let n = self.gait.degree();
        let weights = SVector::<f64, N>::from_fn(|j, _| row.get(j).copied().unwrap_or(0.0)).transpose() * self.inverse;
        (0..=n)
            .map(|k| {
                let theta = self.gait.theta_plus + k as f64 / n as f64 * self.gait.span();
                let rhs = SVector::<f64, N>::from_fn(|i, _| {
                    if i < M { self.gait.alpha[k][i] - self.robot.output_offset()[i] } else { theta - self.robot.phase_offset() }
                });
                SVector::<f64, 1>::new((weights * rhs)[0] + offset)
            })
            .collect()
    }

    /// `q(theta)` alone.
    pub(crate) fn configuration(&self, theta: f64) -> SVector<f64, N> {
        let b = self.gait.bezier_value(self.gait.phase_fraction(theta));
        solve_stacked(&self.inverse, &(b - self.robot.output_offset()), theta - self.robot.phase_offset())
    }

    /// `q(theta)` from `H0 q + y0 = b(s)` and `c q + theta0 = theta`, and `q'(theta)`.
    pub(crate) fn at(&self, theta: f64) -> SurfacePoint<N> {
        let s = self.gait.phase_fraction(theta);
        let b = self.gait.bezier(s);
        let q = solve_stacked(&self.inverse, &(b.value - self.robot.output_offset()), theta - self.robot.phase_offset());
        let dq_dtheta = solve_stacked(&self.inverse, &(b.first / self.gait.span()), 1.0);
        SurfacePoint { theta, s, q, dq_dtheta }
    }
}

/// Completes a gait so that its zero-dynamics surface is invariant under the impact (the
/// book's HZD conditions): from the last two coefficient columns and `theta-`, sets column 0
/// to `H0 q+ + y0`, `theta+` to `theta(q+)`, and column 1 so that the post-impact velocity is
/// tangent to the surface. Columns 2 and up are kept.
pub fn impact_invariant_gait<R, const N: usize, const M: usize, const NE: usize>(robot: &R, gait: &Gait<M>) -> Result<Gait<M>, GaitError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let degree = gait.degree();
    if degree < 2 {
        return Err(GaitError::DegreeTooLow { coefficients: degree + 1 });
    }
    let inverse = stacked(robot).try_inverse().ok_or(GaitError::SurfaceUndefined)?;
    let last = gait.alpha[degree];
    let q_minus = solve_stacked(&inverse, &(last - robot.output_offset()), gait.theta_minus - robot.phase_offset());
    let q_plus = robot.relabel_matrix() * q_minus;
    let theta_plus = robot.phase(&q_plus);
    let span = gait.theta_minus - theta_plus;
    if span == 0.0 || !span.is_finite() {
        return Err(GaitError::EmptyPhaseRange { theta: theta_plus });
    }
    // q'(theta-) with b'(1) = degree (alpha_M - alpha_{M-1}), then its image under the impact.
    let slope = (last - gait.alpha[degree - 1]) * (degree as f64 / span);
    let dq_minus = solve_stacked(&inverse, &slope, 1.0);
    let impact = impact_map(robot, &q_minus, &dq_minus, f64::INFINITY).map_err(|e| GaitError::ImpactMap(e.to_string()))?;
    let w = impact.dq_plus;
    let phase_rate = (robot.phase_row() * w)[0];
    if phase_rate.abs() < 1e-12 {
        return Err(GaitError::PhaseStalls);
    }
    let mut alpha = gait.alpha.clone();
    alpha[0] = robot.outputs(&q_plus);
    alpha[1] = alpha[0] + robot.output_matrix() * w * (span / (degree as f64 * phase_rate));
    let completed = Gait { alpha, theta_plus, theta_minus: gait.theta_minus };
    completed.validate()?;
    Ok(completed)
}
