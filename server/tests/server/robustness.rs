//! Pushes, the streamed basin and warm-started designs over HTTP: the library's verdicts and
//! cells, the stream's order, and its end when the tab moves on or the time runs out.

use crate::api::library_design;
use crate::support::TestServer;
use biped::Model;
use biped::push_point::PushPoint;
use biped::robustness::{Push, SlicePart, SliceRequest, cell_record, push_verdict_record};
use biped::walker::Walker;
use biped_runtime::robustness::BasinConfig;
use serde_json::{Value, json};
use std::ops::ControlFlow;
use std::time::{Duration, Instant};

/// The lines of an NDJSON body.
fn ndjson(body: &str) -> Vec<Value> {
    body.lines().filter(|l| !l.is_empty()).map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}"))).collect()
}

#[test]
fn a_push_answers_the_library_s_verdict_and_walk() {
    let server = TestServer::with_workers(2);
    let file = library_design("three_link", 0.8, 0.0, None);
    let model = Model::resolve("three_link").expect("built in");
    let parameters = model.parameters(&[]).expect("parameters");
    let gains = file.gains.map(Into::into).expect("gains");
    let recovery = BasinConfig { steps: 50, ..BasinConfig::default() };
    let mut kinds = Vec::new();
    for (phase, impulse) in [(0.4, 2.0), (0.4, 60.0), (0.0, -3.0)] {
        let request = json!({ "model": "three_link", "gait": file, "phase": phase, "impulse": impulse, "sample_interval": 0.01 });
        let answer = server.post("/api/push", &request);
        assert_eq!(answer.status, 200, "{}", answer.body);
        let served = answer.json();
        let push = Push { phase, impulse, point: PushPoint::Hip };
        let walker = Walker::Hzd { gait: &file, gains };
        let expected = model.push_walk(&parameters, 0.0, walker, &push, &recovery, Some(0.01)).expect("the library's push");
        assert_eq!(served["verdict"], push_verdict_record(&expected.verdict), "{impulse} N s at {phase}");
        assert_eq!(served["push"]["t_push"], json!(expected.t_push));
        assert_eq!(served["push"]["at"], "hip");
        assert_eq!(served["steps"].as_array().map(Vec::len), Some(expected.trajectory.steps.len()));
        assert_eq!(served["outcome"]["kind"], expected.trajectory.outcome.kind());
        let times = served["samples"]["t"].as_array().expect("t");
        assert_eq!(times.len(), expected.trajectory.samples.t.len());
        assert_eq!(served["frames"].as_array().map(Vec::len), Some(times.len()), "a frame per sample");
        kinds.push(served["verdict"]["kind"].as_str().unwrap_or("").to_owned());
    }
    assert_eq!(kinds[0], "recovered");
    assert_ne!(kinds[1], "recovered");
    assert_eq!(kinds[2], "lift_off", "right after impact the hip is behind the foot");
    // Bad pushes name their field.
    for (field, value, says) in [
        ("phase", json!(1.0), "`phase` must be a number in [0, 1)"),
        ("impulse", json!(1e9), "`impulse` must be a number in"),
        ("at", json!("knee"), "`at`: a push acts at `hip`, `com` or `torso`"),
        ("steps", json!(0), "`steps` must be an integer in [1, 200]"),
    ] {
        let mut request = json!({ "model": "three_link", "gait": file, "phase": 0.3, "impulse": 1.0 });
        request[field] = value;
        let message = server.post("/api/push", &request).error(400);
        assert!(message.contains(says), "{field}: {message}");
    }
}

