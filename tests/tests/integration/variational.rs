//! The step map's exact derivatives (the variational equations through the flow, the saltation
//! at the guard, the impact map's Jacobian) against Richardson-extrapolated central differences
//! of the simulated map, on the three-link walker, RABBIT and the passive compass gait.

use biped_model::compass_gait::CompassGait;
use biped_model::rabbit::Rabbit;
use biped_model::three_link::ThreeLink;
use biped_runtime::hzd::poincare::{PoincareConfig, full_order_poincare, step_map, step_map_with_jacobian};
use biped_runtime::hzd::{DEFAULT_NODES, Gains, Gait, HzdController, analyze_zero_dynamics};
use biped_runtime::passive::{PassiveConfig, passive_gait, stride_map};
use biped_runtime::simulate::simulate_on;
use biped_runtime::variational::{fixed_point_shift, model_derivative, step_derivatives};
use biped_runtime::{Controller, OnSlope, Robot, SimConfig, StepHeights, ZeroTorque, impact_map};
use biped_tests::rabbit_gait;
use nalgebra::{DMatrix, DVector, SVector};

/// The tight simulation every map here runs with.
fn tight() -> SimConfig {
    PoincareConfig::default().simulation
}

/// Central differences `D(h)` extrapolated twice (Richardson): `R(h) = (4 D(h/2) - D(h)) / 3`
/// cancels the `h^2` error, `(16 R(h/2) - R(h)) / 15` the `h^4` one; `h` is relative to
/// `1 + |x_j|`. What is left is `O(h^6)` and the map's noise, about `rtol / h`.
fn richardson(map: impl Fn(&DVector<f64>) -> DVector<f64>, x: &DVector<f64>, h: f64) -> DMatrix<f64> {
    let difference = |j: usize, h: f64| {
        let (mut plus, mut minus) = (x.clone(), x.clone());
        plus[j] += h;
        minus[j] -= h;
        (map(&plus) - map(&minus)) / (2.0 * h)
    };
    let columns: Vec<DVector<f64>> = (0..x.len())
        .map(|j| {
            let step = h * (1.0 + x[j].abs());
            let [d1, d2, d4] = [1.0, 2.0, 4.0].map(|k| difference(j, step / k));
            let (r1, r2) = ((&d2 * 4.0 - d1) / 3.0, (d4 * 4.0 - &d2) / 3.0);
            (r2 * 16.0 - r1) / 15.0
        })
        .collect();
    DMatrix::from_columns(&columns)
}

/// The largest entry of `exact - reference`, relative to the largest of `reference` (at least 1).
fn discrepancy(exact: &DMatrix<f64>, reference: &DMatrix<f64>) -> f64 {
    (exact - reference).amax() / reference.amax().max(1.0)
}

/// One step from `x = [q+; dq+; e]` (the landing height last): `[q+ next; dq+ next; duration; step length; q-; dq-]`.
fn simulated_step<R, C, const N: usize, const M: usize, const NE: usize>(robot: &R, controller: &C, x: &DVector<f64>) -> DVector<f64>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let q = SVector::<f64, N>::from_fn(|i, _| x[i]);
    let dq = SVector::<f64, N>::from_fn(|i, _| x[N + i]);
    let ground = StepHeights::new(vec![x[2 * N]]).expect("a finite height");
    let walk = simulate_on(robot, controller, &q, &dq, &SimConfig { max_steps: 1, ..tight() }, &ground);
    let step = walk.steps.first().expect("one step");
    let values = step.q_plus.iter().chain(&step.dq_plus).copied();
    let values = values.chain([step.t_impact - step.t_start, step.step_length]);
    DVector::from_iterator(4 * N + 2, values.chain(step.q_minus.iter().chain(&step.dq_minus).copied()))
}

/// Checks every derivative of one step from the post-impact state `(q, dq)`, and of the
/// pre-impact Poincare map at `(q-, dq-)`, against Richardson's differences; returns the worst.
fn check_step<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    pre_impact: (&SVector<f64, N>, &SVector<f64, N>),
) -> f64
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let impact = impact_map(robot, pre_impact.0, pre_impact.1, f64::INFINITY).expect("an impact");
    let exact = step_derivatives(robot, controller, (&impact.q_plus, &impact.dq_plus), 0.0, &tight()).expect("derivatives");
    let stacked = DMatrix::from_rows(
        &(0..2 * N)
            .map(|i| exact.post_impact.row(i).into_owned())
            .chain([exact.duration.clone(), exact.step_length.clone()])
            .chain((0..2 * N).map(|i| exact.pre_impact.row(i).into_owned()))
            .collect::<Vec<_>>(),
    );
    let start = DVector::from_iterator(2 * N + 1, impact.q_plus.iter().chain(&impact.dq_plus).copied().chain([0.0]));
    let reference = richardson(|x| simulated_step(robot, controller, x), &start, 2e-3);
    let step = discrepancy(&stacked, &reference);
    let x_minus = DVector::from_iterator(2 * N, pre_impact.0.iter().chain(pre_impact.1).copied());
    let (_, _, jacobian) = step_map_with_jacobian(robot, controller, &x_minus, &tight()).expect("the map");
    let reference = richardson(|x| step_map(robot, controller, x, &tight()).expect("a step").0, &x_minus, 2e-3);
    let poincare = discrepancy(&jacobian, &reference);
    step.max(poincare)
}

