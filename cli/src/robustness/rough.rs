//! `biped robustness mfpt`: walks on random rough ground until the first fall.

use super::{Analysis, GaitSource, WalkArgs, parse_list, write_file, write_json};
use crate::progress::Progress;
use crate::report::{PassagePoint, mfpt_figure};
use anyhow::Result;
use biped_runtime::robustness::{FirstPassage, FixedPoint, estimate_passage, first_passages};
use biped_runtime::{Controller, Robot, SimConfig};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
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
    /// The folder to write `mfpt.png` and `mfpt.json` into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &MfptArgs, out: &mut dyn Write) -> Result<()> {
    let resolved = args.source.resolve()?;
    let sigmas = parse_list(&args.sigma, "--sigma (m, >= 0)", |s| s >= 0.0 && s.is_finite())?;
    args.walks.check()?;
    let (trials, max_steps, seed) = (args.walks.trials, args.walks.max_steps, args.walks.seed);
    let mut simulation = biped_runtime::robustness::BasinConfig::default().simulation;
    simulation.friction = args.source.mu;
    let walks = Walks { sigmas: sigmas.clone(), trials, seed, max_steps, simulation };
    let clock = Instant::now();
    let passages = args.source.run(&resolved, simulation, walks)?;
    let seconds = clock.elapsed().as_secs_f64();
    let (model, slope) = (resolved.model.name(), resolved.slope);
    let mut rows = Vec::new();
    let mut points = Vec::new();
    let mut steps_walked = 0usize;
    for (sigma, walks) in sigmas.iter().zip(&passages) {
        let estimate = estimate_passage(walks, max_steps);
        steps_walked += walks.iter().map(|w| w.steps + usize::from(w.failure.is_some())).sum::<usize>();
        let mut failures: BTreeMap<&str, usize> = BTreeMap::new();
        for w in walks {
            if let Some(outcome) = &w.failure {
                *failures.entry(outcome.kind()).or_default() += 1;
            }
        }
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
            "steps": walks.iter().map(|w| w.steps).collect::<Vec<_>>(),
        }));
        points.push(PassagePoint {
            sigma: *sigma,
            mean: (estimate.mean_steps, estimate.mean_interval.0, estimate.mean_interval.1),
            memoryless: (estimate.memoryless, estimate.memoryless_interval.0, estimate.memoryless_interval.1),
        });
    }
    let png = mfpt_figure(&points, max_steps, &format!("{model} on slope {slope} rad, {} walks per sigma", trials))?;
    write_file(&args.out, "mfpt.png", &png)?;
    let mut summary = json!({
        "model": model,
        "slope": slope,
        "seed": seed,
        "trials": trials,
        "max_steps": max_steps,
        "estimates": rows,
        "estimator": "mfpt: the mean of the steps walked, each walk capped at max_steps (the MFPT when every walk falls, a lower bound otherwise), 95 % normal interval; mfpt_memoryless: steps at risk over falls (a constant fall rate per step), exact Poisson 95 % interval",
        "steps_walked": steps_walked,
        "seconds": seconds,
        "steps_per_second": steps_walked as f64 / seconds.max(1e-9),
        "files": ["mfpt.png", "mfpt.json"],
    });
    write_json(&args.out, "mfpt.json", &summary)?;
    if args.json {
        if let Some(rows) = summary["estimates"].as_array_mut() {
            rows.iter_mut().for_each(|r| r["steps"] = Value::Null);
        }
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        writeln!(
            out,
            "{model} on rough ground (slope {slope} rad), {} walks of up to {} steps per sigma, seed {}:",
            trials, max_steps, seed
        )?;
        writeln!(out, "{:>9} {:>8} {:>12} {:>22} {:>14}", "sigma (m)", "falls", "mfpt", "95 % interval", "memoryless")?;
        for (row, p) in summary["estimates"].as_array().into_iter().flatten().zip(&points) {
            writeln!(
                out,
                "{:>9} {:>8} {:>12.1} {:>22} {:>14}",
                p.sigma,
                row["failures"],
                p.mean.0,
                format!("[{:.1}, {:.1}]", p.mean.1, p.mean.2),
                if p.memoryless.0.is_finite() { format!("{:.4e}", p.memoryless.0) } else { "no fall".into() }
            )?;
        }
        writeln!(
            out,
            "{steps_walked} steps in {seconds:.2} s ({:.0} steps/s); wrote mfpt.png and mfpt.json into {}",
            steps_walked as f64 / seconds.max(1e-9),
            args.out.display()
        )?;
    }
    Ok(())
}

struct Walks {
    sigmas: Vec<f64>,
    trials: usize,
    seed: u64,
    max_steps: usize,
    simulation: SimConfig,
}

impl Analysis for Walks {
    type Output = Vec<Vec<FirstPassage>>;

    fn run<R: Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Result<Self::Output> {
        let mut progress = Progress::new("rough ground");
        let clock = Instant::now();
        let mut all = Vec::new();
        for (k, &sigma) in self.sigmas.iter().enumerate() {
            progress.count("sigmas", k, self.sigmas.len(), clock.elapsed().as_secs_f64());
            all.push(first_passages(robot, controller, fixed, sigma, 0..self.trials, self.seed, self.max_steps, &self.simulation)?);
        }
        progress.finish();
        Ok(all)
    }
}
