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
use oxigraph::model::{
    BlankNode, GraphName, Literal, NamedNode, NamedNodeRef, NamedOrBlankNode, Quad, Term, Triple,
};
use std::collections::{BTreeMap, HashSet};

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

/// η of the sightings' eq. (12): seen at a place, t = 1 there and t = 0 at
/// the individual's other sighted places (a thing is in one place at a
/// time), A = 1. Above ½, so the last sighting outweighs every older one.
const SIGHTING_RATE: f64 = 0.6;

/// The A of eq. (12) for a place searched without showing a thing sighted
/// there (t = 0): weaker evidence than a sighting elsewhere, since the
/// recogniser misses things and the thing may be hidden.
const MISS_EVIDENCE: f64 = 0.5;

/// A sighting whose weight falls below this is forgotten: with
/// [`SIGHTING_RATE`] an individual keeps at most four.
const FORGET_BELOW: f64 = 0.05;

/// A stored sighting: the reifier of `x wasn:seenAt p`, with its quads.
struct Sighting {
    of: NamedNode,
    at: NamedNode,
    weight: Weight,
    seen: Option<Term>,
    quads: Vec<Quad>,
}

/// The sighting `node` as stored (a sighting written before sightings had
/// weights counts as fresh: weight 1).
fn read_sighting(store: &Store, node: &NamedOrBlankNode) -> Result<Option<Sighting>, StoreError> {
    let quads = store.default_graph_quads(Some(node), None, None)?;
    let object = |p: NamedNodeRef<'_>| {
        quads
            .iter()
            .find(|q| q.predicate == p)
            .map(|q| q.object.clone())
    };
    let (Some(Term::NamedNode(of)), Some(Term::NamedNode(at))) =
        (object(wasn::SIGHTING_OF), object(wasn::SEEN_AT))
    else {
        return Ok(None);
    };
    let weight = object(wasn::WEIGHT)
        .and_then(|w| Weight::from_term(&w).ok())
        .unwrap_or(Weight::ONE);
    Ok(Some(Sighting {
        of,
        at,
        weight,
        seen: object(wasn::OBSERVED_AT),
        quads,
    }))
}

/// The quads of a sighting of `x` at `at`: it reifies `x wasn:seenAt at`
/// (unasserted: a sighting spreads no activation) and carries its weight,
/// when it was last seen there, when it last changed and in which episode.
fn sighting_graph(
    node: &NamedOrBlankNode,
    x: &NamedNode,
    at: &NamedNode,
    weight: Weight,
    seen: Term,
    time: &str,
    episode: &NamedNode,
) -> Vec<Quad> {
    let g = GraphName::DefaultGraph;
    let reified = Triple::new(x.clone(), wasn::SEEN_AT, at.clone());
    let q = |p: NamedNodeRef<'_>, o: Term| Quad::new(node.clone(), p, o, g.clone());
    vec![
        q(rdf::TYPE, wasn::SIGHTING.into()),
        q(wasn::SIGHTING_OF, x.clone().into()),
        q(wasn::SEEN_AT, at.clone().into()),
        q(rdf::REIFIES, Term::Triple(Box::new(reified))),
        q(wasn::WEIGHT, weight.to_literal().into()),
        q(wasn::OBSERVED_AT, seen),
        q(wasn::UPDATED_AT, date_time(time).into()),
        q(wasn::EPISODE, episode.clone().into()),
    ]
}

