//! Grounding (Section IV.B, eq. 7–8): each perceived input is matched to a
//! COS node of the BoP first (temporal locality), then of the growth rings
//! around the robot (spatial locality); an input that matches nothing gets
//! a dummy node (see `dummy.rs`).

use super::episode::{DummyInput, Episode};
use super::explanation::{Grounding, Via};
use super::{Engine, EngineError};
use crate::algo::matching;
use crate::bop::{Edge, EdgeKind, Node, NodeId};
use crate::model::{NodeClass, Weight};
use crate::vocab::omrkf;
use oxigraph::model::NamedNode;
use std::sync::Arc;

impl Grounding {
    fn matched(input: String, node: NamedNode, sim: f64, via: Via, growth: usize) -> Self {
        Self {
            input,
            matched: Some(node),
            sim,
            via,
            growth,
        }
    }

    pub(super) fn unmatched(input: String, via: Via, growth: usize) -> Self {
        Self {
            input,
            matched: None,
            sim: 0.0,
            via,
            growth,
        }
    }
}

/// The ring a match was found in, as the explanation names it.
fn ring_via(hop: usize) -> Via {
    if hop == 1 {
        Via::Neighbours
    } else {
        Via::Growth
    }
}

/// Adds the sensory input node of a grounded input (IV.B): an input node
/// linked to the matched node by `hasFeature` with weight SIM.
pub(super) fn mark_input(ep: &mut Episode, label: &str, matched: NodeId, sim: f64) {
    let iri = ep.mint("input");
    let input = ep.bop.insert(Node {
        iri,
        class: NodeClass::Perception,
        types: Arc::default(),
        dummy: false,
        removed: false,
        actions: Arc::default(),
        features: vec![vec![label.to_owned()]].into(),
        expanded: true,
    });
    ep.bop.insert_edge(Edge {
        from: input,
        to: matched,
        predicate: omrkf::HAS_FEATURE.into_owned(),
        weight: Weight::saturating(sim),
        kind: EdgeKind::Grounding,
    });
    ep.current_inputs.push(input);
    let best = ep.inputs_seen.entry(matched).or_insert(0.0);
    *best = best.max(sim);
    // A recognition that named the node (SIM = 1) has just done what
    // recognizeObject would do.
    if sim >= 1.0 {
        ep.done
            .insert((matched, omrkf::RECOGNIZE_OBJECT.into_owned()));
    }
    if matched != ep.goal_id {
        ep.drop_subgoal(matched);
    }
}

impl Engine<'_> {
    /// Grounds a recognised individual: SIM = 1 wherever it is found, or
    /// a detection's `evidence` for it (`detection.rs`), named `label`.
    pub(super) fn ground_named(
        &mut self,
        ep: &mut Episode,
        x: &NamedNode,
        evidence: f64,
        label: String,
        time: &str,
        new_dummies: &mut Vec<NodeId>,
    ) -> Result<Grounding, EngineError> {
        // Temporal locality: the BoP first.
        if let Some(id) = ep.bop.id(x).filter(|&id| !ep.bop.node(id).removed) {
            mark_input(ep, &label, id, evidence);
            return Ok(Grounding::matched(label, x.clone(), evidence, Via::Bop, 0));
        }
        // Spatial locality, then growth: rings around the anchors.
        let found = self.search_rings(ep, |ep, ring| {
            ring.contains(x)
                .then(|| (ep.bop.id(x).expect("grown"), evidence))
        })?;
        if let Some((id, sim, hop)) = found {
            mark_input(ep, &label, id, sim);
            return Ok(Grounding::matched(
                label,
                x.clone(),
                sim,
                ring_via(hop),
                hop,
            ));
        }
        let limit = self.config.growth_limit;
        if !self.config.dummies {
            let Some(id) = self.add_node(ep, x)? else {
                // Unknown to the KB: nothing to take at face value.
                return Ok(Grounding::unmatched(label, Via::Unmatched, limit));
            };
            self.expand(ep, id)?;
            mark_input(ep, &label, id, evidence);
            return Ok(Grounding::matched(
                label,
                x.clone(),
                evidence,
                Via::Accepted,
                limit,
            ));
        }
        let class = match self.kb.info(x)?.class {
            c if c.is_cos() => c,
            _ => NodeClass::Object, // unknown to the KB: a new object, or none
        };
        self.make_dummy(ep, DummyInput::Named(x.clone()), class, time, new_dummies)?;
        if let Some(d) = ep.dummies.last_mut() {
            d.evidence = evidence;
        }
        Ok(Grounding::unmatched(label, Via::Dummy, limit))
    }

    /// Grounds an anonymous feature set: eq. (8), the models `F_m` are the
    /// features of the BoP's COS nodes, then of each growth ring's; the
    /// best by SIM (eq. 7) above the match threshold wins.
    pub(super) fn ground_features(
        &mut self,
        ep: &mut Episode,
        elements: &[String],
        time: &str,
        new_dummies: &mut Vec<NodeId>,
    ) -> Result<Grounding, EngineError> {
        let label = elements.join(" ");
        let threshold = self.config.match_threshold;
        let try_match = |ep: &Episode, ids: &[NodeId]| {
            let models: Vec<Vec<Vec<String>>> = ids
                .iter()
                .map(|&id| ep.bop.node(id).features.to_vec())
                .collect();
            matching::best_match(elements, &models, threshold).map(|(i, s)| (ids[i], s))
        };
        let bop_cos: Vec<NodeId> = ep
            .bop
            .live_by_iri()
            .into_iter()
            .filter(|&id| ep.bop.node(id).class.is_cos())
            .collect();
        if let Some((id, s)) = try_match(ep, &bop_cos) {
            mark_input(ep, &label, id, s);
            let node = ep.bop.node(id).iri.clone();
            return Ok(Grounding::matched(label, node, s, Via::Bop, 0));
        }
        let found = self.search_rings(ep, |ep, ring| {
            let ids: Vec<NodeId> = ring.iter().filter_map(|f| ep.bop.id(f)).collect();
            try_match(ep, &ids)
        })?;
        if let Some((id, s, hop)) = found {
            mark_input(ep, &label, id, s);
            let node = ep.bop.node(id).iri.clone();
            return Ok(Grounding::matched(label, node, s, ring_via(hop), hop));
        }
        let limit = self.config.growth_limit;
        if !self.config.dummies {
            return Ok(Grounding::unmatched(label, Via::Unmatched, limit));
        }
        let input = DummyInput::Features(elements.to_vec());
        self.make_dummy(ep, input, NodeClass::Object, time, new_dummies)?;
        Ok(Grounding::unmatched(label, Via::Dummy, limit))
    }
}
