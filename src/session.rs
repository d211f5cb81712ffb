//! A robot session: the JSON-lines protocol over [`crate::engine`]. A
//! request line is parsed once, at this edge, into terms; the engine does
//! the rest, including every write. With persistence on, each request is
//! logged in the episode's named graph, so a session survives a restart of
//! the process (the log is replayed); an episode that can no longer be
//! replayed is marked abandoned instead (`resume.rs`), so a robot is never
//! locked out. A request may carry a `request_id`: a retried request gets the
//! response it had, without being applied twice (`memory.rs`).
//!
//! Architecture invariant: a request that fails writes nothing and leaves
//! the episode as it was; the response says why and the session goes on.

use crate::engine::{
    Acquisition, Engine, EngineError, Episode, Explanation, FeatureSet, Goal, Observation,
    Recommendation, Step,
};
use crate::store::StoreError;
use crate::vocab;
use oxigraph::model::NamedNode;
use std::collections::BTreeMap;

mod clock;
mod detection;
mod line;
mod memory;
mod resume;
mod shared;
mod status;

use clock::episode_iri;
pub use clock::now;
pub use detection::{DetectionLine, HypothesisLine, Point};
pub use line::{LINE_LIMIT, read_line};
pub use memory::{LastRequest, SessionState};
pub use status::Status;

/// A request line.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[cfg_attr(feature = "serve", derive(utoipa::ToSchema))]
#[serde(tag = "op", rename_all = "lowercase", deny_unknown_fields)]
pub enum Request {
    /// Start an episode: a target, where the robot is, what it sees.
    Goal {
        /// The target COS individual.
        target: String,
        /// The goal action (default `omrkf:findObject`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        action: Option<String>,
        /// The robot's place.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        at: Option<String>,
        /// Recognised individuals.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        objects: Vec<String>,
        /// Feature sets.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        #[cfg_attr(feature = "serve", schema(value_type = Vec<Object>))]
        features: Vec<FeatureSet>,
        /// A detector's reports: classes with scores.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        detections: Vec<DetectionLine>,
    },
    /// Report a perception.
    Observe {
        /// The robot's place.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        at: Option<String>,
        /// Recognised individuals (empty: none seen).
        #[serde(default)]
        objects: Vec<String>,
        /// Feature sets (empty: none seen).
        #[serde(default)]
        #[cfg_attr(feature = "serve", schema(value_type = Vec<Object>))]
        features: Vec<FeatureSet>,
        /// A detector's reports (empty: none).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        detections: Vec<DetectionLine>,
    },
    /// End the episode.
    Outcome {
        /// Whether the goal was achieved.
        success: bool,
    },
    /// Ask what the session is doing: the episode, the last applied request.
    Status,
}

impl Request {
    /// The `op` of the request, as sent.
    #[must_use]
    pub fn op(&self) -> &'static str {
        match self {
            Self::Goal { .. } => "goal",
            Self::Observe { .. } => "observe",
            Self::Outcome { .. } => "outcome",
            Self::Status => "status",
        }
    }
}

/// A request with its IRIs parsed.
#[derive(Debug, Clone, PartialEq)]
enum Command {
    Goal(Goal, Observation),
    Observe(Observation),
    Outcome(bool),
}

impl Command {
    /// The request as the episode graph logs it: full IRIs, so a resumed
    /// session may have other prefixes.
    fn log(&self) -> Result<String, serde_json::Error> {
        let iri = |n: &NamedNode| n.as_str().to_owned();
        let objects = |o: &Observation| o.objects.iter().map(iri).collect();
        let detections = |o: &Observation| o.detections.iter().map(DetectionLine::of).collect();
        let request = match self {
            Self::Goal(goal, obs) => Request::Goal {
                target: iri(&goal.target),
                action: goal.action.as_ref().map(iri),
                at: obs.at.as_ref().map(iri),
                objects: objects(obs),
                features: obs.features.clone(),
                detections: detections(obs),
            },
            Self::Observe(obs) => Request::Observe {
                at: obs.at.as_ref().map(iri),
                objects: objects(obs),
                features: obs.features.clone(),
                detections: detections(obs),
            },
            Self::Outcome(success) => Request::Outcome { success: *success },
        };
        serde_json::to_string(&request)
    }
}

