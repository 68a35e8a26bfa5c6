//! The hybrid walking system (paper eq. 39): swing-phase flow, the guard where the swing foot
//! strikes the ground ahead of the stance foot, and the impact map with the leg swap.

mod config;
mod guard;
mod outcome;
mod perturb;

pub use config::{HipFloor, SimConfig};
pub use outcome::{Fall, Outcome};
pub use perturb::{Change, Peaks, Perturbation, distance_to_fixed_point, observed_contraction, peaks, perturb};

use crate::controller::{ControlError, Controller};
use crate::dynamics::{DynamicsError, forward_dynamics};
use crate::ground::{FlatGround, Terrain};
use crate::impact::impact_map;
use crate::ode::{DormandPrince, OdeError, OdeSystem, Stats, locate_root};
use crate::{Real, Robot};
use guard::GuardJet;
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
    /// Distance along the ground from the stance foot to the swing foot at impact (m).
    pub step_length: f64,
    /// Height of the landing above the stance foot, the terrain's `h_k` (m).
    pub step_height: f64,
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

impl<R, C, T: Real, const N: usize, const M: usize, const NE: usize> OdeSystem<N, 2, T> for SwingPhase<'_, R, C, N, M, NE>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    type Error = FlowError;

    /// On `f64` the controller's `f64` law (a controller need have no other); on jets its law
    /// on any scalar, which carries the closed loop's derivatives.
    fn derivative(&mut self, t: f64, x: &SMatrix<T, N, 2>) -> Result<SMatrix<T, N, 2>, FlowError> {
        let (q, dq) = (x.column(0).into_owned(), x.column(1).into_owned());
        if T::DIRECTIONS == 0 {
            let (q, dq) = (q.map(|v| v.value()), dq.map(|v| v.value()));
            let ddq = match self.controller.torque_and_acceleration(t, &q, &dq) {
                Some(closed_loop) => closed_loop.map_err(FlowError::Control)?.1,
                None => {
                    let u = self.controller.torque(t, &q, &dq).map_err(FlowError::Control)?;
                    forward_dynamics(self.robot, &q, &dq, &u).map_err(FlowError::Dynamics)?
                }
            };
            return Ok(SMatrix::from_columns(&[dq.map(T::from), ddq.map(T::from)]));
        }
        if let Some(closed_loop) = self.controller.torque_and_acceleration_on(t, &q, &dq) {
            let (_, ddq) = closed_loop.map_err(FlowError::Control)?;
            return Ok(SMatrix::from_columns(&[dq, ddq]));
        }
        let u = self
            .controller
            .torque_on(t, &q, &dq)
            .ok_or(FlowError::Control(ControlError::NotDifferentiable))?
            .map_err(FlowError::Control)?;
        let ddq = forward_dynamics(self.robot, &q, &dq, &u).map_err(FlowError::Dynamics)?;
        Ok(SMatrix::from_columns(&[dq, ddq]))
    }
}

/// The values of a state of any scalar.
fn values<T: Real, const N: usize>(x: &SMatrix<T, N, 2>) -> State<N> {
    x.map(|v| v.value())
}

/// Ground reaction force on the stance foot, `[tangential, normal]` to the ground:
/// `F = M (a_com - g)` with `g` the gravity vector in the ground frame.
pub fn ground_force<R, T: Real, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    q: &SVector<T, N>,
    dq: &SVector<T, N>,
    ddq: &SVector<T, N>,
) -> Vector2<T>
where
    R: Robot<N, M, NE> + ?Sized,
{
    contact_force(robot, &(robot.center_of_mass_jacobian(q) * ddq + robot.center_of_mass_bias(q, dq)))
}

/// The ground's force on the stance foot that gives the centre of mass `acceleration`.
fn contact_force<R, T: Real, const N: usize, const M: usize, const NE: usize>(robot: &R, acceleration: &Vector2<T>) -> Vector2<T>
where
    R: Robot<N, M, NE> + ?Sized,
{
    (acceleration - robot.gravity_in_ground_frame().map(T::from)) * T::from(robot.total_mass())
}

