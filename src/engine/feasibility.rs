//! What a robot can carry out where it stands (the robot policy): each
//! action's preconditions, stated in the ontology (`wasn:precondition`,
//! `wasn:notForClass`), checked against the robot's state — its place, what
//! it perceives now, and what the BoP records as seen from that place.
//!
//! Architecture invariant: no action is named here; the rules come from
//! the store ([`crate::model::ActionRules`]), so a user's own actions state
//! theirs in Turtle.

use super::Engine;
use super::episode::Episode;
use super::explanation::Scored;
use crate::bop::{EdgeKind, NodeId};
use crate::model::NodeClass;
use crate::vocab::{omrkf, wasn};
use oxigraph::model::NamedNode;

/// Why an action is not recommended now.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Blocked {
    /// A look at something not in view, with no place to see it from.
    NotInView,
    /// `localize` while the robot knows its place.
    PlaceKnown,
    /// A `goto` to where the robot is.
    NotElsewhere,
    /// An action on a class it is not for (`recognizeObject` of furniture).
    NotForClass,
    /// A place searched without the goal.
    Exhausted,
    /// `recognizeObject` of something already recognised, not the goal.
    IdentityKnown,
}

/// A recorded relation of the BoP (not an input's or a dummy's link).
fn recorded(kind: EdgeKind) -> bool {
    kind.in_store() || kind == EdgeKind::Inferred
}

/// Whether `x` is perceived in the current observation.
fn perceived(ep: &Episode, x: NodeId) -> bool {
    ep.current_inputs.iter().any(|&i| {
        ep.bop
            .edges_of(i)
            .any(|(e, m)| e.kind == EdgeKind::Grounding && m == x)
    })
}

/// Whether `x` is seen from place `at`: perceived, the place itself, or
/// recorded `near` it in the wASN as authored. A relation inferred from a
/// sighting says where to go and look, not that the thing is in view: it
/// may have been moved again.
fn seen_from(ep: &Episode, x: NodeId, at: NodeId) -> bool {
    x == at
        || perceived(ep, x)
        || ep
            .bop
            .edges_of(x)
            .any(|(e, o)| o == at && e.predicate == omrkf::NEAR && e.kind == EdgeKind::Stored)
}

/// What `x` rests on or in (`x on y`, `x in y`), through edges `keep`s.
fn rests_on_by(
    ep: &Episode,
    x: NodeId,
    keep: fn(EdgeKind) -> bool,
) -> impl Iterator<Item = (NodeId, f64)> + '_ {
    ep.bop.edges_of(x).filter_map(move |(e, y)| {
        let rest = e.predicate == omrkf::ON || e.predicate == omrkf::IN;
        (e.from == x && rest && keep(e.kind)).then(|| (y, e.weight.get()))
    })
}

/// What `x` rests on or in, as recorded.
fn rests_on(ep: &Episode, x: NodeId) -> impl Iterator<Item = (NodeId, f64)> + '_ {
    rests_on_by(ep, x, recorded)
}

/// `wasn:TargetInView`: `x`, or what it rests on or in, is seen from the
/// robot's place, or `x` contains the place (the room it is in). With the
/// place unknown, only what is perceived now is in view.
pub(super) fn in_view(ep: &Episode, x: NodeId, containers: &[NodeId]) -> bool {
    let Some(at) = ep.location else {
        return perceived(ep, x);
    };
    seen_from(ep, x, at)
        || containers.contains(&x)
        || rests_on(ep, x).any(|(y, _)| seen_from(ep, y, at))
}

/// The places `x` (or what it rests on) is recorded `near`, with the
/// product of the weights on the way.
pub(super) fn recorded_places(ep: &Episode, x: NodeId) -> Vec<(NodeId, f64)> {
    places_by(ep, x, recorded)
}

/// [`recorded_places`] through the edges `keep` accepts.
fn places_by(ep: &Episode, x: NodeId, keep: fn(EdgeKind) -> bool) -> Vec<(NodeId, f64)> {
    let near = |y: NodeId, w: f64| {
        ep.bop.edges_of(y).filter_map(move |(e, p)| {
            let is_place = ep.bop.node(p).class == NodeClass::Space;
            (e.from == y && e.predicate == omrkf::NEAR && keep(e.kind) && is_place)
                .then(|| (p, w * e.weight.get()))
        })
    };
    let mut places: Vec<(NodeId, f64)> = near(x, 1.0).collect();
    for (y, w) in rests_on_by(ep, x, keep).collect::<Vec<_>>() {
        places.extend(near(y, w));
    }
    places
}

/// Whether the wASN records `x` at place `at` (directly, or through what it
/// rests on): a sighting of `x` there is what the knowledge predicts.
pub(super) fn recorded_at(ep: &Episode, x: NodeId, at: NodeId) -> bool {
    recorded_places(ep, x).iter().any(|&(p, _)| p == at)
}