/// Where the episode saw each individual it recognised (the goal where it
/// was found), as weighted `wasn:Sighting`s (docs/algorithm.md, "A map
/// that learns"): eq. (12) raises the sighting where a thing was seen and
/// lowers its others, a searched place that did not show a thing sighted
/// there lowers that sighting, and a sighting that falls below
/// [`FORGET_BELOW`] is removed. Seen where the wASN records it, a thing
/// gets no sighting there: its record learns instead.
fn sighting_quads(
    store: &Store,
    ep: &Episode,
    time: &str,
    insert: &mut Vec<Quad>,
    remove: &mut Vec<Quad>,
) -> Result<(), StoreError> {
    let mut seen: BTreeMap<NamedNode, NodeId> = BTreeMap::new();
    for (x, &p) in &ep.glimpsed {
        seen.insert(x.clone(), p);
    }
    if let (Some(true), Some(p)) = (ep.outcome, ep.found_at) {
        seen.insert(ep.goal.clone(), p);
    }
    // The episode's own nodes (inputs, dummies) are not individuals.
    seen.retain(|x, _| {
        !x.as_str().starts_with(ep.iri.as_str())
            && ep.bop.id(x).is_none_or(|id| !ep.bop.node(id).dummy)
    });
    let mut nodes: Vec<NamedOrBlankNode> = Vec::new();
    let of = wasn::SIGHTING_OF.into_owned();
    for x in seen.keys() {
        for q in store.default_graph_quads(None, Some(&of), Some(&x.clone().into()))? {
            nodes.push(q.subject);
        }
    }
    let at = wasn::SEEN_AT.into_owned();
    let searched: Vec<NamedNode> = ep
        .exhausted
        .iter()
        .filter(|&&p| ep.bop.node(p).class == NodeClass::Space)
        .map(|&p| ep.bop.node(p).iri.clone())
        .collect();
    for p in searched {
        for q in store.default_graph_quads(None, Some(&at), Some(&p.into()))? {
            nodes.push(q.subject);
        }
    }
    nodes.sort_unstable_by_key(ToString::to_string);
    nodes.dedup();
    let mut sighted: HashSet<(NamedNode, NamedNode)> = HashSet::new();
    for node in nodes {
        let Some(s) = read_sighting(store, &node)? else {
            continue;
        };
        let here = seen.get(&s.of).map(|&p| &ep.bop.node(p).iri);
        let (weight, last) = match here {
            Some(p) if *p == s.at => {
                sighted.insert((s.of.clone(), s.at.clone()));
                let w = learning::update(s.weight, 1.0, 1.0, SIGHTING_RATE);
                (w, Some(Term::from(date_time(time))))
            }
            Some(_) => (learning::update(s.weight, 0.0, 1.0, SIGHTING_RATE), None),
            None => (
                learning::update(s.weight, 0.0, MISS_EVIDENCE, SIGHTING_RATE),
                None,
            ),
        };
        let Some(last) = last.or(s.seen.clone()) else {
            continue;
        };
        let old: HashSet<Quad> = s.quads.into_iter().collect();
        let new: HashSet<Quad> = if weight.get() < FORGET_BELOW {
            HashSet::new()
        } else {
            sighting_graph(&node, &s.of, &s.at, weight, last, time, &ep.iri)
                .into_iter()
                .collect()
        };
        remove.extend(old.difference(&new).cloned());
        insert.extend(new.difference(&old).cloned());
    }
    for (k, (x, &p)) in seen.iter().enumerate() {
        let place = &ep.bop.node(p).iri;
        let recorded = ep
            .bop
            .id(x)
            .is_some_and(|id| super::feasibility::recorded_at(ep, id, p));
        if recorded || sighted.contains(&(x.clone(), place.clone())) {
            continue;
        }
        let node = NamedNode::new_unchecked(format!("{}/sighting/{k}", ep.iri.as_str())).into();
        let w = learning::update(Weight::ZERO, 1.0, 1.0, SIGHTING_RATE);
        insert.extend(sighting_graph(
            &node,
            x,
            place,
            w,
            date_time(time).into(),
            time,
            &ep.iri,
        ));
    }
    Ok(())
}

/// The quads of an outcome, to insert and to remove: each weight update on
/// the triple's reifiers (a new one when it has none), each inferred
/// statement with a reifier carrying its weight and provenance, and under
/// the robot policy the episode's sightings ([`sighting_quads`]).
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
        sighting_quads(store, ep, time, &mut insert, &mut remove)?;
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
    Ok((insert, remove))
}
