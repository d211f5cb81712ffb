//! Knowledge acquisition (Section IV.C): eq. (12) on the episode's edges and
//! the merged relations, as the quads of one transaction.

use super::Policy;
use super::episode::Episode;
use super::explanation::{Acquisition, WeightChange};
use crate::algo::learning;
use crate::bop::{EdgeKind, NodeId};
use crate::model::NodeClass;
use crate::model::Weight;
use crate::model::WeightUpdate;
use crate::store::{Store, StoreError};
use crate::vocab::{omrkf, wasn};
use oxigraph::model::vocab::{rdf, xsd};
use oxigraph::model::{BlankNode, GraphName, Literal, NamedOrBlankNode, Quad, Term, Triple};
use std::collections::HashSet;

/// The A_j of eq. (12) for the edge `from — to`, or none when the edge is
/// not updated. On success (t = 1) the edges linked to a perceived node
/// learn, with A_j the best SIM it was perceived with; on failure (t = 0)
/// every stored BoP edge does, with A_j the larger output of its two ends.
fn activation_of(ep: &Episode, success: bool, from: NodeId, to: NodeId) -> Option<f64> {
    if success {
        let a = ep.inputs_seen.get(&from).copied();
        let b = ep.inputs_seen.get(&to).copied();
        match (a, b) {
            (None, None) => None,
            (a, b) => Some(a.unwrap_or(0.0).max(b.unwrap_or(0.0))),
        }
    } else {
        let o = |id: NodeId| f64::from(ep.last_output.get(id as usize).copied().unwrap_or(0.0));
        Some(o(from).max(o(to)).clamp(0.0, 1.0))
    }
}

/// The places `x` stands for: itself for a place, else the places it is
/// recorded near (furniture and objects are seen from places).
fn places_of(ep: &Episode, x: NodeId) -> Vec<NodeId> {
    if ep.bop.node(x).class == NodeClass::Space {
        return vec![x];
    }
    ep.bop
        .edges_of(x)
        .filter(|(e, _)| e.from == x && e.predicate == omrkf::NEAR && e.kind != EdgeKind::Grounding)
        .map(|(_, p)| p)
        .collect()
}

/// The robot policy's target and A_j of eq. (12) for the edge `from — to`:
/// only the goal's own links learn. A link to where the goal was found
/// pointed right (t = 1); a link to a place searched without it pointed
/// wrong (t = 0); A_j = 1, the link having been tried in full.
fn goal_link(ep: &Episode, from: NodeId, to: NodeId) -> Option<(f64, f64)> {
    let other = if from == ep.goal_id {
        to
    } else if to == ep.goal_id {
        from
    } else {
        return None;
    };
    let places = places_of(ep, other);
    if ep.found_at.is_some_and(|f| places.contains(&f)) {
        Some((1.0, 1.0))
    } else if places.iter().any(|p| ep.exhausted.contains(p)) {
        Some((0.0, 1.0))
    } else {
        None
    }
}

/// The robot policy's target and A_j for an edge of an individual seen in
/// the episode (other than the goal): its `near`/`on`/`in` link to where it
/// was seen pointed right (t = 1), one to a place elsewhere pointed wrong
/// (t = 0), A_j = 1. An object is in one place at a time, so a sighting is
/// evidence about all of its recorded places.
fn sighting_link(
    ep: &Episode,
    from: NodeId,
    predicate: &oxigraph::model::NamedNode,
    to: NodeId,
) -> Option<(f64, f64)> {
    let at = *ep.seen_at.get(&from)?;
    if from == ep.goal_id || ![omrkf::NEAR, omrkf::ON, omrkf::IN].contains(&predicate.as_ref()) {
        return None;
    }
    let places = places_of(ep, to);
    if places.is_empty() {
        None
    } else if places.contains(&at) {
        Some((1.0, 1.0))
    } else {
        Some((0.0, 1.0))
    }
}

