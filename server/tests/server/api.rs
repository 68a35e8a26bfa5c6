//! The API's answers equal the library's: the same design, simulation and analysis, under the
//! keys of the command line's `--json`.

use crate::support::TestServer;
use biped::design::{GainChoice, Target, design_toward};
use biped::{GaitFile, Model, Problem};
use serde_json::{Value, json};
use std::ops::ControlFlow;

/// The library's design of `model`'s problem at `speed` on `slope`, with its degree `degree`.
pub(crate) fn library_design(model: &str, speed: f64, slope: f64, degree: Option<usize>) -> GaitFile {
    let model = Model::resolve(model).expect("the model");
    let mut problem = Problem::built_in(model.spec()).expect("its problem");
    if let Some(degree) = degree {
        problem.initial = problem.initial.with_degree(degree);
    }
    let parameters = model.parameters(&[]).expect("parameters");
    let choice = GainChoice::Search(problem.gains);
    design_toward(&model, &parameters, &problem, None, Target { speed, slope }, &choice, &mut |_, _| ControlFlow::Continue(()))
        .expect("the library designs it")
        .file
}

/// The answer without the keys the server adds.
fn without(mut value: Value, keys: &[&str]) -> Value {
    for key in keys {
        value.as_object_mut().expect("an object").remove(*key);
    }
    value
}

#[test]
fn models_lists_the_built_in_robots_with_their_design_settings() {
    let server = TestServer::with_workers(1);
    let answer = server.get("/api/models");
    assert_eq!(answer.status, 200, "{}", answer.body);
    let models = answer.json()["models"].as_array().expect("models").clone();
    let names: Vec<&str> = models.iter().filter_map(|m| m["name"].as_str()).collect();
    for built_in in ["three_link", "rabbit", "compass_gait"] {
        assert!(names.contains(&built_in), "{names:?}");
    }
    let three_link = models.iter().find(|m| m["name"] == "three_link").expect("three_link");
    let problem = Problem::for_built_in("three_link").expect("its problem");
    assert_eq!(three_link["problem"]["speed"], json!(problem.problem.speed));
    assert_eq!(three_link["problem"]["max_torque"], json!(problem.problem.max_torque));
    assert_eq!(three_link["problem"]["degree"], json!(problem.initial.columns[0].len() + 1));
    assert_eq!(three_link["coordinates"], json!(["q1", "q2", "q3"]));
    let rabbit = models.iter().find(|m| m["name"] == "rabbit").expect("rabbit");
    assert!(rabbit["problem"]["clearance"].as_f64().is_some_and(|c| c > 0.0), "RABBIT's problem has a clearance profile: {rabbit}");
    let source = server.get("/api/models/three_link");
    assert_eq!(source.status, 200);
    assert_eq!(source.body, biped_model::MODEL_FILES.iter().find(|m| m.name == "three_link").expect("built in").source);
}

#[test]
fn a_design_answers_the_library_s_gait_file() {
    let server = TestServer::with_workers(2);
    for (speed, slope, degree) in [(0.8, 0.0, None), (0.9, 0.02, Some(5))] {
        let mut request = json!({ "model": "three_link", "speed": speed, "slope": slope });
        if let Some(d) = degree {
            request["degree"] = json!(d);
        }
        let answer = server.post("/api/design", &request);
        assert_eq!(answer.status, 200, "{}", answer.body);
        let served = answer.json();
        assert!(served["seconds"].as_f64().is_some_and(|s| s > 0.0));
        let expected = serde_json::to_value(library_design("three_link", speed, slope, degree)).expect("JSON");
        assert_eq!(without(served, &["seconds"]), expected, "speed {speed}, slope {slope}, degree {degree:?}");
    }
}

