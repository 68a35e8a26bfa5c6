//! The `Host` check: a page on another site that rebinds its DNS name to 127.0.0.1 reaches this
//! server under its own name, so only the names this server is reached by are served.

use crate::error::ApiError;
use crate::state::AppState;
use axum::extract::{Request, State};
use axum::http::{HeaderValue, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;

/// The `Host` values a server bound to `addr` answers: its address, and `localhost` for a
/// loopback one, each with and without the port.
pub(crate) fn accepted(addr: SocketAddr, extra: Option<&str>) -> Vec<String> {
    let port = addr.port();
    let mut names = vec![match addr.ip() {
        IpAddr::V4(ip) => ip.to_string(),
        IpAddr::V6(ip) => format!("[{ip}]"),
    }];
    if addr.ip().is_loopback() {
        names.extend(["localhost".to_owned(), "127.0.0.1".to_owned(), "[::1]".to_owned()]);
    }
    if let Some(extra) = extra {
        names.push(extra.to_ascii_lowercase());
    }
    names.dedup();
    names.iter().flat_map(|n| [n.clone(), format!("{n}:{port}")]).collect()
}

/// Refuses a request whose `Host` is not one of this server's names (403), and marks every
/// answer so that a browser neither sniffs its type nor frames it.
pub(crate) async fn check(State(state): State<Arc<AppState>>, request: Request, next: Next) -> Response {
    let host = request.headers().get(header::HOST).and_then(|h| h.to_str().ok()).unwrap_or("").to_ascii_lowercase();
    let mut response = if state.hosts.contains(&host) { next.run(request).await } else { ApiError::ForbiddenHost(host).into_response() };
    let headers = response.headers_mut();
    headers.insert(header::X_CONTENT_TYPE_OPTIONS, HeaderValue::from_static("nosniff"));
    headers.insert(header::X_FRAME_OPTIONS, HeaderValue::from_static("DENY"));
    headers.insert(header::REFERRER_POLICY, HeaderValue::from_static("no-referrer"));
    response
}
