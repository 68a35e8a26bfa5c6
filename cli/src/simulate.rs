//! `biped simulate`: the hybrid system from a state, with per-step records and energies.

use crate::gains_arg::GainArgs;
use crate::numbers::{Numbers, parse_assignment, parse_list};
use anyhow::{Context, Result, bail};
use biped::GaitFile;
use biped::Model;
use biped::simulation::{self, Control, Request, Trajectory};
use biped_runtime::SimConfig;
use biped_runtime::simulate::{Change, Perturbation};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `biped simulate`.
#[derive(clap::Args)]
pub(crate) struct SimulateArgs {
    /// A built-in robot or a path to a model file.
    #[arg(long, default_value = "three_link")]
    model: String,
    /// Initial coordinates, comma-separated (rad); with --gait the fixed point is the default.
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    q: Option<Numbers>,
    /// Initial velocities, comma-separated (rad/s); zero when omitted.
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    dq: Option<Numbers>,
    /// Time limit (s); 10 s passive, 60 s with a gait.
    #[arg(long, allow_hyphen_values = true)]
    duration: Option<f64>,
    /// Stop after this many impacts.
    #[arg(long, default_value_t = 100)]
    steps: usize,
    /// No torques: the passive robot.
    #[arg(long, conflicts_with = "gait")]
    passive: bool,
    /// Walk this gait under the HZD controller, from its periodic orbit.
    #[arg(long)]
    gait: Option<PathBuf>,
    /// Perturb the start, as `dq1=+10%,q3=-0.02` (relative with %, else an offset).
    #[arg(long, requires = "gait", allow_hyphen_values = true)]
    perturb: Option<String>,
    #[command(flatten)]
    gains: GainArgs,
    /// Integrate the pinned swing-phase flow alone: no guard, no impacts, no fall checks.
    #[arg(long)]
    no_impacts: bool,
    /// Relative (and absolute) tolerance of the integrator.
    #[arg(long, default_value_t = 1e-10, allow_hyphen_values = true)]
    rtol: f64,
    /// Friction coefficient for the impact validity check.
    #[arg(long, default_value_t = biped_runtime::DEFAULT_FRICTION, allow_hyphen_values = true)]
    mu: f64,
    /// Override a parameter, as name=value; may be repeated.
    #[arg(long = "param", value_parser = parse_assignment)]
    params: Vec<(String, f64)>,
    /// Write the dense trajectory (every 1 ms) to this CSV file, with a header row.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Ground slope (rad; positive = downhill in the walking direction), within +-0.5; a
    /// gait file's own slope by default, else 0.
    #[arg(long, value_parser = crate::numbers::parse_slope, allow_hyphen_values = true)]
    pub(crate) slope: Option<f64>,
    /// Step heights: a list `0.01,-0.02,...` (m, level after it) or `random:sigma=0.01,seed=7`.
    #[arg(long, value_parser = crate::terrain_arg::parse_terrain, allow_hyphen_values = true)]
    pub(crate) terrain: Option<crate::terrain_arg::TerrainArg>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &SimulateArgs, out: &mut dyn Write) -> Result<()> {
    if !args.passive && args.gait.is_none() {
        bail!("give --gait FILE for the HZD-controlled robot, or --passive for the passive one");
    }
    let duration = args.duration.unwrap_or(if args.gait.is_some() { 60.0 } else { 10.0 });
    if !(duration > 0.0 && duration.is_finite()) {
        bail!("--duration must be a positive number of seconds");
    }
    if !(args.rtol > 0.0 && args.rtol < 1.0) {
        bail!("--rtol must lie in (0, 1)");
    }
    if args.mu.is_nan() || args.mu < 0.0 {
        bail!("--mu must be a non-negative friction coefficient");
    }
    let model = Model::resolve(&args.model)?;
    let start = match &args.q {
        Some(q) => {
            let dq = args.dq.as_ref().map_or_else(|| vec![0.0; q.0.len()], |d| d.0.clone());
            model.check_state("--q", &q.0)?;
            model.check_state("--dq", &dq)?;
            Some((q.0.clone(), dq))
        }
        None if args.passive => bail!("--passive needs a start state: --q (and --dq)"),
        None => None,
    };
    let control = match &args.gait {
        None => None,
        Some(path) => {
            model.require_hzd()?;
            let file = GaitFile::read(path)?;
            file.check_model(&model.spec().name)?;
            let perturbation = match &args.perturb {
                None => Vec::new(),
                Some(text) => parse_perturbation(text, &model)?,
            };
            let gains = args.gains.gains_for(&file)?;
            Some(Control { file, gains, perturbation })
        }
    };
    let parameters = model.parameters(&args.params)?;
    let mut config = if args.no_impacts {
        SimConfig::flow_only(duration)
    } else {
        SimConfig { duration, max_steps: args.steps, ..SimConfig::walking() }
    };
    config.integrator.rtol = args.rtol;
    config.integrator.atol = args.rtol;
    config.friction = args.mu;
    if args.csv.is_some() {
        let samples = (duration / 1e-3).ceil() as usize + 2;
        config = config.with_samples(1e-3, samples.min(10_000_000));
    }
    let slope = match &control {
        Some(c) => c.file.slope_or(args.slope),
        None => args.slope.unwrap_or(0.0),
    };
    let terrain = args.terrain.clone().unwrap_or_default();
    let trajectory = simulation::simulate(&model, &parameters, slope, Request { start, control, config, terrain: terrain.terrain() })?;
    if let Some(path) = &args.csv {
        let names: Vec<&str> = trajectory.coordinates.iter().map(String::as_str).collect();
        std::fs::write(path, trajectory.samples.csv(&names)).with_context(|| format!("writing {}", path.display()))?;
    }
    if args.json {
        let mut json = trajectory.record();
        json["slope"] = slope.into();
        json["terrain"] = terrain.describe();
        writeln!(out, "{}", serde_json::to_string(&json)?)?;
    } else {
        writeln!(out, "{}", trajectory_text(&trajectory))?;
    }
    Ok(())
}

