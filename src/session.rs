//! A robot session: the JSON-lines protocol over [`crate::engine`]. A
//! request line is parsed once, at this edge, into terms; the engine does
//! the rest, including every write. With persistence on, each request is
//! logged in the episode's named graph, so a session survives a restart of
//! the process (the log is replayed).
//!
//! Architecture invariant: a request that fails writes nothing and leaves
//! the episode as it was; the response says why and the session goes on.

use crate::engine::{
    Acquisition, Engine, EngineError, Episode, Event, FeatureSet, Goal, Observation, Step,
};
use crate::store::StoreError;
use crate::vocab;
use oxigraph::model::NamedNode;
use std::collections::BTreeMap;

mod line;

pub use line::{LINE_LIMIT, read_line};

/// A request line.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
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
        features: Vec<FeatureSet>,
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
        features: Vec<FeatureSet>,
    },
    /// End the episode.
    Outcome {
        /// Whether the goal was achieved.
        success: bool,
    },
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
        let request = match self {
            Self::Goal(goal, obs) => Request::Goal {
                target: iri(&goal.target),
                action: goal.action.as_ref().map(iri),
                at: obs.at.as_ref().map(iri),
                objects: objects(obs),
                features: obs.features.clone(),
            },
            Self::Observe(obs) => Request::Observe {
                at: obs.at.as_ref().map(iri),
                objects: objects(obs),
                features: obs.features.clone(),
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
    #[error("malformed request: {0}")]
    Json(#[from] serde_json::Error),
    /// An IRI that does not parse or whose prefix is unknown.
    #[error("invalid IRI {text:?}: {source}")]
    Iri {
        /// The text as sent.
        text: String,
        /// Why it is not an IRI.
        source: oxigraph::model::IriParseError,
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

/// The state a response reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The episode goes on: do the recommendation.
    Searching,
    /// The goal was perceived: send the outcome.
    GoalReached,
    /// The engine gave up: send the outcome.
    GaveUp,
    /// The outcome was recorded; the episode is over.
    Finished,
    /// The request was refused; nothing changed.
    Error,
}

impl From<crate::engine::Status> for Status {
    fn from(s: crate::engine::Status) -> Self {
        match s {
            crate::engine::Status::Searching => Self::Searching,
            crate::engine::Status::GoalReached => Self::GoalReached,
            crate::engine::Status::GaveUp => Self::GaveUp,
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Searching => "searching",
            Self::GoalReached => "goal_reached",
            Self::GaveUp => "gave_up",
            Self::Finished => "finished",
            Self::Error => "error",
        })
    }
}

/// The response to a request.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Response {
    /// What state the episode is in, or that the request failed.
    pub status: Status,
    /// The episode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episode: Option<String>,
    /// The step (recommendation and explanation).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub step: Option<Step>,
    /// The knowledge acquisition report of an outcome.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub acquisition: Option<Acquisition>,
    /// The problem, for `error`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl Response {
    fn error(e: &SessionError) -> Self {
        let mut message = e.to_string();
        let mut source = std::error::Error::source(e);
        while let Some(s) = source {
            message.push_str(": ");
            message.push_str(&s.to_string());
            source = s.source();
        }
        Self {
            status: Status::Error,
            episode: None,
            step: None,
            acquisition: None,
            error: Some(message),
        }
    }

    fn step(ep: &Episode, step: Step) -> Self {
        Self {
            status: step.status.into(),
            episode: Some(ep.iri.as_str().to_owned()),
            step: Some(step),
            acquisition: None,
            error: None,
        }
    }
}

/// A session: an engine, the prefixes requests may use, and the episode.
pub struct Session<'s> {
    engine: Engine<'s>,
    prefixes: BTreeMap<String, String>,
    episode: Option<Episode>,
    clock: Box<dyn FnMut() -> String + 's>,
    persist: bool,
}

/// The current time as `xsd:dateTime` (UTC, millisecond precision).
#[must_use]
pub fn now() -> String {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let secs = d.as_secs();
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{:03}Z",
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60,
        d.subsec_millis()
    )
}

