//! Robot sessions over HTTP: `POST /sessions` (a goal line; the session id
//! and the first response), `POST /sessions/{id}/observe`,
//! `POST /sessions/{id}/outcome` and `GET /sessions/{id}`. Bodies are
//! `wasn session` lines, handled by [`Session::handle_line`], so both front
//! ends give the same responses and the same errors.
//!
//! Architecture invariant: one [`Session`] per episode, each behind its
//! own lock (a robot's requests are applied in order, robots run side by
//! side); an outcome holds the learning lock from the re-read of its
//! weights to its commit. Engines go on to new sessions only as
//! `table.rs` allows.

use super::auth::{self, Write};
use super::table::{Answered, Found, Sessions, Tomb, poisoned};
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
use serde_json::json;
use std::net::SocketAddr;
use std::time::Instant;

/// The session id of an episode: its IRI's last segment.
fn session_id(episode: &str) -> String {
    episode.rsplit(':').next().unwrap_or(episode).to_owned()
}

/// A session for a new goal: on an engine a finished session handed on
/// when one is still the store's, else on a new one.
fn new_session(state: &super::State) -> Result<Session<'static>, ApiError> {
    let handed_on = state.sessions.take_engine()?;
    state.metrics.engine(handed_on.is_some());
    let engine = match handed_on {
        Some(engine) => engine,
        None => Engine::new(state.store, state.options.engine)
            .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, super::chain(&e)))?,
    };
    let options = &state.options;
    let mut session = Session::detached(engine);
    for (name, iri) in &options.prefixes {
        session.add_prefix(name, iri);
    }
    Ok(session)
}

/// A session for every active episode of the store, replayed from its log
/// as `wasn session` resumes one (or abandoned, when it cannot be).
pub(crate) fn resume(store: &'static Store, options: &Options) -> Result<Sessions, ServeError> {
    let mut resumed = Vec::new();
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
            resumed.push((session_id(iri.as_str()), session));
        }
    }
    Ok(Sessions::resumed(resumed))
}

pub(crate) fn routes() -> Router<Shared> {
    Router::new()
        .route("/sessions", post(create))
        .route("/sessions/{id}", get(status).delete(abandon))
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
    responses((status = 201, description = "the first response, with `session_id`", body = Response),
              (status = 400, description = "a bad goal: the error response, nothing written", body = Response),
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
        // Read before the engine is: a write in between leaves it unclean.
        let born = shared.sessions.generation();
        let mut session = new_session(&shared)?;
        let started = Instant::now();
        let response = session.handle_line(&line);
        shared.metrics.cycle("goal", started.elapsed());
        if let Some(f) = session.engine().last_frame() {
            shared.metrics.frame(f.took);
        }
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
            .insert(id.clone(), session, Some(peer.ip()), born)?;
        let location = [(header::LOCATION, format!("/sessions/{id}"))];
        Ok((StatusCode::CREATED, location, body).into_response())
    })
    .await
}

/// An outcome as the tombstone keeps it.
fn answered(line: &str, response: &Response) -> Answered {
    let mut request: Value = serde_json::from_str(line).unwrap_or(Value::Null);
    let request_id = request
        .as_object_mut()
        .and_then(|o| o.remove("request_id"))
        .and_then(|v| v.as_str().map(str::to_owned));
    Answered {
        request,
        request_id,
        response: response.clone(),
    }
}

/// A request to a session whose engine went on: a retried outcome gets
/// its first response, anything else is answered as a finished session
/// answers it.
fn after_end(tomb: &Tomb, line: &str, op: &str) -> axum::response::Response {
    let retry = answered(line, &tomb.status);
    let error = |status: StatusCode, message: String| {
        let body = json!({"status": "error", "request_id": retry.request_id, "error": message});
        (status, Json(body)).into_response()
    };
    match (&tomb.outcome, &retry.request_id) {
        (Some(first), Some(id)) if op == "outcome" && first.request_id.as_ref() == Some(id) => {
            if first.request == retry.request {
                (StatusCode::OK, Json(&first.response)).into_response()
            } else {
                let message = format!("request_id {id:?} was already used for another request");
                error(StatusCode::BAD_REQUEST, message)
            }
        }
        _ => error(
            StatusCode::CONFLICT,
            "no active episode: send {\"op\":\"goal\",...} first".to_owned(),
        ),
    }
}

