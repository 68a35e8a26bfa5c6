//! Push recovery: the largest horizontal impulse at a point of the robot, applied at a phase of
//! the step, that the gait survives.

use super::FixedPoint;
use super::basin::{BasinConfig, Verdict, classify, step_config};
use crate::scalar::{Jet, derivatives, seeded};
use crate::simulate::{Outcome, SimConfig, simulate};
use crate::{Controller, Robot};
use nalgebra::{SMatrix, SVector, Vector2};

/// The Jacobian `dp/dq` (ground frame) of the point that is pushed, at `q`.
pub type PointJacobian<'a, const N: usize> = dyn Fn(&SVector<f64, N>) -> SMatrix<f64, 2, N> + Sync + 'a;

/// The hip's Jacobian (the centre of mass's for a model that names no hip), exact by jets.
pub fn hip_jacobian<R, const N: usize, const M: usize, const NE: usize>(robot: &R, q: &SVector<f64, N>) -> SMatrix<f64, 2, N>
where
    R: Robot<N, M, NE> + ?Sized,
{
    let jets = SVector::<Jet<N>, N>::from_fn(|i, _| seeded(q[i], Some(i)));
    let p = robot.hip_position(&jets);
    SMatrix::<f64, 2, N>::from_fn(|r, c| derivatives(&p[r])[c])
}

/// Why the ground cannot hold the stance foot through an impulse.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FootLoss {
    /// The ground would have to pull the foot down: it lifts off.
    #[error("the stance foot lifts off (the ground's impulse would be {normal} N s, pulling)")]
    LiftOff {
        /// The normal impulse the pinned foot would need (N s, negative).
        normal: f64,
    },
    /// The impulse needs more friction than the ground offers: the foot slips.
    #[error("the stance foot slips (the impulse needs friction ratio {ratio}, more than mu = {mu})")]
    Slip {
        /// `|tangential| / normal` of the ground's impulse.
        ratio: f64,
        /// The friction coefficient.
        mu: f64,
    },
}

/// The velocities just after an impulse `impulse` (N s, ground frame) at the point whose
/// Jacobian at `q` is `jacobian`, with the stance foot held: `D (dq+ - dq-) = J^T P`. The
/// ground's impulse on the foot, `M J_com (dq+ - dq-) - P` by the balance of linear momentum,
/// must push and lie inside the friction cone; else the foot does not stay put.
pub fn apply_impulse<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    q: &SVector<f64, N>,
    dq: &SVector<f64, N>,
    jacobian: &SMatrix<f64, 2, N>,
    impulse: &Vector2<f64>,
    mu: f64,
) -> Result<SVector<f64, N>, FootLoss>
where
    R: Robot<N, M, NE> + ?Sized,
{
    let generalized = jacobian.transpose() * impulse;
    // D is positive definite at every configuration of a physical model.
    let change = robot.mass_matrix(q).cholesky().map_or_else(|| SVector::repeat(f64::NAN), |c| c.solve(&generalized));
    let ground = robot.center_of_mass_jacobian(q) * change * robot.total_mass() - impulse;
    if impulse.norm() > 0.0 {
        // Relative to the push, so that round-off of a push along the leg does not count.
        let scale = impulse.norm() * 1e-12;
        if ground[1].is_nan() || ground[1] < -scale {
            return Err(FootLoss::LiftOff { normal: ground[1] });
        }
        let ratio = ground[0].abs() / ground[1].max(0.0);
        if ground[0].abs() > scale && (ratio.is_nan() || ratio > mu) {
            return Err(FootLoss::Slip { ratio, mu });
        }
    }
    Ok(dq + change)
}

/// The world's horizontal, forward (the direction of walking), in the ground frame of a robot
/// whose gravity points along `gravity`.
pub fn horizontal(gravity: &Vector2<f64>) -> Vector2<f64> {
    let down = gravity.normalize();
    Vector2::new(-down[1], down[0])
}

/// How a push trial ended.
#[derive(Debug, Clone, PartialEq)]
pub enum PushVerdict {
    /// The robot walked back to the gait.
    Recovered {
        /// Steps after the pushed one until it converged.
        steps: usize,
    },
    /// The ground could not hold the stance foot through the impulse.
    FootLost(FootLoss),
    /// The pushed step did not end in a valid impact.
    PushedStepFailed(Outcome),
    /// A later step failed, or it did not converge in the steps allowed.
    NotRecovered(Verdict),
}

