//! Virtual constraints, the HZD controller, the zero dynamics and the Poincare maps.

use biped_model::rabbit::Rabbit;
use biped_model::three_link::ThreeLink;
use biped_runtime::hzd::poincare::{PoincareConfig, full_order_poincare};
use biped_runtime::hzd::{DEFAULT_NODES, Gains, Gait, HzdController, VirtualConstraints, analyze_zero_dynamics, impact_invariant_gait};
use biped_runtime::{ControlError, Controller, Outcome, Robot, SimConfig, impact_map, simulate};
use biped_tests::{rabbit_gait, random_vector, seeded, walking_gait};
use nalgebra::{Vector2, Vector3};
use rand::Rng;

fn tight() -> SimConfig {
    let mut config = SimConfig { max_steps: 10, ..SimConfig::walking() };
    config.integrator.rtol = 1e-12;
    config.integrator.atol = 1e-12;
    config
}

#[test]
fn bezier_columns_zero_and_last_are_the_outputs_at_the_ends_of_the_step() {
    let robot = ThreeLink::default();
    let gait = walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let q_plus = robot.relabel_matrix() * zd.q_minus;
    assert!((gait.alpha[0] - robot.outputs(&q_plus)).norm() < 1e-14, "alpha[:, 0] = H0 q+");
    assert!((gait.alpha[gait.degree()] - robot.outputs(&zd.q_minus)).norm() < 1e-14, "alpha[:, M] = H0 q-");
    assert!((robot.phase(&zd.q_minus) - gait.theta_minus).abs() < 1e-15);
    assert!((robot.phase(&q_plus) - gait.theta_plus).abs() < 1e-15);
    assert!(robot.swing_foot(&zd.q_minus)[1].abs() < 1e-12, "the swing foot is on the ground at theta-");
}

#[test]
fn impact_invariance_puts_the_post_impact_state_on_the_surface() {
    let robot = ThreeLink::default();
    let gait = walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let impact = impact_map(&robot, &zd.q_minus, &zd.dq_minus, 0.7).expect("impact");
    let controller = HzdController::new(&robot, &gait, Gains::default());
    let terms = controller.terms(&impact.q_plus, &impact.dq_plus).expect("terms");
    assert!(terms.h.norm() < 1e-13, "h(q+) = {}", terms.h);
    assert!(terms.lfh.norm() < 1e-12 * impact.dq_plus.norm(), "L_f h(x+) = {}", terms.lfh);
}

#[test]
fn on_the_surface_the_outputs_stay_zero_through_many_steps() {
    let robot = ThreeLink::default();
    let gait = walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let impact = impact_map(&robot, &zd.q_minus, &zd.dq_minus, 0.7).expect("impact");
    let config = tight().with_samples(0.005, 100_000);
    let sim = simulate(&robot, &controller, &impact.q_plus, &impact.dq_plus, &config);
    assert_eq!(sim.outcome, Outcome::StepLimit { steps: 10 });
    let worst = sim.samples.iter().map(|s| controller.terms(&s.q, &s.dq).expect("terms").h.norm()).fold(0.0, f64::max);
    assert!(worst < 1e-8, "outputs left the surface by {worst:e}");
}

#[test]
fn off_the_surface_the_outputs_decay_as_the_gains_say() {
    // y'' = -KD y' - KP y with KP = 1/eps^2, KD = 2/eps: y(t) = (y0 + (y0' + y0/eps) t) e^(-t/eps).
    let robot = ThreeLink::default();
    let gait = walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let impact = impact_map(&robot, &zd.q_minus, &zd.dq_minus, 0.7).expect("impact");
    let eps = 0.05;
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(eps));
    let q0 = impact.q_plus + Vector3::new(0.0, 0.0, 0.03);
    let dq0 = impact.dq_plus + Vector3::new(0.0, 0.2, 0.0);
    let start = controller.terms(&q0, &dq0).expect("terms");
    let config = SimConfig { max_steps: 1, ..tight() }.with_samples(0.01, 1000);
    let sim = simulate(&robot, &controller, &q0, &dq0, &config);
    let mut checked = 0;
    for s in sim.samples.iter().filter(|s| s.step == 0 && s.t > 0.0) {
        let h = controller.terms(&s.q, &s.dq).expect("terms").h;
        let expected = (start.h + (start.lfh + start.h / eps) * s.t) * (-s.t / eps).exp();
        assert!((h - expected).norm() < 1e-8, "t = {}: h = {h}, expected {expected}", s.t);
        checked += 1;
    }
    assert!(checked > 20);
}