/// Where to go for a look at `x`: for the goal, any place the wASN puts
/// it; for another thing (a look for the goal hidden by or on it), only
/// where it is recorded as authored — where an earlier episode saw it
/// moved, the goal's relations to it no longer say the goal is beside it.
fn look_place(ep: &Episode, x: NodeId) -> Option<NodeId> {
    if x == ep.goal_id {
        return view_place(ep, x);
    }
    best_place(ep, places_by(ep, x, |k| k == EdgeKind::Stored))
}

/// The place to go to bring `x` into view: a place `x` (or what it rests
/// on) is recorded `near`, not the robot's place and not searched already;
/// the most reliable (weight product), ties to the smaller IRI.
pub(super) fn view_place(ep: &Episode, x: NodeId) -> Option<NodeId> {
    best_place(ep, recorded_places(ep, x))
}

/// Of `places`, the most reliable one that is neither the robot's place
/// nor searched already; ties to the smaller IRI.
fn best_place(ep: &Episode, places: Vec<(NodeId, f64)>) -> Option<NodeId> {
    places
        .into_iter()
        .filter(|(p, _)| Some(*p) != ep.location && !ep.exhausted.contains(p))
        .max_by(|a, b| {
            a.1.total_cmp(&b.1).then_with(|| {
                let iri = |n: NodeId| ep.bop.node(n).iri.as_str();
                iri(b.0).cmp(iri(a.0))
            })
        })
        .map(|(p, _)| p)
}

/// `wasn:IdentityInQuestion`: recognising `x` can tell the search
/// something — `x` is the goal, a dummy, or was perceived only by its
/// features. Recognising an object the KB names and nothing confused with
/// it finds nothing out about the goal.
fn identity_in_question(ep: &Episode, x: NodeId) -> bool {
    x == ep.goal_id || ep.bop.node(x).dummy || ep.inputs_seen.get(&x).is_some_and(|&sim| sim < 1.0)
}

/// A robot-policy choice: the action and its target, and the look a goto
/// is for.
pub(super) struct Feasible {
    pub(super) target: NodeId,
    pub(super) action: NamedNode,
    /// For a goto that brings the winner into view: the look it is for.
    pub(super) for_look: Option<NamedNode>,
}

impl Engine<'_> {
    /// Why `action` on `node` cannot be carried out now, if it cannot.
    pub(super) fn blocked(
        &self,
        ep: &Episode,
        node: NodeId,
        action: &NamedNode,
        containers: &[NodeId],
    ) -> Option<Blocked> {
        if ep.exhausted.contains(&node) {
            return Some(Blocked::Exhausted);
        }
        let rules = self.kb.rules(action)?;
        let n = ep.bop.node(node);
        if rules.not_for.iter().any(|c| self.kb.is_a(&n.types, c)) {
            return Some(Blocked::NotForClass);
        }
        for need in &rules.needs {
            let holds = if *need == wasn::TARGET_IN_VIEW {
                in_view(ep, node, containers)
            } else if *need == wasn::PLACE_UNKNOWN {
                ep.location.is_none()
            } else if *need == wasn::TARGET_ELSEWHERE {
                ep.location != Some(node) && !containers.contains(&node)
            } else if *need == wasn::IDENTITY_IN_QUESTION {
                identity_in_question(ep, node)
            } else {
                true // a precondition this engine does not know: no claim
            };
            if !holds {
                return Some(match need.as_ref() {
                    n if n == wasn::TARGET_IN_VIEW => Blocked::NotInView,
                    n if n == wasn::PLACE_UNKNOWN => Blocked::PlaceKnown,
                    n if n == wasn::IDENTITY_IN_QUESTION => Blocked::IdentityKnown,
                    _ => Blocked::NotElsewhere,
                });
            }
        }
        None
    }

    /// The best feasible action on `node` among `scores` (best first): the
    /// first whose preconditions hold, or, for a look at something out of
    /// view, the goto to a place it is seen from. The reasons the others
    /// were passed over are pushed to `refused`.
    pub(super) fn feasible(
        &self,
        ep: &Episode,
        node: NodeId,
        scores: &[(NamedNode, f32)],
        containers: &[NodeId],
        refused: &mut Vec<(NamedNode, NamedNode, Blocked)>,
    ) -> Option<Feasible> {
        for (action, _) in scores {
            match self.blocked(ep, node, action, containers) {
                None => {
                    return Some(Feasible {
                        target: node,
                        action: action.clone(),
                        for_look: None,
                    });
                }
                Some(Blocked::NotInView) => {
                    let goto = omrkf::GOTO.into_owned();
                    if let Some(place) = look_place(ep, node) {
                        if !ep.done.contains(&(place, goto.clone())) {
                            return Some(Feasible {
                                target: place,
                                action: goto,
                                for_look: Some(action.clone()),
                            });
                        }
                    }
                    let iri = ep.bop.node(node).iri.clone();
                    refused.push((iri, action.clone(), Blocked::NotInView));
                }
                Some(why) => {
                    refused.push((ep.bop.node(node).iri.clone(), action.clone(), why));
                }
            }
        }
        None
    }
}