/// [`check_step`] at an HZD gait's fixed point under `eps = 0.1`.
fn check_hzd_gait<R, const N: usize, const M: usize, const NE: usize>(robot: &R, gait: &Gait<M>) -> f64
where
    R: biped_runtime::hzd::VirtualConstraints<N, M, NE>,
{
    let zd = analyze_zero_dynamics(robot, gait, DEFAULT_NODES).expect("zero dynamics");
    let controller = HzdController::new(robot, gait, Gains::from_epsilon(0.1));
    check_step(robot, &controller, (&zd.q_minus, &zd.dq_minus))
}

#[test]
fn the_three_link_step_s_exact_derivatives_equal_richardson_s_differences() {
    let worst = check_hzd_gait(&ThreeLink::default(), &biped_tests::walking_gait());
    assert!(worst < 1e-8, "worst {worst:e}");
}

/// The passes' width follows the core count (two of three directions on two cores, one of six
/// on one), and each direction's arithmetic is its own, so the step map's Jacobian is the same
/// bit for bit whatever the thread count.
#[test]
fn the_exact_jacobian_does_not_depend_on_the_thread_count() {
    let (robot, gait) = (ThreeLink::default(), biped_tests::walking_gait());
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let x_minus = DVector::from_iterator(6, zd.q_minus.iter().chain(&zd.dq_minus).copied());
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
        pool.install(|| step_map_with_jacobian(&robot, &controller, &x_minus, &tight()).expect("the map"))
    };
    let (image, period, jacobian) = on(1);
    assert!(jacobian.iter().all(|v| v.is_finite()) && jacobian.norm() > 0.0);
    for threads in [2, 4] {
        let other = on(threads);
        assert_eq!((&other.0, other.1), (&image, period), "{threads} threads: the step itself");
        assert_eq!(other.2, jacobian, "{threads} threads: the Jacobian");
    }
}

/// On jets the controller takes `u` and `ddq` from the `f64` law and their derivatives from
/// its differentiated linear equations; that must equal the whole law carried out on jets, at
/// states on and off the gait.
fn check_closed_loop_on_jets<R, const N: usize, const M: usize, const NE: usize>(robot: &R, gait: &Gait<M>) -> f64
where
    R: biped_runtime::hzd::VirtualConstraints<N, M, NE>,
{
    use biped_runtime::scalar::{Jet, seeded};
    let zd = analyze_zero_dynamics(robot, gait, DEFAULT_NODES).expect("zero dynamics");
    let controller = HzdController::new(robot, gait, Gains::from_epsilon(0.1));
    let mut worst: f64 = 0.0;
    for (k, node) in zd.nodes.iter().enumerate().step_by(4) {
        // Off the surface: the outputs and their rates are not zero.
        let kick = |i: usize| 0.02 * ((3 * k + 7 * i) % 5) as f64 - 0.04;
        let q = SVector::<f64, N>::from_fn(|i, _| node.q[i] + kick(i));
        let dq = SVector::<f64, N>::from_fn(|i, _| node.dq[i] - 3.0 * kick(i + 1));
        for first in (0..2 * N).step_by(4) {
            let seed = |x: f64, input: usize| seeded::<4>(x, input.checked_sub(first).filter(|&d| d < 4));
            let qj = SVector::<Jet<4>, N>::from_fn(|i, _| seed(q[i], i));
            let dqj = SVector::<Jet<4>, N>::from_fn(|i, _| seed(dq[i], N + i));
            let (u, ddq) = controller.torque_and_acceleration_on(0.0, &qj, &dqj).expect("an HZD controller").expect("the law");
            let whole = controller.terms(&qj, &dqj).expect("the law on jets");
            let plain = controller.terms(&q, &dq).expect("the law");
            // The values are the f64 law's, on the jets' values of its ingredients (a jet divides
            // by multiplying with the reciprocal, so those can differ from f64's in the last bit).
            let values = u.map(|x| x.re).iter().chain(&ddq.map(|x| x.re)).copied().collect::<Vec<_>>();
            for (value, reference) in values.iter().zip(plain.u.iter().chain(&plain.ddq)) {
                assert!(
                    (value - reference).abs() <= 1e-13 * (1.0 + reference.abs()),
                    "node {k}: {value} against the f64 law's {reference}"
                );
            }
            for (fast, reference) in u.iter().zip(&whole.u).chain(ddq.iter().zip(&whole.ddq)) {
                for d in 0..4 {
                    worst = worst.max((fast.eps[d] - reference.eps[d]).abs() / (1.0 + reference.eps[d].abs()));
                }
            }
        }
    }
    worst
}