impl<'s> Session<'s> {
    /// A session over `engine`. With `persist`, every request is written to
    /// the episode's named graph, an outcome's learning to the wASN, and an
    /// active episode found in the store is resumed.
    ///
    /// # Errors
    /// When resuming fails.
    pub fn new(engine: Engine<'s>, persist: bool) -> Result<Self, SessionError> {
        let prefixes = vocab::PREFIXES
            .iter()
            .map(|(name, iri)| ((*name).to_owned(), (*iri).to_owned()))
            .collect();
        let mut session = Self {
            engine,
            prefixes,
            episode: None,
            clock: Box::new(now),
            persist,
        };
        if persist {
            session.resume()?;
        }
        Ok(session)
    }

    /// Replaces the clock (tests and replays use a fixed one).
    #[must_use]
    pub fn with_clock(mut self, clock: impl FnMut() -> String + 's) -> Self {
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

    /// Handles one JSON line; errors become error responses.
    pub fn handle_line(&mut self, line: &str) -> Response {
        match serde_json::from_str::<Request>(line) {
            Ok(request) => self
                .handle(&request)
                .unwrap_or_else(|e| Response::error(&e)),
            Err(e) => Response::error(&SessionError::Json(e)),
        }
    }

    /// Answers a line that could not be read as text ([`read_line`]'s
    /// refusals): an error response, nothing changed.
    pub fn refuse(&mut self, error: &SessionError) -> Response {
        Response::error(error)
    }

    /// Handles one request.
    ///
    /// # Errors
    /// Bad IRIs, requests out of order, engine or store failures. The
    /// session and the store are unchanged then.
    pub fn handle(&mut self, request: &Request) -> Result<Response, SessionError> {
        let time = (self.clock)();
        let command = self.parse(request)?;
        self.apply(command, &time, self.persist)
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
    ) -> Result<Observation, SessionError> {
        Ok(Observation {
            at: at.map(|a| self.iri(a)).transpose()?,
            objects: objects
                .iter()
                .map(|o| self.iri(o))
                .collect::<Result<_, _>>()?,
            features: features.to_vec(),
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
            } => Command::Goal(
                Goal {
                    target: self.iri(target)?,
                    action: action.as_deref().map(|a| self.iri(a)).transpose()?,
                },
                self.observation(at.as_ref(), objects, features)?,
            ),
            Request::Observe {
                at,
                objects,
                features,
            } => Command::Observe(self.observation(at.as_ref(), objects, features)?),
            Request::Outcome { success } => Command::Outcome(*success),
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
                self.start(episode_iri(time), &goal, &obs, time, log)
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
                    status: Status::Finished,
                    episode: Some(iri),
                    step: None,
                    acquisition: Some(acquisition),
                    error: None,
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

    /// Restores the newest active episode by replaying its requests.
    fn resume(&mut self) -> Result<(), SessionError> {
        let store = self.engine.store();
        let Some(iri) = store.active_episodes()?.into_iter().next() else {
            return Ok(());
        };
        let events: Vec<Event> = store
            .episode_events(&iri)?
            .into_iter()
            .map(|(request, time)| Event { request, time })
            .collect();
        for (i, event) in events.iter().enumerate() {
            let request: Request = serde_json::from_str(&event.request)?;
            let command = self.parse(&request)?;
            match (i, command) {
                // The episode keeps its IRI across the restart.
                (0, Command::Goal(goal, obs)) => {
                    let (ep, _) = self
                        .engine
                        .start(iri.clone(), &goal, &obs, &event.time, None)?;
                    self.episode = Some(ep);
                }
                (0, _) => return Err(SessionError::NoEpisode),
                (_, command) => {
                    self.apply(command, &event.time, false)?;
                }
            }
        }
        if let Some(ep) = self.episode.as_mut() {
            self.engine.resumed(ep, events)?;
        }
        Ok(())
    }
}

fn episode_iri(time: &str) -> NamedNode {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let stamp: String = time.chars().filter(char::is_ascii_digit).collect();
    NamedNode::new_unchecked(format!(
        "urn:wasn:episode:{stamp}-{:x}-{}",
        nanos & 0xffff_ffff,
        std::process::id()
    ))
}
