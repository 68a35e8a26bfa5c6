//! Gait-design problem files (TOML): a robot's bounds, clearance and initial guess as data,
//! so that a new robot needs a file, not code. The built-in ones live in `model/problems/`;
//! the format is documented in `model/README.md`.

use crate::error::Error;
use biped_codegen::RobotSpec;
use biped_codegen::mechanics::linear_in_coordinates;
use biped_codegen::spec::SourceMap;
use biped_model::PROBLEM_FILES;
use biped_runtime::ground::check_slope;
use biped_runtime::hzd::design::{Clearance, ConfigurationBound, DesignStart, GaitProblem, Interval, JointSpeedLimit};
use biped_runtime::hzd::{GainSearch, GaitError, check_rows};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use toml::Spanned;

/// What is wrong with a design-problem file; every variant names the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProblemError {
    /// Not valid TOML, or a key of the wrong type or unknown (the message says which).
    #[error("{file}: {message}")]
    Syntax {
        /// The file.
        file: String,
        /// The TOML reader's message, with the line.
        message: String,
    },
    /// The file is for another robot.
    #[error("{file} is the design problem of `{found}`, not of `{expected}`")]
    WrongModel {
        /// The file.
        file: String,
        /// The robot it names.
        found: String,
        /// The robot it was read for.
        expected: String,
    },
    /// A number out of its range.
    #[error("{file}: {key} must be {range}, got {value}")]
    OutOfRange {
        /// The file.
        file: String,
        /// The key.
        key: String,
        /// What it must be.
        range: &'static str,
        /// What it is.
        value: f64,
    },
    /// A clearance neither "ahead" nor a profile.
    #[error("{file}: clearance `{found}` is neither \"ahead\" nor {{ peak = .., power = .. }}")]
    Clearance {
        /// The file.
        file: String,
        /// What it says.
        found: String,
    },
    /// A bound whose expression is not linear in the coordinates.
    #[error("{file}: bound `{bound}`: `{expression}` is not linear in the coordinates (with numeric coefficients)")]
    NonLinearBound {
        /// The file.
        file: String,
        /// The bound's name.
        bound: String,
        /// Its expression.
        expression: String,
    },
    /// A bound whose limits are not ordered.
    #[error("{file}: bound `{bound}` has lower {lower} not below upper {upper}")]
    EmptyBound {
        /// The file.
        file: String,
        /// The bound's name.
        bound: String,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// An initial guess of the wrong shape or with a non-finite number.
    #[error("{file}: [initial]: {error}")]
    Initial {
        /// The file.
        file: String,
        /// What is wrong.
        error: GaitError,
    },
    /// A robot with no built-in problem.
    #[error("there is no built-in design problem for `{model}` (there are for {available}); give one with a problem file")]
    NoBuiltIn {
        /// The robot.
        model: String,
        /// The robots that have one.
        available: String,
    },
}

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
    max_joint_speed: Option<f64>,
    #[serde(default)]
    joint_speed: BTreeMap<Spanned<String>, f64>,
    max_impact_foot_speed: Option<f64>,
    step_length: Option<RawRange>,
    period: Option<RawRange>,
    min_hip_height: Option<f64>,
    clearance: Option<RawClearance>,
    #[serde(default)]
    bounds: Vec<RawBound>,
    initial: RawInitial,
    gains: Option<RawGains>,
}

/// `[gains]`: the range of output time constants the design may choose from, and the margin.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGains {
    eps_min: Option<f64>,
    eps_max: Option<f64>,
    margin: Option<f64>,
    max_transverse: Option<f64>,
}

/// `0.3` or `[0.25, 0.35]`.
#[derive(Deserialize)]
#[serde(untagged)]
enum RawRange {
    Value(f64),
    Range([f64; 2]),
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

/// A design problem with where its design starts and the slope it is for.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The problem.
    pub problem: GaitProblem,
    /// The initial guess: Bezier columns `2..=degree` as rows (one per output), `theta-` and
    /// the pre-impact phase rate.
    pub initial: InitialGuess,
    /// The ground slope to design on (rad, positive downhill).
    pub slope: f64,
    /// How the design chooses its output gains (`[gains]`).
    pub gains: GainSearch,
}

/// A problem file's `[initial]`, before the robot's number of outputs is known.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialGuess {
    /// Bezier columns `2..=degree`, one row per output (columns 0 and 1 follow from impact
    /// invariance).
    pub columns: Vec<Vec<f64>>,
    /// `theta-`.
    pub theta_minus: f64,
    /// The pre-impact phase rate `dtheta-` (1/s).
    pub dtheta_minus: f64,
}

impl InitialGuess {
    /// The guess a design start makes, as rows.
    pub fn from_start<const M: usize>(start: &DesignStart<M>) -> Self {
        let columns = (0..M).map(|i| start.columns.iter().map(|c| c[i]).collect()).collect();
        Self { columns, theta_minus: start.theta_minus, dtheta_minus: start.dtheta_minus }
    }

