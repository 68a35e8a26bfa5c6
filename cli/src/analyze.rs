//! `biped analyze`: the zero dynamics of a gait, its restricted and full-order Poincare maps.

use crate::gait_file::{GainArgs, GaitFile};
use crate::model_arg::Model;
use crate::numbers::parse_assignment;
use anyhow::Result;
use biped_model::RobotVisitor;
use biped_runtime::hzd::poincare::{PoincareConfig, full_order_poincare};
use biped_runtime::hzd::{DEFAULT_NODES, Gains, Gait, HzdController, VirtualConstraints, ZeroDynamics, analyze_zero_dynamics};
use serde_json::{Value, json};
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `biped analyze`.
#[derive(clap::Args)]
pub(crate) struct AnalyzeArgs {
    /// A built-in robot or a path to a model file.
    #[arg(long, default_value = "three_link")]
    model: String,
    /// The gait file.
    #[arg(long)]
    gait: PathBuf,
    #[command(flatten)]
    gains: GainArgs,
    /// Override a parameter, as name=value; may be repeated.
    #[arg(long = "param", value_parser = parse_assignment)]
    params: Vec<(String, f64)>,
    /// Ground slope (rad; positive = downhill in the walking direction), within +-0.5.
    #[arg(long, value_parser = crate::model_arg::parse_slope, allow_hyphen_values = true)]
    slope: Option<f64>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(args: &AnalyzeArgs, out: &mut dyn Write) -> Result<()> {
    let model = Model::resolve(&args.model)?;
    model.require_hzd()?;
    let file = GaitFile::read(&args.gait)?;
    file.check_model(&model.spec.name)?;
    let parameters = model.parameters(&args.params)?;
    let slope = file.slope_or(args.slope);
    let mut report = model.visit(&parameters, slope, Analyze { file: &file, gains: args.gains.gains()? })??;
    report["slope"] = slope.into();
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        writeln!(out, "{}", text(&report))?;
    }
    Ok(())
}

struct Analyze<'a> {
    file: &'a GaitFile,
    gains: Gains,
}

/// The zero-dynamics keys shared by `analyze` and `walk`.
pub(crate) fn zero_dynamics_json<const N: usize, const M: usize>(zd: &ZeroDynamics<N, M>) -> Value {
    json!({
        "delta_zero_sq": zd.delta_zero_sq,
        "zeta_star": zd.zeta_star,
        "V_zero_minus": zd.v_zero_minus,
        "V_zero_max": zd.v_zero_max,
        "exists": zd.exists,
        "stable": zd.stable,
        "step_length": zd.step_length,
        "period": zd.period,
        "speed": zd.speed,
        "cost": zd.cost,
    })
}

impl RobotVisitor for Analyze<'_> {
    type Output = Result<Value>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Result<Value> {
        Ok(analysis(robot, &self.file.gait::<M>()?, self.gains)?.0)
    }
}

/// The report of `biped analyze` (shared with `walk`), with the zero dynamics it came from.
pub(crate) fn analysis<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
    robot: &R,
    gait: &Gait<M>,
    gains: Gains,
) -> Result<(Value, ZeroDynamics<N, M>)> {
    let zd = analyze_zero_dynamics(robot, gait, DEFAULT_NODES)?;
    let mut report = zero_dynamics_json(&zd);
    report["model"] = robot.name().into();
    if !zd.exists {
        report["verdict"] = "no periodic orbit: zeta does not stay positive along the step".into();
        return Ok((report, zd));
    }
    if let Some(m) = zd.metrics(robot) {
        report["peak_torque"] = m.peak_torque.iter().copied().collect::<Vec<f64>>().into();
        report["min_normal_force"] = m.min_normal_force.into();
        report["max_friction_ratio"] = m.max_friction_ratio.into();
        report["impact_impulse"] = m.impact_impulse.iter().copied().collect::<Vec<f64>>().into();
        report["touchdown_velocity"] = m.touchdown_velocity.into();
        report["lift_off_velocity"] = m.lift_off_velocity.into();
    }
    let controller = HzdController::new(robot, gait, gains);
    let poincare = full_order_poincare(robot, &controller, &zd.q_minus, &zd.dq_minus, &PoincareConfig::default())?;
    let list = |v: &nalgebra::SVector<f64, N>| v.iter().copied().collect::<Vec<f64>>();
    report["fixed_point"] =
        json!({ "q_minus": list(&poincare.q_minus), "dq_minus": list(&poincare.dq_minus), "residual": poincare.residual });
    report["poincare_eigenvalues"] = poincare.eigenvalues.iter().map(|&(re, im)| json!([re, im])).collect();
    report["spectral_radius"] = poincare.spectral_radius().into();
    report["gains"] = json!({ "kp": gains.kp, "kd": gains.kd });
    let stable = zd.stable && poincare.spectral_radius() < 1.0;
    report["exponentially_stable"] = stable.into();
    report["verdict"] = if stable {
        format!(
            "exponentially stable: delta_zero^2 = {:.6} and every full-order eigenvalue inside the unit circle (largest {:.6})",
            zd.delta_zero_sq,
            poincare.spectral_radius()
        )
    } else {
        format!(
            "not exponentially stable: delta_zero^2 = {:.6}, largest full-order eigenvalue modulus {:.6}",
            zd.delta_zero_sq,
            poincare.spectral_radius()
        )
    }
    .into();
    Ok((report, zd))
}

fn text(report: &Value) -> String {
    let number = |key: &str| report[key].as_f64().map_or("-".to_owned(), |v| format!("{v:.6}"));
    let mut out = format!(
        "{}\ndelta_zero^2 {}   zeta* {}   V_zero(theta-) {}   max V_zero {}\nstep length {} m   period {} s   speed {} m/s   cost {} N^2 m s\n",
        report["verdict"].as_str().unwrap_or(""),
        number("delta_zero_sq"),
        number("zeta_star"),
        number("V_zero_minus"),
        number("V_zero_max"),
        number("step_length"),
        number("period"),
        number("speed"),
        number("cost")
    );
    if let Some(peak) = report["peak_torque"].as_array() {
        let peak: Vec<String> = peak.iter().map(|v| format!("{:.2}", v.as_f64().unwrap_or(f64::NAN))).collect();
        out += &format!(
            "peak torque [{}] N m   min normal force {} N   max friction ratio {}\n",
            peak.join(", "),
            number("min_normal_force"),
            number("max_friction_ratio")
        );
    }
    if let Some(eigenvalues) = report["poincare_eigenvalues"].as_array() {
        let list: Vec<String> = eigenvalues
            .iter()
            .map(|e| format!("{:.6}{:+.6}i", e[0].as_f64().unwrap_or(f64::NAN), e[1].as_f64().unwrap_or(f64::NAN)))
            .collect();
        out += &format!("full-order Poincare eigenvalues: {}", list.join(", "));
    }
    out
}
