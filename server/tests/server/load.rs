//! The load test (`cargo test -p biped-server --test server -- --ignored load --nocapture`):
//! 16 clients on loopback for 20 s (`BIPED_LOAD_SECONDS`), in two rounds, sending designs,
//! simulations, pushes and small streamed basins, with valid and invalid input (backing off 50 ms on a 429); it prints requests served, p50/p99 latency,
//! answers by status and the process's memory, and fails on a 5xx, a dropped connection, or
//! memory that grows from the first round to the second.

use crate::support::TestServer;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// `VmRSS` and `VmHWM` of this process (kB), from /proc.
fn memory() -> (u64, u64) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        status.lines().find(|l| l.starts_with(name)).and_then(|l| l.split_whitespace().nth(1)).and_then(|v| v.parse().ok()).unwrap_or(0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

/// 16 clients for `seconds`: every answer's status and latency.
fn round(server: &Arc<TestServer>, gait: &Value, seconds: f64, seed: u64) -> Vec<(u16, Duration)> {
    let deadline = Instant::now() + Duration::from_secs_f64(seconds);
    let clients: Vec<_> = (0..16)
        .map(|k| {
            let (server, gait) = (server.clone(), gait.clone());
            std::thread::spawn(move || {
                let mut rng = ChaCha8Rng::seed_from_u64(seed * 100 + k);
                let mut answers = Vec::new();
                while Instant::now() < deadline {
                    let (path, body) = match rng.random_range(0..6) {
                        0 => (
                            "/api/design",
                            json!({ "model": "three_link", "speed": rng.random_range(0.6..1.0), "client": format!("load-{k}") }),
                        ),
                        1 => ("/api/simulate", json!({ "model": "three_link", "gait": gait, "steps": 3 })),
                        2 => ("/api/design", json!({ "model": "three_link", "speed": -1.0 })),
                        3 => (
                            "/api/push",
                            json!({ "model": "three_link", "gait": gait, "phase": rng.random_range(0.0..0.9), "impulse": rng.random_range(-10.0..10.0), "steps": 10 }),
                        ),
                        4 => ("/api/basin", json!({ "model": "three_link", "gait": gait, "grid": [4, 4], "steps": 10, "client": format!("load-basin-{k}") })),
                        _ => ("/api/simulate", json!({ "model": "three_link", "q": [1e300, 0, 0] })),
                    };
                    let clock = Instant::now();
                    let status = server.post(path, &body).status;
                    answers.push((status, clock.elapsed()));
                    // A polite client backs off when told the server is busy.
                    if status == 429 {
                        std::thread::sleep(Duration::from_millis(50));
                    }
                }
                answers
            })
        })
        .collect();
    clients.into_iter().flat_map(|c| c.join().expect("a client")).collect()
}

#[test]
#[ignore = "a load test of 20 s; run it with --ignored"]
fn load_sixteen_clients_for_twenty_seconds() {
    let seconds: f64 = std::env::var("BIPED_LOAD_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let server = Arc::new(TestServer::with_workers(std::thread::available_parallelism().map_or(2, |n| n.get())));
    let gait = server.post("/api/design", &json!({ "model": "three_link" })).json();
    let (rss_start, _) = memory();
    let mut answers = round(&server, &gait, seconds / 2.0, 1);
    let (rss_first, _) = memory();
    answers.extend(round(&server, &gait, seconds / 2.0, 2));
    let (rss_second, peak) = memory();
    answers.sort_by_key(|a| a.1);
    let percentile = |p: f64| answers[((answers.len() - 1) as f64 * p) as usize].1.as_secs_f64() * 1e3;
    let mut statuses = BTreeMap::new();
    for (status, _) in &answers {
        *statuses.entry(*status).or_insert(0) += 1;
    }
    println!(
        "load: {} requests in {seconds} s ({:.1}/s) from 16 clients; latency p50 {:.1} ms, p99 {:.1} ms; answers by status {statuses:?}; \
         memory (RSS) {rss_start} kB at the start, {rss_first} kB after the first half, {rss_second} kB after the second, peak {peak} kB",
        answers.len(),
        answers.len() as f64 / seconds,
        percentile(0.5),
        percentile(0.99),
    );
    assert!(statuses.keys().all(|s| (200..500).contains(s)), "{statuses:?}");
    assert!(statuses.contains_key(&200) && statuses.contains_key(&400), "{statuses:?}");
    // Flat: the second half, as busy as the first, leaves memory where the first did (within
    // the allocator's slack of 10 % and 16 MB).
    assert!(rss_second as f64 <= rss_first as f64 * 1.1 + 16384.0, "RSS grew: {rss_first} kB -> {rss_second} kB");
}
