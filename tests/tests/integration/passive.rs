//! Passive dynamic walking: the compass gait's limit cycles down a slope, their stability,
//! their continuation in the slope, the period doublings and the bifurcation diagram.

use biped_model::compass_gait::CompassGait;
use biped_runtime::passive::{
    BifurcationKind, ContinuationConfig, DiagramConfig, PassiveConfig, PassiveError, StartSearch, bifurcation_diagram, continue_in_slope,
    find_start, passive_gait, passive_step, stride_map,
};
use biped_runtime::{OnSlope, Robot};
use nalgebra::{DVector, SVector};

/// Goswami, Thuilot and Espiau's slope of 3 degrees.
const SLOPE: f64 = 0.0525;

fn start_at(robot: &CompassGait, slope: f64) -> DVector<f64> {
    find_start(robot, slope, &StartSearch::default(), &PassiveConfig::default()).expect("a start that walks")
}

#[test]
fn the_passive_compass_gait_at_three_degrees_is_periodic_stable_and_loses_what_the_slope_gives() {
    let robot = CompassGait::default();
    let sloped = OnSlope::new(&robot, SLOPE).expect("slope");
    let config = PassiveConfig::default();
    let gait = passive_gait(&sloped, &start_at(&robot, SLOPE), 1, &config).expect("a passive gait");
    assert!(gait.residual < 1e-11);
    assert!(gait.stable(), "eigenvalues {:?}", gait.eigenvalues);
    // Simulated again from the fixed point, the step comes back to it.
    let x = gait.fixed_point_vector();
    let (again, _) = stride_map(&sloped, &x, 1, &config).expect("a step");
    assert!((again - &x).norm() < 1e-10);
    // The impact takes what the slope gives: M g L sin(gamma), with L along the ground.
    let released = robot.total_mass() * robot.gravity() * gait.step_length() * SLOPE.sin();
    assert!((gait.energy_lost_per_step() - released).abs() < 1e-8 * released, "{} vs {released}", gait.energy_lost_per_step());
    assert!((gait.potential_released_per_step() - released).abs() < 1e-8 * released);
    // The trivial eigenvalue (the flow direction) is there and is zero.
    let smallest = gait.eigenvalues.last().expect("eigenvalues");
    assert!(smallest.0.hypot(smallest.1) < 1e-6, "{smallest:?}");
    assert!((gait.speed() - gait.step_length() / gait.period()).abs() < 1e-15);
}

#[test]
fn the_step_maps_jacobian_predicts_how_a_small_perturbation_evolves() {
    let robot = CompassGait::default();
    let sloped = OnSlope::new(&robot, SLOPE).expect("slope");
    let config = PassiveConfig::default();
    let gait = passive_gait(&sloped, &start_at(&robot, SLOPE), 1, &config).expect("a passive gait");
    let x = gait.fixed_point_vector();
    // A perturbation of 1e-5 along a fixed direction, stepped by the map and by the Jacobian.
    let direction = DVector::from_vec(vec![0.3, -0.5, 0.7, 0.4]).normalize();
    let mut deviation = &direction * 1e-5;
    let mut state = &x + &deviation;
    for step in 0..6 {
        let (next, _) = passive_step(&sloped, &state, &config).expect("a step");
        let linear = &gait.jacobian * &deviation;
        let actual = &next - &x;
        assert!((&actual - &linear).norm() < 1e-3 * deviation.norm() + 1e-10, "step {step}: {actual} vs {linear}");
        (deviation, state) = (actual, next);
    }
    // The same spectrum from central differences (their error, O(h^2) at h = 1e-5, is about 1e-7).
    let coarse = PassiveConfig { jacobian: biped_runtime::hzd::poincare::JacobianMethod::CentralDifferences(1e-5), ..config };
    let other = passive_gait(&sloped, &x, 1, &coarse).expect("a passive gait");
    for (a, b) in gait.eigenvalues.iter().zip(&other.eigenvalues) {
        assert!((a.0 - b.0).abs() + (a.1 - b.1).abs() < 1e-6, "{a:?} vs {b:?}");
    }
}

#[test]
fn a_passive_walker_refuses_level_and_uphill_ground_and_a_guess_far_from_any_gait() {
    let robot = CompassGait::default();
    for slope in [0.0, -0.02] {
        let sloped = OnSlope::new(&robot, slope).expect("slope");
        let error = passive_gait(&sloped, &DVector::zeros(4), 1, &PassiveConfig::default()).expect_err("no passive gait");
        assert!(matches!(error, PassiveError::NotDownhill { .. }), "{error}");
        let error = find_start(&robot, slope, &StartSearch::default(), &PassiveConfig::default()).expect_err("no start");
        assert!(matches!(error, PassiveError::NotDownhill { .. }), "{error}");
    }
    let sloped = OnSlope::new(&robot, SLOPE).expect("slope");
    // Standing still with the legs together: the robot falls.
    let error = passive_gait(&sloped, &DVector::from_vec(vec![0.0, 0.0, 0.0, 0.0]), 1, &PassiveConfig::default()).expect_err("falls");
    assert!(matches!(error, PassiveError::Step { .. } | PassiveError::NotConverged { .. }), "{error}");
    let error = passive_gait(&sloped, &DVector::from_vec(vec![0.1, f64::NAN, 0.0, 0.0]), 1, &PassiveConfig::default()).expect_err("NaN");
    assert!(matches!(error, PassiveError::BadState { .. }), "{error}");
}

