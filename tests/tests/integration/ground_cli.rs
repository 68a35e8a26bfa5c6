//! The ground on the command line: `--slope`, `--terrain`, `biped passive`, slope sweeps.

use crate::cli::{biped, json, numbers};

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("biped-ground-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

fn decodes_as_png(path: &std::path::Path) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info().expect("a PNG header");
    let mut pixels = vec![0; reader.output_buffer_size().expect("size")];
    reader.next_frame(&mut pixels).expect("a PNG frame");
}

#[test]
fn passive_prints_the_gait_with_the_documented_keys_and_its_energy_balance() {
    let dir = scratch("passive");
    let out = dir.to_str().expect("UTF-8");
    let v = json(&["passive", "--model", "compass_gait", "--slope", "0.0525", "--out", out, "--json"]);
    for key in
        ["fixed_point", "period", "step_length", "speed", "energy_lost_per_step", "poincare_eigenvalues", "stable", "trivial_eigenvalue"]
    {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(numbers(&v["fixed_point"]["q"]).len(), 2);
    assert_eq!(v["poincare_eigenvalues"].as_array().map(Vec::len), Some(4));
    assert_eq!(v["stable"], true);
    let (lost, released) = (v["energy_lost_per_step"].as_f64().expect("f64"), v["mass_g_sin_slope_step_length"].as_f64().expect("f64"));
    assert!((lost - released).abs() < 1e-8 * released);
    // What it wrote is a guess that converges at once.
    let file = dir.join("passive.json");
    let again = json(&["passive", "--slope", "0.0525", "--guess", file.to_str().expect("UTF-8"), "--out", out, "--json"]);
    assert_eq!(again["newton_iterations"], 0);
    // The exact slope sensitivity against the gaits of neighbouring slopes.
    let h = 1e-4;
    let at =
        |slope: f64| json(&["passive", "--slope", &slope.to_string(), "--guess", file.to_str().expect("UTF-8"), "--out", out, "--json"]);
    let (up, down) = (at(0.0525 + h), at(0.0525 - h));
    for (key, exact) in [("speed", "speed"), ("step_length", "step_length"), ("period", "period")] {
        let difference = (up[key].as_f64().expect("f64") - down[key].as_f64().expect("f64")) / (2.0 * h);
        let exact = v["slope_sensitivity"][exact].as_f64().expect("the sensitivity");
        assert!((exact - difference).abs() < 1e-5 * difference.abs(), "{key}: exact {exact}, differences {difference}");
    }
}

#[test]
fn passive_refuses_level_ground_steep_slopes_and_malformed_guesses() {
    let out = scratch("refusals");
    let out = out.to_str().expect("UTF-8");
    let error = biped(&["passive", "--slope", "0", "--out", out]).expect_err("level ground");
    assert!(error.contains("downhill"), "{error}");
    let error = biped(&["passive", "--slope=-0.02", "--out", out]).expect_err("uphill");
    assert!(error.contains("downhill"), "{error}");
    let error = biped(&["passive", "--slope", "0.7", "--out", out]).expect_err("too steep");
    assert!(error.contains("steeper than"), "{error}");
    let error = biped(&["passive", "--slope", "0.05", "--guess", "1,2", "--out", out]).expect_err("short guess");
    assert!(error.contains("needs 4 finite numbers"), "{error}");
    let error = biped(&["passive", "--slope", "0.05", "--diagram", "10", "--out", out]).expect_err("diagram without sweep");
    assert!(error.contains("--sweep"), "{error}");
}

#[test]
fn passive_sweep_writes_the_branches_the_doubling_and_the_diagram() {
    let dir = scratch("sweep");
    let out = dir.to_str().expect("UTF-8");
    let v = json(&["passive", "--sweep", "0.074:0.080:0.002", "--diagram", "8", "--max-period", "2", "--out", out, "--json"]);
    let bifurcations = v["bifurcations"].as_array().expect("bifurcations");
    let doubling = bifurcations.iter().find(|b| b["kind"] == "period_doubling").expect("a period doubling");
    let slope = doubling["slope"].as_f64().expect("f64");
    assert!((0.074..0.080).contains(&slope), "{slope}");
    let periods: Vec<u64> = v["branches"].as_array().expect("branches").iter().filter_map(|b| b["period_steps"].as_u64()).collect();
    assert!(periods.contains(&1) && periods.contains(&2), "{periods:?}");
    assert_eq!(v["diagram"]["columns"].as_array().map(Vec::len), Some(8));
    for file in ["continuation.json", "bifurcation.json"] {
        let text = std::fs::read_to_string(dir.join(file)).expect("written");
        serde_json::from_str::<serde_json::Value>(&text).expect("JSON");
    }
    decodes_as_png(&dir.join("bifurcation.png"));
    decodes_as_png(&dir.join("period2_phase.png"));
}

#[test]
fn eval_on_a_slope_prints_gravity_as_the_gradient_of_its_potential() {
    let q = [0.21, -0.37];
    let at = |q0: f64, q1: f64, slope: &str| {
        json(&["eval", "--model", "compass_gait", &format!("--q={q0},{q1}"), &format!("--slope={slope}"), "--json"])
    };
    let level = json(&["eval", "--model", "compass_gait", &format!("--q={},{}", q[0], q[1]), "--json"]);
    assert_eq!(at(q[0], q[1], "0")["G"], level["G"]);
    let sloped = at(q[0], q[1], "0.1");
    let g = numbers(&sloped["G"]);
    assert!((g[0] - numbers(&level["G"])[0]).abs() > 1.0, "the slope changes G");
    let h = 1e-6;
    let v = |q0: f64, q1: f64| at(q0, q1, "0.1")["potential_energy"].as_f64().expect("f64");
    let dv = [(v(q[0] + h, q[1]) - v(q[0] - h, q[1])) / (2.0 * h), (v(q[0], q[1] + h) - v(q[0], q[1] - h)) / (2.0 * h)];
    for i in 0..2 {
        assert!((g[i] - dv[i]).abs() < 1e-6 * (1.0 + dv[i].abs()), "G[{i}] {} vs dV {}", g[i], dv[i]);
    }
}

#[test]
fn optimize_designs_a_gait_library_over_speed_and_slope() {
    let dir = scratch("library");
    let out = dir.to_str().expect("UTF-8");
    let v = json(&["optimize", "--sweep", "0.7:0.8:0.1", "--sweep-slope=-0.02:0.02:0.02", "--out", out, "--json"]);
    let cells = v["cells"].as_array().expect("cells");
    assert_eq!(cells.len(), 6);
    let cost = |speed: f64, slope: f64| {
        cells
            .iter()
            .find(|c| (c["speed"].as_f64() == Some(speed)) && (c["slope"].as_f64().expect("slope") - slope).abs() < 1e-12)
            .and_then(|c| c["cost"].as_f64())
            .unwrap_or_else(|| panic!("no gait at {speed} m/s, slope {slope}"))
    };
    // Uphill costs more, downhill less, at both speeds.
    for speed in [0.7, 0.8] {
        assert!(cost(speed, -0.02) > cost(speed, 0.0) && cost(speed, 0.0) > cost(speed, 0.02), "at {speed} m/s");
    }
    decodes_as_png(&dir.join("cost_map.png"));
    let file = cells[0]["file"].as_str().expect("a file name");
    let gait: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join(file)).expect("gait file")).expect("JSON");
    assert_eq!(gait["slope"], cells[0]["slope"]);
    // The gait file carries its slope: analyze uses it unless told otherwise.
    let path = dir.join(file);
    let analysis = json(&["analyze", "--gait", path.to_str().expect("UTF-8"), "--json"]);
    assert!(
        (analysis["cost"].as_f64().expect("cost") - gait["cost"].as_f64().expect("cost")).abs()
            < 1e-6 * gait["cost"].as_f64().expect("cost")
    );
}

