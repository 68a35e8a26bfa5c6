//! The elastic SQP subproblem by a primal-dual interior point (Mehrotra's predictor-corrector)
//! whose Newton systems are `n x n`, for `n` step variables however many rows it has.
//!
//! The elastic QP gives each row its own slack: on a gait design's few hundred possibly active
//! rows, a general solver sees hundreds of variables (clarabel took about 3 ms a solve on
//! RABBIT's, and a third of its design). Here each row's slack `v_i`, its row slack `s_i` and
//! their multipliers are eliminated row by row, which leaves `B + A' Gamma A` plus the box's
//! diagonal, one dense Cholesky factorization per iteration.
//!
//! The problem: `min 1/2 d'Bd + g'd + sum_i (rho v_i + eps/2 v_i^2)` subject to
//! `a_i'd + beta_i + v_i >= 0`, `v_i >= 0` and `|d_j| <= trust`. It is always feasible and, with
//! the box, bounded; strictly convex when `B` is positive definite.

use nalgebra::{DMatrix, DVector};

/// The elastic QP's rows `a_i' d + beta_i + v_i >= 0` and their penalties.
pub(crate) struct ElasticQp<'a> {
    pub(crate) hessian: &'a DMatrix<f64>,
    pub(crate) gradient: &'a DVector<f64>,
    /// `a_i'` as rows.
    pub(crate) rows: DMatrix<f64>,
    /// `beta_i`.
    pub(crate) offsets: DVector<f64>,
    /// `rho` (each slack's linear penalty).
    pub(crate) penalty: f64,
    /// `eps` (each slack's curvature).
    pub(crate) curvature: f64,
    pub(crate) trust: f64,
}

/// The minimizer and each row's multiplier `u_i` (`0 <= u_i <= rho + eps v_i`).
pub(crate) struct ElasticSolution {
    pub(crate) step: DVector<f64>,
    pub(crate) multipliers: DVector<f64>,
}

/// Why no solution was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ElasticError {
    /// A Newton system was not positive definite (the Hessian is indefinite).
    NotPositiveDefinite,
    /// The residuals did not reach [`TOLERANCE`] in [`MAX_ITERATIONS`].
    NotConverged,
}

/// Relative accuracy of the KKT conditions at the solution (clarabel's default is `1e-8`).
const TOLERANCE: f64 = 1e-10;
/// The complementarity gap's, far below: at a degenerate solution (a row active with a zero
/// multiplier) the step converges only as the gap's square root.
const GAP_TOLERANCE: f64 = 1e-14;
const MAX_ITERATIONS: usize = 100;
/// The fraction of the way to the boundary a step may go.
const STEP_TO_BOUNDARY: f64 = 0.99;

/// The iterate: the primal step and slacks, and the multipliers of the rows (`u`), of the
/// slacks' bounds (`w`) and of the box (`upper` for `trust - d >= 0`, `lower` for
/// `trust + d >= 0`).
#[derive(Clone)]
struct Point {
    d: DVector<f64>,
    v: DVector<f64>,
    s: DVector<f64>,
    u: DVector<f64>,
    w: DVector<f64>,
    upper_slack: DVector<f64>,
    lower_slack: DVector<f64>,
    upper: DVector<f64>,
    lower: DVector<f64>,
}

/// The residuals of the KKT conditions' linear part and the complementarity products (or the
/// corrector's targets for them).
struct Residuals {
    d: DVector<f64>,
    v: DVector<f64>,
    s: DVector<f64>,
    upper: DVector<f64>,
    lower: DVector<f64>,
    su: DVector<f64>,
    vw: DVector<f64>,
    upper_product: DVector<f64>,
    lower_product: DVector<f64>,
}

impl ElasticQp<'_> {
    /// Solves the QP. Rows are scaled to unit largest coefficient first (a row scaled by `1/k`
    /// has its slack scaled so too, and so its penalties by `k` and `k^2`), so that the
    /// iteration treats rows of different units alike; the multipliers are returned unscaled.
    pub(crate) fn solve(&self) -> Result<ElasticSolution, ElasticError> {
        let m = self.rows.nrows();
        let largest = super::rows::row_maxima(&self.rows);
        let scale = DVector::from_iterator(m, largest.into_iter().map(|l| if l > 0.0 { l } else { 1.0 }));
        let mut rows = self.rows.clone();
        super::rows::update_rows(&mut rows, scale.as_slice(), |v, k| *v /= k);
        let offsets = self.offsets.component_div(&scale);
        let penalty = scale.map(|k| self.penalty * k);
        let curvature = scale.map(|k| self.curvature * k * k);
        let scaled = Scaled { qp: self, rows, offsets, penalty, curvature };
        let solution = scaled.interior_point()?;
        Ok(ElasticSolution { step: solution.d, multipliers: solution.u.component_div(&scale) })
    }
}

