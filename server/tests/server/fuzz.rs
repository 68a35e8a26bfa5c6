//! The API under random and mutated bodies: every answer is 2xx or 4xx with a JSON error, and
//! the server still serves afterwards. Seeded, so a failure replays.

use crate::support::TestServer;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Map, Value, json};
use std::time::Duration;

/// Requests sent.
const REQUESTS: usize = 240;

/// A random JSON value, nested at most `depth` deep.
fn random_value(rng: &mut ChaCha8Rng, depth: usize) -> Value {
    match rng.random_range(0..if depth == 0 { 6 } else { 8 }) {
        0 => Value::Null,
        1 => Value::Bool(rng.random()),
        2 => json!(rng.random_range(-1e3..1e3)),
        3 => json!([0.0, -0.0, 1e308, -1e308, 5e-324, 1.0, 0.8, 3.0][rng.random_range(0..8)]),
        4 => json!(rng.random_range(-5_i64..200)),
        5 => json!(["", "three_link", "rabbit", "exact", "../../etc/passwd", "\u{0}", "x".repeat(100).as_str()][rng.random_range(0..7)]),
        6 => Value::Array((0..rng.random_range(0..4)).map(|_| random_value(rng, depth - 1)).collect()),
        _ => {
            let keys = ["model", "speed", "slope", "gait", "gains", "q", "dq", "steps", "degree", "client", "kp", "zz"];
            let map: Map<String, Value> = (0..rng.random_range(0..4))
                .map(|_| (keys[rng.random_range(0..keys.len())].to_owned(), random_value(rng, depth - 1)))
                .collect();
            Value::Object(map)
        }
    }
}

/// `base` with one field replaced, removed or added, or nested in something else.
fn mutate(rng: &mut ChaCha8Rng, base: &Value) -> Value {
    let mut value = base.clone();
    let object = value.as_object_mut().expect("an object");
    let keys: Vec<String> = object.keys().cloned().collect();
    match rng.random_range(0..4) {
        0 => {
            let key = &keys[rng.random_range(0..keys.len())];
            object.insert(key.clone(), random_value(rng, 2));
        }
        1 => {
            object.remove(&keys[rng.random_range(0..keys.len())]);
        }
        2 => {
            object.insert(["speed", "slope", "mu", "degree", "steps", "extra"][rng.random_range(0..6)].to_owned(), random_value(rng, 1));
        }
        _ => return json!([value]),
    }
    value
}

/// Bytes cut, flipped or doubled.
fn corrupt(rng: &mut ChaCha8Rng, bytes: &[u8]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    match rng.random_range(0..3) {
        0 => out.truncate(rng.random_range(0..=bytes.len())),
        1 => {
            for _ in 0..rng.random_range(1..4) {
                let i = rng.random_range(0..out.len());
                out[i] = rng.random();
            }
        }
        _ => out.extend_from_slice(bytes),
    }
    out
}

#[test]
fn random_and_mutated_bodies_get_2xx_or_4xx_and_never_break_the_server() {
    let server = TestServer::start(biped_server::Config {
        workers: 2,
        queue: 8,
        time_limit: Duration::from_secs(2),
        ..biped_server::Config::default()
    });
    let gait = server.post("/api/design", &json!({ "model": "three_link" })).json();
    assert!(gait["alpha"].is_array(), "{gait}");
    let templates = [
        ("/api/design", json!({ "model": "three_link", "speed": 0.8, "slope": 0.0, "degree": 4, "client": "fuzz" })),
        ("/api/simulate", json!({ "model": "three_link", "gait": gait, "steps": 2 })),
        ("/api/simulate", json!({ "model": "compass_gait", "q": [0.2, -0.2], "dq": [-1.0, 0.5], "duration": 0.2 })),
        ("/api/analyze", json!({ "model": "three_link", "gait": gait })),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let mut statuses = std::collections::BTreeMap::new();
    for _ in 0..REQUESTS {
        let (path, template) = &templates[rng.random_range(0..templates.len())];
        let body = match rng.random_range(0..3) {
            0 => random_value(&mut rng, 3).to_string().into_bytes(),
            1 => mutate(&mut rng, template).to_string().into_bytes(),
            _ => corrupt(&mut rng, template.to_string().as_bytes()),
        };
        let answer = server.post_bytes(path, &body);
        assert!((200..500).contains(&answer.status), "{path} {}: {} {}", String::from_utf8_lossy(&body), answer.status, answer.body);
        if answer.status >= 400 {
            let message = answer.json()["error"]["message"].as_str().map(str::to_owned);
            assert!(message.is_some_and(|m| !m.is_empty()), "{path}: no error message in {}", answer.body);
        }
        *statuses.entry(answer.status).or_insert(0) += 1;
    }
    eprintln!("statuses: {statuses:?}");
    assert!(statuses.keys().any(|s| *s == 200) && statuses.keys().any(|s| *s == 400), "{statuses:?}");
    assert_eq!(server.get("/api/models").status, 200);
}