/// Applies one line to the session `id`; an outcome under the learning
/// lock, from weights re-read inside it.
async fn apply(
    state: Shared,
    id: String,
    line: String,
    op: &'static str,
) -> Result<axum::response::Response, ApiError> {
    let (held, born) = match state.sessions.get(&id)? {
        Found::Live(held, born) => (held, born),
        Found::Gone(tomb) => return Ok(after_end(&tomb, &line, op)),
    };
    blocking(move || {
        let mut session = held.lock().map_err(poisoned)?;
        let idle_before = session.episode().is_none();
        let started = Instant::now();
        let response = if op == "outcome" {
            let _order = state.learning.lock().map_err(poisoned)?;
            // No write since the engine was made: its caches are the store's.
            let clean = state.sessions.generation() == born;
            session
                .reread_weights()
                .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, super::chain(&e)))?;
            let response = session.handle_line(&line);
            if response.status == Status::Finished && !idle_before {
                let now = state.sessions.wrote();
                let outcome = answered(&line, &response);
                state
                    .sessions
                    .finished(&id, Some(outcome), clean.then_some(now))?;
            }
            response
        } else {
            session.handle_line(&line)
        };
        state.metrics.cycle(op, started.elapsed());
        if let Some(f) = session.engine().last_frame().filter(|_| op == "observe") {
            state.metrics.frame(f.took);
        }
        Ok((code(&response, idle_before), Json(&response)).into_response())
    })
    .await
}

#[utoipa::path(post, path = "/sessions/{id}/observe", request_body = crate::session::Request,
    params(("id" = String, Path, description = "the session id")),
    responses((status = 200, description = "the next recommendation", body = Response),
              (status = 400, description = "a bad observation: nothing written", body = Response),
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
    responses((status = 200, description = "the acquisition report (eq. 12)", body = Response),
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
    responses((status = 200, description = "the answer to {\"op\":\"status\"}", body = Response),
              (status = 404, description = "no such session")))]
pub(crate) async fn status(
    State(state): State<Shared>,
    Path(id): Path<String>,
) -> Result<axum::response::Response, ApiError> {
    let held = match state.sessions.get(&id)? {
        Found::Live(held, _) => held,
        Found::Gone(tomb) => return Ok(Json(&tomb.status).into_response()),
    };
    blocking(move || {
        let mut session = held.lock().map_err(poisoned)?;
        Ok(Json(session.handle_line(r#"{"op":"status"}"#)).into_response())
    })
    .await
}

#[utoipa::path(delete, path = "/sessions/{id}",
    params(("id" = String, Path, description = "the session id")),
    responses((status = 200, description = "the episode is abandoned (no outcome, no learning); the session is idle"),
              (status = 404, description = "no such session"),
              (status = 409, description = "the session's episode is over")))]
pub(crate) async fn abandon(
    State(state): State<Shared>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<axum::response::Response, ApiError> {
    auth::check(&state, &headers, Write::Session)?;
    let over = || ApiError::new(StatusCode::CONFLICT, "the session's episode is over");
    let Found::Live(held, _) = state.sessions.get(&id)? else {
        return Err(over());
    };
    blocking(move || {
        let mut session = held.lock().map_err(poisoned)?;
        // A literal of the episode graph, bound as a term by the store.
        let reason = ["abandoned over HTTP by session ", id.as_str()].concat();
        let episode = session
            .abandon(&reason)
            .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, super::chain(&e)))?
            .ok_or_else(over)?;
        state.sessions.finished(&id, None, None)?;
        let body = json!({"status": "abandoned", "episode": episode.as_str(), "session_id": id});
        Ok(Json(body).into_response())
    })
    .await
}
