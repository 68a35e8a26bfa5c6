//! Gait design as a new user drives it, on the four-link knee walker a user wrote from the
//! README (`tests/data/`, as written): continuation where the problem's guess fails, gains
//! chosen for full-order stability, the limits a designer asks for, exit codes and messages.

use serde_json::Value;
use std::path::PathBuf;
use std::sync::OnceLock;

fn data(file: &str) -> String {
    biped_tests::workspace_root().join("tests/data").join(file).to_str().expect("UTF-8 path").to_owned()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("biped-design-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    dir
}

/// Runs `biped`: what it printed, and its exit code with the error message when it failed.
fn run(args: &[&str]) -> (String, Result<(), (i32, String)>) {
    let mut out = Vec::new();
    let mut argv = vec!["biped"];
    argv.extend_from_slice(args);
    let result = biped_cli::run(argv, &mut out).map_err(|e| (biped_cli::exit::code(&e), biped_cli::error_message(&e)));
    (String::from_utf8(out).expect("UTF-8"), result)
}

fn read_json(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("the file")).expect("JSON")
}

/// The knee walker walked at a speed from its problem file: the output folder and its summary.
fn knee_walk(speed: &str) -> (PathBuf, Value, String) {
    let dir = scratch(&format!("walk-{speed}"));
    let (model, problem) = (data("knee_walker.toml"), data("knee_problem.toml"));
    let out = dir.to_str().expect("UTF-8");
    let (text, result) = run(&["walk", "--model", &model, "--problem", &problem, "--speed", speed, "--out", out]);
    assert_eq!(result, Ok(()), "walk at {speed} m/s: {text}");
    let summary = read_json(&dir.join("summary.json"));
    (dir, summary, text)
}

/// The 1 m/s walk, shared by the tests that start from its gait.
fn fast_walk() -> &'static (PathBuf, Value, String) {
    static RUN: OnceLock<(PathBuf, Value, String)> = OnceLock::new();
    RUN.get_or_init(|| knee_walk("1.0"))
}

#[test]
fn the_knee_walker_walks_stable_at_three_speeds_with_continuation_where_the_guess_fails() {
    let slow = knee_walk("0.5");
    let nominal = knee_walk("0.75");
    for (speed, (_, summary, text)) in [(0.5, &slow), (0.75, &nominal), (1.0, fast_walk())] {
        assert_eq!(summary["stable"], true, "{speed} m/s: {}", summary["verdict"]);
        assert_eq!(summary["hzd_stable"], true);
        assert_eq!(summary["simulation"]["steps"], 20, "{speed} m/s walks every step");
        assert!((summary["speed"].as_f64().expect("a speed") - speed).abs() < 1e-6);
        // The gains the design chose are the ones walked, and the file records them.
        let gains = &summary["gait"]["gains"];
        assert_eq!(gains["kp"], summary["analysis"]["gains"]["kp"]);
        let radius = summary["spectral_radius"].as_f64().expect("a radius");
        assert!(radius <= 0.98, "{speed} m/s: the margin, radius {radius}");
        // Continuation is used where the guess alone fails (0.5 m/s), and said; 1.0 m/s
        // designs from the guess.
        let continued = summary["gait"].get("continuation").is_some();
        assert_eq!(continued, speed == 0.5, "{speed} m/s: {text}");
        assert_eq!(text.contains("continuation:"), continued);
        if continued {
            let path = summary["gait"]["continuation"].as_array().expect("the path");
            assert_eq!(path[0]["speed"], 0.75, "it starts from the problem's own speed");
            assert_eq!(path.last().expect("a last design")["speed"], speed);
        }
        // No torso, so no torso-lean row.
        assert!(!text.contains("torso lean"), "{text}");
    }
}

