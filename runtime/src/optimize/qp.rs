//! The SQP subproblem, assembled once as a dense QP ([`Dense`]) and solved by the dense
//! active-set method ([`active_set`]), which is exact and takes about a twentieth of an
//! interior-point solve's instructions at this size. An elastic form with many slacks goes to
//! the interior point that eliminates them ([`super::elastic`]); clarabel takes the QP should
//! those fail or the active-set method stall.

use super::active_set::{self, ActiveSetError, Solution};
use super::elastic::{ElasticError, ElasticQp};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};

/// Why a QP subproblem has no step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    /// clarabel found the linearized constraints inconsistent (primal infeasible). The elastic
    /// form is solved then, so this reaches a caller only if that is reported so too.
    #[error("the linearized constraints are inconsistent")]
    Inconsistent,
    /// clarabel stopped for another reason (iteration limit, numerical trouble, dual
    /// infeasibility), named by its status.
    #[error("clarabel stopped with status {status}")]
    Solver {
        /// clarabel's status.
        status: String,
    },
    /// clarabel refused the problem's data or settings.
    #[error("clarabel refused the subproblem: {message}")]
    Setup {
        /// clarabel's message.
        message: String,
    },
}

/// clarabel's interior-point iterations per subproblem (clarabel's own default).
const QP_MAX_ITERATIONS: u32 = 200;

/// The elastic slacks' curvature, relative to their penalty: the active-set method needs a
/// positive definite Hessian, and at this size the slacks' multipliers (`rho + eps s`) differ
/// from the l1 form's (`rho`) by a relative `1e-6 s`.
const ELASTIC_CURVATURE: f64 = 1e-6;

/// The elastic form's solves by the active-set method before the interior point takes it: a
/// QP whose step violates many rows `d = 0` satisfies (a design's first steps, with a small
/// penalty) finds their slacks a few at a time, each round a larger dense QP, where the
/// interior point solves the full elastic form at once.
const SLACK_ROUNDS: usize = 2;

/// The most slacks, per step variable, the active-set method carries: its dense QP costs the
/// cube of its size, where the interior point's work grows with the rows only linearly. (A RABBIT design's
/// elastic QPs start with up to 200 slacks on 18 variables and took twice as long densely;
/// the three-link's that succeed start with 4 to 12 on 8.)
const MAX_SLACKS_PER_VARIABLE: usize = 2;

/// The step and the multipliers of the linearized constraints.
pub(crate) struct QpStep {
    pub(crate) step: DVector<f64>,
    /// Multipliers `lambda` of `c + J d = 0` in `L = f - lambda' c - mu' g`.
    pub(crate) equality_multipliers: DVector<f64>,
    /// Multipliers `mu >= 0` of `g + J d >= 0`.
    pub(crate) inequality_multipliers: DVector<f64>,
}

/// A sparse matrix assembled column by column, for clarabel's CSC.
struct Columns {
    rows: usize,
    columns: Vec<Vec<(usize, f64)>>,
}

impl Columns {
    fn new(rows: usize, columns: usize) -> Self {
        Self { rows, columns: vec![Vec::new(); columns] }
    }

    fn set(&mut self, row: usize, column: usize, value: f64) {
        if value != 0.0 {
            self.columns[column].push((row, value));
        }
    }

    fn csc(mut self) -> CscMatrix<f64> {
        let mut colptr = Vec::with_capacity(self.columns.len() + 1);
        let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
        colptr.push(0);
        for column in &mut self.columns {
            column.sort_by_key(|&(row, _)| row);
            for &(row, value) in column.iter() {
                rowval.push(row);
                nzval.push(value);
            }
            colptr.push(rowval.len());
        }
        CscMatrix::new(self.rows, self.columns.len(), colptr, rowval, nzval)
    }
}

