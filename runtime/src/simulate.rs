//! The hybrid walking system (paper eq. 39): swing-phase flow, the guard where the swing foot
//! strikes the ground ahead of the stance foot, and the impact map with the leg swap.

mod config;
mod outcome;

pub use config::SimConfig;
pub use outcome::{Fall, Outcome};

use crate::{Real, Robot};
use crate::controller::{ControlError, Controller};
use crate::dynamics::{DynamicsError, forward_dynamics};
use crate::impact::impact_map;
use crate::ode::{DormandPrince, OdeError, OdeSystem, Stats, locate_root};
use nalgebra::{SMatrix, SVector, Vector2};

/// `[q dq]`, the state as an `N x 2` matrix.
pub type State<const N: usize> = SMatrix<f64, N, 2>;

/// Packs `(q, dq)` into a [`State`].
pub fn state<const N: usize>(q: &SVector<f64, N>, dq: &SVector<f64, N>) -> State<N> {
    State::from_columns(&[*q, *dq])
}

/// `(q, dq)` of a [`State`].
pub fn split<const N: usize>(x: &State<N>) -> (SVector<f64, N>, SVector<f64, N>) {
    (x.column(0).into_owned(), x.column(1).into_owned())
}

/// One sample of the dense trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<const N: usize, const M: usize> {
    /// Time (s).
    pub t: f64,
    /// Coordinates.
    pub q: SVector<f64, N>,
    /// Velocities.
    pub dq: SVector<f64, N>,
    /// Torques.
    pub u: SVector<f64, M>,
    /// Ground reaction force on the stance foot `[tangential, normal]` (N).
    pub ground_force: Vector2<f64>,
    /// Index of the step the sample belongs to (0 before the first impact).
    pub step: usize,
}

/// One completed step: the swing phase that ended in an impact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord<const N: usize> {
    /// When the swing phase began (s).
    pub t_start: f64,
    /// When the swing foot struck the ground (s).
    pub t_impact: f64,
    /// Coordinates just before impact.
    pub q_minus: SVector<f64, N>,
    /// Velocities just before impact.
    pub dq_minus: SVector<f64, N>,
    /// Coordinates just after impact and the leg swap.
    pub q_plus: SVector<f64, N>,
    /// Velocities just after impact and the leg swap.
    pub dq_plus: SVector<f64, N>,
    /// Impulse of the ground on the swing foot `[tangential, normal]` (N s).
    pub impulse: Vector2<f64>,
    /// Horizontal distance from the stance foot to the swing foot at impact (m).
    pub step_length: f64,
}

/// What [`simulate`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation<const N: usize, const M: usize> {
    /// Dense samples, as many as [`SimConfig::max_samples`] at most.
    pub samples: Vec<Sample<N, M>>,
    /// Every completed step, in order.
    pub steps: Vec<StepRecord<N>>,
    /// How the run ended.
    pub outcome: Outcome,
    /// Time reached (s).
    pub t_end: f64,
    /// State at `t_end` (after the last impact's swap if the run ended on one).
    pub final_state: State<N>,
    /// Integrator counters.
    pub stats: Stats,
}

/// Why the swing-phase flow failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlowError {
    /// The controller failed.
    #[error(transparent)]
    Control(ControlError),
    /// The dynamics failed.
    #[error(transparent)]
    Dynamics(DynamicsError),
}

/// The closed-loop swing-phase flow `x' = f(x) + g(x) u(x)` (paper eqs. 22-24) as an ODE on
/// the state `[q dq]`.
pub struct SwingPhase<'a, R, C, const N: usize, const M: usize, const NE: usize> {
    robot: &'a R,
    controller: &'a C,
}

impl<'a, R, C, const N: usize, const M: usize, const NE: usize> SwingPhase<'a, R, C, N, M, NE> {
    /// The flow of `robot` under `controller`.
    pub fn new(robot: &'a R, controller: &'a C) -> Self {
        Self { robot, controller }
    }
}

impl<R, C, const N: usize, const M: usize, const NE: usize> OdeSystem<N, 2> for SwingPhase<'_, R, C, N, M, NE>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M>,
{
    type Error = FlowError;

    fn derivative(&mut self, t: f64, x: &State<N>) -> Result<State<N>, FlowError> {
        let (q, dq) = split(x);
        if let Some(closed_loop) = self.controller.torque_and_acceleration(t, &q, &dq) {
            let (_, ddq) = closed_loop.map_err(FlowError::Control)?;
            return Ok(state(&dq, &ddq));
        }
        let u = self.controller.torque(t, &q, &dq).map_err(FlowError::Control)?;
        let ddq = forward_dynamics(self.robot, &q, &dq, &u).map_err(FlowError::Dynamics)?;
        Ok(state(&dq, &ddq))
    }
}

