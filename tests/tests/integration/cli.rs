//! The `biped` command line, run in-process.

pub(crate) fn biped(args: &[&str]) -> Result<String, String> {
    let mut out = Vec::new();
    let mut argv = vec!["biped"];
    argv.extend_from_slice(args);
    biped_cli::run(argv, &mut out).map_err(|e| biped_cli::error_message(&e))?;
    Ok(String::from_utf8(out).expect("output is UTF-8"))
}

pub(crate) fn json(args: &[&str]) -> serde_json::Value {
    let out = biped(args).unwrap_or_else(|e| panic!("biped {args:?} failed: {e}"));
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"))
}

pub(crate) fn numbers(v: &serde_json::Value) -> Vec<f64> {
    match v {
        serde_json::Value::Array(items) => items.iter().flat_map(numbers).collect(),
        serde_json::Value::Number(n) => vec![n.as_f64().expect("f64")],
        other => panic!("not a number: {other}"),
    }
}

const KEYS: [&str; 11] = ["D", "C", "Cdq", "G", "B", "kinetic_energy", "potential_energy", "swing_foot", "swing_foot_jacobian", "De", "E2"];

#[test]
fn eval_prints_every_documented_key_with_matrices_as_rows() {
    let v = json(&["eval", "--model", "three_link", "--q=-0.35,0.7,3.5", "--dq", "1,-0.5,0.2", "--json"]);
    for key in KEYS {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["D"].as_array().map(Vec::len), Some(3));
    assert_eq!(v["B"][0].as_array().map(Vec::len), Some(2), "B is 3 x 2, as rows");
    assert_eq!(v["De"].as_array().map(Vec::len), Some(5));
    assert_eq!(v["E2"].as_array().map(Vec::len), Some(2));
    assert_eq!(v["E2"][0].as_array().map(Vec::len), Some(5));
}

#[test]
fn eval_accepts_negative_values_with_and_without_equals() {
    let a = json(&["eval", "--q=-0.35,0.7,3.5", "--dq=-1,0.5,0.2", "--json"]);
    let b = json(&["eval", "--q", "-0.35,0.7,3.5", "--dq", "-1,0.5,0.2", "--json"]);
    assert_eq!(a, b);
    assert_eq!(numbers(&a["q"]), vec![-0.35, 0.7, 3.5]);
}

#[test]
fn eval_of_a_model_file_by_path_agrees_with_its_generated_code() {
    for file in biped_model::MODEL_FILES {
        let path = biped_tests::workspace_root().join(file.path);
        let path = path.to_str().expect("UTF-8 path");
        let n = biped_codegen::RobotSpec::parse(file.source, file.path).expect("valid").coordinates.len();
        let q: Vec<String> = (0..n).map(|i| format!("{}", 0.3 - 0.17 * i as f64)).collect();
        let dq: Vec<String> = (0..n).map(|i| format!("{}", 0.9 - 0.4 * i as f64)).collect();
        let (q, dq) = (format!("--q={}", q.join(",")), format!("--dq={}", dq.join(",")));
        let generated = json(&["eval", "--model", file.name, &q, &dq, "--param", "g=9.7", "--json"]);
        let symbolic = json(&["eval", "--model", path, &q, &dq, "--param", "g=9.7", "--json"]);
        for key in KEYS {
            let (a, b) = (numbers(&generated[key]), numbers(&symbolic[key]));
            assert_eq!(a.len(), b.len(), "{}: {key} shape", file.name);
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{}: {key}: generated {x} vs symbolic {y}", file.name);
            }
        }
    }
}

#[test]
fn eval_reports_bad_input_as_errors() {
    let cases: [(&[&str], &str); 7] = [
        (&["eval", "--q", "1,2,3", "--param", "m=-5"], "masses must be positive"),
        (&["eval", "--q", "1,2,3", "--param", "g=nan"], "is not a finite number"),
        (&["eval", "--q", "1,2"], "--q needs 3 values (q1, q2, q3), got 2"),
        (&["eval", "--model", "no_such_robot", "--q", "1"], "neither a built-in model"),
        (&["eval", "--q", "1,2,3", "--param", "mass=3"], "has no parameter `mass`"),
        (&["eval", "--q", "1,x,3"], "`x` is not a number"),
        (&["eval", "--q", "1,NaN,3"], "non-finite"),
    ];
    for (args, message) in cases {
        let error = biped(args).expect_err("bad input must fail");
        assert!(error.contains(message), "{args:?}: expected `{message}` in `{error}`");
    }
}

