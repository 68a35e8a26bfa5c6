//! `biped robustness mfpt`: walks on random rough ground until the first fall.

use super::units::{Computed, JoinedUnits, RunSplit, compute_units, report_shard};
use super::{Analysis, GaitSource, WalkArgs, parse_list, write_json};
use crate::report::{Formats, PassagePoint, mfpt_figure, save_figure};
use anyhow::{Context, Result, bail};
use biped::simulation::outcome_record as outcome_json;
use biped_runtime::robustness::{FixedPoint, estimate_passage, first_passages};
use biped_runtime::{Controller, Outcome, Robot, SimConfig};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `biped robustness mfpt`.
#[derive(clap::Args)]
pub(crate) struct MfptArgs {
    #[command(flatten)]
    source: GaitSource,
    /// Standard deviations of the step heights (m), as `0.002,0.005,0.01`.
    #[arg(long, default_value = "0.001,0.002,0.005,0.01,0.02", allow_hyphen_values = true)]
    sigma: String,
    #[command(flatten)]
    walks: WalkArgs,
    /// The walks are the work units: unit `s * trials + k` is trial `k` at sigma `s`.
    #[command(flatten)]
    split: RunSplit,
    /// The folder to write `mfpt.units.jsonl` (every walk, as it ends), `mfpt.png` (and
    /// `.svg`) and `mfpt.json` into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// The figure's formats.
    #[command(flatten)]
    format: Formats,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &MfptArgs, out: &mut dyn Write) -> Result<()> {
    let resolved = args.source.resolve()?;
    let sigmas = parse_list(&args.sigma, "--sigma (m, >= 0)", |s| s >= 0.0 && s.is_finite())?;
    args.walks.check()?;
    let (trials, max_steps, seed) = (args.walks.trials, args.walks.max_steps, args.walks.seed);
    let simulation = args.source.simulation(biped_runtime::robustness::BasinConfig::default().simulation);
    let mut header = args.source.header(&resolved, "mfpt")?;
    header["sigmas"] = json!(sigmas);
    header["trials"] = trials.into();
    header["max_steps"] = max_steps.into();
    header["seed"] = seed.into();
    let path = args.out.join(UNITS_FILE);
    let walks = Walks { sigmas, trials, seed, max_steps, simulation, header, split: args.split, path: path.clone() };
    let clock = Instant::now();
    let computed = args.source.run(&resolved, simulation, walks)?;
    let seconds = clock.elapsed().as_secs_f64();
    if report_shard(args.split, computed, &path, args.json, json!({ "seconds": seconds }), out)? {
        return Ok(());
    }
    let mut summary = finish(&[path], &args.out, args.format)?;
    let walked = summary["steps_walked"].as_f64().unwrap_or(0.0);
    summary["seconds"] = seconds.into();
    let rate = walked / seconds.max(1e-9);
    summary["steps_per_second"] = rate.into();
    summary["steps_per_second_per_core"] = (rate / super::cores()).into();
    summary["resumed_units"] = computed.resumed.into();
    if args.json {
        if let Some(rows) = summary["estimates"].as_array_mut() {
            rows.iter_mut().for_each(|r| r["steps"] = Value::Null);
        }
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        print_summary(&summary, out)?;
        writeln!(out, "{seconds:.2} s ({rate:.0} steps/s, {:.0} per core); wrote them into {}", rate / super::cores(), args.out.display())?;
    }
    Ok(())
}

/// The result file of rough-ground walks: one unit per sigma and trial (`s * trials + k`).
pub(crate) const UNITS_FILE: &str = "mfpt.units.jsonl";

