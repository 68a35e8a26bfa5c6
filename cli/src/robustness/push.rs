//! `biped robustness push`: the largest horizontal impulse survived at each phase of the step.

use super::units::{Computed, JoinedUnits, RunSplit, compute_units, report_shard};
use super::{Analysis, GaitSource, write_json};
use crate::report::{Formats, PushPoint, push_figure, save_figure};
use anyhow::{Context, Result, bail};
use biped::push_point::PushPoint as PushedAt;
use biped::robustness::push_verdict_record;
use biped_runtime::robustness::{BasinConfig, FixedPoint, PushLimit, push_limits};
use biped_runtime::{Controller, Robot};
use nalgebra::SVector;
use serde_json::{Value, json};
use std::io::Write;
use std::path::Path;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `biped robustness push`.
#[derive(clap::Args)]
pub(crate) struct PushArgs {
    #[command(flatten)]
    source: GaitSource,
    /// Phases pushed: this many, evenly spaced in [0, 1) (fractions of the nominal step's
    /// duration).
    #[arg(long, default_value_t = 20)]
    phases: usize,
    /// Where the impulse acts: `hip` (the centre of mass for a model that names no hip), `com`
    /// (the whole robot's centre of mass) or `torso` (the centre of mass of the bodies on
    /// neither leg).
    #[arg(long, default_value = "hip")]
    at: String,
    /// Steps after the pushed one within which the robot must converge back to the gait.
    #[arg(long, default_value_t = 20)]
    steps: usize,
    /// Converged within this fraction of `1 + |x*|` of the fixed point.
    #[arg(long, default_value_t = 1e-3)]
    tolerance: f64,
    /// The largest impulse tried (N s); by default the robot's mass times 2 m/s.
    #[arg(long)]
    max_impulse: Option<f64>,
    /// The phases and directions are the work units: unit `2k` pushes forward at phase `k`,
    /// `2k + 1` backward.
    #[command(flatten)]
    split: RunSplit,
    /// The folder to write `push.units.jsonl` (every phase and direction, as computed),
    /// `push.png` (and `.svg`) and `push.json` into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// The figure's formats.
    #[command(flatten)]
    format: Formats,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &PushArgs, out: &mut dyn Write) -> Result<()> {
    let resolved = args.source.resolve()?;
    if !(1..=1000).contains(&args.phases) {
        bail!("--phases must lie in 1..=1000, got {}", args.phases);
    }
    super::check_walk(args.steps, args.tolerance)?;
    let point = PushedAt::parse(&args.at, &resolved.model, &resolved.parameters).map_err(|e| anyhow::anyhow!("--at: {e}"))?;
    if let Some(max) = args.max_impulse
        && !(max > 0.0 && max.is_finite())
    {
        bail!("--max-impulse must be a positive number of N s, got {max}");
    }
    let phases: Vec<f64> = (0..args.phases).map(|k| k as f64 / args.phases as f64).collect();
    let mut recovery = BasinConfig { steps: args.steps, tolerance: args.tolerance, ..BasinConfig::default() };
    recovery.simulation = args.source.simulation(recovery.simulation);
    let mut header = args.source.header(&resolved, "push")?;
    header["point"] = point.name().into();
    header["phases"] = json!(phases);
    header["recovery_steps"] = args.steps.into();
    header["tolerance"] = args.tolerance.into();
    let path = args.out.join(UNITS_FILE);
    let search = Search { phases, point, recovery, max_impulse: args.max_impulse, header, split: args.split, path };
    let clock = Instant::now();
    let computed = args.source.run(&resolved, recovery.simulation, search)?;
    let seconds = clock.elapsed().as_secs_f64();
    if report_shard(args.split, computed, &args.out.join(UNITS_FILE), args.json, json!({ "seconds": seconds }), out)? {
        return Ok(());
    }
    let mut summary = finish(&[args.out.join(UNITS_FILE)], &args.out, args.format)?;
    summary["seconds"] = seconds.into();
    summary["resumed_units"] = computed.resumed.into();
    if args.json {
        summary["out"] = json!(args.out);
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        print_summary(&summary, out)?;
        writeln!(out, "{seconds:.2} s; wrote them into {}", args.out.display())?;
    }
    Ok(())
}

/// The result file of a push search: one unit per phase and direction.
pub(crate) const UNITS_FILE: &str = "push.units.jsonl";

