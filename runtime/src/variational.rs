//! Exact first derivatives of one step of the hybrid system: the swing phase's variational
//! equations integrated as forward-mode jets, the saltation at the guard, and the impact map's
//! Jacobian.
//!
//! The step is simulated on jets: their values choose the Dormand-Prince steps and find the
//! impact at `t*` on the dense output, as a simulation in `f64` does (the step sizes and `t*`
//! are not differentiated), and their derivatives follow. What they give is the derivative of
//! the integrator's own map, exact to its tolerance, with none of a difference quotient's
//! truncation or cancellation. Moving the start moves `t*` too: with `g = y_swing(q) - e` the
//! foot's height above the landing, `dt* = -dg / g'` (`g'` the foot's vertical speed), and the
//! state at impact moves by `dx + f(x) dt*` (the saltation of a guard crossing). Both are done
//! in jet arithmetic, so the impact map then carries the derivatives on to the next step's
//! start.

use crate::controller::{ControlError, Controller};
use crate::ground::StepHeights;
use crate::impact::{ImpactError, impact_map};
use crate::ode::OdeSystem;
use crate::scalar::{Jet, derivatives, seeded};
use crate::simulate::{FlowError, Outcome, SimConfig, State, StepRecord, SwingPhase, simulate_carrying};
use crate::{Real, Robot};
use nalgebra::{DMatrix, DVector, RowDVector, SMatrix, SVector};

/// Directions one jet pass carries. The `2N + 1` inputs (the state and the landing height) are
/// split into passes of this many, run on all cores. Measured on two cores: six takes RABBIT's
/// eleven inputs in two passes at once (9.6 ms a step against 13-15 ms in three passes of
/// four), and the three-link's seven as fast as four does; a jet's cost per pass grows more
/// slowly than its directions (eight in one pass: 1.45 times four's time).
const LANES: usize = 6;

/// The narrower pass, taken when the inputs fill every core at this width: the three-link's
/// six start inputs as two passes of three, one a core, instead of one pass of six on one
/// core while the other waits.
const NARROW_LANES: usize = 3;

/// One step's exact first derivatives with respect to its start `x+ = [q+; dq+]` (columns
/// `0..2N`) and the height `e` of its landing above the stance foot (column `2N`).
#[derive(Debug, Clone, PartialEq)]
pub struct StepDerivatives<const N: usize> {
    /// The step as its values' simulation ran it.
    pub record: StepRecord<N>,
    /// `d [q-; dq-]`, the state just before the impact (`2N x (2N + 1)`).
    pub pre_impact: DMatrix<f64>,
    /// `d [q+; dq+]` of the next step's start, after the impact and the leg swap
    /// (`2N x (2N + 1)`).
    pub post_impact: DMatrix<f64>,
    /// `d (t_impact - t_start)` (s).
    pub duration: RowDVector<f64>,
    /// `d step_length` (m).
    pub step_length: RowDVector<f64>,
}

impl<const N: usize> StepDerivatives<N> {
    /// The columns with respect to the start alone (`2N` of them).
    pub fn with_respect_to_start(matrix: &DMatrix<f64>) -> DMatrix<f64> {
        matrix.columns(0, 2 * N).into_owned()
    }
}

/// Why a step has no exact derivatives.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DerivativeError {
    /// The step itself did not end in a valid impact.
    #[error("the step did not end in a valid impact: {0}")]
    Step(Outcome),
    /// The slope is not one biped accepts.
    #[error(transparent)]
    Slope(#[from] crate::ground::SlopeError),
    /// The landing height is not a finite number.
    #[error("the landing height must be a finite number of metres, got {0}")]
    LandingHeight(f64),
    /// The controller computes its torques in `f64` only ([`Controller::torque_on`] is `None`).
    #[error("the controller gives its torques in f64 only, so its step has no exact derivatives (central differences still work)")]
    NotDifferentiable,
    /// The swing foot meets the ground without coming down through it: the impact time has no
    /// derivative there.
    #[error("the swing foot meets the ground at vertical speed {speed} m/s, not coming down through it: the impact time has no derivative")]
    Grazing {
        /// The foot's vertical speed at impact (m/s).
        speed: f64,
    },
    /// The flow failed at the impact, where the saltation needs it.
    #[error("the flow failed at the impact, t = {t} s: {error}")]
    Flow {
        /// When.
        t: f64,
        /// Why.
        error: FlowError,
    },
    /// The impact map failed on the jets.
    #[error(transparent)]
    Impact(#[from] ImpactError),
    /// The step map's Jacobian has an eigenvalue at 1, so its fixed point is not isolated and
    /// does not move smoothly with the model.
    #[error("the step map's Jacobian has an eigenvalue at 1: the fixed point is not isolated and has no derivative")]
    NotIsolated,
}

/// One step from `(q+, dq+)`, landing at height `e` above the stance foot, with its exact first
/// derivatives. `simulation` sets the tolerances (and the checks of the step); its
/// `max_steps` is taken as one.
pub fn step_derivatives<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    start: (&SVector<f64, N>, &SVector<f64, N>),
    landing_height: f64,
    simulation: &SimConfig,
) -> Result<StepDerivatives<N>, DerivativeError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    derivatives_in(robot, controller, start, landing_height, simulation, 2 * N + 1)
}

