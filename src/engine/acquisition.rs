//! Knowledge acquisition (Section IV.C): eq. (12) on the episode's edges and
//! the merged relations, as the quads of one transaction.

use super::episode::Episode;
use super::explanation::{Acquisition, WeightChange};
use crate::algo::learning;
use crate::bop::{EdgeKind, NodeId};
use crate::model::Weight;
use crate::model::WeightUpdate;
use crate::store::{Store, StoreError};
use crate::vocab::wasn;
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

/// The updates of Section IV.C, each through [`learning::update`], on
/// every stored edge of the BoP (each triple once), with the report the
/// session shows.
pub(super) fn weight_updates(
    ep: &Episode,
    success: bool,
    eta: f64,
) -> (Acquisition, Vec<WeightUpdate>) {
    let target = if success { 1.0 } else { 0.0 };
    let mut updates = Vec::new();
    let mut changes = Vec::new();
    let mut seen = HashSet::new();
    for e in ep.bop.live_edges() {
        if e.kind != EdgeKind::Stored {
            continue;
        }
        let Some(a_j) = activation_of(ep, success, e.from, e.to) else {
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
/// the triple's reifiers (a new one when it has none), and each inferred
/// statement with a reifier carrying its weight and provenance.
///
/// # Errors
/// On storage failures while looking up reifiers.
pub(super) fn quads(
    store: &Store,
    ep: &Episode,
    updates: &[WeightUpdate],
    time: &str,
) -> Result<(Vec<Quad>, Vec<Quad>), StoreError> {
    let g = GraphName::DefaultGraph;
    let mut insert = Vec::new();
    let mut remove = Vec::new();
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
    Ok((insert, remove))
}