    /// The typed design start for a robot of `M` outputs.
    pub fn start<const M: usize>(&self) -> Result<DesignStart<M>, GaitError> {
        DesignStart::from_rows(&self.columns, self.theta_minus, self.dtheta_minus)
    }

    /// The Bezier degree of the gaits it leads to.
    pub fn degree(&self) -> usize {
        self.columns.first().map_or(0, Vec::len) + 1
    }

    /// The guess for Bezier polynomials of degree `degree` (at least 2): each output's control
    /// polygon (columns 2 up) resampled linearly, its first and last points kept. A polynomial's
    /// control points lie near its curve, so this is a guess of the same shape, not the same
    /// curve (only degree elevation would be exact, and it needs columns 0 and 1, which follow
    /// from the design).
    pub fn with_degree(&self, degree: usize) -> Self {
        let count = degree.max(2) - 1;
        let resample = |row: &Vec<f64>| -> Vec<f64> {
            let last = row.len().saturating_sub(1);
            (0..count)
                .map(|j| {
                    let at = if count == 1 { 0.0 } else { j as f64 * last as f64 / (count - 1) as f64 };
                    let (i, w) = ((at.floor() as usize).min(last), at - at.floor());
                    let next = (i + 1).min(last);
                    row.get(i).map_or(0.0, |a| a * (1.0 - w) + row[next] * w)
                })
                .collect()
        };
        Self { columns: self.columns.iter().map(resample).collect(), ..self.clone() }
    }
}

impl Problem {
    /// The built-in problem of the built-in robot `name`.
    pub fn for_built_in(name: &str) -> Result<Self, Error> {
        let model = crate::Model::built_in(name)
            .ok_or_else(|| Error::UnknownModel { name: name.to_owned(), available: crate::model::built_in_names() })??;
        Self::built_in(model.spec())
    }

    /// The built-in problem of a model.
    pub fn built_in(spec: &RobotSpec) -> Result<Self, Error> {
        let Some(file) = PROBLEM_FILES.iter().find(|p| p.model == spec.name) else {
            let names: Vec<_> = PROBLEM_FILES.iter().map(|p| p.model).collect();
            return Err(ProblemError::NoBuiltIn { model: spec.name.clone(), available: names.join(", ") }.into());
        };
        Self::parse(spec, file.source, file.path)
    }

    /// Reads a problem file.
    pub fn read(spec: &RobotSpec, path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(Error::reading(path))?;
        Self::parse(spec, &text, &path.display().to_string())
    }

