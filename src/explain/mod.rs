//! `wasn explain`: an episode's steps as pictures of the Board of
//! Processing, as the paper's Fig. 7–9 draw it, and one self-contained page
//! for the episode. A [`Recorder`] drives a [`Session`] and takes the BoP
//! after every response ([`board`]); the episode is laid out once
//! ([`layout`]), each step drawn as SVG ([`svg`]) or DOT ([`dot`]), and the
//! page ([`page`]) puts the steps behind a slider.
//!
//! Architecture invariant: explaining writes nothing to any store: a stored
//! episode is replayed from its request log in a session that does not
//! persist. Behind the `explain` feature (layout-rs, quick-xml).

pub mod board;
pub mod dot;
pub mod layout;
pub mod page;
pub mod svg;

use crate::engine::{Config, Engine, EngineError};
use crate::session::{Request, Response, Session, SessionError, Status};
use crate::store::{EpisodeDetail, Store, StoreError};
use board::Board;
use oxigraph::model::NamedNode;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Errors of `wasn explain`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExplainError {
    /// The store failed, or the episode is unknown.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The engine refused its settings.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The session failed outside a request (a request that fails is a step
    /// with an error response, not an error).
    #[error(transparent)]
    Session(#[from] SessionError),
    /// A recorded request that is not a request.
    #[error("{place}: not a request: {source}")]
    Request {
        /// Where: the episode and the event's number.
        place: String,
        /// Why.
        source: serde_json::Error,
    },
    /// The episode has no request.
    #[error("{0}: no request to explain")]
    Empty(String),
    /// Writing the files failed.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The page's data could not be serialised.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

/// One step: a request, its response, and the BoP after it.
#[derive(Debug, Clone)]
pub struct TraceStep {
    /// The request as sent (a JSON line).
    pub request: String,
    /// Where it came from (`file:line`, or the episode's event number).
    pub place: String,
    /// The `//` narration before it in a script.
    pub narration: Option<String>,
    /// The response.
    pub response: Response,
    /// The BoP after the step (after an outcome: the last BoP, with the
    /// eq. (12) changes on its edges).
    pub board: Board,
}

/// An episode's steps.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// A title for people (the episode IRI, the script).
    pub title: String,
    /// The steps in order.
    pub steps: Vec<TraceStep>,
    /// What people should know about the replay (it diverged from the
    /// recorded recommendations, say).
    pub notes: Vec<String>,
}

impl Trace {
    /// The recommendations of the replay, in order: (action, target).
    #[must_use]
    pub fn recommendations(&self) -> Vec<(String, String)> {
        self.steps
            .iter()
            .filter_map(|s| s.response.step.as_ref()?.recommendation.as_ref())
            .map(|r| (r.action.as_str().to_owned(), r.target.as_str().to_owned()))
            .collect()
    }
}

/// Records every step of a session.
pub struct Recorder<'a, 's> {
    session: &'a mut Session<'s>,
    params: crate::algo::activation::Params,
    trace: Trace,
}

impl<'a, 's> Recorder<'a, 's> {
    /// A recorder over `session`, titled `title`.
    pub fn new(session: &'a mut Session<'s>, title: &str) -> Self {
        let params = session.engine().config().activation;
        Self {
            session,
            params,
            trace: Trace {
                title: title.to_owned(),
                ..Trace::default()
            },
        }
    }

    /// Sends one request line and records the step.
    pub fn line(&mut self, line: &str, place: String, narration: Option<String>) -> &Response {
        let response = self.session.handle_line(line);
        self.record(line.to_owned(), place, narration, response)
    }

    /// Sends one request and records the step.
    ///
    /// # Errors
    /// When the request cannot be serialised (it always can).
    pub fn request(&mut self, request: &Request, place: String) -> Result<&Response, ExplainError> {
        let line = serde_json::to_string(request)?;
        Ok(self.line(&line, place, None))
    }

    fn record(
        &mut self,
        request: String,
        place: String,
        narration: Option<String>,
        response: Response,
    ) -> &Response {
        let last = self.trace.steps.last().map(|s| &s.board);
        let before: BTreeSet<String> = last
            .map(|b| b.nodes.iter().map(|n| n.key.clone()).collect())
            .unwrap_or_default();
        let board = match (self.session.episode(), &response.acquisition) {
            (Some(ep), None) if response.status != Status::Error => {
                board::snapshot(ep, &response, &before, self.params)
            }
            (_, acquisition) => {
                let mut b = last.cloned().unwrap_or_default();
                board::mark_changes(&mut b, acquisition.as_ref().map_or(&[], |a| &a.changes));
                b
            }
        };
        self.trace.steps.push(TraceStep {
            request,
            place,
            narration,
            response,
            board,
        });
        &self.trace.steps.last().expect("just pushed").response
    }

    /// The trace so far.
    #[must_use]
    pub fn finish(self) -> Trace {
        self.trace
    }
}

/// Replays a script of request lines (`//` lines narrate the next
/// request), as `wasn replay` does; `name` says where lines come from.
pub fn replay_script(session: &mut Session<'_>, name: &str, text: &str) -> Trace {
    let mut recorder = Recorder::new(session, name);
    let mut narration: Option<String> = None;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix("//") {
            let text = comment.trim().to_owned();
            narration = Some(match narration.take() {
                Some(old) => format!("{old} {text}"),
                None => text,
            });
            continue;
        }
        recorder.line(line, format!("{name}:{}", n + 1), narration.take());
    }
    recorder.finish()
}

