//! `GET /api/models`: the robots on offer, with what the page needs to set up its controls;
//! `GET /api/models/{name}`: a model's file.

use crate::error::ApiError;
use crate::state::AppState;
use axum::Json;
use axum::extract::{Path, State};
use axum::http::header;
use axum::response::IntoResponse;
use biped_runtime::hzd::design::Clearance;
use serde_json::{Value, json};
use std::sync::Arc;

pub(crate) async fn list(State(state): State<Arc<AppState>>) -> Json<Value> {
    let models: Vec<Value> = state
        .catalogue
        .iter()
        .map(|(name, entry)| {
            let spec = entry.model.spec();
            let problem = entry.problem.as_ref().map(|p| {
                let clearance = match p.problem.clearance {
                    Clearance::Ahead => Value::Null,
                    Clearance::Profile { peak, .. } => peak.into(),
                };
                json!({
                    "speed": p.problem.speed,
                    "slope": p.slope,
                    "max_torque": p.problem.max_torque,
                    "mu": p.problem.friction,
                    "clearance": clearance,
                    "degree": p.initial.degree(),
                })
            });
            json!({
                "name": name,
                "origin": entry.origin,
                "coordinates": spec.coordinates,
                "actuators": spec.actuators.len(),
                "hzd": entry.model.require_hzd().is_ok(),
                "problem": problem,
            })
        })
        .collect();
    let skipped: Vec<Value> = state
        .catalogue
        .skipped
        .iter()
        .map(|(path, why)| json!({ "file": path.file_name().map(|n| n.to_string_lossy()), "reason": why }))
        .collect();
    Json(json!({ "models": models, "skipped": skipped }))
}

pub(crate) async fn source(State(state): State<Arc<AppState>>, Path(name): Path<String>) -> Result<impl IntoResponse, ApiError> {
    let entry = state.entry(&name)?;
    Ok(([(header::CONTENT_TYPE, "text/plain; charset=utf-8")], entry.source.clone()))
}
