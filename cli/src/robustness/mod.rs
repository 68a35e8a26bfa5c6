//! `biped robustness`: how large a disturbance a gait survives, beyond what its eigenvalues
//! say. Every analysis runs for an HZD gait (any model) or for the passive gait on a slope.

mod basin;
mod merge;
mod model_error;
mod push;
mod rough;
mod sensitivity;
mod units;

use crate::gains_arg::GainArgs;
use crate::numbers::{parse_assignment, parse_slope};
use crate::report::{Formats, PageFigure};
use anyhow::{Context, Result, bail};
pub(crate) use biped::walker::Analysis;
use biped::walker::Walker;
use biped::{GaitFile, Model};
use biped_runtime::SimConfig;
use biped_runtime::hzd::Gains;
use serde_json::{Value, json};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `biped robustness`.
#[derive(clap::Args)]
pub(crate) struct RobustnessArgs {
    #[command(subcommand)]
    command: RobustnessCommand,
}

#[derive(clap::Subcommand)]
enum RobustnessCommand {
    /// A 2-D slice of the basin of attraction through the gait's fixed point: every start
    /// walked until it converges, fails or runs out of steps; a heat map, CSV and JSON.
    Basin(basin::BasinArgs),
    /// The largest horizontal impulse, forward and backward, that the gait survives at each
    /// phase of its step; a figure and JSON.
    Push(push::PushArgs),
    /// Walks on random rough ground (step heights N(0, sigma^2)) until the first fall: the
    /// mean first passage time against sigma, with confidence intervals; a figure and JSON.
    Mfpt(rough::MfptArgs),
    /// Walks a plant whose parameters are drawn around the nominal ones while the controller
    /// keeps the nominal model: the success rate.
    ModelError(model_error::ModelErrorArgs),
    /// The gait sensitivity norm (the step time's and length's response to a change of the
    /// ground's height, Hobbelen and Wisse) beside the largest eigenvalue and, with --sigma,
    /// the mean first passage time, for several controller gains: which predicts robustness.
    Sensitivity(sensitivity::SensitivityArgs),
    /// Joins the result files of a run computed in shards (`--shard i/n`: a basin, pushes,
    /// rough-ground walks or plants) into the whole run's outputs, identical to an unsplit run's.
    Merge(merge::MergeArgs),
}

pub(crate) fn run(args: &RobustnessArgs, out: &mut dyn Write) -> Result<()> {
    match &args.command {
        RobustnessCommand::Basin(a) => basin::run(a, out),
        RobustnessCommand::Push(a) => push::run(a, out),
        RobustnessCommand::Mfpt(a) => rough::run(a, out),
        RobustnessCommand::ModelError(a) => model_error::run(a, out),
        RobustnessCommand::Merge(a) => merge::run(a, out),
        RobustnessCommand::Sensitivity(a) => sensitivity::run(a, out),
    }
}

/// The robustness of a walked gait, for `biped walk --robustness`: a 40x40 basin slice, pushes
/// at the hip at 10 phases and rough-ground walks at three sigmas, run as the `biped robustness`
/// commands would run them (`gait` and `walk` hold the gait's arguments: `--model`, `--gait`,
/// `--slope`, gains, `--mu`, `--param`) into `dir`, the figures in `formats`. Returns each
/// command's summary by name and the figures.
pub(crate) fn walk_report(walk: &[String], dir: &Path, formats: Formats) -> Result<(Value, Vec<PageFigure>)> {
    #[derive(clap::Parser)]
    struct Command {
        #[command(subcommand)]
        command: RobustnessCommand,
    }
    let runs: [(&str, &[&str], &str); 3] = [
        ("basin", &["--grid", "40x40", "--steps", "30"], "basin.png"),
        ("push", &["--phases", "10"], "push.png"),
        ("mfpt", &["--sigma", "0.002,0.005,0.01,0.02", "--trials", "20", "--max-steps", "200"], "mfpt.png"),
    ];
    let mut summaries = serde_json::Map::new();
    let mut figures = Vec::new();
    let folder = dir.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    for (analysis, options, png) in runs {
        let out = dir.join(analysis);
        let mut argv: Vec<std::ffi::OsString> = vec!["robustness".into(), analysis.into()];
        argv.extend(walk.iter().map(Into::into));
        argv.extend(options.iter().map(Into::into));
        argv.extend(["--json".into(), "--out".into(), out.clone().into_os_string()]);
        if formats.svg {
            argv.extend(["--format".into(), "png,svg".into()]);
        }
        let command = <Command as clap::Parser>::try_parse_from(argv)?;
        let mut printed = Vec::new();
        run(&RobustnessArgs { command: command.command }, &mut printed)?;
        let summary: Value = serde_json::from_slice(&printed)?;
        let bytes = std::fs::read(out.join(png)).with_context(|| format!("reading {}", out.join(png).display()))?;
        let caption = walk_caption(analysis, &summary);
        figures.push(PageFigure { file: format!("{folder}/{analysis}/{png}"), caption, bytes });
        summaries.insert(analysis.to_owned(), summary);
    }
    Ok((Value::Object(summaries), figures))
}

