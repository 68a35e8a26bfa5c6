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

mod extrema;
mod minimizers;
mod problem;

pub use problem::{Clearance, ConfigurationBound, GaitProblem};

use super::chebyshev::points;
use super::surface::Surface;
use super::{Gait, VirtualConstraints, impact_invariant_gait, zero_dynamics_along};
use crate::Real;
use crate::optimize::{Evaluation, Nlp, SqpConfig, SqpOutcome, SqpStats, Values, minimize_observed};
use crate::scalar::{Jet, derivatives, seeded};
use extrema::{CLEARANCE_PIECES, Passing, piece};
use minimizers::Minimizers;
use nalgebra::{DMatrix, DVector, SVector};
use std::sync::Mutex;

/// Constraint values with their names.
type Named = Vec<(String, f64)>;

/// The cost is divided by this inside the NLP (`J` of walking gaits is of order 100-1000
/// N^2 m s), so that the objective's gradient is of the constraints' order.
const COST_SCALE: f64 = 100.0;

/// Directions per jet pass: the decision vector is differentiated in passes of this many
/// variables, the passes shared among the cores.
pub const LANES: usize = 4;

/// Constraint values, named only when asked: formatting hundreds of names at every evaluation
/// would cost more than many of the constraints do.
struct Constraints<T> {
    values: Vec<T>,
    names: Option<Vec<String>>,
}

impl<T> Constraints<T> {
    fn new(named: bool) -> Self {
        Self { values: Vec::new(), names: named.then(Vec::new) }
    }

    fn push(&mut self, name: impl FnOnce() -> String, value: T) {
        if let Some(names) = &mut self.names {
            names.push(name());
        }
        self.values.push(value);
    }
}

impl Constraints<f64> {
    fn named(self) -> Named {
        self.names.unwrap_or_default().into_iter().zip(self.values).collect()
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
    /// Names of the equalities and inequalities, from the first evaluation (they depend only
    /// on the problem's shape).
    names: Mutex<Option<(Vec<String>, Vec<String>)>>,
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

/// Why a design did not produce a gait.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// The problem could not be evaluated at the start or along every step tried.
    #[error("the design problem cannot be evaluated: {0}")]
    Evaluation(String),
    /// The iteration settled where constraints stay violated.
    #[error("no feasible gait found; still violated: {}", list(.violated))]
    Infeasible {
        /// The violated constraints by name, with their violations (largest first).
        violated: Vec<(String, f64)>,
    },
    /// The solver stopped short of the tolerances.
    #[error(
        "the optimizer {reason} after {iterations} iterations (cost {cost:.4}, stationarity {stationarity:.1e}, violation {violation:.1e})"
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
    },
}

fn list(violated: &[(String, f64)]) -> String {
    let shown: Vec<String> = violated.iter().take(5).map(|(name, v)| format!("{name} (by {v:.2e})")).collect();
    let more = violated.len().saturating_sub(5);
    if more > 0 { format!("{} and {more} more", shown.join(", ")) } else { shown.join(", ") }
}

