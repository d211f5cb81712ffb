//! Dummy nodes (eq. 5–6, Section V.A): an input that matches nothing gets a
//! dummy linked to its sensory input node and to the previous winner,
//! coupled with an epistemic action. The next observation resolves it: seen
//! again, it is merged (and where it was seen becomes an inferred relation);
//! not seen, it was a false positive and is retracted.

use super::detection::{Frame, Unknown, combined};
use super::episode::{Dummy, DummyInput, DummyStatus, Episode, FeatureSet, Inferred};
use super::explanation::{Grounding, Via};
use super::grounding::mark_input;
use super::{Engine, EngineError};
use crate::algo::matching;
use crate::bop::{Edge, EdgeKind, Node, NodeId};
use crate::model::CoupledAction;
use crate::model::{NodeClass, Weight};
use crate::vocab::{omrkf, wasn};
use oxigraph::model::{NamedNode, Triple};
use std::sync::Arc;

/// How a pending dummy's input was seen again: the individual (none for an
/// anonymous feature set) and the SIM.
type Confirmation = (Option<NamedNode>, f64);

/// What a re-observation says of a pending dummy.
enum Again {
    /// Seen again: merge.
    Confirmed(Confirmation),
    /// Detected again, with too little evidence still (the looks' so far).
    Weakly(f64),
    /// Not seen again.
    Not,
}

