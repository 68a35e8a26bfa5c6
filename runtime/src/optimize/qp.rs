//! The SQP subproblem, in elastic form, solved by clarabel.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};

/// The step and the multipliers of the linearized constraints.
pub(crate) struct QpStep {
    pub(crate) step: DVector<f64>,
    /// Multipliers `lambda` of `c + J d = 0` in `L = f - lambda' c - mu' g`.
    pub(crate) equality_multipliers: DVector<f64>,
    /// Multipliers `mu >= 0` of `g + J d >= 0`.
    pub(crate) inequality_multipliers: DVector<f64>,
}

/// Dense column-major matrix to clarabel's CSC (structural zeros skipped; `upper` keeps only
/// the upper triangle, as clarabel wants for `P`).
fn csc(m: &DMatrix<f64>, upper: bool) -> CscMatrix<f64> {
    let (rows, cols) = m.shape();
    let mut colptr = Vec::with_capacity(cols + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..cols {
        for i in 0..rows {
            if (!upper || i <= j) && m[(i, j)] != 0.0 {
                rowval.push(i);
                nzval.push(m[(i, j)]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows, cols, colptr, rowval, nzval)
}

/// `min 1/2 d'Bd + g'd + rho (1'(p + n) + 1'v)` subject to `c + Jc d = p - n`,
/// `h + Jh d + v >= 0`, `p, n, v >= 0`, and `|d_i| <= trust` (a box that keeps a poor
/// Hessian from throwing the step far away). The elastic variables make it always feasible.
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
) -> Result<QpStep, String> {
    let n = gradient.len();
    let (me, mi) = (c.len(), h.len());
    let total = n + 2 * me + mi;
    let mut p = DMatrix::zeros(total, total);
    p.view_mut((0, 0), (n, n)).copy_from(hessian);
    let mut q = DVector::zeros(total);
    q.rows_mut(0, n).copy_from(gradient);
    q.rows_mut(n, 2 * me + mi).fill(rho);
    // Rows: me equalities (zero cone), then mi inequalities, 2me + mi elastic bounds and 2n
    // trust-box rows (nonnegative cone), all as A x + s = b.
    let rows = me + mi + 2 * me + mi + 2 * n;
    let mut a = DMatrix::zeros(rows, total);
    let mut b = DVector::zeros(rows);
    for i in 0..me {
        // c + Jc d - p + n = 0  ->  Jc d - p + n + s = -c with s = 0.
        a.view_mut((i, 0), (1, n)).copy_from(&jc.row(i));
        a[(i, n + i)] = -1.0;
        a[(i, n + me + i)] = 1.0;
        b[i] = -c[i];
    }
    for i in 0..mi {
        // h + Jh d + v >= 0  ->  -Jh d - v + s = h with s >= 0.
        let r = me + i;
        a.view_mut((r, 0), (1, n)).copy_from(&(-jh.row(i)));
        a[(r, n + 2 * me + i)] = -1.0;
        b[r] = h[i];
    }
    for k in 0..2 * me + mi {
        // elastic variable >= 0  ->  -e + s = 0.
        a[(me + mi + k, n + k)] = -1.0;
    }
    for i in 0..n {
        let r = me + mi + 2 * me + mi + 2 * i;
        a[(r, i)] = 1.0;
        b[r] = trust;
        a[(r + 1, i)] = -1.0;
        b[r + 1] = trust;
    }
    let cones = [SupportedConeT::ZeroConeT(me), SupportedConeT::NonnegativeConeT(rows - me)];
    let settings = DefaultSettingsBuilder::default().verbose(false).max_iter(200).build().map_err(|e| format!("{e:?}"))?;
    let b: Vec<f64> = b.iter().copied().collect();
    let q: Vec<f64> = q.iter().copied().collect();
    let mut solver = DefaultSolver::new(&csc(&p, true), &q, &csc(&a, false), &b, &cones, settings).map_err(|e| format!("{e:?}"))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        status => return Err(format!("QP subproblem: {status:?}")),
    }
    let x = &solver.solution.x;
    let z = &solver.solution.z;
    Ok(QpStep {
        step: DVector::from_fn(n, |i, _| x[i]),
        equality_multipliers: DVector::from_fn(me, |i, _| -z[i]),
        inequality_multipliers: DVector::from_fn(mi, |i, _| z[me + i]),
    })
}