/// The updates of Section IV.C, each through [`learning::update`], with
/// the report the session shows: under the paper's policy on every stored
/// edge of the BoP, under the robot's on the goal's links that pointed
/// right or wrong ([`goal_link`]); each triple once.
pub(super) fn weight_updates(
    ep: &Episode,
    success: bool,
    eta: f64,
    policy: Policy,
) -> (Acquisition, Vec<WeightUpdate>) {
    let mut updates = Vec::new();
    let mut changes = Vec::new();
    let mut seen = HashSet::new();
    for e in ep.bop.live_edges() {
        if !e.kind.in_store() {
            continue;
        }
        let learnt = match policy {
            Policy::Paper => activation_of(ep, success, e.from, e.to)
                .map(|a| (if success { 1.0 } else { 0.0 }, a)),
            Policy::Robot => goal_link(ep, e.from, e.to)
                .or_else(|| sighting_link(ep, e.from, &e.predicate, e.to)),
        };
        let Some((target, a_j)) = learnt else {
            continue;
        };
        let triple = Triple::new(
            ep.bop.node(e.from).iri.clone(),
            e.predicate.clone(),
            ep.bop.node(e.to).iri.clone(),
        );
        if !seen.insert(triple.clone()) {
            continue;
        }
        let after = learning::update(e.weight, target, a_j, eta);
        changes.push(WeightChange {
            edge: triple.to_string(),
            before: e.weight.get(),
            after: after.get(),
        });
        updates.push(WeightUpdate {
            triple,
            weight: after,
        });
    }
    let inferred = ep.inferred.iter().map(|i| i.triple.to_string()).collect();
    let acquisition = Acquisition {
        success,
        changes,
        inferred,
    };
    (acquisition, updates)
}

fn date_time(t: &str) -> Literal {
    Literal::new_typed_literal(t, xsd::DATE_TIME)
}

/// The quads of an outcome, to insert and to remove: each weight update on
/// the triple's reifiers (a new one when it has none), each inferred
/// statement with a reifier carrying its weight and provenance, and under
/// the robot policy the episode's sightings and habits
/// ([`super::sightings::quads`]).
///
/// # Errors
/// On storage failures while looking up reifiers.
pub(super) fn quads(
    store: &Store,
    ep: &Episode,
    updates: &[WeightUpdate],
    time: &str,
    policy: Policy,
) -> Result<(Vec<Quad>, Vec<Quad>), StoreError> {
    let g = GraphName::DefaultGraph;
    let mut insert = Vec::new();
    let mut remove = Vec::new();
    if policy == Policy::Robot {
        super::sightings::quads(store, ep, time, &mut insert, &mut remove)?;
    }
    let annotate = |r: &NamedOrBlankNode, w: Weight, insert: &mut Vec<Quad>| {
        insert.push(Quad::new(
            r.clone(),
            wasn::WEIGHT,
            w.to_literal(),
            g.clone(),
        ));
        insert.push(Quad::new(
            r.clone(),
            wasn::UPDATED_AT,
            date_time(time),
            g.clone(),
        ));
        insert.push(Quad::new(
            r.clone(),
            wasn::EPISODE,
            ep.iri.clone(),
            g.clone(),
        ));
    };
    for u in updates {
        let reifiers = store.reifiers(&u.triple)?;
        if reifiers.is_empty() {
            let r: NamedOrBlankNode = BlankNode::default().into();
            let reified = Term::Triple(Box::new(u.triple.clone()));
            insert.push(Quad::new(r.clone(), rdf::REIFIES, reified, g.clone()));
            annotate(&r, u.weight, &mut insert);
        }
        for (r, _) in &reifiers {
            for p in [wasn::WEIGHT, wasn::UPDATED_AT, wasn::EPISODE] {
                remove.extend(store.default_graph_quads(Some(r), Some(&p.into_owned()), None)?);
            }
            annotate(r, u.weight, &mut insert);
        }
    }
    for inf in &ep.inferred {
        let t = &inf.triple;
        let statement = Quad::new(
            t.subject.clone(),
            t.predicate.clone(),
            t.object.clone(),
            g.clone(),
        );
        insert.push(statement);
        let r: NamedOrBlankNode = BlankNode::default().into();
        let reified = Term::Triple(Box::new(t.clone()));
        insert.push(Quad::new(r.clone(), rdf::REIFIES, reified, g.clone()));
        insert.push(Quad::new(
            r.clone(),
            wasn::WEIGHT,
            inf.weight.to_literal(),
            g.clone(),
        ));
        insert.push(Quad::new(
            r.clone(),
            wasn::INFERRED,
            Literal::from(true),
            g.clone(),
        ));
        insert.push(Quad::new(
            r.clone(),
            wasn::OBSERVED_AT,
            date_time(&inf.time),
            g.clone(),
        ));
        insert.push(Quad::new(r, wasn::EPISODE, ep.iri.clone(), g.clone()));
    }
    super::detection::created_quads(ep, &mut insert);
    Ok((insert, remove))
}
