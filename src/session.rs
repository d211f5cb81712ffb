//! A robot session: the JSON-lines protocol over [`crate::improv`], with the
//! episode's working state persisted in its named graph after every request
//! so a session survives a restart of the process.
//!
//! Architecture invariant: a request that fails writes nothing and leaves
//! the episode as it was; the response says why and the session goes on.

use crate::improv::{
    Acquisition, DummyInput, DummyStatus, Engine, EngineError, Episode, FeatureSet, Observation,
    Step, acquisition_quads,
};
use crate::store::StoreError;
use crate::vocab::{omrkf, wasn};
use oxigraph::model::vocab::{rdf, xsd};
use oxigraph::model::{
    GraphName, Literal, NamedNode, NamedNodeRef, NamedOrBlankNode, Quad, Term, Triple,
};
use std::collections::{BTreeMap, HashSet};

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

/// Errors of a request. None of them ends the session.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SessionError {
    /// A line that is not a valid request.
    #[error("malformed request: {0}")]
    Json(#[from] serde_json::Error),
    /// An IRI that does not parse or whose prefix is unknown.
    #[error("invalid IRI {0:?}: {1}")]
    Iri(String, String),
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
pub struct Response {
    /// `searching`, `goal_reached`, `gave_up`, `finished` or `error`.
    pub status: String,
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
            status: "error".into(),
            episode: None,
            step: None,
            acquisition: None,
            error: Some(message),
        }
    }
}

