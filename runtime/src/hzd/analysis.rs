//! Everything known about a gait under given output gains: its zero dynamics (the restricted
//! Poincare map), the forces and torques on its orbit, and the full-order Poincare map.

use super::analyze_zero_dynamics;
use super::poincare::{FullOrderPoincare, PoincareConfig, PoincareError, full_order_poincare};
use super::{DEFAULT_NODES, Gains, Gait, HzdController, OrbitMetrics, VirtualConstraints, ZeroDynamics, ZeroDynamicsError};

/// A gait's analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitAnalysis<const N: usize, const M: usize> {
    /// The zero dynamics and the restricted Poincare map.
    pub zero_dynamics: ZeroDynamics<N, M>,
    /// Peak torques, ground forces and impact on the orbit (when it exists).
    pub metrics: Option<OrbitMetrics<M>>,
    /// The full-order map's fixed point and spectrum (when the orbit exists).
    pub full_order: Option<FullOrderPoincare<N>>,
    /// The output gains the full-order map was computed with.
    pub gains: Gains,
}

/// Why a gait could not be analyzed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// The zero dynamics could not be computed.
    #[error(transparent)]
    ZeroDynamics(#[from] ZeroDynamicsError),
    /// The full-order map's fixed point was not found.
    #[error("the full-order Poincare map: {0}")]
    Poincare(#[from] PoincareError),
}

impl<const N: usize, const M: usize> GaitAnalysis<N, M> {
    /// Stable in full order (the one meaning of "stable" in every report): `delta_zero^2 < 1`
    /// with a periodic orbit, and every full-order eigenvalue inside the unit circle under the
    /// gains analyzed.
    pub fn stable(&self) -> bool {
        self.hzd_stable() && self.spectral_radius().is_some_and(|r| r < 1.0)
    }

    /// The zero dynamics alone are stable: a periodic orbit with `delta_zero^2 < 1`. Necessary
    /// for [`Self::stable`], not sufficient (the gains matter too).
    pub fn hzd_stable(&self) -> bool {
        self.zero_dynamics.stable
    }

    /// The largest modulus of the full-order eigenvalues, when the orbit exists.
    pub fn spectral_radius(&self) -> Option<f64> {
        self.full_order.as_ref().map(|p| p.spectral_radius())
    }

    /// The same as [`Self::stable`] (its older name).
    pub fn exponentially_stable(&self) -> bool {
        self.stable()
    }

    /// The verdict in one sentence.
    pub fn verdict(&self) -> String {
        let zd = &self.zero_dynamics;
        let Some(poincare) = &self.full_order else {
            return "no periodic orbit: zeta does not stay positive along the step".to_owned();
        };
        let radius = poincare.spectral_radius();
        let (kp, kd) = (self.gains.kp, self.gains.kd);
        if self.stable() {
            format!(
                "stable: delta_zero^2 = {:.6} and every full-order eigenvalue inside the unit circle (largest {radius:.6}, kp = {kp:.4}, kd = {kd:.4})",
                zd.delta_zero_sq
            )
        } else if self.hzd_stable() {
            format!(
                "not stable: the zero dynamics are (delta_zero^2 = {:.6}), but under kp = {kp:.4}, kd = {kd:.4} the largest full-order eigenvalue modulus is {radius:.6}",
                zd.delta_zero_sq
            )
        } else {
            format!("not stable: delta_zero^2 = {:.6} is not below 1, largest full-order eigenvalue modulus {radius:.6}", zd.delta_zero_sq)
        }
    }
}

/// Analyzes `gait` on `robot` under the output `gains`: the zero dynamics on [`DEFAULT_NODES`]
/// intervals, then, when the orbit exists, its metrics and the full-order map from its fixed point
/// (with the exact Jacobian).
pub fn analyze_gait<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    gait: &Gait<M>,
    gains: Gains,
) -> Result<GaitAnalysis<N, M>, AnalysisError>
where
    R: VirtualConstraints<N, M, NE>,
{
    analyze_gait_with(robot, gait, gains, &PoincareConfig::default())
}

/// [`analyze_gait`] with the full-order map's settings (central differences as a cross-check,
/// other tolerances).
pub fn analyze_gait_with<R, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    gait: &Gait<M>,
    gains: Gains,
    poincare: &PoincareConfig,
) -> Result<GaitAnalysis<N, M>, AnalysisError>
where
    R: VirtualConstraints<N, M, NE>,
{
    let zero_dynamics = analyze_zero_dynamics(robot, gait, DEFAULT_NODES)?;
    if !zero_dynamics.exists {
        return Ok(GaitAnalysis { zero_dynamics, metrics: None, full_order: None, gains });
    }
    let metrics = zero_dynamics.metrics(robot);
    let controller = HzdController::new(robot, gait, gains);
    let full_order = full_order_poincare(robot, &controller, &zero_dynamics.q_minus, &zero_dynamics.dq_minus, poincare)?;
    Ok(GaitAnalysis { zero_dynamics, metrics, full_order: Some(full_order), gains })
}
