//! The constraints of the gait-design NLP, as types: a family, and the node, piece, actuator
//! or bound it applies to. Names are made from them only for reports.

use super::GaitProblem;

/// One constraint of the design NLP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Constraint {
    /// Equality: the swing foot is on the ground at `theta-`.
    FootOnGround,
    /// Equality: `zeta-` maps onto itself (a periodic orbit of the zero dynamics).
    PeriodicOrbit,
    /// Equality: step length over period is the speed asked for.
    AverageSpeed,
    /// The step is at least the minimum length.
    StepLength,
    /// The phase advances during the step.
    PhaseRunsForward,
    /// `delta_zero^2` at most its maximum.
    ExponentialStability,
    /// `zeta > 0` at a quadrature node.
    ZetaPositive {
        /// The node.
        node: usize,
    },
    /// A torque at most the limit at a node.
    TorqueUpper {
        /// The actuator.
        actuator: usize,
        /// The node.
        node: usize,
    },
    /// A torque at least minus the limit at a node.
    TorqueLower {
        /// The actuator.
        actuator: usize,
        /// The node.
        node: usize,
    },
    /// The stance foot's normal force at least its minimum at a node.
    NormalForce {
        /// The node.
        node: usize,
    },
    /// The ground force inside the friction cone, forward side, at a node.
    FrictionForward {
        /// The node.
        node: usize,
    },
    /// The ground force inside the friction cone, backward side, at a node.
    FrictionBackward {
        /// The node.
        node: usize,
    },
    /// A configuration bound's lower limit, from a node to the next.
    BoundLower {
        /// The bound's index in [`GaitProblem::bounds`].
        bound: usize,
        /// The node.
        node: usize,
    },
    /// A configuration bound's upper limit, from a node to the next.
    BoundUpper {
        /// The bound's index in [`GaitProblem::bounds`].
        bound: usize,
        /// The node.
        node: usize,
    },
    /// The swing foot above the ground while ahead of the stance foot, on a piece of that stretch.
    ClearanceAhead {
        /// The piece.
        piece: usize,
    },
    /// The swing foot above the clearance profile, on a piece of the step.
    ClearanceProfile {
        /// The piece.
        piece: usize,
    },
    /// The impact impulse points up.
    ImpulseUpward,
    /// The impact impulse inside the friction cone, forward side.
    ImpulseFrictionForward,
    /// The impact impulse inside the friction cone, backward side.
    ImpulseFrictionBackward,
    /// The swing foot comes down at impact at least at the minimum speed.
    SwingFootComesDown,
    /// The new swing foot lifts off after impact at least at the minimum speed.
    SwingFootLiftsOff,
    /// Equality: the step length or period is the value asked for.
    Target {
        /// Which.
        limit: Limit,
    },
    /// The step length or period at least the range's lower end.
    AtLeast {
        /// Which.
        limit: Limit,
    },
    /// The step length or period at most the range's upper end.
    AtMost {
        /// Which.
        limit: Limit,
    },
    /// A coordinate's speed at most its limit at a node.
    JointSpeedUpper {
        /// The limit's index in [`GaitProblem::joint_speed_limits`].
        limit: usize,
        /// The node.
        node: usize,
    },
    /// A coordinate's speed at least minus its limit at a node.
    JointSpeedLower {
        /// The limit's index in [`GaitProblem::joint_speed_limits`].
        limit: usize,
        /// The node.
        node: usize,
    },
    /// The hip at least the minimum height, from a node to the next.
    HipHeight {
        /// The node.
        node: usize,
    },
    /// The swing foot's speed at impact at most the maximum.
    ImpactFootSpeed,
}

/// A quantity of the whole step a problem may ask a range or a value of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Limit {
    /// The step length (m).
    StepLength,
    /// The step period (s).
    Period,
}

impl Limit {
    fn name(self) -> &'static str {
        match self {
            Self::StepLength => "step length",
            Self::Period => "period",
        }
    }

    fn unit(self) -> &'static str {
        match self {
            Self::StepLength => "m",
            Self::Period => "s",
        }
    }
}

