//! Spatial locality and growth (Section IV.B): wASN nodes copied into the
//! BoP with their edges, and rings of neighbours grown around where the
//! robot is until an input is matched or the growth limit is reached.

use super::episode::{DummyInput, DummyStatus, Episode};
use super::{Engine, EngineError};
use crate::bop::{Edge, EdgeKind, Node, NodeId};
use crate::model::NodeClass;
use crate::vocab::omrkf;
use oxigraph::model::NamedNode;
use std::collections::HashSet;

/// A match found in a ring: the node, its SIM and the ring's number.
pub(super) type RingMatch = (NodeId, f64, usize);

impl Engine<'_> {
    /// Adds a wASN node to the BoP with its edges to nodes already there.
    /// Only COS individuals enter; actions and features ride on them.
    pub(super) fn add_node(
        &mut self,
        ep: &mut Episode,
        iri: &NamedNode,
    ) -> Result<Option<NodeId>, EngineError> {
        if let Some(id) = ep.bop.id(iri) {
            if !ep.bop.node(id).removed {
                return Ok(Some(id));
            }
        }
        let info = self.kb.info(iri)?;
        if !info.class.is_cos() {
            return Ok(None);
        }
        let id = ep.bop.insert(Node {
            iri: iri.clone(),
            class: info.class,
            types: info.types,
            dummy: false,
            removed: false,
            actions: info.actions,
            features: info.features,
            expanded: false,
        });
        let neighbours = self.kb.neighbours_of(iri)?.to_vec();
        for n in neighbours {
            if let Some(other) = ep.bop.id(&n.other) {
                let (from, to) = if n.outgoing { (id, other) } else { (other, id) };
                ep.bop.insert_edge(Edge {
                    from,
                    to,
                    predicate: n.predicate.clone(),
                    weight: n.weight,
                    kind: if n.inferred {
                        EdgeKind::Learnt
                    } else {
                        EdgeKind::Stored
                    },
                });
            }
        }
        Ok(Some(id))
    }

    /// Copies the immediate wASN neighbours of `id` into the BoP (growth).
    pub(super) fn expand(
        &mut self,
        ep: &mut Episode,
        id: NodeId,
    ) -> Result<Vec<NodeId>, EngineError> {
        let iri = ep.bop.node(id).iri.clone();
        ep.bop.node_mut(id).expanded = true;
        let neighbours = self.kb.neighbours_of(&iri)?.to_vec();
        let others: Vec<NamedNode> = neighbours.iter().map(|n| n.other.clone()).collect();
        self.kb.prefetch(&others)?;
        let mut added = Vec::new();
        for n in neighbours {
            if let Some(nid) = self.add_node(ep, &n.other)? {
                added.push(nid);
            }
        }
        Ok(added)
    }

    /// Rings of wASN nodes around the anchors (the robot's place when
    /// known, else every COS node of the BoP), each copied into the BoP,
    /// until `found` matches in one or `growth_limit` rings are grown.
    pub(super) fn search_rings(
        &mut self,
        ep: &mut Episode,
        mut found: impl FnMut(&Episode, &[NamedNode]) -> Option<(NodeId, f64)>,
    ) -> Result<Option<RingMatch>, EngineError> {
        let anchors: Vec<NamedNode> = anchors(ep)
            .iter()
            .map(|&id| ep.bop.node(id).iri.clone())
            .collect();
        let mut visited: HashSet<NamedNode> = anchors.iter().cloned().collect();
        let mut frontier = anchors;
        for hop in 1..=self.config.growth_limit {
            frontier = self.grow_ring(ep, &frontier, &mut visited)?;
            if let Some((id, sim)) = found(ep, &frontier) {
                return Ok(Some((id, sim, hop)));
            }
            if frontier.is_empty() {
                break;
            }
        }
        Ok(None)
    }

    /// The next ring of wASN nodes around `frontier`, copied into the BoP,
    /// in IRI order.
    /// Reads `frontier` and what it reaches in two batches (a request
    /// each on a remote store), so that expanding it reads the cache.
    pub(super) fn prefetch_reach(&mut self, frontier: &[NamedNode]) -> Result<(), EngineError> {
        self.kb.prefetch(frontier)?;
        let reached: Vec<NamedNode> = frontier
            .iter()
            .flat_map(|f| self.kb.fetched(f).iter().map(|n| n.other.clone()))
            .collect();
        self.kb.prefetch(&reached)
    }

    pub(super) fn grow_ring(
        &mut self,
        ep: &mut Episode,
        frontier: &[NamedNode],
        visited: &mut HashSet<NamedNode>,
    ) -> Result<Vec<NamedNode>, EngineError> {
        let mut ring = Vec::new();
        self.prefetch_reach(frontier)?;
        for f in frontier {
            let neighbours = self.kb.neighbours_of(f)?.to_vec();
            for n in neighbours {
                if visited.insert(n.other.clone()) && self.add_node(ep, &n.other)?.is_some() {
                    ring.push(n.other.clone());
                }
            }
        }
        ring.sort_by(|a, b| a.as_str().cmp(b.as_str()));
        Ok(ring)
    }
}

/// Nodes [`Engine::read_ahead`] reads at most: bounded idle work.
const READ_AHEAD_LIMIT: usize = 512;

