//! Gait files (JSON) and the analysis record, typed. A gait file has at least `model`, `alpha`
//! (one row per output), `theta_plus` and `theta_minus`; `biped optimize` writes the others
//! (the design, its analysis). Readers need only the first four. The format is documented in
//! README.md ("Gait files").

use crate::error::Error;
use biped_runtime::Robot;
use biped_runtime::hzd::design::{DesignStart, DesignedGait, FINE_GRID};
use biped_runtime::hzd::{Gains, Gait, GaitAnalysis, GaitError};
use biped_runtime::variational::FixedPointSensitivity;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// A gait file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaitFile {
    /// The robot the gait is for.
    pub model: String,
    /// Bezier coefficients, one row per output.
    pub alpha: Vec<Vec<f64>>,
    /// Phase at the start of a step.
    pub theta_plus: f64,
    /// Phase at the end of a step.
    pub theta_minus: f64,
    /// The pre-impact phase rate of its orbit (1/s), when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dtheta_minus: Option<f64>,
    /// The ground slope the gait was designed for (rad, positive downhill); level when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slope: Option<f64>,
    /// `J` (N^2 m s), as the design computed it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
    /// Average speed (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    /// Step length (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_length: Option<f64>,
    /// Step period (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period: Option<f64>,
    /// `delta_zero^2`, the restricted Poincare map's slope.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta_zero_sq: Option<f64>,
    /// Stable in full order under `gains`: `hzd_stable` and every full-order eigenvalue inside
    /// the unit circle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stable: Option<bool>,
    /// The zero dynamics' orbit exists and `delta_zero^2 < 1` (necessary for `stable`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hzd_stable: Option<bool>,
    /// Peak torque per motor on the orbit (N m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_torque: Option<Vec<f64>>,
    /// The pre-impact state of the orbit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixed_point: Option<FixedPoint>,
    /// The smallest margin of each constraint family on the verification grid (scaled as in
    /// the design; non-negative when it holds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constraint_margins: Option<BTreeMap<String, f64>>,
    /// How the solve went.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<SolverRecord>,
    /// Full-order Poincare eigenvalues `[re, im]` under `gains`, largest modulus first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poincare_eigenvalues: Option<Vec<[f64; 2]>>,
    /// Their largest modulus.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectral_radius: Option<f64>,
    /// The same as `stable` (its older name).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exponentially_stable: Option<bool>,
    /// The analysis in one sentence.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict: Option<String>,
    /// The output gains of the analysis, which `walk`, `simulate` and `analyze` use unless told
    /// otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gains: Option<GainsRecord>,
    /// When the design took continuation: each design on the way, the target's last.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continuation: Option<Vec<WaypointRecord>>,
}

/// One design on a continuation path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WaypointRecord {
    /// m/s.
    pub speed: f64,
    /// rad.
    pub slope: f64,
    /// SQP iterations.
    pub iterations: usize,
}

/// A pre-impact state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FixedPoint {
    /// Coordinates.
    pub q_minus: Vec<f64>,
    /// Velocities.
    pub dq_minus: Vec<f64>,
    /// `|P(x*) - x*|` of the full-order map, when it was computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual: Option<f64>,
}

/// The SQP's counters and residuals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverRecord {
    /// Iterations (summed over grid refinements).
    pub iterations: usize,
    /// Evaluations with derivatives.
    pub evaluations: usize,
    /// Evaluations of values alone.
    pub value_evaluations: usize,
    /// Final stationarity.
    pub stationarity: f64,
    /// Final largest violation.
    pub violation: f64,
    /// How the derivatives were computed.
    pub derivatives: String,
    /// Chebyshev intervals of the design grid it converged on.
    pub phase_intervals: usize,
    /// The verification grid.
    pub margins_checked_on: String,
}

/// Output gains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GainsRecord {
    /// Proportional gain (1/s^2).
    pub kp: f64,
    /// Derivative gain (1/s).
    pub kd: f64,
    /// The time constant (s) when the gains are critically damped (`kp = 1/eps^2`, `kd = 2/eps`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eps: Option<f64>,
}

