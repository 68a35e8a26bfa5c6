//! `POST /api/design`: the energy-optimal gait of a robot's design problem with the page's
//! settings, as `biped optimize --json` prints it (the gait file), plus `seconds`.

use super::{Body, GainsIn, client_id, gait_file, positive, within};
use crate::error::ApiError;
use crate::state::AppState;
use axum::Json;
use axum::extract::State;
use biped::InitialGuess;
use biped::design::{DesignFailure, GainChoice, Target, design_toward};
use biped_runtime::hzd::design::Clearance;
use serde::Deserialize;
use serde_json::Value;
use std::sync::Arc;

/// The settings a design takes; each left out is the design problem's.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DesignRequest {
    model: String,
    /// Average speed (m/s).
    speed: Option<f64>,
    /// Ground slope (rad, downhill positive).
    slope: Option<f64>,
    /// Largest motor torque (N m).
    max_torque: Option<f64>,
    /// Friction coefficient.
    mu: Option<f64>,
    /// The swing foot's clearance at mid-step (m), for a problem with a clearance profile.
    clearance: Option<f64>,
    /// The Bezier polynomials' degree.
    degree: Option<usize>,
    /// Fixed output gains; searched within the problem's range when left out.
    gains: Option<GainsIn>,
    /// A gait file to start from (the last gait designed with nearby settings): the design
    /// starts at its Bezier coefficients and `dtheta-` instead of the problem's guess, and
    /// falls back to that guess if it fails from there.
    start: Option<Value>,
    /// The tab asking: its previous design is stopped.
    client: Option<String>,
    /// Keep a gait that no gains make stable (its file says `stable: false`).
    #[serde(default)]
    allow_unstable: bool,
}

/// The degrees a design may use.
pub(crate) const DEGREES: std::ops::RangeInclusive<usize> = 3..=10;

pub(crate) async fn design(State(state): State<Arc<AppState>>, Body(request): Body<DesignRequest>) -> Result<Json<Value>, ApiError> {
    let client = client_id(request.client.as_deref())?.map(str::to_owned);
    let entry = state.entry(&request.model)?;
    entry.model.require_hzd().map_err(|e| ApiError::Unprocessable(e.to_string()))?;
    let Some(mut problem) = entry.problem.clone() else {
        return Err(ApiError::Unprocessable(format!(
            "model `{}` has no design problem (NAME.problem.toml beside its file)",
            request.model
        )));
    };
    let speed = request.speed.map(|v| positive("speed", v, 5.0)).transpose()?.unwrap_or(problem.problem.speed);
    let slope = request.slope.map(|v| within("slope", v, -0.5, 0.5)).transpose()?.unwrap_or(problem.slope);
    if let Some(v) = request.max_torque {
        problem.problem.max_torque = positive("max_torque", v, 1e4)?;
    }
    if let Some(v) = request.mu {
        problem.problem.friction = positive("mu", v, 100.0)?;
    }
    if let Some(v) = request.clearance {
        let height = within("clearance", v, 0.0, 1.0)?;
        match &mut problem.problem.clearance {
            Clearance::Profile { peak, .. } => *peak = height,
            Clearance::Ahead => {
                return Err(ApiError::BadRequest(format!(
                    "`clearance`: the design problem of `{}` keeps the swing foot ahead of the ground (straight legs); it has no clearance height",
                    request.model
                )));
            }
        }
    }
    if let Some(degree) = request.degree {
        if !DEGREES.contains(&degree) {
            return Err(ApiError::BadRequest(format!(
                "`degree` must be an integer in [{}, {}], got {degree}",
                DEGREES.start(),
                DEGREES.end()
            )));
        }
        problem.initial = problem.initial.with_degree(degree);
    }
    let start = request
        .start
        .map(|value| gait_file(value, &entry.model).map_err(|e| ApiError::BadRequest(e.to_string().replacen("`gait`", "`start`", 1))))
        .transpose()?;
    let choice = match request.gains {
        Some(gains) => GainChoice::Fixed(gains.checked()?),
        None => GainChoice::Search(problem.gains),
    };
    let model = entry.model.clone();
    let allow_unstable = request.allow_unstable;
    let clock = std::time::Instant::now();
    let file = state
        .pool
        .run(client.as_deref(), move |ticket| {
            let parameters = model.parameters(&[]).map_err(|e| ApiError::from_library(&e))?;
            let start = match start {
                None => None,
                Some(file) => {
                    let guess = InitialGuess::from_gait_file(&model, &parameters, slope, &file)
                        .map_err(|e| ApiError::BadRequest(format!("`start`: {e}")))?;
                    Some(guess.with_degree(problem.initial.degree()))
                }
            };
            let target = Target { speed, slope };
            let design = |from: Option<&InitialGuess>| {
                design_toward(&model, &parameters, &problem, from, target, &choice, &mut |_, _| ticket.go_on())
            };
            let result = match start.as_ref().map(|s| design(Some(s))) {
                // A warm start that fails (and was not stopped) gets the problem's guess.
                Some(Err(biped::Error::Design(DesignFailure::Design(_)))) if ticket.go_on().is_continue() => design(None),
                None => design(None),
                Some(warm) => warm,
            };
            match result {
                Ok(continued) => Ok(continued.file),
                Err(biped::Error::Design(DesignFailure::Unstable { gait, .. })) if allow_unstable => Ok(*gait),
                Err(e) => Err(ApiError::from_library(&e)),
            }
        })
        .await?;
    let mut json = serde_json::to_value(&file).map_err(|e| ApiError::Unprocessable(e.to_string()))?;
    json["seconds"] = clock.elapsed().as_secs_f64().into();
    Ok(Json(json))
}