impl Engine<'_> {
    /// eq. (5–6): a dummy linked to the sensory input and to the previous
    /// winner, coupled with the strongest epistemic action of the input's
    /// class (wasn:Dummy's, an Object's, for an anonymous feature set).
    pub(super) fn make_dummy(
        &mut self,
        ep: &mut Episode,
        input: DummyInput,
        class: NodeClass,
        time: &str,
        new_dummies: &mut Vec<NodeId>,
    ) -> Result<(), EngineError> {
        let actions = match &input {
            DummyInput::Named(x) => self.kb.info(x)?.actions.to_vec(),
            DummyInput::Features(_) => self.kb.class_actions(&[wasn::DUMMY.into_owned()])?,
            DummyInput::Detected { class, .. } => {
                self.kb.class_actions(std::slice::from_ref(class))?
            }
        };
        let action = strongest_epistemic(&actions);
        let input_iri = ep.mint("input");
        let input_node = ep.bop.insert(Node {
            iri: input_iri,
            class: NodeClass::Perception,
            types: Arc::default(),
            dummy: false,
            removed: false,
            actions: Arc::default(),
            features: vec![vec![input.describe()]].into(),
            expanded: true,
        });
        let iri = ep.mint("dummy");
        let node = ep.bop.insert(Node {
            iri,
            class,
            dummy: true,
            removed: false,
            actions: vec![CoupledAction {
                action: action.clone(),
                weight: Weight::ONE,
                epistemic: true,
            }]
            .into(),
            types: match &input {
                DummyInput::Detected { class, .. } => vec![class.clone()].into(),
                _ => Arc::default(),
            },
            features: match &input {
                DummyInput::Features(f) => vec![f.clone()].into(),
                DummyInput::Detected { features, .. } if !features.is_empty() => {
                    vec![features.clone()].into()
                }
                _ => Arc::default(),
            },
            expanded: true,
        });
        let link = |to, predicate: oxigraph::model::NamedNodeRef<'_>| Edge {
            from: node,
            to,
            predicate: predicate.into_owned(),
            weight: Weight::ONE,
            kind: EdgeKind::Dummy,
        };
        // eq. (6): w = 1 to the input and to the previous winner.
        ep.bop.insert_edge(link(input_node, wasn::DUMMY_FOR));
        let winner = ep.last_winner;
        if let Some(w) = winner {
            ep.bop.insert_edge(link(w, wasn::DUMMY_OF));
        }
        ep.current_inputs.push(input_node);
        ep.dummies.push(Dummy {
            node,
            input_node,
            input,
            winner,
            action,
            status: DummyStatus::Pending,
            merged_with: None,
            misses: 0,
            time: time.to_owned(),
            evidence: 1.0,
        });
        new_dummies.push(node);
        Ok(())
    }

    /// Resolves pending dummies with the re-observation: an input seen again
    /// is confirmed (merged, and its relation to where it was seen inferred);
    /// one not seen again was a false positive and is retracted. What
    /// confirms a dummy is taken out of `named` and `features`.
    pub(super) fn resolve_dummies(
        &mut self,
        ep: &mut Episode,
        named: &mut Vec<NamedNode>,
        features: &mut Vec<FeatureSet>,
        frame: &mut Frame,
        grounding: &mut Vec<Grounding>,
        time: &str,
    ) -> Result<Option<NodeId>, EngineError> {
        let pending: Vec<usize> = (0..ep.dummies.len())
            .filter(|&i| ep.dummies[i].status == DummyStatus::Pending)
            .collect();
        let mut recheck = None;
        for i in pending {
            let dummy = ep.dummies[i].clone();
            let threshold = self.config.match_threshold;
            let second_chance = self.config.policy == super::Policy::Robot
                && dummy.input == DummyInput::Named(ep.goal.clone())
                && dummy.misses == 0;
            let again = confirmation(&dummy.input, named, features, threshold)
                .map(Again::Confirmed)
                .unwrap_or_else(|| self.detected_again(&dummy, frame, threshold));
            let g = match again {
                Again::Confirmed(seen) => self.merge(ep, i, seen, time)?,
                Again::Weakly(_) if dummy.misses > 0 => retract(ep, i),
                Again::Weakly(evidence) => {
                    // A weak look again: its evidence adds up, and the
                    // check is asked for once more, once.
                    ep.dummies[i].evidence = evidence;
                    ep.dummies[i].misses += 1;
                    ep.done.remove(&(dummy.node, dummy.action.clone()));
                    recheck = Some(dummy.node);
                    Grounding::unmatched(dummy.input.describe(), Via::Dummy, 0)
                }
                Again::Not if second_chance => {
                    ep.dummies[i].misses += 1;
                    ep.done.remove(&(dummy.node, dummy.action.clone()));
                    recheck = Some(dummy.node);
                    Grounding::unmatched(dummy.input.describe(), Via::Dummy, 0)
                }
                Again::Not => retract(ep, i),
            };
            grounding.push(g);
        }
        Ok(recheck)
    }

    /// Whether a frame's detections show a pending dummy's input again: a
    /// weak detection of its individual, whose evidence with the earlier
    /// looks' (noisy-OR) confirms at the acceptance evidence, or a
    /// detection of its class that no individual explains. What shows it
    /// is taken out of the frame.
    fn detected_again(&self, dummy: &Dummy, frame: &mut Frame, threshold: f64) -> Again {
        match &dummy.input {
            DummyInput::Named(x) => {
                let Some(p) = frame.weak.iter().position(|m| m.individual == *x) else {
                    return Again::Not;
                };
                let m = frame.weak.remove(p);
                let evidence = combined(dummy.evidence, m.evidence);
                if evidence >= self.config.detection_accept {
                    Again::Confirmed((Some(x.clone()), evidence))
                } else {
                    Again::Weakly(evidence)
                }
            }
            DummyInput::Detected { class, features } => {
                let alike = |u: &Unknown| {
                    (u.class == *class || self.kb.is_a(std::slice::from_ref(&u.class), class))
                        && (features.is_empty()
                            || u.features.is_empty()
                            || matching::sim(&u.features, features) >= threshold)
                };
                match frame.unknown.iter().position(alike) {
                    Some(p) => {
                        frame.unknown.remove(p);
                        Again::Confirmed((None, 1.0))
                    }
                    None => Again::Not,
                }
            }
            DummyInput::Features(_) => Again::Not,
        }
    }

    /// Merge: the individual (or, for an unknown object, the dummy itself)
    /// joins the BoP as a confirmed input, and where it was seen becomes an
    /// inferred `near` relation with the wASN's mean weight for `near`.
    fn merge(
        &mut self,
        ep: &mut Episode,
        i: usize,
        (individual, sim): Confirmation,
        time: &str,
    ) -> Result<Grounding, EngineError> {
        let dummy = ep.dummies[i].clone();
        let known = match &individual {
            Some(x) => self.add_node(ep, x)?,
            None => None,
        };
        // An anonymous feature set, or an individual the KB does not know:
        // the dummy itself becomes the new object.
        let target = match known {
            Some(id) => id,
            None => {
                ep.bop.node_mut(dummy.node).dummy = false;
                dummy.node
            }
        };
        ep.bop.node_mut(dummy.input_node).removed = true;
        if known.is_some() {
            ep.bop.node_mut(dummy.node).removed = true;
        }
        // Where it was seen: the robot's place, else the winner the dummy
        // was linked to.
        let anchor = ep.location.or(dummy.winner).filter(|&a| a != target);
        // The robot policy infers only what the wASN does not record yet:
        // one reifier per confirmed relation, not one per episode.
        let known = |a: NodeId| {
            ep.bop
                .edges_of(target)
                .any(|(e, o)| o == a && e.predicate == omrkf::NEAR && e.kind != EdgeKind::Grounding)
        };
        let robot = self.config.policy == super::Policy::Robot;
        if let Some(a) = anchor.filter(|&a| !(robot && known(a))) {
            self.infer_near(ep, target, a, time)?;
        }
        let label = dummy.input.describe();
        mark_input(ep, &label, target, sim);
        let merged = ep.bop.node(target).iri.clone();
        let d = &mut ep.dummies[i];
        d.status = DummyStatus::Merged;
        d.merged_with = Some(merged.clone());
        Ok(Grounding {
            input: label,
            matched: Some(merged),
            sim,
            via: Via::Confirmed,
            growth: 0,
        })
    }
}

