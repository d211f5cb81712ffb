//! A fleet on one server: what another robot learnt reaches a running
//! episode within one cycle (`Config::share_every_cycle`).
//!
//! Architecture invariant: one request a cycle to ask (the learning
//! lock's count and the change log since the last check, through
//! `KbView::refresh`), one batched read of the neighbours of the BoP's
//! nodes the change log names (all of them when it misses a write) when
//! the count moved, none on an embedded store; only stored edges are
//! reweighed, never an inferred or a dummy one.

use super::episode::Episode;
use super::{Engine, EngineError};
use crate::bop::NodeId;
use crate::model::Weight;
use oxigraph::model::NamedNode;
use std::collections::HashMap;

impl Engine<'_> {
    /// What another robot learnt since the last cycle (a fleet on one
    /// server) reaches this one: the BoP's stored edges take the weights
    /// the store holds now, read in one batch, and the goal's sightings
    /// are taken again (read again when the learning touched the goal or
    /// its classes). One request a cycle on a server to ask, one more when
    /// something changed; none on an embedded store.
    pub(super) fn share_in_cycle(&mut self, ep: &mut Episode) -> Result<(), EngineError> {
        if !self.config.share_every_cycle || !self.kb.refresh_in_cycle()? {
            return Ok(());
        }
        let live = live_nodes(ep);
        let iris: Vec<NamedNode> = live.iter().map(|(_, i)| i.clone()).collect();
        self.kb.prefetch_neighbours(&iris)?;
        let mut stored: HashMap<(NodeId, NodeId, NamedNode), Weight> = HashMap::new();
        for (id, iri) in &live {
            for n in self.kb.neighbours_of(iri)? {
                if let Some(other) = ep.bop.id(&n.other) {
                    let (from, to) = if n.outgoing {
                        (*id, other)
                    } else {
                        (other, *id)
                    };
                    stored.insert((from, to, n.predicate.clone()), n.weight);
                }
            }
        }
        ep.bop.reweigh(|e| {
            if e.kind.in_store() {
                stored.get(&(e.from, e.to, e.predicate.clone())).copied()
            } else {
                None
            }
        });
        ep.goal_seen_at = None;
        Ok(())
    }

    /// The cycle's sharing check made while the robot acts
    /// (`Config::answer_first`), with the re-read of the BoP's relations
    /// when others learnt, so that the next cycle asks nothing.
    pub(super) fn share_ahead(&mut self, ep: &Episode) -> Result<(), EngineError> {
        if !self.config.share_every_cycle || !self.kb.refresh_ahead()? {
            return Ok(());
        }
        let iris: Vec<NamedNode> = live_nodes(ep).into_iter().map(|(_, i)| i).collect();
        self.kb.prefetch_neighbours(&iris)?;
        // The goal's sightings and habits, when the episode reads them
        // (the next cycle takes them again).
        if ep.goal_seen_at.is_some() {
            self.kb.beliefs(&super::sightings::SIGHTING, &ep.goal)?;
            for class in &ep.goal_classes {
                self.kb.beliefs(&super::sightings::HABIT, class)?;
            }
        }
        Ok(())
    }
}

/// The BoP's nodes that stand for stored ones.
fn live_nodes(ep: &Episode) -> Vec<(NodeId, NamedNode)> {
    ep.bop
        .nodes()
        .filter(|(_, n)| !n.removed && !n.dummy)
        .map(|(id, n)| (id, n.iri.clone()))
        .collect()
}
