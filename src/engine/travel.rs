//! Travel cost (robot policy): path length in hops over the wASN's place
//! graph (`omrkf:connectedTo`), for ordering the places the wASN records
//! the goal at by belief per travel (docs/algorithm.md, "Travel").

use super::episode::Episode;
use super::feasibility;
use super::{Engine, EngineError};
use crate::bop::NodeId;
use crate::vocab::omrkf;
use oxigraph::model::NamedNode;
use std::collections::{HashMap, VecDeque};

/// Places the breadth-first search visits at most.
const HORIZON: usize = 4096;

impl Engine<'_> {
    /// Hops over `connectedTo` from `source` to each of `targets` (those
    /// not reached within the horizon are left out).
    fn hops(
        &mut self,
        source: &NamedNode,
        targets: &[NamedNode],
    ) -> Result<HashMap<NamedNode, usize>, EngineError> {
        let mut dist: HashMap<NamedNode, usize> = HashMap::from([(source.clone(), 0)]);
        let mut queue = VecDeque::from([source.clone()]);
        let mut found = HashMap::new();
        while let Some(p) = queue.pop_front() {
            let d = dist[&p];
            if targets.contains(&p) {
                found.insert(p.clone(), d);
                if found.len() == targets.len() {
                    break;
                }
            }
            if dist.len() >= HORIZON {
                continue;
            }
            let next: Vec<NamedNode> = self
                .kb
                .neighbours_of(&p)?
                .iter()
                .filter(|n| n.predicate == omrkf::CONNECTED_TO)
                .map(|n| n.other.clone())
                .collect();
            for q in next {
                if !dist.contains_key(&q) {
                    dist.insert(q.clone(), d + 1);
                    queue.push_back(q);
                }
            }
        }
        Ok(found)
    }

    /// The place to go to see the goal: among the places the wASN records
    /// it at (directly or through what it rests on), not searched yet, the
    /// best weight over 1 + hops from the robot; ties to the stronger.
    pub(super) fn goal_place(&mut self, ep: &Episode) -> Result<Option<NodeId>, EngineError> {
        let places: Vec<(NodeId, f64)> = feasibility::recorded_places(ep, ep.goal_id)
            .into_iter()
            .filter(|(p, _)| Some(*p) != ep.location && !ep.exhausted.contains(p))
            .collect();
        let Some(at) = ep.location.filter(|_| places.len() > 1) else {
            return Ok(feasibility::view_place(ep, ep.goal_id));
        };
        let here = ep.bop.node(at).iri.clone();
        let iris: Vec<NamedNode> = places
            .iter()
            .map(|(p, _)| ep.bop.node(*p).iri.clone())
            .collect();
        let hops = self.hops(&here, &iris)?;
        let score = |(p, w): &(NodeId, f64)| {
            let h = hops
                .get(&ep.bop.node(*p).iri)
                .copied()
                .unwrap_or(usize::MAX / 2);
            w / (1.0 + h as f64)
        };
        Ok(places
            .iter()
            .max_by(|a, b| {
                score(a)
                    .total_cmp(&score(b))
                    .then(a.1.total_cmp(&b.1))
                    .then_with(|| {
                        ep.bop
                            .node(b.0)
                            .iri
                            .as_str()
                            .cmp(ep.bop.node(a.0).iri.as_str())
                    })
            })
            .map(|(p, _)| *p))
    }
}