impl Constraint {
    /// Whether it is an equality.
    pub fn is_equality(self) -> bool {
        matches!(self, Self::FootOnGround | Self::PeriodicOrbit | Self::AverageSpeed | Self::Target { .. })
    }

    /// The node or piece it applies to, if it applies along the step.
    pub fn place(self) -> Option<Place> {
        match self {
            Self::ZetaPositive { node }
            | Self::TorqueUpper { node, .. }
            | Self::TorqueLower { node, .. }
            | Self::NormalForce { node }
            | Self::FrictionForward { node }
            | Self::FrictionBackward { node }
            | Self::BoundLower { node, .. }
            | Self::BoundUpper { node, .. }
            | Self::JointSpeedUpper { node, .. }
            | Self::JointSpeedLower { node, .. }
            | Self::HipHeight { node } => Some(Place::Node(node)),
            Self::ClearanceAhead { piece } | Self::ClearanceProfile { piece } => Some(Place::Piece(piece)),
            _ => None,
        }
    }

    /// The family's name (the constraint without its node or piece), as reports key margins.
    pub fn family(self, problem: &GaitProblem) -> String {
        let bound = |b: usize| problem.bounds.get(b).map_or_else(|| format!("bound {b}"), |b| b.name.clone());
        let speed = |j: usize| problem.joint_speed_limits.get(j).map_or_else(|| format!("coordinate {j}"), |s| s.name.clone());
        match self {
            Self::FootOnGround => "swing foot on the ground at theta-".into(),
            Self::PeriodicOrbit => "periodic orbit (zeta- maps onto itself)".into(),
            Self::AverageSpeed => "average speed".into(),
            Self::StepLength => "step length".into(),
            Self::PhaseRunsForward => "phase runs forward".into(),
            Self::ExponentialStability => "exponential stability (delta_zero^2 <= max)".into(),
            Self::ZetaPositive { .. } => "zeta > 0".into(),
            Self::TorqueUpper { actuator, .. } => format!("torque {actuator} <= max"),
            Self::TorqueLower { actuator, .. } => format!("torque {actuator} >= -max"),
            Self::NormalForce { .. } => "normal force".into(),
            Self::FrictionForward { .. } => "friction (+)".into(),
            Self::FrictionBackward { .. } => "friction (-)".into(),
            Self::BoundLower { bound: b, .. } => format!("{} >= lower", bound(b)),
            Self::BoundUpper { bound: b, .. } => format!("{} <= upper", bound(b)),
            Self::ClearanceAhead { .. } => "swing foot above the ground ahead".into(),
            Self::ClearanceProfile { .. } => "swing foot clearance".into(),
            Self::ImpulseUpward => "impact impulse upward".into(),
            Self::ImpulseFrictionForward => "impact impulse in the friction cone (+)".into(),
            Self::ImpulseFrictionBackward => "impact impulse in the friction cone (-)".into(),
            Self::SwingFootComesDown => "swing foot comes down at impact".into(),
            Self::SwingFootLiftsOff => "new swing foot lifts off".into(),
            Self::Target { limit } => format!("{} target", limit.name()),
            Self::AtLeast { limit } => format!("{} >= lower", limit.name()),
            Self::AtMost { limit } => format!("{} <= upper", limit.name()),
            Self::JointSpeedUpper { limit, .. } => format!("speed of {} <= max", speed(limit)),
            Self::JointSpeedLower { limit, .. } => format!("speed of {} >= -max", speed(limit)),
            Self::HipHeight { .. } => "hip height >= min".into(),
            Self::ImpactFootSpeed => "swing foot speed at impact <= max".into(),
        }
    }

    /// Its full name, as in "torque 1 <= max at node 7".
    pub fn name(self, problem: &GaitProblem) -> String {
        self.name_in(self.family(problem))
    }

