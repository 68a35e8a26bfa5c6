//! Feedback laws `u = k(t, q, dq)` for the swing phase.

use crate::Real;
use nalgebra::SVector;
use std::sync::Arc;

/// Why a controller could not produce a torque.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// The decoupling matrix `L_g L_f h` is singular or nearly so.
    #[error("decoupling matrix is near-singular (condition number {condition:e}) at q = {q:?}, dq = {dq:?}")]
    SingularDecoupling {
        /// Its condition number.
        condition: f64,
        /// Coordinates.
        q: Vec<f64>,
        /// Velocities.
        dq: Vec<f64>,
    },
    /// The state or the computed torque is NaN or infinite.
    #[error("non-finite torque at q = {q:?}")]
    NonFinite {
        /// Coordinates.
        q: Vec<f64>,
    },
    /// The dynamics the controller needs could not be evaluated.
    #[error(transparent)]
    Dynamics(#[from] crate::DynamicsError),
    /// A state carrying derivatives (jets) reached a controller that computes its torques in
    /// `f64` only ([`Controller::torque_on`] is `None`).
    #[error("the controller gives its torques in f64 only, so it cannot carry derivatives")]
    NotDifferentiable,
    /// A user's controller failed for a reason of its own.
    #[error(transparent)]
    Other(UserError),
}

impl ControlError {
    /// A user controller's own error, carried as it is.
    pub fn other(error: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self::Other(UserError(Arc::new(error)))
    }
}

/// An error of a user's own type inside [`ControlError::Other`]; shared, so that outcomes
/// stay `Clone`; two are equal when they are the same error.
#[derive(Debug, Clone)]
pub struct UserError(pub Arc<dyn std::error::Error + Send + Sync>);

impl PartialEq for UserError {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl std::fmt::Display for UserError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for UserError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

/// Torques `u` and the accelerations `ddq` they produce.
pub type Actuation<const N: usize, const M: usize, T = f64> = (SVector<T, M>, SVector<T, N>);

/// A state feedback for a robot with `N` coordinates, `M` actuators and extended dimension
/// `NE = N + 2` (the robot's [`crate::Robot`] parameters). Like a robot it is shared across
/// threads (`Sync`) by the Poincare map's finite differences.
///
/// `NE` is here so that a controller generic over its robot names every dimension the robot
/// has: `impl<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>
/// Controller<N, M, NE> for MyController<R>` compiles (with a trait of `N` and `M` alone, `NE`
/// would be unconstrained, error E0207). A controller that needs no robot implements it for
/// every `NE`, as [`ZeroTorque`] does.
pub trait Controller<const N: usize, const M: usize, const NE: usize>: Sync {
    /// The torques at time `t` and state `(q, dq)`.
    fn torque(&self, t: f64, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> Result<SVector<f64, M>, ControlError>;

    /// The torques and the accelerations they produce, for controllers that solve the
    /// dynamics anyway; `None` (the default) lets the caller solve them.
    fn torque_and_acceleration(
        &self,
        _t: f64,
        _q: &SVector<f64, N>,
        _dq: &SVector<f64, N>,
    ) -> Option<Result<Actuation<N, M>, ControlError>> {
        None
    }

    /// The torques at a state of any scalar, for a controller whose law is written for any
    /// (dual numbers then carry the closed loop's exact derivatives, which the step map's
    /// Jacobian needs); `None` (the default) for a controller that runs on `f64` alone.
    fn torque_on<T: Real>(&self, _t: f64, _q: &SVector<T, N>, _dq: &SVector<T, N>) -> Option<Result<SVector<T, M>, ControlError>> {
        None
    }

    /// [`Self::torque_and_acceleration`] at a state of any scalar.
    fn torque_and_acceleration_on<T: Real>(
        &self,
        _t: f64,
        _q: &SVector<T, N>,
        _dq: &SVector<T, N>,
    ) -> Option<Result<Actuation<N, M, T>, ControlError>> {
        None
    }
}

/// No torque at all: the passive robot.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ZeroTorque;

impl<const N: usize, const M: usize, const NE: usize> Controller<N, M, NE> for ZeroTorque {
    fn torque(&self, _t: f64, _q: &SVector<f64, N>, _dq: &SVector<f64, N>) -> Result<SVector<f64, M>, ControlError> {
        Ok(SVector::zeros())
    }

    fn torque_on<T: Real>(&self, _t: f64, _q: &SVector<T, N>, _dq: &SVector<T, N>) -> Option<Result<SVector<T, M>, ControlError>> {
        Some(Ok(SVector::zeros()))
    }
}