impl From<Gains> for GainsRecord {
    fn from(g: Gains) -> Self {
        let eps = 2.0 / g.kd;
        let critical = (g.kp * eps * eps - 1.0).abs() < 1e-9;
        Self { kp: g.kp, kd: g.kd, eps: critical.then_some(eps) }
    }
}

impl From<GainsRecord> for Gains {
    fn from(g: GainsRecord) -> Self {
        Self { kp: g.kp, kd: g.kd }
    }
}

/// What is wrong with a gait file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GaitFileError {
    /// Not JSON, or without the four keys.
    #[error("{file} is not a gait file (needs model, alpha, theta_plus, theta_minus): {message}")]
    Syntax {
        /// The file.
        file: String,
        /// The JSON reader's message.
        message: String,
    },
    /// For another robot.
    #[error("the gait is for `{found}`, not `{expected}`")]
    WrongModel {
        /// The gait's robot.
        found: String,
        /// The robot asked for.
        expected: String,
    },
}

impl GaitFile {
    /// The bare gait file of `gait` for robot `model`.
    pub fn new<const M: usize>(model: &str, gait: &Gait<M>) -> Self {
        Self::from_rows(model, gait.rows(), gait.theta_plus, gait.theta_minus)
    }

    /// The bare gait file of coefficient rows (one per output) and a phase range.
    pub fn from_rows(model: &str, alpha: Vec<Vec<f64>>, theta_plus: f64, theta_minus: f64) -> Self {
        Self {
            model: model.to_owned(),
            alpha,
            theta_plus,
            theta_minus,
            dtheta_minus: None,
            slope: None,
            cost: None,
            speed: None,
            step_length: None,
            period: None,
            delta_zero_sq: None,
            stable: None,
            hzd_stable: None,
            peak_torque: None,
            fixed_point: None,
            constraint_margins: None,
            solver: None,
            poincare_eigenvalues: None,
            spectral_radius: None,
            exponentially_stable: None,
            verdict: None,
            gains: None,
            continuation: None,
        }
    }

    /// The file of a designed gait with its analysis, on `slope`.
    pub fn designed<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(
        robot: &R,
        designed: &DesignedGait<M>,
        analysis: &GaitAnalysis<N, M>,
        slope: f64,
    ) -> Self {
        let zd = &analysis.zero_dynamics;
        // The smallest margin of each family (over its nodes or pieces).
        let mut margins: BTreeMap<String, f64> = BTreeMap::new();
        for m in &designed.margins {
            let entry = margins.entry(m.family.clone()).or_insert(f64::INFINITY);
            *entry = entry.min(m.value);
        }
        let stats = &designed.stats;
        let analysed = AnalysisRecord::new(robot, analysis, slope);
        Self {
            dtheta_minus: Some(designed.dtheta_minus),
            slope: Some(slope),
            cost: Some(designed.cost),
            speed: zd.speed,
            step_length: Some(zd.step_length),
            period: zd.period,
            delta_zero_sq: Some(zd.delta_zero_sq),
            stable: Some(analysis.stable()),
            hzd_stable: Some(analysis.hzd_stable()),
            peak_torque: analysed.peak_torque,
            fixed_point: Some(FixedPoint {
                q_minus: zd.q_minus.iter().copied().collect(),
                dq_minus: zd.dq_minus.iter().copied().collect(),
                residual: None,
            }),
            constraint_margins: Some(margins),
            solver: Some(SolverRecord {
                iterations: stats.iterations,
                evaluations: stats.evaluations,
                value_evaluations: stats.value_evaluations,
                stationarity: stats.stationarity,
                violation: stats.violation,
                derivatives: "exact (forward-mode dual numbers)".to_owned(),
                phase_intervals: designed.intervals,
                margins_checked_on: format!("{} Chebyshev intervals of the phase", FINE_GRID * designed.intervals),
            }),
            poincare_eigenvalues: analysed.poincare_eigenvalues,
            spectral_radius: analysed.spectral_radius,
            exponentially_stable: analysed.exponentially_stable,
            verdict: Some(analysed.verdict),
            gains: analysed.gains,
            ..Self::new(robot.name(), &designed.gait)
        }
    }