#[test]
fn a_design_that_converges_to_a_gait_that_falls_is_mended_by_continuation() {
    // At 1.3 m/s the design from the guess converges, but to a gait whose full-order map falls
    // (the stance foot lifts off); continuation from the problem's 0.75 m/s reaches a stable one.
    let dir = scratch("falls");
    let file = dir.join("gait.json");
    let (model, problem) = (data("knee_walker.toml"), data("knee_problem.toml"));
    let target = file.to_str().expect("UTF-8");
    let (text, result) = run(&["optimize", "--model", &model, "--problem", &problem, "--speed", "1.3", "--out", target]);
    assert_eq!(result, Ok(()), "{text}");
    let said = "continuation: the design from the start failed at the target (the designed gait could not be analyzed";
    assert!(text.contains(said) && text.contains("did not end in an impact"), "{text}");
    let gait = read_json(&file);
    assert_eq!(gait["stable"], true, "{}", gait["verdict"]);
    assert!((gait["speed"].as_f64().expect("a speed") - 1.3).abs() < 1e-6);
    let path = gait["continuation"].as_array().expect("the path");
    assert_eq!((&path[0]["speed"], &path.last().expect("a last design")["speed"]), (&Value::from(0.75), &Value::from(1.3)));
}

#[test]
fn a_gait_under_gains_that_make_it_unstable_exits_non_zero() {
    let (dir, summary, _) = fast_walk();
    let gait = dir.join("gait.json");
    let gait = gait.to_str().expect("UTF-8");
    let model = data("knee_walker.toml");
    // eps = 0.1 s leaves the 1 m/s gait unstable in full order, though its zero dynamics are stable.
    let (_, analysis) = run(&["analyze", "--model", &model, "--gait", gait, "--eps", "0.1", "--json"]);
    assert_eq!(analysis, Ok(()));
    let (text, _) = run(&["analyze", "--model", &model, "--gait", gait, "--eps", "0.1", "--json"]);
    let report: Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!((report["stable"].as_bool(), report["hzd_stable"].as_bool()), (Some(false), Some(true)));
    assert_eq!(report["stable"], report["exponentially_stable"]);
    assert!(report["spectral_radius"].as_f64().expect("a radius") > 1.0);
    // Without the flag the gait's own gains are used, and it is stable.
    let (text, _) = run(&["analyze", "--model", &model, "--gait", gait, "--json"]);
    let own: Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!(own["stable"], true);
    assert_eq!(own["gains"]["kp"], summary["gait"]["gains"]["kp"]);

    let out = scratch("unstable");
    let out = out.to_str().expect("UTF-8");
    let (_, refused) = run(&["walk", "--model", &model, "--gait", gait, "--eps", "0.1", "--out", out]);
    let (code, message) = refused.expect_err("an unstable gait is not walked");
    assert_eq!(code, biped_cli::exit::UNSTABLE, "{message}");
    assert!(message.contains("not stable") && message.contains("--allow-unstable"), "{message}");
    assert!(!std::path::Path::new(out).join("summary.json").exists(), "nothing drawn");
    // --allow-unstable walks it: it fails in a few steps, and says so with its own code.
    let (text, walked) = run(&["walk", "--model", &model, "--gait", gait, "--eps", "0.1", "--allow-unstable", "--out", out]);
    let (code, message) = walked.expect_err("the unstable walk fails");
    assert_eq!(code, biped_cli::exit::WALK_FAILED, "{message}");
    assert!(message.starts_with("the walk failed"), "{message}");
    assert!(text.contains("wrote"), "the files are drawn anyway");

    // optimize with gains that do not stabilize writes nothing and exits 3, unless allowed.
    let problem = data("knee_problem.toml");
    let file = std::path::Path::new(out).join("fixed.json");
    let args = ["optimize", "--model", &model, "--problem", &problem, "--speed", "1.0", "--init", gait, "--eps", "0.1"];
    let target = file.to_str().expect("UTF-8");
    let (_, refused) = run(&[&args[..], &["--out", target]].concat());
    assert_eq!(refused.expect_err("unstable").0, biped_cli::exit::UNSTABLE);
    assert!(!file.exists());
    let (_, allowed) = run(&[&args[..], &["--out", target, "--allow-unstable"]].concat());
    assert_eq!(allowed, Ok(()));
    let written = read_json(&file);
    assert_eq!((written["stable"].as_bool(), written["hzd_stable"].as_bool()), (Some(false), Some(true)));
}

