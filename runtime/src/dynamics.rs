//! The swing-phase flow `D(q) ddq + C(q, dq) dq + G(q) = B(q) u` (paper eqs. 17, 22-24).

use crate::linalg::{product, solve_spd};
use crate::{Real, Robot};
use nalgebra::SVector;

/// Why the flow could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// The state or input holds a NaN or an infinity.
    #[error("non-finite state or input: q = {q:?}, dq = {dq:?}")]
    NonFinite {
        /// Coordinates.
        q: Vec<f64>,
        /// Velocities.
        dq: Vec<f64>,
    },
    /// `D(q)` is not positive definite (a model error, or a configuration far outside its range).
    #[error("mass matrix is not positive definite at q = {q:?}")]
    SingularMassMatrix {
        /// Coordinates.
        q: Vec<f64>,
    },
}

/// `ddq = D^-1 (B u - C dq - G)`, solved by [`crate::linalg::solve_spd`] (adjugates, one
/// division deep, up to `6 x 6`); on any scalar, so that jets carry its derivatives.
pub fn forward_dynamics<R, T: Real, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    q: &SVector<T, N>,
    dq: &SVector<T, N>,
    u: &SVector<T, M>,
) -> Result<SVector<T, N>, DynamicsError>
where
    R: Robot<N, M, NE> + ?Sized,
{
    let terms = robot.dynamics_terms(q, dq);
    let rhs = product(&robot.input_matrix(q), u) - terms.coriolis_times_dq - terms.gravity_vector;
    solve_spd(&terms.mass_matrix, &rhs).ok_or_else(|| {
        let values = |v: &SVector<T, N>| v.iter().map(|x| x.value()).collect();
        if q.iter().chain(dq.iter()).chain(u.iter()).all(|x| x.value().is_finite()) {
            DynamicsError::SingularMassMatrix { q: values(q) }
        } else {
            DynamicsError::NonFinite { q: values(q), dq: values(dq) }
        }
    })
}
