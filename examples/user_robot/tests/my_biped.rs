//! The user's robot works like a built-in one: sound mechanics, energy-conserving passive
//! flow, a stable HZD gait that walks in closed loop, and an energy-optimal one designed for it.

use biped_example_robot::MyBiped;
use biped_runtime::hzd::{DEFAULT_NODES, Gains, Gait, HzdController, analyze_zero_dynamics, impact_invariant_gait};
use biped_runtime::simulate::{energy, split};
use biped_runtime::{Outcome, Robot, SimConfig, ZeroTorque, impact_map, simulate};
use nalgebra::{Vector2, Vector3};

#[test]
fn the_generated_mass_matrix_is_symmetric_positive_definite() {
    let robot = MyBiped::default();
    for k in 0..20 {
        let q = Vector3::new(0.1 * k as f64 - 1.0, 0.7 - 0.05 * k as f64, 3.0 + 0.02 * k as f64);
        let d = robot.mass_matrix(&q);
        assert!((d - d.transpose()).amax() < 1e-14);
        assert!(d.cholesky().is_some(), "D is positive definite at {q}");
    }
}

#[test]
fn the_passive_flow_conserves_energy() {
    let robot = MyBiped::default();
    let (q, dq) = (Vector3::new(-0.2, 0.5, 3.0), Vector3::new(1.0, -0.5, 0.3));
    let mut config = SimConfig::flow_only(2.0);
    config.integrator.rtol = 1e-12;
    config.integrator.atol = 1e-12;
    let sim = simulate(&robot, &ZeroTorque, &q, &dq, &config);
    assert!(matches!(sim.outcome, Outcome::TimeLimit { .. }));
    let (q1, dq1) = split(&sim.final_state);
    let (e0, e1) = (energy(&robot, &q, &dq), energy(&robot, &q1, &dq1));
    assert!((e1 - e0).abs() < 1e-9 * e0.abs(), "{e0} -> {e1}");
}

#[test]
fn a_gait_designed_by_hand_walks_stably() {
    // Legs as the three-link test gait, torso leaned forward; theta- puts the foot down.
    let robot = MyBiped::default();
    let draft = Gait {
        alpha: vec![Vector2::zeros(), Vector2::zeros(), Vector2::new(0.436, 2.64), Vector2::new(0.70, 2.90), Vector2::new(0.785, 2.99)],
        theta_plus: 0.0,
        theta_minus: -0.3925,
    };
    let gait = impact_invariant_gait(&robot, &draft).expect("an impact-invariant gait");
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    assert!(zd.stable, "delta^2 = {}, zeta* = {}, max V = {}", zd.delta_zero_sq, zd.zeta_star, zd.v_zero_max);
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let start = impact_map(&robot, &zd.q_minus, &zd.dq_minus, 0.7).expect("impact");
    let sim = simulate(&robot, &controller, &start.q_plus, &start.dq_plus, &SimConfig { max_steps: 5, ..SimConfig::walking() });
    assert_eq!(sim.steps.len(), 5, "{}", sim.outcome);
    let period = zd.period.expect("a period");
    assert!(sim.steps.iter().all(|s| (s.t_impact - s.t_start - period).abs() < 1e-6));
}

#[test]
fn the_runtime_designs_an_energy_optimal_gait_for_it_from_its_problem_file() {
    use biped::Problem;
    use biped_runtime::hzd::design::design_gait;
    use biped_runtime::optimize::SqpConfig;
    // The problem file `biped walk --problem my_problem.toml` reads, loaded by the library.
    let model = biped::Model::from_file(concat!(env!("CARGO_MANIFEST_DIR"), "/my_biped.toml")).expect("the model file");
    let problem = Problem::read(model.spec(), concat!(env!("CARGO_MANIFEST_DIR"), "/my_problem.toml")).expect("the problem file");
    assert_eq!(problem.problem.bounds[0].upper, 0.35, "the file's torso bound");
    let robot = MyBiped::default();
    let start = problem.initial.start().expect("two outputs");
    let designed = design_gait(&robot, &problem.problem, &start, &SqpConfig::default()).expect("the design converges");
    let zd = analyze_zero_dynamics(&robot, &designed.gait, DEFAULT_NODES).expect("zero dynamics");
    let speed = problem.problem.speed;
    assert!(zd.stable && (zd.speed.expect("a speed") - speed).abs() < 1e-6, "delta^2 = {}", zd.delta_zero_sq);
    assert!(designed.stats.violation < 1e-9, "every constraint holds: {}", designed.stats.violation);
    let controller = HzdController::new(&robot, &designed.gait, Gains::from_epsilon(0.1));
    let impact = impact_map(&robot, &zd.q_minus, &zd.dq_minus, 0.7).expect("impact");
    let sim = simulate(&robot, &controller, &impact.q_plus, &impact.dq_plus, &SimConfig { max_steps: 5, ..SimConfig::walking() });
    assert_eq!(sim.steps.len(), 5, "{}", sim.outcome);
}
