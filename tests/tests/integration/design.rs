//! Gait design: the optimizer from the paper's guess, checked in closed-loop simulation.

use biped_model::three_link::ThreeLink;
use biped_runtime::hzd::design::{DesignStart, GaitDesign, design_gait};
use biped_runtime::hzd::{DEFAULT_NODES, Gains, HzdController, analyze_zero_dynamics};
use biped_runtime::optimize::SqpConfig;
use biped_runtime::{SimConfig, impact_map, simulate};
use biped_tests::paper_guess;

#[test]
fn the_optimal_gait_from_the_paper_guess_is_feasible_periodic_and_stable() {
    let robot = ThreeLink::default();
    let problem = biped_tests::three_link_problem(0.8);
    let initial = paper_guess();
    let config = SqpConfig::default();
    let designed = design_gait(&robot, &problem, &initial, &config).expect("the design converges");
    assert!(designed.stats.stationarity < config.optimality_tolerance && designed.stats.violation < config.feasibility_tolerance);
    let gait = &designed.gait;

    // Every constraint holds at the solution.
    let design = GaitDesign::new(&robot, &problem, gait.degree());
    for margin in design.constraint_report(&design.encode(&DesignStart::from_gait(gait, designed.dtheta_minus))).expect("evaluates") {
        assert!(margin.value > -1e-8, "{} is violated by {}", margin.name, margin.value);
        // The report names each family once and shares it: the same names as made one by one.
        assert_eq!((&margin.name, &margin.family), (&margin.constraint.name(&problem), &margin.constraint.family(&problem)));
    }
    assert!(designed.margins.iter().all(|m| m.name == m.constraint.name(&problem)));

    // The zero dynamics agree: speed, a stable orbit, the same cost.
    let zd = analyze_zero_dynamics(&robot, gait, DEFAULT_NODES).expect("zero dynamics");
    assert!(zd.stable && zd.delta_zero_sq > 0.0 && zd.delta_zero_sq < 1.0, "delta^2 = {}", zd.delta_zero_sq);
    assert!((zd.speed.expect("speed") - 0.8).abs() < 1e-6);
    assert!((zd.cost.expect("cost") - designed.cost).abs() < 1e-3 * designed.cost, "{:?} vs {}", zd.cost, designed.cost);

    // Closed loop with the full model: periodic from the fixed point, and the simulated cost
    // (trapezoid on 0.1 ms samples) equals the quadrature.
    let controller = HzdController::new(&robot, gait, Gains::from_epsilon(0.05));
    let start = impact_map(&robot, &zd.q_minus, &zd.dq_minus, 0.7).expect("impact");
    let mut config = SimConfig { max_steps: 20, ..SimConfig::walking() }.with_samples(1e-4, 1_000_000);
    config.integrator.rtol = 1e-12;
    config.integrator.atol = 1e-12;
    let sim = simulate(&robot, &controller, &start.q_plus, &start.dq_plus, &config);
    assert_eq!(sim.steps.len(), 20, "{}", sim.outcome);
    for step in &sim.steps {
        let residual = (step.q_minus - zd.q_minus).norm() + (step.dq_minus - zd.dq_minus).norm();
        assert!(residual < 1e-9, "fixed-point residual {residual:e}");
    }
    let first: Vec<_> = sim.samples.iter().filter(|s| s.step == 0).collect();
    // Every constraint of the problem holds along the simulated step, sampled every 0.1 ms
    // (far finer than the optimizer's phase nodes).
    use biped_runtime::Robot;
    let mut passed = false;
    for s in &first {
        assert!(s.u.amax() <= problem.max_torque, "torque {} at t = {}", s.u.amax(), s.t);
        let [ft, fn_] = [s.ground_force[0], s.ground_force[1]];
        assert!(fn_ >= problem.min_normal_force && ft.abs() <= problem.friction * fn_, "ground force {ft}, {fn_} at t = {}", s.t);
        let lean = s.q[0] + s.q[2] - std::f64::consts::PI;
        assert!(lean.abs() <= 0.35 + 1e-9, "torso lean {lean} at t = {}", s.t);
        let foot = robot.swing_foot(&s.q);
        // Ahead of the stance foot (once it has passed it), the swing foot is not below the ground.
        passed |= foot[0] > 1e-6;
        if passed && foot[0] > 0.0 {
            assert!(foot[1] >= -1e-9, "swing foot {} m below the ground {} m ahead at t = {}", -foot[1], foot[0], s.t);
        }
    }
    assert!(passed, "the swing foot passes the stance foot");
    let effort: f64 = first.windows(2).map(|w| 0.5 * (w[0].u.norm_squared() + w[1].u.norm_squared()) * (w[1].t - w[0].t)).sum();
    let simulated_cost = effort / sim.steps[0].step_length;
    let quadrature = zd.cost.expect("cost");
    assert!((simulated_cost - quadrature).abs() < 1e-5 * quadrature, "simulated {simulated_cost} vs quadrature {quadrature}");

    // From a perturbed start (dq1 + 5 %) the distance to the fixed point shrinks per step at
    // the rate delta_zero^2 once the faster modes have died out.
    let walk = simulate(&robot, &controller, &start.q_plus, &(start.dq_plus * 1.05), &SimConfig { max_steps: 16, ..SimConfig::walking() });
    assert_eq!(walk.steps.len(), 16, "{}", walk.outcome);
    let distance = |k: usize| (walk.steps[k].q_minus - zd.q_minus).norm() + (walk.steps[k].dq_minus - zd.dq_minus).norm();
    let rate = (distance(15) / distance(7)).powf(1.0 / 8.0);
    assert!((rate - zd.delta_zero_sq).abs() < 0.01 * zd.delta_zero_sq, "contraction {rate} per step, delta^2 {}", zd.delta_zero_sq);
}

