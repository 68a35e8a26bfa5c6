//! The gait sensitivity norm (Hobbelen and Wisse 2007): how much a gait's step time and step
//! length answer a change of the ground's height, over all the steps that follow.

use super::FixedPoint;
use crate::ground::{StepHeights, Terrain};
use crate::simulate::{Outcome, SimConfig, StepRecord, simulate_on};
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

/// Why the step map could not be linearized.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensitivityError {
    /// A perturbed step did not end in a valid impact.
    #[error("a perturbed step (input {input}) did not end in a valid impact: {outcome}")]
    Step {
        /// The input perturbed (`2N` is the height).
        input: usize,
        /// How it ended.
        outcome: Outcome,
    },
}

/// One step from `x` (post-impact `[q; dq]`) landing at height `e`: the next post-impact state
/// and the indicators.
fn step<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    x: &DVector<f64>,
    e: f64,
    simulation: &SimConfig,
) -> Result<(DVector<f64>, [f64; 2]), Outcome>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let q = nalgebra::SVector::<f64, N>::from_fn(|i, _| x[i]);
    let dq = nalgebra::SVector::<f64, N>::from_fn(|i, _| x[N + i]);
    let ground = StepHeights::new(vec![e]).map_err(|_| Outcome::NonFinite { t: 0.0 })?;
    let terrain: &dyn Terrain = &ground;
    let walk = simulate_on(robot, controller, &q, &dq, &SimConfig { max_steps: 1, ..*simulation }, terrain);
    match (walk.outcome, walk.steps.first()) {
        (Outcome::StepLimit { .. }, Some(StepRecord { t_start, t_impact, q_plus, dq_plus, step_length, .. })) => {
            let next = DVector::from_iterator(2 * N, q_plus.iter().chain(dq_plus.iter()).copied());
            Ok((next, [t_impact - t_start, *step_length]))
        }
        (outcome, _) => Err(outcome),
    }
}

/// `A, B, C, D` by central differences of one step (steps `1e-5 (1 + |x_i|)` and `1e-5` m: large enough that the adaptive integrator's noise, about rtol / h, stays near 1e-5 of a derivative),
/// the columns shared among the cores. `simulation` should integrate tightly (rtol 1e-10).
pub fn linearize_step<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    fixed_point: &FixedPoint<N>,
    simulation: &SimConfig,
) -> Result<LinearizedStep, SensitivityError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let (q, dq) = &fixed_point.post_impact;
    let x0 = DVector::from_iterator(2 * N, q.iter().chain(dq.iter()).copied());
    let columns = crate::parallel::map_indices(2 * N + 1, |input| {
        let h = if input < 2 * N { 1e-5 * (1.0 + x0[input].abs()) } else { 1e-5 };
        let at = |sign: f64| {
            let mut x = x0.clone();
            let mut e = 0.0;
            if input < 2 * N {
                x[input] += sign * h
            } else {
                e = sign * h
            }
            step(robot, controller, &x, e, simulation).map_err(|outcome| SensitivityError::Step { input, outcome })
        };
        let ((x_plus, y_plus), (x_minus, y_minus)) = (at(1.0)?, at(-1.0)?);
        let dx = (x_plus - x_minus) / (2.0 * h);
        let dy = DVector::from_fn(2, |r, _| (y_plus[r] - y_minus[r]) / (2.0 * h));
        Ok((dx, dy))
    });
    let columns: Vec<(DVector<f64>, DVector<f64>)> = columns.into_iter().collect::<Result<_, _>>()?;
    let n = 2 * N;
    Ok(LinearizedStep {
        a: DMatrix::from_fn(n, n, |r, c| columns[c].0[r]),
        b: columns[n].0.clone(),
        c: DMatrix::from_fn(2, n, |r, c| columns[c].1[r]),
        d: columns[n].1.clone(),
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
