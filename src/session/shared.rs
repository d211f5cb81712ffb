//! Sessions of a front end that serves many robots on one store (`wasn
//! serve`): a session that resumes nothing when it is made (each robot has
//! its own episode), one that resumes a named episode (a restarted server),
//! and the re-read of stored weights that lets eq. (12) start from the
//! store rather than from what the episode read when it grew.
//!
//! Architecture invariant: nothing here writes but the abandonment of an
//! episode (which touches no weight and no engine cache); the outcome
//! still goes through [`Session::handle_with_id`] and the engine.

use super::{Session, SessionError};
use crate::engine::Engine;
use crate::model::{Weight, strongest};
use oxigraph::model::{NamedNode, Triple};
use std::collections::HashMap;

impl<'s> Session<'s> {
    /// A persisting session with no episode that resumes none: one of many
    /// sessions on a store, each pursuing its own episode.
    #[must_use]
    pub fn detached(engine: Engine<'s>) -> Self {
        Self::idle(engine, true)
    }

    /// A persisting session resuming the active episode `iri` by replaying
    /// its log, or abandoning it when it cannot be replayed
    /// ([`Session::notice`] says which).
    ///
    /// # Errors
    /// Storage failures only.
    pub fn resuming(engine: Engine<'s>, iri: &NamedNode) -> Result<Self, SessionError> {
        let mut session = Self::idle(engine, true);
        session.resume_episode(iri)?;
        Ok(session)
    }

    /// Abandons the episode without an outcome (marked `wasn:Abandoned`
    /// with `reason` in its graph, as `wasn episodes abandon` does): the
    /// session is idle again and writes nothing more for it. The episode's
    /// IRI, or none when no episode was active.
    ///
    /// # Errors
    /// Storage failures; the episode goes on then.
    pub fn abandon(&mut self, reason: &str) -> Result<Option<NamedNode>, SessionError> {
        let Some(iri) = self.episode.as_ref().map(|ep| ep.iri.clone()) else {
            return Ok(None);
        };
        let time = (self.clock)();
        self.engine.store().abandon_episode(&iri, reason, &time)?;
        self.episode = None;
        Ok(Some(iri))
    }

    /// The engine back, for another session: a server hands on an engine
    /// whose caches are still the store's rather than building one.
    #[must_use]
    pub fn into_engine(self) -> Engine<'s> {
        self.engine
    }

    /// Sets every stored edge of the episode's BoP to the weight the store
    /// holds now (the strongest of its reifiers'; an edge without a stored
    /// weight keeps its own). The BoP copied each weight when the edge grew
    /// in; another robot's outcome may have changed it since, and eq. (12)
    /// computes the new weight from the old one, so a server calls this
    /// right before an outcome, under the lock that orders outcomes: the
    /// update then starts from the weight the previous outcome left.
    /// Returns how many edges changed.
    ///
    /// # Errors
    /// Storage failures; the episode is unchanged then.
    pub fn reread_weights(&mut self) -> Result<usize, SessionError> {
        let store = self.engine.store();
        let Some(ep) = self.episode.as_mut() else {
            return Ok(0);
        };
        let mut fresh = HashMap::new();
        for e in ep.bop.live_edges().filter(|e| e.kind.in_store()) {
            let triple = Triple::new(
                ep.bop.node(e.from).iri.clone(),
                e.predicate.clone(),
                ep.bop.node(e.to).iri.clone(),
            );
            let stored = store
                .reifiers(&triple)?
                .iter()
                .filter_map(|(_, w)| w.as_ref().and_then(|t| Weight::from_term(t).ok()))
                .fold(None, |best, w| strongest(best, Some(w)));
            if let Some(w) = stored.filter(|w| *w != e.weight) {
                fresh.insert((e.from, e.predicate.clone(), e.to), w);
            }
        }
        let changed = fresh.len();
        ep.bop
            .reweigh(|e| fresh.get(&(e.from, e.predicate.clone(), e.to)).copied());
        Ok(changed)
    }
}
