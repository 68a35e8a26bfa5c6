//! The ground: slopes (gravity tilted in the ground frame) and per-step terrain heights.

use biped_model::RobotVisitor;
use biped_model::compass_gait::CompassGait;
use biped_model::three_link::ThreeLink;
use biped_runtime::hzd::design::design_gait;
use biped_runtime::hzd::{DEFAULT_NODES, Gains, HzdController, VirtualConstraints, analyze_zero_dynamics};
use biped_runtime::optimize::SqpConfig;
use biped_runtime::simulate::{energy, ground_force, simulate_on, split};
use biped_runtime::{FlatGround, OnSlope, Outcome, Robot, SimConfig, StepHeights, ZeroTorque, forward_dynamics, impact_map, simulate};
use biped_tests::{for_each_robot, random_vector, seeded};
use nalgebra::SVector;

#[derive(Clone)]
struct SlopedEnergy;

impl RobotVisitor for SlopedEnergy {
    type Output = ();
    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) {
        let mut rng = seeded(&format!("sloped energy {}", robot.name()));
        for slope in [0.08, -0.12] {
            let sloped = OnSlope::new(robot, slope).expect("slope");
            let q: SVector<f64, N> = random_vector(&mut rng, 0.4);
            let dq: SVector<f64, N> = random_vector(&mut rng, 1.0);
            let mut config = SimConfig::flow_only(0.4);
            config.integrator.rtol = 1e-12;
            config.integrator.atol = 1e-12;
            let sim = simulate(&sloped, &ZeroTorque, &q, &dq, &config);
            assert!(matches!(sim.outcome, Outcome::TimeLimit { .. }), "{}: {}", robot.name(), sim.outcome);
            let (q1, dq1) = split(&sim.final_state);
            let (e0, e1) = (energy(&sloped, &q, &dq), energy(&sloped, &q1, &dq1));
            assert!((e1 - e0).abs() < 1e-8 * (1.0 + e0.abs()), "{} on {slope}: energy {e0} -> {e1}", robot.name());
            // The level potential alone is not conserved on a slope: the check has teeth.
            let level = |q: &SVector<f64, N>, dq: &SVector<f64, N>| energy(robot, q, dq);
            assert!((level(&q1, &dq1) - level(&q, &dq)).abs() > 1e-4, "{} on {slope}: the flow did not feel the slope", robot.name());
        }
    }
}

#[test]
fn passive_flow_on_a_slope_conserves_kinetic_plus_the_slopes_potential_energy() {
    for_each_robot(SlopedEnergy);
}

#[derive(Clone)]
struct SlopedGravity;

impl RobotVisitor for SlopedGravity {
    type Output = ();
    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) {
        let mut rng = seeded(&format!("sloped gravity {}", robot.name()));
        for slope in [0.3, -0.05] {
            let sloped = OnSlope::new(robot, slope).expect("slope");
            for _ in 0..5 {
                let q: SVector<f64, N> = random_vector(&mut rng, 1.0);
                let g = sloped.gravity_vector(&q);
                let terms = sloped.dynamics_terms(&q, &SVector::zeros());
                for i in 0..N {
                    let mut e = SVector::<f64, N>::zeros();
                    e[i] = 1e-6;
                    let numeric = (sloped.potential_energy(&(q + e)) - sloped.potential_energy(&(q - e))) / 2e-6;
                    assert!((g[i] - numeric).abs() < 1e-6 * (1.0 + numeric.abs()), "{}: dV/dq{i} {numeric} vs G {}", robot.name(), g[i]);
                    assert_eq!(terms.gravity_vector[i], g[i], "dynamics_terms and gravity_vector agree");
                }
            }
            // Gravity in the ground frame: magnitude g, pulling downhill for a positive slope.
            let gravity = sloped.gravity_in_ground_frame();
            assert!((gravity.norm() - robot.gravity()).abs() < 1e-12);
            assert!((gravity[0] - robot.gravity() * slope.sin()).abs() < 1e-12);
        }
    }
}

#[test]
fn gravity_on_a_slope_is_the_gradient_of_the_slopes_potential() {
    for_each_robot(SlopedGravity);
}

#[derive(Clone)]
struct LevelSlope;

impl RobotVisitor for LevelSlope {
    type Output = ();
    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) {
        let level = OnSlope::new(robot, 0.0).expect("slope");
        let mut rng = seeded(&format!("level slope {}", robot.name()));
        for _ in 0..5 {
            let q: SVector<f64, N> = random_vector(&mut rng, 1.0);
            let dq: SVector<f64, N> = random_vector(&mut rng, 1.0);
            let u: SVector<f64, M> = random_vector(&mut rng, 10.0);
            assert_eq!(level.gravity_vector(&q), robot.gravity_vector(&q));
            assert_eq!(level.dynamics_terms(&q, &dq), robot.dynamics_terms(&q, &dq));
            assert_eq!(level.potential_energy(&q), robot.potential_energy(&q));
            let (a, b) = (forward_dynamics(&level, &q, &dq, &u), forward_dynamics(robot, &q, &dq, &u));
            assert_eq!(a, b);
            if let Ok(ddq) = b {
                assert_eq!(ground_force(&level, &q, &dq, &ddq), ground_force(robot, &q, &dq, &ddq));
            }
        }
    }
}

