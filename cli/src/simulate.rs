//! `biped simulate`: the hybrid system from a state, with per-step records and energies.

use crate::gains_arg::GainArgs;
use crate::numbers::{Numbers, parse_assignment, parse_list};
use anyhow::{Context, Result, bail};
use biped::GaitFile;
use biped::Model;
use biped_model::RobotVisitor;
use biped_runtime::hzd::VirtualConstraints;
use biped_runtime::hzd::{DEFAULT_NODES, Gains, HzdController, analyze_zero_dynamics};
use biped_runtime::simulate::{Change, Perturbation, Sample, distance_to_fixed_point, energy, perturb, simulate_on};
use biped_runtime::{Outcome, SimConfig, ZeroTorque, impact_map};
use nalgebra::SVector;
use serde::Serialize;
use serde_json::{Value, json};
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
                Some(text) => parse_perturbation(text, &model.spec().coordinates)?,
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
    let mut report = model.visit(&parameters, slope, Run { start, control, config, terrain: &terrain })??;
    report.json["slope"] = slope.into();
    report.json["terrain"] = terrain.describe();
    if let Some(path) = &args.csv {
        std::fs::write(path, &report.csv).with_context(|| format!("writing {}", path.display()))?;
    }
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&report.json)?)?;
    } else {
        writeln!(out, "{}", report.text)?;
    }
    Ok(())
}

/// The HZD closed loop of `simulate --gait`.
struct Control {
    file: GaitFile,
    gains: Gains,
    perturbation: Vec<Perturbation>,
}

/// The entry of `[q; dq]` that `name` names: a coordinate for `q`, `d` + a coordinate for `dq`.
pub(crate) fn state_index(name: &str, coordinates: &[String]) -> Result<usize> {
    if let Some(i) = coordinates.iter().position(|c| c == name) {
        return Ok(i);
    }
    match name.strip_prefix('d').and_then(|n| coordinates.iter().position(|c| c == n)) {
        Some(i) => Ok(coordinates.len() + i),
        None => {
            let names = coordinates.iter().cloned().chain(coordinates.iter().map(|c| format!("d{c}"))).collect::<Vec<_>>();
            let hint = biped_codegen::did_you_mean(name, names.iter().map(String::as_str));
            bail!("`{name}` is neither a coordinate ({}) nor d<coordinate>{hint}", coordinates.join(", "))
        }
    }
}