/// The scores of `scores` as the explanation shows them.
pub(super) fn scored(scores: Vec<(NamedNode, f32)>) -> Vec<Scored> {
    scores
        .into_iter()
        .map(|(node, activation)| Scored { node, activation })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::fixture::{self, iri};
    use super::*;

    #[test]
    fn what_is_in_view_and_where_to_see_the_rest() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        let (ep, _) = fixture::start(&mut engine, "Mug_3", "Spot_1", &[]);
        let id = |s: &str| ep.bop.id(&iri(s)).expect("in the BoP");
        let containers = ep.bop.containers(id("Spot_1"));
        // Seen from here, resting on what is seen from here, the room.
        for here in ["Shelf_1", "Mug_1", "Zone_1"] {
            assert!(in_view(&ep, id(here), &containers), "{here}");
        }
        // Another room's shelf and what rests on it.
        for there in ["Shelf_2", "Mug_2"] {
            assert!(!in_view(&ep, id(there), &containers), "{there}");
            assert_eq!(view_place(&ep, id(there)), Some(id("Spot_2")), "{there}");
        }
    }

    #[test]
    fn a_relation_learnt_in_an_earlier_episode_is_not_a_view() {
        let in_view_at_spot_1 = |extra: &str, text: &str| {
            let store = fixture::store();
            store.load_turtle(extra, text).expect("valid fixture");
            let mut engine = fixture::engine(&store, |_| {});
            let (ep, _) = fixture::start(&mut engine, "Tin_3", "Spot_1", &[]);
            let (tin, spot) = (ep.goal_id, ep.bop.id(&iri("Spot_1")).expect("BoP"));
            let kind = ep
                .bop
                .edges_of(tin)
                .find(|(_, o)| *o == spot)
                .map(|(e, _)| e.kind);
            (kind, in_view(&ep, tin, &ep.bop.containers(spot)))
        };
        let authored = include_str!("../../tests/fixtures/row/authored.ttl");
        let learnt = include_str!("../../tests/fixtures/row/learnt.ttl");
        assert_eq!(
            in_view_at_spot_1("authored.ttl", authored),
            (Some(EdgeKind::Stored), true)
        );
        assert_eq!(
            in_view_at_spot_1("learnt.ttl", learnt),
            (Some(EdgeKind::Learnt), false)
        );
    }

    #[test]
    fn a_look_beside_the_goal_goes_where_the_thing_is_authored() {
        let store = fixture::store();
        let learnt = include_str!("../../tests/fixtures/row/learnt.ttl");
        store
            .load_turtle("learnt.ttl", learnt)
            .expect("valid fixture");
        let mut engine = fixture::engine(&store, |_| {});
        // The goal Mug_3 is recorded beside Tin_3 on Shelf_3 (Spot_3); an
        // earlier episode saw the tin at Spot_1.
        let (ep, _) = fixture::start(&mut engine, "Mug_3", "Spot_5", &["Tin_3"]);
        let id = |s: &str| ep.bop.id(&iri(s)).expect("in the BoP");
        assert_eq!(view_place(&ep, id("Tin_3")), Some(id("Spot_1")));
        assert_eq!(look_place(&ep, id("Tin_3")), Some(id("Spot_3")));
        assert_eq!(look_place(&ep, ep.goal_id), view_place(&ep, ep.goal_id));
    }

    #[test]
    fn the_ontologys_preconditions_block_what_a_robot_cannot_do() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        let (mut ep, _) = fixture::start(&mut engine, "Mug_3", "Spot_1", &[]);
        let id = |ep: &Episode, s: &str| ep.bop.id(&iri(s)).expect("in the BoP");
        let containers = ep.bop.containers(id(&ep, "Spot_1"));
        let check = |ep: &Episode, node: &str, action: oxigraph::model::NamedNodeRef<'_>| {
            engine.blocked(ep, id(ep, node), &action.into_owned(), &containers)
        };
        assert_eq!(
            check(&ep, "Shelf_1", omrkf::RECOGNIZE_OBJECT),
            Some(Blocked::NotForClass)
        );
        // An object the KB names and nothing confused with it: recognising
        // it tells the search nothing; the goal's identity is in question.
        assert_eq!(
            check(&ep, "Mug_1", omrkf::RECOGNIZE_OBJECT),
            Some(Blocked::IdentityKnown)
        );
        assert!(identity_in_question(&ep, ep.goal_id));
        assert_eq!(
            check(&ep, "Mug_2", omrkf::LOOK_AROUND),
            Some(Blocked::NotInView)
        );
        assert_eq!(
            check(&ep, "Spot_2", omrkf::LOCALIZE),
            Some(Blocked::PlaceKnown)
        );
        assert_eq!(
            check(&ep, "Spot_1", omrkf::GOTO),
            Some(Blocked::NotElsewhere)
        );
        assert_eq!(check(&ep, "Spot_2", omrkf::GOTO), None);
        let node2 = id(&ep, "Spot_2");
        ep.exhausted.insert(node2);
        assert_eq!(check(&ep, "Spot_2", omrkf::GOTO), Some(Blocked::Exhausted));
    }
}
