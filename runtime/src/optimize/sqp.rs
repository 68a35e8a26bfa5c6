//! The SQP iteration (Nocedal and Wright, ch. 18): QP step, L1 merit line search, damped BFGS.

use super::qp::{self, QpError};
use super::{ConstraintIndex, Evaluation, Nlp, Values, violations};
use nalgebra::{DMatrix, DVector};
use std::ops::ControlFlow;

/// Tolerances and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SqpConfig {
    /// At most this many iterations.
    pub max_iterations: usize,
    /// Converged when the Lagrangian's gradient (infinity norm, relative to `1 + |grad f|`) and
    /// the complementarity are below this. The default, 1e-6, is a usual default of SQP
    /// solvers; the gait design's derivatives are exact (dual numbers), so a tighter one is
    /// reachable and costs iterations.
    pub optimality_tolerance: f64,
    /// Converged when no constraint is violated by more than this.
    pub feasibility_tolerance: f64,
    /// Largest step per variable in one iteration (the QP's trust box; it shrinks after a
    /// shortened step and grows back after full ones, never beyond this).
    pub max_step: f64,
}

impl Default for SqpConfig {
    fn default() -> Self {
        Self { max_iterations: 200, optimality_tolerance: 1e-6, feasibility_tolerance: 1e-9, max_step: 1.0 }
    }
}

/// Counters and the final residuals.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SqpStats {
    /// Iterations taken.
    pub iterations: usize,
    /// Evaluations with derivatives.
    pub evaluations: usize,
    /// Evaluations of the values alone (line-search trials).
    pub value_evaluations: usize,
    /// Final `|grad L|_inf / (1 + |grad f|_inf)`.
    pub stationarity: f64,
    /// Final largest constraint violation.
    pub violation: f64,
    /// Final largest `|mu_i g_i|`.
    pub complementarity: f64,
}

/// Sufficient decrease of the merit function along the step (Armijo; Nocedal and Wright's
/// usual `c1`).
const ARMIJO: f64 = 1e-4;
/// The line search halves the step, down to this fraction of it.
const MIN_STEP_FRACTION: f64 = 1e-10;
/// More failed line searches in a row than this (each restarts the Hessian) stop the solve.
const MAX_STALLS: usize = 3;
/// Powell's damping of the BFGS update: the full update when `s'y >= 0.2 s'Bs`, else the
/// mix with `B s` that makes `s'r = 0.2 s'Bs` (Powell 1978; Nocedal and Wright, eq. 18.15).
const POWELL_DAMPING: f64 = 0.2;
/// The self-scaling of the BFGS matrix is at least this factor, so that an `s'y` at the level
/// of rounding cannot wipe out the curvature it learned in the other directions.
const MIN_SELF_SCALING: f64 = 1e-3;
/// The L1 penalty is kept at this multiple of the largest multiplier (Powell's rule wants it
/// above them; the margin keeps the merit exact through small changes of the multipliers).
const PENALTY_MARGIN: f64 = 1.5;
/// The elastic QP's penalty on its slacks is ten times the merit penalty, within these bounds.
const ELASTIC_PENALTY: (f64, f64) = (1.0, 1e4);

