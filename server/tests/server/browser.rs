//! The page in headless Chromium, driven over the DevTools protocol: it designs on load, a
//! slider moved by key presses re-designs and shows the API's numbers, the walk animates, a push
//! shows the API's verdict, the basin fills in from its stream, a bad value shows the server's
//! message, and nothing is logged as an error on the way.

use crate::support::TestServer;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::{Message, WebSocket};

#[allow(unreachable_pub)]
#[path = "../../../tests/src/browser.rs"]
mod find;

/// Headless Chromium, killed when dropped.
struct Chromium {
    child: Child,
    profile: PathBuf,
    /// The DevTools port.
    port: u16,
}

impl Chromium {
    fn start(binary: &PathBuf) -> Self {
        let profile = std::env::temp_dir().join(format!("biped-serve-chromium-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&profile);
        let mut child = Command::new(binary)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--remote-debugging-address=127.0.0.1",
                "--remote-debugging-port=0",
                "--window-size=1280,900",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg("about:blank")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("{} does not start: {e}", binary.display()));
        // "DevTools listening on ws://127.0.0.1:PORT/devtools/browser/..."
        let stderr = child.stderr.take().expect("stderr");
        let (found, port) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if let Some(rest) = line.split("ws://127.0.0.1:").nth(1) {
                    let _ = found.send(rest.split('/').next().and_then(|p| p.parse::<u16>().ok()));
                }
            }
        });
        let port = port.recv_timeout(Duration::from_secs(60)).ok().flatten().expect("Chromium's DevTools port");
        Self { child, profile, port }
    }

    /// The first page's DevTools socket.
    fn page(&self) -> Cdp {
        let list = http_get(self.port, "/json/list");
        let targets: Value = serde_json::from_str(&list).expect("the target list");
        let url = targets
            .as_array()
            .and_then(|t| t.iter().find(|t| t["type"] == "page"))
            .and_then(|t| t["webSocketDebuggerUrl"].as_str())
            .expect("a page target")
            .to_owned();
        let stream = TcpStream::connect(("127.0.0.1", self.port)).expect("connect to DevTools");
        stream.set_read_timeout(Some(Duration::from_secs(60))).expect("timeout");
        let (socket, _) = tungstenite::client(url.as_str(), stream).expect("the DevTools handshake");
        Cdp { socket, next: 0, events: Vec::new() }
    }
}

impl Drop for Chromium {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// GET `path` from loopback `port`, the body (by its `Content-Length`: DevTools keeps the
/// connection open).
fn http_get(port: u16, path: &str) -> String {
    use std::io::{Read, Write};
    let stream = TcpStream::connect(("127.0.0.1", port)).expect("connect");
    stream.set_read_timeout(Some(Duration::from_secs(30))).expect("timeout");
    write!(&stream, "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n").expect("send");
    let mut reader = BufReader::new(stream);
    let mut length = 0;
    loop {
        let mut line = String::new();
        reader.read_line(&mut line).expect("a header line");
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some((name, value)) = line.split_once(':') {
            if name.eq_ignore_ascii_case("content-length") {
                length = value.trim().parse().expect("a length");
            }
        }
    }
    let mut body = vec![0; length];
    reader.read_exact(&mut body).expect("the body");
    String::from_utf8(body).expect("UTF-8")
}

/// A DevTools protocol session: commands by id, events kept.
struct Cdp {
    socket: WebSocket<TcpStream>,
    next: u64,
    events: Vec<Value>,
}

impl Cdp {
    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next += 1;
        let id = self.next;
        let message = json!({ "id": id, "method": method, "params": params }).to_string();
        self.socket.send(Message::text(message)).expect("send a command");
        loop {
            let message = self.socket.read().expect("DevTools answers");
            let Ok(text) = message.to_text() else { continue };
            let Ok(value) = serde_json::from_str::<Value>(text) else { continue };
            if value["id"] == json!(id) {
                assert!(value.get("error").is_none(), "{method}: {}", value["error"]);
                return value["result"].clone();
            }
            if value.get("method").is_some() {
                self.events.push(value);
            }
        }
    }

    /// The value of the expression `js` in the page.
    fn eval(&mut self, js: &str) -> Value {
        let result = self.call("Runtime.evaluate", json!({ "expression": js, "returnByValue": true, "awaitPromise": true }));
        assert!(result.get("exceptionDetails").is_none(), "{js}: {}", result["exceptionDetails"]);
        result["result"]["value"].clone()
    }

