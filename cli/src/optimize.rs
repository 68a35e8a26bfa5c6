//! `biped optimize`: the energy-optimal gait at a speed, from the paper's initial guess.

use crate::gains_arg::GainArgs;
use crate::limits_arg::LimitArgs;
use crate::progress::Progress;
use crate::report::{Formats, save_figure};
use anyhow::{Context, Result, bail};
use biped::GaitFile;
use biped::InitialGuess;
use biped::Model;
use biped::Problem;
use biped::ProblemError;
use biped::design::{DesignFailure, GainChoice, Target, design_speeds, gait_file_start, marching_order, nearest};
use biped_model::RobotVisitor;
use biped_runtime::hzd::VirtualConstraints;
use biped_runtime::hzd::design::DesignStart;
use serde_json::{Value, json};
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
    #[arg(long, value_parser = crate::numbers::parse_slope, allow_hyphen_values = true)]
    slope: Option<f64>,
    /// Design at every slope of `START:END:STEP` (rad), each warm-started from its neighbour;
    /// with --sweep, every speed at every slope: a gait library.
    #[arg(long, value_parser = parse_slope_sweep, allow_hyphen_values = true)]
    sweep_slope: Option<Sweep>,
    #[command(flatten)]
    gains: GainArgs,
    #[command(flatten)]
    limits: LimitArgs,
    #[command(flatten)]
    format: Formats,
    /// Write the gait even when no output gains make it stable in full order (exit 0).
    #[arg(long)]
    allow_unstable: bool,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
}

/// A gait designed at a target: its file and notes on how it was reached.
pub(crate) struct DesignedFile {
    pub(crate) file: GaitFile,
    /// How it was reached (continuation) and what to be aware of (an unstable gait allowed).
    pub(crate) notes: Vec<String>,
}

/// Designs the gait at `target` from `init` (else the problem's guess), by continuation from
/// the problem's own speed and slope when the start alone does not converge, the gains by
/// `choice`. A gait no gains stabilize fails (exit code 3) unless `allow_unstable`.
pub(crate) fn design_target(
    model: &Model,
    parameters: &[f64],
    problem: &Problem,
    init: Option<&GaitFile>,
    target: Target,
    choice: &GainChoice,
    allow_unstable: bool,
) -> Result<DesignedFile> {
    let start = init.map(|file| InitialGuess::from_gait_file(model, parameters, target.slope, file)).transpose()?;
    let mut progress = Progress::new("designing the gait");
    let result = biped::design::design_toward(model, parameters, problem, start.as_ref(), target, choice, &mut |stats, cost| {
        progress.iteration(stats, cost);
        std::ops::ControlFlow::Continue(())
    });
    progress.finish();
    match result {
        Ok(continued) => Ok(DesignedFile { notes: continued.explanation().into_iter().collect(), file: continued.file }),
        Err(biped::Error::Design(DesignFailure::Unstable { error, gait })) if allow_unstable => {
            Ok(DesignedFile { file: *gait, notes: vec![format!("--allow-unstable: {error}")] })
        }
        Err(e @ biped::Error::Design(DesignFailure::Unstable { .. })) => Err(anyhow::Error::new(e)
            .context("no gait written (pass --allow-unstable to write it anyway, or widen [gains] in the problem file)")),
        Err(e @ biped::Error::Design(DesignFailure::Design(_))) => Err(anyhow::anyhow!("{e}{}", next_to_try(problem, target))),
        Err(e) => Err(e.into()),
    }
}

/// What to try after a design that did not converge.
fn next_to_try(problem: &Problem, target: Target) -> String {
    let at_anchor = (problem.problem.speed - target.speed).abs() < 1e-12 && (problem.slope - target.slope).abs() < 1e-12;
    let continuation = if at_anchor {
        "the target is the problem's own speed and slope, so there was nothing to continue from".to_owned()
    } else {
        format!(
            "continuation from the problem's own {} m/s on {} rad toward {} m/s on {} rad failed too",
            problem.problem.speed, problem.slope, target.speed, target.slope
        )
    };
    format!(
        " ({continuation}). A violation `by X unit` is how far the constraint is from holding, in the unit named (scaled as the solver \
         sees it). Next to try: --init a gait designed at a nearby speed; looser limits on the constraints named; more phase \
         intervals or another initial guess in the problem file"
    )
}