#[test]
fn continuation_agrees_with_direct_solves_and_finds_the_period_doubling_and_the_period_two_gait() {
    let robot = CompassGait::default();
    let slopes: Vec<f64> = (0..=10).map(|k| 0.07 + 0.0015 * f64::from(k)).collect();
    let config = ContinuationConfig { max_period: 2, ..ContinuationConfig::default() };
    let result = continue_in_slope(&robot, &slopes, &start_at(&robot, 0.07), &config, &mut |_, _| {}).expect("continuation");
    let period_one = result.branches.iter().find(|b| b.period_steps == 1).expect("the period-1 branch");
    assert_eq!(period_one.points.len(), slopes.len(), "{:?}", period_one.ended);
    // Each point is the fixed point a direct solve finds at its slope.
    for point in period_one.points.iter().step_by(5) {
        let sloped = OnSlope::new(&robot, point.slope).expect("slope");
        let direct = passive_gait(&sloped, &start_at(&robot, point.slope), 1, &PassiveConfig::default()).expect("a direct solve");
        assert!((direct.fixed_point_vector() - point.gait.fixed_point_vector()).norm() < 1e-9, "at {}", point.slope);
    }
    // One period doubling, located to 1e-5 rad, where an eigenvalue crosses -1.
    let doubling =
        result.bifurcations.iter().find(|b| b.kind == BifurcationKind::PeriodDoubling && b.period_steps == 1).expect("a doubling");
    assert!((doubling.bracket.1 - doubling.bracket.0).abs() <= 1e-5);
    assert!((doubling.eigenvalue.0 + 1.0).abs() < 0.01 && doubling.eigenvalue.1 == 0.0, "{doubling:?}");
    assert!(slopes[0] < doubling.slope && doubling.slope < slopes[slopes.len() - 1]);
    // Before it the period-1 gait is stable; after it, not.
    for point in &period_one.points {
        assert_eq!(point.gait.stable(), point.slope < doubling.slope, "at {}", point.slope);
    }
    // The period-2 gait: a fixed point of the two-step map, not of the one-step map, stable
    // just past the doubling.
    let period_two = result.branches.iter().find(|b| b.period_steps == 2).expect("the period-2 branch");
    let first = &period_two.points[0];
    assert!(first.slope > doubling.slope && first.slope - doubling.slope < 0.0015);
    assert!(first.gait.stable(), "{:?}", first.gait.eigenvalues);
    let sloped = OnSlope::new(&robot, first.slope).expect("slope");
    let x = first.gait.fixed_point_vector();
    let (one, _) = stride_map(&sloped, &x, 1, &PassiveConfig::default()).expect("a step");
    let (two, _) = stride_map(&sloped, &x, 2, &PassiveConfig::default()).expect("two steps");
    assert!((&two - &x).norm() < 1e-10);
    assert!((&one - &x).norm() > 1e-4, "a genuine period-2 orbit");
}

#[test]
fn the_bifurcation_diagram_shows_one_step_period_before_the_doubling_and_two_after() {
    let robot = CompassGait::default();
    let slopes = [0.05, 0.08];
    let gaits: Vec<(SVector<f64, 2>, SVector<f64, 2>)> = slopes
        .iter()
        .map(|&s| {
            let sloped = OnSlope::new(&robot, s).expect("slope");
            let x = start_at(&robot, s);
            let gait = passive_gait(&sloped, &x, 1, &PassiveConfig::default()).expect("the period-1 gait");
            (gait.fixed_point().0, gait.fixed_point().1 * (1.0 + 1e-6))
        })
        .collect();
    let start = |slope: f64| if slope < 0.06 { gaits[0] } else { gaits[1] };
    let columns = bifurcation_diagram(&robot, &slopes, &start, &DiagramConfig::default(), &|_, _| {}).expect("the diagram");
    assert_eq!(columns[0].distinct_periods(), 1, "{:?}", columns[0].step_periods);
    assert_eq!(columns[1].distinct_periods(), 2, "{:?}", columns[1].step_periods);
    assert!(columns.iter().all(|c| c.stopped.is_none() && c.step_periods.len() == 64));
    // The period-1 attractor is the continued gait.
    let sloped = OnSlope::new(&robot, 0.05).expect("slope");
    let gait = passive_gait(&sloped, &start_at(&robot, 0.05), 1, &PassiveConfig::default()).expect("gait");
    assert!((columns[0].step_periods[0] - gait.period()).abs() < 1e-8);
}