/// Parses `dq1=+10%,q3=-0.02`: coordinate names for `q`, `d` + name for `dq`.
pub(crate) fn parse_perturbation(text: &str, coordinates: &[String]) -> Result<Vec<Perturbation>> {
    let mut out = Vec::new();
    for item in text.split(',') {
        let (name, value) = item.split_once('=').ok_or_else(|| anyhow::anyhow!("`{item}` is not name=value"))?;
        let (name, value) = (name.trim(), value.trim());
        let index = state_index(name, coordinates)?;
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

struct Run<'a> {
    start: Option<(Vec<f64>, Vec<f64>)>,
    control: Option<Control>,
    config: SimConfig,
    terrain: &'a crate::terrain_arg::TerrainArg,
}

struct Report {
    json: Value,
    text: String,
    csv: String,
}

/// One step in JSON.
#[derive(Serialize)]
#[allow(non_snake_case)]
struct StepJson {
    t_start: f64,
    t_impact: f64,
    x_minus: Vec<f64>,
    x_plus: Vec<f64>,
    F2: Vec<f64>,
    step_length: f64,
    step_height: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    distance_to_fixed_point: Option<f64>,
}

fn concat<const N: usize>(a: &SVector<f64, N>, b: &SVector<f64, N>) -> Vec<f64> {
    a.iter().chain(b.iter()).copied().collect()
}

pub(crate) fn outcome_json(outcome: &Outcome) -> Value {
    let t = match outcome {
        Outcome::StepLimit { .. } => None,
        Outcome::StartsInsideGround { .. } => Some(0.0),
        Outcome::TimeLimit { t }
        | Outcome::Fell { t, .. }
        | Outcome::InvalidImpact { t, .. }
        | Outcome::ImpactFailed { t, .. }
        | Outcome::NonFinite { t }
        | Outcome::ControllerFailed { t, .. }
        | Outcome::DynamicsFailed { t, .. }
        | Outcome::IntegratorStalled { t, .. }
        | Outcome::TorqueLimit { t, .. } => Some(*t),
    };
    json!({ "kind": outcome.kind(), "t": t, "message": outcome.to_string() })
}

impl RobotVisitor for Run<'_> {
    type Output = Result<Report>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Result<Report> {
        let given = self.start.as_ref().map(|(q, dq)| (SVector::<f64, N>::from_column_slice(q), SVector::<f64, N>::from_column_slice(dq)));
        let (q0, dq0, sim, fixed_point) = match &self.control {
            None => {
                let (q0, dq0) = given.expect("a passive run has a start state");
                let sim = simulate_on(robot, &ZeroTorque, &q0, &dq0, &self.config, self.terrain.terrain());
                (q0, dq0, sim, None)
            }
            Some(control) => {
                let gait = control.file.gait::<M>()?;
                let zd = analyze_zero_dynamics(robot, &gait, DEFAULT_NODES)?;
                if !zd.exists {
                    bail!("the gait has no periodic orbit (zeta does not stay positive along the step)");
                }
                let (q0, dq0) = match given {
                    Some(start) => start,
                    None => {
                        let impact = impact_map(robot, &zd.q_minus, &zd.dq_minus, f64::INFINITY)?;
                        (impact.q_plus, impact.dq_plus)
                    }
                };
                let (q0, dq0) = perturb(&q0, &dq0, &control.perturbation);
                let controller = HzdController::new(robot, &gait, control.gains);
                let sim = simulate_on(robot, &controller, &q0, &dq0, &self.config, self.terrain.terrain());
                (q0, dq0, sim, Some((zd.q_minus, zd.dq_minus)))
            }
        };
        let (q1, dq1) = biped_runtime::simulate::split(&sim.final_state);
        let (energy_start, energy_end) = (energy(robot, &q0, &dq0), energy(robot, &q1, &dq1));
        let steps: Vec<StepJson> = sim
            .steps
            .iter()
            .map(|s| StepJson {
                t_start: s.t_start,
                t_impact: s.t_impact,
                x_minus: concat(&s.q_minus, &s.dq_minus),
                x_plus: concat(&s.q_plus, &s.dq_plus),
                F2: s.impulse.iter().copied().collect(),
                step_length: s.step_length,
                step_height: s.step_height,
                distance_to_fixed_point: fixed_point.map(|(q, dq)| distance_to_fixed_point(&s.q_minus, &s.dq_minus, &q, &dq)),
            })
            .collect();
        let json = json!({
            "model": robot.name(),
            "steps": &steps,
            "outcome": outcome_json(&sim.outcome),
            "energy_start": energy_start,
            "energy_end": energy_end,
            "t_end": sim.t_end,
            "rhs_evaluations": sim.stats.evaluations,
        });
        let mut text = format!("{} steps; {}\n", sim.steps.len(), sim.outcome);
        for (i, s) in steps.iter().enumerate() {
            let distance = s.distance_to_fixed_point.map_or(String::new(), |d| format!(", {d:.3e} from the fixed point"));
            text += &format!(
                "step {:>3}: impact at t = {:.6} s, step length {:.4} m, impulse [{:.4}, {:.4}] N s{distance}\n",
                i + 1,
                s.t_impact,
                s.step_length,
                s.F2[0],
                s.F2[1]
            );
        }
        text += &format!(
            "energy {energy_start:.9} J at the start, {energy_end:.9} J at the end ({} right-hand-side evaluations)",
            sim.stats.evaluations
        );
        let csv = trajectory_csv(&robot.coordinate_names(), &sim.samples);
        Ok(Report { json, text, csv })
    }
}

/// The samples as CSV with a header row: `t, q..., dq..., u..., F_t, F_n, step`.
pub(crate) fn trajectory_csv<const N: usize, const M: usize>(names: &[&str], samples: &[Sample<N, M>]) -> String {
    let mut csv = String::from("t");
    for n in names {
        csv += &format!(",{n}");
    }
    for n in names {
        csv += &format!(",d{n}");
    }
    for i in 0..M {
        csv += &format!(",u{}", i + 1);
    }
    csv += ",F_t,F_n,step\n";
    for s in samples {
        let row: Vec<String> = std::iter::once(s.t)
            .chain(s.q.iter().copied())
            .chain(s.dq.iter().copied())
            .chain(s.u.iter().copied())
            .chain(s.ground_force.iter().copied())
            .map(|v| v.to_string())
            .collect();
        csv += &format!("{},{}\n", row.join(","), s.step);
    }
    csv
}