/// Ground reaction force on the stance foot: `F = M (a_com + g e_y)`.
pub fn ground_force<R, T: Real, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    q: &SVector<T, N>,
    dq: &SVector<T, N>,
    ddq: &SVector<T, N>,
) -> Vector2<T>
where
    R: Robot<N, M, NE> + ?Sized,
{
    let acceleration = robot.center_of_mass_jacobian(q) * ddq + robot.center_of_mass_bias(q, dq);
    (acceleration + Vector2::new(T::zero(), T::from(robot.gravity()))) * T::from(robot.total_mass())
}

/// Total energy `K + V`.
pub fn energy<R, const N: usize, const M: usize, const NE: usize>(robot: &R, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> f64
where
    R: Robot<N, M, NE> + ?Sized,
{
    robot.kinetic_energy(q, dq) + robot.potential_energy(q)
}

/// Runs the hybrid system from `(q0, dq0)` until one of the limits in `config` or a failure.
pub fn simulate<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    q0: &SVector<f64, N>,
    dq0: &SVector<f64, N>,
    config: &SimConfig,
) -> Simulation<N, M>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M>,
{
    Simulator::<R, C, N, M, NE>::new(robot, controller, config).run(state(q0, dq0))
}

struct Simulator<'a, R, C, const N: usize, const M: usize, const NE: usize> {
    flow: SwingPhase<'a, R, C, N, M, NE>,
    config: &'a SimConfig,
    samples: Vec<Sample<N, M>>,
    steps: Vec<StepRecord<N>>,
    /// Index of the next grid sample (its time is `index * interval`).
    next_sample: usize,
}

impl<'a, R, C, const N: usize, const M: usize, const NE: usize> Simulator<'a, R, C, N, M, NE>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M>,
{
    fn new(robot: &'a R, controller: &'a C, config: &'a SimConfig) -> Self {
        let capacity = if config.sample_interval.is_some() { config.max_samples.min(1 << 20) } else { 0 };
        Self { flow: SwingPhase::new(robot, controller), config, samples: Vec::with_capacity(capacity), steps: Vec::new(), next_sample: 0 }
    }

