//! The JSON API: `GET /api/models`, `POST /api/design`, `POST /api/simulate`,
//! `POST /api/analyze`, `POST /api/push`, `POST /api/basin` (streamed). Requests are checked field by field (type, finiteness, range, no
//! unknown keys) before any work starts; responses use the keys of the command line's `--json`.

pub(crate) mod analyze;
pub(crate) mod basin;
pub(crate) mod design;
pub(crate) mod models;
pub(crate) mod push;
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

/// A gait under its controller, as a request names it: the gait file, the gains (the file's
/// when left out) and the slope (the file's when it names one).
pub(crate) struct HzdWalk {
    pub(crate) file: biped::GaitFile,
    pub(crate) gains: biped_runtime::hzd::Gains,
    pub(crate) slope: f64,
}

impl HzdWalk {
    /// Checks the pieces against `model`.
    pub(crate) fn checked(
        model: &biped::Model,
        gait: serde_json::Value,
        gains: Option<GainsIn>,
        slope: Option<f64>,
    ) -> Result<Self, ApiError> {
        model.require_hzd().map_err(|e| ApiError::Unprocessable(e.to_string()))?;
        let file = gait_file(gait, model)?;
        let gains = match gains {
            Some(g) => g.checked()?,
            None => file.gains.map(Into::into).unwrap_or_default(),
        };
        let slope = within("slope", file.slope_or(slope), -0.5, 0.5)?;
        Ok(Self { file, gains, slope })
    }

    /// The walker of a robustness analysis.
    pub(crate) fn walker(&self) -> biped::walker::Walker<'_> {
        biped::walker::Walker::Hzd { gait: &self.file, gains: self.gains }
    }
}

/// `value` (default `default`) if it lies in `range`, else a 400 naming `key`.
pub(crate) fn count(key: &str, value: Option<usize>, range: std::ops::RangeInclusive<usize>, default: usize) -> Result<usize, ApiError> {
    match value {
        None => Ok(default),
        Some(n) if range.contains(&n) => Ok(n),
        Some(n) => Err(ApiError::BadRequest(format!("`{key}` must be an integer in [{}, {}], got {n}", range.start(), range.end()))),
    }
}

/// How a robustness request walks each start: `steps` and `tolerance` of the basin's rule,
/// friction `mu`.
pub(crate) fn recovery(
    steps: Option<usize>,
    tolerance: Option<f64>,
    mu: Option<f64>,
    default_steps: usize,
) -> Result<biped_runtime::robustness::BasinConfig, ApiError> {
    let steps = count("steps", steps, 1..=200, default_steps)?;
    let mut config = biped_runtime::robustness::BasinConfig { steps, ..Default::default() };
    if let Some(t) = tolerance {
        config.tolerance = positive("tolerance", t, 0.1)?;
    }
    if let Some(mu) = mu {
        config.simulation.friction = positive("mu", mu, 100.0)?;
    }
    Ok(config)
}