/// The design problem of `model`: the problem file's (or the built-in one's), with the
/// command line's overrides, and the speed to design at (`speed`, else the problem's). The
/// problem keeps its own speed: continuation starts there when the target does not design
/// from the guess.
pub(crate) fn load_problem(
    model: &Model,
    file: Option<&PathBuf>,
    speed: Option<f64>,
    max_torque: Option<f64>,
    mu: Option<f64>,
) -> Result<(Problem, f64)> {
    model.require_hzd()?;
    let mut problem = match file {
        Some(path) => Problem::read(model.spec(), path)?,
        None => Problem::built_in(model.spec()).map_err(|e| match e {
            biped::Error::Problem(ProblemError::NoBuiltIn { .. }) => anyhow::anyhow!("{e}: --problem FILE"),
            other => other.into(),
        })?,
    };
    let check =
        |flag: &str, v: f64| if v > 0.0 && v.is_finite() { Ok(v) } else { Err(anyhow::anyhow!("{flag} must be positive, got {v}")) };
    let speed = speed.map(|v| check("--speed", v)).transpose()?.unwrap_or(problem.problem.speed);
    if let Some(v) = max_torque {
        problem.problem.max_torque = check("--max-torque", v)?;
    }
    if let Some(v) = mu {
        problem.problem.friction = check("--mu", v)?;
    }
    Ok((problem, speed))
}

