//! The `biped` command line, run in-process.

fn biped(args: &[&str]) -> Result<String, String> {
    let mut out = Vec::new();
    let mut argv = vec!["biped"];
    argv.extend_from_slice(args);
    biped_cli::run(argv, &mut out).map_err(|e| format!("{e:#}"))?;
    Ok(String::from_utf8(out).expect("output is UTF-8"))
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = biped(args).unwrap_or_else(|e| panic!("biped {args:?} failed: {e}"));
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"))
}

fn numbers(v: &serde_json::Value) -> Vec<f64> {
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
    let cases: [(&[&str], &str); 5] = [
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
