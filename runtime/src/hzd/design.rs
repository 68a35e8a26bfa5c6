//! Gait design as a nonlinear program (paper section VIII): choose the free Bezier columns,
//! `theta-` and the pre-impact phase rate to minimize `J = (1/L) int ||u||^2 dt` subject to a
//! periodic, physically realizable step, all through the zero dynamics (no time integration).
//!
//! Derivatives are exact: the whole chain (impact-invariant completion, surface, quadrature,
//! torques, ground force, impact map, generated model code) is generic over the scalar and runs
//! once more on forward-mode jets, [`LANES`] directions at a time. A constraint imposed as its
//! minimum over an interval is differentiated at the minimizer the `f64` pass found (the
//! envelope theorem), the passing phase by one Newton step from its root (the implicit
//! function theorem).

mod constraint;
mod extrema;
mod minimizers;
mod problem;
mod start;

pub use constraint::{Constraint, Limit, Margin, Place};
pub use problem::{Clearance, ConfigurationBound, GaitProblem, Interval, JointSpeedLimit};
pub use start::DesignStart;

use super::chebyshev::points;
use super::surface::Surface;
use super::{Gait, VirtualConstraints, impact_invariant_gait, zero_dynamics_along};
use crate::Real;
use crate::optimize::{ConstraintIndex, Evaluation, Nlp, Observer, QpError, SqpConfig, SqpOutcome, SqpStats, Values, minimize_observed};
use crate::scalar::{Jet, derivatives, seeded};
use extrema::{CLEARANCE_PIECES, Passing, piece};
use minimizers::Minimizers;
use nalgebra::{DMatrix, DVector, SVector};
use std::sync::Mutex;

/// Constraint values with which constraint each is.
type Valued = Vec<(Constraint, f64)>;

/// The cost is divided by this inside the NLP (`J` of walking gaits is of order 100-1000
/// N^2 m s), so that the objective's gradient is of the constraints' order.
const COST_SCALE: f64 = 100.0;

/// Directions per jet pass: the decision vector is differentiated in passes of this many
/// variables, the passes shared among the cores.
pub const LANES: usize = 4;

/// Directions per jet pass when the narrow passes would keep the cores busy for three rounds
/// or more ([`wide_passes`]): a jet's cost grows with its directions more slowly than the
/// passes' count falls.
pub const WIDE_LANES: usize = 10;

/// Constraint values with which constraint each is (a small `Copy` tag, cheap to keep).
struct Constraints<T> {
    values: Vec<T>,
    ids: Vec<Constraint>,
}

impl<T> Constraints<T> {
    fn with_capacity(capacity: usize) -> Self {
        Self { values: Vec::with_capacity(capacity), ids: Vec::with_capacity(capacity) }
    }

    fn push(&mut self, id: Constraint, value: T) {
        self.ids.push(id);
        self.values.push(value);
    }
}

impl Constraints<f64> {
    fn valued(self) -> Valued {
        self.ids.into_iter().zip(self.values).collect()
    }
}

/// The cost and constraints at one point.
struct Point<T> {
    cost: T,
    equalities: Constraints<T>,
    inequalities: Constraints<T>,
}

/// The NLP of one robot and problem; the decision vector is the Bezier columns `2..=degree`
/// (output by output within a column), then `theta-`, then the phase rate `dtheta-`.
pub struct GaitDesign<'a, R, const N: usize, const M: usize, const NE: usize> {
    robot: &'a R,
    problem: &'a GaitProblem,
    degree: usize,
    /// Which constraint each equality and inequality is, from the first evaluation (they
    /// depend only on the problem's shape).
    ids: Mutex<Option<(Vec<Constraint>, Vec<Constraint>)>>,
    /// The last point whose values alone were asked for (a line-search trial), with where its
    /// minima fell: if it is accepted, its derivatives need only the jet passes.
    last_values: Mutex<Option<Evaluated>>,
}

/// The values at a point and where its minima fell.
struct Evaluated {
    x: DVector<f64>,
    minimizers: Minimizers,
    point: Point<f64>,
}

