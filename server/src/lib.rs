//! `biped serve`: a local web app that designs a gait while a slider moves, and the JSON API
//! behind it (`GET /api/models`, `POST /api/design`, `POST /api/simulate`, `POST /api/analyze`,
//! `POST /api/push`, `POST /api/basin`).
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
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use state::AppState;
use std::future::Future;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::Semaphore;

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
    /// A client that has not sent a request's headers within this is disconnected (a slow
    /// client cannot hold a connection open by trickling bytes).
    pub header_timeout: Duration,
    /// Connections open at once; past it, new ones wait to be accepted.
    pub max_connections: usize,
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
            header_timeout: Duration::from_secs(10),
            max_connections: 256,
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

    /// Serves until `shutdown` completes, then lets the connections in flight finish (for up
    /// to 5 s). Each connection is HTTP/1.1 with [`Config::header_timeout`]; at most
    /// [`Config::max_connections`] are open at once.
    pub async fn serve(self, shutdown: impl Future<Output = ()> + Send + 'static) -> Result<(), ServeError> {
        let Bound { listener, state } = self;
        let (header_timeout, open) = (state.config.header_timeout, Arc::new(Semaphore::new(state.config.max_connections.max(1))));
        let router = router(state);
        let graceful = GracefulShutdown::new();
        let mut shutdown = std::pin::pin!(shutdown);
        loop {
            let permit = tokio::select! {
                permit = open.clone().acquire_owned() => match permit { Ok(p) => p, Err(_) => break },
                () = &mut shutdown => break,
            };
            let stream = tokio::select! {
                accepted = listener.accept() => match accepted {
                    Ok((stream, _)) => stream,
                    // Out of file descriptors, a connection reset before it was accepted: the
                    // listener itself is fine; wait a moment rather than spin.
                    Err(_) => {
                        tokio::time::sleep(Duration::from_millis(10)).await;
                        continue;
                    }
                },
                () = &mut shutdown => break,
            };
            let _ = stream.set_nodelay(true);
            let connection = hyper::server::conn::http1::Builder::new()
                .timer(TokioTimer::new())
                .header_read_timeout(header_timeout)
                .serve_connection(TokioIo::new(stream), TowerToHyperService::new(router.clone()));
            let connection = graceful.watch(connection);
            tokio::spawn(async move {
                // A connection's own failure (the client went away, a malformed request) ends
                // only that connection.
                let _ = connection.await;
                drop(permit);
            });
        }
        drop(listener);
        let _ = tokio::time::timeout(Duration::from_secs(5), graceful.shutdown()).await;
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
        .route("/api/push", post(api::push::push))
        .route("/api/basin", post(api::basin::basin))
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
