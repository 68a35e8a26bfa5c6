//! A constrained NLP solver for small dense problems: SQP with a damped BFGS Hessian, an L1
//! merit function with backtracking, and each QP subproblem solved by clarabel in elastic form
//! (always feasible, so an inconsistent linearization does not stop the iteration).
//!
//! The problem supplies values and exact derivatives ([`Nlp`]); gait design builds one.

mod qp;
mod sqp;

pub use sqp::{SqpConfig, SqpOutcome, SqpStats, minimize, minimize_observed};

use nalgebra::{DMatrix, DVector};

/// Values and first derivatives of a problem at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The objective `f(x)`.
    pub objective: f64,
    /// `grad f(x)`.
    pub gradient: DVector<f64>,
    /// Equality constraints `c(x) = 0`.
    pub equalities: DVector<f64>,
    /// Their Jacobian, one row per constraint.
    pub equality_jacobian: DMatrix<f64>,
    /// Inequality constraints `g(x) >= 0`.
    pub inequalities: DVector<f64>,
    /// Their Jacobian, one row per constraint.
    pub inequality_jacobian: DMatrix<f64>,
}

/// The objective and constraints at a point, without derivatives: what a line search needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Values {
    /// The objective `f(x)`.
    pub objective: f64,
    /// Equality constraints `c(x) = 0`.
    pub equalities: DVector<f64>,
    /// Inequality constraints `g(x) >= 0`.
    pub inequalities: DVector<f64>,
}

/// `min f(x)` subject to `c(x) = 0` and `g(x) >= 0`.
pub trait Nlp {
    /// Number of variables.
    fn dimension(&self) -> usize;
    /// Evaluates everything at `x`; an `Err` is a point where the model cannot be evaluated.
    fn evaluate(&self, x: &DVector<f64>) -> Result<Evaluation, String>;
    /// The values alone at `x` (a problem whose derivatives cost more overrides it).
    fn values(&self, x: &DVector<f64>) -> Result<Values, String> {
        self.evaluate(x).map(|e| Values { objective: e.objective, equalities: e.equalities, inequalities: e.inequalities })
    }
    /// A name for equality constraint `i`, for reports.
    fn equality_name(&self, i: usize) -> String {
        format!("equality {i}")
    }
    /// A name for inequality constraint `i`, for reports.
    fn inequality_name(&self, i: usize) -> String {
        format!("inequality {i}")
    }
}