/// The simulations' law (solved for the phase's acceleration) against the full law's terms at
/// states around a gait's orbit, off the surface and at many phase rates.
fn check_phase_solve<R, const N: usize, const M: usize, const NE: usize>(robot: &R, gait: &Gait<M>, label: &str) -> f64
where
    R: VirtualConstraints<N, M, NE>,
{
    let controller = HzdController::new(robot, gait, Gains::from_epsilon(0.1));
    assert!(controller.solves_for_the_phase(), "{label}: B is constant and N = M + 1");
    let zd = analyze_zero_dynamics(robot, gait, DEFAULT_NODES).expect("zero dynamics");
    let mut rng = seeded(label);
    let mut worst = 0.0_f64;
    for node in zd.nodes.iter().filter(|n| n.dq.iter().all(|v| v.is_finite())) {
        for _ in 0..10 {
            let q = node.q + random_vector::<N>(&mut rng, 0.05);
            let dq = node.dq * rng.random_range(0.5..1.5) + random_vector::<N>(&mut rng, 0.3);
            let full = controller.terms(&q, &dq).expect("the full law");
            let (u, ddq) = controller.torque_and_acceleration(0.0, &q, &dq).expect("an HZD law").expect("the phase solve");
            assert_eq!(controller.torque(0.0, &q, &dq), Ok(u), "{label}: the torques alone are the same solve's");
            let error = ((u - full.u).norm() / full.u.norm()).max((ddq - full.ddq).norm() / full.ddq.norm());
            assert!(error < 1e-12, "{label}: the phase solve differs from the full law by {error:e} (condition {:e})", full.condition);
            worst = worst.max(error);
        }
    }
    worst
}

#[test]
fn the_phase_solve_gives_the_full_laws_torques_and_accelerations() {
    let three_link = check_phase_solve(&ThreeLink::default(), &walking_gait(), "three-link phase solve");
    let rabbit = check_phase_solve(&Rabbit::default(), &rabbit_gait(), "rabbit phase solve");
    println!("largest relative differences: three-link {three_link:e}, RABBIT {rabbit:e}");
    assert!(three_link > 0.0 && rabbit > 0.0, "the two solves are different arithmetic");
}

#[test]
fn the_simulations_law_refuses_what_the_full_law_refuses() {
    // A NaN state, and a gait so steep that the phase solve's target accelerations would
    // cancel, reach the full law, whose error the simulations report.
    let robot = ThreeLink::default();
    let gait = walking_gait();
    let controller = HzdController::new(&robot, &gait, Gains::default());
    let q = robot.relabel_matrix() * Vector3::new(-0.39, 0.785, 3.0);
    let nan = Vector3::new(f64::NAN, 0.0, 0.0);
    let simulated = controller.torque_and_acceleration(0.0, &nan, &nan).expect("an HZD law").map(|_| ());
    let full = controller.terms(&nan, &nan).map(|_| ());
    assert!(full.is_err());
    assert_eq!(format!("{simulated:?}"), format!("{full:?}"), "the same error, NaN fields and all");
    let mut steep = gait.clone();
    steep.alpha[1] = steep.alpha[0] + Vector2::new(1e12, 1e12);
    let controller = HzdController::new(&robot, &steep, Gains::default());
    let dq = Vector3::new(-1.0, 0.5, 0.5);
    let full = controller.terms(&q, &dq).map(|t| (t.u, t.ddq));
    assert!(matches!(full, Err(ControlError::SingularDecoupling { .. })), "{full:?}");
    assert_eq!(controller.torque_and_acceleration(0.0, &q, &dq).expect("an HZD law"), full);
}

