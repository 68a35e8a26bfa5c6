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
use biped_runtime::variational::step_derivatives;
use biped_runtime::{Controller, OnSlope, Robot, SimConfig, StepHeights, impact_map};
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

fn rabbit_gait() -> Gait<4> {
    let p = biped::Problem::for_built_in("rabbit").expect("the problem file");
    let initial = p.initial.start().expect("the guess");
    biped_runtime::hzd::design::design_gait(&Rabbit::default(), &p.problem, &initial, &Default::default()).expect("designs").gait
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
