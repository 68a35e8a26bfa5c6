//! The exported MJCF against MuJoCo: its mass matrix (`mj_fullM`) and bias forces
//! (`qfrc_bias`) equal biped's `D` and `C dq + G` in the file's joint angles, and the passive
//! pinned flow agrees over 0.5 s.
//!
//! MuJoCo runs in Python (`tests/cross_check/mujoco_cross_check.py`): the interpreter is
//! `BIPED_MUJOCO_PYTHON` (`.ci/run` makes a virtual environment from
//! `tests/cross_check/requirements.txt`), else `python3`. Without the `mujoco` package the test says
//! it skipped, unless `BIPED_REQUIRE_MUJOCO` is set: then it fails.

use biped::Model;
use biped::export::mjcf;
use biped_codegen::symbolic::{Evaluator, Poly};
use biped_model::RobotVisitor;
use biped_runtime::hzd::VirtualConstraints;
use biped_runtime::simulate::{HipFloor, split};
use biped_runtime::{Outcome, SimConfig, ZeroTorque, simulate};
use biped_tests::{seeded, workspace_root};
use nalgebra::{DMatrix, DVector, SVector};
use rand::Rng;
use serde_json::{Value, json};
use std::io::Write;
use std::process::{Command, Stdio};

/// MuJoCo's RK4 at the file's 0.5 ms against biped's Dormand-Prince at rtol 1e-12, over 0.5 s:
/// RK4's error there is of order h^4 = 6e-14 times the flow's fourth derivatives (measured: at
/// most 8e-11 rad/s, RABBIT's; the README's "From a URDF").
const FLOW_TOLERANCE: f64 = 1e-9;

fn python() -> Option<String> {
    let python = std::env::var("BIPED_MUJOCO_PYTHON").unwrap_or_else(|_| "python3".to_owned());
    let found = Command::new(&python).args(["-c", "import mujoco; mujoco.MjModel"]).output().is_ok_and(|o| o.status.success());
    if found {
        return Some(python);
    }
    assert!(std::env::var_os("BIPED_REQUIRE_MUJOCO").is_none(), "BIPED_REQUIRE_MUJOCO is set but `{python}` cannot import mujoco");
    eprintln!("skipped: `{python}` cannot import mujoco (set BIPED_MUJOCO_PYTHON to an interpreter that can)");
    None
}

