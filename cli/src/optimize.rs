//! `biped optimize`: the energy-optimal gait at a speed, from the paper's initial guess.

use crate::gait_file::GaitFile;
use crate::model_arg::Model;
use crate::problem::Problem;
use crate::progress::Progress;
use anyhow::{Result, bail};
use biped_model::RobotVisitor;
use biped_runtime::hzd::design::{DesignedGait, GaitProblem, design_gait_observed};
use biped_runtime::hzd::{DEFAULT_NODES, Gains, Gait, VirtualConstraints, analyze_zero_dynamics};
use biped_runtime::optimize::SqpConfig;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `biped optimize`.
#[derive(clap::Args)]
pub(crate) struct OptimizeArgs {
    /// A built-in robot or a path to a model file.
    #[arg(long, default_value = "three_link")]
    model: String,
    /// The design problem (bounds, clearance, initial guess); the model's built-in one from
    /// `model/problems/` by default.
    #[arg(long)]
    problem: Option<PathBuf>,
    /// Average walking speed (m/s); the problem file's by default.
    #[arg(long)]
    speed: Option<f64>,
    /// Largest motor torque (N m); the problem file's by default.
    #[arg(long)]
    max_torque: Option<f64>,
    /// Friction coefficient; the problem file's by default.
    #[arg(long)]
    mu: Option<f64>,
    /// Largest torso lean (rad): sets both limits of the problem's bound named "torso lean".
    #[arg(long)]
    torso_lean: Option<f64>,
    /// Start from this gait file (its columns 2 and up, theta_minus, and dtheta_minus if it
    /// has one, else its orbit's) instead of the problem file's guess.
    #[arg(long)]
    init: Option<PathBuf>,
    /// Where to write the gait file (with --sweep, a folder for the gaits, `sweep.json` and
    /// `cost_vs_speed.png`).
    #[arg(long)]
    out: PathBuf,
    /// Design at every speed of `START:END:STEP` (m/s), each warm-started from its neighbour,
    /// beginning at the speed nearest --speed.
    #[arg(long, value_parser = parse_sweep)]
    sweep: Option<Sweep>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
}

/// The design problem of `model`: the problem file's (or the built-in one's), with the
/// command line's overrides.
pub(crate) fn load_problem(
    model: &Model,
    file: Option<&PathBuf>,
    speed: Option<f64>,
    max_torque: Option<f64>,
    mu: Option<f64>,
) -> Result<Problem> {
    model.require_hzd()?;
    let mut problem = match file {
        Some(path) => Problem::read(&model.spec, path)?,
        None => Problem::built_in(&model.spec)?,
    };
    let check =
        |flag: &str, v: f64| if v > 0.0 && v.is_finite() { Ok(v) } else { Err(anyhow::anyhow!("{flag} must be positive, got {v}")) };
    if let Some(v) = speed {
        problem.problem.speed = check("--speed", v)?;
    }
    if let Some(v) = max_torque {
        problem.problem.max_torque = check("--max-torque", v)?;
    }
    if let Some(v) = mu {
        problem.problem.friction = check("--mu", v)?;
    }
    Ok(problem)
}

pub(crate) fn run(args: &OptimizeArgs, out: &mut dyn Write) -> Result<()> {
    let model = Model::resolve(&args.model)?;
    let mut problem = load_problem(&model, args.problem.as_ref(), args.speed, args.max_torque, args.mu)?;
    if let Some(lean) = args.torso_lean {
        if !(lean > 0.0 && lean.is_finite()) {
            bail!("--torso-lean must be positive, got {lean}");
        }
        let Some(bound) = problem.problem.bounds.iter_mut().find(|b| b.name == "torso lean") else {
            bail!("the design problem of `{}` has no bound named \"torso lean\"", model.spec.name);
        };
        bound.lower = -lean;
        bound.upper = lean;
    }
    let parameters = model.parameters(&[])?;
    let init = match &args.init {
        None => None,
        Some(path) => {
            let file = GaitFile::read(path)?;
            file.check_model(&model.spec.name)?;
            let text = std::fs::read_to_string(path)?;
            let rate = serde_json::from_str::<Value>(&text)?.get("dtheta_minus").and_then(Value::as_f64);
            Some((file, rate))
        }
    };
    if let Some(sweep) = &args.sweep {
        return run_sweep(&model, &parameters, &problem, init.as_ref(), sweep, &args.out, args.json, out);
    }
    let speeds = vec![problem.problem.speed];
    let report = model.visit(&parameters, Optimize { problem: &problem, init: init.as_ref(), speeds })??;
    let report = report.into_iter().next().unwrap_or(Value::Null);
    if let Some(error) = report.get("error").and_then(Value::as_str) {
        bail!("{error}");
    }
    std::fs::write(&args.out, serde_json::to_string_pretty(&report)? + "\n")?;
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        writeln!(
            out,
            "cost J = {:.4} N^2 m s at {:.3} m/s: step {:.4} m, period {:.4} s, delta_zero^2 {:.4}; {} SQP iterations; wrote {}",
            report["cost"].as_f64().unwrap_or(f64::NAN),
            report["speed"].as_f64().unwrap_or(f64::NAN),
            report["step_length"].as_f64().unwrap_or(f64::NAN),
            report["period"].as_f64().unwrap_or(f64::NAN),
            report["delta_zero_sq"].as_f64().unwrap_or(f64::NAN),
            report["solver"]["iterations"],
            args.out.display()
        )?;
        writeln!(out, "{}", report["verdict"].as_str().unwrap_or("no full-order verdict"))?;
    }
    Ok(())
}

