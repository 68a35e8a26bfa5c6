//! The dual active-set method of Goldfarb and Idnani (Math. Programming 27, 1983) for a small
//! dense strictly convex QP: `min 1/2 x'Gx + a'x` subject to `n_i'x = b_i` (the first
//! `equalities` rows) and `n_i'x >= b_i` (the rest).
//!
//! An SQP subproblem of a gait design has about ten variables and a few dozen rows that might
//! be active; an interior-point solver spends most of its time there on setting up and
//! factoring a sparse system each iteration, where this method starts from the unconstrained
//! minimum and adds one violated row at a time, with `O(n^2)` work per change of the active
//! set. It keeps `J = L^-T Q` and the upper triangular `R` of `L^-1 N_A = Q [R; 0]`
//! (`G = L L'`, `N_A` the active normals) and updates both by Givens rotations.

use nalgebra::{DMatrix, DVector};

/// Why the method stopped without a solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ActiveSetError {
    /// `G` is not positive definite.
    NotPositiveDefinite,
    /// No point satisfies the constraints (a violated row is a combination of active ones
    /// whose multipliers cannot move).
    Infeasible,
    /// The active set changed more often than a well-posed problem needs (degeneracy).
    Stalled,
}

/// The minimizer and one multiplier per row: `G x + a = N' u`, `u_i >= 0` for inequalities,
/// zero for rows not active.
pub(crate) struct Solution {
    pub(crate) x: DVector<f64>,
    pub(crate) multipliers: DVector<f64>,
}

/// A row's slack counts as violated below `-TOLERANCE` times its scale (`|b_i|` plus
/// `|n_i| |x|`), so that rounding in a satisfied row does not make it enter the active set;
/// the final set's exact solution ([`refined`]) is held to the same.
const TOLERANCE: f64 = 1e-9;