/// The SQP step: `min 1/2 d'Bd + g'd` subject to `c + Jc d = 0`, `h + Jh d >= 0` and
/// `|d_i| <= trust` (a box that keeps a poor Hessian from throwing the step far away).
///
/// When those linearizations are inconsistent, the QP is solved in elastic form (as SNOPT
/// does): `+ rho (1'(p + n) + 1'v) + (eps/2) |(p, n, v)|^2` with `c + Jc d = p - n`,
/// `h + Jh d + v >= 0`, `p, n, v >= 0`, which is always feasible; the small curvature
/// ([`ELASTIC_CURVATURE`]) is what the active-set method needs.
///
/// Most of a gait design's hundreds of path constraints are far from active, so an inequality
/// that holds everywhere in the box (`h_i - trust |Jh_i|_1 > 0`) cannot be active and is left
/// out. Clarabel's time grows with every row, so it also works on a working set: of the rest,
/// those not active at `d = 0` join only once a step violates them. Each left-out
/// constraint holds at the final step with multiplier zero, so the step is the full QP's.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve(
    hessian: &DMatrix<f64>,
    gradient: &DVector<f64>,
    c: &DVector<f64>,
    jc: &DMatrix<f64>,
    h: &DVector<f64>,
    jh: &DMatrix<f64>,
    rho: f64,
    trust: f64,
) -> Result<QpStep, QpError> {
    // A row's reach over the box, `trust |Jh_i|_1`, summed column by column (the matrix is
    // stored so).
    let reach = super::rows::row_sums_of_magnitudes(jh);
    // (NaN counts as possibly active, so that the QP sees it and fails loudly.)
    let not_positive = |x: f64| x.is_nan() || x <= 0.0;
    let candidates: Vec<usize> = (0..h.len()).filter(|&i| not_positive(h[i] - trust * reach[i])).collect();
    let screened = Subproblem { hessian, gradient, c, jc, h, jh, kept: &candidates, trust };
    let mut elastic = match screened.assemble(None).active_set() {
        Ok(solution) => return Ok(screened.step(&solution)),
        Err(ActiveSetError::Infeasible) => match screened.elastic_active_set(rho).or_else(|_| screened.elastic_interior_point(rho)) {
            Ok(step) => return Ok(step),
            Err(_) => Some(rho),
        },
        // (Degenerate, or a Hessian clarabel may still take: clarabel decides.)
        Err(ActiveSetError::NotPositiveDefinite | ActiveSetError::Stalled) => None,
    };
    // Constraint generation: start from those active or violated now, add whichever the step
    // violates, solve again; at the end every one left out holds with multiplier zero.
    let mut kept: Vec<usize> = candidates.iter().copied().filter(|&i| not_positive(h[i])).collect();
    loop {
        let subproblem = Subproblem { hessian, gradient, c, jc, h, jh, kept: &kept, trust };
        let every = subproblem.every_slack();
        let elastic_form = |rho: Option<f64>| subproblem.assemble(rho.map(|rho| Elastic { rho, slacks: &every }));
        let step = match elastic_form(elastic).interior_point() {
            Ok(solution) => subproblem.step(&solution),
            // Inconsistent linearizations, or an interior-point iteration that stalled: from
            // here on, the elastic form (its slacks make it feasible and better conditioned).
            Err(QpError::Inconsistent | QpError::Solver { .. }) if elastic.is_none() => {
                if let Ok(step) = screened.elastic_interior_point(rho) {
                    return Ok(step);
                }
                elastic = Some(rho);
                subproblem.step(&elastic_form(elastic).interior_point()?)
            }
            Err(e) => return Err(e),
        };
        let violated: Vec<usize> = candidates
            .iter()
            .copied()
            .filter(|&i| kept.binary_search(&i).is_err() && h[i] + jh.row(i).dot(&step.step.transpose()) < 0.0)
            .collect();
        if violated.is_empty() {
            return Ok(step);
        }
        kept.extend(violated);
        kept.sort_unstable();
    }
}

/// One QP, with the inequalities `kept`.
struct Subproblem<'a> {
    hessian: &'a DMatrix<f64>,
    gradient: &'a DVector<f64>,
    c: &'a DVector<f64>,
    jc: &'a DMatrix<f64>,
    h: &'a DVector<f64>,
    jh: &'a DMatrix<f64>,
    kept: &'a [usize],
    trust: f64,
}

/// A QP as both solvers take it: `min 1/2 x'Gx + a'x` subject to `N x = b` (the first
/// `equalities` rows) and `N x >= b` (the rest); `x` is the step, then any elastic slacks.
struct Dense {
    g: DMatrix<f64>,
    a: DVector<f64>,
    normals: DMatrix<f64>,
    bounds: DVector<f64>,
    equalities: usize,
    /// The slacks' rows `s >= 0`, where the active-set method starts.
    slack_bounds: Vec<usize>,
}