/// Errors of a request. None of them ends the session.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SessionError {
    /// A request line longer than the limit (it was read and dropped).
    #[error("request line too long: {length} bytes, the limit is {limit}")]
    LineTooLong {
        /// The line's length in bytes.
        length: usize,
        /// The limit ([`LINE_LIMIT`] for `wasn session`).
        limit: usize,
    },
    /// A request line that is not UTF-8.
    #[error("request line is not UTF-8 at byte {}", .source.valid_up_to())]
    NotUtf8 {
        /// Where the bytes stop being UTF-8.
        source: std::str::Utf8Error,
    },
    /// A line that is not a valid request.
    #[error("malformed request")]
    Json(#[from] serde_json::Error),
    /// A `request_id` that is not a string.
    #[error("malformed request: request_id must be a string")]
    RequestIdType,
    /// A `request_id` already answered, sent again with another request.
    #[error("request_id {0:?} was already used for another request")]
    RequestIdReused(String),
    /// A request log that cannot be the log of an episode.
    #[error("the request log is damaged: {0}")]
    DamagedLog(&'static str),
    /// An IRI that does not parse or whose prefix is unknown.
    #[error("invalid IRI {text:?}")]
    Iri {
        /// The text as sent.
        text: String,
        /// Why it is not an IRI.
        source: oxigraph::model::IriParseError,
    },
    /// A field of a detection that is wrong, named as
    /// `detections[i].hypotheses[j].class`.
    #[error("{field}: {source}")]
    Field {
        /// The field.
        field: String,
        /// What is wrong with it.
        source: Box<SessionError>,
    },
    /// An observation or outcome without a goal.
    #[error("no active episode: send {{\"op\":\"goal\",...}} first")]
    NoEpisode,
    /// A goal while one is pursued.
    #[error("an episode is active ({0}): send its outcome first")]
    EpisodeActive(String),
    /// The engine refused.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The store refused.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// The response to a request.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[cfg_attr(feature = "serve", derive(utoipa::ToSchema))]
pub struct Response {
    /// What state the episode is in, or that the request failed.
    pub status: Status,
    /// The request's `request_id`, when it had one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub request_id: Option<String>,
    /// The episode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episode: Option<String>,
    /// Something the robot should know that is not about this request: on
    /// the first response of a session, that an episode was resumed or could
    /// not be and was abandoned.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub notice: Option<String>,
    /// The step (recommendation and explanation), its keys inline; its
    /// status is the response's.
    #[serde(
        flatten,
        serialize_with = "step_inline",
        skip_serializing_if = "Option::is_none"
    )]
    #[cfg_attr(feature = "serve", schema(value_type = Option<Object>))]
    pub step: Option<Step>,
    /// The answer to `status`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub session: Option<SessionState>,
    /// The knowledge acquisition report of an outcome.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "serve", schema(value_type = Option<Object>))]
    pub acquisition: Option<Acquisition>,
    /// The problem, for `error`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// A step's keys but its status (the response has it already: JSON keys
/// must be unique).
fn step_inline<S: serde::Serializer>(step: &Option<Step>, s: S) -> Result<S::Ok, S::Error> {
    #[derive(serde::Serialize)]
    struct Inline<'a> {
        #[serde(skip_serializing_if = "Option::is_none")]
        recommendation: Option<&'a Recommendation>,
        explanation: &'a Explanation,
    }
    match step {
        Some(step) => serde::Serialize::serialize(
            &Inline {
                recommendation: step.recommendation.as_ref(),
                explanation: &step.explanation,
            },
            s,
        ),
        None => s.serialize_none(),
    }
}

/// An error and its causes, as one line.
fn chain(e: &dyn std::error::Error) -> String {
    let mut message = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        message.push_str(": ");
        message.push_str(&s.to_string());
        source = s.source();
    }
    message
}

impl Response {
    fn new(status: Status) -> Self {
        Self {
            status,
            request_id: None,
            episode: None,
            notice: None,
            step: None,
            session: None,
            acquisition: None,
            error: None,
        }
    }

    fn error(e: &SessionError) -> Self {
        Self {
            error: Some(chain(e)),
            ..Self::new(Status::Error)
        }
    }

    fn step(ep: &Episode, step: Step) -> Self {
        let status = step.status.into();
        Self {
            episode: Some(ep.iri.as_str().to_owned()),
            step: Some(step),
            ..Self::new(status)
        }
    }
}

/// A session: an engine, the prefixes requests may use, the episode, and
/// what it remembers of the requests it answered.
pub struct Session<'s> {
    engine: Engine<'s>,
    prefixes: BTreeMap<String, String>,
    episode: Option<Episode>,
    // Send, so that a server can hand a session from thread to thread.
    clock: Box<dyn FnMut() -> String + Send + 's>,
    persist: bool,
    memory: memory::Memory,
    /// Said once, on the next response.
    notice: Option<String>,
}

impl<'s> Session<'s> {
    /// A session over `engine`. With `persist`, every request is written to
    /// the episode's named graph, an outcome's learning to the wASN, and an
    /// active episode found in the store is resumed.
    ///
    /// # Errors
    /// Storage failures only: an episode that cannot be replayed is marked
    /// abandoned, and the first response says so ([`Response::notice`]).
    pub fn new(engine: Engine<'s>, persist: bool) -> Result<Self, SessionError> {
        let mut session = Self::idle(engine, persist);
        if persist {
            session.resume()?;
        }
        Ok(session)
    }