/// [`step_derivatives`] in the start alone: the landing height's column is left zero, and a
/// jet pass is saved where `2N` fills one ([`LANES`]).
pub(crate) fn start_derivatives<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    start: (&SVector<f64, N>, &SVector<f64, N>),
    simulation: &SimConfig,
) -> Result<StepDerivatives<N>, DerivativeError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    derivatives_in(robot, controller, start, 0.0, simulation, 2 * N)
}

/// The step's derivatives in its first `inputs` inputs (`[q+; dq+; e]` in that order).
fn derivatives_in<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    (q_plus, dq_plus): (&SVector<f64, N>, &SVector<f64, N>),
    landing_height: f64,
    simulation: &SimConfig,
    inputs: usize,
) -> Result<StepDerivatives<N>, DerivativeError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let start = (q_plus, dq_plus, landing_height);
    if inputs.div_ceil(crate::parallel::threads()) <= NARROW_LANES {
        derivative_columns::<R, C, N, M, NE, NARROW_LANES>(robot, controller, start, simulation, inputs)
    } else {
        derivative_columns::<R, C, N, M, NE, LANES>(robot, controller, start, simulation, inputs)
    }
}

/// The first `inputs` columns of the step's derivatives, in jet passes of `K` directions
/// shared among the cores, each simulating the step. Their values are the same in every pass
/// (a jet's value never depends on its derivatives), so every pass takes the same steps and
/// finds the same impact; the first pass's record is the step's.
fn derivative_columns<R, C, const N: usize, const M: usize, const NE: usize, const K: usize>(
    robot: &R,
    controller: &C,
    (q_plus, dq_plus, landing_height): (&SVector<f64, N>, &SVector<f64, N>, f64),
    simulation: &SimConfig,
    inputs: usize,
) -> Result<StepDerivatives<N>, DerivativeError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let start = State::<N>::from_columns(&[*q_plus, *dq_plus]);
    let pass = |index: usize| jet_step::<R, C, N, M, NE, K>(robot, controller, &start, landing_height, index * K, simulation);
    let passes = crate::parallel::map_indices(inputs.div_ceil(K), pass).into_iter().collect::<Result<Vec<_>, _>>()?;
    // `inputs` is 2N or 2N + 1, so there is a first pass.
    let columns = 2 * N + 1;
    let mut result = StepDerivatives {
        record: passes[0].0,
        pre_impact: DMatrix::zeros(2 * N, columns),
        post_impact: DMatrix::zeros(2 * N, columns),
        duration: RowDVector::zeros(columns),
        step_length: RowDVector::zeros(columns),
    };
    for (index, (_, ends)) in passes.iter().enumerate() {
        let first = index * K;
        for lane in 0..K.min(inputs - first) {
            let column = first + lane;
            for i in 0..2 * N {
                result.pre_impact[(i, column)] = derivatives(&ends.pre_impact[i])[lane];
                result.post_impact[(i, column)] = derivatives(&ends.post_impact[i])[lane];
            }
            result.duration[column] = derivatives(&ends.duration)[lane];
            result.step_length[column] = derivatives(&ends.step_length)[lane];
        }
    }
    Ok(result)
}

/// One step's derivatives with respect to one quantity of the model (a parameter, the slope)
/// that `robot` and `controller` carry themselves in jet direction 0, as
/// [`crate::OnSlope::differentiated`] does for the slope: the state and the landing height
/// are held.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDerivative<const N: usize> {
    /// The step as its values' simulation ran it.
    pub record: StepRecord<N>,
    /// `d [q-; dq-]`, the state just before the impact.
    pub pre_impact: DVector<f64>,
    /// `d [q+; dq+]` of the next step's start.
    pub post_impact: DVector<f64>,
    /// `d (t_impact - t_start)` (s per unit of the quantity).
    pub duration: f64,
    /// `d step_length` (m per unit of the quantity).
    pub step_length: f64,
}

