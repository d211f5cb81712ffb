//! Resuming a session: the newest active episode is restored by replaying
//! its request log. An episode that can no longer be replayed (the KB
//! changed under it, the log is damaged) is marked abandoned with the reason,
//! in one transaction, and the session starts idle: a robot is never locked
//! out by an old episode.
//!
//! Architecture invariant: replay writes nothing (the engine is called with
//! no log); the only write here is the abandonment.

use super::{Command, Request, Session, SessionError, chain};
use crate::engine::{EngineError, Event};
use crate::store::StoreError;
use oxigraph::model::NamedNode;

/// Whether `e` is the store failing (which abandoning would not cure),
/// rather than the episode being unreplayable.
fn is_storage_failure(e: &SessionError) -> bool {
    let store = match e {
        SessionError::Store(s) | SessionError::Engine(EngineError::Store(s)) => s,
        _ => return false,
    };
    matches!(
        store,
        StoreError::Storage(_) | StoreError::Open { .. } | StoreError::Locked { .. }
    )
}

impl Session<'_> {
    /// Restores the newest active episode, or abandons it when it cannot be
    /// replayed; either way [`Session::notice`] says what happened.
    ///
    /// # Errors
    /// Storage failures only.
    pub(super) fn resume(&mut self) -> Result<(), SessionError> {
        let store = self.engine.store();
        let Some(iri) = store.active_episodes()?.into_iter().next() else {
            return Ok(());
        };
        self.resume_episode(&iri)
    }

    /// Restores the active episode `iri`, or abandons it when it cannot be
    /// replayed; [`Session::notice`] says which.
    ///
    /// # Errors
    /// Storage failures only.
    pub(super) fn resume_episode(&mut self, iri: &NamedNode) -> Result<(), SessionError> {
        let store = self.engine.store();
        let iri = iri.clone();
        match self.replay(&iri) {
            Ok(replayed) => {
                self.notice = Some(format!(
                    "resumed episode {iri} ({replayed} requests replayed)"
                ));
                Ok(())
            }
            Err(e) if is_storage_failure(&e) => Err(e),
            Err(e) => {
                self.episode = None;
                let reason = format!("cannot be resumed: {}", chain(&e));
                let time = (self.clock)();
                store.abandon_episode(&iri, &reason, &time)?;
                self.notice = Some(format!("episode {iri} was abandoned: it {reason}"));
                Ok(())
            }
        }
    }

    /// Replays the log of `iri`; the number of requests replayed.
    fn replay(&mut self, iri: &NamedNode) -> Result<usize, SessionError> {
        let events: Vec<Event> = self
            .engine
            .store()
            .episode_events(iri)?
            .into_iter()
            .map(|(request, time)| Event { request, time })
            .collect();
        if events.is_empty() {
            return Err(SessionError::DamagedLog("it holds no request"));
        }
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
                (0, _) => return Err(SessionError::DamagedLog("it does not start with a goal")),
                (_, command) => {
                    self.apply(command, &event.time, false)?;
                }
            }
            self.memory.replayed(&request, &event.time);
        }
        let replayed = events.len();
        let Some(ep) = self.episode.as_mut() else {
            return Err(SessionError::DamagedLog("it ends with an outcome"));
        };
        self.engine.resumed(ep, events)?;
        Ok(replayed)
    }
}