#[test]
fn the_closed_loop_on_jets_equals_the_control_law_carried_out_on_jets() {
    let three_link = check_closed_loop_on_jets(&ThreeLink::default(), &biped_tests::walking_gait());
    let rabbit = check_closed_loop_on_jets(&Rabbit::default(), &rabbit_gait());
    assert!(three_link < 1e-11 && rabbit < 1e-11, "worst relative difference: three-link {three_link:e}, RABBIT {rabbit:e}");
}

#[test]
fn rabbit_s_exact_derivatives_equal_richardson_s_differences() {
    let worst = check_hzd_gait(&Rabbit::default(), &rabbit_gait());
    assert!(worst < 1e-8, "worst {worst:e}");
}

#[test]
fn the_passive_compass_gait_s_exact_jacobian_equals_richardson_s_differences() {
    let robot = CompassGait::default();
    let sloped = OnSlope::new(&robot, 0.05).expect("slope");
    let config = PassiveConfig::default();
    let guess = biped_runtime::passive::find_start(&robot, 0.05, &Default::default(), &config).expect("a start");
    let gait = passive_gait(&sloped, &guess, 1, &config).expect("a passive gait");
    let x = gait.fixed_point_vector();
    let reference = richardson(|x| stride_map(&sloped, x, 1, &config).expect("a step").0, &x, 2e-3);
    let worst = discrepancy(&gait.jacobian, &reference);
    assert!(worst < 1e-8, "worst {worst:e}");
}

/// The fixed point of the three-link's and RABBIT's full-order map from a start off it: the
/// residuals, and the dominant eigenvalue against the zero dynamics' `delta_zero^2`.
fn newton_from_off_the_orbit<R, const N: usize, const M: usize, const NE: usize>(robot: &R, gait: &Gait<M>, kick: f64) -> (Vec<f64>, f64)
where
    R: biped_runtime::hzd::VirtualConstraints<N, M, NE>,
{
    let zd = analyze_zero_dynamics(robot, gait, DEFAULT_NODES).expect("zero dynamics");
    let controller = HzdController::new(robot, gait, Gains::from_epsilon(0.1));
    let start = zd.dq_minus + SVector::<f64, N>::from_fn(|i, _| kick * [1.0, -1.5, 2.5][i % 3]);
    let poincare = full_order_poincare(robot, &controller, &zd.q_minus, &start, &PoincareConfig::default()).expect("fixed point");
    let (re, im) = poincare.eigenvalues[0];
    assert!(im == 0.0, "a real dominant eigenvalue, got {re}{im:+}i");
    (poincare.residuals, (re - zd.delta_zero_sq).abs())
}

#[test]
fn newton_on_the_full_order_map_converges_quadratically_and_its_dominant_eigenvalue_is_delta_squared() {
    let (three_link, three_link_gap) = newton_from_off_the_orbit(&ThreeLink::default(), &biped_tests::walking_gait(), 0.02);
    let (rabbit, rabbit_gap) = newton_from_off_the_orbit(&Rabbit::default(), &rabbit_gait(), 0.01);
    for residuals in [&three_link, &rabbit] {
        assert!(residuals.len() <= 6 && residuals[0] > 1e-2, "{residuals:?}");
        // Each residual is at most the square of the one before (times a constant of order
        // one), until the map's own noise (about 1e-12) is reached.
        for pair in residuals.windows(2).filter(|pair| pair[0] > 1e-7) {
            assert!(pair[1] < pair[0] * pair[0], "not quadratic: {residuals:?}");
        }
    }
    // The zero-dynamics surface is invariant under the flow and the impact, so the map
    // restricted to it, whose derivative is delta_zero^2, is a block of the full Jacobian.
    assert!(three_link_gap < 1e-9 && rabbit_gap < 1e-9, "{three_link_gap:e}, {rabbit_gap:e}");
}