/// Reads every walk of a run from `files` and writes `mfpt.png`, `mfpt.json` (and the joined
/// result file, when there are shards) into `out`; returns the summary.
pub(crate) fn finish(files: &[PathBuf], out: &Path, formats: Formats) -> Result<Value> {
    let (header, mut units) = JoinedUnits::open(files, out, UNITS_FILE, "mfpt")?;
    let sigmas: Vec<f64> = header["sigmas"].as_array().into_iter().flatten().filter_map(Value::as_f64).collect();
    let count = |key: &str| header[key].as_u64().map(|v| v as usize).with_context(|| format!("the header has no `{key}`"));
    let (trials, max_steps) = (count("trials")?, count("max_steps")?);
    let (mut rows, mut points, mut steps_walked) = (Vec::new(), Vec::new(), 0usize);
    for &sigma in &sigmas {
        let mut walks = Vec::with_capacity(trials);
        let mut failures: BTreeMap<String, usize> = BTreeMap::new();
        for _ in 0..trials {
            let unit = units.next_unit()?.context("the result files end early")?;
            let steps = unit["steps"].as_u64().context("a walk without its steps")? as usize;
            let fell = unit["failure"].as_str();
            if let Some(kind) = fell {
                *failures.entry(kind.to_owned()).or_default() += 1;
            }
            walks.push((steps, fell.is_some()));
        }
        let estimate = estimate_passage(&walks, max_steps);
        steps_walked += walks.iter().map(|&(steps, fell)| steps + usize::from(fell)).sum::<usize>();
        let finite = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
        rows.push(json!({
            "sigma": sigma,
            "trials": estimate.trials,
            "failures": estimate.failures,
            "failures_by_kind": failures,
            "mfpt": estimate.mean_steps,
            "mfpt_interval": [estimate.mean_interval.0, estimate.mean_interval.1],
            "mfpt_memoryless": finite(estimate.memoryless),
            "mfpt_memoryless_interval": [finite(estimate.memoryless_interval.0), finite(estimate.memoryless_interval.1)],
            "steps": walks.iter().map(|w| w.0).collect::<Vec<_>>(),
        }));
        points.push(PassagePoint {
            sigma,
            mean: (estimate.mean_steps, estimate.mean_interval.0, estimate.mean_interval.1),
            memoryless: (estimate.memoryless, estimate.memoryless_interval.0, estimate.memoryless_interval.1),
        });
    }
    if units.next_unit()?.is_some() {
        bail!("the result files hold more walks than the run's {} sigmas of {trials}", sigmas.len());
    }
    units.close()?;
    let model = header["model"].as_str().unwrap_or("?");
    let figure = mfpt_figure(&points, max_steps, &format!("{model} on slope {} rad, {trials} walks per sigma", header["slope"]))?;
    let mut files = save_figure(out, "mfpt", &figure, formats)?;
    files.extend(["mfpt.json".to_owned(), UNITS_FILE.to_owned()]);
    let summary = json!({
        "model": model,
        "slope": header["slope"],
        "seed": header["seed"],
        "trials": trials,
        "max_steps": max_steps,
        "estimates": rows,
        "estimator": "mfpt: the mean of the steps walked, each walk capped at max_steps (the MFPT when every walk falls, a lower bound otherwise), 95 % normal interval; mfpt_memoryless: steps at risk over falls (a constant fall rate per step), exact Poisson 95 % interval",
        "steps_walked": steps_walked,
        "files": files,
    });
    write_json(out, "mfpt.json", &summary)?;
    Ok(summary)
}

/// The table of a rough-ground run's summary.
pub(crate) fn print_summary(summary: &Value, out: &mut dyn Write) -> Result<()> {
    writeln!(
        out,
        "{} on rough ground (slope {} rad), {} walks of up to {} steps per sigma, seed {}:",
        summary["model"].as_str().unwrap_or("?"),
        summary["slope"],
        summary["trials"],
        summary["max_steps"],
        summary["seed"]
    )?;
    writeln!(out, "{:>9} {:>8} {:>12} {:>22} {:>14}", "sigma (m)", "falls", "mfpt", "95 % interval", "memoryless")?;
    let number = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    for row in summary["estimates"].as_array().into_iter().flatten() {
        let memoryless = row["mfpt_memoryless"].as_f64().map_or("no fall".into(), |m| format!("{m:.4e}"));
        writeln!(
            out,
            "{:>9} {:>8} {:>12.1} {:>22} {:>14}",
            number(&row["sigma"]),
            row["failures"],
            number(&row["mfpt"]),
            format!("[{:.1}, {:.1}]", number(&row["mfpt_interval"][0]), number(&row["mfpt_interval"][1])),
            memoryless
        )?;
    }
    writeln!(out, "{} steps walked", summary["steps_walked"])?;
    Ok(())
}

struct Walks {
    sigmas: Vec<f64>,
    trials: usize,
    seed: u64,
    max_steps: usize,
    simulation: SimConfig,
    header: Value,
    split: RunSplit,
    path: PathBuf,
}

impl Analysis for Walks {
    type Output = Result<Computed>;

    fn run<R: Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Self::Output {
        let total = self.sigmas.len() * self.trials;
        compute_units(&self.path, &self.header, self.split, total, ("rough ground", "walks"), |units| {
            let mut results = Vec::with_capacity(units.len());
            // The chunk's units, sigma by sigma (units run sigma-major).
            for same_sigma in units.chunk_by(|a, b| a / self.trials == b / self.trials) {
                let sigma = self.sigmas[same_sigma[0] / self.trials];
                let trials: Vec<usize> = same_sigma.iter().map(|u| u % self.trials).collect();
                for walk in first_passages(robot, controller, fixed, sigma, &trials, self.seed, self.max_steps, &self.simulation)? {
                    results.push(json!({
                        "sigma": sigma,
                        "trial": walk.trial,
                        "steps": walk.steps,
                        "failure": walk.failure.as_ref().map(Outcome::kind),
                        "outcome": walk.failure.as_ref().map(outcome_json),
                    }));
                }
            }
            Ok(results)
        })
    }
}