/// One step from `(q+, dq+)`, landing at `landing_height`, differentiated in the model quantity
/// that `robot` (and the controller built on it) seed in jet direction 0.
pub fn model_derivative<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    start: (&SVector<f64, N>, &SVector<f64, N>),
    landing_height: f64,
    simulation: &SimConfig,
) -> Result<ModelDerivative<N>, DerivativeError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let state = State::<N>::from_columns(&[*start.0, *start.1]);
    // No input of the state or the landing height is seeded (they start at 2N + 1).
    let (record, ends) = jet_step::<R, C, N, M, NE, 1>(robot, controller, &state, landing_height, 2 * N + 1, simulation)?;
    let column = |jets: &[Jet<1>]| DVector::from_iterator(2 * N, jets.iter().map(|j| derivatives(j)[0]));
    Ok(ModelDerivative {
        record,
        pre_impact: column(&ends.pre_impact),
        post_impact: column(&ends.post_impact),
        duration: derivatives(&ends.duration)[0],
        step_length: derivatives(&ends.step_length)[0],
    })
}

/// How a periodic gait moves with one quantity of the model (per unit of it): its fixed point
/// after impact, its step length, step duration and average speed.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedPointSensitivity {
    /// `d [q+*; dq+*]`, the fixed point just after impact.
    pub fixed_point: DVector<f64>,
    /// `d [q-*; dq-*]`, the state just before that impact.
    pub pre_impact: DVector<f64>,
    /// `d` step length (m).
    pub step_length: f64,
    /// `d` step duration (s).
    pub duration: f64,
    /// `d` (step length / duration) (m/s).
    pub speed: f64,
}

/// [`FixedPointSensitivity`] at the fixed point `x+* = (q, dq)` of one step: `plain` (a robot
/// and its controller) gives the Jacobian in the start, `differentiated` (the same robot and
/// controller carrying the quantity in jet direction 0, with the same values) the derivative in
/// the quantity; the fixed point moves by `(I - dP/dx)^-1 dP/dtheta`, and the step's length
/// and duration directly and through that move.
pub fn fixed_point_sensitivity<R, C, RD, CD, const N: usize, const M: usize, const NE: usize>(
    plain: (&R, &C),
    differentiated: (&RD, &CD),
    fixed_point: (&SVector<f64, N>, &SVector<f64, N>),
    simulation: &SimConfig,
) -> Result<FixedPointSensitivity, DerivativeError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
    RD: Robot<N, M, NE>,
    CD: Controller<N, M, NE>,
{
    let start = start_derivatives(plain.0, plain.1, fixed_point, simulation)?;
    let model = model_derivative(differentiated.0, differentiated.1, fixed_point, 0.0, simulation)?;
    let jacobian = StepDerivatives::<N>::with_respect_to_start(&start.post_impact);
    let shift = fixed_point_shift(&jacobian, &model.post_impact).ok_or(DerivativeError::NotIsolated)?;
    let through = |row: &RowDVector<f64>| (row.columns(0, 2 * N) * &shift)[0];
    let pre_impact = &model.pre_impact + StepDerivatives::<N>::with_respect_to_start(&start.pre_impact) * &shift;
    let step_length = model.step_length + through(&start.step_length);
    let duration = model.duration + through(&start.duration);
    let (length, period) = (start.record.step_length, start.record.t_impact - start.record.t_start);
    Ok(FixedPointSensitivity {
        fixed_point: shift,
        pre_impact,
        step_length,
        duration,
        speed: (step_length * period - length * duration) / (period * period),
    })
}

/// How a fixed point `x* = P(x*, theta)` of a step map moves with `theta`: `dx*/dtheta =
/// (I - dP/dx)^-1 dP/dtheta` (the implicit function theorem); `None` when `dP/dx` has an
/// eigenvalue at 1 (no isolated fixed point to follow).
pub fn fixed_point_shift(jacobian: &DMatrix<f64>, parametric: &DVector<f64>) -> Option<DVector<f64>> {
    let n = jacobian.nrows();
    (DMatrix::identity(n, n) - jacobian).lu().solve(parametric).filter(|x| x.iter().all(|v| v.is_finite()))
}

