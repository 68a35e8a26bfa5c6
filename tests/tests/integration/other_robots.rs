//! The same pipeline on other planar bipeds, with no code written for either: RABBIT (knees,
//! four motors, Bezier degree 5) and the compass gait (one motor), each from its problem file.

use biped_model::compass_gait::CompassGait;
use biped_model::rabbit::Rabbit;
use biped_runtime::hzd::design::{DesignedGait, GaitProblem, design_gait};
use biped_runtime::hzd::poincare::{PoincareConfig, full_order_poincare};
use biped_runtime::hzd::{DEFAULT_NODES, Gains, Gait, HzdController, VirtualConstraints, ZeroDynamics, analyze_zero_dynamics};
use biped_runtime::optimize::SqpConfig;
use biped_runtime::simulate::Simulation;
use biped_runtime::{Robot, SimConfig, impact_map, simulate};

/// Designs the built-in problem of `name` from its initial guess.
fn designed<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    name: &str,
) -> (GaitProblem, DesignedGait<M>) {
    let p = biped::Problem::for_built_in(name).expect("the problem file");
    let initial = p.initial.start().expect("the guess has one row per output");
    let gait = design_gait(robot, &p.problem, &initial, &SqpConfig::default()).expect("the design converges");
    (p.problem, gait)
}

/// The zero dynamics of a designed gait, five closed-loop steps from its fixed point at tight
/// tolerances (sampled every 0.1 ms), and the full-order Poincare map.
fn verify<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    gait: &Gait<M>,
) -> (ZeroDynamics<N, M>, Simulation<N, M>) {
    let zd = analyze_zero_dynamics(robot, gait, DEFAULT_NODES).expect("zero dynamics");
    assert!(zd.stable && zd.delta_zero_sq > 0.0 && zd.delta_zero_sq < 1.0, "delta^2 = {}", zd.delta_zero_sq);
    let controller = HzdController::new(robot, gait, Gains::from_epsilon(0.05));
    let start = impact_map(robot, &zd.q_minus, &zd.dq_minus, 0.7).expect("a valid impact");
    let mut config = SimConfig { max_steps: 5, ..SimConfig::walking() }.with_samples(1e-4, 1_000_000);
    config.integrator.rtol = 1e-12;
    config.integrator.atol = 1e-12;
    let sim = simulate(robot, &controller, &start.q_plus, &start.dq_plus, &config);
    assert_eq!(sim.steps.len(), 5, "{}", sim.outcome);
    for step in &sim.steps {
        let residual = (step.q_minus - zd.q_minus).norm() + (step.dq_minus - zd.dq_minus).norm();
        assert!(residual < 1e-8, "closed-loop fixed-point residual {residual:e}");
    }
    let poincare = full_order_poincare(robot, &controller, &zd.q_minus, &zd.dq_minus, &PoincareConfig::default()).expect("fixed point");
    let (re, im) = poincare.eigenvalues[0];
    assert!(im.abs() < 1e-9 && (re - zd.delta_zero_sq).abs() < 1e-9, "dominant eigenvalue {re}{im:+}i, delta^2 {}", zd.delta_zero_sq);
    assert!(poincare.spectral_radius() < 1.0);
    (zd, sim)
}

/// Torque, ground-force and friction limits along the first simulated step.
fn check_limits<const N: usize, const M: usize>(problem: &GaitProblem, sim: &Simulation<N, M>) {
    for s in sim.samples.iter().filter(|s| s.step == 0) {
        assert!(s.u.amax() <= problem.max_torque, "torque {} at t = {}", s.u.amax(), s.t);
        let (ft, fn_) = (s.ground_force[0], s.ground_force[1]);
        assert!(fn_ >= problem.min_normal_force, "normal force {fn_} at t = {}", s.t);
        assert!(ft.abs() <= problem.friction * fn_ * (1.0 + 1e-7), "friction ratio {} at t = {}", ft.abs() / fn_, s.t);
    }
}

#[test]
fn rabbit_designs_a_stable_gait_that_keeps_every_constraint_in_closed_loop() {
    let robot = Rabbit::default();
    let (problem, designed) = designed(&robot, "rabbit");
    let gait = &designed.gait;
    assert_eq!(gait.degree(), 5);
    let (zd, sim) = verify(&robot, gait);
    assert!((zd.speed.expect("speed") - 0.75).abs() < 1e-6);
    assert!((zd.cost.expect("cost") - designed.cost).abs() < 1e-3 * designed.cost);
    check_limits(&problem, &sim);
    // Knees bend only the anatomical way, at most 2 rad; the swing foot clears
    // 0.05 (4 s (1 - s))^2 m, s the phase fraction, all along the simulated step.
    for s in sim.samples.iter().filter(|s| s.step == 0) {
        for knee in [s.q[2], s.q[3]] {
            assert!((-2.0 - 1e-9..=1e-9).contains(&knee), "knee angle {knee} at t = {}", s.t);
        }
        let phase = gait.phase_fraction(robot.phase(&s.q));
        let floor = 0.05 * (4.0 * phase * (1.0 - phase)).max(0.0).powi(2);
        let height = robot.swing_foot(&s.q)[1];
        assert!(height >= floor - 1e-7, "swing foot {height} m under the {floor} m floor at s = {phase}");
    }
}

#[test]
fn the_compass_gait_designs_a_stable_gait_with_one_output() {
    let robot = CompassGait::default();
    let (problem, designed) = designed(&robot, "compass_gait");
    let (zd, sim) = verify(&robot, &designed.gait);
    assert!((zd.speed.expect("speed") - problem.speed).abs() < 1e-6);
    check_limits(&problem, &sim);
}