/// How the solve ended; `E` is the problem's evaluation error.
#[derive(Debug, Clone, PartialEq)]
pub enum SqpOutcome<E> {
    /// A KKT point within the tolerances.
    Converged {
        /// The solution.
        x: DVector<f64>,
        /// `f(x)`.
        objective: f64,
        /// Counters and residuals.
        stats: SqpStats,
    },
    /// The iteration settled on a point that violates constraints: the problem looks infeasible.
    Infeasible {
        /// Where it stopped.
        x: DVector<f64>,
        /// The violated constraints, with their violations.
        violated: Vec<(ConstraintIndex, f64)>,
        /// Counters and residuals.
        stats: SqpStats,
    },
    /// The line search found no decrease from a feasible point short of the tolerances (the
    /// derivatives are too inaccurate there, or the problem is badly scaled).
    Stalled {
        /// The last iterate.
        x: DVector<f64>,
        /// Counters and residuals.
        stats: SqpStats,
    },
    /// The iteration limit came first.
    IterationLimit {
        /// The last iterate.
        x: DVector<f64>,
        /// Counters and residuals.
        stats: SqpStats,
    },
    /// The observer asked it to stop (a caller's cancel, or a time limit).
    Stopped {
        /// The last iterate.
        x: DVector<f64>,
        /// Counters and residuals.
        stats: SqpStats,
    },
    /// The problem could not be evaluated (at the start or along every step tried).
    EvaluationFailed {
        /// Where.
        x: DVector<f64>,
        /// Why.
        error: E,
    },
    /// The QP subproblem failed, even after restarting the Hessian.
    QpFailed {
        /// Where.
        x: DVector<f64>,
        /// Why.
        error: QpError,
    },
}

fn violation(e: &Evaluation) -> f64 {
    let eq = e.equalities.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
    let ineq = e.inequalities.iter().fold(0.0_f64, |m, g| m.max(-g));
    eq.max(ineq)
}

fn l1_violation(equalities: &DVector<f64>, inequalities: &DVector<f64>) -> f64 {
    equalities.iter().map(|c| c.abs()).sum::<f64>() + inequalities.iter().map(|g| (-g).max(0.0)).sum::<f64>()
}

fn lagrangian_gradient(e: &Evaluation, lambda: &DVector<f64>, mu: &DVector<f64>) -> DVector<f64> {
    &e.gradient - e.equality_jacobian.tr_mul(lambda) - e.inequality_jacobian.tr_mul(mu)
}

/// `-J^T (J J^T)^-1 c`: the least-norm step that zeroes the linearized equalities `c + J d`.
fn second_order_correction(jacobian: &DMatrix<f64>, c: &DVector<f64>) -> Option<DVector<f64>> {
    if c.is_empty() {
        return None;
    }
    let gram = jacobian * jacobian.transpose();
    let y = gram.cholesky()?.solve(c);
    Some(-(jacobian.transpose() * y))
}

/// Minimizes `problem` from `x0` (a warm start may pass a previous solution).
pub fn minimize<P: Nlp + ?Sized>(problem: &P, x0: &DVector<f64>, config: &SqpConfig) -> SqpOutcome<P::Error> {
    minimize_observed(problem, x0, config, &mut |_, _| ControlFlow::Continue(()))
}

/// What sees every SQP iteration's counters and objective (a progress display) and may stop the
/// solve there (a cancel button, a time limit) by answering `Break`.
pub type Observer<'a> = dyn FnMut(&SqpStats, f64) -> ControlFlow<()> + 'a;