impl Engine<'_> {
    /// Infers `x near place` (Section V.A) with the wASN's mean weight for
    /// `near`: an edge of the BoP now, a reified statement of the wASN at
    /// the outcome.
    pub(super) fn infer_near(
        &mut self,
        ep: &mut Episode,
        x: NodeId,
        place: NodeId,
        time: &str,
    ) -> Result<(), EngineError> {
        let predicate = omrkf::NEAR.into_owned();
        let weight = self.kb.mean_weight(&predicate)?;
        ep.bop.insert_edge(Edge {
            from: x,
            to: place,
            predicate: predicate.clone(),
            weight,
            kind: EdgeKind::Inferred,
        });
        ep.inferred.push(Inferred {
            triple: Triple::new(
                ep.bop.node(x).iri.clone(),
                predicate,
                ep.bop.node(place).iri.clone(),
            ),
            weight,
            time: time.to_owned(),
        });
        Ok(())
    }

    /// Sightings (robot policy): an individual perceived twice at a place
    /// the wASN does not record it at has been moved there; where it was
    /// seen becomes an inferred `near`, so a later search for it looks
    /// there (docs/algorithm.md, "Sightings"). Twice, because one report
    /// may be a false positive.
    pub(super) fn record_sighting(
        &mut self,
        ep: &mut Episode,
        x: NodeId,
        time: &str,
    ) -> Result<(), EngineError> {
        let Some(at) = ep.location else {
            return Ok(());
        };
        if x == at || ep.bop.node(x).class == NodeClass::Space {
            return Ok(());
        }
        // Where it is now, for the outcome's learning (acquisition.rs).
        ep.seen_at.insert(x, at);
        if super::feasibility::recorded_at(ep, x, at) {
            return Ok(());
        }
        let seen = ep.sightings.entry((x, at)).or_insert(0);
        *seen += 1;
        if *seen == 2 {
            self.infer_near(ep, x, at, time)?;
        }
        Ok(())
    }
}