    /// A session over `engine` with no episode, resuming nothing.
    fn idle(engine: Engine<'s>, persist: bool) -> Self {
        let prefixes = vocab::PREFIXES
            .iter()
            .map(|(name, iri)| ((*name).to_owned(), (*iri).to_owned()))
            .collect();
        Self {
            engine,
            prefixes,
            episode: None,
            clock: Box::new(now),
            persist,
            memory: memory::Memory::default(),
            notice: None,
        }
    }

    /// Replaces the clock (tests and replays use a fixed one).
    #[must_use]
    pub fn with_clock(mut self, clock: impl FnMut() -> String + Send + 's) -> Self {
        self.clock = Box::new(clock);
        self
    }

    /// Lets requests write `name:local` for `iri` + `local`.
    pub fn add_prefix(&mut self, name: &str, iri: &str) {
        self.prefixes.insert(name.to_owned(), iri.to_owned());
    }

    /// The episode being pursued, if any.
    #[must_use]
    pub fn episode(&self) -> Option<&Episode> {
        self.episode.as_ref()
    }

    /// The engine.
    pub fn engine(&mut self) -> &mut Engine<'s> {
        &mut self.engine
    }

    /// What the session would say first (resumed, or abandoned and why),
    /// until a response has said it.
    #[must_use]
    pub fn notice(&self) -> Option<&str> {
        self.notice.as_deref()
    }

    /// Handles one JSON line, with its optional `request_id`; errors become
    /// error responses.
    pub fn handle_line(&mut self, line: &str) -> Response {
        let mut response = match parse_line(line) {
            Ok((id, request)) => self.handle_with_id(id.as_deref(), &request),
            Err((id, e)) => Response {
                request_id: id,
                ..Response::error(&e)
            },
        };
        response.notice = response.notice.or_else(|| self.notice.take());
        response
    }

    /// Answers a line that could not be read as text ([`read_line`]'s
    /// refusals): an error response, nothing changed.
    pub fn refuse(&mut self, error: &SessionError) -> Response {
        Response {
            notice: self.notice.take(),
            ..Response::error(error)
        }
    }

    /// Uses the time between requests, while the robot carries out the
    /// last recommendation, to read what the next cycle will probably need
    /// ([`Engine::read_ahead`]); returns the nodes read. Answers nothing
    /// and changes no state a response depends on. A storage failure here
    /// is left for the next request, which meets it and reports it.
    pub fn read_ahead(&mut self) -> usize {
        let Some(ep) = &mut self.episode else {
            return 0;
        };
        // The answered request's write first (`Config::answer_first`).
        if self.engine.flush(ep).is_err() || ep.status != crate::engine::Status::Searching {
            return 0;
        }
        self.engine.read_ahead(ep).unwrap_or(0)
    }

    /// Handles one request under `request_id`: a request already answered
    /// under that id gets its first response again and is not applied twice.
    pub fn handle_with_id(&mut self, request_id: Option<&str>, request: &Request) -> Response {
        if let Some(id) = request_id {
            match self.memory.recall(id, request) {
                Ok(Some(response)) => return response,
                Ok(None) => {}
                Err(e) => {
                    return Response {
                        request_id: Some(id.to_owned()),
                        ..Response::error(&e)
                    };
                }
            }
        }
        let time = (self.clock)();
        let mut response = self
            .handle_at(request, &time)
            .unwrap_or_else(|e| Response::error(&e));
        response.request_id = request_id.map(str::to_owned);
        if response.status != Status::Error && *request != Request::Status {
            self.memory.applied(request, request_id, &time, &response);
        }
        response
    }

    /// Handles one request.
    ///
    /// # Errors
    /// Bad IRIs, requests out of order, engine or store failures. The
    /// session and the store are unchanged then.
    pub fn handle(&mut self, request: &Request) -> Result<Response, SessionError> {
        let time = (self.clock)();
        let response = self.handle_at(request, &time)?;
        if *request != Request::Status {
            self.memory.applied(request, None, &time, &response);
        }
        Ok(response)
    }

    fn handle_at(&mut self, request: &Request, time: &str) -> Result<Response, SessionError> {
        if *request == Request::Status {
            return Ok(self.status());
        }
        let command = self.parse(request)?;
        self.apply(command, time, self.persist)
    }

    /// The answer to `status`: the episode's state, or idle.
    fn status(&self) -> Response {
        let state = self.memory.state(self.episode.as_ref());
        Response {
            episode: state.episode.clone(),
            session: Some(state),
            ..Response::new(
                self.episode
                    .as_ref()
                    .map_or(Status::Idle, |e| e.status.into()),
            )
        }
    }

    fn iri(&self, text: &str) -> Result<NamedNode, SessionError> {
        let expanded = match text.split_once(':') {
            Some((prefix, local))
                if !local.starts_with("//") && self.prefixes.contains_key(prefix) =>
            {
                format!("{}{local}", self.prefixes[prefix])
            }
            _ => text.to_owned(),
        };
        NamedNode::new(&expanded).map_err(|source| SessionError::Iri {
            text: text.to_owned(),
            source,
        })
    }

    fn observation(
        &self,
        at: Option<&String>,
        objects: &[String],
        features: &[FeatureSet],
        detections: &[DetectionLine],
    ) -> Result<Observation, SessionError> {
        let field_iri = |text: &str, field: String| {
            self.iri(text).map_err(|e| SessionError::Field {
                field,
                source: Box::new(e),
            })
        };
        Ok(Observation {
            at: at.map(|a| self.iri(a)).transpose()?,
            objects: objects
                .iter()
                .map(|o| self.iri(o))
                .collect::<Result<_, _>>()?,
            features: features.to_vec(),
            detections: detections
                .iter()
                .enumerate()
                .map(|(i, d)| d.parse(&format!("detections[{i}]"), field_iri))
                .collect::<Result<_, _>>()?,
        })
    }

    /// The request with its IRIs parsed: the only place text becomes terms.
    fn parse(&self, request: &Request) -> Result<Command, SessionError> {
        Ok(match request {
            Request::Goal {
                target,
                action,
                at,
                objects,
                features,
                detections,
            } => Command::Goal(
                Goal {
                    target: self.iri(target)?,
                    action: action.as_deref().map(|a| self.iri(a)).transpose()?,
                },
                self.observation(at.as_ref(), objects, features, detections)?,
            ),
            Request::Observe {
                at,
                objects,
                features,
                detections,
            } => Command::Observe(self.observation(at.as_ref(), objects, features, detections)?),
            Request::Outcome { success } => Command::Outcome(*success),
            Request::Status => return Err(SessionError::DamagedLog("status is not logged")),
        })
    }

    fn apply(
        &mut self,
        command: Command,
        time: &str,
        persist: bool,
    ) -> Result<Response, SessionError> {
        let logged = if persist { Some(command.log()?) } else { None };
        let log = logged.as_deref();
        match command {
            Command::Goal(goal, obs) => {
                if let Some(ep) = &self.episode {
                    return Err(SessionError::EpisodeActive(ep.iri.to_string()));
                }
                let prefix = self.engine.store().robot_episode_prefix();
                self.start(episode_iri(time, prefix.as_deref()), &goal, &obs, time, log)
            }
            Command::Observe(obs) => {
                let ep = self.episode.as_mut().ok_or(SessionError::NoEpisode)?;
                let step = self.engine.observe(ep, &obs, time, log)?;
                Ok(Response::step(ep, step))
            }
            Command::Outcome(success) => {
                let ep = self.episode.as_mut().ok_or(SessionError::NoEpisode)?;
                let acquisition = self.engine.outcome(ep, success, time, log)?;
                let iri = ep.iri.as_str().to_owned();
                self.episode = None;
                Ok(Response {
                    episode: Some(iri),
                    acquisition: Some(acquisition),
                    ..Response::new(Status::Finished)
                })
            }
        }
    }

    /// Starts the episode `iri`: the one place a goal becomes an episode,
    /// for a new goal and for a resumed one.
    fn start(
        &mut self,
        iri: NamedNode,
        goal: &Goal,
        obs: &Observation,
        time: &str,
        log: Option<&str>,
    ) -> Result<Response, SessionError> {
        let (ep, step) = self.engine.start(iri, goal, obs, time, log)?;
        let response = Response::step(&ep, step);
        self.episode = Some(ep);
        Ok(response)
    }
}

/// A request line: its `request_id` (a string, when present) and the
/// request. The id is kept even when the request is refused, so the
/// response can carry it.
fn parse_line(line: &str) -> Result<(Option<String>, Request), (Option<String>, SessionError)> {
    let mut value: serde_json::Value = serde_json::from_str(line).map_err(|e| (None, e.into()))?;
    if value.is_object() {
        line::strict_keys(line).map_err(|e| (None, e.into()))?;
    }
    let id = match value.as_object_mut().and_then(|o| o.remove("request_id")) {
        None => None,
        Some(serde_json::Value::String(id)) => Some(id),
        Some(_) => return Err((None, SessionError::RequestIdType)),
    };
    match serde_json::from_value(value) {
        Ok(request) => Ok((id, request)),
        Err(e) => Err((id, e.into())),
    }
}