#[test]
fn eval_applies_the_impact_map_as_if_the_swing_foot_were_down() {
    let v = json(&["eval", "--q=-0.35,0.7,3.5", "--dq=-1.2,1.5,0.2", "--json"]);
    let impact = &v["impact"];
    for key in ["q_plus", "dq_plus", "F2"] {
        assert!(impact.get(key).is_some(), "impact lacks {key}");
    }
    // q+ = R q- with the errata's R.
    assert_eq!(numbers(&impact["q_plus"]), vec![-0.35 + 0.7, -0.7, 3.5 - 0.7]);
    assert_eq!(numbers(&impact["F2"]).len(), 2);
}

#[test]
fn simulate_reports_steps_outcome_and_energies() {
    let v = json(&["simulate", "--model", "compass_gait", "--q=0.3,-0.6", "--dq=-1.5,1", "--passive", "--steps", "2", "--json"]);
    assert_eq!(v["outcome"]["kind"], "step_limit");
    let steps = v["steps"].as_array().expect("steps");
    assert_eq!(steps.len(), 2);
    for key in ["t_impact", "x_minus", "x_plus", "F2", "step_length"] {
        assert!(steps[0].get(key).is_some(), "a step lacks {key}");
    }
    assert_eq!(numbers(&steps[0]["x_minus"]).len(), 4);
    let (start, end) = (v["energy_start"].as_f64().expect("f64"), v["energy_end"].as_f64().expect("f64"));
    assert!(end < start, "impacts dissipate energy: {start} -> {end}");
}