#[test]
fn a_simulation_walks_the_gait_and_places_every_frame_on_its_stance_foot() {
    let server = TestServer::with_workers(1);
    let gait = serde_json::to_value(library_design("three_link", 0.8, 0.0, None)).expect("JSON");
    let step_length = gait["step_length"].as_f64().expect("a step length");
    let steps = 4;
    let answer = server.post("/api/simulate", &json!({ "model": "three_link", "gait": gait, "steps": steps, "sample_interval": 0.01 }));
    assert_eq!(answer.status, 200, "{}", answer.body);
    let sim = answer.json();
    assert_eq!(sim["outcome"]["kind"], "step_limit", "{}", sim["outcome"]);
    let records = sim["steps"].as_array().expect("steps");
    assert_eq!(records.len(), steps);
    for record in records {
        // The gait's own orbit: every step is the designed one.
        assert!((record["step_length"].as_f64().expect("length") - step_length).abs() < 1e-6, "{record}");
        assert!(record["F2"].as_array().is_some_and(|f| f.len() == 2));
    }
    let samples = &sim["samples"];
    let times = samples["t"].as_array().expect("t");
    let frames = sim["frames"].as_array().expect("frames");
    assert_eq!(frames.len(), times.len());
    assert!(times.len() > 50, "{} samples", times.len());
    assert_eq!(samples["q"].as_array().expect("q").len(), times.len());
    assert_eq!(samples["u"][0].as_array().expect("u").len(), 2);
    // Each frame stands on the foot the steps before it put down.
    for (frame, step) in frames.iter().zip(samples["step"].as_array().expect("step")) {
        let foot = frame["foot"][0].as_f64().expect("foot");
        let expected = step.as_f64().expect("index") * step_length;
        assert!((foot - expected).abs() < 1e-6, "foot at {foot}, expected {expected}");
        // The stance leg touches the ground at that foot.
        let stance = frame["limbs"].as_array().expect("limbs").iter().find(|l| l["role"] == "Stance").expect("a stance leg");
        let points = std::iter::once(&stance["joint"]).chain(stance["ends"].as_array().expect("ends"));
        let touches = points
            .into_iter()
            .any(|p| (p[0].as_f64().unwrap_or(f64::NAN) - foot).abs() < 1e-9 && p[1].as_f64().unwrap_or(f64::NAN).abs() < 1e-9);
        assert!(touches, "the stance leg {stance} does not touch the ground at {foot}");
    }
    // The phase runs from theta+ to theta- through every step of the gait's orbit.
    let (plus, minus) = (gait["theta_plus"].as_f64().expect("theta+"), gait["theta_minus"].as_f64().expect("theta-"));
    let theta: Vec<f64> = samples["theta"].as_array().expect("theta").iter().filter_map(Value::as_f64).collect();
    let index: Vec<u64> = samples["step"].as_array().expect("step").iter().filter_map(Value::as_u64).collect();
    assert_eq!(theta.len(), times.len());
    for k in 0..theta.len() {
        assert!(theta[k] >= plus.min(minus) - 1e-6 && theta[k] <= plus.max(minus) + 1e-6, "theta {} outside [{plus}, {minus}]", theta[k]);
        if k > 0 && index[k] == index[k - 1] {
            assert!((theta[k] - theta[k - 1]) * (minus - plus) > 0.0, "theta turns back within a step at sample {k}");
        }
    }
}

#[test]
fn an_analysis_answers_the_library_s_record() {
    let server = TestServer::with_workers(1);
    let file = library_design("three_link", 0.8, 0.0, None);
    let answer = server.post("/api/analyze", &json!({ "model": "three_link", "gait": file }));
    assert_eq!(answer.status, 200, "{}", answer.body);
    let model = Model::resolve("three_link").expect("model");
    let gains = file.gains.map(Into::into).unwrap_or_default();
    let poincare = biped_runtime::hzd::poincare::PoincareConfig::default();
    let record =
        biped::analysis::analyze(&model, &model.parameters(&[]).expect("parameters"), &file, gains, 0.0, &poincare).expect("analysis");
    assert_eq!(answer.json(), serde_json::to_value(&record).expect("JSON"));
}