#[test]
fn at_slope_zero_every_quantity_is_the_level_robots_bit_for_bit() {
    for_each_robot(LevelSlope);
}

#[test]
fn at_slope_zero_a_closed_loop_walk_is_the_level_walk_bit_for_bit() {
    let robot = ThreeLink::default();
    let gait = biped_tests::walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let start = impact_map(&robot, &zd.q_minus, &zd.dq_minus, f64::INFINITY).expect("impact");
    let config = SimConfig { max_steps: 5, ..SimConfig::walking() };
    let level = OnSlope::new(&robot, 0.0).expect("slope");
    let a = simulate(&robot, &HzdController::new(&robot, &gait, Gains::default()), &start.q_plus, &start.dq_plus, &config);
    let b = simulate(&level, &HzdController::new(&level, &gait, Gains::default()), &start.q_plus, &start.dq_plus, &config);
    assert_eq!(a.steps.len(), 5);
    assert_eq!(a.steps, b.steps);
}

#[test]
fn slopes_steeper_than_half_a_radian_and_non_numbers_are_refused() {
    let robot = ThreeLink::default();
    for bad in [0.51, -0.6, f64::NAN, f64::INFINITY] {
        assert!(OnSlope::new(&robot, bad).is_err(), "slope {bad} was accepted");
    }
    assert!(OnSlope::new(&robot, 0.5).is_ok());
}

/// The three-link gait designed on `slope` from the problem file's guess.
fn three_link_gait_on(slope: f64) -> biped_runtime::hzd::Gait<2> {
    let robot = ThreeLink::default();
    let sloped = OnSlope::new(&robot, slope).expect("slope");
    let guess = biped_tests::paper_guess();
    let designed =
        design_gait(&sloped, &biped_tests::three_link_problem(0.8), &guess, &SqpConfig::default()).expect("the design converges");
    designed.gait
}

#[test]
fn a_gait_designed_downhill_walks_periodically_there_and_converges_to_the_predicted_orbit_on_another_slope() {
    let robot = ThreeLink::default();
    let slope = 0.04;
    let gait = three_link_gait_on(slope);
    let sloped = OnSlope::new(&robot, slope).expect("slope");
    let zd = analyze_zero_dynamics(&sloped, &gait, DEFAULT_NODES).expect("zero dynamics");
    assert!(zd.exists && zd.stable);
    // Downhill, the slope does part of the work: cheaper than level ground's 163.8 N^2 m s.
    let level_cost = analyze_zero_dynamics(&robot, &three_link_gait_on(0.0), DEFAULT_NODES).expect("level").cost.expect("cost");
    assert!(zd.cost.expect("cost") < 0.5 * level_cost, "{:?} vs {level_cost}", zd.cost);
    let controller = HzdController::new(&sloped, &gait, Gains::default());
    let start = impact_map(&sloped, &zd.q_minus, &zd.dq_minus, f64::INFINITY).expect("impact");
    let walk = simulate(&sloped, &controller, &start.q_plus, &start.dq_plus, &SimConfig { max_steps: 20, ..SimConfig::walking() });
    assert_eq!(walk.steps.len(), 20, "{}", walk.outcome);
    for step in &walk.steps {
        let distance = ((step.q_minus - zd.q_minus).norm_squared() + (step.dq_minus - zd.dq_minus).norm_squared()).sqrt();
        assert!(distance < 1e-9, "periodic to 1e-9: {distance}");
    }
    // On a gentler slope the zero dynamics predict another orbit; the walk goes to it.
    let other = OnSlope::new(&robot, 0.03).expect("slope");
    let predicted = analyze_zero_dynamics(&other, &gait, DEFAULT_NODES).expect("zero dynamics");
    assert!(predicted.exists && predicted.stable, "the analysis predicts a stable orbit at 0.03");
    let controller = HzdController::new(&other, &gait, Gains::default());
    let walk = simulate(&other, &controller, &start.q_plus, &start.dq_plus, &SimConfig { max_steps: 60, ..SimConfig::walking() });
    assert_eq!(walk.steps.len(), 60, "{}", walk.outcome);
    let last = walk.steps.last().expect("steps");
    let distance = ((last.q_minus - predicted.q_minus).norm_squared() + (last.dq_minus - predicted.dq_minus).norm_squared()).sqrt();
    let first = &walk.steps[0];
    let initial = ((first.q_minus - predicted.q_minus).norm_squared() + (first.dq_minus - predicted.dq_minus).norm_squared()).sqrt();
    assert!(initial > 1e-3, "the orbits differ: {initial}");
    assert!(distance < 1e-6 * (1.0 + initial), "converged to the predicted orbit: {distance} (from {initial})");
    assert!((last.step_length - predicted.step_length).abs() < 1e-6);
    // On level ground the analysis finds no orbit (the robot does not carry itself over
    // mid-stance: zeta does not stay positive); the walk ends without completing its steps.
    let level = OnSlope::new(&robot, 0.0).expect("slope");
    let predicted = analyze_zero_dynamics(&level, &gait, DEFAULT_NODES).expect("zero dynamics");
    assert!(!predicted.exists);
    let controller = HzdController::new(&level, &gait, Gains::default());
    let walk = simulate(&level, &controller, &start.q_plus, &start.dq_plus, &SimConfig { max_steps: 60, ..SimConfig::walking() });
    assert!(
        walk.steps.len() < 3 && !matches!(walk.outcome, Outcome::StepLimit { .. }),
        "{} after {} steps",
        walk.outcome,
        walk.steps.len()
    );
}