/// The QP with its rows scaled, each with its own penalties.
struct Scaled<'q, 'a> {
    qp: &'q ElasticQp<'a>,
    rows: DMatrix<f64>,
    offsets: DVector<f64>,
    penalty: DVector<f64>,
    curvature: DVector<f64>,
}

impl Scaled<'_, '_> {
    fn interior_point(&self) -> Result<Point, ElasticError> {
        let (m, n) = self.rows.shape();
        let trust = self.qp.trust;
        // A start with every row held (`s - beta - v = 0`) and every slack positive, `d` at the
        // box's centre, the multipliers inside their ranges and the products balanced.
        let margin = trust.max(1e-8);
        let v = self.offsets.map(|b| (-b).max(0.0) + margin);
        let s = self.offsets.map(|b| b.max(0.0) + margin);
        let u = &self.penalty / 2.0;
        let w = &self.penalty / 2.0;
        let mean = (s.dot(&u) + v.dot(&w)) / (2 * m).max(1) as f64;
        let box_multiplier = DVector::from_element(n, (mean / trust).max(1e-8));
        let mut point = Point {
            d: DVector::zeros(n),
            v,
            s,
            u,
            w,
            upper_slack: DVector::from_element(n, trust),
            lower_slack: DVector::from_element(n, trust),
            upper: box_multiplier.clone(),
            lower: box_multiplier,
        };
        let pairs = (2 * m + 2 * n) as f64;
        let magnitude = self.rows.abs();
        let mut accepted = None;
        for _ in 0..MAX_ITERATIONS {
            let residuals = self.residuals(&point);
            let mu = gap(&point) / pairs;
            let primal = residuals.s.amax().max(residuals.upper.amax()).max(residuals.lower.amax());
            let dual = residuals.d.amax().max(residuals.v.amax());
            let objective = self.objective(&point);
            // The dual residual against the size of the terms it sums (`A'u` adds up one term
            // per row), where rounding leaves it (a product of its own: formed only when the
            // other two conditions hold).
            let terms = || (self.qp.hessian * &point.d).amax() + self.qp.gradient.amax() + magnitude.tr_mul(&point.u).amax();
            let held = primal <= TOLERANCE * (1.0 + self.offsets.amax() + trust)
                && mu * pairs <= TOLERANCE * (1.0 + objective.abs())
                && dual <= TOLERANCE * (1.0 + terms() + self.penalty.amax());
            if held && mu * pairs <= GAP_TOLERANCE * (1.0 + objective.abs()) {
                return Ok(point);
            }
            if held {
                accepted = Some(point.clone());
            }
            // (Past the tolerance, rounding in a Newton system whose weights span too many orders
            // can end the iteration: the last point that met it is the answer then.)
            let newton = match Newton::new(self, &point) {
                Ok(newton) => newton,
                Err(e) => return accepted.ok_or(e),
            };
            // Predictor: the affine-scaling direction (products to zero).
            let affine = newton.direction(self, &point, &residuals);
            let alpha = step_length(&point, &affine);
            let trial = point.moved(&affine, alpha);
            let centering = (gap(&trial) / pairs / mu).powi(3);
            // Corrector: products to `sigma mu` less the predictor's second-order terms.
            let target = centering * mu;
            let corrected = Residuals {
                su: &residuals.su + affine.s.component_mul(&affine.u).add_scalar(-target),
                vw: &residuals.vw + affine.v.component_mul(&affine.w).add_scalar(-target),
                upper_product: &residuals.upper_product + affine.upper_slack.component_mul(&affine.upper).add_scalar(-target),
                lower_product: &residuals.lower_product + affine.lower_slack.component_mul(&affine.lower).add_scalar(-target),
                ..residuals
            };
            let direction = newton.direction(self, &point, &corrected);
            let alpha = (STEP_TO_BOUNDARY * step_length(&point, &direction)).min(1.0);
            point = point.moved(&direction, alpha);
        }
        accepted.ok_or(ElasticError::NotConverged)
    }

    fn objective(&self, p: &Point) -> f64 {
        let slacks = (0..p.v.len()).map(|i| self.penalty[i] * p.v[i] + 0.5 * self.curvature[i] * p.v[i] * p.v[i]);
        0.5 * p.d.dot(&(self.qp.hessian * &p.d)) + self.qp.gradient.dot(&p.d) + slacks.sum::<f64>()
    }