/// Speeds `start, start + step, ..., end`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Sweep(Vec<f64>);

fn parse_sweep(text: &str) -> Result<Sweep, String> {
    let parts: Vec<f64> = text
        .split(':')
        .map(|p| p.trim().parse::<f64>().map_err(|_| format!("`{p}` is not a number (expected START:END:STEP)")))
        .collect::<Result<_, _>>()?;
    let [start, end, step] = parts[..] else { return Err("expected START:END:STEP, as 0.2:1.2:0.1".into()) };
    if !(start > 0.0 && end >= start && step > 0.0 && start.is_finite() && end.is_finite()) {
        return Err("the sweep needs 0 < START <= END and STEP > 0".into());
    }
    let count = ((end - start) / step + 1e-9).floor() as usize + 1;
    if count > 1000 {
        return Err(format!("{count} speeds is too many"));
    }
    Ok(Sweep((0..count).map(|k| start + k as f64 * step).collect()))
}

/// `--sweep`: every speed, a table, `sweep.json`, one gait file per speed and the plot.
fn run_sweep(
    model: &Model,
    parameters: &[f64],
    problem: &Problem,
    init: Option<&(GaitFile, Option<f64>)>,
    sweep: &Sweep,
    dir: &std::path::Path,
    json_output: bool,
    out: &mut dyn Write,
) -> Result<()> {
    let clock = std::time::Instant::now();
    let reports = model.visit(parameters, Optimize { problem, init, speeds: sweep.0.clone() })??;
    let seconds = clock.elapsed().as_secs_f64();
    std::fs::create_dir_all(dir)?;
    let mut rows = Vec::new();
    let mut text =
        format!("{:>7} {:>12} {:>9} {:>9} {:>12} {:>12} {:>6}\n", "speed", "cost J", "step", "period", "peak torque", "delta0^2", "iters");
    for (speed, report) in sweep.0.iter().zip(&reports) {
        if let Some(error) = report.get("error").and_then(Value::as_str) {
            text += &format!("{speed:>7.3}  no gait: {error}\n");
            continue;
        }
        let file = format!("gait_{speed:.3}.json");
        std::fs::write(dir.join(&file), serde_json::to_string_pretty(report)? + "\n")?;
        let number = |k: &str| report[k].as_f64().unwrap_or(f64::NAN);
        let peak = report["peak_torque"].as_array().map_or(f64::NAN, |p| p.iter().filter_map(Value::as_f64).fold(0.0, f64::max));
        text += &format!(
            "{speed:>7.3} {:>12.4} {:>9.4} {:>9.4} {peak:>12.2} {:>12.6} {:>6}\n",
            number("cost"),
            number("step_length"),
            number("period"),
            number("delta_zero_sq"),
            report["solver"]["iterations"]
        );
        rows.push((*speed, number("cost"), number("delta_zero_sq")));
    }
    std::fs::write(dir.join("cost_vs_speed.png"), crate::report::sweep_figure(&rows)?)?;
    let summary = json!({ "speeds": sweep.0, "gaits": reports, "seconds": seconds });
    std::fs::write(dir.join("sweep.json"), serde_json::to_string_pretty(&summary)? + "\n")?;
    if json_output {
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        write!(out, "{text}")?;
        writeln!(
            out,
            "{} of {} speeds designed in {seconds:.2} s; wrote the gaits, sweep.json and cost_vs_speed.png into {}",
            rows.len(),
            sweep.0.len(),
            dir.display()
        )?;
    }
    Ok(())
}

struct Optimize<'a> {
    problem: &'a Problem,
    init: Option<&'a (GaitFile, Option<f64>)>,
    /// One design per speed; the first solved from `init`, the others warm-started.
    speeds: Vec<f64>,
}