#[test]
fn a_basin_streams_its_cells_row_by_row_and_equals_the_library_s_slice() {
    let server = TestServer::with_workers(2);
    let file = library_design("three_link", 0.8, 0.0, None);
    let answer = server.post("/api/basin", &json!({ "model": "three_link", "gait": file, "grid": [6, 5], "steps": 50 }));
    assert_eq!(answer.status, 200, "{}", answer.body);
    assert_eq!(answer.header("content-type"), Some("application/x-ndjson"));
    assert!(answer.header("transfer-encoding").is_some_and(|t| t.contains("chunked")), "streamed, not buffered: {:?}", answer.headers);
    let lines = ndjson(&answer.body);
    let (first, rows, last) = (&lines[0], &lines[1..lines.len() - 1], &lines[lines.len() - 1]);
    assert_eq!(first["started"], true, "{first}");
    assert_eq!(first["axes"], json!(["dq1", "q1"]));
    assert_eq!(rows.len(), 5, "one line per row of the grid");
    // The library's slice, in parts, cell for cell.
    let model = Model::resolve("three_link").expect("built in");
    let parameters = model.parameters(&[]).expect("parameters");
    let gains = file.gains.map(Into::into).expect("gains");
    let config = BasinConfig { steps: 50, ..BasinConfig::default() };
    let request = SliceRequest { axes: [3, 0], ranges: None, grid: [6, 5], config, part: 6 };
    let mut expected = Vec::new();
    let whole = model
        .basin_in_parts(&parameters, 0.0, Walker::Hzd { gait: &file, gains }, &request, &mut |part| {
            match part {
                SlicePart::Started { ranges, centre } => {
                    assert_eq!(first["ranges"], json!([[ranges[0].0, ranges[0].1], [ranges[1].0, ranges[1].1]]));
                    assert_eq!(first["fixed_point"], json!([centre.0, centre.1]));
                }
                SlicePart::Cells(cells) => expected.push(json!({ "cells": cells.iter().map(cell_record).collect::<Vec<_>>() })),
            }
            ControlFlow::Continue(())
        })
        .expect("the library's slice");
    let ControlFlow::Continue(whole) = whole else { panic!("not stopped") };
    assert_eq!(rows, &expected[..]);
    assert_eq!(last["done"], true, "{last}");
    assert_eq!(last["fraction"], json!(whole.fraction));
    let counts = &last["counts"];
    let total: u64 = ["converged", "failed", "neither"].iter().filter_map(|k| counts[*k].as_u64()).sum();
    assert_eq!(total, 30);
    assert!(counts["converged"].as_u64().is_some_and(|c| c > 0), "the fixed point's own row converges: {counts}");
    // Bad slices are a plain 400 before any line.
    for (field, value, says) in [
        ("grid", json!([0, 5]), "`grid[0]` must be an integer in [1, 48]"),
        ("grid", json!([5, 49]), "`grid[1]` must be an integer in [1, 48]"),
        ("axes", json!(["dq1", "dq7"]), "`axes`: `dq7` is neither a coordinate"),
        ("axes", json!(["q1", "q1"]), "two different entries"),
        ("ranges", json!([[1.0, 0.0], [0.0, 1.0]]), "`ranges[0]` must be two finite numbers"),
    ] {
        let mut request = json!({ "model": "three_link", "gait": file });
        request[field] = value;
        let message = server.post("/api/basin", &request).error(400);
        assert!(message.contains(says), "{field}: {message}");
    }
}