/// An elastic slack: its row and its coefficient there (`-1` for `p`, `+1` for `n` and `v`).
type Slack = (usize, f64);

/// The elastic form's penalty and the slacks it has.
#[derive(Clone, Copy)]
struct Elastic<'s> {
    rho: f64,
    slacks: &'s [Slack],
}

impl Subproblem<'_> {
    /// The QP on the inequalities `kept` (those that might be active; the rest hold with
    /// multiplier zero) and the trust box; in elastic form if given.
    /// Rows: `Jc d (- p + n) = -c`, `Jh_i d (+ v_i) >= -h_i`, the slacks `>= 0`, `+-d_j >= -trust`.
    fn assemble(&self, elastic: Option<Elastic<'_>>) -> Dense {
        let (n, me, mi) = (self.gradient.len(), self.c.len(), self.kept.len());
        let (slacks, rho) = elastic.map_or((&[][..], 0.0), |e| (e.slacks, e.rho));
        let ns = slacks.len();
        let total = n + ns;
        let mut g = DMatrix::zeros(total, total);
        g.view_mut((0, 0), (n, n)).copy_from(self.hessian);
        let mut a = DVector::from_element(total, rho);
        a.rows_mut(0, n).copy_from(self.gradient);
        let rows = me + mi + ns + 2 * n;
        let mut normals = DMatrix::zeros(rows, total);
        let mut bounds = DVector::zeros(rows);
        normals.view_mut((0, 0), (me, n)).copy_from(self.jc);
        bounds.rows_mut(0, me).copy_from(&-self.c);
        for (k, &i) in self.kept.iter().enumerate() {
            normals.view_mut((me + k, 0), (1, n)).copy_from(&self.jh.row(i));
            bounds[me + k] = -self.h[i];
        }
        for (k, &(row, sign)) in slacks.iter().enumerate() {
            g[(n + k, n + k)] = ELASTIC_CURVATURE * rho;
            normals[(row, n + k)] = sign;
            normals[(me + mi + k, n + k)] = 1.0;
        }
        for j in 0..n {
            let r = me + mi + ns + 2 * j;
            normals[(r, j)] = -1.0;
            normals[(r + 1, j)] = 1.0;
            bounds[r] = -self.trust;
            bounds[r + 1] = -self.trust;
        }
        Dense { g, a, normals, bounds, equalities: me, slack_bounds: (me + mi..me + mi + ns).collect() }
    }

    /// The elastic form's slacks: `p` and `n` for each equality, `v` for each inequality.
    fn every_slack(&self) -> Vec<Slack> {
        let (me, mi) = (self.c.len(), self.kept.len());
        (0..me).flat_map(|i| [(i, -1.0), (i, 1.0)]).chain((me..me + mi).map(|row| (row, 1.0))).collect()
    }

    /// The elastic form by the active-set method, with the slacks it needs generated: it starts
    /// with those of the rows `d = 0` violates (an equality's on the side of its residual), which
    /// make it feasible. A slack left out is right to be (zero, with its bound's multiplier
    /// `rho - k u >= 0`, `k` its coefficient and `u` its row's multiplier) unless `k u > rho`;
    /// those join and it is solved again, so the step is the full elastic QP's. It gives up
    /// (for the interior point) after [`SLACK_ROUNDS`] or past [`MAX_SLACKS_PER_VARIABLE`].
    fn elastic_active_set(&self, rho: f64) -> Result<QpStep, ActiveSetError> {
        let me = self.c.len();
        let mut slacks: Vec<Slack> = (0..me).filter(|&i| self.c[i] != 0.0).map(|i| (i, -self.c[i].signum())).collect();
        slacks.extend((0..self.kept.len()).filter(|&k| self.h[self.kept[k]] < 0.0).map(|k| (me + k, 1.0)));
        for _ in 0..SLACK_ROUNDS {
            if slacks.len() > MAX_SLACKS_PER_VARIABLE * self.gradient.len() {
                break;
            }
            let solution = self.assemble(Some(Elastic { rho, slacks: &slacks })).active_set()?;
            let missing: Vec<Slack> = self
                .every_slack()
                .into_iter()
                .filter(|&(row, k)| k * solution.multipliers[row] > rho && !slacks.contains(&(row, k)))
                .collect();
            if missing.is_empty() {
                return Ok(self.step(&solution));
            }
            slacks.extend(missing);
        }
        Err(ActiveSetError::Stalled)
    }

    /// The elastic form by the interior point that eliminates the slacks ([`ElasticQp`]), on
    /// every row kept at once (its cost grows with the rows only linearly). An equality's
    /// elastic pair `c + Jc d = p - n` is the two rows `c + Jc d + n >= 0` and
    /// `-(c + Jc d) + p >= 0` (at the minimum one of `p`, `n` is zero), and its multiplier the
    /// difference of theirs.
    fn elastic_interior_point(&self, rho: f64) -> Result<QpStep, ElasticError> {
        let (n, me) = (self.gradient.len(), self.c.len());
        let m = 2 * me + self.kept.len();
        let mut rows = DMatrix::zeros(m, n);
        let mut offsets = DVector::zeros(m);
        for j in 0..me {
            rows.row_mut(2 * j).copy_from(&self.jc.row(j));
            rows.row_mut(2 * j + 1).copy_from(&-self.jc.row(j));
            offsets[2 * j] = self.c[j];
            offsets[2 * j + 1] = -self.c[j];
        }
        for (k, &i) in self.kept.iter().enumerate() {
            rows.row_mut(2 * me + k).copy_from(&self.jh.row(i));
            offsets[2 * me + k] = self.h[i];
        }
        let qp = ElasticQp {
            hessian: self.hessian,
            gradient: self.gradient,
            rows,
            offsets,
            penalty: rho,
            curvature: ELASTIC_CURVATURE * rho,
            trust: self.trust,
        };
        let solution = qp.solve()?;
        let u = &solution.multipliers;
        let mut inequality_multipliers = DVector::zeros(self.h.len());
        for (k, &i) in self.kept.iter().enumerate() {
            inequality_multipliers[i] = u[2 * me + k];
        }
        Ok(QpStep {
            step: solution.step,
            equality_multipliers: DVector::from_fn(me, |j, _| u[2 * j] - u[2 * j + 1]),
            inequality_multipliers,
        })
    }

    /// The step and the original rows' multipliers from a solution of [`Self::assemble`]'s QP.
    fn step(&self, solution: &Solution) -> QpStep {
        let (n, me) = (self.gradient.len(), self.c.len());
        let mut inequality_multipliers = DVector::zeros(self.h.len());
        for (k, &i) in self.kept.iter().enumerate() {
            inequality_multipliers[i] = solution.multipliers[me + k];
        }
        QpStep {
            step: solution.x.rows(0, n).into_owned(),
            equality_multipliers: solution.multipliers.rows(0, me).into_owned(),
            inequality_multipliers,
        }
    }
}

