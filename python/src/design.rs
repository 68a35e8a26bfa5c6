//! Gait design, analysis and the passive gait: gaits cross as their files' JSON, results as
//! the command line's `--json` records.

use crate::errors::{to_py, value_error};
use crate::robot::Robot;
use biped::design::{GainChoice, Target, design_toward};
use biped::{GaitFile, Problem};
use biped_runtime::hzd::Gains;
use biped_runtime::hzd::poincare::{JacobianMethod, PoincareConfig};
use pyo3::prelude::*;

/// A gait file's JSON, checked against the robot.
pub(crate) fn gait_file(robot: &Robot, json: &str) -> PyResult<GaitFile> {
    let file = GaitFile::parse(json, "<gait>").map_err(to_py)?;
    file.check_model(robot.model.name()).map_err(|e| to_py(e.into()))?;
    Ok(file)
}

/// `(kp, kd)` checked, else the gait file's, else the default.
pub(crate) fn gains(given: Option<(f64, f64)>, file: Option<&GaitFile>) -> PyResult<Gains> {
    match given {
        Some((kp, kd)) if kp > 0.0 && kd > 0.0 && kp.is_finite() && kd.is_finite() => Ok(Gains { kp, kd }),
        Some((kp, kd)) => Err(value_error(format!("the gains must be positive and finite (kp = {kp}, kd = {kd})"))),
        None => Ok(file.and_then(|f| f.gains).map(Gains::from).unwrap_or_default()),
    }
}

/// A friction coefficient: positive (infinite is a ground that never slips).
pub(crate) fn friction(mu: f64) -> PyResult<f64> {
    if mu > 0.0 { Ok(mu) } else { Err(value_error(format!("mu must be a positive friction coefficient, got {mu}"))) }
}

/// A positive, finite number, or an error naming it.
pub(crate) fn positive(what: &str, value: f64) -> PyResult<f64> {
    if value > 0.0 && value.is_finite() { Ok(value) } else { Err(value_error(format!("{what} must be positive, got {value}"))) }
}

/// A problem given as a dict (its JSON) as a problem file's TOML text.
pub(crate) fn problem_toml(json: &str) -> PyResult<String> {
    let value: toml::Value = serde_json::from_str(json).map_err(|e| value_error(format!("the problem dict is not a TOML table: {e}")))?;
    toml::to_string(&value).map_err(|e| value_error(format!("the problem dict is not a TOML table: {e}")))
}

/// Designs the energy-optimal gait of `problem` (a problem file's TOML text, or with
/// `problem_is_json` a dict's JSON; the robot's built-in problem when `None`) at `speed` on `slope` (the problem's when `None`), by
/// continuation from the problem's own speed and slope when the guess alone does not converge;
/// the gains `gains`, else searched. Returns the gait file's JSON.
#[pyfunction]
#[pyo3(signature = (robot, problem = None, problem_file = "<problem>", problem_is_json = false, speed = None, slope = None, max_torque = None,
    mu = None, gains = None))]
pub(crate) fn design(
    py: Python<'_>,
    robot: &Robot,
    problem: Option<&str>,
    problem_file: &str,
    problem_is_json: bool,
    speed: Option<f64>,
    slope: Option<f64>,
    max_torque: Option<f64>,
    mu: Option<f64>,
    gains: Option<(f64, f64)>,
) -> PyResult<String> {
    let model = &robot.model;
    model.require_hzd().map_err(to_py)?;
    let mut problem = match problem {
        Some(json) if problem_is_json => Problem::parse(model.spec(), &problem_toml(json)?, problem_file).map_err(to_py)?,
        Some(text) => Problem::parse(model.spec(), text, problem_file).map_err(to_py)?,
        None => Problem::built_in(model.spec()).map_err(to_py)?,
    };
    if let Some(v) = max_torque {
        problem.problem.max_torque = positive("max_torque", v)?;
    }
    if let Some(v) = mu {
        problem.problem.friction = positive("mu", v)?;
    }
    let speed = speed.map(|v| positive("speed", v)).transpose()?.unwrap_or(problem.problem.speed);
    let slope = slope.unwrap_or(problem.slope);
    let choice = match gains {
        Some(given) => GainChoice::Fixed(self::gains(Some(given), None)?),
        None => GainChoice::Search(problem.gains),
    };
    let (model, parameters) = robot.snapshot();
    let continued = py
        .detach(move || {
            design_toward(&model, &parameters, &problem, None, Target { speed, slope }, &choice, &mut |_, _| {
                std::ops::ControlFlow::Continue(())
            })
        })
        .map_err(to_py)?;
    Ok(continued.file.to_json())
}

/// `biped analyze --json`'s record of the gait (its file's JSON) under `gains` (else the
/// file's) on `slope` (else the file's); the step map's Jacobian exact, or by central
/// differences when `jacobian == "differences"`.
#[pyfunction]
#[pyo3(signature = (robot, gait, gains = None, slope = None, jacobian = "exact"))]
pub(crate) fn analyze(
    py: Python<'_>,
    robot: &Robot,
    gait: &str,
    gains: Option<(f64, f64)>,
    slope: Option<f64>,
    jacobian: &str,
) -> PyResult<String> {
    let file = gait_file(robot, gait)?;
    let gains = self::gains(gains, Some(&file))?;
    let slope = file.slope_or(slope);
    let method = match jacobian {
        "exact" => JacobianMethod::Exact,
        "differences" => JacobianMethod::CentralDifferences(1e-5),
        other => return Err(value_error(format!("jacobian is \"exact\" or \"differences\", got {other:?}"))),
    };
    let poincare = PoincareConfig { jacobian: method, ..PoincareConfig::default() };
    let (model, parameters) = robot.snapshot();
    let record = py.detach(move || biped::analysis::analyze(&model, &parameters, &file, gains, slope, &poincare)).map_err(to_py)?;
    serde_json::to_string(&record).map_err(|e| value_error(e.to_string()))
}

/// `biped passive --json`'s record of the passive gait on `slope`, from `guess` (a post-impact
/// `[q; dq]`) or a start found by walking.
#[pyfunction]
#[pyo3(signature = (robot, slope, guess = None, mu = biped_runtime::DEFAULT_FRICTION))]
pub(crate) fn passive(py: Python<'_>, robot: &Robot, slope: f64, guess: Option<Vec<f64>>, mu: f64) -> PyResult<String> {
    friction(mu)?;
    let (model, parameters) = robot.snapshot();
    let record = py.detach(move || biped::passive::find(&model, &parameters, slope, guess.as_deref(), mu)).map_err(to_py)?;
    Ok(record.to_string())
}

/// Checks a gait file's JSON against the robot (its model, its coefficients' shape) and returns
/// it as the gait file the command line writes.
#[pyfunction]
pub(crate) fn check_gait(robot: &Robot, gait: &str) -> PyResult<String> {
    let file = gait_file(robot, gait)?;
    robot.model.visit(&robot.parameters, 0.0, Shape(&file)).map_err(to_py)?.map_err(|e| to_py(e.into()))?;
    Ok(file.to_json())
}

/// The coefficients' shape against the robot's outputs.
struct Shape<'a>(&'a GaitFile);

impl biped_model::RobotVisitor for Shape<'_> {
    type Output = Result<(), biped_runtime::hzd::GaitError>;

    fn visit<R: biped_runtime::hzd::VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        self,
        _: &R,
    ) -> Self::Output {
        self.0.gait::<M>().map(|_| ())
    }
}