#[test]
fn a_near_singular_decoupling_matrix_is_a_typed_error() {
    // An enormous b'(0) makes both rows of dh/dq nearly parallel to the phase row.
    let robot = ThreeLink::default();
    let mut gait: Gait<2> = walking_gait();
    gait.alpha[1] = gait.alpha[0] + Vector2::new(1e12, 1e12);
    let controller = HzdController::new(&robot, &gait, Gains::default());
    let q = robot.relabel_matrix() * Vector3::new(-0.39, 0.785, 3.0);
    match controller.torque(0.0, &q, &Vector3::new(-1.0, 0.5, 0.5)) {
        Err(ControlError::SingularDecoupling { condition, q: at, .. }) => {
            assert!(condition > 1e10, "condition {condition:e}");
            assert_eq!(at, q.as_slice().to_vec());
        }
        other => panic!("expected a singular decoupling matrix, got {other:?}"),
    }
}

#[test]
fn the_zero_dynamics_predict_the_simulated_period_and_step_length() {
    let robot = ThreeLink::default();
    let gait = walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    assert!(zd.exists && zd.stable && zd.delta_zero_sq > 0.0 && zd.delta_zero_sq < 1.0, "{zd:?}");
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let impact = impact_map(&robot, &zd.q_minus, &zd.dq_minus, 0.7).expect("impact");
    let sim = simulate(&robot, &controller, &impact.q_plus, &impact.dq_plus, &SimConfig { max_steps: 3, ..tight() });
    let period = zd.period.expect("an orbit");
    for step in &sim.steps {
        assert!((step.t_impact - step.t_start - period).abs() < 1e-9, "simulated {} vs {period}", step.t_impact - step.t_start);
        assert!((step.step_length - zd.step_length).abs() < 1e-9);
        assert!((step.dq_minus - zd.dq_minus).norm() < 1e-8, "the orbit's pre-impact velocity");
    }
}

#[test]
fn the_restricted_poincare_map_contracts_by_delta_squared() {
    // Start on the surface with the wrong speed: zeta- converges to zeta* with ratio delta^2.
    let robot = ThreeLink::default();
    let gait = walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let dq = zd.dq_minus * 1.05;
    let impact = impact_map(&robot, &zd.q_minus, &dq, 0.7).expect("impact");
    let sim = simulate(&robot, &controller, &impact.q_plus, &impact.dq_plus, &SimConfig { max_steps: 4, ..tight() });
    let u = zd.unactuated;
    let zeta = |q: &Vector3<f64>, dq: &Vector3<f64>| 0.5 * (robot.mass_matrix(q) * dq)[u].powi(2);
    let errors: Vec<f64> = sim.steps.iter().map(|s| zeta(&s.q_minus, &s.dq_minus) - zd.zeta_star).collect();
    for pair in errors.windows(2) {
        let ratio = pair[1] / pair[0];
        assert!((ratio - zd.delta_zero_sq).abs() < 1e-6, "contraction {ratio} vs delta^2 = {}", zd.delta_zero_sq);
    }
}

#[test]
fn the_dominant_full_order_eigenvalue_is_delta_squared_on_the_surface() {
    let robot = ThreeLink::default();
    let gait = walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.05));
    let poincare = full_order_poincare(&robot, &controller, &zd.q_minus, &zd.dq_minus, &PoincareConfig::default()).expect("fixed point");
    assert!(poincare.residual < 1e-10);
    assert!(
        (poincare.q_minus - zd.q_minus).norm() < 1e-8 && (poincare.dq_minus - zd.dq_minus).norm() < 1e-7,
        "the full-order fixed point is the zero-dynamics one"
    );
    let (re, im) = poincare.eigenvalues[0];
    assert!(im.abs() < 1e-9 && (re - zd.delta_zero_sq).abs() < 1e-9, "dominant eigenvalue {re} + {im}i vs delta^2 = {}", zd.delta_zero_sq);
    // A faster controller shrinks the others.
    let fast = HzdController::new(&robot, &gait, Gains::from_epsilon(0.02));
    let quick = full_order_poincare(&robot, &fast, &zd.q_minus, &zd.dq_minus, &PoincareConfig::default()).expect("fixed point");
    let second = |p: &biped_runtime::hzd::poincare::FullOrderPoincare<3>| p.eigenvalues[1].0.hypot(p.eigenvalues[1].1);
    assert!(second(&quick) < second(&poincare), "{} vs {}", second(&quick), second(&poincare));
}