/// Whether the re-observation shows a dummy's input again; what matched is
/// removed from the observation.
fn confirmation(
    input: &DummyInput,
    named: &mut Vec<NamedNode>,
    features: &mut Vec<FeatureSet>,
    threshold: f64,
) -> Option<Confirmation> {
    match input {
        DummyInput::Named(x) => named.iter().position(|n| n == x).map(|p| {
            named.remove(p);
            (Some(x.clone()), 1.0)
        }),
        DummyInput::Features(f) => {
            let models = vec![vec![f.clone()]];
            features
                .iter()
                .position(|g| matching::best_match(&g.elements, &models, threshold).is_some())
                .map(|p| {
                    let g = features.remove(p);
                    (None, matching::sim(&g.elements, f))
                })
        }
        DummyInput::Detected { .. } => None,
    }
}

/// A dummy not confirmed: it and its input leave the BoP.
fn retract(ep: &mut Episode, i: usize) -> Grounding {
    let d = &mut ep.dummies[i];
    d.status = DummyStatus::Retracted;
    let (node, input_node, label) = (d.node, d.input_node, d.input.describe());
    ep.bop.node_mut(node).removed = true;
    ep.bop.node_mut(input_node).removed = true;
    Grounding::unmatched(label, Via::Retracted, 0)
}

