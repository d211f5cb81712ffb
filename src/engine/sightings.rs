//! A map that learns from what the robot sees (robot policy): where each
//! individual was seen (`wasn:Sighting`s) and where things of each class
//! of the user's knowledge base are found (`wasn:Habit`s), both weighted
//! reifiers of an unasserted triple that eq. (12) updates at each outcome
//! (docs/algorithm.md, "A map that learns"). Neither spreads activation:
//! the coverage search reads them as priors.
//!
//! Architecture invariant: reads are quad-pattern lookups by subject or by
//! object (`wasn:sightingOf x`, `wasn:seenAt p`, `wasn:habitOf C`), never
//! a scan of reifiers; every weight written comes out of
//! [`learning::update`], so it is a valid [`Weight`].

use super::episode::Episode;
use crate::algo::learning;
use crate::bop::NodeId;
use crate::model::{NodeClass, Weight};
use crate::store::{Store, StoreError};
use crate::vocab::{omrkf, wasn};
use oxigraph::model::vocab::{rdf, xsd};
use oxigraph::model::{
    GraphName, Literal, NamedNode, NamedNodeRef, NamedOrBlankNode, Quad, Term, Triple,
};
use std::collections::{BTreeMap, HashSet};

/// What a kind of place belief is stored as, and how fast it learns.
pub(super) struct Kind {
    class: NamedNodeRef<'static>,
    of: NamedNodeRef<'static>,
    at: NamedNodeRef<'static>,
    /// η of eq. (12).
    rate: f64,
    /// What a new belief's IRI is named, after its episode's.
    name: &'static str,
}

impl Kind {
    /// What tells the kind apart (a cache key).
    pub(super) const fn name(&self) -> &'static str {
        self.name
    }
}

/// Where an individual was seen. η above ½, so the last sighting outweighs
/// every older one.
pub(super) const SIGHTING: Kind = Kind {
    class: wasn::SIGHTING,
    of: wasn::SIGHTING_OF,
    at: wasn::SEEN_AT,
    rate: 0.6,
    name: "sighting",
};

/// Where things of a class are found: a slower η, since one find says
/// less about a class than about the thing found.
pub(super) const HABIT: Kind = Kind {
    class: wasn::HABIT,
    of: wasn::HABIT_OF,
    at: wasn::FOUND_AT,
    rate: 0.2,
    name: "habit",
};

/// The A of eq. (12) for a place searched without showing a thing sighted
/// there (t = 0): weaker evidence than a sighting elsewhere, since the
/// recogniser misses things and the thing may be hidden.
const MISS_EVIDENCE: f64 = 0.5;

/// A belief whose weight falls below this is forgotten: an individual keeps
/// at most four sightings, a class at most fourteen habits.
const FORGET_BELOW: f64 = 0.05;

/// A stored belief: the reifier of `of at place`, with its quads.
struct Stored {
    of: NamedNode,
    at: NamedNode,
    weight: Weight,
    seen: Option<Term>,
    quads: Vec<Quad>,
}

fn date_time(t: &str) -> Term {
    Literal::new_typed_literal(t, xsd::DATE_TIME).into()
}

/// The belief `node` as stored (one written before beliefs had weights
/// counts as fresh: weight 1).
fn read(store: &Store, kind: &Kind, node: &NamedOrBlankNode) -> Result<Option<Stored>, StoreError> {
    let quads = store.default_graph_quads(Some(node), None, None)?;
    let object = |p: NamedNodeRef<'_>| {
        quads
            .iter()
            .find(|q| q.predicate == p)
            .map(|q| q.object.clone())
    };
    let (Some(Term::NamedNode(of)), Some(Term::NamedNode(at))) = (object(kind.of), object(kind.at))
    else {
        return Ok(None);
    };
    let weight = object(wasn::WEIGHT)
        .and_then(|w| Weight::from_term(&w).ok())
        .unwrap_or(Weight::ONE);
    Ok(Some(Stored {
        of,
        at,
        weight,
        seen: object(wasn::OBSERVED_AT),
        quads,
    }))
}