impl Dense {
    fn active_set(&self) -> Result<Solution, ActiveSetError> {
        active_set::solve(&self.g, &self.a, &self.normals, &self.bounds, self.equalities, &self.slack_bounds)
    }

    /// By clarabel, as `-N x + s = -b` with `s` in the zero cone (equalities) or the
    /// nonnegative one, whose dual `z` is then `u`.
    fn interior_point(&self) -> Result<Solution, QpError> {
        let (rows, total) = self.normals.shape();
        let mut p = Columns::new(total, total);
        for j in 0..total {
            for i in 0..=j {
                p.set(i, j, self.g[(i, j)]);
            }
        }
        let mut a = Columns::new(rows, total);
        for j in 0..total {
            for i in 0..rows {
                a.set(i, j, -self.normals[(i, j)]);
            }
        }
        let b: Vec<f64> = self.bounds.iter().map(|v| -v).collect();
        let cones = [SupportedConeT::ZeroConeT(self.equalities), SupportedConeT::NonnegativeConeT(rows - self.equalities)];
        let setup = |e: &dyn std::fmt::Debug| QpError::Setup { message: format!("{e:?}") };
        let settings = DefaultSettingsBuilder::default().verbose(false).max_iter(QP_MAX_ITERATIONS).build().map_err(|e| setup(&e))?;
        let mut solver = DefaultSolver::new(&p.csc(), self.a.as_slice(), &a.csc(), &b, &cones, settings).map_err(|e| setup(&e))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => return Err(QpError::Inconsistent),
            status => return Err(QpError::Solver { status: format!("{status:?}") }),
        }
        Ok(Solution { x: DVector::from_column_slice(&solver.solution.x), multipliers: DVector::from_column_slice(&solver.solution.z) })
    }
}

