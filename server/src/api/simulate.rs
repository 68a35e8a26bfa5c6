//! `POST /api/simulate`: a gait's closed loop from its periodic orbit (or the passive robot from
//! a state), as `biped simulate --json` prints it, plus the samples and the stick figure's frames
//! for the page's animation and plots.

use super::{Body, GainsIn, client_id, gait_file, positive, within};
use crate::error::ApiError;
use crate::state::AppState;
use axum::Json;
use axum::extract::State;
use biped::Skeleton;
use biped::simulation::{self, Control, Request, Trajectory};
use biped_runtime::hzd::VirtualConstraints;
use biped_runtime::{FlatGround, SimConfig};
use serde::Deserialize;
use serde_json::{Value, json};
use std::sync::Arc;

/// A simulation as the page asks for it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SimulateRequest {
    model: String,
    /// A gait file's JSON: walk it under the HZD controller; the passive robot when left out.
    gait: Option<Value>,
    /// Output gains; the gait file's when left out.
    gains: Option<GainsIn>,
    /// Ground slope (rad, downhill positive); the gait file's when left out, else 0.
    slope: Option<f64>,
    /// The start `q` (rad); the gait's post-impact fixed point when left out.
    q: Option<Vec<f64>>,
    /// The start `dq` (rad/s); zero when `q` is given without it.
    dq: Option<Vec<f64>>,
    /// Impacts before stopping (at most 100; 10 when left out).
    steps: Option<usize>,
    /// Time limit (s, at most 60; 10 when left out).
    duration: Option<f64>,
    /// Friction coefficient for the ground's checks.
    mu: Option<f64>,
    /// Time between samples and frames (s, at least 1/240; 1/60 when left out).
    sample_interval: Option<f64>,
    /// The tab asking.
    client: Option<String>,
}

const MAX_STEPS: usize = 100;
const MAX_DURATION: f64 = 60.0;

pub(crate) async fn simulate(State(state): State<Arc<AppState>>, Body(request): Body<SimulateRequest>) -> Result<Json<Value>, ApiError> {
    let client = client_id(request.client.as_deref())?.map(str::to_owned);
    let entry = state.entry(&request.model)?;
    let model = entry.model.clone();
    let steps = match request.steps {
        Some(n) if (1..=MAX_STEPS).contains(&n) => n,
        Some(n) => return Err(ApiError::BadRequest(format!("`steps` must be an integer in [1, {MAX_STEPS}], got {n}"))),
        None => 10,
    };
    let duration = request.duration.map(|v| positive("duration", v, MAX_DURATION)).transpose()?.unwrap_or(10.0);
    let interval = request.sample_interval.map(|v| within("sample_interval", v, 1.0 / 240.0, 1.0)).transpose()?.unwrap_or(1.0 / 60.0);
    let mu = request.mu.map(|v| positive("mu", v, 100.0)).transpose()?;
    let start = match (request.q, request.dq) {
        (Some(q), dq) => {
            let dq = dq.unwrap_or_else(|| vec![0.0; q.len()]);
            model.check_state("q", &q).map_err(|e| ApiError::BadRequest(e.to_string()))?;
            model.check_state("dq", &dq).map_err(|e| ApiError::BadRequest(e.to_string()))?;
            Some((q, dq))
        }
        (None, Some(_)) => return Err(ApiError::BadRequest("`dq` needs `q`".into())),
        (None, None) => None,
    };
    let control = match request.gait {
        Some(value) => {
            model.require_hzd().map_err(|e| ApiError::Unprocessable(e.to_string()))?;
            let file = gait_file(value, &model)?;
            let gains = match request.gains {
                Some(g) => g.checked()?,
                None => file.gains.map(Into::into).unwrap_or_default(),
            };
            Some(Control { file, gains, perturbation: Vec::new() })
        }
        None if start.is_none() => return Err(ApiError::BadRequest("give `gait` (its closed loop) or `q` (the passive robot)".into())),
        None => None,
    };
    let slope = match (&control, request.slope) {
        (Some(c), given) => c.file.slope_or(given),
        (None, given) => given.unwrap_or(0.0),
    };
    within("slope", slope, -0.5, 0.5)?;
    let mut config = SimConfig { duration, max_steps: steps, ..SimConfig::walking() };
    if let Some(mu) = mu {
        config.friction = mu;
    }
    let samples = (duration / interval).ceil() as usize + 2;
    let config = config.with_samples(interval, samples);
    let json = state
        .pool
        .run(client.as_deref(), move |_| {
            let parameters = model.parameters(&[]).map_err(|e| ApiError::from_library(&e))?;
            let trajectory = simulation::simulate(&model, &parameters, slope, Request { start, control, config, terrain: &FlatGround })
                .map_err(|e| ApiError::from_library(&e))?;
            trajectory_json(&model, &parameters, slope, &trajectory)
        })
        .await?;
    Ok(Json(json))
}

