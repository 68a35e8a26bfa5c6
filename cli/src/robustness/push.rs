//! `biped robustness push`: the largest horizontal impulse survived at each phase of the step.

use super::{Analysis, GaitSource, write_file, write_json};
use crate::progress::Progress;
use crate::report::push_figure;
use crate::simulate::outcome_json;
use anyhow::{Context, Result, bail};
use biped::Skeleton;
use nalgebra::{SMatrix, SVector};
use biped_runtime::robustness::{
    BasinConfig, FixedPoint, FootLoss, PushConfig, PushLimit, PushVerdict, Verdict, hip_jacobian, push_limits, push_setup,
};
use biped_runtime::{Controller, Robot};
use serde_json::{Value, json};
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `biped robustness push`.
#[derive(clap::Args)]
pub(crate) struct PushArgs {
    #[command(flatten)]
    source: GaitSource,
    /// Phases pushed: this many, evenly spaced in [0, 1) (fractions of the nominal step's
    /// duration).
    #[arg(long, default_value_t = 20)]
    phases: usize,
    /// Where the impulse acts: `hip` (the centre of mass for a model that names no hip), `com`
    /// (the whole robot's centre of mass) or `torso` (the centre of mass of the bodies on
    /// neither leg).
    #[arg(long, default_value = "hip")]
    at: String,
    /// Steps after the pushed one within which the robot must converge back to the gait.
    #[arg(long, default_value_t = 20)]
    steps: usize,
    /// Converged within this fraction of `1 + |x*|` of the fixed point.
    #[arg(long, default_value_t = 1e-3)]
    tolerance: f64,
    /// The largest impulse tried (N s); by default the robot's mass times 2 m/s.
    #[arg(long)]
    max_impulse: Option<f64>,
    /// The folder to write `push.png` and `push.json` into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &PushArgs, out: &mut dyn Write) -> Result<()> {
    let resolved = args.source.resolve()?;
    if !(1..=1000).contains(&args.phases) {
        bail!("--phases must lie in 1..=1000, got {}", args.phases);
    }
    super::check_walk(args.steps, args.tolerance)?;
    let point = match args.at.as_str() {
        "hip" => Point::Hip,
        "com" => Point::CenterOfMass,
        "torso" => {
            let skeleton = Skeleton::new(&resolved.model, &resolved.parameters)?;
            if skeleton.torso().is_none() {
                bail!("--at torso: {} has no mass on a body other than its legs", resolved.model.name());
            }
            Point::Torso(skeleton)
        }
        other => bail!("--at must be `hip`, `com` or `torso`, got `{other}`"),
    };
    if let Some(max) = args.max_impulse
        && !(max > 0.0 && max.is_finite())
    {
        bail!("--max-impulse must be a positive number of N s, got {max}");
    }
    let phases: Vec<f64> = (0..args.phases).map(|k| k as f64 / args.phases as f64).collect();
    let recovery = BasinConfig { steps: args.steps, tolerance: args.tolerance, ..BasinConfig::default() };
    let name = point.name();
    let search = Search { phases: phases.clone(), point, recovery, max_impulse: args.max_impulse, mu: args.source.mu };
    let clock = Instant::now();
    let report = args.source.run(&resolved, recovery.simulation, search)?;
    let seconds = clock.elapsed().as_secs_f64();
    let (model, slope) = (resolved.model.name(), resolved.slope);
    let png = push_figure(&report.limits, &format!("{model} on slope {slope} rad, pushed at the {name}"))?;
    write_file(&args.out, "push.png", &png)?;
    let trials: usize = report.limits.iter().map(|l| l.trials).sum();
    let limit = |direction: f64| -> Vec<Value> { report.limits.iter().filter(|l| l.direction == direction).map(limit_json).collect() };
    let weakest = |direction: f64| {
        report.limits.iter().filter(|l| l.direction == direction).map(|l| (l.survived, l.phase)).min_by(|a, b| a.0.total_cmp(&b.0))
    };
    let mut summary = json!({
        "model": model,
        "slope": slope,
        "point": name,
        "phases": phases,
        "step_duration": report.step_duration,
        "recovery_steps": args.steps,
        "tolerance": args.tolerance,
        "max_impulse": report.max_impulse,
        "resolution": report.resolution,
        "forward": limit(1.0),
        "backward": limit(-1.0),
        "weakest_forward": weakest(1.0).map(|(p, s)| json!({ "impulse": p, "phase": s })),
        "weakest_backward": weakest(-1.0).map(|(p, s)| json!({ "impulse": p, "phase": s })),
        "trials": trials,
        "seconds": seconds,
        "files": ["push.png", "push.json"],
    });
    write_json(&args.out, "push.json", &summary)?;
    if args.json {
        summary["out"] = json!(args.out);
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
    } else {
        writeln!(
            out,
            "pushes at the {} of {model} on slope {slope} rad, {} phases of a {:.3} s step:",
            name,
            args.phases,
            report.step_duration
        )?;
        writeln!(out, "{:>7} {:>14} {:>16} {:>14} {:>16}", "phase", "forward (N s)", "fails by", "backward (N s)", "fails by")?;
        for pair in report.limits.chunks(2) {
            let how = |l: &PushLimit| l.failed.as_ref().map_or("(none up to max)".to_owned(), |(_, v)| v.kind().to_owned());
            writeln!(
                out,
                "{:>7.3} {:>14.4} {:>16} {:>14.4} {:>16}",
                pair[0].phase,
                pair[0].survived,
                how(&pair[0]),
                pair[1].survived,
                how(&pair[1])
            )?;
        }
        writeln!(out, "{trials} trials in {seconds:.2} s; wrote push.png and push.json into {}", args.out.display())?;
    }
    Ok(())
}

