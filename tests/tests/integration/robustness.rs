//! The basin of attraction: starts classified by walking them, on cases with known answers.

use biped_model::compass_gait::CompassGait;
use biped_model::three_link::ThreeLink;
use biped_runtime::hzd::{DEFAULT_NODES, Gains, HzdController, analyze_zero_dynamics};
use biped_runtime::passive::{PassiveConfig, StartSearch, find_start, passive_gait};
use biped_runtime::robustness::{BasinConfig, BasinError, Class, FixedPoint, Verdict, basin_slice, classify};
use biped_runtime::{OnSlope, Outcome, Robot, SimConfig, ZeroTorque, impact_map, simulate};
use nalgebra::Vector3;

/// The three-link test gait's fixed point, post-impact and pre-impact.
fn three_link_fixed_point(robot: &ThreeLink, gait: &biped_runtime::hzd::Gait<2>) -> FixedPoint<3> {
    let zd = analyze_zero_dynamics(robot, gait, DEFAULT_NODES).expect("zero dynamics");
    let impact = impact_map(robot, &zd.q_minus, &zd.dq_minus, f64::INFINITY).expect("impact");
    FixedPoint { post_impact: (impact.q_plus, impact.dq_plus), pre_impact: (zd.q_minus, zd.dq_minus) }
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
fn the_passive_compass_gait_s_basin_holds_its_fixed_point_and_not_every_start() {
    let robot = CompassGait::default();
    let slope = 0.0525;
    let sloped = OnSlope::new(&robot, slope).expect("slope");
    let config = PassiveConfig::default();
    let guess = find_start(&robot, slope, &StartSearch::default(), &config).expect("a start");
    let gait = passive_gait(&sloped, &guess, 1, &config).expect("the passive gait");
    let (q, dq) = gait.fixed_point();
    let step = simulate(&sloped, &ZeroTorque, &q, &dq, &SimConfig { max_steps: 1, ..SimConfig::walking() });
    let record = step.steps.first().expect("one step");
    let fixed = FixedPoint { post_impact: (q, dq), pre_impact: (record.q_minus, record.dq_minus) };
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
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("basin.json")).expect("basin.json")).expect("JSON");
    let cells = file["cells"].as_array().expect("cells");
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
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("basin.json")).expect("basin.json")).expect("JSON");
    let middle = file["cells"].as_array().expect("cells").iter().find(|c| c["i"] == 1 && c["j"] == 1).cloned().expect("middle");
    assert_eq!(middle["class"], "converged", "{summary}");
    // Bad input, refused with the reason.
    for (args, expected) in [
        (vec!["--grid", "0x5", "--passive", "--slope", "0.05"], "--grid"),
        (vec!["--axes", "dq1,q9", "--passive", "--slope", "0.05"], "q9"),
        (vec!["--passive"], "--slope"),
        (vec![], "--gait"),
        (vec!["--range", "1:0,0:1", "--passive", "--slope", "0.05"], "--range"),
    ] {
        let mut argv = vec!["robustness", "basin", "--model", "compass_gait", "--out", out];
        argv.extend(args);
        let err = biped(&argv).expect_err("refused");
        assert!(err.contains(expected), "{argv:?}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