impl RobotVisitor for Optimize<'_> {
    type Output = Result<Vec<Value>>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Result<Vec<Value>> {
        let speeds = &self.speeds;
        let target = self.problem.problem.speed;
        let anchor = (0..speeds.len()).min_by(|&a, &b| (speeds[a] - target).abs().total_cmp(&(speeds[b] - target).abs())).unwrap_or(0);
        let mut out: Vec<Value> = vec![Value::Null; speeds.len()];
        let mut progress = Progress::new("designing the gait");
        let mut solve = |k: usize, start: Start<'_, M>, progress: &mut Progress| {
            let problem = GaitProblem { speed: speeds[k], ..self.problem.problem.clone() };
            match design(robot, &problem, start, progress) {
                Ok((gait, report)) => {
                    let rate = report["dtheta_minus"].as_f64().unwrap_or(f64::NAN);
                    out[k] = report;
                    Some((gait, rate))
                }
                Err(e) => {
                    out[k] = json!({ "speed": speeds[k], "error": format!("{e:#}") });
                    None
                }
            }
        };
        let first = match self.init {
            Some(file) => Start::File(file),
            None => Start::Guess(self.problem),
        };
        let solved = solve(anchor, first, &mut progress);
        // March outwards from the anchor, each speed from its neighbour's gait (or the
        // anchor's start when the neighbour failed).
        for range in [(anchor + 1..speeds.len()).collect::<Vec<_>>(), (0..anchor).rev().collect()] {
            let mut previous = solved.clone();
            for k in range {
                let start = match &previous {
                    Some((gait, rate)) => Start::Warm(gait.clone(), *rate),
                    None => match self.init {
                        Some(file) => Start::File(file),
                        None => Start::Guess(self.problem),
                    },
                };
                previous = solve(k, start, &mut progress).or(previous);
            }
        }
        Ok(out)
    }
}

/// Where a design starts.
pub(crate) enum Start<'a, const M: usize> {
    /// The problem file's initial guess.
    Guess(&'a Problem),
    /// A gait file, with its `dtheta_minus` if it has one.
    File(&'a (GaitFile, Option<f64>)),
    /// A gait and its pre-impact phase rate (a warm start).
    Warm(Gait<M>, f64),
}

/// Designs the gait of `problem` from `start`: the gait and the gait file's JSON (the keys
/// `biped optimize` writes).
pub(crate) fn design<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    problem: &GaitProblem,
    start: Start<'_, M>,
    progress: &mut Progress,
) -> Result<(Gait<M>, Value)> {
    let (initial, rate) = match start {
        Start::Guess(p) => {
            let theta_plus = if p.theta_minus == 0.0 { 1.0 } else { 0.0 }; // impact invariance sets it
            (Gait::from_rows(&p.rows, theta_plus, p.theta_minus)?, p.dtheta_minus)
        }
        Start::Warm(gait, rate) => (gait, rate),
        Start::File((file, rate)) => {
            let gait = file.gait::<M>()?;
            let rate = match rate {
                Some(r) => *r,
                None => {
                    let zd = analyze_zero_dynamics(robot, &gait, DEFAULT_NODES)?;
                    if !zd.exists {
                        bail!("the initial gait has no periodic orbit and gives no dtheta_minus");
                    }
                    (robot.phase_row() * zd.dq_minus)[0]
                }
            };
            (gait, rate)
        }
    };
    let designed =
        design_gait_observed(robot, problem, &initial, rate, &SqpConfig::default(), &mut |stats, cost| progress.iteration(stats, cost));
    progress.finish();
    let DesignedGait { gait, dtheta_minus, cost, stats, margins: all_margins, intervals } = designed?;
    // The smallest margin of each family (over its nodes or pieces), from the fine grid.
    let mut margins: BTreeMap<String, f64> = BTreeMap::new();
    for (name, value) in all_margins {
        let family = name.split(" at node").next().and_then(|n| n.split(", piece").next()).unwrap_or(&name).to_owned();
        let entry = margins.entry(family).or_insert(f64::INFINITY);
        *entry = entry.min(value);
    }
    let zd = analyze_zero_dynamics(robot, &gait, DEFAULT_NODES)?;
    // The full-order map decides exponential stability (the same analysis as `biped analyze`).
    let (analysis, _) = crate::analyze::analysis(robot, &gait, Gains::default())?;
    let mut report = json!({
        "model": robot.name(),
        "alpha": gait.rows(),
        "theta_plus": gait.theta_plus,
        "theta_minus": gait.theta_minus,
        "dtheta_minus": dtheta_minus,
        "cost": cost,
        "speed": zd.speed,
        "step_length": zd.step_length,
        "period": zd.period,
        "delta_zero_sq": zd.delta_zero_sq,
        "stable": zd.stable,
        "peak_torque": zd.metrics(robot).map(|m| m.peak_torque.iter().copied().collect::<Vec<f64>>()),
        "fixed_point": { "q_minus": zd.q_minus.iter().collect::<Vec<_>>(), "dq_minus": zd.dq_minus.iter().collect::<Vec<_>>() },
        "constraint_margins": margins,
        "solver": {
            "iterations": stats.iterations,
            "evaluations": stats.evaluations,
            "value_evaluations": stats.value_evaluations,
            "stationarity": stats.stationarity,
            "violation": stats.violation,
            "derivatives": "exact (forward-mode dual numbers)",
            "phase_intervals": intervals,
            "margins_checked_on": format!("{} Chebyshev intervals of the phase", 16 * intervals),
        },
    });
    for key in ["poincare_eigenvalues", "spectral_radius", "exponentially_stable", "verdict", "gains"] {
        report[key] = analysis[key].clone();
    }
    Ok((gait, report))
}