/// A trajectory as `biped simulate --json` prints it, with the slope, the coordinates' names,
/// the samples (and an HZD robot's phase) and the stick figure's frames.
pub(crate) fn trajectory_json(model: &biped::Model, parameters: &[f64], slope: f64, trajectory: &Trajectory) -> Result<Value, ApiError> {
    let skeleton = Skeleton::new(model, parameters).map_err(|e| ApiError::from_library(&e))?;
    let mut json = trajectory.record();
    json["slope"] = slope.into();
    json["coordinates"] = json!(trajectory.coordinates);
    let phase_row = model.visit(parameters, slope, PhaseRow).ok();
    json["samples"] = samples_json(trajectory, phase_row.as_deref());
    json["frames"] = frames(trajectory, &skeleton);
    Ok(json)
}

/// `values` as rows of `width`.
fn rows(values: &[f64], width: usize) -> Vec<&[f64]> {
    if width == 0 { Vec::new() } else { values.chunks(width).collect() }
}

/// The samples as columns: `t`, and `q`, `dq`, `u`, `ground_force` as lists of rows; with
/// `phase_row` (an HZD robot's `c`), the phase `theta = c q` and its rate.
fn samples_json(t: &Trajectory, phase_row: Option<&[f64]>) -> Value {
    let s = &t.samples;
    let mut json = json!({
        "t": s.t,
        "q": rows(&s.q, s.coordinates),
        "dq": rows(&s.dq, s.coordinates),
        "u": rows(&s.u, s.actuators),
        "ground_force": rows(&s.ground_force, 2),
        "step": s.step,
    });
    if let Some(c) = phase_row {
        let phase = |values: &[f64]| -> Vec<f64> {
            rows(values, s.coordinates).iter().map(|r| r.iter().zip(c).map(|(a, b)| a * b).sum()).collect()
        };
        json["theta"] = json!(phase(&s.q));
        json["dtheta"] = json!(phase(&s.dq));
    }
    json
}

/// An HZD robot's phase row `c` (`theta = c q`).
struct PhaseRow;

impl biped_model::RobotVisitor for PhaseRow {
    type Output = Vec<f64>;

    fn visit<R: VirtualConstraints<N, M, NE>, const N: usize, const M: usize, const NE: usize>(self, robot: &R) -> Self::Output {
        robot.phase_row().iter().copied().collect()
    }
}

/// The stick figure at every sample, in the ground frame (x along the ground, y off it), the
/// stance foot of step k placed where step k-1's swing foot landed.
fn frames(t: &Trajectory, skeleton: &Skeleton) -> Value {
    let n = t.samples.coordinates;
    let mut feet = vec![[0.0, 0.0]];
    for step in &t.steps {
        let landing = skeleton.swing_foot(&step.x_minus[..n]);
        let last = feet[feet.len() - 1];
        feet.push([last[0] + landing[0], last[1] + landing[1]]);
    }
    let frames: Vec<Value> = t
        .samples
        .t
        .iter()
        .enumerate()
        .map(|(k, time)| {
            let foot = feet[t.samples.step[k].min(feet.len() - 1)];
            let shift = |p: [f64; 2]| [p[0] + foot[0], p[1] + foot[1]];
            let limbs: Vec<Value> = skeleton
                .pose(&t.samples.q[k * n..(k + 1) * n])
                .into_iter()
                .map(|limb| {
                    let ends: Vec<[f64; 2]> = limb.ends.into_iter().map(shift).collect();
                    json!({ "role": format!("{:?}", limb.role), "joint": shift(limb.joint), "ends": ends })
                })
                .collect();
            json!({ "t": time, "foot": foot, "limbs": limbs })
        })
        .collect();
    json!(frames)
}