/// The strongest epistemic action among `actions` (ties to the smaller
/// IRI), `recognizeObject` when there is none.
fn strongest_epistemic(actions: &[CoupledAction]) -> NamedNode {
    actions
        .iter()
        .filter(|a| a.epistemic)
        .max_by(|a, b| {
            a.weight
                .get()
                .total_cmp(&b.weight.get())
                .then_with(|| b.action.as_str().cmp(a.action.as_str()))
        })
        .map_or_else(
            || omrkf::RECOGNIZE_OBJECT.into_owned(),
            |a| a.action.clone(),
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn action(iri: &str, weight: f64, epistemic: bool) -> CoupledAction {
        CoupledAction {
            action: NamedNode::new_unchecked(iri),
            weight: Weight::new(weight).expect("in range"),
            epistemic,
        }
    }

    #[test]
    fn a_dummy_takes_the_strongest_epistemic_action() {
        let actions = [
            action("http://a/goto", 0.9, false),
            action("http://a/look", 0.6, true),
            action("http://a/check", 0.6, true),
            action("http://a/weak", 0.2, true),
        ];
        // Equal weights: the smaller IRI; ontic actions never.
        assert_eq!(strongest_epistemic(&actions).as_str(), "http://a/check");
        assert_eq!(strongest_epistemic(&actions[..1]), omrkf::RECOGNIZE_OBJECT);
    }

    #[test]
    fn a_named_input_seen_again_confirms_and_is_consumed() {
        let x = NamedNode::new_unchecked("http://a/x");
        let mut named = vec![NamedNode::new_unchecked("http://a/y"), x.clone()];
        let mut features = Vec::new();
        let c = confirmation(
            &DummyInput::Named(x.clone()),
            &mut named,
            &mut features,
            0.75,
        );
        assert_eq!(c, Some((Some(x.clone()), 1.0)));
        assert_eq!(named.len(), 1);
        assert_eq!(
            confirmation(&DummyInput::Named(x), &mut named, &mut features, 0.75),
            None
        );
    }

    #[test]
    fn a_feature_set_confirms_by_sim_above_the_threshold() {
        let f: Vec<String> = ["white", "carton", "milk"].map(String::from).to_vec();
        let mut named = Vec::new();
        let mut features = vec![
            FeatureSet {
                elements: vec!["red".into()],
            },
            FeatureSet {
                elements: f.clone(),
            },
        ];
        let c = confirmation(
            &DummyInput::Features(f.clone()),
            &mut named,
            &mut features,
            0.75,
        );
        assert_eq!(c, Some((None, 1.0)));
        assert_eq!(features.len(), 1);
        assert_eq!(
            confirmation(&DummyInput::Features(f), &mut named, &mut features, 0.75),
            None
        );
    }
}

#[cfg(test)]
mod resolution {
    use super::super::fixture::{self, iri};
    use super::super::{DummyStatus, Via};
    use crate::vocab::omrkf;
    use oxigraph::model::Triple;

    #[test]
    fn a_far_input_gets_a_dummy_and_its_check_is_recommended() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        let (mut ep, _) = fixture::start(&mut engine, "Mug_2", "Spot_1", &[]);
        let obs = fixture::observation("Spot_1", &["Tin_4"]);
        let step = engine
            .observe(&mut ep, &obs, "2026-01-01T00:00:01Z", None)
            .expect("valid");
        assert_eq!(ep.dummies.len(), 1);
        assert_eq!(ep.dummies[0].status, DummyStatus::Pending);
        // The Object class's strongest epistemic coupling, on what was sensed.
        let rec = step.recommendation.expect("searching");
        assert_eq!(rec.action, omrkf::RECOGNIZE_OBJECT);
        assert_eq!(rec.target, iri("Tin_4"));
        // eq. (6): linked to the input and to the previous winner.
        let d = ep.dummies[0].node;
        let links = ep.bop.edges_of(d).count();
        assert_eq!(links, 1 + usize::from(ep.dummies[0].winner.is_some()));
    }

    #[test]
    fn a_dummy_seen_again_merges_and_infers_where_it_was_seen() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        let (mut ep, _) = fixture::start(&mut engine, "Mug_2", "Spot_1", &[]);
        let obs = fixture::observation("Spot_1", &["Tin_4"]);
        engine.observe(&mut ep, &obs, "t1", None).expect("valid");
        let step = engine.observe(&mut ep, &obs, "t2", None).expect("valid");
        assert_eq!(step.explanation.grounding[0].via, Via::Confirmed);
        assert_eq!(ep.dummies[0].status, DummyStatus::Merged);
        assert_eq!(ep.dummies[0].merged_with, Some(iri("Tin_4")));
        assert!(ep.bop.node(ep.dummies[0].node).removed);
        let near = omrkf::NEAR.into_owned();
        assert_eq!(
            ep.inferred[0].triple,
            Triple::new(iri("Tin_4"), near.clone(), iri("Spot_1"))
        );
        assert_eq!(
            ep.inferred[0].weight,
            store.mean_weight(&near).expect("a mean")
        );
    }

    #[test]
    fn a_dummy_not_seen_again_is_retracted() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        let (mut ep, _) = fixture::start(&mut engine, "Mug_2", "Spot_1", &[]);
        let seen = fixture::observation("Spot_1", &["Tin_4"]);
        engine.observe(&mut ep, &seen, "t1", None).expect("valid");
        let gone = fixture::observation("Spot_1", &[]);
        let step = engine.observe(&mut ep, &gone, "t2", None).expect("valid");
        assert_eq!(step.explanation.grounding[0].via, Via::Retracted);
        assert_eq!(ep.dummies[0].status, DummyStatus::Retracted);
        assert!(ep.bop.node(ep.dummies[0].node).removed);
        assert!(ep.bop.node(ep.dummies[0].input_node).removed);
        assert!(ep.inferred.is_empty());
    }

    #[test]
    fn without_dummies_a_far_input_is_taken_at_face_value() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |c| c.dummies = false);
        let (mut ep, _) = fixture::start(&mut engine, "Mug_2", "Spot_1", &[]);
        let obs = fixture::observation("Spot_1", &["Tin_4"]);
        let step = engine.observe(&mut ep, &obs, "t1", None).expect("valid");
        assert_eq!(step.explanation.grounding[0].via, Via::Accepted);
        assert!(ep.dummies.is_empty());
    }
}