#[cfg(test)]
mod tests {
    use super::{ActiveSetError, Dense, QpError, Solution, Subproblem, solve};
    use nalgebra::{DMatrix, DVector};

    /// `x` and `u` are the KKT point of `qp` to rounding: `G x + a = N' u`, every row held,
    /// inequality multipliers `>= 0` and zero off their rows.
    fn assert_kkt(qp: &Dense, solution: &Solution, seed: u64) {
        let (x, u) = (&solution.x, &solution.multipliers);
        let stationarity = &qp.g * x + &qp.a - qp.normals.transpose() * u;
        assert!(stationarity.amax() < 1e-9 * (1.0 + qp.a.amax()), "seed {seed}: stationarity {}", stationarity.amax());
        let slack = &qp.normals * x - &qp.bounds;
        for (i, (&s, &m)) in slack.iter().zip(u.iter()).enumerate() {
            if i < qp.equalities {
                assert!(s.abs() < 1e-12, "seed {seed}: equality {i} off by {s}");
            } else {
                assert!(s > -1e-12 && m >= 0.0 && (s * m).abs() < 1e-10, "seed {seed}: row {i}: slack {s}, multiplier {m}");
            }
        }
    }

    /// Hessian, gradient, equalities and their Jacobian, inequalities and theirs.
    type Qp = (DMatrix<f64>, DVector<f64>, DVector<f64>, DMatrix<f64>, DVector<f64>, DMatrix<f64>);

