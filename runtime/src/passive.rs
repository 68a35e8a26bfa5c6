//! Passive dynamic walking (McGeer 1990; Goswami, Thuilot and Espiau 1998; Garcia et al. 1998):
//! the robot with its motors off walking down a slope. Its gaits are fixed points of the step
//! map `P`, from one post-impact state to the next (the stride map `P^p` for a period-`p`
//! gait), found by Newton's method; their stability is the spectrum of `dP^p/dx`.
//!
//! The step ends when the swing foot comes down through the ground ahead of the stance foot.
//! A straight-legged walker's swing foot also grazes the ground as the legs pass; as in every
//! study of the compass gait, that contact is ignored (the guard's `min_step_length`).

mod bifurcation;
mod continuation;
mod start;

pub use bifurcation::{DiagramColumn, DiagramConfig, START_NUDGE, bifurcation_diagram, inter_leg_angle, start_from_branches};
pub use continuation::{
    Bifurcation, BifurcationKind, Branch, BranchPoint, Continuation, ContinuationConfig, FailedSwitch, continue_in_slope,
};
pub use start::{StartSearch, find_start};

use crate::hzd::poincare::{JacobianMethod, eigenvalues, jacobian as difference_jacobian};
use crate::simulate::{Outcome, SimConfig, State, StepRecord, simulate, split, state};
use crate::variational::{DerivativeError, StepDerivatives, start_derivatives};
use crate::{Robot, ZeroTorque};
use nalgebra::{DMatrix, DVector, SVector};

/// Settings of the passive step map and of Newton's method on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassiveConfig {
    /// The simulation of one step: its tolerances set the map's accuracy.
    pub simulation: SimConfig,
    /// How the Jacobian is found.
    pub jacobian: JacobianMethod,
    /// Newton stops when `|P^p(x) - x|` (2-norm over `[q; dq]`) is below this.
    pub tolerance: f64,
    /// At most this many Newton iterations.
    pub max_iterations: usize,
}

impl Default for PassiveConfig {
    /// `rtol = atol = 1e-12` (so the map is accurate to about `1e-12`), residual `1e-11`, the
    /// exact Jacobian (central differences at `1e-5` would give it to about `1e-7`: truncation
    /// `h^2` against the map's `1e-12 / h`).
    fn default() -> Self {
        let mut simulation = SimConfig { max_steps: 1, duration: 10.0, ..SimConfig::walking() };
        simulation.integrator.rtol = 1e-12;
        simulation.integrator.atol = 1e-12;
        Self { simulation, jacobian: JacobianMethod::Exact, tolerance: 1e-11, max_iterations: 25 }
    }
}

/// One step of a passive orbit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitStep<const N: usize> {
    /// Post-impact coordinates at the start of the step.
    pub q_plus: SVector<f64, N>,
    /// Post-impact velocities at the start of the step.
    pub dq_plus: SVector<f64, N>,
    /// Duration (s).
    pub duration: f64,
    /// Distance along the ground from the stance foot to where the swing foot lands (m).
    pub step_length: f64,
    /// Kinetic energy the impact at its end takes (J).
    pub impact_loss: f64,
    /// Potential energy released over the swing phase, `V(q+) - V(q-)` (J).
    pub potential_released: f64,
    /// The angle between the legs at impact (rad): hip to stance foot against hip to swing foot.
    pub inter_leg_angle: f64,
}

/// A passive gait of period `p` steps: a fixed point of `P^p`.
#[derive(Debug, Clone, PartialEq)]
pub struct PassiveGait<const N: usize> {
    /// Its steps, from the fixed point on; `steps.len()` is the period `p` in steps.
    pub steps: Vec<OrbitStep<N>>,
    /// `|P^p(x*) - x*|` at the end.
    pub residual: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// `dP^p/dx` at the fixed point (`2N x 2N`, over `[q; dq]`), by the configuration's method.
    pub jacobian: DMatrix<f64>,
    /// All `2N` eigenvalues of the Jacobian as `(re, im)`, largest modulus first. The trivial
    /// one is included: a shift along the orbit does not change the next post-impact state, so
    /// the flow direction is in the kernel and one eigenvalue is zero (about `1e-8` here).
    pub eigenvalues: Vec<(f64, f64)>,
}

