//! How an HZD gait moves with the slope of the ground under it: the exact derivative of its
//! full-order fixed point, step length, duration and speed, the gait's Bezier coefficients and
//! gains held (the controller on each slope feeds back that slope's gravity).

use super::{Gains, Gait, HzdController, VirtualConstraints};
use crate::OnSlope;
use crate::impact::impact_map;
use crate::simulate::SimConfig;
use crate::variational::{DerivativeError, FixedPointSensitivity, fixed_point_sensitivity};
use nalgebra::SVector;

/// The sensitivity per radian of slope of the gait whose full-order fixed point just before
/// impact is `(q-, dq-)` on ground of slope `slope`, for the robot `level` on level ground.
pub fn slope_sensitivity<R, const N: usize, const M: usize, const NE: usize>(
    level: &R,
    gait: &Gait<M>,
    gains: Gains,
    slope: f64,
    (q_minus, dq_minus): (&SVector<f64, N>, &SVector<f64, N>),
    simulation: &SimConfig,
) -> Result<FixedPointSensitivity, DerivativeError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let sloped = OnSlope::new(level, slope)?;
    let differentiated = OnSlope::differentiated(level, slope, 0)?;
    let start = impact_map(&sloped, q_minus, dq_minus, f64::INFINITY)?;
    fixed_point_sensitivity(
        (&sloped, &HzdController::new(&sloped, gait, gains)),
        (&differentiated, &HzdController::new(&differentiated, gait, gains)),
        (&start.q_plus, &start.dq_plus),
        simulation,
    )
}
