//! The hybrid simulation: energy in the passive flow, the guard, and typed outcomes.

use biped_model::RobotVisitor;
use biped_model::compass_gait::CompassGait;
use biped_model::three_link::ThreeLink;
use biped_runtime::hzd::VirtualConstraints;
use biped_runtime::simulate::{HipFloor, energy, split};
use biped_runtime::{Fall, Outcome, Robot, SimConfig, ZeroTorque, simulate};
use biped_tests::for_each_robot;
use nalgebra::{SVector, Vector2, Vector3};

/// Integrates the pinned, passive flow for five seconds at tight tolerance.
#[derive(Clone, Copy)]
struct ConservesEnergy;

impl RobotVisitor for ConservesEnergy {
    type Output = ();

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) {
        // A configuration near standing (every absolute angle near 0 or pi does not matter:
        // the pinned flow conserves energy wherever it goes), with some motion.
        let q = SVector::<f64, N>::from_fn(|i, _| 0.3 - 0.2 * i as f64);
        let dq = SVector::<f64, N>::from_fn(|i, _| 0.5 - 0.3 * i as f64);
        let mut config = SimConfig::flow_only(5.0);
        config.integrator.rtol = 1e-12;
        config.integrator.atol = 1e-12;
        let sim = simulate(robot, &ZeroTorque, &q, &dq, &config);
        assert!(matches!(sim.outcome, Outcome::TimeLimit { .. }), "{}: {}", robot.name(), sim.outcome);
        let (q1, dq1) = split(&sim.final_state);
        let (e0, e1) = (energy(robot, &q, &dq), energy(robot, &q1, &dq1));
        let scale = robot.kinetic_energy(&q, &dq) + robot.potential_energy(&q).abs();
        assert!((e1 - e0).abs() < 1e-9 * scale, "{}: K + V drifted from {e0} to {e1}", robot.name());
    }
}

#[test]
fn passive_flow_without_impacts_conserves_energy() {
    for_each_robot(ConservesEnergy);
}

/// A passive compass-gait step: the swing leg swings through and strikes ahead.
fn compass_step() -> (CompassGait, Vector2<f64>, Vector2<f64>) {
    (CompassGait::default(), Vector2::new(0.3, -0.6), Vector2::new(-1.5, 1.0))
}

#[test]
fn guard_is_located_on_the_ground_ahead_of_the_stance_foot() {
    let (robot, q, dq) = compass_step();
    let config = SimConfig { max_steps: 1, ..SimConfig::walking() };
    let sim = simulate(&robot, &ZeroTorque, &q, &dq, &config);
    assert_eq!(sim.outcome, Outcome::StepLimit { steps: 1 });
    let step = &sim.steps[0];
    let foot = robot.swing_foot(&step.q_minus);
    assert!(foot[1].abs() < 1e-12, "swing foot height at the event: {:e}", foot[1]);
    assert!(foot[0] > 0.1, "the swing foot lands ahead: x = {}", foot[0]);
    assert!(robot.swing_foot_jacobian(&step.q_minus).row(1).dot(&step.dq_minus.transpose()) < 0.0, "the foot is coming down");
    assert_eq!(step.step_length, foot[0]);
}

#[test]
fn the_post_impact_state_does_not_retrigger_the_guard() {
    let (robot, q, dq) = compass_step();
    let config = SimConfig { max_steps: 3, ..SimConfig::walking() };
    let sim = simulate(&robot, &ZeroTorque, &q, &dq, &config);
    assert!(sim.steps.len() >= 2, "{}", sim.outcome);
    for pair in sim.steps.windows(2) {
        let duration = pair[1].t_impact - pair[0].t_impact;
        assert!(duration > 0.1, "a step of {duration} s: the guard fired again on the post-impact state");
        assert_eq!(pair[1].t_start, pair[0].t_impact);
    }
    // The post-impact state starts with the new swing foot on the ground.
    assert!(robot.swing_foot(&sim.steps[0].q_plus)[1].abs() < 1e-12);
}