/// The caption of one robustness figure on the walk's page.
fn walk_caption(analysis: &str, summary: &Value) -> String {
    let number = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    match analysis {
        "basin" => format!(
            "Basin of attraction, a slice of the post-impact section through the fixed point ({} against {}): {:.1} % of the starts converge.",
            summary["axes"][0].as_str().unwrap_or("?"),
            summary["axes"][1].as_str().unwrap_or("?"),
            100.0 * number(&summary["fraction"])
        ),
        "push" => format!(
            "The largest horizontal push at the hip survived at each phase of the step; weakest forward {:.2} N s, backward {:.2} N s.",
            number(&summary["weakest_forward"]["impulse"]),
            number(&summary["weakest_backward"]["impulse"])
        ),
        _ => {
            let rows = summary["estimates"].as_array().cloned().unwrap_or_default();
            let listed: Vec<String> =
                rows.iter().map(|r| format!("{:.1} steps at sigma {} m", number(&r["mfpt"]), number(&r["sigma"]))).collect();
            format!("Mean first passage time on rough ground (capped at the walks' limit): {}.", listed.join(", "))
        }
    }
}

/// The gait whose robustness is measured: an HZD gait from its file, or the passive gait of a
/// model on a slope.
#[derive(clap::Args)]
pub(crate) struct GaitSource {
    /// A built-in robot or a path to a model file.
    #[arg(long, default_value = "three_link")]
    model: String,
    /// The HZD gait (a gait file).
    #[arg(long, conflicts_with = "passive")]
    gait: Option<PathBuf>,
    /// The passive gait on --slope instead (motors off).
    #[arg(long)]
    pub(crate) passive: bool,
    /// Ground slope (rad, positive downhill); the gait file's by default, else 0.
    #[arg(long, value_parser = parse_slope, allow_hyphen_values = true)]
    slope: Option<f64>,
    #[command(flatten)]
    pub(crate) gains: GainArgs,
    /// Friction coefficient of the ground (impacts and pushes).
    #[arg(long, default_value_t = biped_runtime::DEFAULT_FRICTION)]
    mu: f64,
    /// The largest torque a motor can give (N m): a walk whose controller asks more fails
    /// (`torque_limit`); no limit by default.
    #[arg(long, allow_hyphen_values = true)]
    torque_limit: Option<f64>,
    /// Override a parameter, as name=value; may be repeated.
    #[arg(long = "param", value_parser = parse_assignment)]
    params: Vec<(String, f64)>,
}

/// A resolved source: the model, its parameters and slope.
pub(crate) struct Resolved {
    pub(crate) model: Model,
    pub(crate) parameters: Vec<f64>,
    pub(crate) slope: f64,
    gait: Option<GaitFile>,
}

impl GaitSource {
    /// The model, parameters, slope and gait file, checked.
    pub(crate) fn resolve(&self) -> Result<Resolved> {
        if !(self.mu > 0.0 && self.mu.is_finite()) {
            bail!("--mu must be a positive friction coefficient, got {}", self.mu);
        }
        if let Some(limit) = self.torque_limit
            && !(limit > 0.0 && limit.is_finite())
        {
            bail!("--torque-limit must be a positive number of N m, got {limit}");
        }
        let model = Model::resolve(&self.model)?;
        let parameters = model.parameters(&self.params)?;
        match (&self.gait, self.passive) {
            (Some(path), _) => {
                model.require_hzd()?;
                let file = GaitFile::read(path)?;
                file.check_model(model.name())?;
                let slope = file.slope_or(self.slope);
                Ok(Resolved { model, parameters, slope, gait: Some(file) })
            }
            (None, true) => {
                let slope = self.slope.context("--passive needs --slope (a downhill slope, rad)")?;
                Ok(Resolved { model, parameters, slope, gait: None })
            }
            (None, false) => bail!("give --gait FILE for an HZD gait, or --passive --slope S for the passive one"),
        }
    }