    /// Reads a gait file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(Error::reading(path))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses a gait file's text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, Error> {
        Ok(serde_json::from_str(text).map_err(|e| GaitFileError::Syntax { file: file.to_owned(), message: e.to_string() })?)
    }

    /// Writes it, pretty-printed.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), Error> {
        let path = path.as_ref();
        std::fs::write(path, self.to_json() + "\n").map_err(Error::writing(path))
    }

    /// Its pretty-printed JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// The gait for a robot with `M` outputs.
    pub fn gait<const M: usize>(&self) -> Result<Gait<M>, GaitError> {
        Gait::from_rows(&self.alpha, self.theta_plus, self.theta_minus)
    }

    /// The design start it gives (its columns 2 and up, `theta-`, and `dtheta_minus` or else
    /// `orbit_rate`, the phase rate its orbit has).
    pub fn start<const M: usize>(&self, orbit_rate: impl FnOnce(&Gait<M>) -> Option<f64>) -> Result<Option<DesignStart<M>>, GaitError> {
        let gait = self.gait::<M>()?;
        Ok(self.dtheta_minus.or_else(|| orbit_rate(&gait)).map(|rate| DesignStart::from_gait(&gait, rate)))
    }

    /// The slope to walk the gait on: `flag` when given, else the gait's own, else level.
    pub fn slope_or(&self, flag: Option<f64>) -> f64 {
        flag.or(self.slope).unwrap_or(0.0)
    }

    /// Checks the gait is meant for `model`.
    pub fn check_model(&self, model: &str) -> Result<(), GaitFileError> {
        if self.model != model {
            return Err(GaitFileError::WrongModel { found: self.model.clone(), expected: model.to_owned() });
        }
        Ok(())
    }
}

/// What `biped analyze` reports about a gait, dimension-free (the keys of its `--json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnalysisRecord {
    /// The robot.
    pub model: String,
    /// `delta_zero^2`.
    pub delta_zero_sq: f64,
    /// `zeta*`, the fixed point of the restricted map.
    pub zeta_star: f64,
    /// `V_zero(theta-)`.
    #[serde(rename = "V_zero_minus")]
    pub v_zero_minus: f64,
    /// The largest `V_zero` along the step.
    #[serde(rename = "V_zero_max")]
    pub v_zero_max: f64,
    /// The orbit exists.
    pub exists: bool,
    /// Stable in full order under `gains`: `hzd_stable` and every full-order eigenvalue inside
    /// the unit circle.
    pub stable: bool,
    /// The zero dynamics' orbit exists and `delta_zero^2 < 1`.
    #[serde(default)]
    pub hzd_stable: bool,
    /// Step length (m).
    pub step_length: f64,
    /// Period (s).
    pub period: Option<f64>,
    /// Speed (m/s).
    pub speed: Option<f64>,
    /// `J` (N^2 m s).
    pub cost: Option<f64>,
    /// The slope (rad, positive downhill).
    #[serde(default)]
    pub slope: f64,
    /// The analysis in one sentence.
    pub verdict: String,
    /// Peak torque per motor (N m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_torque: Option<Vec<f64>>,
    /// The smallest normal force on the orbit (N).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_normal_force: Option<f64>,
    /// The largest `|F_t| / F_n` on the orbit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_friction_ratio: Option<f64>,
    /// The impact impulse `[tangential, normal]` (N s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impact_impulse: Option<Vec<f64>>,
    /// The swing foot's vertical velocity at touchdown (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub touchdown_velocity: Option<f64>,
    /// The new swing foot's vertical velocity at lift-off (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lift_off_velocity: Option<f64>,
    /// The full-order map's fixed point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixed_point: Option<FixedPoint>,
    /// Its eigenvalues `[re, im]`, largest modulus first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poincare_eigenvalues: Option<Vec<[f64; 2]>>,
    /// Their largest modulus.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectral_radius: Option<f64>,
    /// How the map's Jacobian was found: `"exact"` (the variational equations) or
    /// `"central_differences"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jacobian: Option<String>,
    /// The gains.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gains: Option<GainsRecord>,
    /// The same as `stable` (its older name).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exponentially_stable: Option<bool>,
    /// How the gait moves per radian more slope (downhill), exactly: `biped analyze` fills it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slope_sensitivity: Option<SensitivityRecord>,
    /// How the gait moves per unit of each model parameter (by name; the controller's model
    /// moves with the robot's), exactly: `biped analyze --parameter-sensitivity` fills it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameter_sensitivity: Option<BTreeMap<String, SensitivityRecord>>,
}

