//! The `biped` executable as a process: what a shell script sees (stdout, stderr, exit code).
//! The command's behaviour is tested in-process in `tests/`; this checks the shell around it,
//! and makes `cargo test` build the executable at `target/<profile>/biped`, where the Python
//! package's tests find it to compare with.

use std::process::{Command, Output};

fn biped(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_biped")).args(args).output().expect("the biped executable runs")
}

#[test]
fn eval_prints_one_json_object_and_exits_zero() {
    let out = biped(&["eval", "--q=-0.35,0.7,3.5", "--dq", "1,-0.5,0.2", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).expect("UTF-8");
    let report: serde_json::Value = serde_json::from_str(text.trim()).expect("one JSON object");
    let d = &report["D"];
    assert_eq!(d.as_array().map(Vec::len), Some(3), "{report}");
    assert_eq!(d[0][1], d[1][0], "D symmetric");
}

#[test]
fn bad_input_exits_one_with_the_reason_on_stderr_and_a_usage_error_exits_two() {
    let out = biped(&["eval", "--model", "no_such_robot", "--q=0.1,0.2,3.0"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no_such_robot") && !stderr.contains("panicked"), "{stderr}");
    assert!(out.stdout.is_empty(), "nothing on stdout for a failed command");
    let out = biped(&["eval", "--no-such-flag"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}