    /// The first keys of a run's result file: what was analyzed (the analysis, the model, its
    /// parameters and slope, the gait and its controller's gains, the ground's friction), so
    /// that shards and resumed runs of another run are told apart.
    pub(crate) fn header(&self, resolved: &Resolved, analysis: &str) -> Result<Value> {
        let gains = self.gains_for(resolved)?;
        Ok(json!({
            "analysis": analysis,
            "model": resolved.model.name(),
            "slope": resolved.slope,
            "parameters": resolved.parameters,
            "hzd": resolved.gait.is_some(),
            "gait": resolved.gait.as_ref().map(serde_json::to_value).transpose()?,
            "gains": if resolved.gait.is_some() { json!({ "kp": gains.kp, "kd": gains.kd }) } else { Value::Null },
            "mu": self.mu,
            "torque_limit": self.torque_limit,
        }))
    }

    /// `base` with the ground's friction and the motors' torque limit asked for.
    pub(crate) fn simulation(&self, base: SimConfig) -> SimConfig {
        SimConfig { friction: self.mu, torque_limit: self.torque_limit, ..base }
    }

    /// Runs `analysis` on the resolved gait with the walking settings `simulation`.
    pub(crate) fn run<T, A: Analysis<Output = Result<T>>>(&self, resolved: &Resolved, simulation: SimConfig, analysis: A) -> Result<T> {
        self.run_with_gains(resolved, self.gains_for(resolved)?, simulation, analysis)
    }

    /// The gains asked for, else the gait file's, else the default.
    pub(crate) fn gains_for(&self, resolved: &Resolved) -> Result<Gains> {
        match &resolved.gait {
            Some(file) => self.gains.gains_for(file),
            None => self.gains.gains(),
        }
    }

    /// [`Self::run`] with the HZD controller's gains `gains`.
    pub(crate) fn run_with_gains<T, A: Analysis<Output = Result<T>>>(
        &self,
        resolved: &Resolved,
        gains: Gains,
        simulation: SimConfig,
        analysis: A,
    ) -> Result<T> {
        let simulation = self.simulation(simulation);
        let walker = match &resolved.gait {
            Some(gait) => Walker::Hzd { gait, gains },
            None => Walker::Passive,
        };
        resolved.model.analyze_walker(&resolved.parameters, resolved.slope, walker, &simulation, analysis)?
    }
}

/// The cores the work units are shared among.
pub(crate) fn cores() -> f64 {
    std::thread::available_parallelism().map_or(1, usize::from) as f64
}

/// Writes `bytes` to `dir/name`, creating `dir`.
fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join(name);
    std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Writes `value` as pretty JSON to `dir/name`.
pub(crate) fn write_json(dir: &Path, name: &str, value: &Value) -> Result<()> {
    write_file(dir, name, (serde_json::to_string_pretty(value)? + "\n").as_bytes())
}

/// `a,b,c` as numbers, each checked by `valid` (named `what` in the message).
pub(crate) fn parse_list(text: &str, what: &str, valid: impl Fn(f64) -> bool) -> Result<Vec<f64>> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>().with_context(|| format!("{what}: `{v}` is not a number")))
        .collect::<Result<_>>()?;
    if let Some(bad) = values.iter().find(|v| !valid(**v)) {
        bail!("{what}: {bad} is out of range");
    }
    Ok(values)
}

/// Refuses a step count past 1..=[`basin::MAX_STEPS`] or a convergence tolerance outside (0, 1).
pub(crate) fn check_walk(steps: usize, tolerance: f64) -> Result<()> {
    if !(1..=basin::MAX_STEPS).contains(&steps) {
        bail!("--steps must lie in 1..={}, got {steps}", basin::MAX_STEPS);
    }
    if !(tolerance > 0.0 && tolerance < 1.0) {
        bail!("--tolerance must lie in (0, 1), got {tolerance}");
    }
    Ok(())
}

/// Walks on rough ground: how many, how long, from which seed.
#[derive(clap::Args)]
pub(crate) struct WalkArgs {
    /// Walks (per sigma).
    #[arg(long, default_value_t = 100)]
    pub(crate) trials: usize,
    /// Steps per walk at most.
    #[arg(long, default_value_t = 1000)]
    pub(crate) max_steps: usize,
    /// Seed of the terrains (trial k's terrain is the same at every sigma, scaled).
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
}

impl WalkArgs {
    /// Refuses counts past a million.
    pub(crate) fn check(&self) -> Result<()> {
        if !(1..=1_000_000).contains(&self.trials) || !(1..=1_000_000).contains(&self.max_steps) {
            bail!("--trials and --max-steps must lie in 1..=1000000, got {} and {}", self.trials, self.max_steps);
        }
        Ok(())
    }
}