#[test]
fn a_robot_that_falls_is_reported_as_fallen() {
    // The passive three-link robot, torso upright, tipping backwards over its stance foot.
    let robot = ThreeLink::default();
    let sim = simulate(&robot, &ZeroTorque, &Vector3::new(0.1, -0.2, 3.0), &Vector3::new(1.0, 0.0, 0.0), &SimConfig::walking());
    // Tipping backwards unloads the stance foot before the hip drops: either is a fall.
    match sim.outcome {
        Outcome::Fell { reason: Fall::HipTooLow { height }, t } => assert!(height < 0.5 && t > 0.0),
        Outcome::Fell { reason: Fall::NormalForceLost { force }, t } => assert!(force < 0.0 && t > 0.0),
        other => panic!("expected a fall, got {other}"),
    }
    assert!(sim.steps.is_empty());
}

#[test]
fn a_non_finite_state_is_reported_not_integrated() {
    let robot = ThreeLink::default();
    let sim = simulate(&robot, &ZeroTorque, &Vector3::new(f64::NAN, 0.0, 3.0), &Vector3::zeros(), &SimConfig::walking());
    assert_eq!(sim.outcome, Outcome::NonFinite { t: 0.0 });
}

#[test]
fn the_time_limit_ends_a_run_and_samples_never_exceed_the_maximum() {
    let robot = ThreeLink::default();
    let config = SimConfig::flow_only(0.5).with_samples(0.001, 100);
    let sim = simulate(&robot, &ZeroTorque, &Vector3::new(-0.2, 0.4, 3.1), &Vector3::new(-1.0, 2.0, 0.0), &config);
    assert_eq!(sim.outcome, Outcome::TimeLimit { t: 0.5 });
    assert_eq!(sim.samples.len(), 100);
    let config = SimConfig::flow_only(0.5).with_samples(0.01, 10_000);
    let sim = simulate(&robot, &ZeroTorque, &Vector3::new(-0.2, 0.4, 3.1), &Vector3::new(-1.0, 2.0, 0.0), &config);
    assert_eq!(sim.samples.len(), 51, "samples every 10 ms from 0 to 0.5 s");
    assert!(sim.samples.windows(2).all(|w| (w[1].t - w[0].t - 0.01).abs() < 1e-12));
}

#[test]
fn standing_still_gives_the_weight_as_normal_force() {
    // At rest, upright and massless-torque-free the ground carries exactly the weight.
    let robot = ThreeLink::default();
    let q = Vector3::new(0.0, 0.0, std::f64::consts::PI);
    let config = SimConfig::flow_only(1e-3).with_samples(1e-3, 1);
    let sim = simulate(&robot, &ZeroTorque, &q, &Vector3::zeros(), &config);
    let weight = robot.total_mass() * robot.gravity();
    let force = sim.samples[0].ground_force;
    assert!((force[1] - weight).abs() < 1e-9 * weight && force[0].abs() < 1e-9 * weight, "ground force {force}, weight {weight}");
}

#[test]
fn a_hip_below_the_limit_is_a_fall() {
    let robot = ThreeLink::default();
    let q = Vector3::new(0.1, -0.2, 3.0);
    // The default floor is half the hip's starting height (here cos 0.1 m); a fixed one is a choice.
    for (floor, limit) in [(HipFloor::FractionOfStart(0.5), 0.5 * 0.1_f64.cos()), (HipFloor::Height(0.7), 0.7)] {
        let config = SimConfig { min_normal_force: f64::NEG_INFINITY, hip_floor: floor, ..SimConfig::walking() };
        assert_eq!(config.hip_floor.height(robot.hip_position(&q)[1]), limit);
        let sim = simulate(&robot, &ZeroTorque, &q, &Vector3::new(1.0, 0.0, 0.0), &config);
        match sim.outcome {
            Outcome::Fell { reason: Fall::HipTooLow { height }, .. } => {
                assert!(height < limit && height > limit - 0.1, "hip at {height} m, floor {limit} m");
            }
            other => panic!("expected the hip to drop, got {other}"),
        }
    }
}