/// Parses `dq1=+10%,q3=-0.02`: coordinate names for `q`, `d` + name for `dq`.
pub(crate) fn parse_perturbation(text: &str, model: &Model) -> Result<Vec<Perturbation>> {
    let mut out = Vec::new();
    for item in text.split(',') {
        let (name, value) = item.split_once('=').ok_or_else(|| anyhow::anyhow!("`{item}` is not name=value"))?;
        let (name, value) = (name.trim(), value.trim());
        let index = model.state_entry(name)?;
        let change = match value.strip_suffix('%') {
            Some(percent) => {
                Change::Relative(percent.parse::<f64>().map_err(|_| anyhow::anyhow!("`{value}` is not a percentage"))? / 100.0)
            }
            None => Change::Offset(value.parse::<f64>().map_err(|_| anyhow::anyhow!("`{value}` is not a number"))?),
        };
        out.push(Perturbation { index, change });
    }
    Ok(out)
}

fn trajectory_text(t: &Trajectory) -> String {
    let mut text = format!("{} steps; {}\n", t.steps.len(), t.outcome);
    for (i, s) in t.steps.iter().enumerate() {
        let distance = s.distance_to_fixed_point.map_or(String::new(), |d| format!(", {d:.3e} from the fixed point"));
        text += &format!(
            "step {:>3}: impact at t = {:.6} s, step length {:.4} m, impulse [{:.4}, {:.4}] N s{distance}\n",
            i + 1,
            s.t_impact,
            s.step_length,
            s.impulse[0],
            s.impulse[1]
        );
    }
    text +=
        &format!("energy {:.9} J at the start, {:.9} J at the end ({} right-hand-side evaluations)", t.energy.0, t.energy.1, t.evaluations);
    text
}