/// [`minimize`], calling `observe(stats, objective)` at every iteration; a `Break` from it ends
/// the solve with [`SqpOutcome::Stopped`].
pub fn minimize_observed<P: Nlp + ?Sized>(
    problem: &P,
    x0: &DVector<f64>,
    config: &SqpConfig,
    observe: &mut Observer<'_>,
) -> SqpOutcome<P::Error> {
    let n = problem.dimension();
    let mut x = x0.clone();
    let mut stats = SqpStats::default();
    let mut current = match problem.evaluate(&x) {
        Ok(e) => e,
        Err(error) => return SqpOutcome::EvaluationFailed { x, error },
    };
    stats.evaluations += 1;
    let mut hessian = DMatrix::<f64>::identity(n, n);
    let mut rho = 1.0_f64;
    let mut stalled = 0;
    // The trust box adapts: it shrinks to the step the line search accepted, so the next QP
    // stays where its linearization held, and grows back after full steps.
    let mut trust = config.max_step;
    for iteration in 0..config.max_iterations {
        stats.iterations = iteration;
        let step = match qp_step(&current, &mut hessian, rho, trust) {
            Ok(step) => step,
            Err(error) => return SqpOutcome::QpFailed { x, error },
        };
        let (lambda, mu) = (step.equality_multipliers.clone(), step.inequality_multipliers.clone());
        let grad_l = lagrangian_gradient(&current, &lambda, &mu);
        stats.stationarity = grad_l.amax() / (1.0 + current.gradient.amax());
        stats.violation = violation(&current);
        stats.complementarity = mu.iter().zip(current.inequalities.iter()).fold(0.0_f64, |m, (u, g)| m.max((u * g).abs()));
        if observe(&stats, current.objective).is_break() {
            return SqpOutcome::Stopped { x, stats };
        }
        if stats.stationarity < config.optimality_tolerance
            && stats.violation < config.feasibility_tolerance
            && stats.complementarity < config.optimality_tolerance * (1.0 + current.objective.abs())
        {
            return SqpOutcome::Converged { x, objective: current.objective, stats };
        }
        rho = powell_penalty(rho, lambda.amax().max(mu.amax()));
        let d = step.step;
        let Some((x_new, next)) = line_search(problem, &x, &d, &current, rho, &mut stats) else {
            stalled += 1;
            if stalled > MAX_STALLS {
                break;
            }
            hessian = DMatrix::identity(n, n) * hessian.diagonal().amax().max(1.0);
            continue;
        };
        stalled = 0;
        trust = adapt_trust(trust, (&x_new - &x).amax(), d.amax(), config.max_step);
        let y = lagrangian_gradient(&next, &lambda, &mu) - &grad_l;
        damped_bfgs(&mut hessian, &(&x_new - &x), &y);
        x = x_new;
        current = next;
    }
    stats.violation = violation(&current);
    if stats.violation > config.feasibility_tolerance.max(1e-6) && stalled > MAX_STALLS {
        let values = Values { objective: current.objective, equalities: current.equalities, inequalities: current.inequalities };
        return SqpOutcome::Infeasible { x, violated: violations(&values, config.feasibility_tolerance), stats };
    }
    if stalled > MAX_STALLS {
        return SqpOutcome::Stalled { x, stats };
    }
    stats.iterations = config.max_iterations;
    SqpOutcome::IterationLimit { x, stats }
}

/// The QP step at `current`. A badly conditioned quasi-Newton matrix can defeat the
/// interior-point QP; it is restarted from a scaled identity (and then the identity with a
/// smaller box) before giving up.
fn qp_step(current: &Evaluation, hessian: &mut DMatrix<f64>, rho: f64, trust: f64) -> Result<qp::QpStep, QpError> {
    let n = hessian.nrows();
    let subproblem = |hessian: &DMatrix<f64>, trust: f64| {
        qp::solve(
            hessian,
            &current.gradient,
            &current.equalities,
            &current.equality_jacobian,
            &current.inequalities,
            &current.inequality_jacobian,
            rho.clamp(ELASTIC_PENALTY.0, ELASTIC_PENALTY.1) * 10.0,
            trust,
        )
    };
    match subproblem(hessian, trust) {
        Ok(step) => Ok(step),
        Err(_) => {
            *hessian = DMatrix::identity(n, n) * hessian.diagonal().abs().mean().max(1.0);
            subproblem(hessian, trust).or_else(|_| subproblem(&DMatrix::identity(n, n), 0.1 * trust))
        }
    }
}

/// The L1 merit's penalty, kept above every multiplier (`largest`). Powell's rule lets it come
/// back down after a spike in the multipliers; a penalty stuck far above them makes every step
/// along a curved constraint look bad and stalls the line search.
fn powell_penalty(rho: f64, largest: f64) -> f64 {
    let target = PENALTY_MARGIN * largest;
    if rho < 1.1 * largest { target } else { target.max(0.5 * (rho + target)) }
}