#[test]
fn a_step_down_makes_the_next_impact_happen_that_much_lower() {
    let robot = ThreeLink::default();
    let gait = biped_tests::walking_gait();
    let zd = analyze_zero_dynamics(&robot, &gait, DEFAULT_NODES).expect("zero dynamics");
    let start = impact_map(&robot, &zd.q_minus, &zd.dq_minus, f64::INFINITY).expect("impact");
    let controller = HzdController::new(&robot, &gait, Gains::default());
    let config = SimConfig { max_steps: 4, ..SimConfig::walking() };
    let heights = [0.0, -0.012, 0.004];
    let walk =
        simulate_on(&robot, &controller, &start.q_plus, &start.dq_plus, &config, &StepHeights::new(heights.to_vec()).expect("finite"));
    assert_eq!(walk.steps.len(), 4, "{}", walk.outcome);
    for (k, step) in walk.steps.iter().enumerate() {
        let expected = heights.get(k).copied().unwrap_or(0.0);
        assert_eq!(step.step_height, expected);
        let foot = robot.swing_foot(&step.q_minus);
        assert!((foot[1] - expected).abs() < 1e-10, "step {k}: the foot landed at {} not {expected}", foot[1]);
    }
    // The first step, on level ground, is the level walk's.
    let flat = simulate_on(&robot, &controller, &start.q_plus, &start.dq_plus, &config, &FlatGround);
    assert_eq!(walk.steps[0], flat.steps[0]);
    assert_ne!(walk.steps[1].q_minus, flat.steps[1].q_minus);
}

#[test]
fn a_start_with_the_swing_foot_inside_the_ground_is_refused() {
    let robot = CompassGait::default();
    // Legs apart, the swing foot ahead of the stance foot and 2 cm below a step of +2 cm.
    let q = SVector::<f64, 2>::new(-0.2, 0.4);
    let terrain = StepHeights::new(vec![0.02]).expect("finite");
    let sim = simulate_on(&robot, &ZeroTorque, &q, &SVector::zeros(), &SimConfig::walking(), &terrain);
    assert!(matches!(sim.outcome, Outcome::StartsInsideGround { depth } if (depth - 0.02).abs() < 1e-9), "{}", sim.outcome);
}

#[test]
fn three_link_and_rabbit_design_and_walk_twenty_steps_up_and_down_a_five_percent_slope() {
    use biped_model::rabbit::Rabbit;
    fn design_and_walk<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(robot: &R, name: &str) {
        let problem = biped::Problem::for_built_in(name).expect("the problem file");
        for slope in [-0.05, 0.05] {
            let sloped = OnSlope::new(robot, slope).expect("slope");
            let guess = problem.initial.start::<M>().expect("rows");
            let designed =
                design_gait(&sloped, &problem.problem, &guess, &SqpConfig::default()).unwrap_or_else(|e| panic!("{name} on {slope}: {e}"));
            let zd = analyze_zero_dynamics(&sloped, &designed.gait, DEFAULT_NODES).expect("zero dynamics");
            assert!(zd.exists && zd.stable, "{name} on {slope}");
            let controller = HzdController::new(&sloped, &designed.gait, Gains::default());
            let start = impact_map(&sloped, &zd.q_minus, &zd.dq_minus, f64::INFINITY).expect("impact");
            let config = SimConfig { max_steps: 20, ..SimConfig::walking() };
            let walk = simulate(&sloped, &controller, &start.q_plus, &start.dq_plus, &config);
            assert_eq!(walk.steps.len(), 20, "{name} on {slope}: {}", walk.outcome);
            let last = walk.steps.last().expect("steps");
            assert!((last.step_length - zd.step_length).abs() < 1e-7, "{name} on {slope}: the walk keeps the designed step");
        }
    }
    design_and_walk(&ThreeLink::default(), "three_link");
    design_and_walk(&Rabbit::default(), "rabbit");
}