/// How a gait moves per unit of one quantity of the model (the keys of `slope_sensitivity`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensitivityRecord {
    /// `d [q+; dq+]` of the full-order fixed point just after impact.
    pub fixed_point_post_impact: Vec<f64>,
    /// `d [q-; dq-]` just before that impact (`fixed_point`'s `q_minus`, `dq_minus`).
    pub fixed_point_pre_impact: Vec<f64>,
    /// `d` step length (m) of the full-order orbit.
    pub step_length: f64,
    /// `d` step duration (s) of the full-order orbit.
    pub period: f64,
    /// `d` average speed (m/s) of the full-order orbit. Where the change leaves the impact map
    /// (the masses, the lengths) the gait's zero dynamics are no longer impact invariant, the
    /// full-order orbit leaves them, and its speed is not the zero dynamics' `speed`.
    pub speed: f64,
}

impl From<&FixedPointSensitivity> for SensitivityRecord {
    fn from(s: &FixedPointSensitivity) -> Self {
        Self {
            fixed_point_post_impact: s.fixed_point.as_slice().to_vec(),
            fixed_point_pre_impact: s.pre_impact.as_slice().to_vec(),
            step_length: s.step_length,
            period: s.duration,
            speed: s.speed,
        }
    }
}

impl AnalysisRecord {
    /// The record of an analysis.
    pub fn new<R: Robot<N, M, NE>, const N: usize, const M: usize, const NE: usize>(robot: &R, a: &GaitAnalysis<N, M>, slope: f64) -> Self {
        let zd = &a.zero_dynamics;
        let list = |v: &[f64]| v.to_vec();
        let m = a.metrics.as_ref();
        let p = a.full_order.as_ref();
        Self {
            model: robot.name().to_owned(),
            delta_zero_sq: zd.delta_zero_sq,
            zeta_star: zd.zeta_star,
            v_zero_minus: zd.v_zero_minus,
            v_zero_max: zd.v_zero_max,
            exists: zd.exists,
            stable: a.stable(),
            hzd_stable: a.hzd_stable(),
            step_length: zd.step_length,
            period: zd.period,
            speed: zd.speed,
            cost: zd.cost,
            slope,
            verdict: a.verdict(),
            peak_torque: m.map(|m| list(m.peak_torque.as_slice())),
            min_normal_force: m.map(|m| m.min_normal_force),
            max_friction_ratio: m.map(|m| m.max_friction_ratio),
            impact_impulse: m.map(|m| list(m.impact_impulse.as_slice())),
            touchdown_velocity: m.map(|m| m.touchdown_velocity),
            lift_off_velocity: m.map(|m| m.lift_off_velocity),
            fixed_point: p.map(|p| FixedPoint {
                q_minus: list(p.q_minus.as_slice()),
                dq_minus: list(p.dq_minus.as_slice()),
                residual: Some(p.residual),
            }),
            poincare_eigenvalues: p.map(|p| p.eigenvalues.iter().map(|&(re, im)| [re, im]).collect()),
            spectral_radius: p.map(|p| p.spectral_radius()),
            jacobian: p.map(|p| p.jacobian.name().to_owned()),
            gains: p.map(|_| a.gains.into()),
            exponentially_stable: p.map(|_| a.exponentially_stable()),
            slope_sensitivity: None,
            parameter_sensitivity: None,
        }
    }
}