/// The places `of`'s beliefs of `kind` name, with their weights.
///
/// # Errors
/// Storage failures.
pub(super) fn places(
    store: &Store,
    kind: &Kind,
    of: &NamedNode,
) -> Result<Vec<(NamedNode, f64)>, StoreError> {
    let mut out = Vec::new();
    let of_p = kind.of.into_owned();
    for q in store.default_graph_quads(None, Some(&of_p), Some(&of.clone().into()))? {
        if let Some(b) = read(store, kind, &q.subject)? {
            out.push((b.at, b.weight.get()));
        }
    }
    Ok(out)
}

/// The quads of a belief of `kind` that `of` is at `at`: it reifies
/// `of at place` (unasserted) and carries its weight, when `of` was last
/// seen or found there, when it last changed and in which episode.
fn graph(
    kind: &Kind,
    node: &NamedOrBlankNode,
    (of, at): (&NamedNode, &NamedNode),
    weight: Weight,
    seen: Term,
    time: &str,
    episode: &NamedNode,
) -> Vec<Quad> {
    let g = GraphName::DefaultGraph;
    let reified = Triple::new(of.clone(), kind.at, at.clone());
    let q = |p: NamedNodeRef<'_>, o: Term| Quad::new(node.clone(), p, o, g.clone());
    vec![
        q(rdf::TYPE, kind.class.into()),
        q(kind.of, of.clone().into()),
        q(kind.at, at.clone().into()),
        q(rdf::REIFIES, Term::Triple(Box::new(reified))),
        q(wasn::WEIGHT, weight.to_literal().into()),
        q(wasn::OBSERVED_AT, seen),
        q(wasn::UPDATED_AT, date_time(time)),
        q(wasn::EPISODE, episode.clone().into()),
    ]
}

/// One kind of belief learnt from one episode: eq. (12) raises `of`'s
/// belief at the place it was seen and lowers its others; with `missed`,
/// a belief at a place searched without showing its thing falls too; a
/// belief below [`FORGET_BELOW`] is removed. `seen` maps each `of` seen to
/// its place and the evidence of the look, which scales eq. (12)'s η: a
/// detection's evidence moves a belief less than an identity does, and a
/// look-alike's share less again; `fresh` says which
/// of them may start a new belief there.
struct Update<'a> {
    kind: &'a Kind,
    seen: BTreeMap<NamedNode, (NamedNode, f64)>,
    missed: Vec<NamedNode>,
    fresh: HashSet<NamedNode>,
}

impl Update<'_> {
    fn quads(
        &self,
        store: &Store,
        ep: &Episode,
        time: &str,
        insert: &mut Vec<Quad>,
        remove: &mut Vec<Quad>,
    ) -> Result<(), StoreError> {
        let kind = self.kind;
        let mut nodes: Vec<NamedOrBlankNode> = Vec::new();
        let of_p = kind.of.into_owned();
        for x in self.seen.keys() {
            for q in store.default_graph_quads(None, Some(&of_p), Some(&x.clone().into()))? {
                nodes.push(q.subject);
            }
        }
        let at_p = kind.at.into_owned();
        for p in &self.missed {
            for q in store.default_graph_quads(None, Some(&at_p), Some(&p.clone().into()))? {
                nodes.push(q.subject);
            }
        }
        nodes.sort_unstable_by_key(ToString::to_string);
        nodes.dedup();
        let mut held: HashSet<(NamedNode, NamedNode)> = HashSet::new();
        for node in nodes {
            let Some(b) = read(store, kind, &node)? else {
                continue;
            };
            let (weight, last) = match self.seen.get(&b.of) {
                Some((p, a)) if *p == b.at => {
                    held.insert((b.of.clone(), b.at.clone()));
                    let w = learning::update(b.weight, 1.0, 1.0, kind.rate * a);
                    (w, Some(date_time(time)))
                }
                Some((_, a)) => (learning::update(b.weight, 0.0, 1.0, kind.rate * a), None),
                None => (
                    learning::update(b.weight, 0.0, MISS_EVIDENCE, kind.rate),
                    None,
                ),
            };
            let Some(last) = last.or(b.seen.clone()) else {
                continue;
            };
            let old: HashSet<Quad> = b.quads.into_iter().collect();
            let new: HashSet<Quad> = if weight.get() < FORGET_BELOW {
                HashSet::new()
            } else {
                graph(kind, &node, (&b.of, &b.at), weight, last, time, &ep.iri)
                    .into_iter()
                    .collect()
            };
            remove.extend(old.difference(&new).cloned());
            insert.extend(new.difference(&old).cloned());
        }
        for (k, (x, (place, a))) in self.seen.iter().enumerate() {
            if !self.fresh.contains(x) || held.contains(&(x.clone(), place.clone())) {
                continue;
            }
            let node = NamedNode::new_unchecked(format!("{}/{}/{k}", ep.iri.as_str(), kind.name));
            let w = learning::update(Weight::ZERO, 1.0, 1.0, kind.rate * a);
            let at = date_time(time);
            insert.extend(graph(kind, &node.into(), (x, place), w, at, time, &ep.iri));
        }
        Ok(())
    }
}

