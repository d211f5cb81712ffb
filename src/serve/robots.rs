//! Robot sessions over HTTP: `POST /sessions` (a goal line; the session id
//! and the first response), `POST /sessions/{id}/observe`,
//! `POST /sessions/{id}/outcome` and `GET /sessions/{id}`. Bodies are
//! `wasn session` lines, handled by [`Session::handle_line`], so both front
//! ends give the same responses and the same errors.
//!
//! Architecture invariant: one [`Session`] per episode, each behind its
//! own lock (a robot's requests are applied in order, robots run side by
//! side); an outcome holds [`super::State::learning`] from the re-read of
//! its weights to its commit.

use super::auth::{self, Write};
use super::{ApiError, Options, ServeError, Shared, blocking};
use crate::engine::Engine;
use crate::session::{Response, Session, Status};
use crate::store::Store;
use axum::Json;
use axum::Router;
use axum::extract::rejection::StringRejection;
use axum::extract::{ConnectInfo, Path, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::IntoResponse;
use axum::routing::{get, post};
use serde_json::Value;
use std::collections::{HashMap, VecDeque};
use std::net::{IpAddr, SocketAddr};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

/// Finished sessions kept for `GET /sessions/{id}`; older ones are dropped.
const FINISHED_KEPT: usize = 256;

type Held = Arc<Mutex<Session<'static>>>;

struct Entry {
    session: Held,
    /// The client that opened it (none for a session resumed at start).
    client: Option<IpAddr>,
    active: bool,
}

/// The sessions by id, and the finished ones' ids, oldest first.
type Table = (HashMap<String, Entry>, VecDeque<String>);

/// The sessions of the server, by id.
#[derive(Default)]
pub(crate) struct Sessions {
    table: Mutex<Table>,
}

fn poisoned<T>(_: T) -> ApiError {
    ApiError::new(
        StatusCode::INTERNAL_SERVER_ERROR,
        "a request failed while holding this lock",
    )
}

/// The session id of an episode: its IRI's last segment.
fn session_id(episode: &str) -> String {
    episode.rsplit(':').next().unwrap_or(episode).to_owned()
}

fn new_session(store: &'static Store, options: &Options) -> Result<Session<'static>, ApiError> {
    let engine = Engine::new(store, options.engine)
        .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, super::chain(&e)))?;
    let mut session = Session::detached(engine);
    for (name, iri) in &options.prefixes {
        session.add_prefix(name, iri);
    }
    Ok(session)
}

impl Sessions {
    /// A session for every active episode of the store, replayed from its
    /// log as `wasn session` resumes one (or abandoned, when it cannot be).
    pub(crate) fn resume(store: &'static Store, options: &Options) -> Result<Self, ServeError> {
        let mut resumed = HashMap::new();
        for iri in store.active_episodes()? {
            let engine = Engine::new(store, options.engine)?;
            let mut session = Session::resuming(engine, &iri)?;
            for (name, prefix) in &options.prefixes {
                session.add_prefix(name, prefix);
            }
            if let Some(notice) = session.notice() {
                eprintln!("{notice}");
            }
            if session.episode().is_some() {
                let entry = Entry {
                    session: Arc::new(Mutex::new(session)),
                    client: None,
                    active: true,
                };
                resumed.insert(session_id(iri.as_str()), entry);
            }
        }
        Ok(Self {
            table: Mutex::new((resumed, VecDeque::new())),
        })
    }

    fn lock(&self) -> Result<MutexGuard<'_, Table>, ApiError> {
        self.table.lock().map_err(poisoned)
    }

    fn insert(
        &self,
        id: String,
        session: Session<'static>,
        client: Option<IpAddr>,
    ) -> Result<(), ApiError> {
        let entry = Entry {
            session: Arc::new(Mutex::new(session)),
            client,
            active: true,
        };
        self.lock()?.0.insert(id, entry);
        Ok(())
    }

    fn get(&self, id: &str) -> Result<Held, ApiError> {
        self.lock()?
            .0
            .get(id)
            .map(|e| e.session.clone())
            .ok_or_else(|| ApiError::new(StatusCode::NOT_FOUND, format!("no session {id:?}")))
    }

    fn active_of(&self, client: IpAddr) -> Result<usize, ApiError> {
        Ok(self
            .lock()?
            .0
            .values()
            .filter(|e| e.active && e.client == Some(client))
            .count())
    }

    /// Marks `id` finished; the oldest finished sessions beyond
    /// [`FINISHED_KEPT`] are forgotten.
    fn finished(&self, id: &str) -> Result<(), ApiError> {
        let mut table = self.lock()?;
        let (entries, done) = &mut *table;
        if let Some(e) = entries.get_mut(id).filter(|e| e.active) {
            e.active = false;
            done.push_back(id.to_owned());
        }
        while done.len() > FINISHED_KEPT {
            if let Some(old) = done.pop_front() {
                entries.remove(&old);
            }
        }
        Ok(())
    }
}

pub(crate) fn routes() -> Router<Shared> {
    Router::new()
        .route("/sessions", post(create))
        .route("/sessions/{id}", get(status))
        .route("/sessions/{id}/observe", post(observe))
        .route("/sessions/{id}/outcome", post(outcome))
}

/// The body as a request line of `op`: the `op` filled in when missing,
/// refused when it is another. A body that is not a JSON object is left
/// to the session, whose error names where it fails.
fn line_of(body: &str, op: &str) -> Result<String, ApiError> {
    let Ok(Value::Object(mut object)) = serde_json::from_str::<Value>(body) else {
        return Ok(body.to_owned());
    };
    match object.get("op") {
        None => {
            object.insert("op".into(), Value::String(op.to_owned()));
        }
        Some(Value::String(given)) if given == op => {}
        Some(other) => {
            return Err(ApiError::bad_request(format!(
                "this route takes \"op\":\"{op}\", not {other}"
            )));
        }
    }
    Ok(Value::Object(object).to_string())
}