/// Why the design problem could not be evaluated at a point.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvaluationError {
    /// The impact-invariant completion of the decision vector failed.
    #[error(transparent)]
    Gait(#[from] super::GaitError),
    /// The zero dynamics could not be computed.
    #[error(transparent)]
    ZeroDynamics(#[from] super::ZeroDynamicsError),
    /// The impact map failed at `theta-`.
    #[error(transparent)]
    Impact(#[from] crate::ImpactError),
    /// `[H0; c]` is singular: the outputs and the phase do not determine `q`.
    #[error("the outputs and the phase do not determine the configuration")]
    SurfaceUndefined,
    /// No one coordinate is unactuated.
    #[error("the robot has no single unactuated coordinate")]
    NoUnactuatedCoordinate,
    /// `zeta` does not stay positive: the step never ends, so it has no period or cost.
    #[error("the step has no period (zeta does not stay positive)")]
    NoPeriod,
    /// Where `zeta` nearly vanishes the step takes forever and the derivatives explode.
    #[error("the step is too slow to evaluate (zeta nearly vanishes; largest value or derivative {largest:e})")]
    TooSlow {
        /// The largest magnitude among the cost and the derivatives.
        largest: f64,
    },
}

/// Why a design did not produce a gait.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// The problem could not be evaluated at the start or along every step tried.
    #[error("the design problem cannot be evaluated: {0}")]
    Evaluation(#[from] EvaluationError),
    /// The QP subproblem failed in a way restarting the Hessian did not mend.
    #[error("the SQP's QP subproblem failed: {0}")]
    Qp(#[from] QpError),
    /// The start has the wrong shape.
    #[error("the design start: {0}")]
    Start(super::GaitError),
    /// The iteration settled where constraints stay violated.
    #[error("no feasible gait found; still violated: {}", list(.violated))]
    Infeasible {
        /// The violated constraints, largest violation first (values are violations, positive).
        violated: Vec<Margin>,
    },
    /// The caller stopped it (its observer answered `Break`).
    #[error("the design was stopped after {iterations} SQP iterations")]
    Stopped {
        /// Iterations taken.
        iterations: usize,
    },
    /// The solver stopped short of the tolerances.
    #[error(
        "the optimizer {reason} after {iterations} iterations (cost {cost:.4}, stationarity {stationarity:.1e}, violation {violation:.1e}{})",
        most_violated(.worst)
    )]
    NotConverged {
        /// "stalled" or "hit the iteration limit".
        reason: &'static str,
        /// Iterations taken.
        iterations: usize,
        /// Cost at the last iterate.
        cost: f64,
        /// Its KKT stationarity.
        stationarity: f64,
        /// Its largest constraint violation.
        violation: f64,
        /// The most violated constraints at the last iterate, largest first (at most five).
        worst: Vec<Margin>,
    },
}

fn list(violated: &[Margin]) -> String {
    let shown: Vec<String> = violated.iter().take(5).map(|m| format!("{} (by {:.2e} {})", m.name, m.value, m.constraint.scale())).collect();
    let more = violated.len().saturating_sub(5);
    if more > 0 { format!("{} and {more} more", shown.join(", ")) } else { shown.join(", ") }
}

fn most_violated(worst: &[Margin]) -> String {
    if worst.is_empty() { String::new() } else { format!("; most violated: {}", list(worst)) }
}

impl<'a, R, const N: usize, const M: usize, const NE: usize> GaitDesign<'a, R, N, M, NE>
where
    R: VirtualConstraints<N, M, NE>,
{
    /// The design NLP for gaits of Bezier `degree`.
    pub fn new(robot: &'a R, problem: &'a GaitProblem, degree: usize) -> Self {
        Self { robot, problem, degree, ids: Mutex::new(None), last_values: Mutex::new(None) }
    }

    /// The decision vector of a design start.
    pub fn encode(&self, start: &DesignStart<M>) -> DVector<f64> {
        let mut x: Vec<f64> = start.columns.iter().flat_map(|c| c.iter().copied()).collect();
        x.push(start.theta_minus);
        x.push(start.dtheta_minus);
        DVector::from_vec(x)
    }

    /// The impact-invariant gait of a decision vector, and its phase rate.
    pub fn decode(&self, x: &DVector<f64>) -> Result<(Gait<M>, f64), EvaluationError> {
        self.decode_any(x.as_slice())
    }

    fn decode_any<T: Real>(&self, x: &[T]) -> Result<(Gait<M, T>, T), EvaluationError> {
        let mut alpha = vec![SVector::<T, M>::zeros(); self.degree + 1];
        for (k, column) in alpha.iter_mut().enumerate().skip(2) {
            *column = SVector::from_fn(|i, _| x[(k - 2) * M + i]);
        }
        let theta_minus = x[(self.degree - 1) * M];
        let draft = Gait { alpha, theta_plus: theta_minus + 1.0, theta_minus };
        let gait = impact_invariant_gait(self.robot, &draft)?;
        Ok((gait, x[(self.degree - 1) * M + 1]))
    }

    /// Every constraint's value at `x` (equalities first; an inequality's value is its
    /// margin, non-negative when it holds).
    pub fn constraint_report(&self, x: &DVector<f64>) -> Result<Vec<Margin>, EvaluationError> {
        let (eq, ineq) = self.fine_grid_report(x, self.problem.intervals)?;
        Ok(self.margins(eq.into_iter().chain(ineq)))
    }

    /// The equalities' residuals and the inequalities' margins at `x`, with the path
    /// constraints checked on `intervals` Chebyshev intervals of the phase (a grid finer than
    /// the design's, for verification).
    pub fn fine_grid_report(&self, x: &DVector<f64>, intervals: usize) -> Result<(Valued, Valued), EvaluationError> {
        let values = self.values_on(x.as_slice(), intervals, &mut Minimizers::search())?;
        Ok((values.equalities.valued(), values.inequalities.valued()))
    }

    fn margin(&self, constraint: Constraint, value: f64) -> Margin {
        Margin::named(constraint, constraint.family(self.problem), value)
    }

    /// [`Self::margin`] of each, with each family's name made once (a fine-grid check has
    /// thousands of margins in a few dozen families).
    fn margins(&self, valued: impl IntoIterator<Item = (Constraint, f64)>) -> Vec<Margin> {
        let mut families: Vec<(Constraint, String)> = Vec::new();
        let mut family = |c: Constraint| {
            let key = c.family_key();
            match families.iter().find(|(k, _)| *k == key) {
                Some((_, name)) => name.clone(),
                None => {
                    let name = c.family(self.problem);
                    families.push((key, name.clone()));
                    name
                }
            }
        };
        valued.into_iter().map(|(constraint, value)| Margin::named(constraint, family(constraint), value)).collect()
    }

    /// `J` at `x`.
    fn cost(&self, x: &DVector<f64>) -> Result<f64, EvaluationError> {
        Ok(self.values_on(x.as_slice(), self.problem.intervals, &mut Minimizers::search())?.cost * COST_SCALE)
    }

    /// Cost, equalities and inequalities at `x` (of any scalar), with the path constraints on
    /// `intervals` Chebyshev intervals; `at` finds (or, for jets, replays) the interval minima.
    fn values_on<T: Real>(&self, x: &[T], intervals: usize, at: &mut Minimizers) -> Result<Point<T>, EvaluationError> {
        let p = self.problem;
        let (gait, dtheta_minus) = self.decode_any(x)?;
        let surface = Surface::new(self.robot, &gait).ok_or(EvaluationError::SurfaceUndefined)?;
        let end = surface.at(gait.theta_minus);
        let u_index = super::unactuated_coordinate(self.robot, &end.q.map(T::value)).ok_or(EvaluationError::NoUnactuatedCoordinate)?;
        let sigma_minus = (self.robot.mass_matrix(&end.q) * end.dq_dtheta)[u_index] * dtheta_minus;
        let zeta_minus = sigma_minus * sigma_minus * 0.5;
        let zd = zero_dynamics_along(self.robot, &gait, intervals, Some(zeta_minus))?;
        let (Some(period), Some(cost)) = (zd.period, zd.cost) else { return Err(EvaluationError::NoPeriod) };
        let foot = self.robot.swing_foot(&end.q);
        // (Sized as the first evaluation found them: growing vectors of jets row by row cost
        // 3 % of a RABBIT design in copies.)
        let (equalities, inequalities) = self.constraint_counts();
        let mut eq = Constraints::with_capacity(equalities);
        eq.push(Constraint::FootOnGround, foot[1]);
        eq.push(Constraint::PeriodicOrbit, (zd.delta_zero_sq * zeta_minus - zd.v_zero_minus - zeta_minus) / (zeta_minus + 1.0));
        eq.push(Constraint::AverageSpeed, zd.step_length / period - p.speed);
        // Targets given as one value are equalities; ranges are two inequalities, below.
        let targets = [(p.step_length, zd.step_length, Limit::StepLength), (p.period, period, Limit::Period)];
        for (range, value, limit) in targets.iter().filter_map(|(r, v, l)| r.map(|r| (r, *v, *l))) {
            if range.is_point() {
                eq.push(Constraint::Target { limit }, value - range.lower);
            }
        }
        // Constraints are scaled to order one (torques by the limit, forces by the weight) so
        // that their multipliers, and the merit function's penalty, stay moderate.
        let weight = self.robot.total_mass() * self.robot.gravity();
        let mut ineq = Constraints::with_capacity(inequalities);
        ineq.push(Constraint::StepLength, foot[0] - p.min_step_length);
        let direction = (gait.theta_minus - gait.theta_plus).value().signum();
        ineq.push(Constraint::PhaseRunsForward, dtheta_minus * direction);
        ineq.push(Constraint::ExponentialStability, -zd.delta_zero_sq + p.max_delta_zero_sq);
        for (range, value, limit) in targets.iter().filter_map(|(r, v, l)| r.map(|r| (r, *v, *l))) {
            if !range.is_point() {
                ineq.push(Constraint::AtLeast { limit }, value - range.lower);
                ineq.push(Constraint::AtMost { limit }, -value + range.upper);
            }
        }
        // Each configuration bound is a scalar Bezier polynomial of s along the surface.
        let gravity = self.robot.gravity_in_ground_frame();
        let slope = gravity[0].atan2(-gravity[1]);
        let bound_curves: Vec<Vec<SVector<T, 1>>> =
            p.bounds.iter().map(|b| surface.linear_function(&b.row, if b.from_vertical { b.offset - slope } else { b.offset })).collect();
        let fractions = points(0.0, 1.0, intervals);
        for (k, node) in zd.nodes.iter().enumerate() {
            ineq.push(Constraint::ZetaPositive { node: k }, node.zeta / (zeta_minus + 1.0));
            for i in 0..M {
                ineq.push(Constraint::TorqueUpper { actuator: i, node: k }, -(node.u[i] / p.max_torque) + 1.0);
                ineq.push(Constraint::TorqueLower { actuator: i, node: k }, node.u[i] / p.max_torque + 1.0);
            }
            for (j, speed) in p.joint_speed_limits.iter().enumerate() {
                let rate = node.dq[speed.coordinate] / speed.limit;
                ineq.push(Constraint::JointSpeedUpper { limit: j, node: k }, -rate + 1.0);
                ineq.push(Constraint::JointSpeedLower { limit: j, node: k }, rate + 1.0);
            }
            let f = node.ground_force;
            ineq.push(Constraint::NormalForce { node: k }, (f[1] - p.min_normal_force) / weight);
            ineq.push(Constraint::FrictionForward { node: k }, (f[1] * p.friction - f[0]) / weight);
            ineq.push(Constraint::FrictionBackward { node: k }, (f[1] * p.friction + f[0]) / weight);
            // The kinematic constraints hold between the nodes too: each is imposed as its
            // extreme over the interval to the next node (the surface is cheap to evaluate).
            let Some(&next) = fractions.get(k + 1) else { continue };
            for (b, (bound, curve)) in p.bounds.iter().zip(&bound_curves).enumerate() {
                let lowest = at.polynomial_minimum(curve, 1.0, -bound.lower, fractions[k], next);
                let highest = at.polynomial_minimum(curve, -1.0, bound.upper, fractions[k], next);
                ineq.push(Constraint::BoundLower { bound: b, node: k }, lowest);
                ineq.push(Constraint::BoundUpper { bound: b, node: k }, highest);
            }
            if let Some(height) = p.min_hip_height {
                let above = |s: T| self.robot.hip_position(&surface.configuration(gait.phase_at(s.value())))[1] - height;
                ineq.push(Constraint::HipHeight { node: k }, at.minimum(above, fractions[k], next));
            }
        }
        match &p.clearance {
            Clearance::Ahead => self.clearance_ahead(&surface, &fractions, at, &mut ineq),
            Clearance::Profile { peak, power } => self.clearance_profile(&surface, *peak, *power, at, &mut ineq),
        }
        let dq_minus = end.dq_dtheta * dtheta_minus;
        let impact = crate::impact::impact_map(self.robot, &end.q, &dq_minus, f64::INFINITY)?;
        let (impulse, momentum) = (impact.impulse, weight / self.robot.gravity());
        ineq.push(Constraint::ImpulseUpward, impulse[1] / momentum);
        ineq.push(Constraint::ImpulseFrictionForward, (impulse[1] * p.friction - impulse[0]) / momentum);
        ineq.push(Constraint::ImpulseFrictionBackward, (impulse[1] * p.friction + impulse[0]) / momentum);
        let touchdown = self.robot.swing_foot_jacobian(&end.q) * dq_minus;
        let lift_off = self.robot.swing_foot_jacobian(&impact.q_plus) * impact.dq_plus;
        ineq.push(Constraint::SwingFootComesDown, -touchdown[1] - p.min_foot_speed);
        ineq.push(Constraint::SwingFootLiftsOff, lift_off[1] - p.min_foot_speed);
        if let Some(max) = p.max_impact_foot_speed {
            ineq.push(Constraint::ImpactFootSpeed, -touchdown.norm() + max);
        }
        Ok(Point { cost: cost / COST_SCALE, equalities: eq, inequalities: ineq })
    }

    /// The swing foot is not below the ground while it is ahead of the stance foot. Straight
    /// legs put the feet together as they pass (x and y of the swing foot both vanish at that
    /// phase, theta_c), where `y >= 0` is degenerate. From theta_c to theta- it is imposed as
    /// `y / tau >= 0`, `tau` the fraction of that stretch: the same set, with a finite limit at
    /// theta_c (the slope of the foot's path). Each of CLEARANCE_PIECES equal pieces of the
    /// stretch contributes its minimum; the last stops 2 % short of theta-, where the foot
    /// lands by an equality.
    fn clearance_ahead<T: Real>(
        &self,
        surface: &Surface<'_, R, N, M, NE, T>,
        fractions: &[f64],
        at: &mut Minimizers,
        ineq: &mut Constraints<T>,
    ) {
        let gait = surface.gait;
        let foot_x = |theta: T| self.robot.swing_foot(&surface.configuration(theta))[0];
        let nodes: Vec<f64> = fractions.iter().map(|&s| gait.phase_at(s).value()).collect();
        let passing = at.passing(|| extrema::passing_phase(&|theta: f64| foot_x(T::from(theta)).value(), &nodes));
        let theta_c = passing.map(|passing| match passing {
            // One Newton step from the root: its value again, and its derivatives.
            Passing::At(theta) => {
                let point = surface.at(T::from(theta));
                let rate = (self.robot.swing_foot_jacobian(&point.q) * point.dq_dtheta)[0].value();
                T::from(theta) - foot_x(T::from(theta)) / rate
            }
            Passing::FromStart => gait.theta_plus,
        });
        let Some(theta_c) = theta_c else {
            // Never ahead of the stance foot before theta-: nothing to check.
            for k in 0..CLEARANCE_PIECES {
                ineq.push(Constraint::ClearanceAhead { piece: k }, T::one());
            }
            return;
        };
        let stretch = gait.theta_minus - theta_c;
        let height = |tau: T| self.robot.swing_foot(&surface.configuration(theta_c + stretch * tau))[1];
        let at_passing = height(T::zero());
        // Where the feet meet, `y / tau` tends to the slope d y / d tau; below tau = 1e-4 it is
        // blended towards that limit, as the quotient loses digits.
        let start = surface.at(theta_c);
        let slope = (self.robot.swing_foot_jacobian(&start.q) * start.dq_dtheta)[1] * stretch;
        let meet = at_passing.value().abs() < 1e-9;
        let quotient = |tau: T| (height(tau) - if meet { at_passing } else { T::zero() }) / tau;
        let ratio = |tau: T| match (meet, tau.value() < 1e-4) {
            (true, true) => slope + (quotient(T::from(1e-4)) - slope) * tau / 1e-4,
            (false, true) => quotient(T::from(1e-4)),
            _ => quotient(tau),
        };
        for k in 0..CLEARANCE_PIECES {
            let (a, b) = piece(k);
            let value = at.minimum(ratio, a, if k + 1 == CLEARANCE_PIECES { a + 0.98 * (b - a) } else { b });
            ineq.push(Constraint::ClearanceAhead { piece: k }, value);
        }
    }

    /// The swing foot is at least `peak w^power` high, `w = 4 s (1 - s)`, all along the step.
    /// Both ends have the foot on the ground and `w = 0`, so the margin is divided by `w`:
    /// `(y - peak w^power) / w`, with finite limits there (the foot's vertical speed in `s`,
    /// over 4). Each of CLEARANCE_PIECES equal pieces of the step contributes its minimum.
    fn clearance_profile<T: Real>(
        &self,
        surface: &Surface<'_, R, N, M, NE, T>,
        peak: f64,
        power: f64,
        at: &mut Minimizers,
        ineq: &mut Constraints<T>,
    ) {
        let margin = |s: T| {
            let s = s.value().clamp(1e-4, 1.0 - 1e-4);
            let bump = 4.0 * s * (1.0 - s);
            let height = self.robot.swing_foot(&surface.configuration(surface.gait.phase_at(s)))[1];
            // (`powf` was a tenth of this margin's cost; the usual powers are exact products.)
            let lift = if power == 2.0 {
                bump * bump
            } else if power == 1.0 {
                bump
            } else {
                bump.powf(power)
            };
            (height - peak * lift) / bump
        };
        for k in 0..CLEARANCE_PIECES {
            let (a, b) = piece(k);
            ineq.push(Constraint::ClearanceProfile { piece: k }, at.minimum(margin, a, b));
        }
    }
}

impl<R, const N: usize, const M: usize, const NE: usize> Nlp for GaitDesign<'_, R, N, M, NE>
where
    R: VirtualConstraints<N, M, NE>,
{
    fn dimension(&self) -> usize {
        (self.degree - 1) * M + 2
    }

    type Error = EvaluationError;

    fn evaluate(&self, x: &DVector<f64>) -> Result<Evaluation, EvaluationError> {
        let intervals = self.problem.intervals;
        let cached = self.last_values.lock().ok().and_then(|mut last| last.take()).filter(|last| last.x == *x);
        let (minimizers, values) = match cached {
            Some(Evaluated { minimizers, point, .. }) => (minimizers, point),
            None => {
                let mut minimizers = Minimizers::search();
                let values = self.values_on(x.as_slice(), intervals, &mut minimizers)?;
                (minimizers, values)
            }
        };
        if let Ok(mut ids) = self.ids.lock() {
            ids.get_or_insert_with(|| (values.equalities.ids.clone(), values.inequalities.ids.clone()));
        }
        let (eq, ineq) = (&values.equalities.values, &values.inequalities.values);
        let rows = (eq.len(), ineq.len());
        let (gradient, jc, jh) = if wide_passes(x.len(), crate::parallel::threads()) {
            self.jet_derivatives::<WIDE_LANES>(x, &minimizers, rows)?
        } else {
            self.jet_derivatives::<LANES>(x, &minimizers, rows)?
        };
        // Where zeta nearly vanishes the step takes forever and the derivatives explode; such a
        // point is refused (the line search backs off) rather than handed to the QP.
        let huge = |v: f64| !v.is_finite() || v.abs() > MAX_DERIVATIVE;
        let all = || std::iter::once(&values.cost).chain(gradient.as_slice()).chain(jc.as_slice()).chain(jh.as_slice());
        if all().any(|&v| huge(v)) {
            return Err(EvaluationError::TooSlow { largest: all().fold(0.0, |m, v| if v.is_nan() { f64::NAN } else { m.max(v.abs()) }) });
        }
        Ok(Evaluation {
            objective: values.cost,
            gradient,
            equalities: DVector::from_column_slice(eq),
            equality_jacobian: jc,
            inequalities: DVector::from_column_slice(ineq),
            inequality_jacobian: jh,
        })
    }

    fn values(&self, x: &DVector<f64>) -> Result<Values, EvaluationError> {
        let mut minimizers = Minimizers::search();
        let point = self.values_on(x.as_slice(), self.problem.intervals, &mut minimizers)?;
        let values = Values {
            objective: point.cost,
            equalities: DVector::from_column_slice(&point.equalities.values),
            inequalities: DVector::from_column_slice(&point.inequalities.values),
        };
        if let Ok(mut last) = self.last_values.lock() {
            *last = Some(Evaluated { x: x.clone(), minimizers, point });
        }
        Ok(values)
    }
}

impl<R, const N: usize, const M: usize, const NE: usize> GaitDesign<'_, R, N, M, NE>
where
    R: VirtualConstraints<N, M, NE>,
{
    /// The gradient and the constraints' Jacobians at `x` (`rows` equalities and inequalities):
    /// the same evaluation on jets, `L` variables per pass, the passes shared among the cores,
    /// each interval minimum taken where the `f64` pass found it.
    fn jet_derivatives<const L: usize>(
        &self,
        x: &DVector<f64>,
        minimizers: &Minimizers,
        rows: (usize, usize),
    ) -> Result<Derivatives, EvaluationError> {
        let n = x.len();
        let passes = crate::parallel::map_indices(n.div_ceil(L), |pass| {
            let jets: Vec<Jet<L>> = x.iter().enumerate().map(|(j, &v)| seeded(v, (j / L == pass).then_some(j % L))).collect();
            self.values_on(&jets, self.problem.intervals, &mut minimizers.replay())
        });
        let mut gradient = DVector::zeros(n);
        let mut jc = DMatrix::zeros(rows.0, n);
        let mut jh = DMatrix::zeros(rows.1, n);
        for (pass, jets) in passes.into_iter().enumerate() {
            let jets = jets?;
            for (lane, j) in (pass * L..n.min((pass + 1) * L)).enumerate() {
                gradient[j] = derivatives(&jets.cost)[lane];
                for (i, v) in jets.equalities.values.iter().enumerate() {
                    jc[(i, j)] = derivatives(v)[lane];
                }
                for (i, v) in jets.inequalities.values.iter().enumerate() {
                    jh[(i, j)] = derivatives(v)[lane];
                }
            }
        }
        Ok((gradient, jc, jh))
    }
}

/// The gradient, the equalities' Jacobian and the inequalities'.
type Derivatives = (DVector<f64>, DMatrix<f64>, DMatrix<f64>);

/// A jet pass's cost in units of one direction's: a fixed part (its `f64` work and
/// bookkeeping) and one per direction. Measured on a RABBIT design: 1.0 M instructions a pass
/// of four directions, 1.9 M one of ten.
const PASS_OVERHEAD: f64 = 1.6;

/// Whether `n` variables on `threads` cores take their derivatives in passes of [`WIDE_LANES`]
/// rather than [`LANES`]: when the rounds of passes the cores take cost less so (a RABBIT
/// design's 18 variables on two cores: three rounds of passes of four, or one of ten; the
/// three-link's 8: one round either way, and a pass of four is the cheaper).
fn wide_passes(n: usize, threads: usize) -> bool {
    let cost = |lanes: usize| n.div_ceil(lanes).div_ceil(threads.max(1)) as f64 * (PASS_OVERHEAD + lanes as f64);
    cost(WIDE_LANES) < cost(LANES)
}

impl<R, const N: usize, const M: usize, const NE: usize> GaitDesign<'_, R, N, M, NE> {
    /// Which constraint an NLP row is (known after the first evaluation).
    fn constraint(&self, index: ConstraintIndex) -> Option<Constraint> {
        let ids = self.ids.lock().ok()?;
        let (eq, ineq) = ids.as_ref()?;
        match index {
            ConstraintIndex::Equality(i) => eq.get(i).copied(),
            ConstraintIndex::Inequality(i) => ineq.get(i).copied(),
        }
    }

    /// How many equalities and inequalities an evaluation has (zero before the first).
    fn constraint_counts(&self) -> (usize, usize) {
        let ids = self.ids.lock();
        ids.ok().and_then(|ids| ids.as_ref().map(|(eq, ineq)| (eq.len(), ineq.len()))).unwrap_or((0, 0))
    }
}

