//! What the server refuses: foreign `Host` names, bad fields, big bodies, paths outside what it
//! serves.

use crate::support::TestServer;
use serde_json::json;

#[test]
fn a_foreign_host_is_refused_and_the_server_s_own_names_are_served() {
    let server = TestServer::with_workers(1);
    let port = server.addr.port();
    for host in ["evil.example", &format!("evil.example:{port}"), "127.0.0.1.evil.example", &format!("localhost:{}", port + 1)] {
        let answer = server.send("GET", "/api/models", &[("Host", host)], b"");
        assert!(answer.error(403).contains("Host"), "{host}");
    }
    let missing = server.send("GET", "/", &[], b"");
    assert!(missing.status == 400 || missing.status == 403, "no Host: {}", missing.status);
    for host in [format!("127.0.0.1:{port}"), format!("localhost:{port}"), format!("LOCALHOST:{port}")] {
        let answer = server.send("GET", "/", &[("Host", &host)], b"");
        assert_eq!(answer.status, 200, "{host}");
        assert_eq!(answer.header("x-content-type-options"), Some("nosniff"));
        let policy = answer.header("content-security-policy").expect("a content security policy");
        assert!(policy.contains("default-src 'none'") && policy.contains("script-src 'self'"), "{policy}");
    }
}

#[test]
fn bad_fields_get_a_400_that_names_them() {
    let server = TestServer::with_workers(1);
    let cases = [
        ("/api/design", json!({ "model": "three_link", "speed": -1 }), 400, "`speed`"),
        ("/api/design", json!({ "model": "three_link", "speed": "fast" }), 400, "invalid type"),
        ("/api/design", json!({ "model": "three_link", "sped": 0.8 }), 400, "unknown field `sped`"),
        ("/api/design", json!({ "model": "three_link", "slope": 0.7 }), 400, "`slope`"),
        ("/api/design", json!({ "model": "three_link", "degree": 2 }), 400, "`degree`"),
        ("/api/design", json!({ "model": "three_link", "degree": 4.5 }), 400, "invalid type"),
        ("/api/design", json!({ "model": "three_link", "gains": { "kp": 0, "kd": 20 } }), 400, "`gains.kp`"),
        ("/api/design", json!({ "model": "three_link", "clearance": 0.05 }), 400, "`clearance`"),
        ("/api/design", json!({ "model": "three_link", "client": "../../x" }), 400, "`client`"),
        ("/api/design", json!({ "model": "three_lnk" }), 404, "no model `three_lnk`"),
        ("/api/design", json!({ "speed": 0.8 }), 400, "missing field `model`"),
        ("/api/simulate", json!({ "model": "three_link" }), 400, "`gait`"),
        ("/api/simulate", json!({ "model": "three_link", "q": [0.1, 0.2] }), 400, "q"),
        ("/api/simulate", json!({ "model": "three_link", "q": [0.1, 0.2, 0.3], "steps": 1000 }), 400, "`steps`"),
        ("/api/simulate", json!({ "model": "three_link", "q": [0.1, 0.2, 0.3], "duration": 1e9 }), 400, "`duration`"),
        ("/api/simulate", json!({ "model": "three_link", "gait": { "model": "rabbit" } }), 400, "`gait`"),
        ("/api/analyze", json!({ "model": "three_link", "gait": [] }), 400, "`gait`"),
        ("/api/analyze", json!({ "model": "three_link" }), 400, "missing field `gait`"),
    ];
    for (path, body, status, needle) in cases {
        let message = server.post(path, &body).error(status);
        assert!(message.contains(needle), "{path} {body}: {message:?} does not name {needle:?}");
    }
    for raw in [&b"{"[..], b"not json", b"", b"[1, 2]", b"{\"model\": \"three_link\", \"speed\": 1e999}"] {
        let answer = server.post_bytes("/api/design", raw);
        assert_eq!(answer.status, 400, "{:?}: {}", String::from_utf8_lossy(raw), answer.body);
    }
    let host = server.host();
    let untyped = server.send("POST", "/api/design", &[("Host", &host), ("Content-Type", "text/plain")], b"{\"model\": \"three_link\"}");
    assert!(untyped.error(415).contains("application/json"));
    let wrong_method = server.get("/api/design");
    assert_eq!(wrong_method.status, 405);
}

