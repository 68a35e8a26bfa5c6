//! Robustness on cases with known answers: basins of attraction, pushes, rough ground and
//! model error.

use biped_model::compass_gait::CompassGait;
use biped_model::three_link::ThreeLink;
use biped_runtime::hzd::{DEFAULT_NODES, Gains, HzdController, analyze_zero_dynamics};
use biped_runtime::passive::{PassiveConfig, StartSearch, find_start, passive_gait};
use biped_runtime::robustness::{
    BasinConfig, BasinError, Class, FirstPassage, FixedPoint, FootLoss, PushConfig, PushVerdict, TorquesOnly, Verdict, apply_impulse,
    basin_slice, classify, draw_parameters, estimate_passage, first_passages, hip_jacobian, horizontal, linearize_step, plant_trials,
    push_limits, push_setup, push_trial, sensitivity_norm,
};
use biped_runtime::simulate::{peaks, simulate_on};
use biped_runtime::{OnSlope, Outcome, Robot, SimConfig, ZeroTorque, impact_map, simulate};
use nalgebra::{Vector2, Vector3};

/// The three-link test gait's fixed point, post-impact and pre-impact.
fn three_link_fixed_point(robot: &ThreeLink, gait: &biped_runtime::hzd::Gait<2>) -> FixedPoint<3> {
    let fixed = FixedPoint::of_hzd_gait(robot, gait).expect("a fixed point");
    // The library's fixed point is the zero dynamics' orbit through the impact map.
    let zd = analyze_zero_dynamics(robot, gait, DEFAULT_NODES).expect("zero dynamics");
    let impact = impact_map(robot, &zd.q_minus, &zd.dq_minus, f64::INFINITY).expect("impact");
    assert_eq!(fixed, FixedPoint { post_impact: (impact.q_plus, impact.dq_plus), pre_impact: (zd.q_minus, zd.dq_minus) });
    fixed
}

#[test]
fn the_fixed_point_converges_a_push_back_falls_and_a_foot_in_the_ground_is_refused() {
    let robot = ThreeLink::default();
    let gait = biped_tests::walking_gait();
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let fixed = three_link_fixed_point(&robot, &gait);
    let config = BasinConfig::default();
    let (q, dq) = fixed.post_impact;
    assert_eq!(classify(&robot, &controller, &q, &dq, &fixed, &config), Verdict::Converged { steps: 1 });
    // A 10 % faster start comes back within the steps allowed.
    let faster = Vector3::new(dq[0] * 1.1, dq[1], dq[2]);
    assert!(matches!(classify(&robot, &controller, &q, &faster, &fixed, &config), Verdict::Converged { steps } if steps > 1));
    // Thrown backwards it fails in its first step.
    let backwards = -dq * 3.0;
    let verdict = classify(&robot, &controller, &q, &backwards, &fixed, &config);
    assert!(matches!(verdict, Verdict::Failed { step: 0, .. }), "{verdict:?}");
    // A swing foot inside the ground ahead of the stance foot is refused before any step.
    let (q_minus, _) = fixed.pre_impact;
    let inside = [0.05, -0.05]
        .into_iter()
        .map(|d| Vector3::new(q_minus[0], q_minus[1] + d, q_minus[2]))
        .find(|q| robot.swing_foot(q)[0] > 0.0 && robot.swing_foot(q)[1] < -1e-3)
        .expect("a nearby pose with the foot below the ground");
    let verdict = classify(&robot, &controller, &inside, &dq, &fixed, &config);
    assert!(matches!(verdict, Verdict::Failed { step: 0, outcome: Outcome::StartsInsideGround { .. } }), "{verdict:?}");
}