#[test]
fn simulate_without_impacts_conserves_energy_and_writes_the_trajectory() {
    let dir = std::env::temp_dir().join(format!("biped-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let csv = dir.join("trajectory.csv");
    let csv_arg = csv.to_str().expect("UTF-8");
    let v = json(&[
        "simulate",
        "--q",
        "-0.3,0.6,3.3",
        "--dq",
        "1,0.5,-0.2",
        "--passive",
        "--no-impacts",
        "--duration",
        "1",
        "--rtol",
        "1e-12",
        "--csv",
        csv_arg,
        "--json",
    ]);
    assert_eq!(v["outcome"]["kind"], "time_limit");
    let (start, end) = (v["energy_start"].as_f64().expect("f64"), v["energy_end"].as_f64().expect("f64"));
    assert!((end - start).abs() < 1e-9 * start.abs(), "{start} -> {end}");
    let text = std::fs::read_to_string(&csv).expect("CSV written");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,q1,q2,q3,dq1,dq2,dq3,u1,u2,F_t,F_n,step"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().expect("number")).collect()).collect();
    assert_eq!(rows.len(), 1001, "one row per millisecond from 0 to 1 s");
    assert!(rows.iter().all(|r| r.len() == 12));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn simulate_of_a_model_file_by_path_matches_the_built_in_robot() {
    let path = biped_tests::workspace_root().join("model/robots/compass_gait.toml");
    let args = |model: &str| json(&["simulate", "--model", model, "--q=0.3,-0.6", "--dq=-1.5,1", "--passive", "--steps", "1", "--json"]);
    let (generated, symbolic) = (args("compass_gait"), args(path.to_str().expect("UTF-8")));
    let (a, b) = (generated["steps"][0]["t_impact"].as_f64().expect("f64"), symbolic["steps"][0]["t_impact"].as_f64().expect("f64"));
    assert!((a - b).abs() < 1e-9, "impact at {a} (generated) vs {b} (symbolic)");
}

#[test]
fn simulate_refuses_bad_arguments() {
    let cases: [(&[&str], &str); 3] = [
        (&["simulate", "--q", "0.1,0.2,3"], "--passive"),
        (&["simulate", "--q", "0.1,0.2,3", "--passive", "--duration", "-1"], "--duration"),
        (&["simulate", "--q", "0.1,0.2", "--passive"], "--q needs 3 values"),
    ];
    for (args, message) in cases {
        let error = biped(args).expect_err("refused");
        assert!(error.contains(message), "{args:?}: `{error}`");
    }
}

/// Writes the test walking gait to a temporary gait file.
fn gait_file(name: &str) -> std::path::PathBuf {
    let gait = biped_tests::walking_gait();
    let dir = std::env::temp_dir().join(format!("biped-gait-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("gait.json");
    let json =
        serde_json::json!({ "model": "three_link", "alpha": gait.rows(), "theta_plus": gait.theta_plus, "theta_minus": gait.theta_minus });
    std::fs::write(&path, json.to_string()).expect("write gait");
    path
}

#[test]
fn analyze_reports_the_zero_dynamics_and_the_full_order_map() {
    let path = gait_file("analyze");
    let v = json(&["analyze", "--model", "three_link", "--gait", path.to_str().expect("UTF-8"), "--eps", "0.05", "--json"]);
    for key in [
        "delta_zero_sq",
        "zeta_star",
        "V_zero_minus",
        "exists",
        "stable",
        "step_length",
        "period",
        "speed",
        "cost",
        "fixed_point",
        "poincare_eigenvalues",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["exists"], true);
    assert_eq!(v["stable"], true);
    let delta = v["delta_zero_sq"].as_f64().expect("f64");
    let dominant = &v["poincare_eigenvalues"][0];
    assert!((dominant[0].as_f64().expect("f64") - delta).abs() < 1e-9, "dominant eigenvalue {dominant} vs delta^2 {delta}");
    assert_eq!(numbers(&v["fixed_point"]["q_minus"]).len(), 3);
    assert_eq!(v["jacobian"], "exact");
    // The cross-check: central differences give the same spectrum to their own error (1e-8 or so).
    let differences = json(&["analyze", "--gait", path.to_str().expect("UTF-8"), "--eps", "0.05", "--jacobian", "differences", "--json"]);
    assert_eq!(differences["jacobian"], "central_differences");
    for (a, b) in
        v["poincare_eigenvalues"].as_array().expect("a list").iter().zip(differences["poincare_eigenvalues"].as_array().expect("a list"))
    {
        let (a, b) = (numbers(a), numbers(b));
        assert!((a[0] - b[0]).abs() + (a[1] - b[1]).abs() < 1e-6, "{a:?} vs {b:?}");
    }
}

#[test]
fn simulate_walks_a_gait_and_converges_after_a_perturbation() {
    let path = gait_file("simulate");
    let v = json(&[
        "simulate",
        "--model",
        "three_link",
        "--gait",
        path.to_str().expect("UTF-8"),
        "--steps",
        "6",
        "--perturb",
        "dq1=+10%,q3=-0.02",
        "--json",
    ]);
    assert_eq!(v["outcome"]["kind"], "step_limit");
    let distances: Vec<f64> =
        v["steps"].as_array().expect("steps").iter().map(|s| s["distance_to_fixed_point"].as_f64().expect("distance")).collect();
    assert_eq!(distances.len(), 6);
    assert!(distances[5] < 0.1 * distances[0], "the perturbation dies out: {distances:?}");
}

#[test]
fn eval_prints_the_hzd_terms_for_a_gait() {
    let gait = biped_tests::walking_gait();
    let rows: Vec<String> = gait.rows().iter().map(|r| r.iter().map(f64::to_string).collect::<Vec<_>>().join(",")).collect();
    let alpha = rows.join(";");
    let (tp, tm) = (format!("--theta-plus={}", gait.theta_plus), format!("--theta-minus={}", gait.theta_minus));
    let v = json(&["eval", "--q=0.1,-0.5,2.9", "--dq=-1.2,0.5,0.3", "--alpha", &alpha, &tp, &tm, "--kp", "400", "--kd", "40", "--json"]);
    let hzd = &v["hzd"];
    for key in ["s", "h", "dh_dq", "Lfh", "LgLfh", "Lf2h", "u_star", "v", "u"] {
        assert!(hzd.get(key).is_some(), "hzd lacks {key}");
    }
    let (u, u_star, w) = (numbers(&hzd["u"]), numbers(&hzd["u_star"]), numbers(&hzd["v"]));
    for i in 0..2 {
        assert!((u[i] - u_star[i] - w[i]).abs() < 1e-9 * (1.0 + u[i].abs()), "u = u* + v");
    }
    let s = hzd["s"].as_f64().expect("s");
    assert!((s - (0.1 - gait.theta_plus) / (gait.theta_minus - gait.theta_plus)).abs() < 1e-15);
}

#[test]
fn the_shipped_example_gait_is_the_test_walking_gait() {
    let path = biped_tests::workspace_root().join("model/gaits/three_link_walking.json");
    let text = std::fs::read_to_string(&path).expect("the example gait ships with the repository");
    let v: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    let gait = biped_tests::walking_gait();
    assert_eq!(v["model"], "three_link");
    let rows: Vec<Vec<f64>> = v["alpha"].as_array().expect("rows").iter().map(numbers).collect();
    assert_eq!(rows, gait.rows());
    assert_eq!(v["theta_plus"].as_f64(), Some(gait.theta_plus));
    assert_eq!(v["theta_minus"].as_f64(), Some(gait.theta_minus));
}

#[test]
fn optimize_writes_a_gait_that_analyze_reads() {
    let dir = std::env::temp_dir().join(format!("biped-optimize-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("gait.json");
    let path = path.to_str().expect("UTF-8");
    let v = json(&["optimize", "--speed", "0.8", "--out", path, "--json"]);
    for key in
        ["alpha", "theta_plus", "theta_minus", "cost", "speed", "step_length", "period", "constraint_margins", "solver", "fixed_point"]
    {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let analyzed = json(&["analyze", "--gait", path, "--json"]);
    assert_eq!(analyzed["stable"], true);
    // The gait file reports the full-order map as `analyze` does, and it is stable.
    assert_eq!(v["poincare_eigenvalues"], analyzed["poincare_eigenvalues"]);
    assert_eq!(v["exponentially_stable"], true);
    assert!((analyzed["speed"].as_f64().expect("speed") - 0.8).abs() < 1e-6);
    assert!(
        (analyzed["cost"].as_f64().expect("cost") - v["cost"].as_f64().expect("cost")).abs() < 1e-3 * v["cost"].as_f64().expect("cost")
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn optimize_from_another_initial_gait_finds_the_same_optimum() {
    let dir = std::env::temp_dir().join(format!("biped-optimize-init-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (a, b) = (dir.join("a.json"), dir.join("b.json"));
    let init = biped_tests::workspace_root().join("model/gaits/three_link_walking.json");
    let from_paper = json(&["optimize", "--out", a.to_str().expect("UTF-8"), "--json"]);
    let from_file = json(&["optimize", "--init", init.to_str().expect("UTF-8"), "--out", b.to_str().expect("UTF-8"), "--json"]);
    let (j1, j2) = (from_paper["cost"].as_f64().expect("cost"), from_file["cost"].as_f64().expect("cost"));
    assert!((j1 - j2).abs() < 1e-6 * j1, "{j1} vs {j2}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn optimize_sweep_designs_each_speed_warm_and_agrees_with_a_single_design() {
    let dir = std::env::temp_dir().join(format!("biped-sweep-{}", std::process::id()));
    let out = dir.to_str().expect("UTF-8 path");
    let sweep = json(&["optimize", "--sweep", "0.7:0.9:0.1", "--out", out, "--json"]);
    let gaits = sweep["gaits"].as_array().expect("gaits");
    assert_eq!(gaits.len(), 3);
    let costs: Vec<f64> = gaits.iter().map(|g| g["cost"].as_f64().unwrap_or_else(|| panic!("no gait: {g}"))).collect();
    assert!(costs.windows(2).all(|w| w[1] > w[0]), "walking faster costs more: {costs:?}");
    for (g, speed) in gaits.iter().zip([0.7, 0.8, 0.9]) {
        assert!((g["speed"].as_f64().expect("speed") - speed).abs() < 1e-9, "{g}");
        assert!(dir.join(format!("gait_{speed:.3}.json")).is_file());
    }
    // The middle speed is solved from the paper's guess, as a single design is.
    let single = dir.join("single.json");
    let alone = json(&["optimize", "--speed", "0.8", "--out", single.to_str().expect("UTF-8"), "--json"]);
    assert!((alone["cost"].as_f64().expect("cost") - costs[1]).abs() < 1e-9 * costs[1]);
    let plot = std::fs::read(dir.join("cost_vs_speed.png")).expect("the plot");
    assert_eq!(&plot[1..4], b"PNG");
    assert!(biped(&["optimize", "--sweep", "0.9:0.7:0.1", "--out", out]).expect_err("reversed range").contains("START <= END"));
}

/// Writes a variant of the three-link model file and runs `biped analyze` on it.
fn analyze_variant(name: &str, edit: impl Fn(String) -> String) -> String {
    let text = edit(std::fs::read_to_string(biped_tests::workspace_root().join("model/robots/three_link.toml")).expect("model file"));
    let dir = std::env::temp_dir().join(format!("biped-variant-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).expect("write the variant");
    let gait = biped_tests::workspace_root().join("model/gaits/three_link_walking.json");
    biped(&["analyze", "--model", path.to_str().expect("UTF-8"), "--gait", gait.to_str().expect("UTF-8")]).expect_err("refused")
}

#[test]
fn models_that_cannot_walk_under_hzd_are_refused_with_the_reason() {
    // One motor for three coordinates: two unactuated degrees of freedom.
    let err = analyze_variant("one-motor", |t| {
        t.replace("[[actuators]]\nname = \"torso_swing\"\nangle = \"q3 - q2\"\n", "")
            .replace("outputs = [\"q2\", \"q3\"]", "outputs = [\"q3\"]")
    });
    assert!(err.contains("exactly one unactuated degree of freedom") && err.contains("has 2"), "{err}");
    // Two motors on the same joint do not act independently.
    let err = analyze_variant("same-joint", |t| t.replace("angle = \"q3 - q2\"", "angle = \"q3\""));
    assert!(err.contains("independent directions"), "{err}");
    // No swing foot.
    let err = analyze_variant("no-swing-foot", |t| t.replace("swing_foot = \"swing_leg.foot\"\n", ""));
    assert!(err.contains("swing_foot"), "{err}");
    // No [hzd] section.
    let err = analyze_variant("no-hzd", |t| t[..t.find("[hzd]").expect("an [hzd] section")].to_owned());
    assert!(err.contains("no [hzd] section"), "{err}");
}

#[test]
fn a_design_problem_file_with_a_mistake_is_refused_with_where_and_why() {
    let text = std::fs::read_to_string(biped_tests::workspace_root().join("model/problems/three_link.toml")).expect("problem file");
    let dir = std::env::temp_dir().join(format!("biped-problem-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let refused = |name: &str, edited: String| {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, edited).expect("write");
        let out = dir.join("gait.json");
        biped(&["optimize", "--problem", path.to_str().expect("UTF-8"), "--out", out.to_str().expect("UTF-8")]).expect_err("refused")
    };
    let err = refused("typo", text.replace("max_torque =", "max_torqe ="));
    assert!(err.contains("max_torqe"), "{err}");
    let err = refused("nonlinear", text.replace("\"q1 + q3 - pi\"", "\"sin(q1) + q3\""));
    assert!(err.contains("not linear"), "{err}");
    let err = refused("unknown-name", text.replace("\"q1 + q3 - pi\"", "\"q1 + q4\""));
    assert!(err.contains("q4") && err.contains("unknown-name.toml:"), "located in the problem file: {err}");
    let err = refused("wrong-model", text.replace("model = \"three_link\"", "model = \"rabbit\""));
    assert!(err.contains("not of `three_link`"), "{err}");
    let err = refused("short-guess", text.replace("[[0.436, 0.70, 0.785], [3.14, 3.40, 3.49]]", "[[0.436, 0.70, 0.785]]"));
    assert!(err.contains("2 rows"), "{err}");
    let err = refused("negative", text.replace("friction = 0.7", "friction = -0.7"));
    assert!(err.contains("friction must be positive"), "{err}");
    let err = refused("unstable", text.replace("speed = 0.8", "speed = 0.8\nmax_delta_zero_sq = 1.2"));
    assert!(err.contains("max_delta_zero_sq must be below 1"), "{err}");
}