    /// Its full name, given its family's ([`Self::family`]).
    pub fn name_in(self, family: String) -> String {
        use std::fmt::Write;
        let mut name = family;
        // (`write!` into the family's string: a design names thousands of margins, and
        // `format!` was most of the time its fine-grid check did not spend evaluating.)
        let _ = match self.place() {
            Some(Place::Node(k)) => write!(name, " at node {k}"),
            Some(Place::Piece(k)) => write!(name, ", piece {k}"),
            None => Ok(()),
        };
        name
    }

    /// The same constraint at node or piece 0: one per family, a key for its name.
    pub(super) fn family_key(self) -> Self {
        match self {
            Self::ZetaPositive { .. } => Self::ZetaPositive { node: 0 },
            Self::TorqueUpper { actuator, .. } => Self::TorqueUpper { actuator, node: 0 },
            Self::TorqueLower { actuator, .. } => Self::TorqueLower { actuator, node: 0 },
            Self::NormalForce { .. } => Self::NormalForce { node: 0 },
            Self::FrictionForward { .. } => Self::FrictionForward { node: 0 },
            Self::FrictionBackward { .. } => Self::FrictionBackward { node: 0 },
            Self::BoundLower { bound, .. } => Self::BoundLower { bound, node: 0 },
            Self::BoundUpper { bound, .. } => Self::BoundUpper { bound, node: 0 },
            Self::JointSpeedUpper { limit, .. } => Self::JointSpeedUpper { limit, node: 0 },
            Self::JointSpeedLower { limit, .. } => Self::JointSpeedLower { limit, node: 0 },
            Self::HipHeight { .. } => Self::HipHeight { node: 0 },
            Self::ClearanceAhead { .. } => Self::ClearanceAhead { piece: 0 },
            Self::ClearanceProfile { .. } => Self::ClearanceProfile { piece: 0 },
            other => other,
        }
    }

    /// What its value is measured in, so that "violated by 2.2e2" can be read.
    pub fn scale(self) -> &'static str {
        match self {
            Self::FootOnGround | Self::StepLength => "m",
            Self::PeriodicOrbit | Self::ZetaPositive { .. } => "relative to 1 + zeta-",
            Self::AverageSpeed => "m/s",
            Self::PhaseRunsForward => "1/s",
            Self::ExponentialStability => "delta_zero^2",
            Self::TorqueUpper { .. } | Self::TorqueLower { .. } => "fractions of the torque limit",
            Self::NormalForce { .. } | Self::FrictionForward { .. } | Self::FrictionBackward { .. } => "fractions of the weight",
            Self::BoundLower { .. } | Self::BoundUpper { .. } => "the bound's unit (rad for angles)",
            Self::ClearanceAhead { .. } | Self::ClearanceProfile { .. } => "m per fraction of the step",
            Self::ImpulseUpward | Self::ImpulseFrictionForward | Self::ImpulseFrictionBackward => "m/s (impulse over mass)",
            Self::SwingFootComesDown | Self::SwingFootLiftsOff | Self::ImpactFootSpeed => "m/s",
            Self::Target { limit } | Self::AtLeast { limit } | Self::AtMost { limit } => limit.unit(),
            Self::JointSpeedUpper { .. } | Self::JointSpeedLower { .. } => "fractions of the speed limit",
            Self::HipHeight { .. } => "m",
        }
    }
}

/// Where along the step a path constraint applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Place {
    /// From quadrature node `k` to the next (or at it).
    Node(usize),
    /// On piece `k` of the stretch it covers.
    Piece(usize),
}

/// A constraint with its value: a margin (non-negative when an inequality holds) or an
/// equality's residual.
#[derive(Debug, Clone, PartialEq)]
pub struct Margin {
    /// Which.
    pub constraint: Constraint,
    /// Its name, for reports ("torque 1 <= max at node 7").
    pub name: String,
    /// Its family's name, without the node or piece ("torque 1 <= max").
    pub family: String,
    /// Its value, in the NLP's scaling ([`Constraint::scale`]).
    pub value: f64,
}

impl Margin {
    /// `constraint`'s margin `value`, named in its `family`.
    pub(super) fn named(constraint: Constraint, family: String, value: f64) -> Self {
        Self { constraint, name: constraint.name_in(family.clone()), family, value }
    }
}