impl<const N: usize> PassiveGait<N> {
    /// The period in steps.
    pub fn period_steps(&self) -> usize {
        self.steps.len()
    }

    /// The fixed point `(q+, dq+)` the orbit starts from.
    pub fn fixed_point(&self) -> (SVector<f64, N>, SVector<f64, N>) {
        (self.steps[0].q_plus, self.steps[0].dq_plus)
    }

    /// The fixed point as `[q; dq]`.
    pub fn fixed_point_vector(&self) -> DVector<f64> {
        let (q, dq) = self.fixed_point();
        DVector::from_iterator(2 * N, q.iter().chain(dq.iter()).copied())
    }

    /// Time of one period (s).
    pub fn period(&self) -> f64 {
        self.steps.iter().map(|s| s.duration).sum()
    }

    /// The mean step length along the ground (m).
    pub fn step_length(&self) -> f64 {
        self.steps.iter().map(|s| s.step_length).sum::<f64>() / self.steps.len() as f64
    }

    /// Average speed along the ground (m/s).
    pub fn speed(&self) -> f64 {
        self.steps.iter().map(|s| s.step_length).sum::<f64>() / self.period()
    }

    /// Mean kinetic energy lost per impact (J).
    pub fn energy_lost_per_step(&self) -> f64 {
        self.steps.iter().map(|s| s.impact_loss).sum::<f64>() / self.steps.len() as f64
    }

    /// Mean potential energy released per swing phase (J); on a periodic orbit it equals
    /// [`Self::energy_lost_per_step`] and `M g L sin(gamma)`.
    pub fn potential_released_per_step(&self) -> f64 {
        self.steps.iter().map(|s| s.potential_released).sum::<f64>() / self.steps.len() as f64
    }

    /// The largest eigenvalue modulus.
    pub fn spectral_radius(&self) -> f64 {
        self.eigenvalues.first().map_or(0.0, |&(re, im)| re.hypot(im))
    }

    /// Exponentially stable: every eigenvalue strictly inside the unit circle.
    pub fn stable(&self) -> bool {
        self.spectral_radius() < 1.0
    }
}

/// Why no passive gait was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PassiveError {
    /// Gravity does not pull the robot along the walking direction.
    #[error(
        "a passive walker needs a downhill slope (gamma > 0): on level or uphill ground it loses energy at every impact and gains none (the ground-frame gravity is {gravity_along} m/s^2 along the ground)"
    )]
    NotDownhill {
        /// Gravity's component along the ground (m/s^2).
        gravity_along: f64,
    },
    /// A state has the wrong length or is not finite.
    #[error("the state must hold {expected} finite numbers ([q; dq]), got {got:?}")]
    BadState {
        /// `2N`.
        expected: usize,
        /// What was given.
        got: Vec<f64>,
    },
    /// A step of the map did not end in a valid impact (the robot fell, the impact was
    /// invalid, ...), in step `step` of the period.
    #[error("step {step} of the map did not end in a valid impact: {outcome}")]
    Step {
        /// Which step of the period (0-based).
        step: usize,
        /// How the simulation ended.
        outcome: Outcome,
    },
    /// Newton's method did not converge (the guess is too far, or no gait is near it).
    #[error(
        "Newton's method stopped at residual {residual:e} after {iterations} iterations: the guess is too far from a passive gait, or there is none"
    )]
    NotConverged {
        /// The last residual.
        residual: f64,
        /// Iterations taken.
        iterations: usize,
    },
    /// The default start search found no start that walks.
    #[error("no start found that walks passively: {tried} starts tried, the last {last}")]
    NoStart {
        /// How many starts were tried.
        tried: usize,
        /// How the last one ended.
        last: String,
    },
    /// The eigenvalue solver failed.
    #[error("the eigenvalue problem failed")]
    Eigenvalues,
    /// A step's exact derivatives could not be found.
    #[error("the step map's exact Jacobian: {0}")]
    Derivatives(DerivativeError),
    /// The slope was refused.
    #[error(transparent)]
    Slope(#[from] crate::ground::SlopeError),
}

/// `(q, dq)` of a `[q; dq]` vector, refused unless it has `2N` finite entries.
fn checked_state<const N: usize>(x: &DVector<f64>) -> Result<(SVector<f64, N>, SVector<f64, N>), PassiveError> {
    if x.len() != 2 * N || !x.iter().all(|v| v.is_finite()) {
        return Err(PassiveError::BadState { expected: 2 * N, got: x.iter().copied().collect() });
    }
    Ok(split(&State::<N>::from_fn(|i, j| x[j * N + i])))
}