/// One step's exact derivative in the model quantity that `robot` and `controller` carry in jet
/// direction 0, stacked as [`simulated_step`] stacks the values (no landing-height input).
fn stacked_model_derivative<R, C, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    controller: &C,
    x: &DVector<f64>,
) -> DMatrix<f64>
where
    R: Robot<N, M, NE>,
    C: Controller<N, M, NE>,
{
    let q = SVector::<f64, N>::from_fn(|i, _| x[i]);
    let dq = SVector::<f64, N>::from_fn(|i, _| x[N + i]);
    let d = model_derivative(robot, controller, (&q, &dq), 0.0, &tight()).expect("the derivative");
    let values = d.post_impact.iter().copied().chain([d.duration, d.step_length]).chain(d.pre_impact.iter().copied());
    DMatrix::from_iterator(4 * N + 2, 1, values)
}

/// `x+` with the landing height 0 appended, as [`simulated_step`] takes it.
fn on_level_landing(x: &DVector<f64>) -> DVector<f64> {
    x.clone().insert_row(x.len(), 0.0)
}

#[test]
fn the_step_s_derivative_in_the_slope_equals_richardson_s_differences_for_hzd_and_passive_gaits() {
    // The three-link gait on a 2 % slope: the controller is rebuilt on each slope, so its
    // feedback's dependence on gravity's direction is differentiated too.
    let (robot, gait, gains, slope) = (ThreeLink::default(), biped_tests::walking_gait(), Gains::from_epsilon(0.1), 0.02);
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let impact = impact_map(&robot, &zd.q_minus, &zd.dq_minus, f64::INFINITY).expect("an impact");
    let x = DVector::from_iterator(6, impact.q_plus.iter().chain(&impact.dq_plus).copied());
    let sloped = OnSlope::differentiated(&robot, slope, 0).expect("slope");
    let exact = stacked_model_derivative(&sloped, &HzdController::new(&sloped, &gait, gains), &x);
    let at = |gamma: &DVector<f64>| {
        let sloped = OnSlope::new(&robot, gamma[0]).expect("slope");
        simulated_step(&sloped, &HzdController::new(&sloped, &gait, gains), &on_level_landing(&x))
    };
    let worst = discrepancy(&exact, &richardson(at, &DVector::from_element(1, slope), 2e-3));
    assert!(worst < 1e-8, "three-link: worst {worst:e}");
    // The passive compass gait from its fixed point at 0.05 rad.
    let compass = CompassGait::default();
    let config = PassiveConfig::default();
    let guess = biped_runtime::passive::find_start(&compass, 0.05, &Default::default(), &config).expect("a start");
    let x = passive_gait(&OnSlope::new(&compass, 0.05).expect("slope"), &guess, 1, &config).expect("a passive gait").fixed_point_vector();
    let exact = stacked_model_derivative(&OnSlope::differentiated(&compass, 0.05, 0).expect("slope"), &ZeroTorque, &x);
    let at = |gamma: &DVector<f64>| simulated_step(&OnSlope::new(&compass, gamma[0]).expect("slope"), &ZeroTorque, &on_level_landing(&x));
    let worst = discrepancy(&exact, &richardson(at, &DVector::from_element(1, 0.05), 2e-3));
    assert!(worst < 1e-8, "compass gait: worst {worst:e}");
}

#[test]
fn the_passive_gait_s_fixed_point_moves_with_the_slope_as_the_implicit_function_theorem_predicts() {
    let compass = CompassGait::default();
    let config = PassiveConfig::default();
    let gait_at = |gamma: f64, guess: &DVector<f64>| {
        passive_gait(&OnSlope::new(&compass, gamma).expect("slope"), guess, 1, &config).expect("a passive gait")
    };
    let guess = biped_runtime::passive::find_start(&compass, 0.05, &Default::default(), &config).expect("a start");
    let gait = gait_at(0.05, &guess);
    let x = gait.fixed_point_vector();
    let (q, dq) = gait.fixed_point();
    let sloped = OnSlope::differentiated(&compass, 0.05, 0).expect("slope");
    let step = model_derivative(&sloped, &ZeroTorque, (&q, &dq), 0.0, &config.simulation).expect("the derivative");
    let predicted = fixed_point_shift(&gait.jacobian, &step.post_impact).expect("no eigenvalue at 1");
    // The step length at the fixed point moves directly and through the fixed point.
    let level = OnSlope::new(&compass, 0.05).expect("slope");
    let start = step_derivatives(&level, &ZeroTorque, (&q, &dq), 0.0, &config.simulation).expect("derivatives");
    let length_shift = step.step_length + (start.step_length.columns(0, 4) * &predicted)[0];
    // The fixed points of neighbouring slopes, each solved by Newton to its own tolerance.
    let h = 1e-4;
    let (up, down) = (gait_at(0.05 + h, &x), gait_at(0.05 - h, &x));
    let difference = (up.fixed_point_vector() - down.fixed_point_vector()) / (2.0 * h);
    let gap = (&predicted - &difference).amax() / difference.amax();
    assert!(gap < 1e-5, "predicted {predicted}, differences {difference}, relative gap {gap:e}");
    let length_difference = (up.steps[0].step_length - down.steps[0].step_length) / (2.0 * h);
    assert!((length_shift - length_difference).abs() < 1e-5 * length_difference.abs(), "{length_shift} against {length_difference}");
    // Steeper ground, longer steps.
    assert!(length_shift > 0.0, "d step length / d gamma = {length_shift}");
}