/// Backtracking on the L1 merit `f + rho |violation|_1` from `x` along `d` (Armijo), with a
/// second-order correction of the full step against the Maratos effect. Trial points are
/// judged by their values alone; derivatives are evaluated only at the point accepted.
fn line_search<P: Nlp + ?Sized>(
    problem: &P,
    x: &DVector<f64>,
    d: &DVector<f64>,
    current: &Evaluation,
    rho: f64,
    stats: &mut SqpStats,
) -> Option<(DVector<f64>, Evaluation)> {
    let merit = |v: &Values| v.objective + rho * l1_violation(&v.equalities, &v.inequalities);
    let slope = current.gradient.dot(d) - rho * l1_violation(&current.equalities, &current.inequalities);
    let phi0 = current.objective + rho * l1_violation(&current.equalities, &current.inequalities);
    let accept = |trial: DVector<f64>, stats: &mut SqpStats| {
        stats.evaluations += 1;
        problem.evaluate(&trial).ok().map(|e| (trial, e))
    };
    let mut alpha = 1.0;
    let mut accepted = None;
    while alpha > MIN_STEP_FRACTION && accepted.is_none() {
        let trial = x + d * alpha;
        stats.value_evaluations += 1;
        if let Ok(v) = problem.values(&trial) {
            if merit(&v) <= phi0 + ARMIJO * alpha * slope.min(0.0) || d.amax() * alpha < 1e-14 {
                accepted = accept(trial, stats);
            } else if alpha == 1.0 {
                // Pull the full step back onto the curved equality constraints by a
                // least-norm correction.
                if let Some(corrected) = second_order_correction(&current.equality_jacobian, &v.equalities).map(|c| &trial + c) {
                    stats.value_evaluations += 1;
                    if problem.values(&corrected).is_ok_and(|vc| merit(&vc) <= phi0 + ARMIJO * slope.min(0.0)) {
                        accepted = accept(corrected, stats);
                    }
                }
            }
        }
        alpha *= 0.5;
    }
    accepted
}

/// The trust box after a step of size `taken` along a QP step of size `full`: down to what the
/// line search accepted (at most halving, never below a thousandth of the largest), doubled
/// after a full step that reached the box.
fn adapt_trust(trust: f64, taken: f64, full: f64, max_step: f64) -> f64 {
    if taken < 0.99 * full {
        taken.max(0.5 * trust).max(1e-3 * max_step)
    } else if taken >= 0.9 * trust {
        (2.0 * trust).min(max_step)
    } else {
        trust
    }
}