/// Reads a whole push search from `files` and writes `push.png`, `push.json` (and the joined
/// result file, when there are shards) into `out`; returns the summary.
pub(crate) fn finish(files: &[PathBuf], out: &Path, formats: Formats) -> Result<Value> {
    let (header, mut units) = JoinedUnits::open(files, out, UNITS_FILE, "push")?;
    let (mut forward, mut backward, mut points) = (Vec::new(), Vec::new(), Vec::new());
    let mut trials = 0;
    while let Some(mut unit) = units.next_unit()? {
        let direction = unit["direction"].as_f64().context("a push without its direction")?;
        let (phase, survived) = (number(&unit["phase"])?, number(&unit["survived"])?);
        let lost = matches!(unit["failed"]["kind"].as_str(), Some("lift_off" | "slip"));
        points.push(PushPoint { phase, direction, survived, foot_lost: lost });
        trials += unit["trials"].as_u64().unwrap_or(0);
        if let Value::Object(fields) = &mut unit {
            fields.remove("unit");
            fields.remove("direction");
        }
        if direction > 0.0 { forward.push(unit) } else { backward.push(unit) }
    }
    units.close()?;
    let name = |key: &str| header[key].as_str().unwrap_or("?").to_owned();
    let title = format!("{} on slope {} rad, pushed at the {}", name("model"), header["slope"], name("point"));
    let mut files = save_figure(out, "push", &push_figure(&points, &title)?, formats)?;
    files.extend(["push.json".to_owned(), UNITS_FILE.to_owned()]);
    let weakest = |list: &[Value]| {
        list.iter()
            .filter_map(|l| Some((l["survived"].as_f64()?, l["phase"].as_f64()?)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(impulse, phase)| json!({ "impulse": impulse, "phase": phase }))
    };
    let summary = json!({
        "model": header["model"],
        "slope": header["slope"],
        "point": header["point"],
        "phases": header["phases"],
        "step_duration": header["step_duration"],
        "recovery_steps": header["recovery_steps"],
        "tolerance": header["tolerance"],
        "max_impulse": header["max_impulse"],
        "resolution": header["resolution"],
        "weakest_forward": weakest(&forward),
        "weakest_backward": weakest(&backward),
        "forward": forward,
        "backward": backward,
        "trials": trials,
        "files": files,
    });
    write_json(out, "push.json", &summary)?;
    Ok(summary)
}

/// The table of a push search's summary.
pub(crate) fn print_summary(summary: &Value, out: &mut dyn Write) -> Result<()> {
    let phases = summary["phases"].as_array().map_or(0, Vec::len);
    writeln!(
        out,
        "pushes at the {} of {} on slope {} rad, {phases} phases of a {:.3} s step:",
        summary["point"].as_str().unwrap_or("?"),
        summary["model"].as_str().unwrap_or("?"),
        summary["slope"],
        summary["step_duration"].as_f64().unwrap_or(f64::NAN)
    )?;
    writeln!(out, "{:>7} {:>14} {:>16} {:>14} {:>16}", "phase", "forward (N s)", "fails by", "backward (N s)", "fails by")?;
    let rows = |key: &str| summary[key].as_array().cloned().unwrap_or_default();
    let how = |l: &Value| l["failed"]["kind"].as_str().unwrap_or("(none up to max)").to_owned();
    for (f, b) in rows("forward").iter().zip(&rows("backward")) {
        let impulse = |l: &Value| l["survived"].as_f64().unwrap_or(f64::NAN);
        writeln!(
            out,
            "{:>7.3} {:>14.4} {:>16} {:>14.4} {:>16}",
            f["phase"].as_f64().unwrap_or(f64::NAN),
            impulse(f),
            how(f),
            impulse(b),
            how(b)
        )?;
    }
    writeln!(out, "{} trials", summary["trials"])?;
    Ok(())
}

fn number(value: &Value) -> Result<f64> {
    value.as_f64().context("a push without its numbers")
}

struct Search {
    phases: Vec<f64>,
    point: PushedAt,
    recovery: BasinConfig,
    max_impulse: Option<f64>,
    /// The result file's header, without what the search finds out (step duration, impulses).
    header: Value,
    split: RunSplit,
    path: PathBuf,
}

impl Analysis for Search {
    type Output = Result<Computed>;

    fn run<R: Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Self::Output {
        let (config, setup) = biped::robustness::push_search(robot, controller, fixed, &self.phases, self.recovery, self.max_impulse)?;
        let mut header = self.header;
        header["step_duration"] = setup.step_duration.into();
        header["max_impulse"] = config.max_impulse.into();
        header["resolution"] = config.resolution.into();
        let jacobian = |q: &SVector<f64, N>| self.point.jacobian(robot, q);
        compute_units(&self.path, &header, self.split, 2 * self.phases.len(), ("push recovery", "phases and directions"), |units| {
            Ok(push_limits(robot, controller, fixed, &setup, &jacobian, &config, units).iter().map(limit_json).collect())
        })
    }
}

fn limit_json(limit: &PushLimit) -> Value {
    let failed = limit.failed.as_ref().map(|(impulse, verdict)| {
        let mut how = push_verdict_record(verdict);
        how["impulse"] = (*impulse).into();
        how
    });
    json!({ "phase": limit.phase, "direction": limit.direction, "survived": limit.survived, "failed": failed, "trials": limit.trials })
}
