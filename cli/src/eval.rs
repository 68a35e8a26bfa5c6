//! `biped eval`: the equations of motion at one state, from generated code or, for a model
//! file given by path, from its symbolic expressions directly.

use crate::gains_arg::{Alpha, GainArgs, parse_alpha};
use crate::numbers::{Numbers, parse_assignment, parse_list, rows};
use anyhow::Result;
use biped::GaitFile;
use biped::Model;
use biped_model::RobotVisitor;
use biped_runtime::hzd::VirtualConstraints;
use biped_runtime::hzd::{Gains, HzdController};
use biped_runtime::impact_map;
use nalgebra::SVector;
use serde::Serialize;
use serde_json::{Value, json};
use std::io::Write;

/// Arguments of `biped eval`.
#[derive(clap::Args)]
pub(crate) struct EvalArgs {
    /// A built-in robot (three_link, compass_gait, rabbit) or a path to a model file.
    #[arg(long, default_value = "three_link")]
    model: String,
    /// Coordinates, comma-separated (rad; negative values are fine: --q=-0.3,0.6,3.3).
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    q: Numbers,
    /// Velocities, comma-separated (rad/s); zero when omitted.
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    dq: Option<Numbers>,
    /// Override a parameter, as name=value; may be repeated.
    #[arg(long = "param", value_parser = parse_assignment)]
    params: Vec<(String, f64)>,
    /// Bezier coefficients of a gait, rows separated by `;` (then `hzd` is printed too).
    #[arg(long, value_parser = parse_alpha, allow_hyphen_values = true, requires_all = ["theta_plus", "theta_minus"])]
    alpha: Option<Alpha>,
    /// The gait's phase at the start of a step.
    #[arg(long, allow_hyphen_values = true)]
    theta_plus: Option<f64>,
    /// The gait's phase at the end of a step.
    #[arg(long, allow_hyphen_values = true)]
    theta_minus: Option<f64>,
    #[command(flatten)]
    gains: GainArgs,
    /// Ground slope (rad; positive = downhill in the walking direction), within +-0.5.
    #[arg(long, value_parser = crate::numbers::parse_slope, allow_hyphen_values = true)]
    slope: Option<f64>,
    /// Friction coefficient for the impact's validity check.
    #[arg(long, default_value_t = biped_runtime::DEFAULT_FRICTION)]
    mu: f64,
    /// Print one JSON object with full round-trip precision.
    #[arg(long)]
    json: bool,
}

/// The impact map applied at the state as if the swing foot were on the ground.
#[derive(Serialize, Debug, Clone, PartialEq)]
#[allow(non_snake_case)]
pub(crate) struct ImpactReport {
    q_plus: Vec<f64>,
    dq_plus: Vec<f64>,
    F2: Vec<f64>,
    valid: bool,
    invalid_because: Option<String>,
}

/// Everything `biped eval` reports; matrices are lists of rows.
#[derive(Serialize, Debug, Clone, PartialEq)]
#[allow(non_snake_case)]
pub(crate) struct EvalReport {
    model: String,
    slope: f64,
    q: Vec<f64>,
    dq: Vec<f64>,
    D: Vec<Vec<f64>>,
    C: Vec<Vec<f64>>,
    Cdq: Vec<f64>,
    G: Vec<f64>,
    B: Vec<Vec<f64>>,
    kinetic_energy: f64,
    potential_energy: f64,
    swing_foot: Vec<f64>,
    swing_foot_jacobian: Vec<Vec<f64>>,
    De: Vec<Vec<f64>>,
    E2: Vec<Vec<f64>>,
    impact: ImpactReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    hzd: Option<Value>,
}

pub(crate) fn run(args: &EvalArgs, out: &mut dyn Write) -> Result<()> {
    let model = Model::resolve(&args.model)?;
    let q = args.q.0.clone();
    let dq = args.dq.as_ref().map_or_else(|| vec![0.0; q.len()], |d| d.0.clone());
    model.check_state("--q", &q)?;
    model.check_state("--dq", &dq)?;
    let parameters = model.parameters(&args.params)?;
    let gait = match &args.alpha {
        None => None,
        Some(rows) => {
            model.require_hzd()?;
            let (theta_plus, theta_minus) = (args.theta_plus.unwrap_or(f64::NAN), args.theta_minus.unwrap_or(f64::NAN));
            Some(GaitFile { slope: args.slope, ..GaitFile::from_rows(model.name(), rows.0.clone(), theta_plus, theta_minus) })
        }
    };
    let slope = args.slope.unwrap_or(0.0);
    let report = model.visit(
        &parameters,
        slope,
        AtState { slope, q: &q, dq: &dq, mu: args.mu, gait: gait.as_ref(), gains: args.gains.gains()? },
    )??;
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        print_text(&report, out)?;
    }
    Ok(())
}