    /// Parses a problem file for the robot of `spec`; errors name the file and the place.
    pub fn parse(spec: &RobotSpec, text: &str, file: &str) -> Result<Self, Error> {
        let raw: RawProblem = toml::from_str(text).map_err(|e| ProblemError::Syntax { file: file.to_owned(), message: e.to_string() })?;
        if raw.model != spec.name {
            return Err(ProblemError::WrongModel { file: file.to_owned(), found: raw.model, expected: spec.name.clone() }.into());
        }
        let out_of_range = |key: &str, range, value| ProblemError::OutOfRange { file: file.to_owned(), key: key.to_owned(), range, value };
        let positive = |name: &str, v: f64| if v > 0.0 && v.is_finite() { Ok(v) } else { Err(out_of_range(name, "positive", v)) };
        let mut problem = GaitProblem::new(positive("speed", raw.speed)?);
        problem.max_torque = positive("max_torque", raw.max_torque.unwrap_or(problem.max_torque))?;
        problem.friction = positive("friction", raw.friction.unwrap_or(problem.friction))?;
        problem.min_normal_force = positive("min_normal_force", raw.min_normal_force.unwrap_or(problem.min_normal_force))?;
        problem.min_foot_speed = positive("min_foot_speed", raw.min_foot_speed.unwrap_or(problem.min_foot_speed))?;
        problem.min_step_length = positive("min_step_length", raw.min_step_length.unwrap_or(problem.min_step_length))?;
        problem.max_delta_zero_sq = positive("max_delta_zero_sq", raw.max_delta_zero_sq.unwrap_or(problem.max_delta_zero_sq))?;
        if problem.max_delta_zero_sq >= 1.0 {
            return Err(out_of_range("max_delta_zero_sq", "below 1 (an exponentially stable gait)", problem.max_delta_zero_sq).into());
        }
        problem.intervals = raw.intervals.unwrap_or(problem.intervals);
        if !(4..=256).contains(&problem.intervals) {
            return Err(out_of_range("intervals", "in 4..=256", problem.intervals as f64).into());
        }
        let Some(clearance) = raw.clearance else {
            let message = "missing key `clearance`: \"ahead\" for straight legs, or { peak = 0.05, power = 2.0 } for legs with knees";
            return Err(SourceMap::new(file, text).error_at(0, message).into());
        };
        problem.clearance = match clearance {
            RawClearance::Named(name) if name == "ahead" => Clearance::Ahead,
            RawClearance::Named(found) => return Err(ProblemError::Clearance { file: file.to_owned(), found }.into()),
            RawClearance::Profile { peak, power } => {
                Clearance::Profile { peak: positive("clearance peak", peak)?, power: positive("clearance power", power)? }
            }
        };
        for b in raw.bounds {
            let expr = spec.parse_expression(b.expression.get_ref(), file, text, b.expression.span())?;
            let (row, offset) = linear_in_coordinates(spec, &expr, &spec.default_parameters()).ok_or_else(|| {
                ProblemError::NonLinearBound { file: file.to_owned(), bound: b.name.clone(), expression: b.expression.get_ref().clone() }
            })?;
            if b.lower.is_nan() || b.upper.is_nan() || b.lower >= b.upper {
                return Err(ProblemError::EmptyBound { file: file.to_owned(), bound: b.name, lower: b.lower, upper: b.upper }.into());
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
        let n = spec.coordinates.len();
        let mut speeds: Vec<Option<f64>> = vec![raw.max_joint_speed; n];
        if let Some(v) = raw.max_joint_speed {
            positive("max_joint_speed", v)?;
        }
        for (name, &limit) in &raw.joint_speed {
            let Some(i) = spec.coordinates.iter().position(|c| c == name.get_ref()) else {
                let message = format!(
                    "joint_speed: `{}` is not a coordinate (the coordinates are {}){}",
                    name.get_ref(),
                    spec.coordinates.join(", "),
                    biped_codegen::did_you_mean(name.get_ref(), spec.coordinates.iter().map(String::as_str))
                );
                return Err(SourceMap::new(file, text).error(&name.span(), message).into());
            };
            speeds[i] = Some(positive(&format!("joint_speed.{}", name.get_ref()), limit)?);
        }
        problem.joint_speed_limits = speeds
            .iter()
            .enumerate()
            .filter_map(|(i, l)| l.map(|limit| JointSpeedLimit { name: spec.coordinates[i].clone(), coordinate: i, limit }))
            .collect();
        problem.max_impact_foot_speed = raw.max_impact_foot_speed.map(|v| positive("max_impact_foot_speed", v)).transpose()?;
        problem.min_hip_height = raw.min_hip_height.map(|v| positive("min_hip_height", v)).transpose()?;
        let range = |key: &str, raw: RawRange| -> Result<Interval, ProblemError> {
            let (lower, upper) = match raw {
                RawRange::Value(v) => (v, v),
                RawRange::Range([a, b]) => (a, b),
            };
            positive(key, lower)?;
            positive(key, upper)?;
            if lower > upper {
                return Err(out_of_range(key, "a range [lower, upper] with lower <= upper", lower));
            }
            Ok(Interval { lower, upper })
        };
        problem.step_length = raw.step_length.map(|r| range("step_length", r)).transpose()?;
        problem.period = raw.period.map(|r| range("period", r)).transpose()?;
        let initial =
            InitialGuess { columns: raw.initial.columns, theta_minus: raw.initial.theta_minus, dtheta_minus: raw.initial.dtheta_minus };
        // The shape and finiteness checks of the typed start, for the number of outputs the model has.
        let outputs = spec.hzd.as_ref().map_or(0, |h| h.outputs.len());
        let initial_error = |error| ProblemError::Initial { file: file.to_owned(), error };
        check_rows(&initial.columns, outputs, 1, 2).map_err(initial_error)?;
        if !(initial.theta_minus.is_finite() && initial.dtheta_minus.is_finite()) {
            return Err(initial_error(GaitError::NonFinite).into());
        }
        let slope = raw.slope.unwrap_or(0.0);
        check_slope(slope).map_err(|_| out_of_range("slope", "a finite number of radians within +-0.5", slope))?;
        let mut gains = GainSearch::default();
        if let Some(raw) = raw.gains {
            gains.eps_min = positive("gains eps_min", raw.eps_min.unwrap_or(gains.eps_min))?;
            gains.eps_max = positive("gains eps_max", raw.eps_max.unwrap_or(gains.eps_max))?;
            gains.margin = raw.margin.unwrap_or(gains.margin);
            gains.max_transverse = raw.max_transverse.unwrap_or(gains.max_transverse);
            if !(gains.max_transverse > 0.0 && gains.max_transverse < 1.0) {
                return Err(out_of_range("gains max_transverse", "in (0, 1)", gains.max_transverse).into());
            }
            if !(0.0..1.0).contains(&gains.margin) {
                return Err(out_of_range("gains margin", "in [0, 1)", gains.margin).into());
            }
            if gains.eps_min > gains.eps_max {
                return Err(out_of_range("gains eps_min", "at most eps_max", gains.eps_min).into());
            }
        }
        Ok(Self { problem, initial, slope, gains })
    }
}