/// `d [q+; dq+] / d [q-; dq-]`, the impact map's Jacobian (with the leg swap).
pub fn impact_jacobian<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    q_minus: &SVector<f64, N>,
    dq_minus: &SVector<f64, N>,
) -> Result<DMatrix<f64>, ImpactError>
where
    R: Robot<N, M, NE> + ?Sized,
{
    let mut jacobian = DMatrix::zeros(2 * N, 2 * N);
    for first in (0..2 * N).step_by(LANES) {
        let x = seed::<N, LANES>(&State::from_columns(&[*q_minus, *dq_minus]), first);
        let impact = impact_map(robot, &x.column(0).into_owned(), &x.column(1).into_owned(), f64::INFINITY)?;
        for lane in 0..LANES.min(2 * N - first) {
            for i in 0..N {
                jacobian[(i, first + lane)] = derivatives(&impact.q_plus[i])[lane];
                jacobian[(N + i, first + lane)] = derivatives(&impact.dq_plus[i])[lane];
            }
        }
    }
    Ok(jacobian)
}

/// The jets at the ends of one step, as `[q; dq]` vectors.
struct JetEnds<const N: usize, const K: usize> {
    pre_impact: Vec<Jet<K>>,
    post_impact: Vec<Jet<K>>,
    duration: Jet<K>,
    step_length: Jet<K>,
}

/// `x` as jets, input `first + k` (in `[q; dq]` order) seeded in direction `k`.
fn seed<const N: usize, const K: usize>(x: &State<N>, first: usize) -> SMatrix<Jet<K>, N, 2> {
    SMatrix::from_fn(|i, c| seeded(x[(i, c)], (c * N + i).checked_sub(first).filter(|&k| k < K)))
}

/// One jet pass: the step from `start`, landing at `landing_height`, simulated with the inputs
/// `first..first + K` seeded (input `2N` is the landing height), and its record.
fn jet_step<R, C, const N: usize, const M: usize, const NE: usize, const K: usize>(
    robot: &R,
    controller: &C,
    start: &State<N>,
    landing_height: f64,
    first: usize,
    simulation: &SimConfig,
) -> Result<(StepRecord<N>, JetEnds<N, K>), DerivativeError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let ground = StepHeights::new(vec![landing_height]).map_err(|_| DerivativeError::LandingHeight(landing_height))?;
    let config = SimConfig { max_steps: 1, sample_interval: None, ..*simulation };
    let (walk, pre_impact) = simulate_carrying(robot, controller, seed::<N, K>(start, first), &config, &ground);
    let (record, x) = match (walk.outcome, walk.steps.first(), pre_impact) {
        (Outcome::StepLimit { .. }, Some(record), Some(x)) => (*record, x),
        (Outcome::ControllerFailed { error: ControlError::NotDifferentiable, .. }, ..) => return Err(DerivativeError::NotDifferentiable),
        (outcome, ..) => return Err(DerivativeError::Step(outcome)),
    };
    let t = record.t_impact;
    let f = SwingPhase::new(robot, controller).derivative(t, &x).map_err(|error| DerivativeError::Flow { t, error })?;
    let height = seeded::<K>(landing_height, (2 * N).checked_sub(first).filter(|&k| k < K));
    let (q, dq) = (x.column(0).into_owned(), x.column(1).into_owned());
    let foot = robot.swing_foot(&q)[1] - height;
    let speed = (robot.swing_foot_jacobian(&q.map(Real::value)) * dq.map(Real::value))[1];
    if speed.is_nan() || speed >= 0.0 {
        return Err(DerivativeError::Grazing { speed });
    }
    // dt* = -dg / g', with no value part: the values stay where the simulation found the impact.
    let shift = (foot - foot.value()) * (-1.0 / speed);
    let x_minus = x + f * shift;
    let (q_minus, dq_minus) = (x_minus.column(0).into_owned(), x_minus.column(1).into_owned());
    let impact = impact_map(robot, &q_minus, &dq_minus, f64::INFINITY)?;
    let ends = JetEnds {
        pre_impact: x_minus.iter().copied().collect(),
        post_impact: impact.q_plus.iter().chain(impact.dq_plus.iter()).copied().collect(),
        duration: shift + (record.t_impact - record.t_start),
        step_length: robot.swing_foot(&q_minus)[0],
    };
    Ok((record, ends))
}