/// A cost or derivative above this (the cost is scaled to order one) means `zeta` nearly
/// vanishes somewhere in the step; such a point is refused and the line search backs off.
const MAX_DERIVATIVE: f64 = 1e8;

/// The designed gait and how the solve went.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignedGait<const M: usize> {
    /// The optimal gait.
    pub gait: Gait<M>,
    /// Its pre-impact phase rate.
    pub dtheta_minus: f64,
    /// `J`.
    pub cost: f64,
    /// Solver counters (iterations summed over grid refinements).
    pub stats: SqpStats,
    /// Every constraint's margin, checked on a grid [`FINE_GRID`] times finer than the
    /// design's (equalities first; scaled as in the NLP; non-negative when it holds).
    pub margins: Vec<Margin>,
    /// Chebyshev intervals of the design grid it converged on.
    pub intervals: usize,
}

/// Designs the gait of `problem` from `start`.
pub fn design_gait<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    problem: &GaitProblem,
    start: &DesignStart<M>,
    config: &SqpConfig,
) -> Result<DesignedGait<M>, DesignError>
where
    R: VirtualConstraints<N, M, NE>,
{
    design_gait_observed(robot, problem, start, config, &mut |_, _| std::ops::ControlFlow::Continue(()))
}

/// [`design_gait`], calling `observe(stats, cost)` at every SQP iteration; a `Break` from it
/// stops the design ([`DesignError::Stopped`]).
pub fn design_gait_observed<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    problem: &GaitProblem,
    start: &DesignStart<M>,
    config: &SqpConfig,
    observe: &mut Observer<'_>,
) -> Result<DesignedGait<M>, DesignError>
where
    R: VirtualConstraints<N, M, NE>,
{
    start.validate().map_err(DesignError::Start)?;
    let mut problem = problem.clone();
    let degree = start.degree();
    let mut x = GaitDesign::new(robot, &problem, degree).encode(start);
    let mut iterations = 0;
    // Solve, then check every constraint on a grid FINE_GRID times finer; a gait that breaks
    // one between the nodes is solved again, warm, on a grid twice as fine.
    let mut refinement = 0;
    loop {
        let design = GaitDesign::new(robot, &problem, degree);
        let (solution, objective, mut stats) = solve(&design, &x, config, observe)?;
        iterations += stats.iterations;
        stats.iterations = iterations;
        let (equalities, inequalities) = design.fine_grid_report(&solution, FINE_GRID * problem.intervals)?;
        let mut violated: Vec<Margin> = equalities
            .iter()
            .filter(|(_, v)| v.abs() > FINE_GRID_TOLERANCE)
            .map(|&(c, v)| design.margin(c, v.abs()))
            .chain(inequalities.iter().filter(|(_, v)| *v < -FINE_GRID_TOLERANCE).map(|&(c, v)| design.margin(c, -v)))
            .collect();
        if violated.is_empty() {
            let (gait, dtheta_minus) = design.decode(&solution)?;
            let margins = design.margins(equalities.into_iter().chain(inequalities));
            return Ok(DesignedGait { gait, dtheta_minus, cost: objective * COST_SCALE, stats, margins, intervals: problem.intervals });
        }
        if refinement == MAX_REFINEMENTS || problem.intervals * 2 > MAX_INTERVALS {
            violated.sort_by(|a, b| b.value.total_cmp(&a.value));
            return Err(DesignError::Infeasible { violated });
        }
        problem.intervals *= 2;
        refinement += 1;
        x = solution;
    }
}

