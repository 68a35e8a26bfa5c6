//! How a simulation ended.

use crate::controller::ControlError;
use crate::dynamics::DynamicsError;
use crate::impact::{ImpactError, InvalidImpact};

/// Why the robot is considered fallen.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Fall {
    /// The hip dropped below [`super::SimConfig::hip_floor`].
    #[error("the hip dropped to {height} m")]
    HipTooLow {
        /// Hip height (m).
        height: f64,
    },
    /// The stance foot's normal force dropped below [`super::SimConfig::min_normal_force`].
    #[error("the stance foot's normal force dropped to {force} N")]
    NormalForceLost {
        /// Normal force (N).
        force: f64,
    },
}

/// How a simulation ended.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Outcome {
    /// It completed the number of steps asked for.
    #[error("completed {steps} steps")]
    StepLimit {
        /// Steps completed.
        steps: usize,
    },
    /// It reached the time limit.
    #[error("reached the time limit at t = {t} s")]
    TimeLimit {
        /// Time reached.
        t: f64,
    },
    /// The start has the swing foot ahead of the stance foot and below the ground.
    #[error("the swing foot starts {depth} m inside the ground ahead of the stance foot")]
    StartsInsideGround {
        /// How far below the landing height (m).
        depth: f64,
    },
    /// The robot fell.
    #[error("fell at t = {t} s: {reason}")]
    Fell {
        /// When.
        t: f64,
        /// How.
        reason: Fall,
    },
    /// An impact that the ground cannot produce.
    #[error("invalid impact at t = {t} s: {reason}")]
    InvalidImpact {
        /// When.
        t: f64,
        /// Why.
        reason: InvalidImpact,
    },
    /// The impact map could not be evaluated.
    #[error("impact map failed at t = {t} s: {error}")]
    ImpactFailed {
        /// When.
        t: f64,
        /// Why.
        error: ImpactError,
    },
    /// The state became NaN or infinite.
    #[error("non-finite state at t = {t} s")]
    NonFinite {
        /// When.
        t: f64,
    },
    /// The controller failed (for example a singular decoupling matrix).
    #[error("controller failed at t = {t} s: {error}")]
    ControllerFailed {
        /// When.
        t: f64,
        /// Why.
        error: ControlError,
    },
    /// The dynamics could not be evaluated.
    #[error("dynamics failed at t = {t} s: {error}")]
    DynamicsFailed {
        /// When.
        t: f64,
        /// Why.
        error: DynamicsError,
    },
    /// The controller asked a motor for more than [`super::SimConfig::torque_limit`].
    #[error("motor {actuator} asked for {torque} N m at t = {t} s, past the limit of {limit} N m")]
    TorqueLimit {
        /// When (an integration step's end).
        t: f64,
        /// Which motor (its index in `u`).
        actuator: usize,
        /// The torque asked for (N m).
        torque: f64,
        /// The limit (N m).
        limit: f64,
    },
    /// The step size collapsed.
    #[error("integrator stalled at t = {t} s (step {h:e} s)")]
    IntegratorStalled {
        /// When.
        t: f64,
        /// The step size asked for.
        h: f64,
    },
}

impl Outcome {
    /// When it happened (s); `None` for a step limit and a start inside the ground, which end
    /// no integration.
    pub fn time(&self) -> Option<f64> {
        let mut copy = self.clone();
        copy.time_mut().map(|t| *t)
    }

    /// The same outcome `dt` later: a simulation that started at `dt` rather than 0.
    pub fn delayed(mut self, dt: f64) -> Self {
        if let Some(t) = self.time_mut() {
            *t += dt;
        }
        self
    }

    fn time_mut(&mut self) -> Option<&mut f64> {
        match self {
            Outcome::TimeLimit { t }
            | Outcome::Fell { t, .. }
            | Outcome::InvalidImpact { t, .. }
            | Outcome::ImpactFailed { t, .. }
            | Outcome::NonFinite { t }
            | Outcome::ControllerFailed { t, .. }
            | Outcome::DynamicsFailed { t, .. }
            | Outcome::IntegratorStalled { t, .. }
            | Outcome::TorqueLimit { t, .. } => Some(t),
            Outcome::StepLimit { .. } | Outcome::StartsInsideGround { .. } => None,
        }
    }

    /// A short machine-readable name (`"step_limit"`, `"fell"`, ...).
    pub fn kind(&self) -> &'static str {
        match self {
            Outcome::StepLimit { .. } => "step_limit",
            Outcome::TimeLimit { .. } => "time_limit",
            Outcome::StartsInsideGround { .. } => "starts_inside_ground",
            Outcome::Fell { .. } => "fell",
            Outcome::InvalidImpact { .. } => "invalid_impact",
            Outcome::ImpactFailed { .. } => "impact_failed",
            Outcome::NonFinite { .. } => "non_finite",
            Outcome::ControllerFailed { .. } => "controller_failed",
            Outcome::DynamicsFailed { .. } => "dynamics_failed",
            Outcome::IntegratorStalled { .. } => "integrator_stalled",
            Outcome::TorqueLimit { .. } => "torque_limit",
        }
    }
}
