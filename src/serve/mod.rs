//! `wasn serve`: one process owns the store and serves robots and people's
//! tools over HTTP (hyper connections, axum routing, on tokio: no HTTP of
//! our own; `listen.rs`). Robot sessions speak
//! the JSON of `wasn session` lines (`robots.rs`, over
//! [`crate::session::Session`]), people's tools the SPARQL 1.1 Protocol and
//! the Graph Store Protocol's `GET`/`POST /store` (`sparql.rs`, over the
//! store's own query, update, load and export), beside `/health`,
//! `/metrics` (`metrics.rs`) and `/openapi.json` (`openapi.rs`).
//!
//! Architecture invariants:
//! - Every write that can change a weight — an outcome's learning, a SPARQL
//!   update, a load — runs under one lock (`State::learning`), and an
//!   outcome re-reads the weights it learns from inside it, so eq. (12)
//!   never starts from a weight another writer has replaced
//!   (`docs/serve.md`).
//! - Blocking work (the engine, the store) runs on tokio's blocking pool,
//!   never on the threads that drive connections.
//! - A refused request writes nothing and gets a JSON error.

mod auth;
mod listen;
mod metrics;
mod negotiate;
mod openapi;
mod robots;
mod sparql;
mod table;

pub use auth::{TokenError, read_token};

use crate::engine::Config;
use crate::store::{Store, StoreError};
use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How the server runs: what the command line sets.
#[derive(Debug, Clone)]
pub struct Options {
    /// The address to listen on (127.0.0.1 unless told otherwise).
    pub bind: SocketAddr,
    /// The bearer token writes need; none makes SPARQL update and loads
    /// refused (the server is read-only for them).
    pub token: Option<String>,
    /// Refuse every write: sessions, updates and loads.
    pub read_only: bool,
    /// The engine settings of every session.
    pub engine: Config,
    /// Prefixes session requests may use, as (name, IRI).
    pub prefixes: Vec<(String, String)>,
    /// The largest request body of `POST /store`, in bytes.
    pub load_limit: usize,
    /// The time a query or update may take before it is cancelled.
    pub query_timeout: Duration,
    /// The most bytes of results one query may return.
    pub result_limit: usize,
    /// Active sessions one client address may hold.
    pub sessions_per_client: usize,
    /// The time a client has to send a request's headers (hyper counts it
    /// from the end of the previous response on a kept-alive connection).
    pub header_timeout: Duration,
}

impl Options {
    /// Localhost on `port`, no token, the default limits.
    #[must_use]
    pub fn local(port: u16) -> Self {
        Self {
            bind: SocketAddr::from(([127, 0, 0, 1], port)),
            token: None,
            read_only: false,
            engine: Config::default(),
            prefixes: Vec::new(),
            load_limit: 64 << 20,
            query_timeout: Duration::from_secs(30),
            result_limit: 256 << 20,
            sessions_per_client: 32,
            header_timeout: Duration::from_secs(30),
        }
    }
}

