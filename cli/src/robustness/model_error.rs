//! `biped robustness model-error`: the plant's parameters drawn around the nominal ones while
//! the controller keeps the nominal model.

use super::units::{JoinedUnits, RunSplit, compute_units, report_shard};
use super::{GaitSource, write_json};
use anyhow::{Result, bail};
use biped::walker::PlantWalk;
use biped_runtime::robustness::{BasinConfig, PlantTrial, draw_parameters};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `biped robustness model-error`.
#[derive(clap::Args)]
pub(crate) struct ModelErrorArgs {
    #[command(flatten)]
    source: GaitSource,
    /// Each varied parameter is the nominal value times a factor uniform in
    /// [1 - spread, 1 + spread].
    #[arg(long, default_value_t = 0.05)]
    spread: f64,
    /// The parameters varied, as `m,mh,r`; by default every one but gravity's.
    #[arg(long)]
    vary: Option<String>,
    /// Plants drawn.
    #[arg(long, default_value_t = 100)]
    trials: usize,
    /// Steps each plant must walk.
    #[arg(long, default_value_t = 50)]
    steps: usize,
    /// Seed of the draws.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Settled when its last two steps end within this fraction of `1 + |x|` of each other.
    #[arg(long, default_value_t = 1e-3)]
    tolerance: f64,
    /// The plants are the work units.
    #[command(flatten)]
    split: RunSplit,
    /// The folder to write `model_error.units.jsonl` (every plant, as it is walked) and
    /// `model_error.json` into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &ModelErrorArgs, out: &mut dyn Write) -> Result<()> {
    if args.source.passive {
        bail!("model-error needs an HZD gait (--gait): a passive walker has no controller whose model could differ from the plant");
    }
    let resolved = args.source.resolve()?;
    if !(args.spread >= 0.0 && args.spread < 1.0) {
        bail!("--spread must lie in [0, 1), got {}", args.spread);
    }
    if !(1..=100_000).contains(&args.trials) {
        bail!("--trials must lie in 1..=100000, got {}", args.trials);
    }
    super::check_walk(args.steps, args.tolerance)?;
    let spec = resolved.model.spec();
    let names: Vec<&str> = spec.parameters.iter().map(|p| p.name.as_str()).collect();
    let vary: Vec<bool> = match &args.vary {
        Some(list) => {
            let chosen: Vec<&str> = list.split(',').map(str::trim).collect();
            if let Some(bad) = chosen.iter().find(|c| !names.contains(c)) {
                bail!("--vary: `{bad}` is not a parameter of {} (it has {})", resolved.model.name(), names.join(", "));
            }
            names.iter().map(|n| chosen.contains(n)).collect()
        }
        None => {
            let gravity = resolved.model.gravity_parameters();
            (0..names.len()).map(|i| !gravity.contains(&i)).collect()
        }
    };
    let nominal = resolved.parameters.clone();
    for trial in 0..args.trials {
        let drawn = draw_parameters(&nominal, &vary, args.spread, args.seed, trial);
        spec.check_parameters(&drawn).map_err(|m| anyhow::anyhow!("plant {trial}'s parameters are not physical: {m}"))?;
    }
    let simulation = args.source.simulation(BasinConfig::default().simulation);
    let Some(file) = &resolved.gait else { bail!("model-error needs --gait") };
    let varied: Vec<&str> = names.iter().zip(&vary).filter(|(_, v)| **v).map(|(n, _)| *n).collect();
    let mut header = args.source.header(&resolved, "model_error")?;
    header["spread"] = args.spread.into();
    header["varied"] = json!(varied);
    header["trials"] = args.trials.into();
    header["steps"] = args.steps.into();
    header["seed"] = args.seed.into();
    header["tolerance"] = args.tolerance.into();
    let path = args.out.join(UNITS_FILE);
    let gains = args.source.gains_for(&resolved)?;
    let walk = PlantWalk { steps: args.steps, tolerance: args.tolerance, simulation };
    let clock = Instant::now();
    let computed = compute_units(&path, &header, args.split, args.trials, ("model error", "plants"), |units| {
        let sets: Vec<Vec<f64>> = units.iter().map(|&trial| draw_parameters(&nominal, &vary, args.spread, args.seed, trial)).collect();
        let walks = resolved.model.walk_plants(&nominal, &sets, resolved.slope, file, gains, &walk)?;
        Ok(units.iter().zip(&walks).zip(&sets).map(|((&trial, walk), values)| plant_json(trial, walk, values, &names)).collect())
    })?;
    let seconds = clock.elapsed().as_secs_f64();
    if report_shard(args.split, computed, &path, args.json, json!({ "seconds": seconds }), out)? {
        return Ok(());
    }
    let mut summary = finish(&[path], &args.out)?;
    summary["seconds"] = seconds.into();
    summary["resumed_units"] = computed.resumed.into();
    if args.json {
        summary.as_object_mut().map(|s| s.remove("plants"));
        summary["out"] = json!(args.out);
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        print_summary(&summary, out)?;
        writeln!(out, "{seconds:.2} s; wrote model_error.json into {}", args.out.display())?;
    }
    Ok(())
}

