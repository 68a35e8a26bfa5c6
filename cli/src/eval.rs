//! `biped eval`: the equations of motion at one state, from generated code or, for a model
//! file given by path, from its symbolic expressions directly.

use crate::model_arg::{Model, ModelChoice};
use crate::numbers::{Numbers, parse_assignment, parse_list, rows};
use anyhow::Result;
use biped_codegen::mechanics::{self, Matrix};
use biped_codegen::symbolic::{Evaluator, Poly};
use biped_model::RobotVisitor;
use biped_runtime::Robot;
use nalgebra::SVector;
use serde::Serialize;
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
    /// Print one JSON object with full round-trip precision.
    #[arg(long)]
    json: bool,
}

/// Everything `biped eval` reports; matrices are lists of rows.
#[derive(Serialize, Debug, Clone, PartialEq)]
#[allow(non_snake_case)]
pub(crate) struct EvalReport {
    model: String,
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
}

pub(crate) fn run(args: &EvalArgs, out: &mut dyn Write) -> Result<()> {
    let model = Model::resolve(&args.model)?;
    let q = args.q.0.clone();
    let dq = args.dq.as_ref().map_or_else(|| vec![0.0; q.len()], |d| d.0.clone());
    model.check_len("--q", &q)?;
    model.check_len("--dq", &dq)?;
    let parameters = model.parameters(&args.params)?;
    let report = match &model.choice {
        ModelChoice::BuiltIn(file) => biped_model::visit(file.name, &parameters, AtState { q: &q, dq: &dq })?,
        ModelChoice::File => symbolic(&model, &parameters, &q, &dq)?,
    };
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        print_text(&report, out)?;
    }
    Ok(())
}

struct AtState<'a> {
    q: &'a [f64],
    dq: &'a [f64],
}

impl RobotVisitor for AtState<'_> {
    type Output = EvalReport;

    fn visit<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> EvalReport {
        let q = SVector::<f64, N>::from_column_slice(self.q);
        let dq = SVector::<f64, N>::from_column_slice(self.dq);
        let terms = robot.dynamics_terms(&q, &dq);
        EvalReport {
            model: robot.name().to_owned(),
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
        }
    }
}

/// Evaluates the derivation of a model file directly, without generated code.
fn symbolic(model: &Model, parameters: &[f64], q: &[f64], dq: &[f64]) -> Result<EvalReport> {
    let mech = mechanics::derive(&model.spec)?;
    let point = mech.point(parameters, q, dq);
    let mut at = Evaluator::new(&mech.pool, &point);
    let mut vector = |v: &[Poly]| v.iter().map(|p| at.eval(p)).collect::<Vec<f64>>();
    let matrix = |m: &Matrix, vector: &mut dyn FnMut(&[Poly]) -> Vec<f64>| m.iter().map(|r| vector(r)).collect::<Vec<_>>();
    Ok(EvalReport {
        model: model.spec.name.clone(),
        q: q.to_vec(),
        dq: dq.to_vec(),
        D: matrix(&mech.mass_matrix, &mut vector),
        C: matrix(&mech.coriolis_matrix, &mut vector),
        Cdq: vector(&mech.coriolis_times_dq),
        G: vector(&mech.gravity_vector),
        B: matrix(&mech.input_matrix, &mut vector),
        kinetic_energy: vector(std::slice::from_ref(&mech.kinetic_energy))[0],
        potential_energy: vector(std::slice::from_ref(&mech.potential_energy))[0],
        swing_foot: vector(&mech.swing_foot),
        swing_foot_jacobian: matrix(&mech.swing_foot_jacobian, &mut vector),
        De: matrix(&mech.extended_mass_matrix, &mut vector),
        E2: matrix(&mech.extended_swing_foot_jacobian, &mut vector),
    })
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
    matrix(out, "E2", &r.E2)
}
