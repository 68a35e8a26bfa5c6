//! `cargo xtask bench`: the benchmark binary, built in release mode, timed; or, with
//! `--instructions`, the instructions each benchmark's call retires, counted by callgrind.
//!
//! Times on a shared two-core machine move by a factor of two from one run to the next; the
//! instruction count of a call does not, so it is what compares two builds of the hot path.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::process::Command;

fn cargo() -> Command {
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.current_dir(crate::generate::root());
    cmd
}

/// Times the benchmarks (median and minimum over batches).
pub(crate) fn run(json: bool, filter: Option<&str>) -> Result<()> {
    let mut cmd = cargo();
    cmd.args(["bench", "--quiet", "-p", "biped-tests", "--bench", "bench", "--"]);
    if json {
        cmd.arg("--json");
    }
    if let Some(f) = filter {
        cmd.arg(f);
    }
    let status = cmd.status()?;
    if !status.success() {
        bail!("benchmarks failed ({status})");
    }
    Ok(())
}

/// Counts, for each benchmark the filter takes, the instructions of one call: callgrind's total
/// over `n` calls less its total over none (which is the setup alone), over `n`. The setup's
/// own count moves by a few hundred thousand instructions from run to run (threads), so `n` is
/// at least `min_calls` and enough calls for about 50 ms of work, which puts that noise under
/// 0.5 %.
pub(crate) fn instructions(json: bool, filter: Option<&str>, min_calls: usize) -> Result<()> {
    if min_calls == 0 {
        bail!("--calls must be at least 1");
    }
    let binary = build()?;
    let dir = crate::generate::root().join("tests");
    let listing = Command::new(&binary).current_dir(&dir).args(["--calls", "1", "--json"]).args(filter).output()?;
    if !listing.status.success() {
        bail!("listing the benchmarks failed: {}", String::from_utf8_lossy(&listing.stderr));
    }
    let timed: serde_json::Map<String, serde_json::Value> =
        serde_json::from_slice(&listing.stdout).context("the benchmark binary's --json listing")?;
    let mut counts = serde_json::Map::new();
    for (name, timing) in &timed {
        let nanoseconds = timing["median_ns"].as_f64().unwrap_or(1.0).max(1.0);
        let calls = ((5e7 / nanoseconds).ceil() as usize).max(min_calls);
        let exact = format!("={name}");
        let setup = collected(&binary, &dir, &exact, 0)?;
        let total = collected(&binary, &dir, &exact, calls)?;
        let per_call = total.saturating_sub(setup) as f64 / calls as f64;
        eprintln!("{name:<36} {per_call:>14.0} instructions a call ({calls} calls)");
        counts.insert(name.clone(), serde_json::json!({ "instructions": per_call.round(), "calls": calls }));
    }
    if json {
        println!("{}", serde_json::Value::Object(counts));
    }
    Ok(())
}

/// Builds the benchmark binary and returns its path.
fn build() -> Result<PathBuf> {
    let output = cargo()
        .args(["bench", "--no-run", "--quiet", "-p", "biped-tests", "--bench", "bench", "--message-format", "json"])
        .output()
        .context("cargo bench --no-run")?;
    if !output.status.success() {
        bail!("building the benchmarks failed: {}", String::from_utf8_lossy(&output.stderr));
    }
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .filter_map(|line| serde_json::from_str::<serde_json::Value>(line).ok())
        .filter(|message| message["target"]["name"] == "bench")
        .find_map(|message| message["executable"].as_str().map(PathBuf::from))
        .context("cargo did not name the benchmark executable")
}

/// The instructions callgrind collected over a run of `calls` calls of the benchmark `exact`.
fn collected(binary: &Path, dir: &Path, exact: &str, calls: usize) -> Result<u64> {
    let output = Command::new("valgrind")
        .current_dir(dir)
        .args(["--tool=callgrind", "--callgrind-out-file=/dev/null"])
        .arg(binary)
        .args(["--calls", &calls.to_string(), exact])
        .output()
        .context("valgrind (install it to count instructions: apt-get install valgrind)")?;
    if !output.status.success() {
        bail!("valgrind on {exact} failed: {}", String::from_utf8_lossy(&output.stderr));
    }
    let log = String::from_utf8_lossy(&output.stderr);
    log.lines()
        .find_map(|line| line.split_once("Collected :").map(|(_, n)| n.trim().replace(',', "")))
        .and_then(|n| n.parse().ok())
        .with_context(|| format!("callgrind's summary for {exact} has no instruction count"))
}