/// The hip's height of the knee walker at `q` (its model file's kinematics, written out).
fn hip_height(q: &[f64]) -> f64 {
    let (l_shank, l_thigh) = (0.45, 0.45);
    l_shank * q[0].cos() + l_thigh * (q[0] + q[1]).cos()
}

#[test]
fn every_new_limit_holds_on_the_fine_grid_and_along_the_simulated_orbit() {
    let dir = scratch("limits");
    let (model, problem) = (data("knee_walker.toml"), data("knee_problem.toml"));
    let gait = dir.join("gait.json");
    let limits = ["--max-joint-speed", "15", "--max-impact-foot-speed", "1.5", "--period", "0.3:0.36", "--min-hip-height", "0.87"];
    let args = [&["optimize", "--model", &model, "--problem", &problem, "--out", gait.to_str().expect("UTF-8")][..], &limits[..]].concat();
    let (text, result) = run(&args);
    assert_eq!(result, Ok(()), "{text}");
    let file = read_json(&gait);
    let margins = &file["constraint_margins"];
    for family in [
        "speed of q4 <= max",
        "speed of q1 >= -max",
        "swing foot speed at impact <= max",
        "period <= upper",
        "period >= lower",
        "hip height >= min",
    ] {
        let margin = margins[family].as_f64().unwrap_or_else(|| panic!("no margin for {family}: {margins}"));
        assert!(margin >= -1e-7, "{family}: {margin}");
    }
    let period = file["period"].as_f64().expect("a period");
    assert!((0.3 - 1e-9..=0.36 + 1e-9).contains(&period), "{period}");
    // Checked independently, along the orbit walked from its fixed point (no push): joint
    // speeds and hip height from the trajectory, the foot's speed at impact from `eval`.
    let walk = dir.join("walk");
    let walk = walk.to_str().expect("UTF-8");
    let (text, result) =
        run(&["walk", "--model", &model, "--gait", gait.to_str().expect("UTF-8"), "--perturb", "dq1=+0%", "--steps", "2", "--out", walk]);
    assert_eq!(result, Ok(()), "{text}");
    let csv = std::fs::read_to_string(std::path::Path::new(walk).join("trajectory.csv")).expect("the trajectory");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    let (q, dq): (Vec<usize>, Vec<usize>) =
        ((1..=4).map(|i| column(&format!("q{i}"))).collect(), (1..=4).map(|i| column(&format!("dq{i}"))).collect());
    let (mut fastest, mut lowest) = (0.0_f64, f64::INFINITY);
    for line in lines {
        let row: Vec<f64> = line.split(',').map(|v| v.parse().expect("a number")).collect();
        fastest = dq.iter().map(|&i| row[i].abs()).fold(fastest, f64::max);
        lowest = lowest.min(hip_height(&q.iter().map(|&i| row[i]).collect::<Vec<_>>()));
    }
    assert!(fastest <= 15.0 * (1.0 + 1e-4), "fastest joint {fastest} rad/s");
    assert!(lowest >= 0.87 - 1e-5, "lowest hip {lowest} m");
    let fixed = &file["fixed_point"];
    let join = |v: &Value| v.as_array().expect("a list").iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",");
    let (q_minus, dq_minus) = (format!("--q={}", join(&fixed["q_minus"])), format!("--dq={}", join(&fixed["dq_minus"])));
    let (text, result) = run(&["eval", "--model", &model, &q_minus, &dq_minus, "--json"]);
    assert_eq!(result, Ok(()));
    let eval: Value = serde_json::from_str(&text).expect("JSON");
    let jacobian: Vec<Vec<f64>> = serde_json::from_value(eval["swing_foot_jacobian"].clone()).expect("rows");
    let velocity: Vec<f64> = serde_json::from_value(fixed["dq_minus"].clone()).expect("numbers");
    let foot: Vec<f64> = jacobian.iter().map(|row| row.iter().zip(&velocity).map(|(a, b)| a * b).sum()).collect();
    let speed = foot[0].hypot(foot[1]);
    assert!(speed <= 1.5 + 1e-6, "the foot lands at {speed} m/s");
}