#[test]
fn a_streamed_basin_ends_with_the_reason_when_its_tab_moves_on_or_its_time_runs_out() {
    let file = library_design("three_link", 0.8, 0.0, None);
    let big = json!({ "model": "three_link", "gait": file, "grid": [48, 48], "steps": 200, "client": "tab-basin" });
    // The tab's newer request stops the stream at its next row.
    let server = std::sync::Arc::new(TestServer::with_workers(2));
    let streaming = {
        let (server, big) = (server.clone(), big.clone());
        std::thread::spawn(move || server.post("/api/basin", &big))
    };
    std::thread::sleep(Duration::from_millis(300));
    let newer = server.post("/api/simulate", &json!({ "model": "three_link", "gait": file, "steps": 1, "client": "tab-basin" }));
    assert_eq!(newer.status, 200, "{}", newer.body);
    let answer = streaming.join().expect("the stream");
    assert_eq!(answer.status, 200);
    let lines = ndjson(&answer.body);
    let last = &lines[lines.len() - 1];
    assert_eq!(last["error"]["kind"], "superseded", "{last}");
    assert!(lines.len() < 2 + 48, "it stopped early: {} lines", lines.len());
    // Past the time limit the stream ends with `timed_out`, and the worker is free again.
    let limit = Duration::from_millis(400);
    let server = TestServer::start(biped_server::Config { workers: 1, queue: 2, time_limit: limit, ..biped_server::Config::default() });
    let clock = Instant::now();
    let answer = server.post("/api/basin", &big);
    let lines = ndjson(&answer.body);
    assert_eq!(lines[lines.len() - 1]["error"]["kind"], "timed_out", "{:?}", lines.last());
    assert!(clock.elapsed() < Duration::from_secs(10), "{:?}", clock.elapsed());
    let after = server.post("/api/simulate", &json!({ "model": "three_link", "gait": file, "steps": 1 }));
    assert_eq!(after.status, 200, "{}", after.body);
}

#[test]
fn a_design_started_from_the_last_gait_is_the_cold_design_in_fewer_iterations() {
    let server = TestServer::with_workers(2);
    let near = library_design("three_link", 0.8, 0.0, None);
    let warm = server.post("/api/design", &json!({ "model": "three_link", "speed": 0.82, "start": near }));
    assert_eq!(warm.status, 200, "{}", warm.body);
    let warm = warm.json();
    let cold = server.post("/api/design", &json!({ "model": "three_link", "speed": 0.82 })).json();
    let seconds = |g: &Value| g["seconds"].as_f64().expect("seconds");
    eprintln!("design at 0.82 m/s over HTTP: {:.1} ms warm from 0.8 m/s, {:.1} ms cold", 1e3 * seconds(&warm), 1e3 * seconds(&cold));
    let iterations = |g: &Value| g["solver"]["iterations"].as_u64().expect("iterations");
    assert!(iterations(&warm) < iterations(&cold), "{} warm, {} cold", iterations(&warm), iterations(&cold));
    let cost = |g: &Value| g["cost"].as_f64().expect("cost");
    assert!((cost(&warm) - cost(&cold)).abs() <= 1e-6 * cost(&cold), "J {} warm, {} cold", cost(&warm), cost(&cold));
    // A start at another degree is resampled to the one asked for.
    let five = server.post("/api/design", &json!({ "model": "three_link", "speed": 0.82, "degree": 5, "start": near }));
    assert_eq!(five.status, 200, "{}", five.body);
    assert_eq!(five.json()["alpha"][0].as_array().map(Vec::len), Some(6));
    // A start that is not a gait of the model is refused.
    let message = server.post("/api/design", &json!({ "model": "rabbit", "start": near })).error(400);
    assert!(message.starts_with("`start`"), "{message}");
}

#[test]
fn a_client_that_trickles_its_headers_is_disconnected_and_others_are_served() {
    use std::io::{Read, Write};
    let timeout = Duration::from_millis(300);
    let server = TestServer::start(biped_server::Config { header_timeout: timeout, ..biped_server::Config::default() });
    let mut slow = std::net::TcpStream::connect(server.addr).expect("connect");
    slow.set_read_timeout(Some(Duration::from_secs(10))).expect("timeout");
    let clock = Instant::now();
    slow.write_all(b"GET / HTTP/1.1\r\nHost: ").expect("the first bytes");
    std::thread::sleep(timeout / 3);
    let _ = slow.write_all(b"127.0.0.1");
    // Meanwhile another client is served.
    assert_eq!(server.get("/api/models").status, 200);
    let mut rest = Vec::new();
    let _ = slow.read_to_end(&mut rest);
    let waited = clock.elapsed();
    assert!(waited >= timeout && waited < Duration::from_secs(5), "closed after {waited:?}");
    let text = String::from_utf8_lossy(&rest);
    assert!(!text.contains("200 OK"), "the unfinished request was answered: {text}");
}
