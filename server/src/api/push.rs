//! `POST /api/push`: a gait walked from its fixed point, pushed by a horizontal impulse at a
//! phase of the step, and walked on: the verdict of `biped robustness push` for that one push,
//! and the trajectory (as `/api/simulate` gives it) to watch it recover or fall.

use super::simulate::trajectory_json;
use super::{Body, GainsIn, HzdWalk, client_id, recovery, within};
use crate::error::ApiError;
use crate::state::AppState;
use axum::Json;
use axum::extract::State;
use biped::push_point::PushPoint;
use biped::robustness::{Push, push_verdict_record};
use serde::Deserialize;
use serde_json::{Value, json};
use std::sync::Arc;

/// A push as the page asks for it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PushRequest {
    model: String,
    /// The gait file's JSON.
    gait: Value,
    /// Output gains; the gait file's when left out.
    gains: Option<GainsIn>,
    /// Ground slope (rad, downhill positive); the gait file's when it names one.
    slope: Option<f64>,
    /// When the impulse acts: a fraction of the nominal step's duration, in [0, 1).
    phase: f64,
    /// The impulse (N s) along the world's horizontal, positive forward.
    impulse: f64,
    /// Where it acts: `hip` (the default), `com` or `torso`.
    at: Option<String>,
    /// Steps after the pushed one within which the robot must be back on the gait (50).
    steps: Option<usize>,
    /// Back on the gait within this fraction of `1 + |x*|` (1e-3).
    tolerance: Option<f64>,
    /// Friction coefficient for the ground's checks.
    mu: Option<f64>,
    /// Time between samples and frames (s, at least 1/240; 1/60 when left out).
    sample_interval: Option<f64>,
    /// The tab asking.
    client: Option<String>,
}

/// The largest impulse asked for (N s): far past what any walker survives.
const MAX_IMPULSE: f64 = 1e4;

pub(crate) async fn push(State(state): State<Arc<AppState>>, Body(request): Body<PushRequest>) -> Result<Json<Value>, ApiError> {
    let client = client_id(request.client.as_deref())?.map(str::to_owned);
    let model = state.entry(&request.model)?.model.clone();
    let walk = HzdWalk::checked(&model, request.gait, request.gains, request.slope)?;
    let phase = request.phase;
    if !(phase.is_finite() && (0.0..1.0).contains(&phase)) {
        return Err(ApiError::BadRequest(format!("`phase` must be a number in [0, 1), got {phase}")));
    }
    let impulse = within("impulse", request.impulse, -MAX_IMPULSE, MAX_IMPULSE)?;
    let interval = request.sample_interval.map(|v| within("sample_interval", v, 1.0 / 240.0, 1.0)).transpose()?.unwrap_or(1.0 / 60.0);
    let config = recovery(request.steps, request.tolerance, request.mu, 50)?;
    let at = request.at.unwrap_or_else(|| "hip".to_owned());
    let json = state
        .pool
        .run(client.as_deref(), move |_| {
            let library = |e: biped::Error| ApiError::from_library(&e);
            let parameters = model.parameters(&[]).map_err(library)?;
            let point = PushPoint::parse(&at, &model, &parameters).map_err(|e| ApiError::BadRequest(format!("`at`: {e}")))?;
            let push = Push { phase, impulse, point };
            let pushed = model.push_walk(&parameters, walk.slope, walk.walker(), &push, &config, Some(interval)).map_err(library)?;
            let mut json = trajectory_json(&model, &parameters, walk.slope, &pushed.trajectory)?;
            json["verdict"] = push_verdict_record(&pushed.verdict);
            json["push"] = json!({
                "phase": phase,
                "impulse": impulse,
                "at": push.point.name(),
                "t_push": pushed.t_push,
                "step_duration": pushed.step_duration,
                "velocity_change": pushed.velocity_change,
                "recovery_steps": config.steps,
                "tolerance": config.tolerance,
            });
            Ok(json)
        })
        .await?;
    Ok(Json(json))
}
