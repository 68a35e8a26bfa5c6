//! The data of a gait-design problem: speed, limits, clearance and configuration bounds.

/// A bound `lower <= row q + offset <= upper` along the step (a torso lean, a knee range).
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigurationBound {
    /// What it bounds, for reports.
    pub name: String,
    /// The linear function of `q`.
    pub row: Vec<f64>,
    /// Its offset.
    pub offset: f64,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// The expression is an absolute angle (measured, like every angle, from the ground's
    /// normal) and the bound is on it measured from the true vertical: on a slope `gamma` that
    /// is `row q + offset - gamma`. A torso's lean is bounded this way, since it balances
    /// against gravity, not against the ground.
    pub from_vertical: bool,
}

/// How high the swing foot must stay.
#[derive(Debug, Clone, PartialEq)]
pub enum Clearance {
    /// Not below the ground while it is ahead of the stance foot (straight legs, whose feet
    /// meet as they pass).
    Ahead,
    /// At least `peak (4 s (1 - s))^power` over the whole step, `s` the phase fraction
    /// (legs with knees).
    Profile {
        /// Height at mid-step (m).
        peak: f64,
        /// Exponent of the bump `4 s (1 - s)`.
        power: f64,
    },
}

/// A closed range `[lower, upper]`; a point when they are equal (the target is then an
/// equality).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lower: f64,
    /// Upper end.
    pub upper: f64,
}

impl Interval {
    /// The one value `v`.
    pub fn point(v: f64) -> Self {
        Self { lower: v, upper: v }
    }

    /// Both ends equal.
    pub fn is_point(&self) -> bool {
        self.lower == self.upper
    }
}

/// `|dq_i| <= limit` on the orbit for one coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpeedLimit {
    /// The coordinate's name, for reports.
    pub name: String,
    /// Its index in `q`.
    pub coordinate: usize,
    /// The largest speed (rad/s, or m/s for a length).
    pub limit: f64,
}

/// The design problem's data; every bound is a field (problem files give them).
#[derive(Debug, Clone, PartialEq)]
pub struct GaitProblem {
    /// Average walking speed (m/s).
    pub speed: f64,
    /// Largest torque of any motor (N m).
    pub max_torque: f64,
    /// Friction coefficient of the stance foot and of the impact impulse.
    pub friction: f64,
    /// Smallest normal force on the stance foot (N).
    pub min_normal_force: f64,
    /// Smallest vertical speed of the swing foot at lift-off and at touchdown (m/s).
    pub min_foot_speed: f64,
    /// Smallest step length (m): the swing foot lands ahead of the stance foot.
    pub min_step_length: f64,
    /// Largest `delta_zero^2` accepted: the gait must be exponentially stable (`< 1`).
    pub max_delta_zero_sq: f64,
    /// The swing foot's clearance.
    pub clearance: Clearance,
    /// Configuration bounds along the step.
    pub bounds: Vec<ConfigurationBound>,
    /// Speed limits of coordinates on the orbit (at every node of the phase grid).
    pub joint_speed_limits: Vec<JointSpeedLimit>,
    /// The largest speed of the swing foot at impact, `|J dq-|` (m/s).
    pub max_impact_foot_speed: Option<f64>,
    /// The step length asked for (m): a range, or a value.
    pub step_length: Option<Interval>,
    /// The step period asked for (s): a range, or a value.
    pub period: Option<Interval>,
    /// The smallest height of the hip above the ground all along the step (m), the robot's hip
    /// point (or its centre of mass when it names none).
    pub min_hip_height: Option<f64>,
    /// Chebyshev intervals of the phase quadrature.
    pub intervals: usize,
}

impl GaitProblem {
    /// The defaults at `speed` (the problem-file format's, `model/problems/README.md`): torques
    /// 150 N m, friction [`crate::DEFAULT_FRICTION`], normal force 1 N, foot speeds 0.02 m/s,
    /// steps of at least 1 cm, `delta_zero^2 <= 0.999`, the foot above the ground ahead of the
    /// stance foot, no configuration bounds and none of the optional limits (joint speeds, the
    /// foot's speed at impact, step length, period, hip height), 32 phase intervals.
    pub fn new(speed: f64) -> Self {
        Self {
            speed,
            max_torque: 150.0,
            friction: crate::DEFAULT_FRICTION,
            min_normal_force: 1.0,
            min_foot_speed: 0.02,
            min_step_length: 0.01,
            max_delta_zero_sq: 0.999,
            clearance: Clearance::Ahead,
            bounds: Vec::new(),
            joint_speed_limits: Vec::new(),
            max_impact_foot_speed: None,
            step_length: None,
            period: None,
            min_hip_height: None,
            intervals: 32,
        }
    }

    /// The problem without the optional limits (joint speeds, the foot's speed at impact, step
    /// length, period, hip height): an easier one whose optimum starts the full one.
    pub fn without_optional_limits(&self) -> Self {
        Self {
            joint_speed_limits: Vec::new(),
            max_impact_foot_speed: None,
            step_length: None,
            period: None,
            min_hip_height: None,
            ..self.clone()
        }
    }
}