#[test]
fn a_step_length_target_is_met_exactly() {
    let dir = scratch("step-target");
    let (model, problem) = (data("knee_walker.toml"), data("knee_problem.toml"));
    let gait = dir.join("gait.json");
    let (text, result) =
        run(&["optimize", "--model", &model, "--problem", &problem, "--step-length", "0.3", "--out", gait.to_str().expect("UTF-8")]);
    assert_eq!(result, Ok(()), "{text}");
    let file = read_json(&gait);
    assert!((file["step_length"].as_f64().expect("a length") - 0.3).abs() < 1e-8, "{}", file["step_length"]);
    assert!((file["period"].as_f64().expect("a period") - 0.4).abs() < 1e-8, "speed 0.75 m/s over 0.3 m");
}

/// The knee walker's model file with `from` replaced by `to`, written to a scratch file.
fn mutated(from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(data("knee_walker.toml")).expect("the model");
    assert!(text.contains(from), "{from}");
    static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = scratch(&format!("mutated-{k}")).join("knee_walker.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).expect("written");
    path.to_str().expect("UTF-8").to_owned()
}

#[test]
fn misspelt_names_get_a_suggestion_and_a_place() {
    let q = "--q=0.1,0.2,0.3,-0.4";
    let cases = [
        (mutated("parent = \"stance_shank.knee\"", "parent = \"stance_shnk.knee\""), "did you mean `stance_shank`?"),
        (mutated("parent = \"stance_shank.knee\"", "parent = \"stance_shank.kne\""), "did you mean `knee`?"),
        (mutated("swing_foot = \"swing_shank.foot\"", "swing_foot = \"swing_shank.fot\""), "did you mean `foot`?"),
        (mutated("at = [\"0\", \"-c_thigh\"]", "at = [\"0\", \"-c_thig\"]"), "did you mean `c_thigh`?"),
        (
            mutated("swap = [[\"stance_shank\", \"swing_shank\"]", "swap = [[\"stance_shank\", \"swing_shenk\"]"),
            "did you mean `swing_shank`?",
        ),
    ];
    for (model, hint) in &cases {
        let (_, result) = run(&["eval", "--model", model, q]);
        let (code, message) = result.expect_err("a misspelt model");
        assert_eq!(code, biped_cli::exit::ERROR);
        assert!(message.contains(hint), "{message}");
        // file:line:column: ...
        let place = message.split(": ").next().expect("a place");
        assert_eq!(place.split(':').count(), 3, "{message}");
    }
    let model = data("knee_walker.toml");
    let (_, result) = run(&["eval", "--model", &model, q, "--param", "m_thig=7"]);
    assert!(result.expect_err("no such parameter").1.contains("did you mean `m_thigh`?"));
    let (_, result) = run(&["eval", "--model", &model, q, "--dq", "1,2,3"]);
    let message = result.expect_err("three velocities").1;
    assert!(message.contains("--dq needs 4 values (dq1, dq2, dq3, dq4), got 3"), "{message}");
    let gait = fast_walk().0.join("gait.json");
    let (_, result) = run(&["simulate", "--model", &model, "--gait", gait.to_str().expect("UTF-8"), "--perturb", "q_1=+1%"]);
    assert!(result.expect_err("no such coordinate").1.contains("did you mean `q1`?"));
}

#[test]
fn problem_file_errors_carry_line_and_column() {
    let model = data("knee_walker.toml");
    let text = std::fs::read_to_string(data("knee_problem.toml")).expect("the problem");
    let dir = scratch("problems");
    let cases = [
        (text.replacen("clearance = { peak = 0.05, power = 2.0 }\n", "", 1), ":1:1: missing key `clearance`"),
        (text.replacen("intervals = 32", "intervals = 32\njoint_speed = { q5 = 10.0 }", 1), "not a coordinate"),
        (text.replacen("intervals = 32", "intervals = 32\nmax_joint_sped = 10.0", 1), "line 11, column 1"),
    ];
    for (k, (problem, expected)) in cases.iter().enumerate() {
        let path = dir.join(format!("p{k}.toml"));
        std::fs::write(&path, problem).expect("written");
        let out = dir.join("g.json");
        let (_, result) =
            run(&["optimize", "--model", &model, "--problem", path.to_str().expect("UTF-8"), "--out", out.to_str().expect("UTF-8")]);
        let message = result.expect_err("a bad problem").1;
        assert!(message.contains(expected), "{message}");
        assert!(message.contains(path.to_str().expect("UTF-8")), "names the file: {message}");
    }
    // The misspelt coordinate is located where it is written.
    let path = dir.join("p1.toml");
    let (_, result) = run(&["optimize", "--model", &model, "--problem", path.to_str().expect("UTF-8"), "--out", "unused.json"]);
    assert!(result.expect_err("bad").1.contains(":11:17: joint_speed: `q5`"));
}

#[test]
fn plot_takes_the_model_from_the_gait_file_and_asks_for_it_when_it_cannot() {
    let dir = scratch("plot");
    let gait = biped_tests::workspace_root().join("model/gaits/three_link_walking.json");
    let out = dir.join("three_link");
    let (text, result) = run(&["plot", "--gait", gait.to_str().expect("UTF-8"), "--steps", "2", "--out", out.to_str().expect("UTF-8")]);
    assert_eq!(result, Ok(()), "{text}");
    // A gait of a model file: the file's name is not a built-in robot, so --model is asked for.
    let knee = fast_walk().0.join("gait.json");
    let (_, result) = run(&["plot", "--gait", knee.to_str().expect("UTF-8"), "--out", out.to_str().expect("UTF-8")]);
    let message = result.expect_err("no model").1;
    assert!(message.contains("not a built-in robot") && message.contains("--model"), "{message}");
    // A knee walker trajectory read as the default three-link one: the error says to pass --model.
    let csv = fast_walk().0.join("trajectory.csv");
    let (_, result) = run(&["plot", "--csv", csv.to_str().expect("UTF-8"), "--out", out.to_str().expect("UTF-8")]);
    let message = result.expect_err("the wrong model").1;
    assert!(message.contains("pass --model"), "{message}");
}

#[test]
fn a_sweep_reports_full_order_stability_beside_delta_zero_squared() {
    let dir = scratch("sweep");
    let (text, result) = run(&["optimize", "--sweep", "0.7:0.9:0.1", "--out", dir.to_str().expect("UTF-8")]);
    assert_eq!(result, Ok(()), "{text}");
    assert!(text.contains("max |eig|") && text.contains("stable"), "{text}");
    let sweep = read_json(&dir.join("sweep.json"));
    for gait in sweep["gaits"].as_array().expect("gaits") {
        let radius = gait["spectral_radius"].as_f64().expect("a radius");
        assert_eq!(gait["stable"], radius < 1.0);
        assert_eq!(gait["hzd_stable"], true);
        assert!(radius >= gait["delta_zero_sq"].as_f64().expect("delta") - 1e-9, "delta_zero^2 is one of the eigenvalues");
    }
}