#[test]
fn simulate_walks_a_terrain_and_refuses_a_malformed_one() {
    let dir = scratch("terrain");
    let gait = dir.join("gait.json");
    biped(&["optimize", "--out", gait.to_str().expect("UTF-8")]).expect("design");
    let gait = gait.to_str().expect("UTF-8");
    let v = json(&["simulate", "--gait", gait, "--steps", "3", "--terrain=-0.01,0.005", "--json"]);
    let heights: Vec<f64> = v["steps"].as_array().expect("steps").iter().map(|s| s["step_height"].as_f64().expect("f64")).collect();
    assert_eq!(heights, vec![-0.01, 0.005, 0.0]);
    for (bad, says) in [("random:sigma=-1", "sigma"), ("abc", "not a step height"), ("0.9", "up to"), ("random:seed=3", "needs sigma")] {
        let error = biped(&["simulate", "--gait", gait, &format!("--terrain={bad}")]).expect_err(bad);
        assert!(error.contains(says), "{bad}: {error}");
    }
    let rough = json(&["simulate", "--gait", gait, "--steps", "5", "--terrain=random:sigma=0.001,seed=7", "--json"]);
    let again = json(&["simulate", "--gait", gait, "--steps", "5", "--terrain=random:sigma=0.001,seed=7", "--json"]);
    assert_eq!(rough["steps"], again["steps"], "seeded terrain is reproducible");
}

#[test]
fn a_model_file_without_motors_or_hzd_walks_passively_like_the_built_in_one() {
    let dir = scratch("motorless");
    let text = biped_model::compass_gait::MODEL_FILE.source;
    // The compass gait with its hip motor and its [hzd] section removed.
    let (actuators, impact, hzd) = (text.find("[[actuators]]"), text.find("[impact]"), text.find("[hzd]"));
    let (Some(actuators), Some(impact), Some(hzd)) = (actuators, impact, hzd) else { panic!("the compass model's sections moved") };
    let motorless = format!("{}{}", &text[..actuators], &text[impact..hzd]);
    let path = dir.join("passive_compass.toml");
    std::fs::write(&path, motorless.replace("name = \"compass_gait\"", "name = \"passive_compass\"")).expect("write");
    let out = dir.to_str().expect("UTF-8");
    let file = json(&["passive", "--model", path.to_str().expect("UTF-8"), "--slope", "0.0525", "--out", out, "--json"]);
    let built_in = json(&["passive", "--model", "compass_gait", "--slope", "0.0525", "--out", out, "--json"]);
    for key in ["q", "dq"] {
        let (a, b) = (numbers(&file["fixed_point"][key]), numbers(&built_in["fixed_point"][key]));
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9), "{key}: {a:?} vs {b:?}");
    }
    assert_eq!(file["model"], "passive_compass");
}