#[test]
fn impact_invariance_needs_a_degree_of_at_least_two() {
    let robot = ThreeLink::default();
    let gait = Gait { alpha: vec![Vector2::zeros(), Vector2::new(0.785, 3.0)], theta_plus: 0.3, theta_minus: -0.39 };
    assert!(impact_invariant_gait(&robot, &gait).is_err());
}

#[test]
fn orbit_metrics_from_the_zero_dynamics_match_the_simulated_orbit() {
    let robot = ThreeLink::default();
    let gait = walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let metrics = zd.metrics(&robot).expect("an orbit");
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let impact = impact_map(&robot, &zd.q_minus, &zd.dq_minus, 0.7).expect("impact");
    let config = SimConfig { max_steps: 1, ..tight() }.with_samples(1e-3, 10_000);
    let sim = simulate(&robot, &controller, &impact.q_plus, &impact.dq_plus, &config);
    assert_eq!(sim.steps.len(), 1);
    let samples: Vec<_> = sim.samples.iter().filter(|s| s.step == 0).collect();
    for i in 0..2 {
        let simulated = samples.iter().map(|s| s.u[i].abs()).fold(0.0, f64::max);
        assert!(
            (simulated - metrics.peak_torque[i]).abs() < 0.01 * metrics.peak_torque[i],
            "peak torque {i}: {simulated} vs {}",
            metrics.peak_torque[i]
        );
    }
    let normal = samples.iter().map(|s| s.ground_force[1]).fold(f64::INFINITY, f64::min);
    assert!(
        (normal - metrics.min_normal_force).abs() < 0.01 * metrics.min_normal_force.abs().max(1.0),
        "normal force {normal} vs {}",
        metrics.min_normal_force
    );
    assert!((sim.steps[0].impulse - metrics.impact_impulse).norm() < 1e-8, "impulse");
    assert!(metrics.touchdown_velocity < 0.0 && metrics.lift_off_velocity > 0.0, "{metrics:?}");
}

#[test]
fn the_design_problem_is_feasible_for_periodicity_at_a_periodic_gait() {
    use biped_runtime::hzd::design::GaitDesign;
    use biped_runtime::optimize::Nlp;
    // At the test gait with its own orbit's phase rate, the foot is on the ground and the
    // step maps zeta- onto itself: both equalities vanish, and the speed residual is the
    // orbit's speed minus the target.
    let robot = ThreeLink::default();
    let gait = walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let problem = biped_tests::three_link_problem(0.5);
    let design = GaitDesign::new(&robot, &problem, gait.degree());
    let dtheta_minus = (robot.phase_row() * zd.dq_minus)[0];
    let x = design.encode(&biped_runtime::hzd::design::DesignStart::from_gait(&gait, dtheta_minus));
    let (decoded, rate) = design.decode(&x).expect("decodes");
    assert!((decoded.alpha[1] - gait.alpha[1]).norm() < 1e-12 && rate == dtheta_minus, "encode/decode round trip");
    let e = design.evaluate(&x).expect("evaluates");
    assert!(e.equalities[0].abs() < 1e-12, "foot height {}", e.equalities[0]);
    assert!(e.equalities[1].abs() < 1e-9, "periodicity residual {}", e.equalities[1]);
    assert!((e.equalities[2] - (zd.speed.expect("speed") - 0.5)).abs() < 1e-6, "speed residual {}", e.equalities[2]);
    // The exact derivatives of the quadrature are finite everywhere here.
    assert!(e.gradient.iter().all(|g| g.is_finite()) && e.equality_jacobian.iter().all(|g| g.is_finite()));
}

