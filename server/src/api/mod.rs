//! The JSON API: `GET /api/models`, `POST /api/design`, `POST /api/simulate`,
//! `POST /api/analyze`. Requests are checked field by field (type, finiteness, range, no
//! unknown keys) before any work starts; responses use the keys of the command line's `--json`.

pub(crate) mod analyze;
pub(crate) mod design;
pub(crate) mod models;
pub(crate) mod simulate;

use crate::error::ApiError;
use crate::state::AppState;
use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use serde::de::DeserializeOwned;
use std::sync::Arc;

/// A JSON body, its errors as 400 with serde's message (line, column, the field), 413 past
/// the body limit and 415 when it is not declared `application/json`.
pub(crate) struct Body<T>(pub(crate) T);

impl<T: DeserializeOwned> FromRequest<Arc<AppState>> for Body<T> {
    type Rejection = ApiError;

    async fn from_request(request: Request, state: &Arc<AppState>) -> Result<Self, Self::Rejection> {
        let json = request
            .headers()
            .get(axum::http::header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok())
            .is_some_and(|v| v.split(';').next().is_some_and(|t| t.trim().eq_ignore_ascii_case("application/json")));
        if !json {
            return Err(ApiError::UnsupportedMediaType);
        }
        let bytes = Bytes::from_request(request, state).await.map_err(|rejection| {
            if rejection.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::TooLarge { limit: state.config.body_limit }
            } else {
                ApiError::BadRequest(format!("the request body: {}", rejection.body_text()))
            }
        })?;
        serde_json::from_slice(&bytes).map(Body).map_err(|e| ApiError::BadRequest(format!("the request body: {e}")))
    }
}

/// `value` if it is finite and within `[lower, upper]`, else a 400 naming `key`.
pub(crate) fn within(key: &str, value: f64, lower: f64, upper: f64) -> Result<f64, ApiError> {
    if value.is_finite() && (lower..=upper).contains(&value) {
        Ok(value)
    } else {
        Err(ApiError::BadRequest(format!("`{key}` must be a number in [{lower}, {upper}], got {value}")))
    }
}

/// `value` if it is finite, positive and at most `upper`, else a 400 naming `key`.
pub(crate) fn positive(key: &str, value: f64, upper: f64) -> Result<f64, ApiError> {
    if value.is_finite() && value > 0.0 && value <= upper {
        Ok(value)
    } else {
        Err(ApiError::BadRequest(format!("`{key}` must be a number in (0, {upper}], got {value}")))
    }
}

/// Output gains `{kp, kd}` as a request gives them.
#[derive(Debug, Clone, Copy, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct GainsIn {
    kp: f64,
    kd: f64,
}

impl GainsIn {
    /// The gains, checked.
    pub(crate) fn checked(self) -> Result<biped_runtime::hzd::Gains, ApiError> {
        Ok(biped_runtime::hzd::Gains { kp: positive("gains.kp", self.kp, 1e7)?, kd: positive("gains.kd", self.kd, 1e5)? })
    }
}

/// A client's tab id: at most 64 characters of `[A-Za-z0-9_-]`.
pub(crate) fn client_id(client: Option<&str>) -> Result<Option<&str>, ApiError> {
    match client {
        Some(c) if c.is_empty() || c.len() > 64 || !c.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_') => {
            Err(ApiError::BadRequest("`client` must be 1 to 64 characters of letters, digits, `-` and `_`".into()))
        }
        other => Ok(other),
    }
}

/// The gait file a request carries, checked against the model.
pub(crate) fn gait_file(value: serde_json::Value, model: &biped::Model) -> Result<biped::GaitFile, ApiError> {
    let text = value.to_string();
    let file = biped::GaitFile::parse(&text, "<gait>").map_err(|e| ApiError::BadRequest(format!("`gait`: {e}")))?;
    file.check_model(model.name()).map_err(|e| ApiError::BadRequest(format!("`gait`: {e}")))?;
    Ok(file)
}
