//! `biped serve`: a local web app that designs a gait while a slider moves, and the JSON API
//! behind it (`GET /api/models`, `POST /api/design`, `POST /api/simulate`, `POST /api/analyze`).
//!
//! Everything the server computes comes from the `biped` library, under the keys of the
//! command line's `--json`. What it guards against, and how: a foreign `Host` (DNS rebinding)
//! is refused, bodies are bounded ([`Config::body_limit`]) and must be declared JSON, every
//! field is checked before work starts, the work runs on a pool the size of the machine with one
//! running job per client tab and a time limit ([`Config::time_limit`]), and only the page's
//! own files and the catalogue's models are served (requests name models, never paths).

mod api;
mod assets;
mod catalogue;
mod error;
mod host;
mod state;
mod work;

pub use catalogue::Catalogue;
pub use error::ApiError;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::routing::{get, post};
use state::AppState;
use std::future::Future;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// How the server runs.
#[derive(Debug, Clone)]
pub struct Config {
    /// The address to listen on; loopback unless asked otherwise.
    pub host: IpAddr,
    /// The port; 0 picks a free one.
    pub port: u16,
    /// A folder of model files (`NAME.toml`, with `NAME.problem.toml` beside) to offer too.
    pub models: Option<PathBuf>,
    /// The largest request body (bytes).
    pub body_limit: usize,
    /// A job past this is stopped and answered 422 (`timed_out`).
    pub time_limit: Duration,
    /// Jobs at once; the machine's cores by default.
    pub workers: usize,
    /// Jobs waiting for a worker before the server answers 429 (`busy`).
    pub queue: usize,
    /// Another name the server is reached by (`Host` header), when it serves beyond loopback.
    pub public_name: Option<String>,
}

impl Default for Config {
    fn default() -> Self {
        let workers = std::thread::available_parallelism().map_or(2, std::num::NonZero::get);
        Self {
            host: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port: 8080,
            models: None,
            body_limit: 64 * 1024,
            time_limit: Duration::from_secs(20),
            workers,
            queue: 4 * workers,
            public_name: None,
        }
    }
}

/// Why the server did not start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The address could not be bound.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The models folder could not be read.
    #[error("cannot read the models folder {path}: {source}")]
    Models {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Serving failed.
    #[error("the server stopped: {0}")]
    Io(#[from] std::io::Error),
}

/// A server bound to its address, not yet serving.
pub struct Bound {
    listener: tokio::net::TcpListener,
    state: Arc<AppState>,
}

impl std::fmt::Debug for Bound {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bound").field("addr", &self.local_addr()).finish()
    }
}

/// Binds the server (inside a Tokio runtime).
pub async fn bind(config: Config) -> Result<Bound, ServeError> {
    let catalogue = Catalogue::load(config.models.as_deref())
        .map_err(|source| ServeError::Models { path: config.models.clone().unwrap_or_default(), source })?;
    let addr = SocketAddr::new(config.host, config.port);
    let listener = tokio::net::TcpListener::bind(addr).await.map_err(|source| ServeError::Bind { addr, source })?;
    let local = listener.local_addr()?;
    let hosts = host::accepted(local, config.public_name.as_deref());
    let pool = work::Pool::new(config.workers, config.queue, config.time_limit);
    Ok(Bound { listener, state: Arc::new(AppState { config, catalogue, pool, hosts }) })
}

impl Bound {
    /// Where it listens.
    pub fn local_addr(&self) -> SocketAddr {
        self.listener.local_addr().unwrap_or_else(|_| SocketAddr::new(self.state.config.host, self.state.config.port))
    }

    /// The model files of `--models` that are not on offer, with why.
    pub fn skipped(&self) -> &[(PathBuf, String)] {
        &self.state.catalogue.skipped
    }

    /// Serves until `shutdown` completes.
    pub async fn serve(self, shutdown: impl Future<Output = ()> + Send + 'static) -> Result<(), ServeError> {
        axum::serve(self.listener, router(self.state)).with_graceful_shutdown(shutdown).await?;
        Ok(())
    }
}

fn router(state: Arc<AppState>) -> Router {
    let api = Router::new()
        .route("/api/models", get(api::models::list))
        .route("/api/models/{name}", get(api::models::source))
        .route("/api/design", post(api::design::design))
        .route("/api/simulate", post(api::simulate::simulate))
        .route("/api/analyze", post(api::analyze::analyze))
        .layer(DefaultBodyLimit::max(state.config.body_limit));
    Router::new()
        .route("/", get(assets::index))
        .route("/app.js", get(assets::script))
        .route("/style.css", get(assets::style))
        .merge(api)
        .fallback(|| async { ApiError::NotFound("no such page or API route".into()) })
        .layer(axum::middleware::from_fn_with_state(state.clone(), host::check))
        .with_state(state)
}

/// Runs the server until Ctrl-C, writing its address (`listening on http://...`) and any model
/// files left out to `out` once it listens.
pub fn run(config: Config, out: &mut dyn std::io::Write) -> Result<(), ServeError> {
    let runtime = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    runtime.block_on(async move {
        let bound = bind(config).await?;
        writeln!(out, "biped serve: listening on http://{}/ (Ctrl-C stops it)", bound.local_addr())?;
        for (file, why) in bound.skipped() {
            writeln!(out, "left out {}: {why}", file.display())?;
        }
        out.flush()?;
        bound.serve(async { tokio::signal::ctrl_c().await.unwrap_or(()) }).await
    })
}