/// The body, or the JSON error of a refused one (too large: 413; not
/// UTF-8: 400).
fn text(body: Result<String, StringRejection>) -> Result<String, ApiError> {
    body.map_err(|e| ApiError::new(e.status(), e.body_text()))
}

/// The first response of a session, with its id (the keys in the order
/// `wasn session` writes them).
#[derive(serde::Serialize)]
struct Opened<'a> {
    #[serde(flatten)]
    response: &'a Response,
    session_id: &'a str,
}

/// The status code of a session's response: errors are the client's.
fn code(response: &Response, idle_before: bool) -> StatusCode {
    match response.status {
        Status::Error if idle_before => StatusCode::CONFLICT,
        Status::Error => StatusCode::BAD_REQUEST,
        _ => StatusCode::OK,
    }
}

#[utoipa::path(post, path = "/sessions", request_body = crate::session::Request,
    responses((status = 201, description = "the session id and the first response"),
              (status = 400, description = "a bad goal: the error response, nothing written"),
              (status = 429, description = "this client holds too many active sessions")))]
pub(crate) async fn create(
    State(state): State<Shared>,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    headers: HeaderMap,
    body: Result<String, StringRejection>,
) -> Result<axum::response::Response, ApiError> {
    auth::check(&state, &headers, Write::Session)?;
    let limit = state.options.sessions_per_client;
    if state.sessions.active_of(peer.ip())? >= limit {
        return Err(ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            format!("this client holds {limit} active sessions: send an outcome first"),
        ));
    }
    let line = line_of(&text(body)?, "goal")?;
    let shared = state.clone();
    blocking(move || {
        let mut session = new_session(shared.store, &shared.options)?;
        let started = Instant::now();
        let response = session.handle_line(&line);
        shared.metrics.cycle("goal", started.elapsed());
        let Some(episode) = response
            .episode
            .clone()
            .filter(|_| response.status != Status::Error)
        else {
            return Ok((StatusCode::BAD_REQUEST, Json(&response)).into_response());
        };
        let id = session_id(&episode);
        let body = Json(Opened {
            response: &response,
            session_id: &id,
        })
        .into_response();
        shared
            .sessions
            .insert(id.clone(), session, Some(peer.ip()))?;
        let location = [(header::LOCATION, format!("/sessions/{id}"))];
        Ok((StatusCode::CREATED, location, body).into_response())
    })
    .await
}

/// Applies one line to the session `id`; an outcome under the learning
/// lock, from weights re-read inside it.
async fn apply(
    state: Shared,
    id: String,
    line: String,
    op: &'static str,
) -> Result<axum::response::Response, ApiError> {
    let held = state.sessions.get(&id)?;
    blocking(move || {
        let mut session = held.lock().map_err(poisoned)?;
        let idle_before = session.episode().is_none();
        let started = Instant::now();
        let response = if op == "outcome" {
            let _order = state.learning.lock().map_err(poisoned)?;
            session
                .reread_weights()
                .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, super::chain(&e)))?;
            session.handle_line(&line)
        } else {
            session.handle_line(&line)
        };
        state.metrics.cycle(op, started.elapsed());
        if response.status == Status::Finished {
            state.sessions.finished(&id)?;
        }
        Ok((code(&response, idle_before), Json(&response)).into_response())
    })
    .await
}

#[utoipa::path(post, path = "/sessions/{id}/observe", request_body = crate::session::Request,
    params(("id" = String, Path, description = "the session id")),
    responses((status = 200, description = "the next recommendation"),
              (status = 400, description = "a bad observation: nothing written"),
              (status = 404, description = "no such session"),
              (status = 409, description = "the session's episode is over")))]
pub(crate) async fn observe(
    State(state): State<Shared>,
    Path(id): Path<String>,
    headers: HeaderMap,
    body: Result<String, StringRejection>,
) -> Result<axum::response::Response, ApiError> {
    auth::check(&state, &headers, Write::Session)?;
    let line = line_of(&text(body)?, "observe")?;
    apply(state, id, line, "observe").await
}

#[utoipa::path(post, path = "/sessions/{id}/outcome", request_body = crate::session::Request,
    params(("id" = String, Path, description = "the session id")),
    responses((status = 200, description = "the acquisition report (eq. 12)"),
              (status = 404, description = "no such session"),
              (status = 409, description = "the session's episode is over")))]
pub(crate) async fn outcome(
    State(state): State<Shared>,
    Path(id): Path<String>,
    headers: HeaderMap,
    body: Result<String, StringRejection>,
) -> Result<axum::response::Response, ApiError> {
    auth::check(&state, &headers, Write::Session)?;
    let line = line_of(&text(body)?, "outcome")?;
    apply(state, id, line, "outcome").await
}

#[utoipa::path(get, path = "/sessions/{id}",
    params(("id" = String, Path, description = "the session id")),
    responses((status = 200, description = "the answer to {\"op\":\"status\"}"),
              (status = 404, description = "no such session")))]
pub(crate) async fn status(
    State(state): State<Shared>,
    Path(id): Path<String>,
) -> Result<axum::response::Response, ApiError> {
    let held = state.sessions.get(&id)?;
    blocking(move || {
        let mut session = held.lock().map_err(poisoned)?;
        Ok(Json(session.handle_line(r#"{"op":"status"}"#)).into_response())
    })
    .await
}
