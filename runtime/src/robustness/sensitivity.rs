//! The gait sensitivity norm (Hobbelen and Wisse 2007): how much a gait's step time and step
//! length answer a change of the ground's height, over all the steps that follow.

use super::FixedPoint;
use crate::simulate::SimConfig;
use crate::variational::{DerivativeError, step_derivatives};
use crate::{Controller, Robot};
use nalgebra::{DMatrix, DVector};

/// The step map linearized at the fixed point, with the next step's landing height `e` as
/// the disturbance: `x_{k+1} = A x_k + B e_k`, gait indicators (step time, step length)
/// `y_k = C x_k + D e_k`; `x` is the post-impact state `[q; dq]`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearizedStep {
    /// `A` (2N x 2N).
    pub a: DMatrix<f64>,
    /// `B` (2N x 1), per metre of height.
    pub b: DVector<f64>,
    /// `C` (2 x 2N): rows step time (s), step length (m).
    pub c: DMatrix<f64>,
    /// `D` (2 x 1).
    pub d: DVector<f64>,
}

/// `A, B, C, D` exactly, from the variational equations of one step
/// ([`crate::variational::step_derivatives`]). `simulation` should integrate tightly (rtol
/// 1e-10 or below): the derivatives are those of its map.
pub fn linearize_step<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    fixed_point: &FixedPoint<N>,
    simulation: &SimConfig,
) -> Result<LinearizedStep, DerivativeError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let (q, dq) = &fixed_point.post_impact;
    let step = step_derivatives(robot, controller, (q, dq), 0.0, simulation)?;
    let n = 2 * N;
    let indicators = DMatrix::from_rows(&[step.duration.clone(), step.step_length.clone()]);
    Ok(LinearizedStep {
        a: step.post_impact.columns(0, n).into_owned(),
        b: step.post_impact.column(n).into_owned(),
        c: indicators.columns(0, n).into_owned(),
        d: indicators.column(n).into_owned(),
    })
}

/// The gait sensitivity norm of a linearized step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensitivityNorm {
    /// `sqrt(sum_k |y_k|^2)` over the response `y_0 = D`, `y_k = C A^(k-1) B` to a unit change
    /// of one step's height (step time in s and step length in m per metre): infinite when `A`
    /// is unstable.
    pub norm: f64,
    /// The step time's share alone (s/m).
    pub step_time: f64,
    /// The step length's share alone (m/m).
    pub step_length: f64,
    /// The largest `|eigenvalue|` of `A`.
    pub spectral_radius: f64,
    /// Terms summed.
    pub terms: usize,
}

/// Sums the impulse response until its terms fall below `1e-14` of the sum (at most 100000
/// steps).
pub fn sensitivity_norm(step: &LinearizedStep) -> SensitivityNorm {
    let spectral_radius = step.a.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
    if spectral_radius.is_nan() || spectral_radius >= 1.0 {
        return SensitivityNorm { norm: f64::INFINITY, step_time: f64::INFINITY, step_length: f64::INFINITY, spectral_radius, terms: 0 };
    }
    let mut sums = [step.d[0].powi(2), step.d[1].powi(2)];
    let mut state = step.b.clone();
    let mut terms = 1;
    while terms < 100_000 {
        let y = &step.c * &state;
        sums[0] += y[0].powi(2);
        sums[1] += y[1].powi(2);
        terms += 1;
        if y.norm_squared() <= 1e-28 * (sums[0] + sums[1]) && state.norm() <= 1e-14 * (1.0 + step.b.norm()) {
            break;
        }
        state = &step.a * state;
    }
    SensitivityNorm { norm: (sums[0] + sums[1]).sqrt(), step_time: sums[0].sqrt(), step_length: sums[1].sqrt(), spectral_radius, terms }
}