    /// A seeded QP in 4 variables with one equality and 150 inequalities, a few of them active.
    fn problem(seed: u64) -> Qp {
        let mut state = seed;
        let mut next = || {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let a = DMatrix::from_fn(4, 4, |_, _| next());
        let hessian = &a * a.transpose() + DMatrix::identity(4, 4);
        let gradient = DVector::from_fn(4, |_, _| 4.0 * next());
        let (c, jc) = (DVector::from_element(1, 0.02), DMatrix::from_fn(1, 4, |_, _| next()));
        let jh = DMatrix::from_fn(150, 4, |_, _| next());
        let h = DVector::from_fn(150, |i, _| if i % 30 == 0 { 0.01 } else { 0.05 + next().abs() });
        (hessian, gradient, c, jc, h, jh)
    }

    /// The active-set step (and, where the rows left out matter, the working set) against
    /// clarabel on every row, over seeds and trust boxes that make the box active or not.
    #[test]
    fn the_active_set_step_is_the_full_interior_point_problems() {
        let (mut active_rows, mut inconsistent) = (0, 0);
        for seed in 1..40 {
            let (hessian, gradient, c, jc, h, jh) = problem(seed);
            let trust = [0.02, 0.2, 5.0][seed as usize % 3];
            let step = solve(&hessian, &gradient, &c, &jc, &h, &jh, 10.0, trust).expect("solves");
            let all: Vec<usize> = (0..h.len()).collect();
            let full = Subproblem { hessian: &hessian, gradient: &gradient, c: &c, jc: &jc, h: &h, jh: &jh, kept: &all, trust };
            let full = match full.assemble(None).interior_point() {
                Ok(solution) => full.step(&solution),
                // The equality out of the box's reach: both methods must say so, and the
                // elastic step is clarabel's on the same elastic QP, and its KKT point.
                Err(QpError::Inconsistent) => {
                    let plain = full.assemble(None);
                    assert!(plain.active_set().is_err_and(|e| e == ActiveSetError::Infeasible));
                    let every = full.every_slack();
                    let elastic = full.assemble(Some(super::Elastic { rho: 10.0, slacks: &every }));
                    let reference = elastic.interior_point().expect("the elastic QP is feasible");
                    assert!((&step.step - reference.x.rows(0, 4)).amax() < 1e-5, "seed {seed}: {} vs {}", step.step, reference.x);
                    let exact = elastic.active_set().expect("solves");
                    assert_kkt(&elastic, &exact, seed);
                    inconsistent += 1;
                    continue;
                }
                Err(e) => panic!("seed {seed}: {e}"),
            };
            // Clarabel's to its accuracy (its iterate stops short of the rows' boundaries, about
            // 1e-6 here), and no worse an objective...
            assert!((&step.step - &full.step).amax() < 1e-5, "seed {seed}: {} vs {}", step.step, full.step);
            let objective = |d: &DVector<f64>| 0.5 * d.dot(&(&hessian * d)) + gradient.dot(d);
            assert!(objective(&step.step) <= objective(&full.step) + 1e-12, "seed {seed}");
            // ... and, what proves it the minimum, a KKT point to rounding: B d + g = Jc' lambda + Jh' mu + the box's
            // multipliers (of the right sign where d is at the box, zero inside), every row
            // holds, and a multiplier is positive only on a row that is active.
            let residual = &hessian * &step.step + &gradient
                - jc.transpose() * &step.equality_multipliers
                - jh.transpose() * &step.inequality_multipliers;
            for j in 0..4 {
                let at_box = step.step[j].abs() > trust * (1.0 - 1e-12);
                let box_multiplier = -residual[j] * step.step[j].signum();
                assert!(if at_box { box_multiplier > -1e-10 } else { residual[j].abs() < 1e-10 }, "seed {seed}: {residual}");
            }
            assert!((&c + &jc * &step.step).amax() < 1e-12);
            let slack = &h + &jh * &step.step;
            assert!(slack.min() > -1e-12);
            assert!(step.inequality_multipliers.iter().all(|&m| m >= 0.0));
            assert!(slack.component_mul(&step.inequality_multipliers).amax() < 1e-12, "seed {seed}: complementarity");
            active_rows += step.inequality_multipliers.iter().filter(|&&m| m > 1e-6).count();
        }
        assert!(active_rows > 20, "inequalities are active, so the comparison means something");
        assert!(inconsistent > 0 && inconsistent < 13, "both outcomes seen, mostly solved: {inconsistent} of 39 inconsistent");
    }

    /// The elastic form by the slack-eliminating interior point against the exact solution of
    /// the same elastic QP with every slack (the dense active-set method), on seeds whose
    /// linearizations are inconsistent and on ones where they are not (the elastic QP is then
    /// still a QP, with every slack zero), with the box active or not.
    #[test]
    fn the_structured_elastic_interior_point_is_the_exact_elastic_step() {
        let mut inconsistent = 0;
        for seed in 1..40 {
            let (hessian, gradient, c, jc, h, jh) = problem(seed);
            let trust = [0.02, 0.2, 5.0][seed as usize % 3];
            let all: Vec<usize> = (0..h.len()).collect();
            let full = Subproblem { hessian: &hessian, gradient: &gradient, c: &c, jc: &jc, h: &h, jh: &jh, kept: &all, trust };
            inconsistent += usize::from(full.assemble(None).active_set().is_err());
            let every = full.every_slack();
            let rho = 10.0;
            let exact = full.assemble(Some(super::Elastic { rho, slacks: &every })).active_set().expect("the elastic QP is feasible");
            let exact = full.step(&exact);
            let step = full.elastic_interior_point(rho).expect("converges");
            let scale = 1.0 + exact.step.amax();
            let eps = super::ELASTIC_CURVATURE * rho;
            let phi = |v: f64| rho * v + 0.5 * eps * v * v;
            let merit = |d: &DVector<f64>| {
                let r = &h + &jh * d;
                let e = &c + &jc * d;
                0.5 * d.dot(&(&hessian * d))
                    + gradient.dot(d)
                    + r.iter().map(|&x| phi((-x).max(0.0))).sum::<f64>()
                    + e.iter().map(|&x| phi(x.abs())).sum::<f64>()
            };
            // The elastic objective with each slack at its least (`max(0, -row)`) is the l1-like
            // merit both minimize: no worse than the exact solution's, to rounding.
            assert!(merit(&step.step) <= merit(&exact.step) + 1e-14 * (1.0 + merit(&exact.step).abs()), "seed {seed}: merit");
            assert!((&step.step - &exact.step).amax() < 1e-8 * scale, "seed {seed}: {} vs {}", step.step, exact.step);
            let multipliers = 1.0 + rho;
            assert!((&step.equality_multipliers - &exact.equality_multipliers).amax() < 1e-7 * multipliers, "seed {seed}");
            assert!((&step.inequality_multipliers - &exact.inequality_multipliers).amax() < 1e-7 * multipliers, "seed {seed}");
        }
        assert!(inconsistent > 0 && inconsistent < 39, "both kinds of subproblem seen: {inconsistent} of 39 inconsistent");
    }

    /// A NaN among the rows ends the interior point with an error (clarabel then reports the
    /// subproblem), not with a step.
    #[test]
    fn the_elastic_interior_point_refuses_a_nan_row() {
        let (hessian, gradient, c, jc, mut h, jh) = problem(3);
        h[7] = f64::NAN;
        let all: Vec<usize> = (0..h.len()).collect();
        let full = Subproblem { hessian: &hessian, gradient: &gradient, c: &c, jc: &jc, h: &h, jh: &jh, kept: &all, trust: 0.2 };
        assert!(full.elastic_interior_point(10.0).is_err());
        assert!(solve(&hessian, &gradient, &c, &jc, &h, &jh, 10.0, 0.2).is_err(), "the whole QP fails loudly too");
    }

    /// Linearizations no step satisfies: the active-set method says so, and the elastic form
    /// gives the step that violates them least.
    #[test]
    fn inconsistent_linearizations_take_the_elastic_step() {
        // d_0 >= 1 and d_0 <= -1 (as -d_0 - 1 >= 0), in a box of 5.
        let hessian = DMatrix::identity(2, 2);
        let gradient = DVector::from_vec(vec![0.0, 1.0]);
        let (c, jc) = (DVector::zeros(0), DMatrix::zeros(0, 2));
        let jh = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, -1.0, 0.0]);
        let h = DVector::from_vec(vec![-1.0, -1.0]);
        let normals = jh.clone();
        let bounds = -&h;
        let plain = super::active_set::solve(&hessian, &gradient, &normals, &bounds, 0, &[]);
        assert_eq!(plain.err(), Some(ActiveSetError::Infeasible));
        let step = solve(&hessian, &gradient, &c, &jc, &h, &jh, 10.0, 5.0).expect("the elastic form is feasible");
        assert!(step.step[0].abs() < 1e-6, "halfway between the two rows: {}", step.step);
        assert!((step.step[1] + 1.0).abs() < 1e-6, "the free variable at its minimum: {}", step.step);
    }

    /// `d_0 >= 1` is violated at `d = 0` and `d_0 <= 0` holds there, but the gradient pulls
    /// `d_0` up: the elastic QP trades the second for the first (the l1 penalty is the same all
    /// along `0..1`), which the slack generation finds from the second row's multiplier.
    #[test]
    fn a_row_held_at_zero_gets_its_slack_when_the_step_gains_by_it() {
        let hessian = DMatrix::identity(1, 1);
        let gradient = DVector::from_vec(vec![-1.0]);
        let (c, jc) = (DVector::zeros(0), DMatrix::zeros(0, 1));
        let jh = DMatrix::from_row_slice(2, 1, &[1.0, -1.0]);
        let h = DVector::from_vec(vec![-1.0, 0.0]);
        let step = solve(&hessian, &gradient, &c, &jc, &h, &jh, 10.0, 5.0).expect("the elastic form is feasible");
        // With v_1 = 1 - d_0 and v_2 = d_0, the minimum of d_0^2/2 - d_0 + eps/2 (v_1^2 + v_2^2):
        let eps = super::ELASTIC_CURVATURE * 10.0;
        assert!((step.step[0] - (1.0 + eps) / (1.0 + 2.0 * eps)).abs() < 1e-12, "at the first row: {}", step.step);
        // clarabel agrees to its accuracy on this flat a problem (the penalty is the same
        // along 0..1, and only eps bends it).
        let all = [0, 1];
        let full = Subproblem { hessian: &hessian, gradient: &gradient, c: &c, jc: &jc, h: &h, jh: &jh, kept: &all, trust: 5.0 };
        let every = full.every_slack();
        let reference = full.assemble(Some(super::Elastic { rho: 10.0, slacks: &every })).interior_point().expect("solves");
        assert!((step.step[0] - reference.x[0]).abs() < 1e-3, "{} vs {}", step.step, reference.x);
    }
}