    fn robot(&self) -> &'a R {
        self.flow.robot
    }

    fn finish(self, outcome: Outcome, t_end: f64, final_state: State<N>, stats: Stats) -> Simulation<N, M> {
        Simulation { samples: self.samples, steps: self.steps, outcome, t_end, final_state, stats }
    }

    fn flow_outcome(t: f64, error: OdeError<FlowError>) -> Outcome {
        match error {
            OdeError::System { t, error: FlowError::Control(error) } => Outcome::ControllerFailed { t, error },
            OdeError::System { t, error: FlowError::Dynamics(DynamicsError::NonFinite { .. }) } => Outcome::NonFinite { t },
            OdeError::System { t, error: FlowError::Dynamics(error) } => Outcome::DynamicsFailed { t, error },
            OdeError::NonFinite { t } => Outcome::NonFinite { t },
            OdeError::StepTooSmall { h, .. } => Outcome::IntegratorStalled { t, h },
        }
    }

    /// Swing-foot height and whether the foot is far enough ahead of the stance foot.
    fn guard(&self, x: &State<N>) -> (f64, bool) {
        let p = self.robot().swing_foot(&x.column(0).into_owned());
        (p[1], p[0] > self.config.min_step_length)
    }

    fn run(mut self, x0: State<N>) -> Simulation<N, M> {
        let config = self.config;
        if !x0.iter().all(|v| v.is_finite()) {
            return self.finish(Outcome::NonFinite { t: 0.0 }, 0.0, x0, Stats::default());
        }
        let mut ode = match DormandPrince::new(&mut self.flow, 0.0, x0, config.integrator) {
            Ok(ode) => ode,
            Err(e) => return self.finish(Self::flow_outcome(0.0, e), 0.0, x0, Stats::default()),
        };
        let mut t_start = 0.0;
        let mut armed = self.guard(&x0).0 > config.rearm_height;
        self.sample_up_to(&ode, 0.0, true);
        loop {
            if ode.t() >= config.duration {
                return self.finish(Outcome::TimeLimit { t: ode.t() }, ode.t(), *ode.x(), ode.stats());
            }
            let t0 = ode.t();
            if let Err(e) = ode.step(&mut self.flow, config.duration) {
                let stats = ode.stats();
                return self.finish(Self::flow_outcome(t0, e), t0, *ode.x(), stats);
            }
            let t1 = ode.t();
            if config.impacts {
                if let Some(t_hit) = self.crossing(&ode, t0, t1, armed) {
                    self.sample_up_to(&ode, t_hit, true);
                    let x_minus = ode.dense(t_hit);
                    if let Some(fall) = self.fall(&x_minus, None) {
                        return self.finish(Outcome::Fell { t: t_hit, reason: fall }, t_hit, x_minus, ode.stats());
                    }
                    let (q_minus, dq_minus) = split(&x_minus);
                    let impact = match impact_map(self.robot(), &q_minus, &dq_minus, config.friction) {
                        Ok(impact) => impact,
                        Err(error) => return self.finish(Outcome::ImpactFailed { t: t_hit, error }, t_hit, x_minus, ode.stats()),
                    };
                    let step_length = self.robot().swing_foot(&q_minus)[0];
                    self.steps.push(StepRecord {
                        t_start,
                        t_impact: t_hit,
                        q_minus,
                        dq_minus,
                        q_plus: impact.q_plus,
                        dq_plus: impact.dq_plus,
                        impulse: impact.impulse,
                        step_length,
                    });
                    let x_plus = state(&impact.q_plus, &impact.dq_plus);
                    if let Err(reason) = impact.validity {
                        return self.finish(Outcome::InvalidImpact { t: t_hit, reason }, t_hit, x_plus, ode.stats());
                    }
                    if self.steps.len() >= config.max_steps {
                        let steps = self.steps.len();
                        return self.finish(Outcome::StepLimit { steps }, t_hit, x_plus, ode.stats());
                    }
                    if let Err(e) = ode.restart(&mut self.flow, t_hit, x_plus) {
                        let stats = ode.stats();
                        return self.finish(Self::flow_outcome(t_hit, e), t_hit, x_plus, stats);
                    }
                    t_start = t_hit;
                    armed = false;
                    self.sample_up_to(&ode, t_hit, true);
                    continue;
                }
                let (x, f) = (*ode.x(), *ode.derivative());
                if let Some(fall) = self.fall(&x, Some(&f)) {
                    self.sample_up_to(&ode, t1, false);
                    return self.finish(Outcome::Fell { t: t1, reason: fall }, t1, *ode.x(), ode.stats());
                }
                armed |= self.guard(ode.x()).0 > config.rearm_height;
            }
            self.sample_up_to(&ode, t1, false);
        }
    }

    /// The first time in `(t0, t1]` at which the swing foot comes down through the ground
    /// ahead of the stance foot, located on the dense output. The step is also probed inside,
    /// so that a foot that dips through the ground and back within one step is not missed.
    fn crossing(&self, ode: &DormandPrince<N, 2>, t0: f64, t1: f64, armed: bool) -> Option<f64> {
        const PROBES: usize = 4;
        let mut was_armed = armed;
        let (mut ta, mut ga) = (t0, self.guard(&ode.dense(t0)).0);
        for k in 1..=PROBES {
            let tb = if k == PROBES { t1 } else { t0 + (t1 - t0) * k as f64 / PROBES as f64 };
            let (gb, _) = self.guard(&ode.dense(tb));
            if was_armed && ga > 0.0 && gb <= 0.0 {
                let height = |t: f64| self.guard(&ode.dense(t)).0;
                let t_hit = locate_root(height, ta, tb, ga, gb);
                if self.guard(&ode.dense(t_hit)).1 {
                    return Some(t_hit);
                }
            }
            was_armed |= gb > self.config.rearm_height;
            (ta, ga) = (tb, gb);
        }
        None
    }

    /// A fall at state `x`; `derivative` is the flow there when the integrator already has it
    /// (the end of an accepted step), so that the check costs no extra evaluation.
    fn fall(&mut self, x: &State<N>, derivative: Option<&State<N>>) -> Option<Fall> {
        let (q, dq) = split(x);
        let height = self.robot().hip_position(&q)[1];
        if height < self.config.min_hip_height {
            return Some(Fall::HipTooLow { height });
        }
        let ddq: SVector<f64, N> = match derivative {
            Some(f) => f.column(1).into_owned(),
            None => self.flow.derivative(0.0, x).ok()?.column(1).into_owned(),
        };
        let force = ground_force(self.robot(), &q, &dq, &ddq)[1];
        (force < self.config.min_normal_force).then_some(Fall::NormalForceLost { force })
    }

    /// Records the grid samples with `t <= until`, and with `at_boundary` one at exactly
    /// `until` too (both sides of an impact), unless that one is already there.
    fn sample_up_to(&mut self, ode: &DormandPrince<N, 2>, until: f64, at_boundary: bool) {
        let Some(interval) = self.config.sample_interval else { return };
        loop {
            let t = self.next_sample as f64 * interval;
            if self.samples.len() >= self.config.max_samples || t > until {
                break;
            }
            self.push_sample(ode, t);
            self.next_sample += 1;
        }
        let step = self.steps.len();
        let present = self.samples.last().is_some_and(|s| s.t == until && s.step == step);
        if at_boundary && !present && self.samples.len() < self.config.max_samples {
            self.push_sample(ode, until);
        }
    }

    fn push_sample(&mut self, ode: &DormandPrince<N, 2>, t: f64) {
        let x = if t >= ode.t() { *ode.x() } else { ode.dense(t.max(ode.step_start())) };
        let (q, dq) = split(&x);
        let u = self.flow.controller.torque(t, &q, &dq).unwrap_or_else(|_| SVector::repeat(f64::NAN));
        let ground = forward_dynamics(self.robot(), &q, &dq, &u)
            .map(|ddq| ground_force(self.robot(), &q, &dq, &ddq))
            .unwrap_or_else(|_| Vector2::repeat(f64::NAN));
        self.samples.push(Sample { t, q, dq, u, ground_force: ground, step: self.steps.len() });
    }
}
