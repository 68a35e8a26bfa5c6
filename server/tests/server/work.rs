//! Bounded work: a tab's newer request stops its older one, a job past the time limit is
//! stopped and its worker freed, and a full queue says so.

use crate::support::TestServer;
use serde_json::json;
use std::time::{Duration, Instant};

/// A design that takes long on any machine: RABBIT far from its problem's speed, reached by
/// continuation, at the highest Bezier degree the API takes, 10 (its QPs grow with the cube of the
/// variables). About 7 s on a 2-core AMD EPYC, more than twenty times the 300 ms the tests
/// below wait; at the problem's degree it takes 0.2 s there, which is not enough.
fn slow_design(client: &str) -> serde_json::Value {
    json!({ "model": "rabbit", "speed": 1.3, "degree": 10, "client": client })
}

#[test]
fn a_newer_request_from_the_same_tab_stops_the_older_one() {
    let server = std::sync::Arc::new(TestServer::with_workers(2));
    let first = {
        let server = server.clone();
        std::thread::spawn(move || server.post("/api/design", &slow_design("tab-a")))
    };
    std::thread::sleep(Duration::from_millis(300));
    let second = server.post("/api/design", &json!({ "model": "three_link", "client": "tab-a" }));
    assert_eq!(second.status, 200, "{}", second.body);
    let first = first.join().expect("the first request");
    assert_eq!(first.json()["error"]["kind"], "superseded", "{}", first.body);
    assert_eq!(first.status, 409);
}

#[test]
fn a_job_past_the_time_limit_is_stopped_and_its_worker_freed() {
    let limit = Duration::from_millis(300);
    let server = TestServer::start(biped_server::Config { workers: 1, queue: 4, time_limit: limit, ..biped_server::Config::default() });
    let clock = Instant::now();
    let answer = server.post("/api/design", &slow_design("tab-b"));
    assert_eq!(answer.json()["error"]["kind"], "timed_out", "{}", answer.body);
    assert_eq!(answer.status, 422);
    // The one worker is free again once the design's next iteration sees the stop: a quick
    // simulation gets it within the limit.
    let simulate = json!({ "model": "three_link", "q": [0.2, -0.2, 0.1], "dq": [0.0, 0.0, 0.0], "duration": 0.05 });
    let mut served = None;
    for _ in 0..20 {
        let answer = server.post("/api/simulate", &simulate);
        if answer.status == 200 {
            served = Some(answer);
            break;
        }
        let kind = answer.json()["error"]["kind"].clone();
        assert!(kind == "busy" || kind == "timed_out", "{}", answer.body);
    }
    assert!(served.is_some(), "the worker stayed busy after the design was stopped");
    assert!(clock.elapsed() < Duration::from_secs(30));
}

#[test]
fn a_full_queue_answers_429() {
    let server = std::sync::Arc::new(TestServer::start(biped_server::Config {
        workers: 1,
        queue: 0,
        time_limit: Duration::from_secs(2),
        ..biped_server::Config::default()
    }));
    let first = {
        let server = server.clone();
        std::thread::spawn(move || server.post("/api/design", &slow_design("tab-c")))
    };
    std::thread::sleep(Duration::from_millis(300));
    let second = server.post("/api/design", &json!({ "model": "three_link", "client": "tab-d" }));
    assert!(second.error(429).contains("busy"), "{}", second.body);
    let first = first.join().expect("the first request");
    assert!(first.status == 200 || first.status == 422, "{}", first.body);
}
