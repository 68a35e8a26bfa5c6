//! The rigid impact map (paper eqs. 25-38): post-impact velocities, the impulse on the swing
//! foot, the leg swap, and whether the impact is physically possible.

use crate::linalg::{product, solve_spd};
use crate::{Real, Robot};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

/// The friction coefficient biped assumes when none is given: rubber on a dry hard floor is
/// 0.6 to 0.9; the paper's friction checks use 0.7.
pub const DEFAULT_FRICTION: f64 = 0.7;

/// What makes an impact physically impossible.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum InvalidImpact {
    /// The ground would have to pull the foot down.
    #[error("the vertical impulse {vertical} N s is not positive")]
    ImpulseNotUpward {
        /// Vertical component of the impulse.
        vertical: f64,
    },
    /// The impulse needs more friction than the ground offers.
    #[error("the impulse needs friction ratio {ratio}, more than mu = {mu}")]
    OutsideFrictionCone {
        /// `|F_t| / F_n`.
        ratio: f64,
        /// The friction coefficient allowed.
        mu: f64,
    },
    /// The old stance foot does not leave the ground after the impact.
    #[error("the old stance foot does not lift off (vertical velocity {velocity} m/s after impact)")]
    NoLiftOff {
        /// Its vertical velocity just after the impact.
        velocity: f64,
    },
}

/// Why the impact map could not be evaluated at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImpactError {
    /// `De` is not positive definite or the state holds NaN.
    #[error("the extended mass matrix is not positive definite at q = {q:?}")]
    SingularExtendedMassMatrix {
        /// Coordinates.
        q: Vec<f64>,
    },
    /// `E2 De^-1 E2^T` is singular: the swing foot cannot be stopped.
    #[error("the swing-foot constraint is degenerate at q = {q:?}")]
    DegenerateConstraint {
        /// Coordinates.
        q: Vec<f64>,
    },
}

/// The result of one impact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Impact<const N: usize, T = f64> {
    /// Coordinates after the leg swap, `R q-`.
    pub q_plus: SVector<T, N>,
    /// Velocities after impact and leg swap.
    pub dq_plus: SVector<T, N>,
    /// Velocities after impact, before the swap, in the unpinned coordinates `[q; p_stance]`.
    pub dq_extended: SVector<T, N>,
    /// Velocity of the old stance foot just after impact.
    pub old_stance_foot_velocity: Vector2<T>,
    /// The impulse `F2` of the ground on the swing foot, `[tangential, normal]` (N s).
    pub impulse: Vector2<T>,
    /// `Ok` when the impact is physically possible with the friction coefficient given.
    pub validity: Result<(), InvalidImpact>,
}

/// Applies the impact map at `(q-, dq-)` as if the swing foot were on the ground.
///
/// Solves `[[De, -E2^T], [E2, 0]] [dqe+; F2] = [De dqe-; 0]` (eq. 31) by eliminating `dqe+`:
/// `F2 = -(E2 De^-1 E2^T)^-1 E2 dqe-` and `dqe+ = dqe- + De^-1 E2^T F2`, with `dqe- = [dq-; 0]`
/// since the stance foot is at rest before impact.
pub fn impact_map<R, T: Real, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    q_minus: &SVector<T, N>,
    dq_minus: &SVector<T, N>,
    mu: f64,
) -> Result<Impact<N, T>, ImpactError>
where
    R: Robot<N, M, NE> + ?Sized,
{
    let _ = R::EXTENDED_DIMENSION;
    let de = robot.extended_mass_matrix(q_minus);
    let e2 = robot.extended_swing_foot_jacobian(q_minus);
    let values = || q_minus.iter().map(|x| x.value()).collect();
    let de_inv_e2t: SMatrix<T, NE, 2> =
        solve_spd(&de, &e2.transpose()).ok_or_else(|| ImpactError::SingularExtendedMassMatrix { q: values() })?;
    let schur: Matrix2<T> = product(&e2, &de_inv_e2t);
    let dqe_minus = SVector::<T, NE>::from_fn(|i, _| if i < N { dq_minus[i] } else { T::zero() });
    let impulse = -schur
        .try_inverse()
        .filter(|inv| inv.iter().all(|x| x.value().is_finite()))
        .ok_or_else(|| ImpactError::DegenerateConstraint { q: values() })?
        * product(&e2, &dqe_minus);
    let dqe_plus = dqe_minus + product(&de_inv_e2t, &impulse);
    let dq_extended = SVector::<T, N>::from_fn(|i, _| dqe_plus[i]);
    let old_stance_foot_velocity = Vector2::new(dqe_plus[N], dqe_plus[N + 1]);
    let relabel = robot.relabel_matrix().map(T::from);
    let validity = check(&impulse.map(T::value), &old_stance_foot_velocity.map(T::value), mu);
    Ok(Impact { q_plus: relabel * q_minus, dq_plus: relabel * dq_extended, dq_extended, old_stance_foot_velocity, impulse, validity })
}

fn check(impulse: &Vector2<f64>, lift_off: &Vector2<f64>, mu: f64) -> Result<(), InvalidImpact> {
    if impulse[1].is_nan() || impulse[1] <= 0.0 {
        return Err(InvalidImpact::ImpulseNotUpward { vertical: impulse[1] });
    }
    let ratio = impulse[0].abs() / impulse[1];
    if ratio > mu {
        return Err(InvalidImpact::OutsideFrictionCone { ratio, mu });
    }
    if lift_off[1].is_nan() || lift_off[1] <= 0.0 {
        return Err(InvalidImpact::NoLiftOff { velocity: lift_off[1] });
    }
    Ok(())
}