#[test]
fn the_design_reaches_the_same_optimum_from_at_least_18_of_21_starts() {
    let robot = ThreeLink::default();
    let problem = biped_tests::three_link_problem(0.8);
    let starts = biped_tests::perturbed_paper_guesses(21, 0.05);
    // Two workers: CI has two cores.
    let results: Vec<Result<f64, String>> = std::thread::scope(|scope| {
        let halves: Vec<_> = starts
            .chunks(11)
            .map(|chunk| {
                let (robot, problem) = (&robot, &problem);
                scope.spawn(move || {
                    chunk
                        .iter()
                        .map(|start| design_gait(robot, problem, start, &SqpConfig::default()).map(|d| d.cost).map_err(|e| e.to_string()))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        halves.into_iter().flat_map(|h| h.join().expect("a worker")).collect()
    });
    let reference = results[0].clone().expect("the paper's guess converges");
    let same = results.iter().filter(|r| r.as_ref().is_ok_and(|j| (j - reference).abs() < 0.005 * reference)).count();
    eprintln!("{same} of 21 starts reach J = {reference}");
    assert!(same >= 18, "only {same} of 21 starts reach J = {reference}: {results:?}");
    // A start that does not converge says why, in words.
    for failure in results.iter().filter_map(|r| r.as_ref().err()) {
        assert!(failure.contains("iterations") || failure.contains("violated") || failure.contains("evaluated"), "{failure}");
    }
}

#[test]
fn a_stability_bound_below_the_optimum_s_delta_zero_squared_is_met_at_a_higher_cost() {
    // Unconstrained, the 0.8 m/s optimum has delta_zero^2 = 0.850; asking for at most 0.8
    // makes the bound active.
    let robot = ThreeLink::default();
    let mut problem = biped_tests::three_link_problem(0.8);
    let initial = paper_guess();
    let free = design_gait(&robot, &problem, &initial, &SqpConfig::default()).expect("the design converges");
    problem.max_delta_zero_sq = 0.8;
    let warm = DesignStart::from_gait(&free.gait, free.dtheta_minus);
    let bounded = design_gait(&robot, &problem, &warm, &SqpConfig::default()).expect("the design converges");
    let delta = |gait| analyze_zero_dynamics(&robot, gait, DEFAULT_NODES).expect("zero dynamics").delta_zero_sq;
    assert!(delta(&free.gait) > 0.81, "the bound must cut: {}", delta(&free.gait));
    assert!((delta(&bounded.gait) - 0.8).abs() < 1e-4, "active: delta_zero^2 = {}", delta(&bounded.gait));
    assert!(bounded.cost > free.cost, "{} vs {}", bounded.cost, free.cost);
}

/// The largest disagreement between the design's exact (jet) derivatives and central
/// differences of its values at `x`, over the cost and every constraint, separately for the
/// constraints imposed as minima over intervals (bounds, clearance) and for the rest.
fn derivative_errors<R, const N: usize, const M: usize, const NE: usize>(
    design: &GaitDesign<'_, R, N, M, NE>,
    x: &nalgebra::DVector<f64>,
) -> (f64, f64)
where
    R: biped_runtime::hzd::VirtualConstraints<N, M, NE>,
{
    use biped_runtime::optimize::{Evaluation, Nlp};
    let exact = design.evaluate(x).expect("evaluates");
    // The line search's values are the evaluation's, to the bit, and an evaluation that reuses
    // them (the accepted trial's) gives the same derivatives.
    let values = design.values(x).expect("evaluates");
    assert!(values.objective == exact.objective && values.equalities == exact.equalities && values.inequalities == exact.inequalities);
    let reused = design.evaluate(x).expect("evaluates");
    assert!(reused.gradient == exact.gradient && reused.inequality_jacobian == exact.inequality_jacobian);
    let names: Vec<String> = design.constraint_report(x).expect("evaluates").into_iter().map(|m| m.name).collect();
    let is_minimum = |name: &str| name.contains("piece") || name.contains("er at node");
    let values = |e: &Evaluation| e.equalities.iter().chain(e.inequalities.iter()).copied().collect::<Vec<f64>>();
    let rows = exact.equality_jacobian.nrows();
    let jacobian = |i: usize, j: usize| if i < rows { exact.equality_jacobian[(i, j)] } else { exact.inequality_jacobian[(i - rows, j)] };
    let error = |jet: f64, fd: f64| (jet - fd).abs() / (1.0 + jet.abs());
    let (mut smooth, mut minima) = (0.0_f64, 0.0_f64);
    for j in 0..x.len() {
        let h = 1e-5 * (1.0 + x[j].abs());
        let (mut plus, mut minus) = (x.clone(), x.clone());
        plus[j] += h;
        minus[j] -= h;
        let (p, m) = (design.evaluate(&plus).expect("evaluates"), design.evaluate(&minus).expect("evaluates"));
        smooth = smooth.max(error(exact.gradient[j], (p.objective - m.objective) / (2.0 * h)));
        for (i, (vp, vm)) in values(&p).into_iter().zip(values(&m)).enumerate() {
            let e = error(jacobian(i, j), (vp - vm) / (2.0 * h));
            if is_minimum(&names[i]) { minima = minima.max(e) } else { smooth = smooth.max(e) }
        }
    }
    (smooth, minima)
}

/// `x` with every entry moved by up to `scale` of itself (seeded).
fn perturbed(x: &nalgebra::DVector<f64>, label: &str, scale: f64) -> nalgebra::DVector<f64> {
    use rand::Rng;
    let mut rng = biped_tests::seeded(label);
    x.map(|v| v * (1.0 + scale * rng.random_range(-1.0..1.0)))
}

#[test]
fn exact_design_derivatives_match_central_differences() {
    // Three-link (clearance ahead of the stance foot, with the passing phase's derivative) and
    // RABBIT (clearance profile, four motors, degree 5), each near its guess, moved 2 % so that
    // no curve is flat (the guess holds RABBIT's stance knee constant, where the minimum over
    // an interval has no derivative). Central differences with h = 1e-5 are accurate to about
    // 1e-8 relative (RABBIT's cost there is of order 1e6, so a smaller h loses digits to
    // rounding); a minimum over an interval is differenced through the search's
    // minimizer, which moves between x + h and x - h, so those agree less closely.
    let initial = paper_guess();
    let problem = biped_tests::three_link_problem(0.8);
    let robot = ThreeLink::default();
    let design = GaitDesign::new(&robot, &problem, initial.degree());
    let (smooth, minima) = derivative_errors(&design, &perturbed(&design.encode(&initial), "three-link derivatives", 0.02));
    println!("three-link: largest relative disagreement {smooth:.1e} (smooth), {minima:.1e} (interval minima)");
    assert!(smooth < 1e-6 && minima < 1e-4, "three-link: {smooth:e}, {minima:e}");
    let p = biped::Problem::for_built_in("rabbit").expect("the problem file");
    let guess = p.initial.start::<4>().expect("the guess");
    let robot = biped_model::rabbit::Rabbit::default();
    let design = GaitDesign::new(&robot, &p.problem, guess.degree());
    let (smooth, minima) = derivative_errors(&design, &perturbed(&design.encode(&guess), "RABBIT derivatives", 0.02));
    println!("RABBIT: largest relative disagreement {smooth:.1e} (smooth), {minima:.1e} (interval minima)");
    assert!(smooth < 1e-6 && minima < 1e-4, "RABBIT: {smooth:e}, {minima:e}");
}