pub(crate) fn run(args: &OptimizeArgs, out: &mut dyn Write) -> Result<()> {
    let model = Model::resolve(&args.model)?;
    let (mut problem, speed) = load_problem(&model, args.problem.as_ref(), args.speed, args.max_torque, args.mu)?;
    args.limits.apply(&mut problem, &model.spec().coordinates)?;
    if let Some(lean) = args.torso_lean {
        if !(lean > 0.0 && lean.is_finite()) {
            bail!("--torso-lean must be positive, got {lean}");
        }
        let Some(bound) = problem.problem.bounds.iter_mut().find(|b| b.name == "torso lean") else {
            bail!("the design problem of `{}` has no bound named \"torso lean\"", model.name());
        };
        bound.lower = -lean;
        bound.upper = lean;
    }
    let parameters = model.parameters(&[])?;
    let init = match &args.init {
        None => None,
        Some(path) => {
            let file = GaitFile::read(path)?;
            file.check_model(model.name())?;
            Some(file)
        }
    };
    let slope = args.slope.unwrap_or(problem.slope);
    if args.sweep.is_some() || args.sweep_slope.is_some() {
        let speeds = args.sweep.as_ref().map_or_else(|| vec![speed], |s| s.0.clone());
        // A sweep marches outwards from the speed asked for.
        problem.problem.speed = speed;
        let slopes = args.sweep_slope.as_ref().map_or_else(|| vec![slope], |s| s.0.clone());
        let grid = Grid { speeds, slopes, anchor_slope: slope };
        let choice = args.gains.choice(problem.gains)?;
        return run_sweep(&model, &parameters, &problem, init.as_ref(), &grid, &choice, args.format, &args.out, args.json, out);
    }
    let target = Target { speed, slope };
    let choice = args.gains.choice(problem.gains)?;
    let DesignedFile { file: report, notes } =
        design_target(&model, &parameters, &problem, init.as_ref(), target, &choice, args.allow_unstable)?;
    report.write(&args.out)?;
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        let number = |v: Option<f64>| v.unwrap_or(f64::NAN);
        writeln!(
            out,
            "cost J = {:.4} N^2 m s at {:.3} m/s on slope {slope} rad: step {:.4} m, period {:.4} s, delta_zero^2 {:.4}; {} SQP iterations; wrote {}",
            number(report.cost),
            number(report.speed),
            number(report.step_length),
            number(report.period),
            number(report.delta_zero_sq),
            report.solver.as_ref().map_or(0, |s| s.iterations),
            args.out.display()
        )?;
        for note in &notes {
            writeln!(out, "{note}")?;
        }
        writeln!(out, "{}", report.verdict.as_deref().unwrap_or("no full-order verdict"))?;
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
        crate::numbers::parse_slope(&s.to_string())?;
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

/// One cell of a sweep: the gait file, or why there is none.
type Cell = Result<GaitFile, DesignFailure>;

/// `--sweep` and/or `--sweep-slope`: every cell designed, a table, one gait file per cell,
/// `sweep.json` (one axis) or `library.json` (both) and the figure.
fn run_sweep(
    model: &Model,
    parameters: &[f64],
    problem: &Problem,
    init: Option<&GaitFile>,
    grid: &Grid,
    choice: &GainChoice,
    formats: Formats,
    dir: &std::path::Path,
    json_output: bool,
    out: &mut dyn Write,
) -> Result<()> {
    let clock = std::time::Instant::now();
    let anchor_speed = nearest(&grid.speeds, problem.problem.speed);
    let mut reports: Vec<Vec<Cell>> = (0..grid.slopes.len()).map(|_| Vec::new()).collect();
    for (j, neighbour) in marching_order(&grid.slopes, grid.anchor_slope) {
        // Each slope starts from its neighbour's gait at the anchor speed, when it has one.
        let warm = neighbour.and_then(|n| reports[n].get(anchor_speed)?.as_ref().ok().cloned());
        let start = warm.as_ref().or(init);
        let slope = grid.slopes[j];
        reports[j] = model.visit(parameters, slope, Optimize { problem, init: start, speeds: grid.speeds.clone(), slope, choice })??;
    }
    let seconds = clock.elapsed().as_secs_f64();
    std::fs::create_dir_all(dir)?;
    let (by_speed, by_slope) = (grid.slopes.len() == 1, grid.speeds.len() == 1 && grid.slopes.len() > 1);
    let mut rows = Vec::new();
    let mut cells = Vec::new();
    let mut text = format!(
        "{:>7} {:>8} {:>12} {:>9} {:>9} {:>12} {:>12} {:>10} {:>7} {:>6}\n",
        "speed", "slope", "cost J", "step", "period", "peak torque", "delta0^2", "max |eig|", "stable", "iters"
    );
    for (j, slope) in grid.slopes.iter().enumerate() {
        for (i, speed) in grid.speeds.iter().enumerate() {
            let report = match &reports[j][i] {
                Ok(report) => report,
                Err(error) => {
                    text += &format!("{speed:>7.3} {slope:>8.4}  no gait: {error}\n");
                    cells.push(json!({ "speed": speed, "slope": slope, "error": error.to_string() }));
                    continue;
                }
            };
            let file = if by_speed {
                format!("gait_{speed:.3}.json")
            } else if by_slope {
                format!("gait_slope_{slope:+.4}.json")
            } else {
                format!("gait_{speed:.3}_slope_{slope:+.4}.json")
            };
            report.write(dir.join(&file))?;
            let number = |v: Option<f64>| v.unwrap_or(f64::NAN);
            let peak = report.peak_torque.as_ref().map_or(f64::NAN, |p| p.iter().copied().fold(0.0, f64::max));
            text += &format!(
                "{speed:>7.3} {slope:>8.4} {:>12.4} {:>9.4} {:>9.4} {peak:>12.2} {:>12.6} {:>10.6} {:>7} {:>6}\n",
                number(report.cost),
                number(report.step_length),
                number(report.period),
                number(report.delta_zero_sq),
                number(report.spectral_radius),
                if report.stable == Some(true) { "yes" } else { "no" },
                report.solver.as_ref().map_or(0, |s| s.iterations)
            );
            let x = if by_slope { *slope } else { *speed };
            rows.push((x, number(report.cost), number(report.delta_zero_sq), number(report.spectral_radius)));
            cells.push(json!({
                "speed": speed, "slope": slope, "file": file, "cost": number(report.cost), "delta_zero_sq": number(report.delta_zero_sq),
                "spectral_radius": report.spectral_radius, "stable": report.stable, "hzd_stable": report.hzd_stable, "step_length": number(report.step_length), "period": number(report.period),
            }));
        }
    }
    let designed = rows.len();
    let total = grid.speeds.len() * grid.slopes.len();
    // The gaits of a one-axis sweep, each its gait file or the speed, slope and error.
    let gaits = |reports: &[Vec<Cell>]| -> Result<Vec<Value>> {
        let mut gaits = Vec::new();
        for (j, row) in reports.iter().enumerate() {
            for (i, cell) in row.iter().enumerate() {
                gaits.push(match cell {
                    Ok(file) => serde_json::to_value(file)?,
                    Err(e) => json!({ "speed": grid.speeds[i], "slope": grid.slopes[j], "error": e.to_string() }),
                });
            }
        }
        Ok(gaits)
    };
    let (summary, index, figure) = if by_speed {
        save_figure(dir, "cost_vs_speed", &crate::report::sweep_figure(&rows, "average speed (m/s)", "speed")?, formats)?;
        let gaits = gaits(&reports)?;
        (json!({ "speeds": grid.speeds, "slope": grid.slopes[0], "gaits": gaits, "seconds": seconds }), "sweep.json", "cost_vs_speed.png")
    } else if by_slope {
        let figure = crate::report::sweep_figure(&rows, "ground slope (rad, downhill positive)", "slope")?;
        save_figure(dir, "cost_vs_slope", &figure, formats)?;
        let gaits = gaits(&reports)?;
        (json!({ "slopes": grid.slopes, "speed": grid.speeds[0], "gaits": gaits, "seconds": seconds }), "sweep.json", "cost_vs_slope.png")
    } else {
        let costs: Vec<Vec<f64>> =
            reports.iter().map(|row| row.iter().map(|r| r.as_ref().ok().and_then(|f| f.cost).unwrap_or(f64::NAN)).collect()).collect();
        save_figure(dir, "cost_map", &crate::report::cost_map_figure(&grid.speeds, &grid.slopes, &costs)?, formats)?;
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
    init: Option<&'a GaitFile>,
    /// One design per speed; the one nearest the problem's from `init`, the others warm-started.
    speeds: Vec<f64>,
    /// The slope the robot stands on (written into each gait file).
    slope: f64,
    /// How each gait's gains are chosen.
    choice: &'a GainChoice,
}

impl RobotVisitor for Optimize<'_> {
    type Output = Result<Vec<Cell>>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        let start = design_start(robot, self.problem, self.init)?;
        let mut progress = Progress::new("designing the gait");
        let designs = design_speeds(robot, &self.problem.problem, &start, &self.speeds, self.slope, self.choice, &mut |stats, cost| {
            progress.iteration(stats, cost);
            std::ops::ControlFlow::Continue(())
        });
        progress.finish();
        // A sweep explores: a gait no gains stabilize is kept, its file saying `stable: false`.
        Ok(designs
            .into_iter()
            .map(|d| match d {
                Ok(d) => Ok(d.file),
                Err(DesignFailure::Unstable { gait, .. }) => Ok(*gait),
                Err(e) => Err(e),
            })
            .collect())
    }
}

/// Where a design starts: the gait file's columns 2 and up, `theta-` and `dtheta_minus` (its
/// orbit's when it has none), else the problem file's guess.
pub(crate) fn design_start<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    problem: &Problem,
    init: Option<&GaitFile>,
) -> Result<DesignStart<M>> {
    let Some(file) = init else { return Ok(problem.initial.start::<M>()?) };
    gait_file_start(robot, file).context("the initial gait has no dtheta_minus, so its orbit's is needed")
}
