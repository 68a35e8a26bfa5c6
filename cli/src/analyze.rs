//! `biped analyze`: the zero dynamics of a gait, its restricted and full-order Poincare maps.

use crate::gains_arg::GainArgs;
use crate::numbers::parse_assignment;
use anyhow::Result;
use biped::GaitFile;
use biped::Model;
use biped::gait_file::{AnalysisRecord, SensitivityRecord};
use biped_model::FleetVisitor;
use biped_runtime::hzd::poincare::{JacobianMethod, PoincareConfig};
use biped_runtime::hzd::{Gains, HzdController, VirtualConstraints};
use biped_runtime::variational::fixed_point_sensitivity;
use nalgebra::SVector;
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
    #[arg(long, value_parser = crate::numbers::parse_slope, allow_hyphen_values = true)]
    slope: Option<f64>,
    /// How the full-order map's Jacobian is found: `exact` (the variational equations) or
    /// `differences` (central differences, step 1e-5: the cross-check).
    #[arg(long, value_enum, default_value_t = Jacobian::Exact)]
    jacobian: Jacobian,
    /// Also report how the gait moves with each model parameter (`parameter_sensitivity`):
    /// exact derivatives through the model's symbolic expressions, the controller's model moving
    /// with the robot.
    #[arg(long)]
    parameter_sensitivity: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// `--jacobian`.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Jacobian {
    /// The variational equations.
    Exact,
    /// Central differences.
    Differences,
}

impl Jacobian {
    fn method(self) -> JacobianMethod {
        match self {
            Self::Exact => JacobianMethod::Exact,
            Self::Differences => JacobianMethod::CentralDifferences(1e-5),
        }
    }
}

pub(crate) fn run(args: &AnalyzeArgs, out: &mut dyn Write) -> Result<()> {
    let model = Model::resolve(&args.model)?;
    model.require_hzd()?;
    let file = GaitFile::read(&args.gait)?;
    file.check_model(model.name())?;
    let parameters = model.parameters(&args.params)?;
    let slope = file.slope_or(args.slope);
    let poincare = PoincareConfig { jacobian: args.jacobian.method(), ..PoincareConfig::default() };
    // Visited on level ground: the slope is applied here, so that its derivative can be taken.
    let gains = args.gains.gains_for(&file)?;
    let mut report = biped::analysis::analyze(&model, &parameters, &file, gains, slope, &poincare)?;
    if let (true, Some(fixed)) = (args.parameter_sensitivity, &report.fixed_point) {
        let fixed = (fixed.q_minus.clone(), fixed.dq_minus.clone());
        let per_parameter =
            model.visit_differentiated(&parameters, slope, ParameterSensitivity { file: &file, gains, fixed, poincare })??;
        let names = model.spec().parameters.iter().map(|p| p.name.clone());
        report.parameter_sensitivity = Some(names.zip(per_parameter).collect());
    }
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        writeln!(out, "{}", text(&report))?;
    }
    Ok(())
}

/// The gait's sensitivity to each parameter: the first robot is the model, the others carry
/// one parameter's derivative each.
struct ParameterSensitivity<'a> {
    file: &'a GaitFile,
    gains: Gains,
    /// The full-order fixed point before impact.
    fixed: (Vec<f64>, Vec<f64>),
    poincare: PoincareConfig,
}

impl FleetVisitor for ParameterSensitivity<'_> {
    type Output = Result<Vec<SensitivityRecord>>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robots: &[R]) -> Self::Output {
        let gait = self.file.gait::<M>()?;
        let [model, differentiated @ ..] = robots else { return Ok(Vec::new()) };
        let (q_minus, dq_minus) = (SVector::from_column_slice(&self.fixed.0), SVector::from_column_slice(&self.fixed.1));
        let start = biped_runtime::impact_map(model, &q_minus, &dq_minus, f64::INFINITY)?;
        let controller = HzdController::new(model, &gait, self.gains);
        differentiated
            .iter()
            .map(|robot| {
                let plain = (model, &controller);
                let sensitivity = fixed_point_sensitivity(
                    plain,
                    (robot, &HzdController::new(robot, &gait, self.gains)),
                    (&start.q_plus, &start.dq_plus),
                    &self.poincare.simulation,
                )?;
                Ok(SensitivityRecord::from(&sensitivity))
            })
            .collect()
    }
}

fn text(report: &AnalysisRecord) -> String {
    let number = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.6}"));
    let mut out = format!(
        "{}\ndelta_zero^2 {}   zeta* {}   V_zero(theta-) {}   max V_zero {}\nstep length {} m   period {} s   speed {} m/s   cost {} N^2 m s\n",
        report.verdict,
        number(Some(report.delta_zero_sq)),
        number(Some(report.zeta_star)),
        number(Some(report.v_zero_minus)),
        number(Some(report.v_zero_max)),
        number(Some(report.step_length)),
        number(report.period),
        number(report.speed),
        number(report.cost)
    );
    if let Some(peak) = &report.peak_torque {
        let peak: Vec<String> = peak.iter().map(|v| format!("{v:.2}")).collect();
        out += &format!(
            "peak torque [{}] N m   min normal force {} N   max friction ratio {}\n",
            peak.join(", "),
            number(report.min_normal_force),
            number(report.max_friction_ratio)
        );
    }
    if let Some(eigenvalues) = &report.poincare_eigenvalues {
        let list: Vec<String> = eigenvalues.iter().map(|[re, im]| format!("{re:.6}{im:+.6}i")).collect();
        out += &format!("full-order Poincare eigenvalues: {}", list.join(", "));
    }
    if let Some(s) = &report.slope_sensitivity {
        out += &format!(
            "\nper 0.01 rad more downhill slope: speed {:+.5} m/s, step length {:+.5} m, period {:+.5} s",
            0.01 * s.speed,
            0.01 * s.step_length,
            0.01 * s.period
        );
    }
    for (name, s) in report.parameter_sensitivity.iter().flatten() {
        out += &format!("\nper unit of {name}: speed {:+.5} m/s, step length {:+.5} m, period {:+.5} s", s.speed, s.step_length, s.period);
    }
    out
}