/// Solves the QP; `normals` holds `n_i'` as rows.
///
/// `start` names rows `x_j >= 0` (normal `e_j`, bound 0) of variables that `G` couples to no
/// other and whose `a_j >= 0`, such as an elastic QP's slacks: the method starts with them
/// active (`x_j = 0`, multiplier `a_j`, the minimum on that set) instead of adding each in
/// turn from the unconstrained minimum. A row that is not of that form is left to enter as
/// any other.
pub(crate) fn solve(
    g: &DMatrix<f64>,
    a: &DVector<f64>,
    normals: &DMatrix<f64>,
    bounds: &DVector<f64>,
    equalities: usize,
    start: &[usize],
) -> Result<Solution, ActiveSetError> {
    let n = a.len();
    let m = bounds.len();
    let cholesky = g.clone().cholesky().ok_or(ActiveSetError::NotPositiveDefinite)?;
    let j = cholesky.l().transpose().solve_upper_triangular(&DMatrix::identity(n, n)).ok_or(ActiveSetError::NotPositiveDefinite)?;
    let mut state = State { j, r: DMatrix::zeros(n, n), active: Vec::new(), u: Vec::new(), x: -cholesky.solve(a) };
    for &p in start {
        let Some(variable) = decoupled_lower_bound(g, a, normals, bounds, p).filter(|_| p >= equalities) else { continue };
        if state.active.contains(&p) || state.active.len() == n {
            continue;
        }
        state.x[variable] = 0.0;
        let d = state.j.row(variable).transpose();
        state.add(p, d, a[variable]);
    }
    // An equality enters with the sign that makes it violated, so that its multiplier's step
    // is positive like an inequality's; the final solve ([`refined`]) takes the rows as given.
    let mut sign = vec![1.0; m];
    let scale = super::rows::row_maxima(normals);
    let mut changes = 0;
    let limit = 10 * (m + n) + 10;
    let mut working = Working { rows: Vec::new(), copies: Vec::new(), member: vec![false; m] };
    loop {
        // The most violated row, relative to its normal's size (equalities first, in order).
        let size = state.x.amax();
        let mut entering = (0..equalities).find(|i| !state.active.contains(i));
        if entering.is_none() {
            entering = working.most_violated(&state.x, bounds, &scale, size);
        }
        if entering.is_none() {
            // None left in the working set: those violated among the rest join it.
            let slack = super::rows::residual(normals, &state.x, bounds);
            let joined = working.rows.len();
            let violated: Vec<usize> =
                (equalities..m).filter(|&i| !working.member[i] && slack[i] < -tolerance(bounds[i], scale[i], size)).collect();
            for i in violated {
                working.join(i, normals);
            }
            if working.rows.len() == joined {
                break;
            }
            entering = working.most_violated(&state.x, bounds, &scale, size);
        }
        let Some(p) = entering else { break };
        if p < equalities && normals.row(p).dot(&state.x.transpose()) - bounds[p] > 0.0 {
            sign[p] = -1.0;
        }
        let normal: DVector<f64> = normals.row(p).transpose() * sign[p];
        let mut entering_multiplier = 0.0;
        loop {
            changes += 1;
            if changes > limit {
                return Err(ActiveSetError::Stalled);
            }
            let d = state.j.tr_mul(&normal);
            let q = state.active.len();
            let z = state.j.columns(q, n - q) * d.rows(q, n - q);
            let r = state.dual_direction(&d);
            // The partial step: the largest before an active inequality's multiplier reaches 0.
            let blocking = (0..q)
                .filter(|&k| state.active[k] >= equalities && r[k] > 0.0)
                .map(|k| (state.u[k] / r[k], k))
                .min_by(|x, y| x.0.total_cmp(&y.0));
            // The full step: the row becomes satisfied (none when `normal` is in the span of
            // the active normals, to a relative 1e-8, where only the multipliers can move).
            let along = z.dot(&normal);
            let primal = d.rows(q, n - q).norm() > 1e-8 * d.norm();
            let slack_p = normal.dot(&state.x) - sign[p] * bounds[p];
            let full = primal.then(|| -slack_p / along);
            let step = match (full, blocking) {
                (None, None) => return Err(ActiveSetError::Infeasible),
                (Some(t), Some((t1, _))) if t <= t1 => t,
                (Some(t), None) => t,
                (_, Some((t1, _))) => t1,
            };
            if primal {
                state.x.axpy(step, &z, 1.0);
            }
            for (u, r) in state.u.iter_mut().zip(r.iter()) {
                *u -= step * r;
            }
            entering_multiplier += step;
            match blocking {
                Some((t1, k)) if full.is_none_or(|t| t1 < t) => state.drop(k),
                _ => {
                    state.add(p, d, entering_multiplier);
                    break;
                }
            }
        }
    }
    refined(g, a, normals, bounds, &scale, equalities, &state.active)
}

/// The inequalities the search for the most violated row scans: those found violated so far.
/// The full product `N x` at every change of the active set was most of a solve's time; it
/// is needed only when the working set has no violated row left, a few times per solve.
struct Working {
    rows: Vec<usize>,
    /// Each row's normal, contiguous (the matrix stores columns), one after another.
    copies: Vec<f64>,
    member: Vec<bool>,
}

impl Working {
    fn join(&mut self, i: usize, normals: &DMatrix<f64>) {
        self.member[i] = true;
        self.rows.push(i);
        self.copies.extend(normals.row(i).iter());
    }

    /// The most violated working row, relative to its normal's size. Four rows' slacks are
    /// summed side by side (each in order, as a plain dot product would: the same rounding),
    /// so that the additions do not wait on one another.
    fn most_violated(&self, x: &DVector<f64>, bounds: &DVector<f64>, scale: &[f64], size: f64) -> Option<usize> {
        let (n, x) = (x.len(), x.as_slice());
        let (mut worst, mut entering) = (0.0, None);
        let mut consider = |i: usize, sum: f64| {
            let slack = sum - bounds[i];
            if slack < -tolerance(bounds[i], scale[i], size) && slack < worst * scale[i] {
                worst = slack / scale[i];
                entering = Some(i);
            }
        };
        let mut blocks = self.rows.chunks_exact(4).zip(self.copies.chunks_exact((4 * n).max(1)));
        for (rows, normals) in blocks.by_ref() {
            let (a, rest) = normals.split_at(n);
            let (b, rest) = rest.split_at(n);
            let (c, d) = rest.split_at(n);
            let mut sums = [0.0_f64; 4];
            for j in 0..n {
                sums[0] += a[j] * x[j];
                sums[1] += b[j] * x[j];
                sums[2] += c[j] * x[j];
                sums[3] += d[j] * x[j];
            }
            for (&i, sum) in rows.iter().zip(sums) {
                consider(i, sum);
            }
        }
        let done = 4 * (self.rows.len() / 4);
        for (&i, normal) in self.rows[done..].iter().zip(self.copies[done * n..].chunks_exact(n.max(1))) {
            consider(i, normal.iter().zip(x).fold(0.0, |sum, (v, x)| sum + v * x));
        }
        entering
    }
}