#[test]
fn the_closed_loop_on_jets_has_the_f64_values_and_the_central_differences_derivatives() {
    use biped_runtime::scalar::{Jet, derivatives, seeded};
    let (robot, gait) = (ThreeLink::default(), walking_gait());
    let controller = HzdController::new(&robot, &gait, Gains::default());
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    // A state off the zero-dynamics surface, so that every term of the law matters.
    let q = zd.q_minus + Vector3::new(-0.05, 0.03, -0.02);
    let dq = zd.dq_minus + Vector3::new(0.2, -0.3, 0.1);
    let seed = |x: &Vector3<f64>, first: usize| Vector3::<Jet<6>>::from_fn(|i, _| seeded(x[i], Some(first + i)));
    let jets = controller.terms(&seed(&q, 0), &seed(&dq, 3)).expect("terms on jets");
    let plain = controller.terms(&q, &dq).expect("terms");
    // The same arithmetic: the jets' values are the f64 law's, bit for bit.
    assert!(jets.ddq.iter().zip(plain.ddq.iter()).all(|(j, p)| j.re == *p));
    assert!(jets.u.iter().zip(plain.u.iter()).all(|(j, p)| j.re == *p));
    // The controller offers its law on jets, also when seen through its torques alone.
    let torque = |c: &dyn Fn() -> Option<Result<Vector2<Jet<6>>, ControlError>>| c().expect("a law on jets").expect("torques");
    let through = biped_runtime::robustness::TorquesOnly(&controller);
    let direct = torque(&|| controller.torque_on(0.0, &seed(&q, 0), &seed(&dq, 3)));
    let wrapped = torque(&|| through.torque_on(0.0, &seed(&q, 0), &seed(&dq, 3)));
    assert_eq!(direct, jets.u);
    assert_eq!(wrapped, jets.u);
    let passive: Vector2<Jet<6>> =
        torque(&|| Controller::<3, 2, 5>::torque_on(&biped_runtime::ZeroTorque, 0.0, &seed(&q, 0), &seed(&dq, 3)));
    assert!(passive.iter().all(|u| u.re == 0.0 && derivatives(u).norm() == 0.0));
    // Their derivatives are d ddq / d(q, dq), against central differences.
    let ddq = |x: &nalgebra::SVector<f64, 6>| {
        let t = controller.terms(&x.fixed_rows::<3>(0).into_owned(), &x.fixed_rows::<3>(3).into_owned()).expect("terms");
        t.ddq
    };
    let x = nalgebra::SVector::<f64, 6>::from_fn(|i, _| if i < 3 { q[i] } else { dq[i - 3] });
    for j in 0..6 {
        let h = 1e-6 * (1.0 + x[j].abs());
        let e = nalgebra::SVector::<f64, 6>::ith(j, h);
        let column = (ddq(&(x + e)) - ddq(&(x - e))) / (2.0 * h);
        for i in 0..3 {
            let exact = derivatives(&jets.ddq[i])[j];
            assert!((exact - column[i]).abs() < 1e-6 * (1.0 + exact.abs()), "d ddq{i}/dx{j}: {exact} vs {}", column[i]);
        }
    }
}

/// Every output held at zero on a symmetric step: the legs coincide, so the impact leaves the
/// phase rate as it was (`delta_zero^2 = 1`) and the potential's change over the step is
/// rounding. `zeta*` is then infinite or NaN, and the answer must be "no periodic orbit", not a
/// phase rate of infinity (which reached the torque solve as a singular system).
#[test]
fn an_impact_that_keeps_the_phase_rate_has_no_isolated_orbit() {
    let robot = ThreeLink::default();
    let gait = Gait { alpha: vec![Vector2::zeros(); 5], theta_plus: 0.186, theta_minus: -0.186 };
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("the zero dynamics are defined");
    assert_eq!(zd.delta_zero_sq, 1.0, "the impact changes nothing when the feet coincide");
    assert!(!zd.zeta_star.is_finite() || zd.zeta_star.abs() > 1e12, "zeta* = {}", zd.zeta_star);
    assert!(!zd.exists && !zd.stable);
    assert!(zd.period.is_none() && zd.cost.is_none());
}
