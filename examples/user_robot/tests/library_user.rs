//! A user's own controller, written generic over the robot as a user would write it: it
//! compiles without a phantom extended dimension, runs in the hybrid simulation, and its own
//! error comes back through `ControlError::other` with its type intact.

use biped::prelude::*;
use biped_example_robot::MyBiped;
use nalgebra::SVector;

/// PD on every coordinate towards a pose, through `B^T`, with gravity compensation; refuses
/// torques above its limit with an error of its own.
struct HoldPose<'a, R> {
    robot: &'a R,
    pose: Vec<f64>,
    kp: f64,
    kd: f64,
    limit: f64,
}

#[derive(Debug, thiserror::Error)]
#[error("motor {motor} would need {torque:.1} N m, above the {limit} N m limit")]
struct OverLimit {
    motor: usize,
    torque: f64,
    limit: f64,
}

impl<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize> Controller<N, M, NE> for HoldPose<'_, R> {
    fn torque(&self, _t: f64, q: &SVector<f64, N>, dq: &SVector<f64, N>) -> Result<SVector<f64, M>, ControlError> {
        let pose = SVector::<f64, N>::from_fn(|i, _| self.pose[i]);
        let wanted = self.robot.gravity_vector(q) - (q - pose) * self.kp - dq * self.kd;
        let u = self.robot.input_matrix(q).transpose() * wanted;
        match u.iter().position(|x| x.abs() > self.limit) {
            Some(motor) => Err(ControlError::other(OverLimit { motor, torque: u[motor], limit: self.limit })),
            None => Ok(u),
        }
    }
}

#[test]
fn a_user_controller_generic_over_the_robot_runs_and_reports_its_own_error() {
    let robot = MyBiped::default();
    let (q, dq) = (SVector::<f64, 3>::new(-0.2, 0.5, 3.0), SVector::zeros());
    let config = SimConfig { duration: 0.2, ..SimConfig::walking() };

    // Within its limit it holds the torso up for the whole run.
    let gentle = HoldPose { robot: &robot, pose: vec![-0.2, 0.5, 3.0], kp: 50.0, kd: 10.0, limit: 1e4 };
    let run = simulate(&robot, &gentle, &q, &dq, &config);
    assert!(matches!(run.outcome, Outcome::TimeLimit { .. }), "{}", run.outcome);

    // With a limit below what gravity needs, the simulation stops with the user's error.
    let weak = HoldPose { limit: 1.0, ..gentle };
    let run = simulate(&robot, &weak, &q, &dq, &config);
    let Outcome::ControllerFailed { error: ControlError::Other(error), .. } = &run.outcome else {
        panic!("expected the controller's own error, got {}", run.outcome)
    };
    let over = error.0.downcast_ref::<OverLimit>().expect("the user's error type comes back");
    assert!(over.torque.abs() > 1.0 && run.outcome.to_string().contains("above the 1 N m limit"), "{}", run.outcome);
}
