//! `POST /api/analyze`: a gait's zero dynamics and full-order Poincare map, as
//! `biped analyze --json` prints it.

use super::{Body, GainsIn, HzdWalk, client_id};
use crate::error::ApiError;
use crate::state::AppState;
use axum::Json;
use axum::extract::State;
use biped_runtime::hzd::poincare::{JacobianMethod, PoincareConfig};
use serde::Deserialize;
use serde_json::Value;
use std::sync::Arc;

/// An analysis as the page asks for it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct AnalyzeRequest {
    model: String,
    /// The gait file's JSON.
    gait: Value,
    /// Output gains; the gait file's when left out.
    gains: Option<GainsIn>,
    /// Ground slope (rad, downhill positive); the gait file's when left out, else 0.
    slope: Option<f64>,
    /// `"exact"` (the variational equations, the default) or `"differences"`.
    jacobian: Option<String>,
    /// The tab asking.
    client: Option<String>,
}

pub(crate) async fn analyze(State(state): State<Arc<AppState>>, Body(request): Body<AnalyzeRequest>) -> Result<Json<Value>, ApiError> {
    let client = client_id(request.client.as_deref())?.map(str::to_owned);
    let entry = state.entry(&request.model)?;
    let model = entry.model.clone();
    let HzdWalk { file, gains, slope } = HzdWalk::checked(&model, request.gait, request.gains, request.slope)?;
    let jacobian = match request.jacobian.as_deref() {
        None | Some("exact") => JacobianMethod::Exact,
        Some("differences") => JacobianMethod::CentralDifferences(1e-5),
        Some(other) => return Err(ApiError::BadRequest(format!("`jacobian` is \"exact\" or \"differences\", got {other:?}"))),
    };
    let poincare = PoincareConfig { jacobian, ..PoincareConfig::default() };
    let record = state
        .pool
        .run(client.as_deref(), move |_| {
            let parameters = model.parameters(&[]).map_err(|e| ApiError::from_library(&e))?;
            biped::analysis::analyze(&model, &parameters, &file, gains, slope, &poincare).map_err(|e| ApiError::from_library(&e))
        })
        .await?;
    serde_json::to_value(&record).map(Json).map_err(|e| ApiError::Unprocessable(e.to_string()))
}