/// The classes of the user's knowledge base among `types`: not the
/// ontology's own (omrkf, wasn, RDF, RDFS, OWL), which every thing of its
/// kind has.
pub(super) fn user_classes(types: &[NamedNode]) -> Vec<NamedNode> {
    const VOCABULARIES: [&str; 5] = [
        omrkf::NAMESPACE,
        wasn::NAMESPACE,
        "http://www.w3.org/1999/02/22-rdf-syntax-ns#",
        "http://www.w3.org/2000/01/rdf-schema#",
        "http://www.w3.org/2002/07/owl#",
    ];
    types
        .iter()
        .filter(|t| !VOCABULARIES.iter().any(|v| t.as_str().starts_with(v)))
        .cloned()
        .collect()
}

/// The quads of the episode's sightings and habits (robot policy): every
/// individual recognised, and the goal where it was found, as a
/// `wasn:Sighting` (none where the wASN records it: its record learns
/// instead); a searched place that did not show a thing sighted there
/// lowers that sighting; a confirmed find teaches the goal's classes a
/// `wasn:Habit` at its place.
///
/// # Errors
/// Storage failures.
pub(super) fn quads(
    store: &Store,
    ep: &Episode,
    time: &str,
    insert: &mut Vec<Quad>,
    remove: &mut Vec<Quad>,
) -> Result<(), StoreError> {
    let iri = |p: NodeId| ep.bop.node(p).iri.clone();
    let mut seen: BTreeMap<NamedNode, (NodeId, f64)> = ep.glimpsed.clone();
    let found = match (ep.outcome, ep.found_at) {
        (Some(true), Some(p)) => Some(p),
        _ => None,
    };
    if let Some(p) = found {
        seen.insert(ep.goal.clone(), (p, 1.0));
    }
    // The episode's own nodes (inputs, dummies) are not individuals.
    seen.retain(|x, _| {
        !x.as_str().starts_with(ep.iri.as_str())
            && ep.bop.id(x).is_none_or(|id| !ep.bop.node(id).dummy)
    });
    let fresh = seen
        .iter()
        .filter(|(x, (p, _))| {
            ep.bop
                .id(x)
                .is_none_or(|id| !super::feasibility::recorded_at(ep, id, *p))
        })
        .map(|(x, _)| x.clone())
        .collect();
    let missed = ep
        .exhausted
        .iter()
        .filter(|&&p| ep.bop.node(p).class == NodeClass::Space)
        .map(|&p| iri(p))
        .collect();
    let sightings = Update {
        kind: &SIGHTING,
        seen: seen
            .iter()
            .map(|(x, &(p, a))| (x.clone(), (iri(p), a)))
            .collect(),
        missed,
        fresh,
    };
    sightings.quads(store, ep, time, insert, remove)?;
    if let Some(p) = found {
        let habits = Update {
            kind: &HABIT,
            fresh: ep.goal_classes.iter().cloned().collect(),
            seen: ep
                .goal_classes
                .iter()
                .map(|c| (c.clone(), (iri(p), 1.0)))
                .collect(),
            missed: Vec::new(),
        };
        habits.quads(store, ep, time, insert, remove)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ontologys_classes_are_no_habits() {
        let c = |s: &str| NamedNode::new_unchecked(s);
        let types = [
            c("https://w3id.org/wasn/omrkf#PhysicalObject"),
            c("http://example.org/home#Mug"),
            c("http://www.w3.org/2002/07/owl#NamedIndividual"),
        ];
        assert_eq!(user_classes(&types), [c("http://example.org/home#Mug")]);
    }
}