/// Errors of starting or running the server.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ServeError {
    /// The address cannot be listened on.
    #[error("cannot listen on {addr}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// Why.
        source: std::io::Error,
    },
    /// The runtime or the connection loop failed.
    #[error("the server failed")]
    Io(#[from] std::io::Error),
    /// The store failed while resuming episodes.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The engine settings are refused.
    #[error(transparent)]
    Engine(#[from] crate::engine::EngineError),
    /// A session could not be restored.
    #[error(transparent)]
    Session(#[from] crate::session::SessionError),
}

/// What every handler shares.
pub(crate) struct State {
    pub(crate) store: &'static Store,
    pub(crate) options: Options,
    pub(crate) sessions: table::Sessions,
    /// Held by every write that can change a weight: outcomes, updates,
    /// loads. oxigraph's transactions are repeatable-read, not
    /// serializable, so two of them computing from the same weight would
    /// lose one update; this lock orders them.
    pub(crate) learning: Mutex<()>,
    pub(crate) metrics: metrics::Metrics,
}

pub(crate) type Shared = Arc<State>;

/// A refused request: its status and a message, sent as
/// `{"status":"error","error":…}`.
#[derive(Debug)]
pub(crate) struct ApiError {
    pub(crate) status: StatusCode,
    pub(crate) message: String,
}

impl ApiError {
    pub(crate) fn new(status: StatusCode, message: impl Into<String>) -> Self {
        Self {
            status,
            message: message.into(),
        }
    }

    pub(crate) fn bad_request(message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, message)
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        let status = match &e {
            StoreError::Storage(_) | StoreError::Io { .. } | StoreError::Open { .. } => {
                StatusCode::INTERNAL_SERVER_ERROR
            }
            StoreError::QueryCancelled { .. } | StoreError::UpdateCancelled { .. } => {
                StatusCode::SERVICE_UNAVAILABLE
            }
            _ => StatusCode::BAD_REQUEST,
        };
        Self::new(status, chain(&e))
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::json!({ "status": "error", "error": self.message });
        let mut response = (self.status, axum::Json(body)).into_response();
        if self.status == StatusCode::UNAUTHORIZED {
            response.headers_mut().insert(
                axum::http::header::WWW_AUTHENTICATE,
                axum::http::HeaderValue::from_static("Bearer realm=\"wasn\""),
            );
        }
        response
    }
}

/// An error and its causes, as one line (what the CLI prints).
pub(crate) fn chain(e: &dyn std::error::Error) -> String {
    let mut message = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        message.push_str(": ");
        message.push_str(&s.to_string());
        source = s.source();
    }
    message
}

/// Runs `work` on the blocking pool (the engine and the store block).
pub(crate) async fn blocking<T: Send + 'static>(
    work: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(work).await.map_err(|e| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("the request's task failed: {e}"),
        )
    })?
}

/// The routes, over a state holding `store`: what [`run`] serves.
///
/// # Errors
/// When the active episodes of the store cannot be resumed.
fn router(store: &'static Store, options: Options) -> Result<Router, ServeError> {
    // Refused now rather than at every goal.
    options
        .engine
        .validate()
        .map_err(crate::engine::EngineError::from)?;
    let sessions = robots::resume(store, &options)?;
    let state = Arc::new(State {
        store,
        sessions,
        options,
        learning: Mutex::new(()),
        metrics: metrics::Metrics::default(),
    });
    let load_limit = state.options.load_limit;
    Ok(Router::new()
        .merge(robots::routes())
        .merge(sparql::routes(load_limit))
        .merge(metrics::routes())
        .merge(openapi::routes())
        .layer(DefaultBodyLimit::max(crate::session::LINE_LIMIT))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            metrics::count,
        ))
        .with_state(state))
}

/// Serves `store` until SIGTERM or Ctrl-C; `ready` is told the address
/// listened on (the port of `:0` resolved) before the first request.
/// Requests under way finish before it returns; active episodes stay in the
/// store, and the next server resumes them.
///
/// The store is leaked: handlers on the blocking pool borrow it for the
/// life of the process, and RocksDB's log already holds every commit.
///
/// # Errors
/// When the address cannot be bound, episodes cannot be resumed, or the
/// runtime fails.
pub fn run(
    store: Store,
    options: Options,
    ready: impl FnOnce(SocketAddr),
) -> Result<(), ServeError> {
    let store: &'static Store = Box::leak(Box::new(store));
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    runtime.block_on(async move {
        let addr = options.bind;
        let header_timeout = options.header_timeout;
        let app = router(store, options)?;
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .map_err(|source| ServeError::Bind { addr, source })?;
        ready(listener.local_addr()?);
        listen::serve(listener, app, header_timeout, shutdown()).await;
        Ok(())
    })
}

/// Resolves on SIGTERM or Ctrl-C.
async fn shutdown() {
    let ctrl_c = async {
        // Without a handler there is nothing to wait for but SIGTERM.
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = term => {},
    }
}