/// How far below zero row `i`'s slack may be and still count as held ([`TOLERANCE`]).
fn tolerance(bound: f64, scale: f64, size: f64) -> f64 {
    TOLERANCE * (bound.abs() + scale * size)
}

/// The variable `j` if row `p` is `x_j >= 0` with `G` coupling `x_j` to no other and
/// `a_j >= 0` (a start row of [`solve`]).
fn decoupled_lower_bound(g: &DMatrix<f64>, a: &DVector<f64>, normals: &DMatrix<f64>, bounds: &DVector<f64>, p: usize) -> Option<usize> {
    let j = single_entry(normals, p).filter(|&(_, value)| value == 1.0)?.0;
    let decoupled = (0..a.len()).all(|k| k == j || (g[(j, k)] == 0.0 && g[(k, j)] == 0.0));
    (decoupled && bounds[p] == 0.0 && a[j] >= 0.0).then_some(j)
}

/// The column and value of row `p`'s only nonzero entry, if it has exactly one.
fn single_entry(normals: &DMatrix<f64>, p: usize) -> Option<(usize, f64)> {
    let row = normals.row(p);
    let mut entries = row.iter().copied().enumerate().filter(|&(_, v)| v != 0.0);
    match (entries.next(), entries.next()) {
        (Some(entry), None) => Some(entry),
        _ => None,
    }
}

/// The exact minimizer on the active set the iteration found: the updates of `x` and `u`
/// carry rounding through every change of the set (badly so with a Hessian of condition
/// 1e8, as BFGS makes near an optimum with large multipliers), so the KKT system of the
/// final set is solved directly, `[G -N'; N 0] [x; u] = [-a; b]`, and checked: an inequality
/// multiplier below zero or a row violated means the set was wrong ([`ActiveSetError::Stalled`]).
///
/// An active row with one nonzero entry (a bound: the trust box, an elastic slack at zero)
/// fixes its variable, which leaves the system; its multiplier follows from the variable's
/// row of `G x + a = N' u` once the rest are known.
fn refined(
    g: &DMatrix<f64>,
    a: &DVector<f64>,
    normals: &DMatrix<f64>,
    bounds: &DVector<f64>,
    scale: &[f64],
    equalities: usize,
    active: &[usize],
) -> Result<Solution, ActiveSetError> {
    let n = a.len();
    let mut fixed: Vec<Option<(usize, f64)>> = vec![None; n];
    let mut general = Vec::new();
    for &p in active {
        match single_entry(normals, p) {
            Some((j, value)) if fixed[j].is_none() => fixed[j] = Some((p, value)),
            _ => general.push(p),
        }
    }
    let free: Vec<usize> = (0..n).filter(|&j| fixed[j].is_none()).collect();
    let mut x = DVector::zeros(n);
    for (j, bound) in fixed.iter().enumerate() {
        if let Some((p, value)) = *bound {
            x[j] = bounds[p] / value;
        }
    }
    let (f, q) = (free.len(), general.len());
    let mut kkt = DMatrix::zeros(f + q, f + q);
    let mut rhs = DVector::zeros(f + q);
    let known = g * &x + a;
    for (r, &i) in free.iter().enumerate() {
        for (c, &k) in free.iter().enumerate() {
            kkt[(r, c)] = g[(i, k)];
        }
        rhs[r] = -known[i];
    }
    for (k, &p) in general.iter().enumerate() {
        for (c, &j) in free.iter().enumerate() {
            kkt[(c, f + k)] = -normals[(p, j)];
            kkt[(f + k, c)] = normals[(p, j)];
        }
        rhs[f + k] = bounds[p] - normals.row(p).dot(&x.transpose());
    }
    let solution = if f + q == 0 { DVector::zeros(0) } else { kkt.full_piv_lu().solve(&rhs).ok_or(ActiveSetError::Stalled)? };
    for (r, &i) in free.iter().enumerate() {
        x[i] = solution[r];
    }
    let mut multipliers = DVector::zeros(bounds.len());
    for (k, &p) in general.iter().enumerate() {
        multipliers[p] = solution[f + k];
    }
    let residual = g * &x + a - normals.tr_mul(&multipliers);
    for (j, bound) in fixed.iter().enumerate() {
        if let Some((p, value)) = *bound {
            multipliers[p] = residual[j] / value;
        }
    }
    let slack = super::rows::residual(normals, &x, bounds);
    let size = x.amax();
    let holds = (equalities..bounds.len()).all(|i| slack[i] >= -tolerance(bounds[i], scale[i], size));
    let signed = active.iter().all(|&i| i < equalities || multipliers[i] >= 0.0);
    if !(holds && signed && x.iter().all(|v| v.is_finite()) && multipliers.iter().all(|v| v.is_finite())) {
        return Err(ActiveSetError::Stalled);
    }
    Ok(Solution { x, multipliers })
}

