//! `cargo xtask bench`: the benchmark binary, built in release mode.

use anyhow::{Result, bail};
use std::process::Command;

pub(crate) fn run(json: bool, filter: Option<&str>) -> Result<()> {
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.current_dir(crate::generate::root()).args(["bench", "--quiet", "-p", "biped-tests", "--bench", "bench", "--"]);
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
