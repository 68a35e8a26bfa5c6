//! What the API answers when it cannot do what was asked: a status and `{"error": {kind, message}}`.
//!
//! User input never gets a 5xx: bad JSON and out-of-range fields are 400 (422 when the JSON is
//! well formed but the request cannot be met, e.g. a design that does not converge or does not
//! finish within the time limit), an unknown model 404, a body past the limit 413, a body not
//! declared JSON 415, a foreign `Host` 403, a request replaced by the same tab's newer one 409,
//! and a full queue 429 (try again).

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde_json::json;

/// Why a request failed, as the API reports it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ApiError {
    /// The request is malformed: not JSON, a field of the wrong type, out of range, unknown.
    #[error("{0}")]
    BadRequest(String),
    /// No such model (or route).
    #[error("{0}")]
    NotFound(String),
    /// The request is well formed but cannot be met: the design did not converge, the gait has
    /// no periodic orbit, the model is not an HZD walker.
    #[error("{0}")]
    Unprocessable(String),
    /// The request body is over the limit.
    #[error("the request body is over the limit of {limit} bytes")]
    TooLarge {
        /// The limit (bytes).
        limit: usize,
    },
    /// A POST whose body is not declared `application/json` (a cross-site form cannot send one
    /// without the browser asking first, and this server never says yes).
    #[error("the request body must be sent as Content-Type: application/json")]
    UnsupportedMediaType,
    /// The `Host` header names neither this server's address nor an allowed host.
    #[error("the Host header {0:?} is not this server's (DNS rebinding protection)")]
    ForbiddenHost(String),
    /// A newer request from the same client replaced this one.
    #[error("replaced by a newer request from the same client")]
    Superseded,
    /// Every worker is busy and the queue is full.
    #[error("the server is busy ({workers} designs running); try again")]
    Busy {
        /// The pool's size.
        workers: usize,
    },
    /// The work passed its time limit and was stopped.
    #[error("stopped after {seconds} s, the time limit")]
    TimedOut {
        /// The limit (s).
        seconds: f64,
    },
}

impl ApiError {
    /// The HTTP status of this error.
    pub fn status(&self) -> StatusCode {
        match self {
            Self::BadRequest(_) => StatusCode::BAD_REQUEST,
            Self::NotFound(_) => StatusCode::NOT_FOUND,
            Self::Unprocessable(_) => StatusCode::UNPROCESSABLE_ENTITY,
            Self::TooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            Self::UnsupportedMediaType => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            Self::ForbiddenHost(_) => StatusCode::FORBIDDEN,
            // 409: the client itself sent the request that replaced this one.
            Self::Superseded => StatusCode::CONFLICT,
            Self::Busy { .. } => StatusCode::TOO_MANY_REQUESTS,
            // The request asked for more work than the limit allows: its own property.
            Self::TimedOut { .. } => StatusCode::UNPROCESSABLE_ENTITY,
        }
    }

    /// A short machine-readable name of the class.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::BadRequest(_) => "bad_request",
            Self::NotFound(_) => "not_found",
            Self::Unprocessable(_) => "unprocessable",
            Self::TooLarge { .. } => "too_large",
            Self::UnsupportedMediaType => "unsupported_media_type",
            Self::ForbiddenHost(_) => "forbidden_host",
            Self::Superseded => "superseded",
            Self::Busy { .. } => "busy",
            Self::TimedOut { .. } => "timed_out",
        }
    }

    /// A library error met while serving a request: what the user asked cannot be met (422),
    /// or the model they named does not exist (404). (A job stopped by the pool is reported by
    /// the pool, which knows why.)
    pub fn from_library(error: &biped::Error) -> Self {
        match error {
            biped::Error::UnknownModel { .. } => Self::NotFound(error.to_string()),
            _ => Self::Unprocessable(error.to_string()),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = json!({ "error": { "kind": self.kind(), "message": self.to_string() } });
        (self.status(), Json(body)).into_response()
    }
}
