//! A constrained NLP solver for small dense problems: SQP with a damped BFGS Hessian, an L1
//! merit function with backtracking, and each QP subproblem solved by a dense dual active-set
//! method (Goldfarb-Idnani); when that finds the linearization inconsistent, the elastic form
//! (always feasible) by the same method while it needs few slacks, else by an interior point
//! that eliminates the slacks ([`elastic`]); clarabel is behind both, and takes the plain QP
//! if the active-set method stalls.
//!
//! The problem supplies values and exact derivatives ([`Nlp`]); gait design builds one.

mod active_set;
mod elastic;
mod qp;
mod rows;
mod sqp;

pub use qp::QpError;
pub use sqp::{Observer, SqpConfig, SqpOutcome, SqpStats, minimize, minimize_observed};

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
    /// Why the problem cannot be evaluated at a point.
    type Error: std::error::Error + Clone;
    /// Number of variables.
    fn dimension(&self) -> usize;
    /// Evaluates everything at `x`; an `Err` is a point where the model cannot be evaluated.
    fn evaluate(&self, x: &DVector<f64>) -> Result<Evaluation, Self::Error>;
    /// The values alone at `x` (a problem whose derivatives cost more overrides it).
    fn values(&self, x: &DVector<f64>) -> Result<Values, Self::Error> {
        self.evaluate(x).map(|e| Values { objective: e.objective, equalities: e.equalities, inequalities: e.inequalities })
    }
}

/// A constraint of an [`Nlp`] by its row: what the solver reports, and the problem names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ConstraintIndex {
    /// Row `i` of `c(x) = 0`.
    Equality(usize),
    /// Row `i` of `g(x) >= 0`.
    Inequality(usize),
}

/// Every constraint violated by more than `tolerance` at `values`, with its violation.
pub fn violations(values: &Values, tolerance: f64) -> Vec<(ConstraintIndex, f64)> {
    let eq = values.equalities.iter().enumerate().map(|(i, c)| (ConstraintIndex::Equality(i), c.abs()));
    let ineq = values.inequalities.iter().enumerate().map(|(i, g)| (ConstraintIndex::Inequality(i), -g));
    eq.chain(ineq).filter(|(_, v)| *v > tolerance).collect()
}