#[test]
fn analyze_reports_the_exact_slope_sensitivity_that_analyses_on_neighbouring_slopes_confirm() {
    let gait = biped_tests::workspace_root().join("model/gaits/three_link_walking.json");
    let at = |slope: f64| crate::cli::json(&["analyze", "--gait", gait.to_str().expect("UTF-8"), "--slope", &slope.to_string(), "--json"]);
    let (slope, h) = (0.02, 1e-4);
    let centre = at(slope);
    let sensitivity = &centre["slope_sensitivity"];
    let (up, down) = (at(slope + h), at(slope - h));
    for key in ["speed", "period"] {
        let exact = sensitivity[key].as_f64().expect("a number");
        let difference = (up[key].as_f64().expect("a number") - down[key].as_f64().expect("a number")) / (2.0 * h);
        assert!((exact - difference).abs() < 1e-5 * difference.abs(), "{key}: exact {exact}, differences {difference}");
    }
    // Steeper ground speeds the gait up; its impact posture, set by the virtual constraints, and
    // so its step length, does not move.
    assert!(sensitivity["speed"].as_f64().expect("speed") > 0.0);
    assert!(sensitivity["step_length"].as_f64().expect("step length").abs() < 1e-9, "{sensitivity}");
    let text = crate::cli::biped(&["analyze", "--gait", gait.to_str().expect("UTF-8")]).expect("the analysis");
    assert!(text.contains("per 0.01 rad more downhill slope: speed +"), "{text}");
}

#[test]
fn parameter_sensitivities_move_the_full_order_fixed_point_as_neighbouring_parameters_do_and_g_scales_time() {
    let gait = biped_tests::workspace_root().join("model/gaits/three_link_walking.json");
    let gait = gait.to_str().expect("UTF-8");
    let centre = crate::cli::json(&["analyze", "--gait", gait, "--parameter-sensitivity", "--json"]);
    let sensitivity = &centre["parameter_sensitivity"];
    let fixed_point = |report: &serde_json::Value| -> DVector<f64> {
        let values =
            |key: &str| report["fixed_point"][key].as_array().expect(key).iter().map(|v| v.as_f64().expect("a number")).collect::<Vec<_>>();
        DVector::from_vec([values("q_minus"), values("dq_minus")].concat())
    };
    // Masses and lengths change the impact map, so the orbit leaves the zero dynamics: only the
    // full-order fixed point can say how it moves.
    for (name, value, h) in [("m", 5.0, 1e-3), ("mt", 10.0, 1e-3), ("l", 0.5, 1e-4), ("r", 1.0, 1e-4)] {
        let at = |v: f64| fixed_point(&crate::cli::json(&["analyze", "--gait", gait, "--param", &format!("{name}={v}"), "--json"]));
        let difference = (at(value + h) - at(value - h)) / (2.0 * h);
        let exact = DVector::from_vec(
            sensitivity[name]["fixed_point_pre_impact"].as_array().expect("a list").iter().map(|v| v.as_f64().expect("a number")).collect(),
        );
        let gap = (&exact - &difference).amax() / difference.amax();
        assert!(gap < 1e-5, "{name}: exact {exact}, differences {difference}, relative gap {gap:e}");
    }
    // Gravity leaves the impact map alone and only rescales time: the orbit is the same path,
    // walked sqrt(g) times as fast, so d speed / d g = speed / (2 g).
    let speed = centre["speed"].as_f64().expect("speed");
    let dg = sensitivity["g"]["speed"].as_f64().expect("d speed / d g");
    assert!((dg - speed / (2.0 * 9.81)).abs() < 1e-9, "{dg} against {}", speed / (2.0 * 9.81));
    assert!(sensitivity["g"]["step_length"].as_f64().expect("d step length / d g").abs() < 1e-12);
}