#[test]
fn a_torque_limit_below_the_gait_s_peak_torque_fails_the_fixed_point_and_one_above_it_does_not() {
    let robot = ThreeLink::default();
    let gait = biped_tests::walking_gait();
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let fixed = three_link_fixed_point(&robot, &gait);
    let (q, dq) = fixed.post_impact;
    // The nominal step's peak torque, sampled finely.
    let sampled = SimConfig { max_steps: 1, ..SimConfig::walking() }.with_samples(1e-4, 100_000);
    let peak = peaks(&simulate(&robot, &controller, &q, &dq, &sampled).samples).torque.max();
    assert!(peak > 1.0, "{peak}");
    let limited = |limit: f64| {
        let mut config = BasinConfig::default();
        config.simulation.torque_limit = Some(limit);
        classify(&robot, &controller, &q, &dq, &fixed, &config)
    };
    assert_eq!(limited(1.01 * peak), Verdict::Converged { steps: 1 });
    match limited(0.9 * peak) {
        Verdict::Failed { step: 0, outcome: Outcome::TorqueLimit { torque, limit, .. } } => {
            assert!(torque.abs() > limit && torque.abs() <= peak * (1.0 + 1e-3), "{torque} vs {limit}, peak {peak}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_passive_compass_gait_s_basin_holds_its_fixed_point_and_not_every_start() {
    let robot = CompassGait::default();
    let slope = 0.0525;
    let sloped = OnSlope::new(&robot, slope).expect("slope");
    let config = PassiveConfig::default();
    let guess = find_start(&robot, slope, &StartSearch::default(), &config).expect("a start");
    let gait = passive_gait(&sloped, &guess, 1, &config).expect("the passive gait");
    let (q, dq) = gait.fixed_point();
    let fixed = FixedPoint::from_post_impact(&sloped, &ZeroTorque, (q, dq), &SimConfig::walking()).expect("one step");
    let basin_config = BasinConfig { steps: 40, ..BasinConfig::default() };
    // dq1 (entry 2) and q1 (entry 0), the centre cell at the fixed point.
    let (axes, grid) = ([2, 0], [5, 5]);
    let ranges = [(dq[0] - 0.5, dq[0] + 0.5), (q[0] - 0.1, q[0] + 0.1)];
    let basin = basin_slice(&sloped, &ZeroTorque, &fixed, axes, ranges, grid, &basin_config).expect("a slice");
    assert_eq!(basin.cells.len(), 25);
    let centre = &basin.cells[2 * 5 + 2];
    assert_eq!(centre.index, (2, 2));
    assert!((centre.at.0 - dq[0]).abs() < 1e-12 && (centre.at.1 - q[0]).abs() < 1e-12);
    assert_eq!(centre.verdict.class(), Class::Converged, "{:?}", centre.verdict);
    eprintln!("compass basin slice: {} of 25 converge", basin.fraction * 25.0);
    assert!(basin.fraction > 0.0 && basin.fraction < 1.0, "the slice holds starts of both kinds: {}", basin.fraction);
    let failed = basin.cells.iter().filter(|c| c.verdict.class() == Class::Failed).count();
    assert!(failed > 0, "some starts fall");
    // The same slice again is the same, cell for cell.
    assert_eq!(basin_slice(&sloped, &ZeroTorque, &fixed, axes, ranges, grid, &basin_config).expect("a slice"), basin);
    // Bad slices are refused.
    let refused = |axes, ranges, grid| basin_slice(&sloped, &ZeroTorque, &fixed, axes, ranges, grid, &basin_config);
    assert!(matches!(refused([0, 0], ranges, grid), Err(BasinError::Axes { .. })));
    assert!(matches!(refused([0, 4], ranges, grid), Err(BasinError::Axes { .. })));
    assert!(matches!(refused(axes, ranges, [0, 5]), Err(BasinError::Grid { .. })));
    assert!(matches!(refused(axes, [(1.0, 0.0), ranges[1]], grid), Err(BasinError::Range { axis: 0, .. })));
}

#[test]
fn biped_robustness_basin_maps_a_passive_and_an_hzd_gait_and_refuses_bad_input() {
    use crate::cli::{biped, json};
    let dir = std::env::temp_dir().join(format!("biped-basin-{}", std::process::id()));
    let out = dir.to_str().expect("UTF-8");
    // The passive compass gait; the default ranges are centred on the fixed point, so the
    // middle cell of an odd grid is the fixed point itself.
    let summary = json(&[
        "robustness",
        "basin",
        "--model",
        "compass_gait",
        "--passive",
        "--slope",
        "0.0525",
        "--grid",
        "5x5",
        "--steps",
        "20",
        "--out",
        out,
        "--json",
    ]);
    let counts = &summary["counts"];
    let total: u64 = ["converged", "failed", "neither"].iter().map(|k| counts[k].as_u64().expect("a count")).sum();
    assert_eq!(total, 25);
    let fraction = summary["fraction"].as_f64().expect("fraction");
    assert!((fraction - counts["converged"].as_f64().expect("count") / 25.0).abs() < 1e-15 && fraction > 0.0);
    let cells = cells_of(&dir);
    assert_eq!(cells.len(), 25);
    let middle = cells.iter().find(|c| c["i"] == 2 && c["j"] == 2).expect("the middle cell");
    assert_eq!(middle["class"], "converged", "{middle}");
    assert!((middle["x"].as_f64().expect("x") - summary["fixed_point"][0].as_f64().expect("fixed point")).abs() < 1e-12);
    let csv = std::fs::read_to_string(dir.join("basin.csv")).expect("basin.csv");
    assert_eq!(csv.lines().count(), 26);
    assert!(csv.starts_with("i,j,dq1,q1,class,steps,outcome\n"), "{csv}");
    let (width, height, _) = crate::walk::decode_png(&dir.join("basin.png"));
    assert_eq!((width, height), (1100, 760));
    // An HZD gait from its file.
    let gait = biped_tests::workspace_root().join("model/gaits/three_link_walking.json");
    let summary =
        json(&["robustness", "basin", "--gait", gait.to_str().expect("UTF-8"), "--grid", "3x3", "--steps", "15", "--out", out, "--json"]);
    let middle = cells_of(&dir).into_iter().find(|c| c["i"] == 1 && c["j"] == 1).expect("middle");
    assert_eq!(middle["class"], "converged", "{summary}");
    // Bad input, refused with the reason.
    for (args, expected) in [
        (vec!["--grid", "0x5", "--passive", "--slope", "0.05"], "--grid"),
        (vec!["--axes", "dq1,q9", "--passive", "--slope", "0.05"], "q9"),
        (vec!["--passive"], "--slope"),
        (vec![], "--gait"),
        (vec!["--range", "1:0,0:1", "--passive", "--slope", "0.05"], "--range"),
        (vec!["--shard", "3/3", "--passive", "--slope", "0.05"], "out of range"),
    ] {
        let mut argv = vec!["robustness", "basin", "--model", "compass_gait", "--out", out];
        argv.extend(args);
        let err = biped(&argv).expect_err("refused");
        assert!(err.contains(expected), "{argv:?}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_impulse_changes_the_angular_momentum_about_the_foot_by_its_moment_and_the_ground_holds_only_what_it_can() {
    let robot = ThreeLink::default();
    let gait = biped_tests::walking_gait();
    let fixed = three_link_fixed_point(&robot, &gait);
    let (q, dq) = fixed.post_impact;
    let jacobian = hip_jacobian(&robot, &q);
    // The jets' Jacobian against central differences of the hip's position.
    for j in 0..3 {
        let h = 1e-6;
        let mut e = Vector3::zeros();
        e[j] = h;
        let column = (robot.hip_position(&(q + e)) - robot.hip_position(&(q - e))) / (2.0 * h);
        assert!((column - jacobian.column(j)).norm() < 1e-8, "column {j}");
    }
    let hip = robot.hip_position(&q);
    for size in [0.5, 3.0] {
        let impulse = Vector2::new(size, 0.0);
        // After impact the hip is behind the stance foot: a forward push loads the leg.
        let pushed = apply_impulse(&robot, &q, &dq, &jacobian, &impulse, 0.7).expect("held");
        // The ground's impulse acts at the foot, so only the push has a moment about it.
        let moment = hip[0] * impulse[1] - hip[1] * impulse[0];
        let change = robot.angular_momentum(&q, &pushed) - robot.angular_momentum(&q, &dq);
        assert!((change - moment).abs() < 1e-10 * moment.abs().max(1.0), "{change} vs {moment}");
        // And the hip's velocity changes by J (dq+ - dq-) in the push's direction.
        assert!((jacobian * (pushed - dq))[0] > 0.0);
        // Pulled backward, the stance foot would have to be held down: it lifts off.
        let loss = apply_impulse(&robot, &q, &dq, &jacobian, &(-impulse), 0.7).expect_err("lifts off");
        assert!(matches!(loss, FootLoss::LiftOff { normal } if normal < 0.0), "{loss:?}");
    }
    // With almost no friction the loaded foot slips instead.
    let loss = apply_impulse(&robot, &q, &dq, &jacobian, &Vector2::new(1.0, 0.0), 1e-3).expect_err("slips");
    assert!(matches!(loss, FootLoss::Slip { .. }), "{loss:?}");
    // Level ground: forward is +x; on a downhill slope it tilts with the ground frame.
    assert!((horizontal(&robot.gravity_in_ground_frame()) - Vector2::new(1.0, 0.0)).norm() < 1e-15);
    let sloped = OnSlope::new(&robot, 0.1).expect("slope");
    let forward = horizontal(&sloped.gravity_in_ground_frame());
    assert!((forward - Vector2::new(0.1_f64.cos(), 0.1_f64.sin())).norm() < 1e-15, "{forward}");
}

#[test]
fn a_push_across_the_massless_torso_rod_turns_only_the_torso() {
    let robot = ThreeLink::default();
    let model = biped::Model::resolve("three_link").expect("built in");
    let skeleton = biped::Skeleton::new(&model, &model.parameters(&[]).expect("defaults")).expect("skeleton");
    let torso = skeleton.torso().expect("the three-link has a torso");
    let gait = biped_tests::walking_gait();
    let (q, dq) = three_link_fixed_point(&robot, &gait).post_impact;
    let rows = torso.center_of_mass_jacobian(q.as_slice());
    let jacobian = nalgebra::Matrix2x3::from_fn(|r, c| rows[r][c]);
    let at = |q: &Vector3<f64>| Vector2::from(torso.center_of_mass(q.as_slice()));
    for j in 0..3 {
        let h = 1e-6;
        let e = Vector3::ith(j, h);
        assert!(((at(&(q + e)) - at(&(q - e))) / (2.0 * h) - jacobian.column(j)).norm() < 1e-8, "column {j}");
    }
    // The torso is a point mass mt on a massless rod hinged at the hip: across the rod an
    // impulse P reaches nothing else, so only q3 turns, by |P| / (mt l), and the ground does
    // no work.
    let (center, hip) = (at(&q), robot.hip_position(&q));
    let (mt, l) = (robot.params().mt, robot.params().l);
    assert!(((center - hip).norm() - l).abs() < 1e-14);
    let rod = (center - hip) / l;
    let across = Vector2::new(-rod[1], rod[0]) * 2.0;
    let change = apply_impulse(&robot, &q, &dq, &jacobian, &across, 0.7).expect("the foot feels nothing") - dq;
    let turn = (center - hip).perp(&across) / (mt * l * l);
    assert!((change - Vector3::new(0.0, 0.0, turn)).norm() < 1e-12 * turn.abs(), "{change} vs q3 by {turn}");
    assert!((turn.abs() - 2.0 / (mt * l)).abs() < 1e-12);
    let moment = center.perp(&across);
    let gained = robot.angular_momentum(&q, &(dq + change)) - robot.angular_momentum(&q, &dq);
    assert!((gained - moment).abs() < 1e-10 * moment.abs(), "{gained} vs {moment}");
}

#[test]
fn small_pushes_are_survived_huge_ones_are_not_and_the_limit_is_bracketed() {
    let robot = ThreeLink::default();
    let gait = biped_tests::walking_gait();
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let fixed = three_link_fixed_point(&robot, &gait);
    let config = PushConfig::for_mass(robot.total_mass());
    let phases = [0.0, 0.25];
    let setup = push_setup(&robot, &controller, &fixed, &phases, &config).expect("setup");
    assert_eq!(setup.states[0], fixed.post_impact);
    let jacobian = |q: &Vector3<f64>| hip_jacobian(&robot, q);
    let tiny = push_trial(&robot, &controller, &fixed, &setup.states[1], &jacobian, &Vector2::new(0.1, 0.0), &config);
    assert!(tiny.survived(), "{tiny:?}");
    let huge = push_trial(&robot, &controller, &fixed, &setup.states[1], &jacobian, &Vector2::new(1e3, 0.0), &config);
    assert!(!huge.survived(), "{huge:?}");
    let limits = push_limits(&robot, &controller, &fixed, &setup, &jacobian, &config, &(0..2 * phases.len()).collect::<Vec<_>>());
    assert_eq!(limits.len(), 4);
    for limit in &limits {
        match &limit.failed {
            Some((bad, verdict)) => {
                assert!(!verdict.survived());
                // Bracketed to the resolution, except where no impulse at all is survived.
                assert!(*bad - limit.survived <= config.resolution || limit.survived == 0.0, "{limit:?}");
                if limit.survived > 0.0 {
                    let at = push_trial(
                        &robot,
                        &controller,
                        &fixed,
                        &setup.states[(limit.phase * 4.0) as usize],
                        &jacobian,
                        &(Vector2::new(limit.direction, 0.0) * limit.survived),
                        &config,
                    );
                    assert!(at.survived(), "{limit:?}: {at:?}");
                }
            }
            None => assert_eq!(limit.survived, config.max_impulse),
        }
    }
    // Right after impact the hip is behind the foot: a backward push cannot be held.
    assert!(matches!(limits[1].failed, Some((_, PushVerdict::FootLost(FootLoss::LiftOff { .. })))), "{:?}", limits[1]);
    assert!(limits[0].survived > 1.0, "{:?}", limits[0]);
}

#[test]
fn mean_first_passage_reaches_the_step_limit_on_smooth_ground_falls_with_sigma_and_splits_exactly() {
    let robot = ThreeLink::default();
    let gait = biped_tests::walking_gait();
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let fixed = three_link_fixed_point(&robot, &gait);
    let simulation = BasinConfig::default().simulation;
    let (trials, limit) = (12, 60);
    let every: Vec<usize> = (0..trials).collect();
    let estimates: Vec<_> = [0.0, 0.01, 0.03]
        .iter()
        .map(|&sigma| {
            let walks = first_passages(&robot, &controller, &fixed, sigma, &every, 7, limit, &simulation).expect("walks");
            estimate_passage(&walks.iter().map(FirstPassage::walked).collect::<Vec<_>>(), limit)
        })
        .collect();
    assert_eq!(estimates[0].mean_steps, limit as f64);
    assert_eq!(estimates[0].failures, 0);
    assert!(estimates[0].memoryless.is_infinite() && estimates[0].memoryless_interval.0 > limit as f64);
    assert!(estimates[1].mean_steps > estimates[2].mean_steps && estimates[2].failures == trials, "{estimates:?}");
    assert!(estimates[1].mean_interval.0 <= estimates[1].mean_steps && estimates[1].mean_steps <= estimates[1].mean_interval.1);
    // Trials split in two runs give the unsplit run's walks, bit for bit.
    let all = first_passages(&robot, &controller, &fixed, 0.01, &every, 7, limit, &simulation).expect("walks");
    let mut parts = first_passages(&robot, &controller, &fixed, 0.01, &every[..5], 7, limit, &simulation).expect("walks");
    parts.extend(first_passages(&robot, &controller, &fixed, 0.01, &every[5..], 7, limit, &simulation).expect("walks"));
    assert_eq!(all, parts);
    // So do the trials of two interleaved shards, put back in order.
    let (even, odd): (Vec<usize>, Vec<usize>) = every.iter().partition(|&&k| k % 2 == 0);
    let mut shards = first_passages(&robot, &controller, &fixed, 0.01, &odd, 7, limit, &simulation).expect("walks");
    shards.extend(first_passages(&robot, &controller, &fixed, 0.01, &even, 7, limit, &simulation).expect("walks"));
    shards.sort_by_key(|w| w.trial);
    assert_eq!(all, shards);
    assert!(first_passages(&robot, &controller, &fixed, -0.01, &every[..1], 7, limit, &simulation).is_err());
}

#[test]
fn a_plant_equal_to_the_model_walks_and_settles_and_its_torques_alone_reproduce_the_closed_loop() {
    let robot = ThreeLink::default();
    let gait = biped_tests::walking_gait();
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let fixed = three_link_fixed_point(&robot, &gait);
    let simulation = BasinConfig::default().simulation;
    let nominal = robot.params().to_array().to_vec();
    // Gravity (last) stays; the rest vary by up to 40 %.
    let vary = [true, true, true, true, true, false];
    let plants: Vec<ThreeLink> = std::iter::once(nominal.clone())
        .chain((0..6).map(|k| draw_parameters(&nominal, &vary, 0.4, 11, k)))
        .map(|p| ThreeLink::from_parameter_values(p.try_into().expect("six")))
        .collect();
    let trials = plant_trials(&plants, &controller, &fixed, 20, 1e-3, &simulation);
    assert_eq!(trials[0].failure, None);
    assert!(trials[0].settled && trials[0].steps == 20);
    // Through its torques alone the controller walks its own model exactly as it does
    // closed loop.
    let config = SimConfig { max_steps: 5, ..simulation };
    let closed = simulate(&robot, &controller, &fixed.post_impact.0, &fixed.post_impact.1, &config);
    let torques = simulate(&robot, &TorquesOnly(&controller), &fixed.post_impact.0, &fixed.post_impact.1, &config);
    assert_eq!(torques.steps.len(), 5);
    assert!((closed.final_state - torques.final_state).norm() < 1e-7, "{} vs {}", closed.final_state, torques.final_state);
    // A plant drawn with no spread is the nominal robot, and walks as it does.
    assert_eq!(draw_parameters(&nominal, &vary, 0.0, 11, 3), nominal);
    assert!(trials[1..].iter().all(|t| t.steps <= 20));
}

#[test]
fn biped_robustness_push_mfpt_and_model_error_write_their_results_and_refuse_bad_input() {
    use crate::cli::{biped, json};
    let dir = std::env::temp_dir().join(format!("biped-robustness-{}", std::process::id()));
    let out = dir.to_str().expect("UTF-8");
    let gait = biped_tests::workspace_root().join("model/gaits/three_link_walking.json");
    let gait = gait.to_str().expect("UTF-8");
    let push = json(&["robustness", "push", "--gait", gait, "--phases", "4", "--steps", "10", "--out", out, "--json"]);
    assert_eq!(push["forward"].as_array().expect("forward").len(), 4);
    assert_eq!(push["backward"][0]["phase"], 0.0);
    let first = push["forward"][0]["survived"].as_f64().expect("an impulse");
    assert!(first > 0.0 && first < push["max_impulse"].as_f64().expect("max"), "{push}");
    assert_eq!(push["backward"][0]["failed"]["kind"], "lift_off", "{push}");
    let (width, height, _) = crate::walk::decode_png(&dir.join("push.png"));
    assert_eq!((width, height), (1100, 700));
    let mfpt =
        json(&["robustness", "mfpt", "--gait", gait, "--sigma", "0,0.04", "--trials", "6", "--max-steps", "40", "--out", out, "--json"]);
    let estimates = mfpt["estimates"].as_array().expect("estimates");
    assert_eq!(estimates[0]["mfpt"], 40.0);
    assert!(estimates[1]["mfpt"].as_f64().expect("mfpt") < 40.0, "{mfpt}");
    let file: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("mfpt.json")).expect("mfpt.json")).expect("JSON");
    assert_eq!(file["estimates"][1]["steps"].as_array().expect("steps").len(), 6);
    let error =
        json(&["robustness", "model-error", "--gait", gait, "--spread", "0", "--trials", "3", "--steps", "10", "--out", out, "--json"]);
    assert_eq!(error["success_rate"], 1.0, "{error}");
    assert_eq!(error["varied"], serde_json::json!(["m", "mh", "mt", "r", "l"]));
    for (args, expected) in [
        (vec!["push", "--gait", gait, "--at", "knee"], "--at"),
        (vec!["mfpt", "--gait", gait, "--torque-limit", "-1"], "--torque-limit"),
        (vec!["push", "--passive", "--slope", "0.05", "--model", "compass_gait", "--at", "torso"], "no mass on a body other than its legs"),
        (vec!["push", "--gait", gait, "--phases", "0"], "--phases"),
        (vec!["mfpt", "--gait", gait, "--sigma", "-0.01"], "--sigma"),
        (vec!["mfpt", "--gait", gait, "--sigma", "x"], "not a number"),
        (vec!["model-error", "--gait", gait, "--vary", "mass"], "mass"),
        (vec!["model-error", "--passive", "--slope", "0.05"], "HZD gait"),
    ] {
        let mut argv = vec!["robustness"];
        argv.extend(args);
        argv.extend(["--out", out]);
        let err = biped(&argv).expect_err("refused");
        assert!(err.contains(expected), "{argv:?}: {err}");
    }
    // A missing file is named once, with its reason once.
    let err = biped(&["robustness", "push", "--gait", "/nonexistent/gait.json"]).expect_err("no such file");
    assert!(err.starts_with("reading /nonexistent/gait.json: ") && err.matches("os error").count() == 1, "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The cells of the basin result file in `dir` (its header line left out).
fn cells_of(dir: &std::path::Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("basin.cells.jsonl")).expect("basin.cells.jsonl");
    text.lines().skip(1).map(|l| serde_json::from_str(l).expect("a JSON line")).collect()
}

#[test]
fn a_basin_split_in_shards_and_merged_or_interrupted_and_resumed_equals_the_whole_run_byte_for_byte() {
    use crate::cli::{biped, json};
    let root = std::env::temp_dir().join(format!("biped-shards-{}", std::process::id()));
    let dir = |name: &str| root.join(name).to_str().expect("UTF-8").to_owned();
    let run = [
        "robustness",
        "basin",
        "--model",
        "compass_gait",
        "--passive",
        "--slope",
        "0.0525",
        "--grid",
        "7x5",
        "--steps",
        "15",
        "--format",
        "png,svg",
    ];
    let with = |extra: &[&str]| -> Vec<String> { run.iter().chain(extra).map(|s| (*s).to_owned()).collect() };
    let call = |args: Vec<String>| json(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let whole = call(with(&["--out", &dir("whole"), "--json"]));
    let listed: Vec<&str> = whole["files"].as_array().expect("files").iter().filter_map(serde_json::Value::as_str).collect();
    assert_eq!(listed, ["basin.cells.jsonl", "basin.png", "basin.svg", "basin.csv", "basin.json"]);
    let (a, b, c) = (dir("a"), dir("b"), dir("c"));
    for (k, out) in [&a, &b, &c].into_iter().enumerate() {
        let shard = format!("{k}/3");
        let part = call(with(&["--shard", &shard, "--out", out, "--json"]));
        // Units 0..35 taken every third from k.
        assert_eq!(part["cells"], (k..35).step_by(3).count(), "{part}");
    }
    // Two shards are not the whole run.
    let missing = biped(&["robustness", "merge", &a, &b, "--out", &dir("merged")]).expect_err("a shard is missing");
    assert!(missing.contains("missing"), "{missing}");
    let twice = biped(&["robustness", "merge", &a, &a, &b, &c, "--out", &dir("merged")]).expect_err("a shard given twice");
    assert!(twice.contains("twice"), "{twice}");
    let into_a_shard = biped(&["robustness", "merge", &a, &b, &c, "--out", &a]).expect_err("would overwrite a shard");
    assert!(into_a_shard.contains("none of the shards"), "{into_a_shard}");
    let merged = json(&["robustness", "merge", &a, &b, &c, "--format", "png,svg", "--out", &dir("merged"), "--json"]);
    assert_eq!(merged["fraction"], whole["fraction"]);
    let read = |d: &str, f: &str| std::fs::read(root.join(d).join(f)).expect("a result file");
    for file in ["basin.cells.jsonl", "basin.json", "basin.csv", "basin.png", "basin.svg"] {
        assert!(read("whole", file) == read("merged", file), "{file} differs");
    }
    // An interruption: the file cut in the middle of a line, resumed.
    let cells = read("whole", "basin.cells.jsonl");
    let text = String::from_utf8(cells.clone()).expect("UTF-8");
    let cut = text.match_indices('\n').nth(12).expect("13 lines").0 + 20;
    std::fs::create_dir_all(root.join("resumed")).expect("a folder");
    std::fs::write(root.join("resumed").join("basin.cells.jsonl"), &cells[..cut]).expect("written");
    let resumed = call(with(&["--resume", "--out", &dir("resumed"), "--json"]));
    assert_eq!(resumed["resumed_cells"], 12, "{resumed}");
    assert!(read("resumed", "basin.cells.jsonl") == cells, "the resumed file differs from the whole run's");
    // A result file of another run is not resumed.
    let resumed_dir = dir("resumed");
    let other: Vec<&str> =
        run.iter().map(|a| if *a == "15" { "16" } else { a }).chain(["--resume", "--out", resumed_dir.as_str()]).collect();
    let refused = biped(&other).expect_err("another run");
    assert!(refused.contains("another run"), "{refused}");
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn pushes_rough_ground_walks_and_plants_split_in_shards_or_resumed_equal_the_whole_run_byte_for_byte() {
    use crate::cli::{biped, json};
    let root = std::env::temp_dir().join(format!("biped-unit-shards-{}", std::process::id()));
    let gait = biped_tests::workspace_root().join("model/gaits/three_link_walking.json");
    let gait = gait.to_str().expect("UTF-8");
    let runs: [(&str, Vec<&str>, &str, &[&str]); 3] = [
        ("push", vec!["--phases", "3", "--steps", "8", "--format", "png,svg"], "push.units.jsonl", &["push.json", "push.png", "push.svg"]),
        (
            "mfpt",
            vec!["--sigma", "0.01,0.03", "--trials", "4", "--max-steps", "30", "--format", "png,svg"],
            "mfpt.units.jsonl",
            &["mfpt.json", "mfpt.png", "mfpt.svg"],
        ),
        ("model-error", vec!["--spread", "0.1", "--trials", "5", "--steps", "8"], "model_error.units.jsonl", &["model_error.json"]),
    ];
    for (analysis, extra, units, outputs) in runs {
        let dir = |name: &str| root.join(analysis).join(name).to_str().expect("UTF-8").to_owned();
        let run = |more: &[&str]| {
            let mut argv = vec!["robustness", analysis, "--gait", gait];
            argv.extend(&extra);
            argv.extend(more);
            json(&argv)
        };
        run(&["--out", &dir("whole"), "--json"]);
        for k in 0..2 {
            let shard = format!("{k}/2");
            let part = run(&["--shard", &shard, "--out", &dir(&format!("shard{k}")), "--json"]);
            assert!(part["units"].as_u64().expect("units") >= 1, "{part}");
        }
        let missing = biped(&["robustness", "merge", &dir("shard0"), "--out", &dir("merged")]).expect_err("a shard is missing");
        assert!(missing.contains("missing"), "{analysis}: {missing}");
        json(&["robustness", "merge", &dir("shard0"), &dir("shard1"), "--format", "png,svg", "--out", &dir("merged"), "--json"]);
        let read = |d: &str, f: &str| std::fs::read(root.join(analysis).join(d).join(f)).expect("a result file");
        for file in std::iter::once(&units).chain(outputs) {
            assert!(read("whole", file) == read("merged", file), "{analysis}: {file} differs");
        }
        // Interrupted in the middle of its second unit's line, then resumed.
        let whole = read("whole", units);
        let cut = whole.iter().enumerate().filter(|(_, b)| **b == b'\n').nth(1).expect("two lines").0 + 5;
        std::fs::create_dir_all(root.join(analysis).join("resumed")).expect("a folder");
        std::fs::write(root.join(analysis).join("resumed").join(units), &whole[..cut]).expect("written");
        let resumed = run(&["--resume", "--out", &dir("resumed"), "--json"]);
        assert_eq!(resumed["resumed_units"], 1, "{analysis}: {resumed}");
        for file in std::iter::once(&units).chain(outputs) {
            assert!(read("whole", file) == read("resumed", file), "{analysis}: resumed {file} differs");
        }
    }
    // A folder of one analysis is not merged as another's, nor shards of two runs.
    let mixed = biped(&[
        "robustness",
        "merge",
        root.join("push/shard0").to_str().expect("UTF-8"),
        root.join("mfpt/shard1").to_str().expect("UTF-8"),
        "--out",
        root.join("mixed").to_str().expect("UTF-8"),
    ])
    .expect_err("two analyses");
    assert!(mixed.contains("another run"), "{mixed}");
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn the_linearized_step_predicts_a_walk_over_a_small_step_and_its_norm_sums_the_response() {
    let robot = ThreeLink::default();
    let gait = biped_tests::walking_gait();
    let controller = HzdController::new(&robot, &gait, Gains::from_epsilon(0.1));
    let fixed = three_link_fixed_point(&robot, &gait);
    let simulation = SimConfig::walking();
    let step = linearize_step(&robot, &controller, &fixed, &simulation).expect("linearized");
    let norm = sensitivity_norm(&step);
    assert!(norm.spectral_radius < 1.0 && norm.norm.is_finite() && norm.norm > 0.0, "{norm:?}");
    assert!((norm.norm.powi(2) - norm.step_time.powi(2) - norm.step_length.powi(2)).abs() < 1e-12 * norm.norm.powi(2));
    // The post-impact map is conjugate to the pre-impact one that `analyze` differentiates: the
    // same dominant eigenvalue (both exact).
    let (q_minus, dq_minus) = fixed.pre_impact;
    let config = biped_runtime::hzd::poincare::PoincareConfig::default();
    let poincare =
        biped_runtime::hzd::poincare::full_order_poincare(&robot, &controller, &q_minus, &dq_minus, &config).expect("fixed point");
    let radius = poincare.eigenvalues.iter().map(|(re, im)| re.hypot(*im)).fold(0.0, f64::max);
    assert!((radius - norm.spectral_radius).abs() < 1e-9, "{radius} vs {}", norm.spectral_radius);
    // A real walk over a 0.1 mm step down at step 0, then flat: the step times and lengths
    // deviate from the gait's by y_k e to first order.
    let e = -1e-4;
    let ground = biped_runtime::StepHeights::new(vec![e]).expect("heights");
    let walk =
        simulate_on(&robot, &controller, &fixed.post_impact.0, &fixed.post_impact.1, &SimConfig { max_steps: 6, ..simulation }, &ground);
    let nominal = simulate(&robot, &controller, &fixed.post_impact.0, &fixed.post_impact.1, &SimConfig { max_steps: 6, ..simulation });
    let mut state = step.b.clone();
    for k in 0..6 {
        let predicted = if k == 0 {
            step.d.clone() * e
        } else {
            let y = &step.c * &state * e;
            state = &step.a * state;
            y
        };
        let (s, n) = (&walk.steps[k], &nominal.steps[k]);
        let actual = [(s.t_impact - s.t_start) - (n.t_impact - n.t_start), s.step_length - n.step_length];
        for r in 0..2 {
            // The rest is second order: it grows with e (at 0.5 mm, step 1's length is off by
            // 6 %, at 0.1 mm by 1.2 %); the absolute term covers indicators that have died out.
            let scale = predicted[r].abs().max(1e-7);
            assert!((actual[r] - predicted[r]).abs() < 0.02 * scale + 2e-8, "step {k} indicator {r}: {} vs {}", actual[r], predicted[r]);
        }
    }
}

#[test]
fn biped_robustness_sensitivity_compares_gains_and_refuses_bad_input() {
    use crate::cli::{biped, json};
    let dir = std::env::temp_dir().join(format!("biped-sensitivity-{}", std::process::id()));
    let out = dir.to_str().expect("UTF-8");
    let gait = biped_tests::workspace_root().join("model/gaits/three_link_walking.json");
    let gait = gait.to_str().expect("UTF-8");
    let summary = json(&[
        "robustness",
        "sensitivity",
        "--gait",
        gait,
        "--compare-eps",
        "0.05,0.2",
        "--sigma",
        "0",
        "--trials",
        "2",
        "--max-steps",
        "5",
        "--out",
        out,
        "--json",
    ]);
    let rows = summary["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 2);
    for row in rows {
        assert!(row["gsn"].as_f64().expect("a norm") > 0.0 && row["stable"] == true, "{row}");
        assert_eq!(row["mfpt"], 5.0);
        assert_eq!(row["a"].as_array().expect("A").len(), 6);
    }
    assert_eq!(rows[1]["kd"], 10.0);
    let err = biped(&["robustness", "sensitivity", "--gait", gait, "--compare-eps", "0,0.1", "--out", out]).expect_err("refused");
    assert!(err.contains("--compare-eps"), "{err}");
    let err = biped(&[
        "robustness",
        "sensitivity",
        "--passive",
        "--model",
        "compass_gait",
        "--slope",
        "0.05",
        "--compare-eps",
        "0.1",
        "--out",
        out,
    ])
    .expect_err("refused");
    assert!(err.contains("passive"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