impl PushVerdict {
    /// Whether the gait survived the push.
    pub fn survived(&self) -> bool {
        matches!(self, Self::Recovered { .. })
    }

    /// A short machine-readable name.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Recovered { .. } => "recovered",
            Self::FootLost(FootLoss::LiftOff { .. }) => "lift_off",
            Self::FootLost(FootLoss::Slip { .. }) => "slip",
            Self::PushedStepFailed(outcome) | Self::NotRecovered(Verdict::Failed { outcome, .. }) => outcome.kind(),
            Self::NotRecovered(Verdict::Neither { .. }) => "neither",
            Self::NotRecovered(Verdict::Converged { .. }) => "recovered",
        }
    }
}

/// How pushes are searched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PushConfig {
    /// Steps after the pushed one in which the robot must converge (and the tolerance and
    /// simulation of each, as for the basin).
    pub recovery: BasinConfig,
    /// The largest impulse tried (N s).
    pub max_impulse: f64,
    /// The bisection stops when the bracket is this narrow (N s).
    pub resolution: f64,
}

impl PushConfig {
    /// 20 recovery steps; impulses up to a change of 2 m/s of the whole robot's momentum,
    /// resolved to 1 mm/s of it.
    pub fn for_mass(total_mass: f64) -> Self {
        Self { recovery: BasinConfig { steps: 20, ..BasinConfig::default() }, max_impulse: 2.0 * total_mass, resolution: 1e-3 * total_mass }
    }
}

/// The largest impulse survived at one phase in one direction.
#[derive(Debug, Clone, PartialEq)]
pub struct PushLimit {
    /// The fraction of the nominal step's duration at which the impulse is applied.
    pub phase: f64,
    /// `+1` forward (the direction of walking), `-1` backward.
    pub direction: f64,
    /// The largest impulse survived (N s): the lower end of the final bracket.
    pub survived: f64,
    /// The smallest impulse found to fail (N s), and how it failed; `None` when every impulse
    /// up to the maximum survived.
    pub failed: Option<(f64, PushVerdict)>,
    /// Trials run.
    pub trials: usize,
}

/// Why pushes cannot be searched.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PushError {
    /// The nominal step from the fixed point does not end in a valid impact.
    #[error("the gait's own step from its fixed point does not end in a valid impact: {0}")]
    NominalStep(Outcome),
    /// The gait does not come back to its fixed point even without a push.
    #[error("the gait does not converge to its fixed point even without a push ({0:?})")]
    UnpushedFails(Verdict),
    /// A phase outside [0, 1).
    #[error("push phases must lie in [0, 1), got {0}")]
    Phase(f64),
    /// A bad search setting.
    #[error("the largest impulse and the resolution must be positive and finite, got {max_impulse} and {resolution} N s")]
    Search {
        /// The largest impulse (N s).
        max_impulse: f64,
        /// The resolution (N s).
        resolution: f64,
    },
}

/// The states of the nominal step at given phases, computed once and pushed many times.
pub struct PushSetup<const N: usize> {
    /// The phases pushed (fractions of the step's duration).
    pub phases: Vec<f64>,
    /// The nominal step's duration (s).
    pub step_duration: f64,
    /// `(q, dq)` at each phase.
    pub states: Vec<(SVector<f64, N>, SVector<f64, N>)>,
}