/// A session: an engine, the prefixes requests may use, and the episode.
pub struct Session<'s> {
    engine: Engine<'s>,
    prefixes: BTreeMap<String, String>,
    episode: Option<Episode>,
    events: Vec<(String, String)>,
    /// The quads of the episode graph as stored, to write only changes.
    written: HashSet<Quad>,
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
    /// the episode's named graph and an active episode found in the store is
    /// resumed.
    ///
    /// # Errors
    /// When resuming fails.
    pub fn new(engine: Engine<'s>, persist: bool) -> Result<Self, SessionError> {
        let mut session = Self {
            engine,
            prefixes: BTreeMap::from([
                ("omrkf".to_owned(), omrkf::NAMESPACE.to_owned()),
                ("wasn".to_owned(), wasn::NAMESPACE.to_owned()),
            ]),
            episode: None,
            events: Vec::new(),
            written: HashSet::new(),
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

    /// Handles one request.
    ///
    /// # Errors
    /// Bad IRIs, requests out of order, engine or store failures. The
    /// session and the store are unchanged then.
    pub fn handle(&mut self, request: &Request) -> Result<Response, SessionError> {
        let time = (self.clock)();
        self.apply(request, &time, self.persist)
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
        NamedNode::new(&expanded).map_err(|e| SessionError::Iri(text.to_owned(), e.to_string()))
    }

    fn expanded(&self, request: &Request) -> Result<Request, SessionError> {
        let full = |t: &str| self.iri(t).map(|n| n.into_string());
        let all = |v: &[String]| v.iter().map(|t| full(t)).collect::<Result<Vec<_>, _>>();
        Ok(match request {
            Request::Goal {
                target,
                action,
                at,
                objects,
                features,
            } => Request::Goal {
                target: full(target)?,
                action: action.as_deref().map(full).transpose()?,
                at: at.as_deref().map(full).transpose()?,
                objects: all(objects)?,
                features: features.clone(),
            },
            Request::Observe {
                at,
                objects,
                features,
            } => Request::Observe {
                at: at.as_deref().map(full).transpose()?,
                objects: all(objects)?,
                features: features.clone(),
            },
            Request::Outcome { success } => Request::Outcome { success: *success },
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

    fn apply(
        &mut self,
        request: &Request,
        time: &str,
        persist: bool,
    ) -> Result<Response, SessionError> {
        // The log keeps full IRIs: a resumed session may have other prefixes.
        let json = serde_json::to_string(&self.expanded(request)?)?;
        match request {
            Request::Goal {
                target,
                action,
                at,
                objects,
                features,
            } => {
                if let Some(ep) = &self.episode {
                    return Err(SessionError::EpisodeActive(ep.iri.to_string()));
                }
                let target = self.iri(target)?;
                let action = action.as_deref().map(|a| self.iri(a)).transpose()?;
                let obs = self.observation(at.as_ref(), objects, features)?;
                let iri = episode_iri(time);
                let (ep, step) = self
                    .engine
                    .start(iri, &target, action.as_ref(), &obs, time)?;
                let events = vec![(json, time.to_owned())];
                if persist {
                    let quads: HashSet<Quad> =
                        episode_quads(&ep, &events, time).into_iter().collect();
                    let insert: Vec<Quad> = quads.iter().cloned().collect();
                    self.engine.store().apply(&insert, &[])?;
                    self.written = quads;
                }
                let response = Response {
                    status: step.status.name().into(),
                    episode: Some(ep.iri.as_str().to_owned()),
                    step: Some(step),
                    acquisition: None,
                    error: None,
                };
                self.episode = Some(ep);
                self.events = events;
                Ok(response)
            }
            Request::Observe {
                at,
                objects,
                features,
            } => {
                let obs = self.observation(at.as_ref(), objects, features)?;
                let ep = self.episode.as_mut().ok_or(SessionError::NoEpisode)?;
                let backup = ep.clone();
                let step = self.engine.observe(ep, &obs, time)?;
                let mut events = self.events.clone();
                events.push((json, time.to_owned()));
                if persist {
                    let quads: HashSet<Quad> =
                        episode_quads(ep, &events, time).into_iter().collect();
                    let (insert, remove) = diff(&self.written, &quads);
                    if let Err(e) = self.engine.store().apply(&insert, &remove) {
                        *ep = backup;
                        return Err(e.into());
                    }
                    self.written = quads;
                }
                self.events = events;
                Ok(Response {
                    status: step.status.name().into(),
                    episode: Some(ep.iri.as_str().to_owned()),
                    step: Some(step),
                    acquisition: None,
                    error: None,
                })
            }
            Request::Outcome { success } => {
                let ep = self.episode.as_mut().ok_or(SessionError::NoEpisode)?;
                let backup = ep.clone();
                let (acquisition, updates) = self.engine.outcome(ep, *success)?;
                if persist {
                    let store = self.engine.store();
                    let written = acquisition_quads(store, ep, &updates, time).and_then(
                        |(mut insert, remove)| {
                            let mut events = self.events.clone();
                            events.push((json.clone(), time.to_owned()));
                            // The episode graph and the wASN change together.
                            let quads: HashSet<Quad> =
                                episode_quads(ep, &events, time).into_iter().collect();
                            let (mut graph_insert, mut graph_remove) = diff(&self.written, &quads);
                            let mut remove = remove;
                            remove.append(&mut graph_remove);
                            insert.append(&mut graph_insert);
                            store.apply(&insert, &remove)
                        },
                    );
                    if let Err(e) = written {
                        *ep = backup;
                        return Err(e.into());
                    }
                    let new_edges = !ep.inferred.is_empty();
                    self.engine.learned(&updates, new_edges)?;
                }
                let iri = ep.iri.as_str().to_owned();
                self.episode = None;
                self.events.clear();
                self.written.clear();
                Ok(Response {
                    status: "finished".into(),
                    episode: Some(iri),
                    step: None,
                    acquisition: Some(acquisition),
                    error: None,
                })
            }
        }
    }

    /// Restores the newest active episode by replaying its requests.
    fn resume(&mut self) -> Result<(), SessionError> {
        let store = self.engine.store();
        let Some(iri) = store.active_episodes()?.into_iter().next() else {
            return Ok(());
        };
        let events = store.episode_events(&iri)?;
        for (i, (json, time)) in events.iter().enumerate() {
            let request: Request = serde_json::from_str(json)?;
            if i == 0 {
                // The episode keeps its IRI across the restart.
                self.resume_goal(&request, &iri, time)?;
            } else {
                self.apply(&request, time, false)?;
            }
        }
        self.events = events;
        self.written = store.graph_quads(&iri)?.into_iter().collect();
        Ok(())
    }

    fn resume_goal(
        &mut self,
        request: &Request,
        iri: &NamedNode,
        time: &str,
    ) -> Result<(), SessionError> {
        let Request::Goal {
            target,
            action,
            at,
            objects,
            features,
        } = request
        else {
            return Err(SessionError::NoEpisode);
        };
        let target = self.iri(target)?;
        let action = action.as_deref().map(|a| self.iri(a)).transpose()?;
        let obs = self.observation(at.as_ref(), objects, features)?;
        let (ep, _) = self
            .engine
            .start(iri.clone(), &target, action.as_ref(), &obs, time)?;
        self.episode = Some(ep);
        Ok(())
    }
}

/// What to insert and remove to turn `old` into `new`.
fn diff(old: &HashSet<Quad>, new: &HashSet<Quad>) -> (Vec<Quad>, Vec<Quad>) {
    (
        new.difference(old).cloned().collect(),
        old.difference(new).cloned().collect(),
    )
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

/// The episode's working state as quads of its named graph: header, events,
/// BoP membership, recommendations and dummy nodes, each dummy link and
/// inferred relation a reified statement with weight and provenance.
#[must_use]
pub fn episode_quads(ep: &Episode, events: &[(String, String)], time: &str) -> Vec<Quad> {
    let g = GraphName::NamedNode(ep.iri.clone());
    let e = &ep.iri;
    let dt = |t: &str| Literal::new_typed_literal(t, xsd::DATE_TIME);
    let mut q = Vec::new();
    let mut add = |s: NamedOrBlankNode, p: NamedNodeRef<'_>, o: Term| {
        q.push(Quad::new(s, p, o, g.clone()));
    };
    // Named reifiers: the same state gives the same quads, so only what
    // changed is written.
    let reified = |add: &mut dyn FnMut(NamedOrBlankNode, NamedNodeRef<'_>, Term),
                   r: NamedNode,
                   t: Triple,
                   w: Literal,
                   at: &str| {
        add(t.subject.clone(), t.predicate.as_ref(), t.object.clone());
        add(r.clone().into(), rdf::REIFIES, Term::Triple(Box::new(t)));
        add(r.clone().into(), wasn::WEIGHT, w.into());
        add(r.clone().into(), wasn::OBSERVED_AT, dt(at).into());
        add(r.clone().into(), wasn::INFERRED, Literal::from(true).into());
        add(r.into(), wasn::EPISODE, e.clone().into());
    };
    let me = || NamedOrBlankNode::from(e.clone());
    add(me(), rdf::TYPE, wasn::EPISODE_CLASS.into());
    add(me(), wasn::GOAL, ep.goal.clone().into());
    add(me(), wasn::GOAL_ACTION, ep.goal_action.clone().into());
    add(me(), wasn::OBSERVED_AT, dt(&ep.started).into());
    add(me(), wasn::UPDATED_AT, dt(time).into());
    let status = if ep.outcome.is_some() {
        wasn::FINISHED
    } else {
        wasn::ACTIVE
    };
    add(me(), wasn::STATUS, status.into());
    if let Some(o) = ep.outcome {
        add(me(), wasn::OUTCOME, Literal::from(o).into());
    }
    for (i, (json, t)) in events.iter().enumerate() {
        let ev = NamedNode::new_unchecked(format!("{}/event/{}", e.as_str(), i + 1));
        add(me(), wasn::EVENT, ev.clone().into());
        add(
            ev.clone().into(),
            wasn::SEQUENCE,
            Literal::from(i as i64 + 1).into(),
        );
        add(
            ev.clone().into(),
            wasn::REQUEST,
            Literal::from(json.as_str()).into(),
        );
        add(ev.into(), wasn::OBSERVED_AT, dt(t).into());
    }
    for (_, node) in ep.bop.nodes() {
        if !node.roles.removed && !node.roles.dummy {
            add(me(), wasn::IN_BOP, node.iri.clone().into());
            for a in &node.actions {
                add(me(), wasn::IN_BOP, a.action.clone().into());
            }
        }
    }
    for (i, r) in ep.recommendations.iter().enumerate() {
        let rec = NamedNode::new_unchecked(format!("{}/recommendation/{}", e.as_str(), i + 1));
        add(me(), wasn::RECOMMENDATION, rec.clone().into());
        add(
            rec.clone().into(),
            wasn::SEQUENCE,
            Literal::from(i as i64 + 1).into(),
        );
        add(
            rec.clone().into(),
            wasn::ACTION,
            NamedNode::new_unchecked(&r.action).into(),
        );
        add(
            rec.into(),
            wasn::TARGET,
            NamedNode::new_unchecked(&r.target).into(),
        );
    }
    for d in &ep.dummies {
        let di = ep.bop.node(d.node).iri.clone();
        let input = ep.bop.node(d.input_node).iri.clone();
        add(me(), wasn::DUMMY_NODE, di.clone().into());
        add(di.clone().into(), rdf::TYPE, wasn::DUMMY.into());
        add(
            di.clone().into(),
            omrkf::HAS_ACTION,
            d.action.clone().into(),
        );
        let status = match d.status {
            DummyStatus::Pending => wasn::PENDING,
            DummyStatus::Merged => wasn::MERGED,
            DummyStatus::Retracted => wasn::RETRACTED,
        };
        add(di.clone().into(), wasn::STATUS, status.into());
        if let Some(m) = &d.merged_with {
            add(di.clone().into(), wasn::MERGED_WITH, m.clone().into());
        }
        match &d.input {
            DummyInput::Features(f) => {
                for el in f {
                    add(
                        input.clone().into(),
                        omrkf::ELEMENT,
                        Literal::from(el.as_str()).into(),
                    );
                }
            }
            DummyInput::Named(x) => add(input.clone().into(), omrkf::HAS_FEATURE, x.clone().into()),
        }
        let mut links = vec![(wasn::DUMMY_FOR, input)];
        if let Some(w) = d.winner {
            links.push((wasn::DUMMY_OF, ep.bop.node(w).iri.clone()));
        }
        for (p, o) in links {
            let local = p.as_str().rsplit('#').next().unwrap_or("link");
            let r = NamedNode::new_unchecked(format!("{}/reifier/{local}", di.as_str()));
            let t = Triple::new(di.clone(), p, o);
            reified(&mut add, r, t, Literal::from(1.0), &d.time);
        }
    }
    for (i, inf) in ep.inferred.iter().enumerate() {
        let r = NamedNode::new_unchecked(format!("{}/inferred/{}", e.as_str(), i + 1));
        reified(
            &mut add,
            r,
            inf.triple.clone(),
            inf.weight.to_literal(),
            &inf.time,
        );
    }
    q
}