struct AtState<'a> {
    slope: f64,
    q: &'a [f64],
    dq: &'a [f64],
    mu: f64,
    gait: Option<&'a GaitFile>,
    gains: Gains,
}

impl RobotVisitor for AtState<'_> {
    type Output = Result<EvalReport>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Result<EvalReport> {
        let q = SVector::<f64, N>::from_column_slice(self.q);
        let dq = SVector::<f64, N>::from_column_slice(self.dq);
        let terms = robot.dynamics_terms(&q, &dq);
        let impact = impact_map(robot, &q, &dq, self.mu)?;
        let hzd = match self.gait {
            None => None,
            Some(file) => {
                let gait = file.gait::<M>()?;
                let t = HzdController::new(robot, &gait, self.gains).terms(&q, &dq)?;
                let vector = |v: &SVector<f64, M>| v.iter().copied().collect::<Vec<f64>>();
                Some(json!({
                    "s": t.s,
                    "h": vector(&t.h),
                    "dh_dq": rows(&t.dh_dq),
                    "Lfh": vector(&t.lfh),
                    "LgLfh": rows(&t.lglfh),
                    "Lf2h": vector(&t.lf2h),
                    "u_star": vector(&t.u_star),
                    "v": vector(&t.v),
                    "u": vector(&t.u),
                    "condition": t.condition,
                }))
            }
        };
        Ok(EvalReport {
            model: robot.name().to_owned(),
            slope: self.slope,
            q: self.q.to_vec(),
            dq: self.dq.to_vec(),
            D: rows(&terms.mass_matrix),
            C: rows(&robot.coriolis_matrix(&q, &dq)),
            Cdq: terms.coriolis_times_dq.iter().copied().collect(),
            G: terms.gravity_vector.iter().copied().collect(),
            B: rows(&robot.input_matrix(&q)),
            kinetic_energy: robot.kinetic_energy(&q, &dq),
            potential_energy: robot.potential_energy(&q),
            swing_foot: robot.swing_foot(&q).iter().copied().collect(),
            swing_foot_jacobian: rows(&robot.swing_foot_jacobian(&q)),
            De: rows(&robot.extended_mass_matrix(&q)),
            E2: rows(&robot.extended_swing_foot_jacobian(&q)),
            impact: ImpactReport {
                q_plus: impact.q_plus.iter().copied().collect(),
                dq_plus: impact.dq_plus.iter().copied().collect(),
                F2: impact.impulse.iter().copied().collect(),
                valid: impact.validity.is_ok(),
                invalid_because: impact.validity.err().map(|e| e.to_string()),
            },
            hzd,
        })
    }
}

fn print_text(r: &EvalReport, out: &mut dyn Write) -> std::io::Result<()> {
    let matrix = |out: &mut dyn Write, name: &str, m: &[Vec<f64>]| -> std::io::Result<()> {
        writeln!(out, "{name} =")?;
        for row in m {
            let cells: Vec<String> = row.iter().map(|x| format!("{x:>12.6}")).collect();
            writeln!(out, "  [{}]", cells.join(" "))?;
        }
        Ok(())
    };
    let vector = |out: &mut dyn Write, name: &str, v: &[f64]| {
        let cells: Vec<String> = v.iter().map(|x| format!("{x:.6}")).collect();
        writeln!(out, "{name} = [{}]", cells.join(", "))
    };
    writeln!(out, "model {}", r.model)?;
    vector(out, "q", &r.q)?;
    vector(out, "dq", &r.dq)?;
    matrix(out, "D", &r.D)?;
    matrix(out, "C", &r.C)?;
    vector(out, "C dq", &r.Cdq)?;
    vector(out, "G", &r.G)?;
    matrix(out, "B", &r.B)?;
    writeln!(out, "kinetic energy = {:.6} J, potential energy = {:.6} J", r.kinetic_energy, r.potential_energy)?;
    vector(out, "swing foot", &r.swing_foot)?;
    matrix(out, "swing foot Jacobian", &r.swing_foot_jacobian)?;
    matrix(out, "De", &r.De)?;
    matrix(out, "E2", &r.E2)?;
    vector(out, "impact: q+", &r.impact.q_plus)?;
    vector(out, "impact: dq+", &r.impact.dq_plus)?;
    vector(out, "impact: F2", &r.impact.F2)?;
    match &r.impact.invalid_because {
        None => writeln!(out, "impact: physically valid")?,
        Some(why) => writeln!(out, "impact: invalid: {why}")?,
    }
    if let Some(hzd) = &r.hzd {
        writeln!(out, "hzd: {hzd}")?;
    }
    Ok(())
}