/// The nominal step's states at `phases` (fractions of its duration).
pub fn push_setup<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    fixed_point: &FixedPoint<N>,
    phases: &[f64],
    config: &PushConfig,
) -> Result<PushSetup<N>, PushError>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    if let Some(&bad) = phases.iter().find(|p| !(0.0..1.0).contains(*p)) {
        return Err(PushError::Phase(bad));
    }
    if !(config.max_impulse > 0.0 && config.max_impulse.is_finite() && config.resolution > 0.0 && config.resolution.is_finite()) {
        return Err(PushError::Search { max_impulse: config.max_impulse, resolution: config.resolution });
    }
    let simulation = step_config(robot, fixed_point, &config.recovery);
    let (q0, dq0) = &fixed_point.post_impact;
    let nominal = simulate(robot, controller, q0, dq0, &simulation);
    let (Outcome::StepLimit { .. }, Some(step)) = (&nominal.outcome, nominal.steps.first()) else {
        return Err(PushError::NominalStep(nominal.outcome));
    };
    let step_duration = step.t_impact - step.t_start;
    match classify(robot, controller, q0, dq0, fixed_point, &config.recovery) {
        Verdict::Converged { .. } => {}
        other => return Err(PushError::UnpushedFails(other)),
    }
    let states = phases
        .iter()
        .map(|&phase| {
            if phase == 0.0 {
                return Ok((*q0, *dq0));
            }
            let part = simulate(robot, controller, q0, dq0, &SimConfig { duration: phase * step_duration, ..simulation });
            match part.outcome {
                Outcome::TimeLimit { .. } => Ok(crate::simulate::split(&part.final_state)),
                other => Err(PushError::NominalStep(other)),
            }
        })
        .collect::<Result<_, _>>()?;
    Ok(PushSetup { phases: phases.to_vec(), step_duration, states })
}

/// Pushes the state `(q, dq)` of the nominal step with `impulse` (N s, ground frame) at the
/// point of `jacobian`, finishes that step and walks on.
#[allow(clippy::too_many_arguments)]
pub fn push_trial<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    fixed_point: &FixedPoint<N>,
    (q, dq): &(SVector<f64, N>, SVector<f64, N>),
    jacobian: &PointJacobian<'_, N>,
    impulse: &Vector2<f64>,
    config: &PushConfig,
) -> PushVerdict
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let simulation = step_config(robot, fixed_point, &config.recovery);
    let dq_pushed = match apply_impulse(robot, q, dq, &jacobian(q), impulse, simulation.friction) {
        Ok(v) => v,
        Err(loss) => return PushVerdict::FootLost(loss),
    };
    let pushed = simulate(robot, controller, q, &dq_pushed, &simulation);
    let (Outcome::StepLimit { .. }, Some(step)) = (&pushed.outcome, pushed.steps.first()) else {
        return PushVerdict::PushedStepFailed(pushed.outcome);
    };
    match classify(robot, controller, &step.q_plus, &step.dq_plus, fixed_point, &config.recovery) {
        Verdict::Converged { steps } => PushVerdict::Recovered { steps },
        other => PushVerdict::NotRecovered(other),
    }
}

/// The largest horizontal impulse survived, for each of `units`: unit `2k` pushes forward at
/// phase `k` of `setup`, unit `2k + 1` backward (`0..2 * phases` is every one). Doubling from
/// `max_impulse / 64` to the first failure, then bisection to `resolution`. It assumes survival
/// is monotone in the impulse's size (islands of survival beyond the first failure are not
/// searched). Shared among the cores; deterministic; a unit past the phases is skipped.
pub fn push_limits<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    fixed_point: &FixedPoint<N>,
    setup: &PushSetup<N>,
    jacobian: &PointJacobian<'_, N>,
    config: &PushConfig,
    units: &[usize],
) -> Vec<PushLimit>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let forward = horizontal(&robot.gravity_in_ground_frame());
    let units: Vec<usize> = units.iter().copied().filter(|u| u / 2 < setup.phases.len()).collect();
    crate::parallel::map_indices(units.len(), |i| {
        let unit = units[i];
        let (k, direction) = (unit / 2, if unit % 2 == 0 { 1.0 } else { -1.0 });
        let trial =
            |size: f64| push_trial(robot, controller, fixed_point, &setup.states[k], jacobian, &(forward * (direction * size)), config);
        let (mut lo, mut hi, mut trials) = (0.0, config.max_impulse / 64.0, 0);
        let mut failed = None;
        loop {
            trials += 1;
            let verdict = trial(hi);
            if !verdict.survived() {
                failed = Some((hi, verdict));
                break;
            }
            lo = hi;
            if hi >= config.max_impulse {
                break;
            }
            hi = (2.0 * hi).min(config.max_impulse);
        }
        if let Some((mut bad, mut how)) = failed {
            while bad - lo > config.resolution {
                let mid = 0.5 * (lo + bad);
                trials += 1;
                let verdict = trial(mid);
                if verdict.survived() {
                    lo = mid;
                } else {
                    (bad, how) = (mid, verdict);
                }
            }
            failed = Some((bad, how));
        }
        PushLimit { phase: setup.phases[k], direction, survived: lo, failed, trials }
    })
}
