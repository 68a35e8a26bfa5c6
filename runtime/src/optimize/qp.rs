//! The SQP subproblem: by the dense active-set method ([`active_set`]), which is exact and
//! takes about a twentieth of an interior-point solve's instructions at this size; by clarabel in elastic
//! form when the linearized constraints are inconsistent (whose slack variables have no
//! curvature, which the active-set method needs), or plainly should the active-set method
//! stall.

use super::active_set::{self, ActiveSetError};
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
/// `|d_i| <= trust` (a box that keeps a poor Hessian from throwing the step far away). When
/// those linearizations are inconsistent (or clarabel's iteration stalls) the QP is solved
/// in elastic form (as SNOPT does): `+ rho (1'(p + n) + 1'v)` with `c + Jc d = p - n`, `h + Jh d + v >= 0`, `p, n, v >= 0`,
/// which is always feasible.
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
    // (NaN counts as possibly active, so that the QP sees it and fails loudly.)
    let not_positive = |x: f64| x.is_nan() || x <= 0.0;
    let candidates: Vec<usize> = (0..h.len()).filter(|&i| not_positive(h[i] - trust * jh.row(i).abs().sum())).collect();
    let screened = Subproblem { hessian, gradient, c, jc, h, jh, kept: &candidates, trust };
    let mut elastic = match screened.dense() {
        Ok(step) => return Ok(step),
        Err(ActiveSetError::Infeasible) => Some(rho),
        // (Degenerate, or a Hessian clarabel may still take: the interior-point path decides.)
        Err(ActiveSetError::NotPositiveDefinite | ActiveSetError::Stalled) => None,
    };
    // Constraint generation: start from those active or violated now, add whichever the step
    // violates, solve again; at the end every one left out holds with multiplier zero.
    let mut kept: Vec<usize> = candidates.iter().copied().filter(|&i| not_positive(h[i])).collect();
    loop {
        let subproblem = Subproblem { hessian, gradient, c, jc, h, jh, kept: &kept, trust };
        let step = match subproblem.solve(elastic) {
            Ok(step) => step,
            // Inconsistent linearizations, or an interior-point iteration that stalled: from
            // here on, the elastic form (its slacks make it feasible and better conditioned).
            Err(QpError::Inconsistent | QpError::Solver { .. }) if elastic.is_none() => {
                elastic = Some(rho);
                subproblem.solve(elastic)?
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

impl Subproblem<'_> {
    /// The plain QP by the dense active-set method, on the inequalities `kept` (those that
    /// might be active; the rest hold with multiplier zero) and the trust box.
    fn dense(&self) -> Result<QpStep, ActiveSetError> {
        let (n, me, mi) = (self.gradient.len(), self.c.len(), self.kept.len());
        // Rows `n_i' d >= b_i` (the first `me` equal): `Jc d = -c`, `Jh_i d >= -h_i`, `+-d_j >= -trust`.
        let rows = me + mi + 2 * n;
        let mut normals = DMatrix::zeros(rows, n);
        let mut bounds = DVector::zeros(rows);
        normals.rows_mut(0, me).copy_from(self.jc);
        bounds.rows_mut(0, me).copy_from(&-self.c);
        for (k, &i) in self.kept.iter().enumerate() {
            normals.row_mut(me + k).copy_from(&self.jh.row(i));
            bounds[me + k] = -self.h[i];
        }
        for j in 0..n {
            let r = me + mi + 2 * j;
            normals[(r, j)] = -1.0;
            normals[(r + 1, j)] = 1.0;
            bounds[r] = -self.trust;
            bounds[r + 1] = -self.trust;
        }
        let solution = active_set::solve(self.hessian, self.gradient, &normals, &bounds, me)?;
        let mut inequality_multipliers = DVector::zeros(self.h.len());
        for (k, &i) in self.kept.iter().enumerate() {
            inequality_multipliers[i] = solution.multipliers[me + k];
        }
        Ok(QpStep { step: solution.x, equality_multipliers: solution.multipliers.rows(0, me).into_owned(), inequality_multipliers })
    }

    /// Solves it plainly, or in elastic form with penalty `rho`.
    fn solve(&self, elastic: Option<f64>) -> Result<QpStep, QpError> {
        let n = self.gradient.len();
        let me = self.c.len();
        let mi = self.kept.len();
        // Variables: d, then (elastic form) p, n and v.
        let elastics = if elastic.is_some() { 2 * me + mi } else { 0 };
        let total = n + elastics;
        let mut p = Columns::new(total, total);
        for j in 0..n {
            for i in 0..=j {
                p.set(i, j, self.hessian[(i, j)]);
            }
        }
        let mut q = vec![elastic.unwrap_or(0.0); total];
        q[..n].copy_from_slice(self.gradient.as_slice());
        // Rows: me equalities (zero cone), then mi inequalities, the elastic bounds and 2n
        // trust-box rows (nonnegative cone), all as A x + s = b.
        let rows = me + mi + elastics + 2 * n;
        let mut a = Columns::new(rows, total);
        let mut b = vec![0.0; rows];
        for i in 0..me {
            // c + Jc d (- p + n) = 0  ->  Jc d (- p + n) + s = -c with s = 0.
            for j in 0..n {
                a.set(i, j, self.jc[(i, j)]);
            }
            if elastic.is_some() {
                a.set(i, n + i, -1.0);
                a.set(i, n + me + i, 1.0);
            }
            b[i] = -self.c[i];
        }
        for (k, &i) in self.kept.iter().enumerate() {
            // h + Jh d (+ v) >= 0  ->  -Jh d (- v) + s = h with s >= 0.
            let r = me + k;
            for j in 0..n {
                a.set(r, j, -self.jh[(i, j)]);
            }
            if elastic.is_some() {
                a.set(r, n + 2 * me + k, -1.0);
            }
            b[r] = self.h[i];
        }
        for k in 0..elastics {
            // elastic variable >= 0  ->  -e + s = 0.
            a.set(me + mi + k, n + k, -1.0);
        }
        for i in 0..n {
            let r = me + mi + elastics + 2 * i;
            a.set(r, i, 1.0);
            b[r] = self.trust;
            a.set(r + 1, i, -1.0);
            b[r + 1] = self.trust;
        }
        let cones = [SupportedConeT::ZeroConeT(me), SupportedConeT::NonnegativeConeT(rows - me)];
        let setup = |e: &dyn std::fmt::Debug| QpError::Setup { message: format!("{e:?}") };
        let settings = DefaultSettingsBuilder::default().verbose(false).max_iter(QP_MAX_ITERATIONS).build().map_err(|e| setup(&e))?;
        let mut solver = DefaultSolver::new(&p.csc(), &q, &a.csc(), &b, &cones, settings).map_err(|e| setup(&e))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => return Err(QpError::Inconsistent),
            status => return Err(QpError::Solver { status: format!("{status:?}") }),
        }
        let x = &solver.solution.x;
        let z = &solver.solution.z;
        let mut inequality_multipliers = DVector::zeros(self.h.len());
        for (k, &i) in self.kept.iter().enumerate() {
            inequality_multipliers[i] = z[me + k];
        }
        Ok(QpStep {
            step: DVector::from_fn(n, |i, _| x[i]),
            equality_multipliers: DVector::from_fn(me, |i, _| -z[i]),
            inequality_multipliers,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::{ActiveSetError, QpError, Subproblem, solve};
    use nalgebra::{DMatrix, DVector};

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
            let full = match full.solve(None) {
                Ok(full) => full,
                // The equality out of the box's reach: both methods must say so.
                Err(QpError::Inconsistent) => {
                    let every_row =
                        Subproblem { hessian: &hessian, gradient: &gradient, c: &c, jc: &jc, h: &h, jh: &jh, kept: &all, trust };
                    assert!(every_row.dense().is_err_and(|e| e == ActiveSetError::Infeasible));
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
        let plain = super::active_set::solve(&hessian, &gradient, &normals, &bounds, 0);
        assert_eq!(plain.err(), Some(ActiveSetError::Infeasible));
        let step = solve(&hessian, &gradient, &c, &jc, &h, &jh, 10.0, 5.0).expect("the elastic form is feasible");
        assert!(step.step[0].abs() < 1e-6, "halfway between the two rows: {}", step.step);
        assert!((step.step[1] + 1.0).abs() < 1e-6, "the free variable at its minimum: {}", step.step);
    }
}
