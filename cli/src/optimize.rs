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
    /// Ground slope (rad; positive = downhill in the walking direction), within +-0.5; the
    /// problem file's by default, else 0.
    #[arg(long, value_parser = crate::model_arg::parse_slope, allow_hyphen_values = true)]
    slope: Option<f64>,
    /// Design at every slope of `START:END:STEP` (rad), each warm-started from its neighbour;
    /// with --sweep, every speed at every slope: a gait library.
    #[arg(long, value_parser = parse_slope_sweep, allow_hyphen_values = true)]
    sweep_slope: Option<Sweep>,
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
    let slope = args.slope.unwrap_or(problem.slope);
    if args.sweep.is_some() || args.sweep_slope.is_some() {
        let speeds = args.sweep.as_ref().map_or_else(|| vec![problem.problem.speed], |s| s.0.clone());
        let slopes = args.sweep_slope.as_ref().map_or_else(|| vec![slope], |s| s.0.clone());
        let grid = Grid { speeds, slopes, anchor_slope: slope };
        return run_sweep(&model, &parameters, &problem, init.as_ref(), &grid, &args.out, args.json, out);
    }
    let speeds = vec![problem.problem.speed];
    let report = model.visit(&parameters, slope, Optimize { problem: &problem, init: init.as_ref(), speeds, slope })??;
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
            "cost J = {:.4} N^2 m s at {:.3} m/s on slope {slope} rad: step {:.4} m, period {:.4} s, delta_zero^2 {:.4}; {} SQP iterations; wrote {}",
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

/// Values `start, start + step, ..., end` (speeds in m/s, or slopes in rad).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Sweep(Vec<f64>);

/// `START:END:STEP` with `END >= START` and `STEP > 0`, at most 1000 values.
fn parse_range(text: &str) -> Result<Vec<f64>, String> {
    let parts: Vec<f64> = text
        .split(':')
        .map(|p| p.trim().parse::<f64>().map_err(|_| format!("`{p}` is not a number (expected START:END:STEP)")))
        .collect::<Result<_, _>>()?;
    let [start, end, step] = parts[..] else { return Err("expected START:END:STEP, as 0.2:1.2:0.1".into()) };
    if !(end >= start && step > 0.0 && start.is_finite() && end.is_finite()) {
        return Err("the sweep needs START <= END and STEP > 0".into());
    }
    let count = ((end - start) / step + 1e-9).floor() as usize + 1;
    if count > 1000 {
        return Err(format!("{count} values is too many"));
    }
    // Rounded to 12 decimals, so that 0.7 + 0.1 is the 0.8 a user typed.
    Ok((0..count).map(|k| ((start + k as f64 * step) * 1e12).round() / 1e12).collect())
}

fn parse_sweep(text: &str) -> Result<Sweep, String> {
    let speeds = parse_range(text)?;
    if speeds[0] <= 0.0 {
        return Err("the speed sweep needs 0 < START".into());
    }
    Ok(Sweep(speeds))
}

fn parse_slope_sweep(text: &str) -> Result<Sweep, String> {
    let slopes = parse_range(text)?;
    for s in &slopes {
        crate::model_arg::parse_slope(&s.to_string())?;
    }
    Ok(Sweep(slopes))
}

/// The speeds and slopes of a sweep; designs march outwards from the slope nearest
/// `anchor_slope` (and, at each slope, from the speed nearest the problem's).
struct Grid {
    speeds: Vec<f64>,
    slopes: Vec<f64>,
    anchor_slope: f64,
}

/// The order in which to visit `values`: the one nearest `anchor` first, then outwards, each
/// with the index of the neighbour it starts from.
fn marching_order(values: &[f64], anchor: f64) -> Vec<(usize, Option<usize>)> {
    let first = (0..values.len()).min_by(|&a, &b| (values[a] - anchor).abs().total_cmp(&(values[b] - anchor).abs())).unwrap_or(0);
    let mut order = vec![(first, None)];
    order.extend((first + 1..values.len()).map(|k| (k, Some(k - 1))));
    order.extend((0..first).rev().map(|k| (k, Some(k + 1))));
    order
}