/// How much finer than the design's the verification grid is.
pub const FINE_GRID: usize = 16;
/// A scaled margin below minus this on the verification grid counts as violated.
const FINE_GRID_TOLERANCE: f64 = 1e-7;
/// Refinements of the design grid before giving up.
const MAX_REFINEMENTS: usize = 2;
/// The finest design grid.
const MAX_INTERVALS: usize = 256;

/// One SQP solve of `design` from `x0`, with its outcome made an error unless it converged.
fn solve<R, const N: usize, const M: usize, const NE: usize>(
    design: &GaitDesign<'_, R, N, M, NE>,
    x0: &DVector<f64>,
    config: &SqpConfig,
    observe: &mut Observer<'_>,
) -> Result<(DVector<f64>, f64, SqpStats), DesignError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let named = |violated: Vec<(ConstraintIndex, f64)>| -> Vec<Margin> {
        let mut named: Vec<Margin> = violated.into_iter().filter_map(|(i, v)| design.constraint(i).map(|c| design.margin(c, v))).collect();
        named.sort_by(|a, b| b.value.total_cmp(&a.value));
        named
    };
    let not_converged = |reason, x: &DVector<f64>, stats: SqpStats| {
        let worst = design.values(x).map(|v| named(crate::optimize::violations(&v, 0.0))).unwrap_or_default();
        DesignError::NotConverged {
            reason,
            iterations: stats.iterations,
            cost: design.cost(x).unwrap_or(f64::NAN),
            stationarity: stats.stationarity,
            violation: stats.violation,
            worst: worst.into_iter().take(5).collect(),
        }
    };
    match minimize_observed(design, x0, config, &mut |stats, objective| observe(stats, objective * COST_SCALE)) {
        SqpOutcome::Converged { x, objective, stats } => Ok((x, objective, stats)),
        SqpOutcome::Infeasible { violated, .. } => Err(DesignError::Infeasible { violated: named(violated) }),
        SqpOutcome::Stalled { x, stats } => Err(not_converged("stalled", &x, stats)),
        SqpOutcome::IterationLimit { x, stats } => Err(not_converged("hit the iteration limit", &x, stats)),
        SqpOutcome::Stopped { stats, .. } => Err(DesignError::Stopped { iterations: stats.iterations }),
        SqpOutcome::EvaluationFailed { error, .. } => Err(DesignError::Evaluation(error)),
        SqpOutcome::QpFailed { error, .. } => Err(DesignError::Qp(error)),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn jet_passes_are_wide_where_their_rounds_cost_less() {
        // RABBIT's 18 variables on two cores and on one; the three-link's 8 on two.
        assert!(super::wide_passes(18, 2) && super::wide_passes(18, 1));
        assert!(!super::wide_passes(8, 2));
        // Four cores or more take the narrow passes in as few rounds.
        assert!(!super::wide_passes(18, 4) && !super::wide_passes(18, 16) && !super::wide_passes(4, 1));
    }
}