/// Powell's damped BFGS update of the Lagrangian's Hessian with step `s` and gradient change
/// `y`; a result that rounding left indefinite restarts from a scaled identity (the QP needs it
/// positive definite).
///
/// When the model's curvature along `s` exceeds the measured one (`0 < s'y < s'Bs`), the
/// matrix is first scaled by `s'y / s'Bs` (restricted self-scaling: Al-Baali, Comput. Optim.
/// Appl. 9, 1998). BFGS corrects an overestimate slowly, and Powell's damping caps each
/// correction at a factor of five, so a Hessian inflated by one step with large multipliers
/// took steps that grew only geometrically, from 1e-6 of the box, for a dozen iterations.
fn damped_bfgs(hessian: &mut DMatrix<f64>, s: &DVector<f64>, y: &DVector<f64>) {
    let n = hessian.nrows();
    let mut bs = &*hessian * s;
    let mut sbs = s.dot(&bs);
    let sy = s.dot(y);
    if sy > 0.0 && sy < sbs {
        let scale = (sy / sbs).max(MIN_SELF_SCALING);
        *hessian *= scale;
        bs *= scale;
        sbs *= scale;
    }
    if sbs > 1e-300 {
        let theta = if sy >= POWELL_DAMPING * sbs { 1.0 } else { (1.0 - POWELL_DAMPING) * sbs / (sbs - sy) };
        let r = y * theta + &bs * (1.0 - theta);
        let sr = s.dot(&r);
        if sr > 1e-300 {
            let updated = &*hessian - &bs * bs.transpose() / sbs + &r * r.transpose() / sr;
            let updated = (&updated + updated.transpose()) * 0.5;
            *hessian =
                if updated.clone().cholesky().is_some() { updated } else { DMatrix::identity(n, n) * hessian.diagonal().amax().max(1.0) };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{SqpConfig, SqpOutcome, minimize, minimize_observed};
    use crate::optimize::{ConstraintIndex, Evaluation, Nlp};
    use nalgebra::{DMatrix, DVector, dmatrix, dvector};
    use std::convert::Infallible;
    use std::ops::ControlFlow;

    /// Hock and Schittkowski problem 71: `min x1 x4 (x1 + x2 + x3) + x3` with
    /// `x1 x2 x3 x4 >= 25`, `sum x^2 = 40`, `1 <= x <= 5`; optimum 17.0140173.
    struct Hs071;

    impl Nlp for Hs071 {
        type Error = Infallible;
        fn dimension(&self) -> usize {
            4
        }
        fn evaluate(&self, x: &DVector<f64>) -> Result<Evaluation, Infallible> {
            let (a, b, c, d) = (x[0], x[1], x[2], x[3]);
            let mut inequalities = vec![a * b * c * d - 25.0];
            let mut rows = vec![vec![b * c * d, a * c * d, a * b * d, a * b * c]];
            for i in 0..4 {
                inequalities.push(x[i] - 1.0);
                inequalities.push(5.0 - x[i]);
                let mut up = vec![0.0; 4];
                up[i] = 1.0;
                let down = up.iter().map(|v| -v).collect();
                rows.push(up);
                rows.push(down);
            }
            Ok(Evaluation {
                objective: a * d * (a + b + c) + c,
                gradient: dvector![d * (2.0 * a + b + c), a * d, a * d + 1.0, a * (a + b + c)],
                equalities: dvector![x.norm_squared() - 40.0],
                equality_jacobian: dmatrix![2.0 * a, 2.0 * b, 2.0 * c, 2.0 * d],
                inequalities: DVector::from_vec(inequalities),
                inequality_jacobian: DMatrix::from_fn(9, 4, |i, j| rows[i][j]),
            })
        }
    }

    #[test]
    fn solves_hock_schittkowski_71() {
        match minimize(&Hs071, &dvector![1.0, 5.0, 5.0, 1.0], &SqpConfig::default()) {
            SqpOutcome::Converged { x, objective, stats } => {
                assert!((objective - 17.014_017_3).abs() < 1e-6, "f = {objective}");
                let expected = dvector![1.0, 4.742_999_4, 3.821_150_3, 1.379_408_2];
                assert!((x - expected).amax() < 1e-5, "after {} iterations", stats.iterations);
                assert!(stats.violation < 1e-9 && stats.stationarity < 1e-8);
            }
            other => panic!("expected convergence, got {other:?}"),
        }
    }

    /// The Rosenbrock valley on the disc `x^2 + y^2 <= 1`: optimum near (0.7864, 0.6177).
    struct DiscRosenbrock;

    impl Nlp for DiscRosenbrock {
        type Error = Infallible;
        fn dimension(&self) -> usize {
            2
        }
        fn evaluate(&self, x: &DVector<f64>) -> Result<Evaluation, Infallible> {
            let (a, b) = (x[0], x[1]);
            Ok(Evaluation {
                objective: (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2),
                gradient: dvector![-2.0 * (1.0 - a) - 400.0 * a * (b - a * a), 200.0 * (b - a * a)],
                equalities: DVector::zeros(0),
                equality_jacobian: DMatrix::zeros(0, 2),
                inequalities: dvector![1.0 - a * a - b * b],
                inequality_jacobian: dmatrix![-2.0 * a, -2.0 * b],
            })
        }
    }

    #[test]
    fn follows_a_curved_valley_to_an_active_constraint() {
        match minimize(&DiscRosenbrock, &dvector![-0.5, 0.5], &SqpConfig { max_iterations: 300, ..SqpConfig::default() }) {
            SqpOutcome::Converged { x, .. } => {
                assert!((x[0] - 0.786_4).abs() < 1e-3 && (x[1] - 0.617_7).abs() < 1e-3, "x = {x}");
                // Complementarity below 1e-8 with a multiplier of about 0.4 allows g = 1 - |x|^2 of a few 1e-8.
                assert!((x.norm() - 1.0).abs() < 5e-8, "on the boundary: {x}, norm {}", x.norm());
            }
            other => panic!("expected convergence, got {other:?}"),
        }
    }

    /// `x >= 1` and `x <= 0` cannot both hold.
    struct Contradiction;

    impl Nlp for Contradiction {
        type Error = Infallible;
        fn dimension(&self) -> usize {
            1
        }
        fn evaluate(&self, x: &DVector<f64>) -> Result<Evaluation, Infallible> {
            Ok(Evaluation {
                objective: x[0] * x[0],
                gradient: dvector![2.0 * x[0]],
                equalities: DVector::zeros(0),
                equality_jacobian: DMatrix::zeros(0, 1),
                inequalities: dvector![x[0] - 1.0, -x[0]],
                inequality_jacobian: dmatrix![1.0; -1.0],
            })
        }
    }

    #[test]
    fn an_infeasible_problem_names_its_violated_constraints() {
        match minimize(&Contradiction, &dvector![3.0], &SqpConfig { max_iterations: 50, ..SqpConfig::default() }) {
            SqpOutcome::Infeasible { violated, .. } => {
                assert!(!violated.is_empty());
                assert!(violated.iter().all(|(i, v)| matches!(i, ConstraintIndex::Inequality(0 | 1)) && *v > 0.0), "{violated:?}");
            }
            other => panic!("expected an infeasible outcome, got {other:?}"),
        }
    }

    #[test]
    fn an_overestimated_hessian_is_scaled_down_to_the_measured_curvature() {
        // The model's curvature is 100 in every direction, the measured one along s is 1: the
        // matrix is scaled by 1/100 and then meets the secant condition B s = y exactly; without
        // the scaling, Powell's damping would have left s'Bs = 20 and the other direction at 100.
        let mut hessian = DMatrix::<f64>::identity(2, 2) * 100.0;
        let (s, y) = (dvector![1.0, 0.0], dvector![1.0, 0.0]);
        super::damped_bfgs(&mut hessian, &s, &y);
        assert!((&hessian * &s - &y).amax() < 1e-12, "{hessian}");
        assert!((hessian[(1, 1)] - 1.0).abs() < 1e-12, "{hessian}");
        // Negative curvature is Powell's case: no scaling, and s'Bs drops to a fifth.
        let mut hessian = DMatrix::<f64>::identity(2, 2) * 100.0;
        super::damped_bfgs(&mut hessian, &s, &-y);
        assert!((s.dot(&(&hessian * &s)) - 20.0).abs() < 1e-9 && (hessian[(1, 1)] - 100.0).abs() < 1e-12, "{hessian}");
    }

    #[test]
    fn the_iteration_limit_is_a_typed_outcome() {
        let outcome = minimize(&Hs071, &dvector![1.0, 5.0, 5.0, 1.0], &SqpConfig { max_iterations: 2, ..SqpConfig::default() });
        assert!(matches!(outcome, SqpOutcome::IterationLimit { .. }), "{outcome:?}");
    }

    #[test]
    fn an_observer_that_answers_break_stops_the_solve_where_it_is() {
        let mut seen = 0;
        let outcome = minimize_observed(&Hs071, &dvector![1.0, 5.0, 5.0, 1.0], &SqpConfig::default(), &mut |stats, _| {
            seen += 1;
            if stats.iterations == 3 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
        });
        let SqpOutcome::Stopped { x, stats } = outcome else { panic!("not stopped: {outcome:?}") };
        assert_eq!((stats.iterations, seen), (3, 4));
        // It stopped short of the optimum it reaches when let run.
        let SqpOutcome::Converged { x: optimum, .. } = minimize(&Hs071, &dvector![1.0, 5.0, 5.0, 1.0], &SqpConfig::default()) else {
            panic!("HS071 converges")
        };
        assert!((x - optimum).amax() > 1e-6);
    }
}