impl<'a, R, const N: usize, const M: usize, const NE: usize> GaitDesign<'a, R, N, M, NE>
where
    R: VirtualConstraints<N, M, NE>,
{
    /// The design NLP for gaits of Bezier `degree`.
    pub fn new(robot: &'a R, problem: &'a GaitProblem, degree: usize) -> Self {
        Self { robot, problem, degree, names: Mutex::new(None), last_values: Mutex::new(None) }
    }

    /// The decision vector of a gait with pre-impact phase rate `dtheta_minus`.
    pub fn encode(&self, gait: &Gait<M>, dtheta_minus: f64) -> DVector<f64> {
        let mut x: Vec<f64> = gait.alpha[2..].iter().flat_map(|c| c.iter().copied()).collect();
        x.push(gait.theta_minus);
        x.push(dtheta_minus);
        DVector::from_vec(x)
    }

    /// The impact-invariant gait of a decision vector, and its phase rate.
    pub fn decode(&self, x: &DVector<f64>) -> Result<(Gait<M>, f64), String> {
        self.decode_any(x.as_slice())
    }

    fn decode_any<T: Real>(&self, x: &[T]) -> Result<(Gait<M, T>, T), String> {
        let mut alpha = vec![SVector::<T, M>::zeros(); self.degree + 1];
        for (k, column) in alpha.iter_mut().enumerate().skip(2) {
            *column = SVector::from_fn(|i, _| x[(k - 2) * M + i]);
        }
        let theta_minus = x[(self.degree - 1) * M];
        let draft = Gait { alpha, theta_plus: theta_minus + 1.0, theta_minus };
        let gait = impact_invariant_gait(self.robot, &draft).map_err(|e| e.to_string())?;
        Ok((gait, x[(self.degree - 1) * M + 1]))
    }

    /// Every constraint's value at `x` by name (equalities first; an inequality's value is its
    /// margin, non-negative when it holds).
    pub fn constraint_report(&self, x: &DVector<f64>) -> Result<Named, String> {
        let (eq, ineq) = self.fine_grid_report(x, self.problem.intervals)?;
        Ok(eq.into_iter().chain(ineq).collect())
    }

    /// The equalities' residuals and the inequalities' margins at `x`, with the path
    /// constraints checked on `intervals` Chebyshev intervals of the phase (a grid finer than
    /// the design's, for verification).
    pub fn fine_grid_report(&self, x: &DVector<f64>, intervals: usize) -> Result<(Named, Named), String> {
        let values = self.values_on(x.as_slice(), intervals, &mut Minimizers::search(), true)?;
        Ok((values.equalities.named(), values.inequalities.named()))
    }

    /// `J` at `x`.
    fn cost(&self, x: &DVector<f64>) -> Result<f64, String> {
        Ok(self.values_on(x.as_slice(), self.problem.intervals, &mut Minimizers::search(), false)?.cost * COST_SCALE)
    }

    /// Cost, equalities and inequalities at `x` (of any scalar), with the path constraints on
    /// `intervals` Chebyshev intervals; `at` finds (or, for jets, replays) the interval minima.
    fn values_on<T: Real>(&self, x: &[T], intervals: usize, at: &mut Minimizers, named: bool) -> Result<Point<T>, String> {
        let p = self.problem;
        let (gait, dtheta_minus) = self.decode_any(x)?;
        let surface = Surface::new(self.robot, &gait).ok_or("singular outputs")?;
        let end = surface.at(gait.theta_minus);
        let u_index = super::unactuated_coordinate(self.robot, &end.q.map(T::value)).ok_or("no unactuated coordinate")?;
        let sigma_minus = (self.robot.mass_matrix(&end.q) * end.dq_dtheta)[u_index] * dtheta_minus;
        let zeta_minus = sigma_minus * sigma_minus * 0.5;
        let zd = zero_dynamics_along(self.robot, &gait, intervals, Some(zeta_minus)).map_err(|e| e.to_string())?;
        let period = zd.period.ok_or("no period")?;
        let cost = zd.cost.ok_or("no cost")?;
        let foot = self.robot.swing_foot(&end.q);
        let mut eq = Constraints::new(named);
        eq.push(|| "swing foot on the ground at theta-".to_owned(), foot[1]);
        eq.push(
            || "periodic orbit (zeta- maps onto itself)".to_owned(),
            (zd.delta_zero_sq * zeta_minus - zd.v_zero_minus - zeta_minus) / (zeta_minus + 1.0),
        );
        eq.push(|| "average speed".to_owned(), zd.step_length / period - p.speed);
        // Constraints are scaled to order one (torques by the limit, forces by the weight) so
        // that their multipliers, and the merit function's penalty, stay moderate.
        let weight = self.robot.total_mass() * self.robot.gravity();
        let mut ineq = Constraints::new(named);
        ineq.push(|| "step length".to_owned(), foot[0] - p.min_step_length);
        let direction = (gait.theta_minus - gait.theta_plus).value().signum();
        ineq.push(|| "phase runs forward".to_owned(), dtheta_minus * direction);
        ineq.push(|| "exponential stability (delta_zero^2 <= max)".to_owned(), -zd.delta_zero_sq + p.max_delta_zero_sq);
        // Each configuration bound is a scalar Bezier polynomial of s along the surface.
        let gravity = self.robot.gravity_in_ground_frame();
        let slope = gravity[0].atan2(-gravity[1]);
        let bound_curves: Vec<Vec<SVector<T, 1>>> =
            p.bounds.iter().map(|b| surface.linear_function(&b.row, if b.from_vertical { b.offset - slope } else { b.offset })).collect();
        let fractions = points(0.0, 1.0, intervals);
        for (k, node) in zd.nodes.iter().enumerate() {
            ineq.push(|| format!("zeta > 0 at node {k}"), node.zeta / (zeta_minus + 1.0));
            for i in 0..M {
                ineq.push(|| format!("torque {i} <= max at node {k}"), -(node.u[i] / p.max_torque) + 1.0);
                ineq.push(|| format!("torque {i} >= -max at node {k}"), node.u[i] / p.max_torque + 1.0);
            }
            let f = node.ground_force;
            ineq.push(|| format!("normal force at node {k}"), (f[1] - p.min_normal_force) / weight);
            ineq.push(|| format!("friction (+) at node {k}"), (f[1] * p.friction - f[0]) / weight);
            ineq.push(|| format!("friction (-) at node {k}"), (f[1] * p.friction + f[0]) / weight);
            // The kinematic constraints hold between the nodes too: each is imposed as its
            // extreme over the interval to the next node (the surface is cheap to evaluate).
            let Some(&next) = fractions.get(k + 1) else { continue };
            for (b, curve) in p.bounds.iter().zip(&bound_curves) {
                let lowest = at.polynomial_minimum(curve, 1.0, -b.lower, fractions[k], next);
                let highest = at.polynomial_minimum(curve, -1.0, b.upper, fractions[k], next);
                ineq.push(|| format!("{} >= lower at node {k}", b.name), lowest);
                ineq.push(|| format!("{} <= upper at node {k}", b.name), highest);
            }
        }
        match &p.clearance {
            Clearance::Ahead => self.clearance_ahead(&surface, &fractions, at, &mut ineq),
            Clearance::Profile { peak, power } => self.clearance_profile(&surface, *peak, *power, at, &mut ineq),
        }
        let dq_minus = end.dq_dtheta * dtheta_minus;
        let impact = crate::impact::impact_map(self.robot, &end.q, &dq_minus, f64::INFINITY).map_err(|e| e.to_string())?;
        let (impulse, momentum) = (impact.impulse, weight / self.robot.gravity());
        ineq.push(|| "impact impulse upward".to_owned(), impulse[1] / momentum);
        ineq.push(|| "impact impulse in the friction cone (+)".to_owned(), (impulse[1] * p.friction - impulse[0]) / momentum);
        ineq.push(|| "impact impulse in the friction cone (-)".to_owned(), (impulse[1] * p.friction + impulse[0]) / momentum);
        let touchdown = self.robot.swing_foot_jacobian(&end.q) * dq_minus;
        let lift_off = self.robot.swing_foot_jacobian(&impact.q_plus) * impact.dq_plus;
        ineq.push(|| "swing foot comes down at impact".to_owned(), -touchdown[1] - p.min_foot_speed);
        ineq.push(|| "new swing foot lifts off".to_owned(), lift_off[1] - p.min_foot_speed);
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
                ineq.push(|| format!("swing foot above the ground ahead, piece {k}"), T::one());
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
            ineq.push(|| format!("swing foot above the ground ahead, piece {k}"), value);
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
            (height - peak * bump.powf(power)) / bump
        };
        for k in 0..CLEARANCE_PIECES {
            let (a, b) = piece(k);
            ineq.push(|| format!("swing foot clearance, piece {k}"), at.minimum(margin, a, b));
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

    fn evaluate(&self, x: &DVector<f64>) -> Result<Evaluation, String> {
        let intervals = self.problem.intervals;
        let named = self.names.lock().is_ok_and(|names| names.is_none());
        let cached = self.last_values.lock().ok().and_then(|mut last| last.take()).filter(|last| !named && last.x == *x);
        let (minimizers, values) = match cached {
            Some(Evaluated { minimizers, point, .. }) => (minimizers, point),
            None => {
                let mut minimizers = Minimizers::search();
                let values = self.values_on(x.as_slice(), intervals, &mut minimizers, named)?;
                (minimizers, values)
            }
        };
        if let (Some(eq), Some(ineq), Ok(mut names)) = (&values.equalities.names, &values.inequalities.names, self.names.lock()) {
            *names = Some((eq.clone(), ineq.clone()));
        }
        // The derivatives: the same evaluation on jets, LANES variables per pass, the passes
        // shared among the cores.
        let n = x.len();
        let passes = crate::parallel::map_indices(n.div_ceil(LANES), |pass| {
            let jets: Vec<Jet<LANES>> = x.iter().enumerate().map(|(j, &v)| seeded(v, (j / LANES == pass).then_some(j % LANES))).collect();
            self.values_on(&jets, intervals, &mut minimizers.replay(), false)
        });
        let (eq, ineq) = (&values.equalities.values, &values.inequalities.values);
        let mut gradient = DVector::zeros(n);
        let mut jc = DMatrix::zeros(eq.len(), n);
        let mut jh = DMatrix::zeros(ineq.len(), n);
        for (pass, jets) in passes.into_iter().enumerate() {
            let jets = jets?;
            let lanes = (pass * LANES..n.min((pass + 1) * LANES)).enumerate();
            for (lane, j) in lanes {
                gradient[j] = derivatives(&jets.cost)[lane];
                for (i, v) in jets.equalities.values.iter().enumerate() {
                    jc[(i, j)] = derivatives(v)[lane];
                }
                for (i, v) in jets.inequalities.values.iter().enumerate() {
                    jh[(i, j)] = derivatives(v)[lane];
                }
            }
        }
        // Where zeta nearly vanishes the step takes forever and the derivatives explode; such a
        // point is refused (the line search backs off) rather than handed to the QP.
        let huge = |v: f64| !v.is_finite() || v.abs() > 1e8;
        if huge(values.cost) || gradient.iter().chain(jc.iter()).chain(jh.iter()).any(|&v| huge(v)) {
            return Err("the step is too slow to evaluate (zeta nearly vanishes)".to_owned());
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

    fn values(&self, x: &DVector<f64>) -> Result<Values, String> {
        let mut minimizers = Minimizers::search();
        let point = self.values_on(x.as_slice(), self.problem.intervals, &mut minimizers, false)?;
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

    fn equality_name(&self, i: usize) -> String {
        self.name(i, |names| &names.0).unwrap_or_else(|| format!("equality {i}"))
    }

    fn inequality_name(&self, i: usize) -> String {
        self.name(i, |names| &names.1).unwrap_or_else(|| format!("inequality {i}"))
    }
}

impl<R, const N: usize, const M: usize, const NE: usize> GaitDesign<'_, R, N, M, NE> {
    fn name(&self, i: usize, list: impl Fn(&(Vec<String>, Vec<String>)) -> &Vec<String>) -> Option<String> {
        self.names.lock().ok()?.as_ref().and_then(|names| list(names).get(i).cloned())
    }
}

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
    /// Every constraint's margin, checked on a grid `FINE_GRID` (16) times finer than the
    /// design's (equalities first; scaled as in the NLP; non-negative when it holds).
    pub margins: Vec<(String, f64)>,
    /// Chebyshev intervals of the design grid it converged on.
    pub intervals: usize,
}

/// Designs a gait from `initial` (its columns 2 and up, `theta-`) and `dtheta_minus`.
pub fn design_gait<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    problem: &GaitProblem,
    initial: &Gait<M>,
    dtheta_minus: f64,
    config: &SqpConfig,
) -> Result<DesignedGait<M>, DesignError>
where
    R: VirtualConstraints<N, M, NE>,
{
    design_gait_observed(robot, problem, initial, dtheta_minus, config, &mut |_, _| {})
}

/// [`design_gait`], calling `observe(stats, cost)` at every SQP iteration.
pub fn design_gait_observed<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    problem: &GaitProblem,
    initial: &Gait<M>,
    dtheta_minus: f64,
    config: &SqpConfig,
    observe: &mut dyn FnMut(&SqpStats, f64),
) -> Result<DesignedGait<M>, DesignError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let mut problem = problem.clone();
    let mut x = GaitDesign::new(robot, &problem, initial.degree()).encode(initial, dtheta_minus);
    let mut iterations = 0;
    // Solve, then check every constraint on a grid FINE_GRID times finer; a gait that breaks
    // one between the nodes is solved again, warm, on a grid twice as fine.
    for _ in 0..=MAX_REFINEMENTS {
        let design = GaitDesign::new(robot, &problem, initial.degree());
        let (solution, objective, mut stats) = solve(&design, &x, config, observe)?;
        iterations += stats.iterations;
        stats.iterations = iterations;
        let (equalities, inequalities) =
            design.fine_grid_report(&solution, FINE_GRID * problem.intervals).map_err(DesignError::Evaluation)?;
        let violated: Vec<(String, f64)> = equalities
            .iter()
            .filter(|(_, v)| v.abs() > FINE_GRID_TOLERANCE)
            .map(|(n, v)| (n.clone(), v.abs()))
            .chain(inequalities.iter().filter(|(_, v)| *v < -FINE_GRID_TOLERANCE).map(|(n, v)| (n.clone(), -v)))
            .collect();
        if violated.is_empty() {
            let (gait, dtheta_minus) = design.decode(&solution).map_err(DesignError::Evaluation)?;
            let margins = equalities.into_iter().chain(inequalities).collect();
            return Ok(DesignedGait { gait, dtheta_minus, cost: objective * COST_SCALE, stats, margins, intervals: problem.intervals });
        }
        if problem.intervals * 2 > MAX_INTERVALS {
            return Err(DesignError::Infeasible { violated });
        }
        problem.intervals *= 2;
        x = solution;
    }
    Err(DesignError::Evaluation("the grid refinement did not settle".into()))
}

/// How much finer than the design's the verification grid is.
const FINE_GRID: usize = 16;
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
    observe: &mut dyn FnMut(&SqpStats, f64),
) -> Result<(DVector<f64>, f64, SqpStats), DesignError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let not_converged = |reason, x: &DVector<f64>, stats: SqpStats| DesignError::NotConverged {
        reason,
        iterations: stats.iterations,
        cost: design.cost(x).unwrap_or(f64::NAN),
        stationarity: stats.stationarity,
        violation: stats.violation,
    };
    match minimize_observed(design, x0, config, &mut |stats, objective| observe(stats, objective * COST_SCALE)) {
        SqpOutcome::Converged { x, objective, stats } => Ok((x, objective, stats)),
        SqpOutcome::Infeasible { mut violated, .. } => {
            violated.sort_by(|a, b| b.1.total_cmp(&a.1));
            Err(DesignError::Infeasible { violated })
        }
        SqpOutcome::Stalled { x, stats } => Err(not_converged("stalled", &x, stats)),
        SqpOutcome::IterationLimit { x, stats } => Err(not_converged("hit the iteration limit", &x, stats)),
        SqpOutcome::EvaluationFailed { message, .. } => Err(DesignError::Evaluation(message)),
    }
}