/// The next post-impact state and the orbit's record of the step `record` from `(q, dq)`.
fn orbit_step<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    (q, dq): (SVector<f64, N>, SVector<f64, N>),
    step: &StepRecord<N>,
) -> (DVector<f64>, OrbitStep<N>)
where
    R: Robot<N, M, NE>,
{
    let next = DVector::from_iterator(2 * N, step.q_plus.iter().chain(step.dq_plus.iter()).copied());
    let record = OrbitStep {
        q_plus: q,
        dq_plus: dq,
        duration: step.t_impact - step.t_start,
        step_length: step.step_length,
        impact_loss: robot.kinetic_energy(&step.q_minus, &step.dq_minus) - robot.kinetic_energy(&step.q_plus, &step.dq_plus),
        potential_released: robot.potential_energy(&q) - robot.potential_energy(&step.q_minus),
        inter_leg_angle: inter_leg_angle(robot, &step.q_minus),
    };
    (next, record)
}

/// One passive step from the post-impact state `x = [q; dq]`: the next post-impact state and
/// the step's record.
pub fn passive_step<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    x: &DVector<f64>,
    config: &PassiveConfig,
) -> Result<(DVector<f64>, OrbitStep<N>), PassiveError>
where
    R: Robot<N, M, NE>,
{
    let (q, dq) = checked_state(x)?;
    let sim = simulate(robot, &ZeroTorque, &q, &dq, &SimConfig { max_steps: 1, ..config.simulation });
    let (Some(step), Outcome::StepLimit { .. }) = (sim.steps.first(), &sim.outcome) else {
        return Err(PassiveError::Step { step: 0, outcome: sim.outcome });
    };
    Ok(orbit_step(robot, (q, dq), step))
}

/// `P^p(x)`, the records of its `p` steps, and when asked for its exact Jacobian.
struct Stride<const N: usize> {
    next: DVector<f64>,
    steps: Vec<OrbitStep<N>>,
    /// `dP^p/dx`, the product of the steps' from the variational equations.
    jacobian: Option<DMatrix<f64>>,
}

/// [`Stride`] from `x`, with its Jacobian when `jacobian` is set.
fn stride<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    x: &DVector<f64>,
    period_steps: usize,
    config: &PassiveConfig,
    jacobian: bool,
) -> Result<Stride<N>, PassiveError>
where
    R: Robot<N, M, NE>,
{
    let mut x = x.clone();
    let mut steps = Vec::with_capacity(period_steps);
    let mut product = jacobian.then(|| DMatrix::identity(2 * N, 2 * N));
    for k in 0..period_steps.max(1) {
        let at_step = |outcome| PassiveError::Step { step: k, outcome };
        let (next, record) = match product.as_mut() {
            None => passive_step(robot, &x, config).map_err(|e| match e {
                PassiveError::Step { outcome, .. } => at_step(outcome),
                other => other,
            })?,
            Some(product) => {
                let start = checked_state(&x)?;
                let derivatives = start_derivatives(robot, &ZeroTorque, (&start.0, &start.1), &config.simulation).map_err(|e| match e {
                    DerivativeError::Step(outcome) => at_step(outcome),
                    other => PassiveError::Derivatives(other),
                })?;
                *product = StepDerivatives::<N>::with_respect_to_start(&derivatives.post_impact) * &*product;
                orbit_step(robot, start, &derivatives.record)
            }
        };
        steps.push(record);
        x = next;
    }
    Ok(Stride { next: x, steps, jacobian: product })
}

/// `P^p(x)` and the records of its `p` steps.
pub fn stride_map<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    x: &DVector<f64>,
    period_steps: usize,
    config: &PassiveConfig,
) -> Result<(DVector<f64>, Vec<OrbitStep<N>>), PassiveError>
where
    R: Robot<N, M, NE>,
{
    stride(robot, x, period_steps, config, false).map(|stride| (stride.next, stride.steps))
}