/// What the checks after an integration step see at its end.
struct StepEnd {
    guard: GuardJet,
    hip_height: f64,
    normal_force: f64,
}

/// Total energy `K + V`.
pub fn energy<R, const N: usize, const M: usize, const NE: usize>(robot: &R, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> f64
where
    R: Robot<N, M, NE> + ?Sized,
{
    robot.kinetic_energy(q, dq) + robot.potential_energy(q)
}

/// Runs the hybrid system on level ground from `(q0, dq0)` until one of the limits in
/// `config` or a failure.
pub fn simulate<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    q0: &SVector<f64, N>,
    dq0: &SVector<f64, N>,
    config: &SimConfig,
) -> Simulation<N, M>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    simulate_on(robot, controller, q0, dq0, config, &FlatGround)
}

/// [`simulate`] over `terrain`: step `k` ends when the swing foot comes down through the
/// height `terrain.step_height(k)` above the stance foot (the slope is the robot's, see
/// [`crate::ground::OnSlope`]).
pub fn simulate_on<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    q0: &SVector<f64, N>,
    dq0: &SVector<f64, N>,
    config: &SimConfig,
    terrain: &dyn Terrain,
) -> Simulation<N, M>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    Simulator::<R, C, N, M, NE, f64>::new(robot, controller, config, terrain).run(state(q0, dq0)).0
}

/// [`simulate_on`] from a state of any scalar, with the last impact's pre-impact state in
/// that scalar: on jets, a simulation whose values choose its steps and its impacts and whose
/// derivatives follow them (what [`crate::variational`] differentiates). The records are the
/// values'; samples are taken only if `config` asks.
pub(crate) fn simulate_carrying<R, C, T: Real, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    x0: SMatrix<T, N, 2>,
    config: &SimConfig,
    terrain: &dyn Terrain,
) -> (Simulation<N, M>, Option<SMatrix<T, N, 2>>)
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    Simulator::<R, C, N, M, NE, T>::new(robot, controller, config, terrain).run(x0)
}

struct Simulator<'a, R, C, const N: usize, const M: usize, const NE: usize, T> {
    flow: SwingPhase<'a, R, C, N, M, NE>,
    /// The state just before the last impact, in the simulation's scalar.
    pre_impact: Option<SMatrix<T, N, 2>>,
    config: &'a SimConfig,
    terrain: &'a dyn Terrain,
    /// The current step's landing height above the stance foot (m).
    landing_height: f64,
    /// The guard at the end of the last accepted step, when no impact or restart came after
    /// it: the start of the next step's interpolant.
    probe_start: Option<GuardJet>,
    samples: Vec<Sample<N, M>>,
    steps: Vec<StepRecord<N>>,
    /// Index of the next grid sample (its time is `index * interval`).
    next_sample: usize,
    /// Below this hip height the robot has fallen (m), from the start's.
    hip_floor: f64,
}

