//! The server's sessions by id, and the engines finished sessions hand on.
//!
//! A session's engine caches what it read of the store (the snapshot of
//! the whole wASN above all, O(triples) to build); the engine patches them
//! after its own learning only. So an engine goes on to a new session only
//! while the store has had no other write since: a generation counts the
//! writes that can change what an engine cached (outcomes, updates,
//! loads), an engine records the generation it was made at, and a finished
//! session offers its engine when no write but its own outcome came since.
//! The finished session keeps a tombstone: its last status, and its
//! outcome's request and response, so that a retried outcome is still
//! answered as `wasn session` answers one (the first response again).
//!
//! Architecture invariant: an engine handed on is the store's as of the
//! current generation; any doubt (a write between, a session still
//! borrowed) builds a new one.

use super::ApiError;
use crate::engine::Engine;
use crate::session::{Response, Session};
use axum::http::StatusCode;
use serde_json::Value;
use std::collections::{HashMap, VecDeque};
use std::net::IpAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

/// Finished sessions kept for `GET /sessions/{id}`; older ones are dropped.
const FINISHED_KEPT: usize = 256;

pub(crate) type Held = Arc<Mutex<Session<'static>>>;

/// An outcome as it was answered: the request (without its `request_id`),
/// the id, the response.
#[derive(Clone)]
pub(crate) struct Answered {
    pub(crate) request: Value,
    pub(crate) request_id: Option<String>,
    pub(crate) response: Response,
}

/// What a finished session whose engine went on left behind.
#[derive(Clone)]
pub(crate) struct Tomb {
    pub(crate) status: Response,
    pub(crate) outcome: Option<Answered>,
}

/// A session, or what is left of it.
pub(crate) enum Found {
    Live(Held, u64),
    Gone(Box<Tomb>),
}

struct Entry {
    session: Option<Held>,
    /// The client that opened it (none for a session resumed at start).
    client: Option<IpAddr>,
    active: bool,
    /// The generation its engine was the store's at.
    born: u64,
    /// Finished with its engine still the store's at this generation.
    clean_at: Option<u64>,
    outcome: Option<Answered>,
    tomb: Option<Tomb>,
}

/// The sessions by id, and the finished ones' ids, oldest first.
type Table = (HashMap<String, Entry>, VecDeque<String>);

/// The sessions of the server.
#[derive(Default)]
pub(crate) struct Sessions {
    table: Mutex<Table>,
    generation: AtomicU64,
}

pub(crate) fn poisoned<T>(_: T) -> ApiError {
    ApiError::new(
        StatusCode::INTERNAL_SERVER_ERROR,
        "a request failed while holding this lock",
    )
}

impl Sessions {
    fn lock(&self) -> Result<MutexGuard<'_, Table>, ApiError> {
        self.table.lock().map_err(poisoned)
    }

    /// The current generation.
    pub(crate) fn generation(&self) -> u64 {
        self.generation.load(Ordering::SeqCst)
    }

    /// Counts a write that can change what engines cache; called under
    /// the learning lock, after the write committed. The new generation.
    pub(crate) fn wrote(&self) -> u64 {
        self.generation.fetch_add(1, Ordering::SeqCst) + 1
    }

    /// Adds a live session whose engine was the store's at `born`.
    pub(crate) fn insert(
        &self,
        id: String,
        session: Session<'static>,
        client: Option<IpAddr>,
        born: u64,
    ) -> Result<(), ApiError> {
        let entry = Entry {
            session: Some(Arc::new(Mutex::new(session))),
            client,
            active: true,
            born,
            clean_at: None,
            outcome: None,
            tomb: None,
        };
        self.lock()?.0.insert(id, entry);
        Ok(())
    }

    /// The session `id`, or its tombstone.
    ///
    /// # Errors
    /// 404 for an unknown id.
    pub(crate) fn get(&self, id: &str) -> Result<Found, ApiError> {
        let table = self.lock()?;
        let entry = table
            .0
            .get(id)
            .ok_or_else(|| ApiError::new(StatusCode::NOT_FOUND, format!("no session {id:?}")))?;
        match (&entry.session, &entry.tomb) {
            (Some(held), _) => Ok(Found::Live(held.clone(), entry.born)),
            (None, Some(tomb)) => Ok(Found::Gone(Box::new(tomb.clone()))),
            (None, None) => Err(poisoned(())),
        }
    }

    /// Active sessions `client` opened.
    pub(crate) fn active_of(&self, client: IpAddr) -> Result<usize, ApiError> {
        Ok(self
            .lock()?
            .0
            .values()
            .filter(|e| e.active && e.client == Some(client))
            .count())
    }

    /// Marks `id` finished with its outcome (none when abandoned);
    /// `clean_at` when its engine is
    /// still the store's. The oldest finished sessions beyond
    /// [`FINISHED_KEPT`] are forgotten.
    pub(crate) fn finished(
        &self,
        id: &str,
        outcome: Option<Answered>,
        clean_at: Option<u64>,
    ) -> Result<(), ApiError> {
        let mut table = self.lock()?;
        let (entries, done) = &mut *table;
        if let Some(e) = entries.get_mut(id).filter(|e| e.active) {
            e.active = false;
            e.clean_at = clean_at;
            e.outcome = outcome;
            done.push_back(id.to_owned());
        }
        while done.len() > FINISHED_KEPT {
            if let Some(old) = done.pop_front() {
                entries.remove(&old);
            }
        }
        Ok(())
    }

    /// An engine a finished session no longer needs, if one is still the
    /// store's (no write since its own outcome) and no request holds its
    /// session; the session becomes a tombstone.
    pub(crate) fn take_engine(&self) -> Result<Option<Engine<'static>>, ApiError> {
        let generation = self.generation();
        let mut table = self.lock()?;
        let (entries, done) = &mut *table;
        for id in done.iter().rev() {
            let Some(entry) = entries.get_mut(id) else {
                continue;
            };
            if entry.clean_at != Some(generation) {
                continue;
            }
            let Some(held) = entry.session.take() else {
                continue;
            };
            match Arc::try_unwrap(held) {
                Ok(mutex) => {
                    let mut session = mutex.into_inner().map_err(poisoned)?;
                    entry.tomb = Some(Tomb {
                        status: session.handle_line(r#"{"op":"status"}"#),
                        outcome: entry.outcome.take(),
                    });
                    entry.clean_at = None;
                    return Ok(Some(session.into_engine()));
                }
                Err(held) => entry.session = Some(held),
            }
        }
        Ok(None)
    }

    /// Sessions for the active episodes found at start, all made at
    /// generation 0.
    pub(crate) fn resumed(sessions: Vec<(String, Session<'static>)>) -> Self {
        let entries = sessions
            .into_iter()
            .map(|(id, session)| {
                let entry = Entry {
                    session: Some(Arc::new(Mutex::new(session))),
                    client: None,
                    active: true,
                    born: 0,
                    clean_at: None,
                    outcome: None,
                    tomb: None,
                };
                (id, entry)
            })
            .collect();
        Self {
            table: Mutex::new((entries, VecDeque::new())),
            generation: AtomicU64::new(0),
        }
    }
}