    /// `J step + r` for the Newton system `J step = -r` at `p`: what a computed direction
    /// leaves unsolved.
    fn newton_residual(&self, p: &Point, step: &Point, r: &Residuals) -> Residuals {
        let along = super::rows::product(&self.rows, &step.d);
        let m = along.len();
        let (mut v, mut s, mut su, mut vw) = (DVector::zeros(m), along, DVector::zeros(m), DVector::zeros(m));
        for i in 0..m {
            v[i] = self.curvature[i] * step.v[i] - step.u[i] - step.w[i] + r.v[i];
            s[i] = step.s[i] - s[i] - step.v[i] + r.s[i];
            su[i] = p.u[i] * step.s[i] + p.s[i] * step.u[i] + r.su[i];
            vw[i] = p.w[i] * step.v[i] + p.v[i] * step.w[i] + r.vw[i];
        }
        Residuals {
            d: self.qp.hessian * &step.d - self.rows.tr_mul(&step.u) + &step.upper - &step.lower + &r.d,
            v,
            s,
            upper: &step.upper_slack + &step.d + &r.upper,
            lower: &step.lower_slack - &step.d + &r.lower,
            su,
            vw,
            upper_product: p.upper.component_mul(&step.upper_slack) + p.upper_slack.component_mul(&step.upper) + &r.upper_product,
            lower_product: p.lower.component_mul(&step.lower_slack) + p.lower_slack.component_mul(&step.lower) + &r.lower_product,
        }
    }

    fn residuals(&self, p: &Point) -> Residuals {
        let trust = self.qp.trust;
        let along = super::rows::product(&self.rows, &p.d);
        let m = along.len();
        let (mut v, mut s, mut su, mut vw) = (DVector::zeros(m), along, DVector::zeros(m), DVector::zeros(m));
        for i in 0..m {
            v[i] = self.penalty[i] + self.curvature[i] * p.v[i] - p.u[i] - p.w[i];
            s[i] = p.s[i] - s[i] - self.offsets[i] - p.v[i];
            su[i] = p.s[i] * p.u[i];
            vw[i] = p.v[i] * p.w[i];
        }
        Residuals {
            d: self.qp.hessian * &p.d + self.qp.gradient - self.rows.tr_mul(&p.u) + &p.upper - &p.lower,
            v,
            s,
            upper: (&p.upper_slack + &p.d).add_scalar(-trust),
            lower: (&p.lower_slack - &p.d).add_scalar(-trust),
            su,
            vw,
            upper_product: p.upper_slack.component_mul(&p.upper),
            lower_product: p.lower_slack.component_mul(&p.lower),
        }
    }
}

/// The sum of the complementarity products.
fn gap(p: &Point) -> f64 {
    p.s.dot(&p.u) + p.v.dot(&p.w) + p.upper_slack.dot(&p.upper) + p.lower_slack.dot(&p.lower)
}

/// The largest `alpha <= 1` that keeps every slack and multiplier nonnegative along `step`.
fn step_length(p: &Point, step: &Point) -> f64 {
    let pairs = [
        (&p.s, &step.s),
        (&p.v, &step.v),
        (&p.u, &step.u),
        (&p.w, &step.w),
        (&p.upper_slack, &step.upper_slack),
        (&p.lower_slack, &step.lower_slack),
        (&p.upper, &step.upper),
        (&p.lower, &step.lower),
    ];
    let mut alpha: f64 = 1.0;
    for (x, dx) in pairs {
        for (&x, &dx) in x.as_slice().iter().zip(dx.as_slice()) {
            if dx < 0.0 {
                alpha = alpha.min(-x / dx);
            }
        }
    }
    alpha
}

impl Point {
    fn moved(&self, step: &Point, alpha: f64) -> Point {
        let along = |x: &DVector<f64>, dx: &DVector<f64>| x.zip_map(dx, |x, dx| x + dx * alpha);
        Point {
            d: along(&self.d, &step.d),
            v: along(&self.v, &step.v),
            s: along(&self.s, &step.s),
            u: along(&self.u, &step.u),
            w: along(&self.w, &step.w),
            upper_slack: along(&self.upper_slack, &step.upper_slack),
            lower_slack: along(&self.lower_slack, &step.lower_slack),
            upper: along(&self.upper, &step.upper),
            lower: along(&self.lower, &step.lower),
        }
    }
}