fn mujoco(python: &str, request: &Value) -> Value {
    let script = workspace_root().join("tests/cross_check/mujoco_cross_check.py");
    let mut child = Command::new(python)
        .arg(&script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python starts");
    child.stdin.take().expect("stdin").write_all(request.to_string().as_bytes()).expect("request written");
    let output = child.wait_with_output().expect("python ends");
    assert!(output.status.success(), "mujoco_cross_check.py failed:\n{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).expect("JSON from mujoco_cross_check.py")
}

fn matrix(value: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(value.clone()).expect("a matrix");
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn vector(value: &Value) -> DVector<f64> {
    DVector::from_vec(serde_json::from_value(value.clone()).expect("a vector"))
}

/// The pinned flow's end state with no torque and no impacts, from biped.
struct Flow {
    q: Vec<f64>,
    dq: Vec<f64>,
    duration: f64,
}

impl RobotVisitor for Flow {
    type Output = (Vec<f64>, Vec<f64>);

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        let mut config = SimConfig::flow_only(self.duration);
        config.integrator.rtol = 1e-12;
        config.integrator.atol = 1e-12;
        config.hip_floor = HipFloor::Height(f64::NEG_INFINITY);
        let sim = simulate(robot, &ZeroTorque, &SVector::from_column_slice(&self.q), &SVector::from_column_slice(&self.dq), &config);
        assert!(matches!(sim.outcome, Outcome::TimeLimit { .. }), "{}: {}", robot.name(), sim.outcome);
        let (q, dq) = split(&sim.final_state);
        (q.as_slice().to_vec(), dq.as_slice().to_vec())
    }
}

/// The largest difference relative to the largest entry (at least 1); panics above `tolerance`.
fn assert_relative(what: &str, mujoco: &DMatrix<f64>, biped: &DMatrix<f64>, tolerance: f64) -> f64 {
    let scale = biped.abs().max().max(1.0);
    let error = (mujoco - biped).abs().max();
    assert!(error <= tolerance * scale, "{what}: MuJoCo and biped differ by {error:e} (scale {scale})\n{mujoco}\n{biped}");
    error / scale
}

/// Compares one built-in robot; `start` is a posture of the flow's start (upright enough that
/// 0.5 s of falling stays a smooth motion).
fn cross_check(python: &str, name: &str, start: &[f64]) {
    let model = Model::resolve(name).expect("built in");
    let parameters = model.spec().default_parameters();
    let exported = mjcf(&model, &parameters).expect("exports");
    let dir = std::env::temp_dir().join(format!("biped-mujoco-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let path = dir.join(format!("{name}.xml"));
    std::fs::write(&path, &exported.text).expect("written");

    // theta = A q + a: MuJoCo's joint angles from the model's coordinates.
    let n = exported.joints.len();
    let a = DMatrix::from_fn(n, n, |i, j| exported.joints[i].coefficients[j]);
    let offset = DVector::from_iterator(n, exported.joints.iter().map(|j| j.offset));
    let t = a.clone().try_inverse().expect("the joints determine q");
    let mech = model.mechanics().expect("derives");
    let mut rng = seeded(&format!("mujoco {name}"));
    let states: Vec<(DVector<f64>, DVector<f64>)> = (0..20)
        .map(|_| (DVector::from_fn(n, |_, _| rng.random_range(-3.0..3.0)), DVector::from_fn(n, |_, _| rng.random_range(-4.0..4.0))))
        .collect();
    let flow_q = DVector::from_column_slice(start);
    let flow_dq = DVector::from_fn(n, |i, _| 0.3 * (i as f64 + 1.0) * if i % 2 == 0 { 1.0 } else { -1.0 });
    let request = json!({
        "model": path.display().to_string(),
        "states": states.iter().map(|(q, dq)| json!({ "qpos": (&a * q + &offset).as_slice(), "qvel": (&a * dq).as_slice() })).collect::<Vec<_>>(),
        "flow": { "qpos": (&a * &flow_q + &offset).as_slice(), "qvel": (&a * &flow_dq).as_slice(), "duration": 0.5 },
    });
    let answer = mujoco(python, &request);
    std::fs::remove_dir_all(&dir).ok();

    let mut worst: f64 = 0.0;
    for (k, (q, dq)) in states.iter().enumerate() {
        let point = mech.point(&parameters, q.as_slice(), dq.as_slice());
        let mut ev = Evaluator::new(&mech.pool, &point);
        let mut eval = |rows: &[Vec<Poly>]| DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| ev.eval(&rows[i][j]));
        let d = eval(&mech.mass_matrix);
        let column = |v: &[Poly]| v.iter().map(|p| vec![p.clone()]).collect::<Vec<_>>();
        let bias = eval(&column(&mech.coriolis_times_dq)) + eval(&column(&mech.gravity_vector));
        // In theta = A q + a: M = T^T D T and bias = T^T (C dq + G), T = A^-1.
        let mass = matrix(&answer["mass_matrices"][k]);
        worst = worst.max(assert_relative(&format!("{name} mass matrix at state {k}"), &mass, &(t.transpose() * &d * &t), 1e-10));
        let mujoco_bias = DMatrix::from_column_slice(n, 1, vector(&answer["bias_forces"][k]).as_slice());
        worst = worst.max(assert_relative(&format!("{name} bias forces at state {k}"), &mujoco_bias, &(t.transpose() * &bias), 1e-10));
    }
    eprintln!("{name}: MuJoCo's mass matrix and bias forces differ from biped's by {worst:.1e} of the largest entry at most");

    let flow = &answer["flow"];
    let duration = flow["time"].as_f64().expect("time");
    assert!((duration - 0.5).abs() < 1e-9, "MuJoCo ran to {duration} s");
    let (q, dq) =
        model.visit(&parameters, 0.0, Flow { q: flow_q.as_slice().to_vec(), dq: flow_dq.as_slice().to_vec(), duration }).expect("visits");
    let theta = &a * DVector::from_vec(q) + &offset;
    let dtheta = &a * DVector::from_vec(dq);
    let (error_q, error_dq) = ((vector(&flow["qpos"]) - theta).abs().max(), (vector(&flow["qvel"]) - dtheta).abs().max());
    eprintln!("{name}: after 0.5 s of passive flow MuJoCo and biped differ by {error_q:.1e} rad and {error_dq:.1e} rad/s");
    assert!(error_q < FLOW_TOLERANCE && error_dq < FLOW_TOLERANCE, "{name}: the flows differ by {error_q:e} rad, {error_dq:e} rad/s");
}

#[test]
fn mujoco_agrees_with_the_exported_models() {
    let Some(python) = python() else { return };
    cross_check(&python, "three_link", &[0.1, -0.2, std::f64::consts::PI - 0.1]);
    cross_check(&python, "compass_gait", &[0.1, -0.2]);
    let pi = std::f64::consts::PI;
    cross_check(&python, "rabbit", &[pi - 0.1, pi + 0.2, -0.1, -0.2, 0.05]);
}