/// The result file of a model-error run: one unit per plant.
pub(crate) const UNITS_FILE: &str = "model_error.units.jsonl";

/// Reads every plant of a run from `files` and writes `model_error.json` (and the joined result
/// file, when there are shards) into `out`; returns the summary (with every plant).
pub(crate) fn finish(files: &[PathBuf], out: &Path) -> Result<Value> {
    let (header, mut units) = JoinedUnits::open(files, out, UNITS_FILE, "model_error")?;
    let (mut plants, mut walked, mut settled) = (Vec::new(), 0, 0);
    let mut failures: BTreeMap<String, usize> = BTreeMap::new();
    while let Some(mut unit) = units.next_unit()? {
        if unit["walked"] == true {
            walked += 1;
            settled += usize::from(unit["settled"] == true);
        } else {
            *failures.entry(unit["failure"]["kind"].as_str().unwrap_or("?").to_owned()).or_default() += 1;
        }
        unit.as_object_mut().map(|u| u.remove("unit"));
        plants.push(unit);
    }
    units.close()?;
    let rate = walked as f64 / plants.len().max(1) as f64;
    let (low, high) = wilson(walked, plants.len());
    let summary = json!({
        "model": header["model"],
        "slope": header["slope"],
        "spread": header["spread"],
        "varied": header["varied"],
        "trials": plants.len(),
        "steps": header["steps"],
        "seed": header["seed"],
        "success_rate": rate,
        "success_interval": [low, high],
        "walked": walked,
        "settled": settled,
        "failures": failures,
        "success_rule": "a plant succeeds when it walks every step asked for under the nominal controller; settled: its last two steps also ended within the tolerance of each other",
        "files": ["model_error.json", UNITS_FILE],
        "plants": plants,
    });
    write_json(out, "model_error.json", &summary)?;
    Ok(summary)
}

/// The line of a model-error run's summary.
pub(crate) fn print_summary(summary: &Value, out: &mut dyn Write) -> Result<()> {
    let percent = |v: &Value| 100.0 * v.as_f64().unwrap_or(f64::NAN);
    let varied: Vec<&str> = summary["varied"].as_array().into_iter().flatten().filter_map(Value::as_str).collect();
    writeln!(
        out,
        "{} with {} varied by up to +-{:.1} %: {} of {} plants walked {} steps ({:.1} %, 95 % interval [{:.1}, {:.1}] %), {} settled; failures: {}",
        summary["model"].as_str().unwrap_or("?"),
        varied.join(", "),
        percent(&summary["spread"]),
        summary["walked"],
        summary["trials"],
        summary["steps"],
        percent(&summary["success_rate"]),
        percent(&summary["success_interval"][0]),
        percent(&summary["success_interval"][1]),
        summary["settled"],
        summary["failures"]
    )?;
    Ok(())
}

/// Wilson's 95 % interval of a binomial proportion.
fn wilson(successes: usize, n: usize) -> (f64, f64) {
    let (k, n, z) = (successes as f64, n as f64, 1.96_f64);
    let p = k / n;
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

fn plant_json(unit: usize, trial: &PlantTrial, values: &[f64], names: &[&str]) -> Value {
    let parameters: serde_json::Map<String, Value> = names.iter().zip(values).map(|(n, v)| ((*n).to_owned(), json!(v))).collect();
    json!({
        "trial": unit,
        "parameters": parameters,
        "steps": trial.steps,
        "walked": trial.failure.is_none(),
        "settled": trial.settled,
        "failure": trial.failure.as_ref().map(biped::simulation::outcome_record),
    })
}