    /// Waits (at most 60 s) until `js` is true (false while the page is still loading and the
    /// expression throws).
    fn wait_for(&mut self, js: &str) {
        let deadline = Instant::now() + Duration::from_secs(60);
        let guarded = format!("(() => {{ try {{ return ({js}) === true; }} catch (e) {{ return false; }} }})()");
        while self.eval(&guarded) != json!(true) {
            let state = self.eval(
                "(() => { try { return document.body.dataset.state + ': ' + document.getElementById('status').textContent + ' / ' + \
                 document.getElementById('error').textContent; } catch (e) { return 'loading: ' + e; } })()",
            );
            assert!(Instant::now() < deadline, "waited 60 s for {js}; the page says {state}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn key(&mut self, key: &str, code: u32) {
        for kind in ["keyDown", "keyUp"] {
            self.call("Input.dispatchKeyEvent", json!({ "type": kind, "key": key, "code": key, "windowsVirtualKeyCode": code }));
        }
    }

    /// The canvas `id` as a PNG (base64).
    fn screenshot(&mut self, id: &str) -> String {
        let rect = self.eval(&format!(
            "(() => {{ const r = document.getElementById('{id}').getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; }})()"
        ));
        let clip = json!({ "x": rect[0], "y": rect[1], "width": rect[2], "height": rect[3], "scale": 1 });
        self.call("Page.captureScreenshot", json!({ "format": "png", "clip": clip }))["data"].as_str().expect("a screenshot").to_owned()
    }

    /// Errors the page logged: exceptions, `console.error`, and (with `network`) failed loads.
    fn errors(&self, network: bool) -> Vec<&Value> {
        self.events
            .iter()
            .filter(|e| match e["method"].as_str() {
                Some("Runtime.exceptionThrown") => true,
                Some("Runtime.consoleAPICalled") => e["params"]["type"] == "error",
                Some("Log.entryAdded") => {
                    e["params"]["entry"]["level"] == "error" && (network || e["params"]["entry"]["source"] != "network")
                }
                _ => false,
            })
            .collect()
    }
}

/// The text of the element `id`.
fn text(cdp: &mut Cdp, id: &str) -> String {
    cdp.eval(&format!("document.getElementById('{id}').textContent")).as_str().unwrap_or("").to_owned()
}

#[test]
fn the_page_redesigns_as_the_speed_slider_moves_and_shows_the_api_s_numbers() {
    let Some(binary) = find::chromium() else { return };
    let server = TestServer::with_workers(2);
    let chromium = Chromium::start(&binary);
    let mut cdp = chromium.page();
    for domain in ["Runtime.enable", "Log.enable", "Page.enable"] {
        cdp.call(domain, json!({}));
    }
    cdp.call("Page.navigate", json!({ "url": format!("http://{}/", server.addr) }));
    cdp.wait_for("document.body.dataset.designs >= '1' && document.body.dataset.state === 'idle'");
    let first = (text(&mut cdp, "cost"), text(&mut cdp, "step-length"));

    // Ten presses of the right arrow on the focused slider: 0.80 -> 0.90 m/s.
    cdp.eval("document.getElementById('speed-range').focus()");
    for _ in 0..10 {
        cdp.key("ArrowRight", 39);
    }
    assert_eq!(cdp.eval("document.getElementById('speed').value"), json!("0.9"));
    cdp.wait_for("document.body.dataset.shownSpeed === '0.9' && document.body.dataset.state === 'idle'");
    let latency = cdp.eval("document.body.dataset.latencyMs");
    let shown = (text(&mut cdp, "cost"), text(&mut cdp, "step-length"));
    assert_ne!(shown, first, "the cost and the step length did not change");
    let api = server
        .post("/api/design", &json!({ "model": "three_link", "speed": 0.9, "slope": 0.0, "max_torque": 150, "mu": 0.7, "degree": 4 }));
    assert_eq!(api.status, 200, "{}", api.body);
    let gait = api.json();
    let four = |key: &str| format!("{:.4}", gait[key].as_f64().expect("a number"));
    assert_eq!(shown, (four("cost"), four("step_length")), "the page shows another gait than the API designs");
    // The latency of small slider steps (the common case: each design starts from the gait
    // shown), five of them, the median reported.
    let mut latencies = vec![latency.as_str().and_then(|l| l.parse::<f64>().ok()).expect("a latency")];
    let mut timings = vec![cdp.eval("document.body.dataset.timings")];
    for k in 1..=5 {
        let designs = cdp.eval("document.body.dataset.designs");
        cdp.key("ArrowRight", 39);
        cdp.key("ArrowRight", 39);
        let speed = format!("{}", (90 + 2 * k) as f64 / 100.0);
        cdp.wait_for(&format!(
            "document.body.dataset.shownSpeed === '{speed}' && document.body.dataset.designs !== '{}' && document.body.dataset.state === 'idle'",
            designs.as_str().unwrap_or("")
        ));
        latencies.push(cdp.eval("Number(document.body.dataset.latencyMs)").as_f64().expect("a latency"));
        timings.push(cdp.eval("document.body.dataset.timings"));
    }
    let first = latencies[0];
    let mut steps = latencies[1..].to_vec();
    steps.sort_by(f64::total_cmp);
    eprintln!(
        "browser: slider change to a redrawn three-link gait: {first:.0} ms for 0.80 -> 0.90 m/s at once; 0.02 m/s steps {steps:.0?} ms, median {:.0} ms (input to drawing, debounce included); where the time went (ms): {timings:?}",
        steps[steps.len() / 2]
    );

    // The walk animates.
    let a = cdp.screenshot("walk");
    std::thread::sleep(Duration::from_millis(400));
    let b = cdp.screenshot("walk");
    assert_ne!(a, b, "the walk's canvas did not change in 0.4 s");
    let errors = cdp.errors(true);
    assert!(errors.is_empty(), "the page logged errors: {errors:?}");

    // A push at the shown gait: the page shows the API's verdict and plays the pushed walk.
    cdp.eval("document.getElementById('push').click()");
    cdp.wait_for("document.body.dataset.push !== undefined");
    let gait: Value =
        serde_json::from_str(cdp.eval("JSON.stringify(gaitOf(good.design))").as_str().expect("the shown gait")).expect("JSON");
    let push = json!({ "model": "three_link", "gait": gait, "phase": 0.3, "impulse": 5.0, "at": "hip" });
    let pushed = server.post("/api/push", &push).json();
    assert_eq!(cdp.eval("document.body.dataset.pushKind"), pushed["verdict"]["kind"]);
    let verdict = text(&mut cdp, "push-verdict");
    assert!(verdict.starts_with("5 N s at the hip"), "{verdict}");
    let a = cdp.screenshot("walk");
    std::thread::sleep(Duration::from_millis(300));
    assert_ne!(a, cdp.screenshot("walk"), "the pushed walk does not play");

    // The basin fills in from the stream, and ends with the API's fraction.
    cdp.eval("(() => { document.getElementById('basin-grid').value = '6'; document.getElementById('basin').click(); })()");
    cdp.wait_for("document.body.dataset.basin === 'done'");
    assert_eq!(cdp.eval("document.body.dataset.basinCells"), json!("36"));
    let streamed = server.post("/api/basin", &json!({ "model": "three_link", "gait": gait, "grid": [6, 6] }));
    let done: Value = serde_json::from_str(streamed.body.lines().last().expect("a last line")).expect("JSON");
    assert_eq!(cdp.eval("document.body.dataset.basinFraction"), json!(done["fraction"].to_string()));
    let errors = cdp.errors(true);
    assert!(errors.is_empty(), "the page logged errors: {errors:?}");

    // A bad value typed into a field shows the server's message, and the last good gait stays.
    let shown_cost = text(&mut cdp, "cost");
    cdp.eval("(() => { const f = document.getElementById('speed'); f.focus(); f.select(); })()");
    cdp.call("Input.insertText", json!({ "text": "-1" }));
    cdp.wait_for("document.body.dataset.state === 'error'");
    let message = text(&mut cdp, "error");
    assert!(message.contains("`speed` must be a number in (0, 5]"), "{message:?}");
    assert_eq!(text(&mut cdp, "cost"), shown_cost, "the last good gait left the screen");
    let errors = cdp.errors(false);
    assert!(errors.is_empty(), "the page threw or logged errors: {errors:?}");
}
