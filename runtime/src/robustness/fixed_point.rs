//! The point a robustness analysis measures distances from: a gait's state just after and just
//! before its impact.

use crate::hzd::{Gait, VirtualConstraints, ZeroDynamicsError, analyze_zero_dynamics};
use crate::impact::{ImpactError, impact_map};
use crate::simulate::{Outcome, SimConfig, simulate};
use crate::{Controller, Robot};
use nalgebra::SVector;

/// A gait's fixed point on the post-impact section and just before impact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedPoint<const N: usize> {
    /// `q+`, `dq+`: where a step starts.
    pub post_impact: (SVector<f64, N>, SVector<f64, N>),
    /// `q-`, `dq-`: where it ends.
    pub pre_impact: (SVector<f64, N>, SVector<f64, N>),
}

/// Why a gait has no fixed point to measure from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FixedPointError {
    /// The zero dynamics could not be integrated.
    #[error(transparent)]
    ZeroDynamics(#[from] ZeroDynamicsError),
    /// The zero dynamics has no periodic orbit.
    #[error("the gait has no periodic orbit (zeta does not stay positive along the step): it has no fixed point to return to")]
    NoOrbit,
    /// The impact map failed at the orbit's end.
    #[error(transparent)]
    Impact(#[from] ImpactError),
    /// The step from the post-impact state does not end in a valid impact.
    #[error("the gait's step from its fixed point does not end in a valid impact: {0}")]
    Step(Outcome),
}

impl<const N: usize> FixedPoint<N> {
    /// An HZD gait's: the end of its zero dynamics' periodic orbit and its impact.
    pub fn of_hzd_gait<R, const M: usize, const NE: usize>(robot: &R, gait: &Gait<M>) -> Result<Self, FixedPointError>
    where
        R: VirtualConstraints<N, M, NE>,
    {
        let zd = analyze_zero_dynamics(robot, gait, crate::hzd::DEFAULT_NODES)?;
        if !zd.exists {
            return Err(FixedPointError::NoOrbit);
        }
        let impact = impact_map(robot, &zd.q_minus, &zd.dq_minus, f64::INFINITY)?;
        Ok(Self { post_impact: (impact.q_plus, impact.dq_plus), pre_impact: (zd.q_minus, zd.dq_minus) })
    }

    /// The gait through the post-impact state `(q, dq)` (a passive gait's, say): its
    /// pre-impact state is where one step from it under `controller` ends.
    pub fn from_post_impact<R, C, const M: usize, const NE: usize>(
        robot: &R,
        controller: &C,
        (q, dq): (SVector<f64, N>, SVector<f64, N>),
        simulation: &SimConfig,
    ) -> Result<Self, FixedPointError>
    where
        R: Robot<N, M, NE>,
        C: Controller<N, M, NE>,
    {
        let step = simulate(robot, controller, &q, &dq, &SimConfig { max_steps: 1, ..*simulation });
        match (step.outcome, step.steps.first()) {
            (Outcome::StepLimit { .. }, Some(record)) => Ok(Self { post_impact: (q, dq), pre_impact: (record.q_minus, record.dq_minus) }),
            (outcome, _) => Err(FixedPointError::Step(outcome)),
        }
    }
}
