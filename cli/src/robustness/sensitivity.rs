//! `biped robustness sensitivity`: the gait sensitivity norm beside the eigenvalues and the
//! mean first passage time.

use super::{Analysis, GaitSource, WalkArgs, parse_list, write_json};
use anyhow::{Result, bail};
use biped_runtime::hzd::Gains;
use biped_runtime::robustness::{FirstPassage, FixedPoint, estimate_passage, first_passages, linearize_step, sensitivity_norm};
use biped_runtime::{Controller, Robot, SimConfig};
use serde_json::{Value, json};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `biped robustness sensitivity`.
#[derive(clap::Args)]
pub(crate) struct SensitivityArgs {
    #[command(flatten)]
    source: GaitSource,
    /// Output time constants to compare (s), as `0.05,0.1,0.2` (KP = 1/eps^2, KD = 2/eps);
    /// by default the gains given (--eps or --kp/--kd) alone.
    #[arg(long = "compare-eps")]
    compare_eps: Option<String>,
    /// Also estimate the MFPT on rough ground of this sigma (m).
    #[arg(long)]
    sigma: Option<f64>,
    #[command(flatten)]
    walks: WalkArgs,
    /// The folder to write `sensitivity.json` into.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &SensitivityArgs, out: &mut dyn Write) -> Result<()> {
    let resolved = args.source.resolve()?;
    if let Some(sigma) = args.sigma
        && !(sigma >= 0.0 && sigma.is_finite())
    {
        bail!("--sigma must be a finite number >= 0 (m), got {sigma}");
    }
    args.walks.check()?;
    let gains: Vec<Option<f64>> = match &args.compare_eps {
        Some(_) if args.source.passive => bail!("--compare-eps needs an HZD gait: a passive walker has no gains"),
        Some(list) => parse_list(list, "--compare-eps (s, > 0)", |e| e > 0.0 && e.is_finite())?.into_iter().map(Some).collect(),
        None => vec![None],
    };
    let simulation = args.source.simulation(SimConfig::walking());
    let mut rows = Vec::new();
    for eps in &gains {
        let chosen = match eps {
            Some(e) => Gains::from_epsilon(*e),
            None => args.source.gains_for(&resolved)?,
        };
        let measure =
            Measure { simulation, sigma: args.sigma, trials: args.walks.trials, max_steps: args.walks.max_steps, seed: args.walks.seed };
        let mut row = args.source.run_with_gains(&resolved, chosen, simulation, measure)?;
        if !args.source.passive {
            row["eps"] = eps.map_or(Value::Null, Value::from);
            row["kp"] = chosen.kp.into();
            row["kd"] = chosen.kd.into();
        }
        rows.push(row);
    }
    let summary = json!({
        "model": resolved.model.name(),
        "slope": resolved.slope,
        "disturbance": "the landing height of one step (m)",
        "indicators": ["step time (s)", "step length (m)"],
        "sigma": args.sigma,
        "rows": rows,
        "files": ["sensitivity.json"],
    });
    write_json(&args.out, "sensitivity.json", &summary)?;
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&summary)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "{} on slope {} rad: gait sensitivity norm (response of step time and length to one step's height)",
        resolved.model.name(),
        resolved.slope
    )?;
    writeln!(out, "{:>8} {:>10} {:>12} {:>12} {:>12} {:>14}", "eps (s)", "max |eig|", "GSN", "time (s/m)", "length", "MFPT (steps)")?;
    for row in &rows {
        let number = |key: &str| row[key].as_f64().map_or("-".to_owned(), |v| format!("{v:.4}"));
        writeln!(
            out,
            "{:>8} {:>10} {:>12} {:>12} {:>12} {:>14}",
            row["eps"].as_f64().map_or("-".to_owned(), |v| format!("{v}")),
            number("max_eigenvalue"),
            number("gsn"),
            number("gsn_step_time"),
            number("gsn_step_length"),
            row["mfpt"].as_f64().map_or("-".to_owned(), |v| format!("{v:.1}"))
        )?;
    }
    writeln!(out, "a smaller GSN and a larger MFPT mean a more robust gait; the eigenvalues only say whether it is stable")?;
    Ok(())
}

struct Measure {
    simulation: SimConfig,
    sigma: Option<f64>,
    trials: usize,
    max_steps: usize,
    seed: u64,
}

impl Analysis for Measure {
    type Output = Result<Value>;

    fn run<R: Robot<N, M, NE>, C: Controller<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        robot: &R,
        controller: &C,
        fixed: &FixedPoint<N>,
    ) -> Self::Output {
        let step = linearize_step(robot, controller, fixed, &self.simulation)?;
        let norm = sensitivity_norm(&step);
        let finite = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
        let mut row = json!({
            "max_eigenvalue": norm.spectral_radius,
            "stable": norm.spectral_radius < 1.0,
            "gsn": finite(norm.norm),
            "gsn_step_time": finite(norm.step_time),
            "gsn_step_length": finite(norm.step_length),
            "terms": norm.terms,
            "a": (0..step.a.nrows()).map(|r| step.a.row(r).iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
            "b": step.b.iter().copied().collect::<Vec<_>>(),
            "c": (0..2).map(|r| step.c.row(r).iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
            "d": step.d.iter().copied().collect::<Vec<_>>(),
        });
        if let Some(sigma) = self.sigma {
            let walking = biped_runtime::robustness::BasinConfig::default().simulation;
            let walking = SimConfig { friction: self.simulation.friction, ..walking };
            let trials: Vec<usize> = (0..self.trials).collect();
            let walks = first_passages(robot, controller, fixed, sigma, &trials, self.seed, self.max_steps, &walking)?;
            let estimate = estimate_passage(&walks.iter().map(FirstPassage::walked).collect::<Vec<_>>(), self.max_steps);
            row["mfpt"] = estimate.mean_steps.into();
            row["mfpt_interval"] = json!([estimate.mean_interval.0, estimate.mean_interval.1]);
            row["mfpt_memoryless"] = finite(estimate.memoryless);
        }
        Ok(row)
    }
}