/// One iteration's Newton system, reduced to `d` and factored once for both directions.
///
/// Per row, with `D_s = u/s` and `D_v = eps + w/v`, the slacks and multipliers eliminate to
/// `dv = (q - D_s a'dd) / (D_s + D_v)` and `du = psi - gamma a'dd`, `gamma = D_s D_v / (D_s + D_v)`;
/// the box's to a diagonal. What is left is `(B + A' Gamma A + Z) dd = r`.
struct Newton {
    ds: DVector<f64>,
    /// `D_s + D_v`.
    sum: DVector<f64>,
    gamma: DVector<f64>,
    cholesky: nalgebra::Cholesky<f64, nalgebra::Dyn>,
}

impl Newton {
    fn new(qp: &Scaled<'_, '_>, p: &Point) -> Result<Self, ElasticError> {
        let ds = p.u.component_div(&p.s);
        let dv = &qp.curvature + p.w.component_div(&p.v);
        let sum = &ds + &dv;
        let gamma = DVector::from_fn(ds.len(), |i, _| ds[i] * dv[i] / sum[i]);
        let weighted = super::rows::scaled_rows(&qp.rows, gamma.as_slice());
        // `B + A' Gamma A`: its lower triangle, all the factorization reads.
        let mut matrix = qp.qp.hessian.clone();
        for j in 0..matrix.ncols() {
            let weighted_j = weighted.column(j);
            for i in j..matrix.nrows() {
                matrix[(i, j)] += qp.rows.column(i).dot(&weighted_j);
            }
            matrix[(j, j)] += p.upper[j] / p.upper_slack[j] + p.lower[j] / p.lower_slack[j];
        }
        let cholesky = matrix.cholesky().ok_or(ElasticError::NotPositiveDefinite)?;
        Ok(Self { ds, sum, gamma, cholesky })
    }

    /// The direction for the residuals `r` (the products' entries are their targets' excess),
    /// refined once against the unreduced Newton system: the reduction divides by slacks and
    /// multipliers that approach zero, and near the solution its rounding is what limits the
    /// dual residual.
    fn direction(&self, qp: &Scaled<'_, '_>, p: &Point, r: &Residuals) -> Point {
        let first = self.reduced_direction(qp, p, r);
        let error = qp.newton_residual(p, &first, r);
        let correction = self.reduced_direction(qp, p, &error);
        first.moved(&correction, 1.0)
    }

    /// Row by row in one pass each side of the `n x n` solve (the rows' vectors are long and
    /// the solve short: temporaries per operation were most of an iteration's cost).
    fn reduced_direction(&self, qp: &Scaled<'_, '_>, p: &Point, r: &Residuals) -> Point {
        let m = p.s.len();
        let (mut q, mut psi) = (DVector::zeros(m), DVector::zeros(m));
        for i in 0..m {
            let su_over_s = r.su[i] / p.s[i];
            q[i] = -r.v[i] - r.vw[i] / p.v[i] - su_over_s + self.ds[i] * r.s[i];
            psi[i] = self.ds[i] * r.s[i] - self.ds[i] * q[i] / self.sum[i] - su_over_s;
        }
        let upper_term = (-&r.upper_product + p.upper.component_mul(&r.upper)).component_div(&p.upper_slack);
        let lower_term = (-&r.lower_product + p.lower.component_mul(&r.lower)).component_div(&p.lower_slack);
        let rhs = -&r.d + qp.rows.tr_mul(&psi) - &upper_term + &lower_term;
        let dd = self.cholesky.solve(&rhs);
        let along = super::rows::product(&qp.rows, &dd);
        let (mut dv, mut du, mut ds, mut dw) = (q, psi, DVector::zeros(m), DVector::zeros(m));
        for i in 0..m {
            dv[i] = (dv[i] - self.ds[i] * along[i]) / self.sum[i];
            du[i] -= self.gamma[i] * along[i];
            ds[i] = (-r.su[i] - p.s[i] * du[i]) / p.u[i];
            dw[i] = (-r.vw[i] - p.w[i] * dv[i]) / p.v[i];
        }
        let upper_slack = -&r.upper - &dd;
        let lower_slack = -&r.lower + &dd;
        let upper = (-&r.upper_product - p.upper.component_mul(&upper_slack)).component_div(&p.upper_slack);
        let lower = (-&r.lower_product - p.lower.component_mul(&lower_slack)).component_div(&p.lower_slack);
        Point { d: dd, v: dv, s: ds, u: du, w: dw, upper_slack, lower_slack, upper, lower }
    }
}
