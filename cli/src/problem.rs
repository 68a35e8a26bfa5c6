//! Gait-design problem files (TOML): a robot's bounds, clearance and initial guess as data,
//! so that a new robot needs a file, not code. The built-in ones live in `model/problems/`.

use anyhow::{Context, Result, anyhow, bail};
use biped_codegen::RobotSpec;
use biped_model::PROBLEM_FILES;
use biped_runtime::hzd::design::{Clearance, ConfigurationBound, GaitProblem};
use serde::Deserialize;
use std::path::Path;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProblem {
    model: String,
    speed: f64,
    max_torque: Option<f64>,
    friction: Option<f64>,
    min_normal_force: Option<f64>,
    min_foot_speed: Option<f64>,
    min_step_length: Option<f64>,
    max_delta_zero_sq: Option<f64>,
    intervals: Option<usize>,
    slope: Option<f64>,
    clearance: RawClearance,
    #[serde(default)]
    bounds: Vec<RawBound>,
    initial: RawInitial,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawClearance {
    /// `"ahead"`.
    Named(String),
    /// `{ peak = 0.05, power = 2 }`.
    Profile { peak: f64, power: f64 },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBound {
    name: String,
    expression: Spanned<String>,
    lower: f64,
    upper: f64,
    #[serde(default)]
    from_vertical: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    columns: Vec<Vec<f64>>,
    theta_minus: f64,
    dtheta_minus: f64,
}

/// A design problem with its initial guess.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The problem.
    pub problem: GaitProblem,
    /// Full Bezier rows of the initial guess (columns 0 and 1 zero: impact invariance sets them).
    pub rows: Vec<Vec<f64>>,
    /// Its `theta-`.
    pub theta_minus: f64,
    /// Its pre-impact phase rate.
    pub dtheta_minus: f64,
    /// The ground slope to design on (rad, positive downhill).
    pub slope: f64,
}

impl Problem {
    /// The built-in problem of the built-in model `name` (for tests and benchmarks).
    pub fn for_built_in(name: &str) -> Result<Self> {
        let file = biped_model::MODEL_FILES.iter().find(|m| m.name == name).ok_or_else(|| anyhow!("no built-in model `{name}`"))?;
        Self::built_in(&RobotSpec::parse(file.source, file.path)?)
    }

    /// The built-in problem of a model.
    pub fn built_in(spec: &RobotSpec) -> Result<Self> {
        let Some(file) = PROBLEM_FILES.iter().find(|p| p.model == spec.name) else {
            let names: Vec<_> = PROBLEM_FILES.iter().map(|p| p.model).collect();
            bail!(
                "there is no built-in design problem for `{}` (there are for {}); give one with --problem FILE",
                spec.name,
                names.join(", ")
            );
        };
        Self::parse(spec, file.source, file.path)
    }

    /// Reads a problem file.
    pub fn read(spec: &RobotSpec, path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::parse(spec, &text, &path.display().to_string())
    }

    /// Parses a problem file for the robot of `spec`; errors name the file and the place.
    pub fn parse(spec: &RobotSpec, text: &str, file: &str) -> Result<Self> {
        let raw: RawProblem = toml::from_str(text).map_err(|e| anyhow!("{file}: {e}"))?;
        if raw.model != spec.name {
            bail!("{file} is the design problem of `{}`, not of `{}`", raw.model, spec.name);
        }
        let positive =
            |name: &str, v: f64| if v > 0.0 && v.is_finite() { Ok(v) } else { Err(anyhow!("{file}: {name} must be positive, got {v}")) };
        let mut problem = GaitProblem::new(positive("speed", raw.speed)?);
        problem.max_torque = positive("max_torque", raw.max_torque.unwrap_or(problem.max_torque))?;
        problem.friction = positive("friction", raw.friction.unwrap_or(problem.friction))?;
        problem.min_normal_force = positive("min_normal_force", raw.min_normal_force.unwrap_or(problem.min_normal_force))?;
        problem.min_foot_speed = positive("min_foot_speed", raw.min_foot_speed.unwrap_or(problem.min_foot_speed))?;
        problem.min_step_length = positive("min_step_length", raw.min_step_length.unwrap_or(problem.min_step_length))?;
        problem.max_delta_zero_sq = positive("max_delta_zero_sq", raw.max_delta_zero_sq.unwrap_or(problem.max_delta_zero_sq))?;
        if problem.max_delta_zero_sq >= 1.0 {
            bail!("{file}: max_delta_zero_sq must be below 1 (an exponentially stable gait), got {}", problem.max_delta_zero_sq);
        }
        problem.intervals = raw.intervals.unwrap_or(problem.intervals);
        if !(4..=256).contains(&problem.intervals) {
            bail!("{file}: intervals must lie in 4..=256, got {}", problem.intervals);
        }
        problem.clearance = match raw.clearance {
            RawClearance::Named(name) if name == "ahead" => Clearance::Ahead,
            RawClearance::Named(other) => bail!("{file}: clearance `{other}` is neither \"ahead\" nor {{ peak = .., power = .. }}"),
            RawClearance::Profile { peak, power } => {
                Clearance::Profile { peak: positive("clearance peak", peak)?, power: positive("clearance power", power)? }
            }
        };
        for b in raw.bounds {
            let expr = spec.parse_expression(b.expression.get_ref(), file, text, b.expression.span())?;
            let (row, offset) = linear(&expr, spec)
                .ok_or_else(|| anyhow!("{file}: bound `{}`: `{}` is not linear in the coordinates", b.name, b.expression.get_ref()))?;
            if b.lower.is_nan() || b.upper.is_nan() || b.lower >= b.upper {
                bail!("{file}: bound `{}` has lower {} not below upper {}", b.name, b.lower, b.upper);
            }
            problem.bounds.push(ConfigurationBound {
                name: b.name,
                row,
                offset,
                lower: b.lower,
                upper: b.upper,
                from_vertical: b.from_vertical,
            });
        }
        let outputs = spec.hzd.as_ref().map_or(0, |h| h.outputs.len());
        let initial = raw.initial;
        if initial.columns.len() != outputs || initial.columns.iter().any(|r| r.len() != initial.columns[0].len() || r.is_empty()) {
            bail!("{file}: [initial] columns needs {outputs} rows (one per output) of equal length (columns 2..=degree)");
        }
        if initial.columns.iter().flatten().chain([&initial.theta_minus, &initial.dtheta_minus]).any(|v| !v.is_finite()) {
            bail!("{file}: [initial] holds a non-finite number");
        }
        let rows = initial.columns.iter().map(|r| [0.0, 0.0].into_iter().chain(r.iter().copied()).collect()).collect();
        let slope = raw.slope.unwrap_or(0.0);
        crate::model_arg::parse_slope(&slope.to_string()).map_err(|e| anyhow!("{file}: slope: {e}"))?;
        Ok(Self { problem, rows, theta_minus: initial.theta_minus, dtheta_minus: initial.dtheta_minus, slope })
    }
}

/// `row . q + offset` of an expression linear in `q` (checked at seeded points), at the
/// model's default parameters.
fn linear(expr: &biped_codegen::spec::Expr, spec: &RobotSpec) -> Option<(Vec<f64>, f64)> {
    let parameters = spec.default_parameters();
    let n = spec.coordinates.len();
    let at = |q: &[f64]| expr.eval(&parameters, q);
    let offset = at(&vec![0.0; n]);
    let row: Vec<f64> = (0..n).map(|i| at(&(0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect::<Vec<_>>()) - offset).collect();
    let probes = [0.3, -1.7, 2.9, 0.45, -0.8, 1.3, -2.2];
    let q: Vec<f64> = (0..n).map(|i| probes[i % probes.len()] * (1.0 + i as f64)).collect();
    let predicted = row.iter().zip(&q).map(|(r, x)| r * x).sum::<f64>() + offset;
    ((at(&q) - predicted).abs() <= 1e-9 * (1.0 + predicted.abs())).then_some((row, offset))
}