impl Engine<'_> {
    /// Reads ahead, while the robot carries out the last recommendation,
    /// what the next cycle will probably read (IV.B), each batched per ring
    /// as growth reads them, at most 512 nodes in all: bounded idle work
    /// (not the dummy prior's scan, which a request arriving meanwhile
    /// would wait for). In order: the rings of up to `growth_limit` hops
    /// around the node the robot was sent to (the place of a `goto`, the
    /// thing of a look); the individuals pending dummies stand for (a
    /// confirmed dummy's merge adds its individual to the BoP); and the
    /// rings around the BoP's places not expanded yet, which a cycle with
    /// nothing left to try grows outward over (such a cycle read
    /// 75–170 nodes, one batch per place, and made the p99); and, while the
    /// coverage search runs, the place graph around where the robot will
    /// stand, as far as that search's bound reaches. Returns how
    /// many nodes it read. It changes no recommendation: the caches are the
    /// store's contents, read earlier. With `Config::answer_first` it
    /// first makes the next cycle's sharing check, and the re-read of the
    /// BoP's relations when other robots learnt (not counted).
    ///
    /// # Errors
    /// Storage failures.
    pub fn read_ahead(&mut self, ep: &Episode) -> Result<usize, EngineError> {
        if self.config.answer_first {
            self.share_ahead(ep)?;
        }
        let Some((target, _)) = &ep.last else {
            return Ok(0);
        };
        let before = self.kb.reads().neighbour_lists;
        let mut visited: HashSet<NamedNode> = HashSet::new();
        let sent = vec![ep.bop.node(*target).iri.clone()];
        self.read_rings(sent, &mut visited, before)?;
        let stood_for: Vec<NamedNode> = ep
            .dummies
            .iter()
            .filter(|d| d.status == DummyStatus::Pending)
            .filter_map(|d| match &d.input {
                DummyInput::Named(x) => Some(x.clone()),
                DummyInput::Features(_) | DummyInput::Detected { .. } => None,
            })
            .collect();
        // A merge or a second sighting infers `near` with the wASN's mean
        // weight (V.A): read once per engine, here rather than in the cycle.
        if !stood_for.is_empty() || !ep.sightings.is_empty() {
            self.kb.mean_weight(&omrkf::NEAR.into_owned())?;
        }
        self.read_rings(stood_for, &mut visited, before)?;
        let mut places: Vec<NamedNode> = ep
            .bop
            .nodes()
            .filter(|(_, n)| n.class == NodeClass::Space && !n.expanded && !n.removed)
            .map(|(_, n)| n.iri.clone())
            .collect();
        places.sort_by(|a, b| a.as_str().cmp(b.as_str()));
        self.read_rings(places, &mut visited, before)?;
        self.coverage_read_ahead(ep)?;
        Ok(self.kb.reads().neighbour_lists - before)
    }

    /// Reads the neighbours and facts of `frontier` and of the rings around
    /// it, `growth_limit` of them, one batch per ring, while fewer than
    /// [`READ_AHEAD_LIMIT`] lists were read since `before`.
    fn read_rings(
        &mut self,
        mut frontier: Vec<NamedNode>,
        visited: &mut HashSet<NamedNode>,
        before: usize,
    ) -> Result<(), EngineError> {
        for _ in 0..=self.config.growth_limit {
            frontier.retain(|n| visited.insert(n.clone()));
            let room = READ_AHEAD_LIMIT.saturating_sub(self.kb.reads().neighbour_lists - before);
            frontier.truncate(room);
            if frontier.is_empty() {
                break;
            }
            self.kb.prefetch(&frontier)?;
            let mut next: Vec<NamedNode> = frontier
                .iter()
                .flat_map(|f| self.kb.fetched(f).iter().map(|n| n.other.clone()))
                .filter(|o| !visited.contains(o))
                .collect();
            next.sort_by(|a, b| a.as_str().cmp(b.as_str()));
            next.dedup();
            frontier = next;
        }
        Ok(())
    }
}

/// The anchors of perception: the robot's place when known (what it sees
/// is near it), else every COS node of the BoP.
pub(super) fn anchors(ep: &Episode) -> Vec<NodeId> {
    match ep.location {
        Some(l) => vec![l],
        None => ep
            .bop
            .live_by_iri()
            .into_iter()
            .filter(|&id| ep.bop.node(id).class.is_cos() && !ep.bop.node(id).dummy)
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::super::Via;
    use super::super::fixture;

    /// How the engine grounds `object` seen from Spot_1, with `limit`
    /// growth steps, during a search for Mug_2.
    fn grounding(object: &str, limit: usize) -> (Via, usize) {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |c| c.growth_limit = limit);
        let (mut ep, _) = fixture::start(&mut engine, "Mug_2", "Spot_1", &[]);
        let obs = fixture::observation("Spot_1", &[object]);
        let step = engine
            .observe(&mut ep, &obs, "2026-01-01T00:00:01Z", None)
            .expect("a valid observation");
        let g = &step.explanation.grounding[0];
        (g.via, g.growth)
    }

    #[test]
    fn what_the_bop_holds_is_matched_first() {
        // Mug_1 is near the robot's node, which the start expanded.
        assert_eq!(grounding("Mug_1", 3), (Via::Bop, 0));
    }

    #[test]
    fn rings_grow_outward_up_to_the_limit() {
        // Tin_4 is five rings from Spot_1 (Spot_2 … Spot_5, then its shelf's
        // objects): beyond the paper's three growth steps a dummy stands
        // for it; with five it is found in the fifth ring.
        assert_eq!(grounding("Tin_4", 3), (Via::Dummy, 3));
        assert_eq!(grounding("Tin_4", 4), (Via::Dummy, 4));
        assert_eq!(grounding("Tin_4", 5), (Via::Growth, 5));
    }
}
