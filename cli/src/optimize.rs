//! `biped optimize`: the energy-optimal gait at a speed, from the paper's initial guess.

use crate::gait_file::GaitFile;
use crate::model_arg::Model;
use crate::progress::Progress;
use anyhow::{Result, bail};
use biped_model::RobotVisitor;
use biped_runtime::hzd::design::{DesignedGait, GaitProblem, design_gait_observed};
use biped_runtime::hzd::{DEFAULT_NODES, Gait, VirtualConstraints, analyze_zero_dynamics};
use biped_runtime::optimize::SqpConfig;
use nalgebra::SVector;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `biped optimize`.
#[derive(clap::Args)]
pub(crate) struct OptimizeArgs {
    /// The robot (the three-link robot has the design issue's default problem).
    #[arg(long, default_value = "three_link")]
    model: String,
    /// Average walking speed (m/s).
    #[arg(long, default_value_t = 0.8)]
    speed: f64,
    /// Largest motor torque (N m).
    #[arg(long, default_value_t = 150.0)]
    max_torque: f64,
    /// Friction coefficient.
    #[arg(long, default_value_t = 0.7)]
    mu: f64,
    /// Largest torso lean |q1 + q3 - pi| (rad).
    #[arg(long, default_value_t = 0.35)]
    torso_lean: f64,
    /// Start from this gait file (its columns 2 and up, theta_minus, and dtheta_minus if it
    /// has one, else its orbit's) instead of the paper's guess.
    #[arg(long)]
    init: Option<PathBuf>,
    /// Where to write the gait file.
    #[arg(long)]
    out: PathBuf,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &OptimizeArgs, out: &mut dyn Write) -> Result<()> {
    let model = Model::resolve(&args.model)?;
    if !(args.speed > 0.0 && args.max_torque > 0.0 && args.mu > 0.0 && args.torso_lean > 0.0) {
        bail!("--speed, --max-torque, --mu and --torso-lean must be positive");
    }
    let mut problem = problem_for(&model.spec.name, args.speed)?;
    problem.max_torque = args.max_torque;
    problem.friction = args.mu;
    for b in &mut problem.bounds {
        b.lower = -args.torso_lean;
        b.upper = args.torso_lean;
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
    let report = model.visit(&parameters, Optimize { problem: &problem, init: init.as_ref() })??;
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
    }
    Ok(())
}

/// The design problem of a robot at `speed`.
pub(crate) fn problem_for(model: &str, speed: f64) -> Result<GaitProblem> {
    match model {
        "three_link" => Ok(GaitProblem::three_link(speed)),
        other => bail!("there is no default design problem for `{other}` yet; the three-link robot has one (walk a gait file with --gait)"),
    }
}

struct Optimize<'a> {
    problem: &'a GaitProblem,
    init: Option<&'a (GaitFile, Option<f64>)>,
}

/// The paper's initial guess (section VIII.B.4): q1- = -20 deg, dq1- = -210 deg/s, and
/// coefficients 2-4 of the q2 and q3 rows.
#[allow(clippy::approx_constant)] // 3.14 is the paper's number, not pi
fn paper_guess<const M: usize>() -> Result<(Gait<M>, f64)> {
    let rows = [[0.0, 0.0, 0.436, 0.70, 0.785], [0.0, 0.0, 3.14, 3.40, 3.49]];
    if M != 2 {
        bail!("the paper's guess is for two outputs");
    }
    let alpha = (0..5).map(|k| SVector::from_fn(|i, _| rows[i][k])).collect();
    Ok((Gait { alpha, theta_plus: 0.0, theta_minus: (-20.0_f64).to_radians() }, (-210.0_f64).to_radians()))
}

impl RobotVisitor for Optimize<'_> {
    type Output = Result<Value>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Result<Value> {
        Ok(design(robot, self.problem, self.init, &mut Progress::new("designing the gait"))?.1)
    }
}

/// Designs the gait of `problem` from `init` (the paper's guess when `None`): the gait and the
/// gait file's JSON (the keys `biped optimize` writes).
pub(crate) fn design<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    problem: &GaitProblem,
    init: Option<&(GaitFile, Option<f64>)>,
    progress: &mut Progress,
) -> Result<(Gait<M>, Value)> {
    let (initial, rate) = match init {
        None => paper_guess::<M>()?,
        Some((file, rate)) => {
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
    let report = json!({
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
        "fixed_point": { "q_minus": zd.q_minus.iter().collect::<Vec<_>>(), "dq_minus": zd.dq_minus.iter().collect::<Vec<_>>() },
        "constraint_margins": margins,
        "solver": {
            "iterations": stats.iterations,
            "evaluations": stats.evaluations,
            "stationarity": stats.stationarity,
            "violation": stats.violation,
            "derivatives": "central differences",
            "phase_intervals": intervals,
            "margins_checked_on": format!("{} Chebyshev intervals of the phase", 16 * intervals),
        },
    });
    Ok((gait, report))
}