/// `--sweep` and/or `--sweep-slope`: every cell designed, a table, one gait file per cell,
/// `sweep.json` (one axis) or `library.json` (both) and the figure.
fn run_sweep(
    model: &Model,
    parameters: &[f64],
    problem: &Problem,
    init: Option<&(GaitFile, Option<f64>)>,
    grid: &Grid,
    dir: &std::path::Path,
    json_output: bool,
    out: &mut dyn Write,
) -> Result<()> {
    let clock = std::time::Instant::now();
    let target = problem.problem.speed;
    let anchor_speed =
        (0..grid.speeds.len()).min_by(|&a, &b| (grid.speeds[a] - target).abs().total_cmp(&(grid.speeds[b] - target).abs())).unwrap_or(0);
    let mut reports: Vec<Vec<Value>> = vec![Vec::new(); grid.slopes.len()];
    for (j, neighbour) in marching_order(&grid.slopes, grid.anchor_slope) {
        // Each slope starts from its neighbour's gait at the anchor speed, when it has one.
        let warm = neighbour.and_then(|n| {
            let report = reports[n].get(anchor_speed)?;
            let file: GaitFile = serde_json::from_value(report.clone()).ok()?;
            Some((file, report["dtheta_minus"].as_f64()))
        });
        let start = warm.as_ref().or(init);
        let slope = grid.slopes[j];
        reports[j] = model.visit(parameters, slope, Optimize { problem, init: start, speeds: grid.speeds.clone(), slope })??;
    }
    let seconds = clock.elapsed().as_secs_f64();
    std::fs::create_dir_all(dir)?;
    let (by_speed, by_slope) = (grid.slopes.len() == 1, grid.speeds.len() == 1 && grid.slopes.len() > 1);
    let mut rows = Vec::new();
    let mut cells = Vec::new();
    let mut text = format!(
        "{:>7} {:>8} {:>12} {:>9} {:>9} {:>12} {:>12} {:>6}\n",
        "speed", "slope", "cost J", "step", "period", "peak torque", "delta0^2", "iters"
    );
    for (j, slope) in grid.slopes.iter().enumerate() {
        for (i, speed) in grid.speeds.iter().enumerate() {
            let report = &reports[j][i];
            if let Some(error) = report.get("error").and_then(Value::as_str) {
                text += &format!("{speed:>7.3} {slope:>8.4}  no gait: {error}\n");
                cells.push(json!({ "speed": speed, "slope": slope, "error": error }));
                continue;
            }
            let file = if by_speed {
                format!("gait_{speed:.3}.json")
            } else if by_slope {
                format!("gait_slope_{slope:+.4}.json")
            } else {
                format!("gait_{speed:.3}_slope_{slope:+.4}.json")
            };
            std::fs::write(dir.join(&file), serde_json::to_string_pretty(report)? + "\n")?;
            let number = |k: &str| report[k].as_f64().unwrap_or(f64::NAN);
            let peak = report["peak_torque"].as_array().map_or(f64::NAN, |p| p.iter().filter_map(Value::as_f64).fold(0.0, f64::max));
            text += &format!(
                "{speed:>7.3} {slope:>8.4} {:>12.4} {:>9.4} {:>9.4} {peak:>12.2} {:>12.6} {:>6}\n",
                number("cost"),
                number("step_length"),
                number("period"),
                number("delta_zero_sq"),
                report["solver"]["iterations"]
            );
            let x = if by_slope { *slope } else { *speed };
            rows.push((x, number("cost"), number("delta_zero_sq")));
            cells.push(json!({
                "speed": speed, "slope": slope, "file": file, "cost": number("cost"), "delta_zero_sq": number("delta_zero_sq"),
                "spectral_radius": report["spectral_radius"], "step_length": number("step_length"), "period": number("period"),
            }));
        }
    }
    let designed = rows.len();
    let total = grid.speeds.len() * grid.slopes.len();
    let (summary, index, figure) = if by_speed {
        let gaits: Vec<Value> = reports.into_iter().flatten().collect();
        std::fs::write(dir.join("cost_vs_speed.png"), crate::report::sweep_figure(&rows, "average speed (m/s)", "speed")?)?;
        (json!({ "speeds": grid.speeds, "slope": grid.slopes[0], "gaits": gaits, "seconds": seconds }), "sweep.json", "cost_vs_speed.png")
    } else if by_slope {
        let gaits: Vec<Value> = reports.into_iter().flatten().collect();
        std::fs::write(
            dir.join("cost_vs_slope.png"),
            crate::report::sweep_figure(&rows, "ground slope (rad, downhill positive)", "slope")?,
        )?;
        (json!({ "slopes": grid.slopes, "speed": grid.speeds[0], "gaits": gaits, "seconds": seconds }), "sweep.json", "cost_vs_slope.png")
    } else {
        let costs: Vec<Vec<f64>> = reports.iter().map(|row| row.iter().map(|r| r["cost"].as_f64().unwrap_or(f64::NAN)).collect()).collect();
        std::fs::write(dir.join("cost_map.png"), crate::report::cost_map_figure(&grid.speeds, &grid.slopes, &costs)?)?;
        (json!({ "speeds": grid.speeds, "slopes": grid.slopes, "cells": cells, "seconds": seconds }), "library.json", "cost_map.png")
    };
    std::fs::write(dir.join(index), serde_json::to_string_pretty(&summary)? + "\n")?;
    if json_output {
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        write!(out, "{text}")?;
        writeln!(
            out,
            "{designed} of {total} gaits designed in {seconds:.2} s; wrote the gaits, {index} and {figure} into {}",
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
    /// The slope the robot stands on (written into each gait file).
    slope: f64,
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
                Ok((gait, mut report)) => {
                    let rate = report["dtheta_minus"].as_f64().unwrap_or(f64::NAN);
                    report["slope"] = self.slope.into();
                    out[k] = report;
                    Some((gait, rate))
                }
                Err(e) => {
                    out[k] = json!({ "speed": speeds[k], "slope": self.slope, "error": format!("{e:#}") });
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
