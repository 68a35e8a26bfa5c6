//! Calls code that is generic over the robot type with a built-in robot chosen by name.

use crate::{compass_gait, rabbit, three_link};
use biped_runtime::Robot;
use biped_runtime::hzd::VirtualConstraints;

/// Code generic over the robot type; [`visit`] calls it with the robot a name selects. Every
/// built-in robot has virtual constraints, so visitors may use them.
pub trait RobotVisitor {
    /// What the visit returns.
    type Output;
    /// Runs with a concrete robot.
    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output;
}

/// Code generic over a robot that needs no virtual constraints (passive walking, say): robots
/// without motors qualify too.
pub trait PassiveVisitor {
    /// What the visit returns.
    type Output;
    /// Runs with a concrete robot.
    fn visit<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output;
}

/// Code generic over the robot type that needs the same robot with several parameter sets (a
/// plant that differs from the controller's model, say); [`visit_fleet`] calls it.
pub trait FleetVisitor {
    /// What the visit returns.
    type Output;
    /// Runs with the robots, one per parameter set, in order.
    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robots: &[R]) -> Self::Output;
}

/// A [`PassiveVisitor`] seen as a [`RobotVisitor`], to visit a built-in robot with it.
pub struct Passively<V>(pub V);

impl<V: PassiveVisitor> RobotVisitor for Passively<V> {
    type Output = V::Output;
    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> V::Output {
        self.0.visit(robot)
    }
}

/// Why [`visit`] could not build a robot.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum VisitError {
    /// No built-in robot has that name.
    #[error("no built-in robot is named `{0}`")]
    UnknownModel(String),
    /// The parameter list has the wrong length.
    #[error("robot `{model}` has {expected} parameters, got {got}")]
    ParameterCount {
        /// The robot.
        model: String,
        /// Its number of parameters.
        expected: usize,
        /// The number given.
        got: usize,
    },
}

fn array<const P: usize>(model: &str, values: &[f64]) -> Result<[f64; P], VisitError> {
    values.try_into().map_err(|_| VisitError::ParameterCount { model: model.to_owned(), expected: P, got: values.len() })
}

/// Builds the built-in robot `name` with `parameters` (in model-file order) and visits it.
pub fn visit<V: RobotVisitor>(name: &str, parameters: &[f64], visitor: V) -> Result<V::Output, VisitError> {
    Ok(match name {
        three_link::generated::NAME => visitor.visit(&three_link::ThreeLink::from_parameter_values(array(name, parameters)?)),
        compass_gait::generated::NAME => visitor.visit(&compass_gait::CompassGait::from_parameter_values(array(name, parameters)?)),
        rabbit::generated::NAME => visitor.visit(&rabbit::Rabbit::from_parameter_values(array(name, parameters)?)),
        other => return Err(VisitError::UnknownModel(other.to_owned())),
    })
}

/// Builds the built-in robot `name` once for each parameter set (model-file order) and visits
/// them together.
pub fn visit_fleet<V: FleetVisitor>(name: &str, parameter_sets: &[Vec<f64>], visitor: V) -> Result<V::Output, VisitError> {
    fn build<R, const P: usize>(name: &str, sets: &[Vec<f64>], make: fn([f64; P]) -> R) -> Result<Vec<R>, VisitError> {
        sets.iter().map(|values| array(name, values).map(make)).collect()
    }
    Ok(match name {
        three_link::generated::NAME => visitor.visit(&build(name, parameter_sets, three_link::ThreeLink::from_parameter_values)?),
        compass_gait::generated::NAME => visitor.visit(&build(name, parameter_sets, compass_gait::CompassGait::from_parameter_values)?),
        rabbit::generated::NAME => visitor.visit(&build(name, parameter_sets, rabbit::Rabbit::from_parameter_values)?),
        other => return Err(VisitError::UnknownModel(other.to_owned())),
    })
}