/// The iterate and the factors of its active set.
struct State {
    j: DMatrix<f64>,
    /// Its leading `active.len()` square is the triangular factor.
    r: DMatrix<f64>,
    active: Vec<usize>,
    u: Vec<f64>,
    x: DVector<f64>,
}

impl State {
    /// `R^-1 d_1`: how the active multipliers change per unit of the entering one.
    fn dual_direction(&self, d: &DVector<f64>) -> DVector<f64> {
        let q = self.active.len();
        let mut r = DVector::zeros(q);
        for i in (0..q).rev() {
            let s = d[i] - (i + 1..q).map(|k| self.r[(i, k)] * r[k]).sum::<f64>();
            r[i] = s / self.r[(i, i)];
        }
        r
    }

    /// Row `p` joins the active set; `d = J' n_p`.
    fn add(&mut self, p: usize, mut d: DVector<f64>, multiplier: f64) {
        let q = self.active.len();
        for i in (q + 1..d.len()).rev() {
            if d[i] != 0.0 {
                let (c, s, h) = givens(d[i - 1], d[i]);
                d[i - 1] = h;
                d[i] = 0.0;
                rotate_columns(&mut self.j, i - 1, c, s);
            }
        }
        for i in 0..=q {
            self.r[(i, q)] = d[i];
        }
        self.active.push(p);
        self.u.push(multiplier);
    }

    /// The `k`-th active row leaves; `R` loses its column and is made triangular again.
    fn drop(&mut self, k: usize) {
        let q = self.active.len();
        self.active.remove(k);
        self.u.remove(k);
        for column in k..q - 1 {
            for i in 0..q {
                self.r[(i, column)] = self.r[(i, column + 1)];
            }
        }
        for i in 0..q {
            self.r[(i, q - 1)] = 0.0;
        }
        for column in k..q - 1 {
            let (c, s, h) = givens(self.r[(column, column)], self.r[(column + 1, column)]);
            self.r[(column, column)] = h;
            self.r[(column + 1, column)] = 0.0;
            for later in column + 1..q - 1 {
                let (x, y) = (self.r[(column, later)], self.r[(column + 1, later)]);
                self.r[(column, later)] = c * x + s * y;
                self.r[(column + 1, later)] = c * y - s * x;
            }
            rotate_columns(&mut self.j, column, c, s);
        }
    }
}

/// `(c, s, h)` with `[c s; -s c] [x; y] = [h; 0]`.
fn givens(x: f64, y: f64) -> (f64, f64, f64) {
    let h = x.hypot(y);
    if h == 0.0 { (1.0, 0.0, 0.0) } else { (x / h, y / h, h) }
}

/// Columns `i` and `i + 1` of `j` times the transposed rotation.
fn rotate_columns(j: &mut DMatrix<f64>, i: usize, c: f64, s: f64) {
    for row in 0..j.nrows() {
        let (x, y) = (j[(row, i)], j[(row, i + 1)]);
        j[(row, i)] = c * x + s * y;
        j[(row, i + 1)] = c * y - s * x;
    }
}
