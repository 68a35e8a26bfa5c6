//! Feedback laws `u = k(t, q, dq)` for the swing phase.

use nalgebra::SVector;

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
}

/// Torques `u` and the accelerations `ddq` they produce.
pub type Actuation<const N: usize, const M: usize> = (SVector<f64, M>, SVector<f64, N>);

/// A state feedback for a robot with `N` coordinates and `M` actuators. Like a robot it is
/// shared across threads (`Sync`) by the Poincare map's finite differences.
pub trait Controller<const N: usize, const M: usize>: Sync {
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
}

/// No torque at all: the passive robot.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ZeroTorque;

impl<const N: usize, const M: usize> Controller<N, M> for ZeroTorque {
    fn torque(&self, _t: f64, _q: &SVector<f64, N>, _dq: &SVector<f64, N>) -> Result<SVector<f64, M>, ControlError> {
        Ok(SVector::zeros())
    }
}