enum Point {
    Hip,
    CenterOfMass,
    /// The torso's centre of mass, from the model's kinematics (checked to exist).
    Torso(Skeleton),
}

impl Point {
    fn name(&self) -> &'static str {
        match self {
            Self::Hip => "hip",
            Self::CenterOfMass => "com",
            Self::Torso(_) => "torso",
        }
    }
}

struct Search {
    phases: Vec<f64>,
    point: Point,
    recovery: BasinConfig,
    max_impulse: Option<f64>,
    mu: f64,
}

struct Report {
    limits: Vec<PushLimit>,
    step_duration: f64,
    max_impulse: f64,
    resolution: f64,
}

impl Analysis for Search {
    type Output = Report;

    fn run<R: Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Result<Report> {
        let mut config = PushConfig::for_mass(robot.total_mass());
        config.recovery = self.recovery;
        config.recovery.simulation.friction = self.mu;
        if let Some(max) = self.max_impulse {
            config.max_impulse = max;
        }
        let mut progress = Progress::new("push recovery");
        progress.status(&format!("{} phases, both directions", self.phases.len()));
        let setup = push_setup(robot, controller, fixed, &self.phases, &config)?;
        let limits = match &self.point {
            Point::Hip => push_limits(robot, controller, fixed, &self.phases, &setup, &|q| hip_jacobian(robot, q), &config),
            Point::CenterOfMass => {
                push_limits(robot, controller, fixed, &self.phases, &setup, &|q| robot.center_of_mass_jacobian(q), &config)
            }
            Point::Torso(skeleton) => {
                let torso = skeleton.torso().context("the model lost its torso")?;
                let jacobian = |q: &SVector<f64, N>| {
                    let rows = torso.center_of_mass_jacobian(q.as_slice());
                    SMatrix::<f64, 2, N>::from_fn(|r, c| rows[r][c])
                };
                push_limits(robot, controller, fixed, &self.phases, &setup, &jacobian, &config)
            }
        };
        progress.finish();
        Ok(Report { limits, step_duration: setup.step_duration, max_impulse: config.max_impulse, resolution: config.resolution })
    }
}

fn limit_json(limit: &PushLimit) -> Value {
    let failed = limit.failed.as_ref().map(|(impulse, verdict)| {
        let mut how = json!({ "impulse": impulse, "kind": verdict.kind() });
        match verdict {
            PushVerdict::FootLost(loss) => {
                how["message"] = loss.to_string().into();
                if let FootLoss::Slip { ratio, .. } = loss {
                    how["friction_ratio"] = (*ratio).into();
                }
            }
            PushVerdict::PushedStepFailed(outcome) => {
                how["in_step"] = 0.into();
                how["outcome"] = outcome_json(outcome);
            }
            PushVerdict::NotRecovered(Verdict::Failed { step, outcome }) => {
                how["in_step"] = (step + 1).into();
                how["outcome"] = outcome_json(outcome);
            }
            PushVerdict::NotRecovered(Verdict::Neither { distance }) => how["distance"] = (*distance).into(),
            PushVerdict::NotRecovered(Verdict::Converged { .. }) | PushVerdict::Recovered { .. } => {}
        }
        how
    });
    json!({ "phase": limit.phase, "survived": limit.survived, "failed": failed, "trials": limit.trials })
}