/// `dP^p/dx` at `x`, by the configuration's method.
fn stride_jacobian<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    x: &DVector<f64>,
    period_steps: usize,
    config: &PassiveConfig,
) -> Result<DMatrix<f64>, PassiveError>
where
    R: Robot<N, M, NE>,
{
    match config.jacobian {
        JacobianMethod::Exact => Ok(stride(robot, x, period_steps, config, true)?.jacobian.expect("asked for")),
        JacobianMethod::CentralDifferences(step) => {
            let map = |x: &DVector<f64>| stride_map(robot, x, period_steps, config).map(|(next, steps)| (next, steps[0].duration));
            difference_jacobian(&map, x, step)
        }
    }
}

/// The passive gait of period `period_steps` nearest `guess` (a post-impact `[q; dq]`), by
/// Newton's method on `P^p(x) - x` (the Jacobian by the configuration's method) and a backtracking line
/// search on the residual. The slope is the robot's ([`crate::ground::OnSlope`]).
pub fn passive_gait<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    guess: &DVector<f64>,
    period_steps: usize,
    config: &PassiveConfig,
) -> Result<PassiveGait<N>, PassiveError>
where
    R: Robot<N, M, NE>,
{
    let gravity_along = robot.gravity_in_ground_frame()[0];
    if gravity_along <= 0.0 {
        return Err(PassiveError::NotDownhill { gravity_along });
    }
    let p = period_steps.max(1);
    let mut x = guess.clone();
    let (mut image, mut steps) = stride_map(robot, &x, p, config)?;
    let mut residual = (&image - &x).norm();
    let mut iterations = 0;
    let mut jacobian = stride_jacobian(robot, &x, p, config)?;
    while residual > config.tolerance {
        if iterations >= config.max_iterations {
            return Err(PassiveError::NotConverged { residual, iterations });
        }
        let shifted = &jacobian - DMatrix::identity(2 * N, 2 * N);
        let step = shifted.lu().solve(&(&x - &image)).ok_or(PassiveError::NotConverged { residual, iterations })?;
        iterations += 1;
        // Backtrack while the full step leaves the gait's domain or raises the residual.
        let mut fraction = 1.0;
        let accepted = loop {
            let trial = &x + &step * fraction;
            match stride_map(robot, &trial, p, config) {
                Ok((next, trial_steps)) if (&next - &trial).norm() < residual || fraction < 1.0 / 64.0 => {
                    break Some((trial, next, trial_steps));
                }
                _ if fraction < 1.0 / 64.0 => break None,
                _ => fraction *= 0.5,
            }
        };
        let Some((trial, next, trial_steps)) = accepted else {
            return Err(PassiveError::NotConverged { residual, iterations });
        };
        (x, image, steps) = (trial, next, trial_steps);
        residual = (&image - &x).norm();
        if !residual.is_finite() {
            return Err(PassiveError::NotConverged { residual, iterations });
        }
        jacobian = stride_jacobian(robot, &x, p, config)?;
    }
    let eigenvalues = eigenvalues(&jacobian).ok_or(PassiveError::Eigenvalues)?;
    Ok(PassiveGait { steps, residual, iterations, jacobian, eigenvalues })
}

/// `[q; dq]` as one vector.
pub fn state_vector<const N: usize>(q: &SVector<f64, N>, dq: &SVector<f64, N>) -> DVector<f64> {
    let x = state(q, dq);
    DVector::from_column_slice(x.as_slice())
}

/// How the period-one passive gait `gait` of `level` (the robot on level ground) on ground of
/// slope `slope` moves per radian more slope: exact, by the implicit function theorem
/// ([`crate::variational::fixed_point_sensitivity`]). `None` for a gait of a longer period.
pub fn slope_sensitivity<R, const N: usize, const M: usize, const NE: usize>(
    level: &R,
    slope: f64,
    gait: &PassiveGait<N>,
    config: &PassiveConfig,
) -> Option<Result<crate::variational::FixedPointSensitivity, DerivativeError>>
where
    R: Robot<N, M, NE>,
{
    if gait.period_steps() != 1 {
        return None;
    }
    let sensitivity = || {
        let (q, dq) = gait.fixed_point();
        let (sloped, differentiated) = (crate::OnSlope::new(level, slope)?, crate::OnSlope::differentiated(level, slope, 0)?);
        crate::variational::fixed_point_sensitivity((&sloped, &ZeroTorque), (&differentiated, &ZeroTorque), (&q, &dq), &config.simulation)
    };
    Some(sensitivity())
}