#[test]
fn a_body_past_the_limit_is_a_413() {
    let server = TestServer::with_workers(1);
    let padding = "x".repeat(70 * 1024);
    let answer = server.post("/api/design", &json!({ "model": "three_link", "client": padding }));
    assert!(answer.error(413).contains("limit"));
}

#[test]
fn only_the_page_and_the_catalogue_are_served() {
    let server = TestServer::with_workers(1);
    for path in [
        "/etc/passwd",
        "/../Cargo.toml",
        "/%2e%2e/%2e%2e/Cargo.toml",
        "/assets/app.js",
        "/api/models/..%2F..%2FCargo.toml",
        "/api/models/%2Fetc%2Fpasswd",
        "/api/models/..",
        "/api/models/three_link.toml",
    ] {
        let answer = server.get(path);
        assert!(answer.status == 404 || answer.status == 400, "{path}: {} {}", answer.status, answer.body);
        assert!(!answer.body.contains("[workspace]") && !answer.body.contains("root:"), "{path} leaked a file");
    }
    let script = server.get("/app.js");
    assert_eq!(script.status, 200);
    assert!(script.header("content-type").is_some_and(|t| t.starts_with("text/javascript")));
}

#[test]
fn a_models_folder_offers_its_files_and_nothing_outside_it() {
    let root = std::env::temp_dir().join(format!("biped-serve-models-{}", std::process::id()));
    let (inside, outside) = (root.join("models"), root.join("elsewhere"));
    std::fs::create_dir_all(&inside).expect("folder");
    std::fs::create_dir_all(&outside).expect("folder");
    let examples = biped_tests_root().join("examples/user_robot");
    let model = std::fs::read_to_string(examples.join("my_biped.toml")).expect("the user's model");
    std::fs::write(inside.join("my_biped.toml"), &model).expect("write");
    std::fs::copy(examples.join("my_problem.toml"), inside.join("my_biped.problem.toml")).expect("copy");
    std::fs::write(inside.join("typo.toml"), model.replacen("[[bodies]]", "[[bodys]]", 1)).expect("write");
    // A model outside the folder, reached by a symlink inside it, under another name.
    let renamed = model.replacen(&format!("name = \"{}\"", spec_name(&model)), "name = \"escaped\"", 1);
    std::fs::write(outside.join("escaped.toml"), renamed).expect("write");
    #[cfg(unix)]
    std::os::unix::fs::symlink(outside.join("escaped.toml"), inside.join("link.toml")).expect("symlink");
    let server = TestServer::start(biped_server::Config { models: Some(inside.clone()), workers: 1, ..biped_server::Config::default() });
    let listing = server.get("/api/models").json();
    let names: Vec<&str> = listing["models"].as_array().expect("models").iter().filter_map(|m| m["name"].as_str()).collect();
    let name = spec_name(&model);
    assert!(names.contains(&name.as_str()), "{names:?}");
    assert!(!names.contains(&"escaped"), "{names:?}");
    let entry = listing["models"].as_array().expect("models").iter().find(|m| m["name"] == name.as_str()).expect("listed");
    assert_eq!(entry["origin"], "file");
    assert!(entry["problem"].is_object(), "its NAME.problem.toml is its design problem: {entry}");
    let skipped = listing["skipped"].as_array().expect("skipped");
    let reason = |file: &str| skipped.iter().find(|s| s["file"] == file).map(|s| s["reason"].as_str().unwrap_or("").to_owned());
    assert!(reason("typo.toml").is_some_and(|r| r.contains("bodys")), "{skipped:?}");
    #[cfg(unix)]
    assert!(reason("link.toml").is_some_and(|r| r.contains("outside")), "{skipped:?}");
    assert_eq!(server.get(&format!("/api/models/{name}")).body, model);
    assert_eq!(server.get("/api/models/escaped").status, 404);
    drop(server);
    let _ = std::fs::remove_dir_all(&root);
}

/// The workspace's root.
fn biped_tests_root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("the workspace").to_path_buf()
}

/// A model file's `name`.
fn spec_name(model: &str) -> String {
    biped_codegen::RobotSpec::parse(model, "model").expect("the user's model parses").name
}
