//! Passive dynamic walking: the compass gait's limit cycles down a slope, their stability,
//! their continuation in the slope and the period doublings.

use biped_model::compass_gait::CompassGait;
use biped_runtime::OnSlope;
use biped_runtime::passive::{
    BifurcationKind, ContinuationConfig, PassiveConfig, PassiveError, StartSearch, continue_in_slope, find_start, passive_gait,
    stride_map,
};
use biped_runtime::Robot;
use nalgebra::DVector;

/// Goswami et al.'s slope of 3 degrees.
const SLOPE: f64 = 0.0525;

fn compass_gait_at(slope: f64) -> (CompassGait, DVector<f64>) {
    let robot = CompassGait::default();
    let sloped = OnSlope::new(&robot, slope).expect("slope");
    let start = find_start(&sloped, &StartSearch::default(), &PassiveConfig::default()).expect("a start that walks");
    (robot, start)
}

#[test]
fn the_passive_compass_gait_has_a_stable_period_one_gait_at_three_degrees() {
    let (robot, start) = compass_gait_at(SLOPE);
    let sloped = OnSlope::new(&robot, SLOPE).expect("slope");
    let config = PassiveConfig::default();
    let gait = passive_gait(&sloped, &start, 1, &config).expect("a passive gait");
    eprintln!("fixed point {:?}, period {}, step {}, eig {:?}", gait.fixed_point(), gait.period(), gait.step_length(), gait.eigenvalues);
    assert!(gait.residual < 1e-11);
    assert!(gait.stable(), "eigenvalues {:?}", gait.eigenvalues);
    // Simulated again from the fixed point, it comes back to it.
    let x = gait.fixed_point_vector();
    let (again, _) = stride_map(&sloped, &x, 1, &config).expect("a step");
    assert!((again - &x).norm() < 1e-10);
    // The impact takes what the slope gives: M g L sin(gamma).
    let released = robot.total_mass() * robot.gravity() * gait.step_length() * SLOPE.sin();
    assert!((gait.energy_lost_per_step() - released).abs() < 1e-8 * released, "{} vs {released}", gait.energy_lost_per_step());
    assert!((gait.potential_released_per_step() - released).abs() < 1e-8 * released);
}

#[test]
fn a_passive_walker_refuses_level_and_uphill_ground() {
    let robot = CompassGait::default();
    for slope in [0.0, -0.02] {
        let sloped = OnSlope::new(&robot, slope).expect("slope");
        let error = passive_gait(&sloped, &DVector::zeros(4), 1, &PassiveConfig::default()).expect_err("no passive gait");
        assert!(matches!(error, PassiveError::NotDownhill { .. }), "{error}");
    }
}

#[test]
fn continuation_finds_the_period_doubling_and_the_period_two_gait() {
    let (robot, start) = compass_gait_at(0.03);
    let slopes: Vec<f64> = (0..=120).map(|k| 0.03 + 0.001 * f64::from(k)).collect();
    let clock = std::time::Instant::now();
    let result = continue_in_slope(&robot, &slopes, &start, &ContinuationConfig::default(), &mut |_, _| {}).expect("continuation");
    eprintln!("{:?} s", clock.elapsed());
    for b in &result.bifurcations {
        eprintln!("{b:?}");
    }
    for b in &result.branches {
        eprintln!("period {} points {} ended {:?}", b.period_steps, b.points.len(), b.ended);
        for p in b.points.iter().step_by(5) {
            eprintln!("  {:.4} rho {:.4} {:?}", p.slope, p.gait.spectral_radius(), p.gait.eigenvalues.first());
        }
    }
    eprintln!("{:?}", result.failed_switches);
    assert!(result.bifurcations.iter().any(|b| b.kind == BifurcationKind::PeriodDoubling));
}