/// A clock that gives `times` in order (then the last one again): a
/// replay answers at the times the requests were recorded.
pub fn recorded_clock(times: Vec<String>) -> impl FnMut() -> String {
    let mut next = 0;
    move || {
        let t = times
            .get(next)
            .or_else(|| times.last())
            .cloned()
            .unwrap_or_default();
        next += 1;
        t
    }
}

/// Replays the stored `episode` (finished or still running) from its
/// request log, in a session that writes nothing. The store's weights are
/// today's: when they moved since (this episode's own outcome learned), the
/// replay may recommend otherwise, and [`Trace::notes`] says where it first
/// did.
///
/// # Errors
/// An unknown episode, an unreadable log, storage failures.
pub fn replay_episode(
    store: &Store,
    config: Config,
    episode: &NamedNode,
) -> Result<Trace, ExplainError> {
    let detail = store.episode_detail(episode)?;
    replay_log(store, config, &detail)
}

/// Replays the request log of `detail` (an episode recorded in any store)
/// on `store`, in a session that writes nothing, at the recorded times;
/// [`Trace::notes`] says where the replay's recommendations first differ
/// from the recorded ones.
///
/// # Errors
/// An empty or unreadable log, storage failures.
pub fn replay_log(
    store: &Store,
    config: Config,
    detail: &EpisodeDetail,
) -> Result<Trace, ExplainError> {
    let episode = &detail.summary.iri;
    if detail.events.is_empty() {
        return Err(ExplainError::Empty(episode.clone()));
    }
    let times = detail.events.iter().map(|(_, t)| t.clone()).collect();
    let engine = Engine::new(store, config)?;
    let mut session = Session::new(engine, false)?.with_clock(recorded_clock(times));
    let mut recorder = Recorder::new(&mut session, episode);
    for (i, (line, _)) in detail.events.iter().enumerate() {
        let place = format!("{episode} event {}", i + 1);
        let request: Request =
            serde_json::from_str(line).map_err(|source| ExplainError::Request {
                place: place.clone(),
                source,
            })?;
        recorder.request(&request, place)?;
    }
    let mut trace = recorder.finish();
    // The replay mints its own episode IRI: its dummies are the recorded
    // episode's under the recorded IRI.
    let minted = trace.steps.iter().find_map(|s| s.response.episode.clone());
    let rebase = |iri: String| match minted.as_deref().and_then(|m| iri.strip_prefix(m)) {
        Some(rest) => format!("{episode}{rest}"),
        None => iri,
    };
    let replayed: Vec<(String, String)> = trace
        .recommendations()
        .into_iter()
        .map(|(a, t)| (a, rebase(t)))
        .collect();
    if let Some(i) = (0..replayed.len().max(detail.recommendations.len()))
        .find(|&i| replayed.get(i) != detail.recommendations.get(i))
    {
        let say = |r: Option<&(String, String)>| {
            r.map_or("nothing".into(), |(a, t)| {
                format!("{}({})", crate::vocab::short(a), crate::vocab::short(t))
            })
        };
        trace.notes.push(format!(
            "the replay differs from the recorded episode at recommendation {}: recorded {}, replayed {} (the weights moved since, by the episode's own outcome or later ones)",
            i + 1,
            say(detail.recommendations.get(i)),
            say(replayed.get(i)),
        ));
    }
    Ok(trace)
}

/// What [`write()`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `step-NNN.svg` and `index.html`.
    Svg,
    /// `step-NNN.dot`.
    Dot,
}

/// The trace's pictures in memory: each step's SVG, in order, and the
/// self-contained page that puts them behind a slider.
///
/// # Errors
/// When the page's data cannot be serialised.
pub fn render(trace: &Trace) -> Result<(Vec<String>, String), ExplainError> {
    let boards: Vec<&Board> = trace.steps.iter().map(|s| &s.board).collect();
    let laid = layout::layout(&boards);
    let svgs: Vec<String> = trace
        .steps
        .iter()
        .enumerate()
        .map(|(i, step)| svg::draw(&step.board, &laid, &svg::caption(i, step)))
        .collect();
    let html = page::page(trace, &svgs)?;
    Ok((svgs, html))
}

/// Writes the trace's pictures into `dir` (created if need be); the files
/// written, in order.
///
/// # Errors
/// When a file cannot be written.
pub fn write(trace: &Trace, dir: &Path, format: Format) -> Result<Vec<PathBuf>, ExplainError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ExplainError::Write { path, source }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let mut written = Vec::new();
    let mut put = |name: String, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(io(&path))?;
        written.push(path);
        Ok::<(), ExplainError>(())
    };
    match format {
        Format::Svg => {
            let (svgs, html) = render(trace)?;
            for (i, svg) in svgs.iter().enumerate() {
                put(format!("step-{:03}.svg", i + 1), svg)?;
            }
            put("index.html".into(), &html)?;
        }
        Format::Dot => {
            for (i, step) in trace.steps.iter().enumerate() {
                put(format!("step-{:03}.dot", i + 1), &dot::draw(&step.board))?;
            }
        }
    }
    Ok(written)
}
