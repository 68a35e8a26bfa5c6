//! Configuration of a hybrid simulation.

use crate::ode::IntegratorConfig;

/// Limits, tolerances and checks of one simulation, passed explicitly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Error control of the swing-phase integrator.
    pub integrator: IntegratorConfig,
    /// Time limit (s).
    pub duration: f64,
    /// Stop after this many impacts.
    pub max_steps: usize,
    /// `false` integrates the pinned swing-phase flow alone: no guard, no falls, no impacts
    /// (what energy checks need).
    pub impacts: bool,
    /// Friction coefficient an impact impulse must respect; 0.7 is rubber on a hard floor.
    pub friction: f64,
    /// The robot has fallen when its hip (the centre of mass for a model without one) drops
    /// below this.
    pub hip_floor: HipFloor,
    /// The stance foot leaves the ground when its normal force drops below this (N).
    pub min_normal_force: f64,
    /// The guard re-arms after an impact once the swing foot is this high (m): the state just
    /// after an impact starts on the guard and must not trigger it again.
    pub rearm_height: f64,
    /// The guard counts only impacts at least this far ahead of the stance foot (m). Straight
    /// legs pass each other with the swing foot at the ground exactly at `x = 0` (errata 9);
    /// that touch is not a step.
    pub min_step_length: f64,
    /// The largest torque a motor can give (N m, the same for each): a run whose controller
    /// asks more of any motor at an integration step stops there (`Outcome::TorqueLimit`).
    /// `None`: no limit.
    pub torque_limit: Option<f64>,
    /// Record a sample every this many seconds; `None` records none.
    pub sample_interval: Option<f64>,
    /// Never record more samples than this.
    pub max_samples: usize,
}

/// Where the hip counts as fallen: relative to the robot's own size by default, so that a
/// small robot is not fallen from the start and a tall one is not walking on its knees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HipFloor {
    /// Below this fraction of the hip's height above the stance foot at the start of the run
    /// (the default, one half, is far below any walking posture).
    FractionOfStart(f64),
    /// Below this height above the stance foot (m).
    Height(f64),
}

impl HipFloor {
    /// The floor for a run whose hip starts at `start_height`.
    pub fn height(self, start_height: f64) -> f64 {
        match self {
            Self::FractionOfStart(fraction) => fraction * start_height,
            Self::Height(height) => height,
        }
    }
}

impl SimConfig {
    /// Walking: impacts on, `rtol = 1e-10`, up to 60 s and 100 steps, no samples.
    pub fn walking() -> Self {
        Self {
            integrator: IntegratorConfig::default(),
            duration: 60.0,
            max_steps: 100,
            impacts: true,
            friction: crate::DEFAULT_FRICTION,
            hip_floor: HipFloor::FractionOfStart(0.5),
            min_normal_force: 0.0,
            // A tenth of a millimetre: above rounding, below any real foot clearance.
            rearm_height: 1e-4,
            min_step_length: 1e-3,
            torque_limit: None,
            sample_interval: None,
            max_samples: 0,
        }
    }

    /// The pinned swing-phase flow alone for `duration` seconds.
    pub fn flow_only(duration: f64) -> Self {
        Self { duration, impacts: false, max_steps: usize::MAX, ..Self::walking() }
    }

    /// This configuration with samples every `interval` seconds, at most `max` of them.
    pub fn with_samples(self, interval: f64, max: usize) -> Self {
        Self { sample_interval: Some(interval), max_samples: max, ..self }
    }
}