impl<'a, R, C, T: Real, const N: usize, const M: usize, const NE: usize> Simulator<'a, R, C, N, M, NE, T>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    fn new(robot: &'a R, controller: &'a C, config: &'a SimConfig, terrain: &'a dyn Terrain) -> Self {
        let capacity = if config.sample_interval.is_some() { config.max_samples.min(1 << 20) } else { 0 };
        Self {
            flow: SwingPhase::new(robot, controller),
            pre_impact: None,
            config,
            terrain,
            landing_height: terrain.step_height(0),
            probe_start: None,
            samples: Vec::with_capacity(capacity),
            steps: Vec::new(),
            next_sample: 0,
            hip_floor: f64::NEG_INFINITY,
        }
    }

    fn robot(&self) -> &'a R {
        self.flow.robot
    }

    fn finish(
        self,
        outcome: Outcome,
        t_end: f64,
        final_state: SMatrix<T, N, 2>,
        stats: Stats,
    ) -> (Simulation<N, M>, Option<SMatrix<T, N, 2>>) {
        let final_state = values(&final_state);
        (Simulation { samples: self.samples, steps: self.steps, outcome, t_end, final_state, stats }, self.pre_impact)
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

    /// Swing-foot height above this step's landing height, and whether the foot is far enough
    /// ahead of the stance foot.
    fn guard(&self, x: &State<N>) -> (f64, bool) {
        self.guard_at(&x.column(0).into_owned())
    }

    /// [`Self::guard`] at configuration `q`.
    fn guard_at(&self, q: &SVector<f64, N>) -> (f64, bool) {
        let p = self.robot().swing_foot(q);
        (p[1] - self.landing_height, p[0] > self.config.min_step_length)
    }

    /// The guard with its rate and acceleration, the hip's height and the normal force at
    /// state `x` where the flow is `f`: one call of [`Robot::step_kinematics`].
    fn step_end(&self, x: &State<N>, f: &State<N>) -> StepEnd {
        let (q, dq) = split(x);
        let ddq = f.column(1);
        let k = self.robot().step_kinematics(&q, &dq);
        let foot = k.swing_foot_jacobian.row(1);
        let guard = GuardJet {
            height: k.swing_foot[1] - self.landing_height,
            rate: foot.dot(&dq.transpose()),
            acceleration: foot.dot(&ddq.transpose()) + k.swing_foot_bias[1],
        };
        let acceleration = k.center_of_mass_jacobian * ddq + k.center_of_mass_bias;
        StepEnd { guard, hip_height: k.hip[1], normal_force: contact_force(self.robot(), &acceleration)[1] }
    }

    /// The flow's failure as the run's outcome, ending it.
    fn fail(self, ode: &DormandPrince<N, 2, T>, t: f64, error: OdeError<FlowError>) -> (Simulation<N, M>, Option<SMatrix<T, N, 2>>) {
        let (x, stats) = (*ode.x(), ode.stats());
        self.finish(Self::flow_outcome(t, error), t, x, stats)
    }

    fn run(mut self, x0: SMatrix<T, N, 2>) -> (Simulation<N, M>, Option<SMatrix<T, N, 2>>) {
        let config = self.config;
        if !x0.iter().all(|v| v.value().is_finite()) {
            return self.finish(Outcome::NonFinite { t: 0.0 }, 0.0, x0, Stats::default());
        }
        let mut ode = match DormandPrince::new(&mut self.flow, 0.0, x0, config.integrator) {
            Ok(ode) => ode,
            Err(e) => return self.finish(Self::flow_outcome(0.0, e), 0.0, x0, Stats::default()),
        };
        let mut t_start = 0.0;
        self.hip_floor = config.hip_floor.height(self.robot().hip_position(&split(&values(&x0)).0)[1]);
        let (height, ahead) = self.guard(&values(&x0));
        if config.impacts && ahead && height < -config.rearm_height {
            return self.finish(Outcome::StartsInsideGround { depth: -height }, 0.0, x0, Stats::default());
        }
        let mut armed = height > config.rearm_height;
        if let Err(e) = self.sample_up_to(&mut ode, 0.0, true) {
            return self.fail(&ode, 0.0, e);
        }
        loop {
            if ode.t() >= config.duration {
                return self.finish(Outcome::TimeLimit { t: ode.t() }, ode.t(), *ode.x(), ode.stats());
            }
            let t0 = ode.t();
            if let Err(e) = ode.step(&mut self.flow, config.duration) {
                return self.fail(&ode, t0, e);
            }
            let t1 = ode.t();
            if config.impacts {
                let end = self.step_end(&values(ode.x()), &values(ode.derivative()));
                let crossing = match self.crossing(&mut ode, armed, &end.guard) {
                    Ok(crossing) => crossing,
                    Err(e) => return self.fail(&ode, t0, e),
                };
                if let Some(t_hit) = crossing {
                    if let Err(e) = self.sample_up_to(&mut ode, t_hit, true) {
                        return self.fail(&ode, t0, e);
                    }
                    let x_minus = match ode.interpolant(&mut self.flow) {
                        Ok(dense) => dense.at(t_hit),
                        Err(e) => return self.fail(&ode, t0, e),
                    };
                    if let Some(fall) = self.fall_at(&values(&x_minus)) {
                        return self.finish(Outcome::Fell { t: t_hit, reason: fall }, t_hit, x_minus, ode.stats());
                    }
                    let (q_minus, dq_minus) = (x_minus.column(0).into_owned(), x_minus.column(1).into_owned());
                    let impact = match impact_map(self.robot(), &q_minus, &dq_minus, config.friction) {
                        Ok(impact) => impact,
                        Err(error) => return self.finish(Outcome::ImpactFailed { t: t_hit, error }, t_hit, x_minus, ode.stats()),
                    };
                    let (q_minus, dq_minus) = split(&values(&x_minus));
                    let step_length = self.robot().swing_foot(&q_minus)[0];
                    let value = |v: &SVector<T, N>| v.map(|x| x.value());
                    self.steps.push(StepRecord {
                        t_start,
                        t_impact: t_hit,
                        q_minus,
                        dq_minus,
                        q_plus: value(&impact.q_plus),
                        dq_plus: value(&impact.dq_plus),
                        impulse: impact.impulse.map(|x| x.value()),
                        step_length,
                        step_height: self.landing_height,
                    });
                    self.pre_impact = Some(x_minus);
                    self.landing_height = self.terrain.step_height(self.steps.len());
                    let x_plus = SMatrix::from_columns(&[impact.q_plus, impact.dq_plus]);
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
                    if let Err(e) = self.sample_up_to(&mut ode, t_hit, true) {
                        return self.fail(&ode, t_hit, e);
                    }
                    continue;
                }
                let x = values(ode.x());
                if let Some(fall) = self.fall(&end) {
                    // The samples up to the fall are kept as far as they can be computed.
                    let _ = self.sample_up_to(&mut ode, t1, false);
                    return self.finish(Outcome::Fell { t: t1, reason: fall }, t1, *ode.x(), ode.stats());
                }
                if let Some(over) = self.torque_over_limit(t1, &x) {
                    let _ = self.sample_up_to(&mut ode, t1, false);
                    return self.finish(over, t1, *ode.x(), ode.stats());
                }
                armed |= self.probe_start.is_some_and(|guard| guard.height > config.rearm_height);
            }
            if let Err(e) = self.sample_up_to(&mut ode, t1, false) {
                return self.fail(&ode, t1, e);
            }
        }
    }

    /// The first time in the last step at which the swing foot comes down through the ground
    /// ahead of the stance foot, located on the dense output. The step is also probed inside,
    /// so that a foot that dips through the ground and back within one step is not missed.
    /// The probes first run on the quintic Hermite interpolant of the guard in time (from its
    /// height, rate and acceleration at both ends, `end` being the step's: exact to `O(h^6)`,
    /// no evaluations); only a step where they see the foot come down, or pass within `NEAR`
    /// of the ground, builds the dense output and probes again.
    fn crossing(&mut self, ode: &mut DormandPrince<N, 2, T>, armed: bool, end: &GuardJet) -> Result<Option<f64>, OdeError<FlowError>> {
        const PROBES: usize = 4;
        const NEAR: f64 = 1e-6;
        let ends = ode.step_ends();
        let (t0, t1) = (ends.t0, ends.t1);
        let start = match self.probe_start.take() {
            Some(start) => start,
            None => self.step_end(&values(ends.x0), &values(ends.f0)).guard,
        };
        let at = |k: usize| if k == PROBES { t1 } else { t0 + (t1 - t0) * k as f64 / PROBES as f64 };
        let rearm = self.config.rearm_height;
        let cheap: [f64; PROBES + 1] = std::array::from_fn(|k| match k {
            0 => start.height,
            PROBES => end.height,
            _ => guard::quintic_hermite(t0, &start, t1, end, at(k)),
        });
        let mut was_armed = armed;
        let mut suspect = false;
        for k in 1..=PROBES {
            suspect |= (was_armed && cheap[k - 1] > 0.0 && cheap[k] <= 0.0) || cheap[k].abs() < NEAR;
            was_armed |= cheap[k] > rearm;
        }
        if !suspect {
            self.probe_start = Some(*end);
            return Ok(None);
        }
        let dense = ode.interpolant(&mut self.flow)?;
        let mut was_armed = armed;
        let (mut ta, mut ga) = (t0, self.guard(&values(&dense.at(t0))).0);
        for k in 1..=PROBES {
            let tb = at(k);
            let (gb, _) = self.guard(&values(&dense.at(tb)));
            if was_armed && ga > 0.0 && gb <= 0.0 {
                let height = |t: f64| self.guard(&values(&dense.at(t))).0;
                let t_hit = locate_root(height, ta, tb, ga, gb);
                if self.guard(&values(&dense.at(t_hit))).1 {
                    return Ok(Some(t_hit));
                }
            }
            was_armed |= gb > rearm;
            (ta, ga) = (tb, gb);
        }
        self.probe_start = Some(*end);
        Ok(None)
    }

    /// A fall at the end of a step.
    fn fall(&self, end: &StepEnd) -> Option<Fall> {
        if end.hip_height < self.hip_floor {
            return Some(Fall::HipTooLow { height: end.hip_height });
        }
        (end.normal_force < self.config.min_normal_force).then_some(Fall::NormalForceLost { force: end.normal_force })
    }

    /// A fall at state `x` inside a step (where the integrator has no flow at hand: one more
    /// evaluation, after the hip's height).
    fn fall_at(&mut self, x: &State<N>) -> Option<Fall> {
        let height = self.robot().hip_position(&x.column(0).into_owned())[1];
        if height < self.hip_floor {
            return Some(Fall::HipTooLow { height });
        }
        let f = OdeSystem::<N, 2, f64>::derivative(&mut self.flow, 0.0, x).ok()?;
        self.fall(&self.step_end(x, &f))
    }

    /// With a torque limit, the first motor asked for more at `x` (time `t`).
    fn torque_over_limit(&self, t: f64, x: &State<N>) -> Option<Outcome> {
        let limit = self.config.torque_limit?;
        let (q, dq) = split(x);
        let u = self.flow.controller.torque(t, &q, &dq).ok()?;
        let (actuator, torque) = u.iter().copied().enumerate().find(|(_, torque)| torque.abs() > limit)?;
        Some(Outcome::TorqueLimit { t, actuator, torque, limit })
    }

    /// Records the grid samples with `t <= until`, and with `at_boundary` one at exactly
    /// `until` too (both sides of an impact), unless that one is already there.
    fn sample_up_to(&mut self, ode: &mut DormandPrince<N, 2, T>, until: f64, at_boundary: bool) -> Result<(), OdeError<FlowError>> {
        let Some(interval) = self.config.sample_interval else { return Ok(()) };
        let (t_now, x_now, start) = (ode.t(), values(ode.x()), ode.step_start());
        let dense = ode.interpolant(&mut self.flow)?;
        let state_at = |t: f64| if t >= t_now { x_now } else { values(&dense.at(t.max(start))) };
        loop {
            let t = self.next_sample as f64 * interval;
            if self.samples.len() >= self.config.max_samples || t > until {
                break;
            }
            self.push_sample(t, &state_at(t));
            self.next_sample += 1;
        }
        let step = self.steps.len();
        let present = self.samples.last().is_some_and(|s| s.t == until && s.step == step);
        if at_boundary && !present && self.samples.len() < self.config.max_samples {
            self.push_sample(until, &state_at(until));
        }
        Ok(())
    }

    fn push_sample(&mut self, t: f64, x: &State<N>) {
        let (q, dq) = split(x);
        let u = self.flow.controller.torque(t, &q, &dq).unwrap_or_else(|_| SVector::repeat(f64::NAN));
        let ground = forward_dynamics(self.robot(), &q, &dq, &u)
            .map(|ddq| ground_force(self.robot(), &q, &dq, &ddq))
            .unwrap_or_else(|_| Vector2::repeat(f64::NAN));
        self.samples.push(Sample { t, q, dq, u, ground_force: ground, step: self.steps.len() });
    }
}
