//! Selection (Section IV.B): activation over the BoP (eq. 9), the COS
//! winner-take-all (eq. 10) on the link score, and the Action-class
//! winner-take-all over the winner's actions (eq. 11).

use super::Engine;
use super::episode::Episode;
use super::explanation::Scored;
use crate::algo::activation::{self, Csr, Source};
use crate::bop::{EdgeKind, NodeId};
use oxigraph::model::NamedNode;

/// The activations of one cycle.
pub(super) struct Activations {
    /// Each node's output after the last wave (eq. 9's output rule): A_j of
    /// eq. (11) and, on failure, of eq. (12).
    pub(super) output: Vec<f32>,
    /// The link score the COS winner-take-all compares.
    pub(super) score: Vec<f32>,
}

/// The clamped sources: the goal, the subgoals, the robot's place and the
/// current input nodes, all at output 1.
fn sources(ep: &Episode) -> Vec<Source> {
    let clamp = |node| Source { node, output: 1.0 };
    let mut sources = vec![clamp(ep.goal_id)];
    sources.extend(ep.subgoals.iter().map(|&s| clamp(s)));
    sources.extend(ep.location.map(clamp));
    sources.extend(ep.current_inputs.iter().map(|&i| clamp(i)));
    sources
}

impl Engine<'_> {
    /// Activation from the clamped sources ([`activation::spread`]), then
    /// the link score: the product
    /// of the activation spread from the goal side (goal and subgoals) and
    /// from the input side (place and inputs). A plain sum lets everything
    /// near the robot outshine the nodes that lead to the goal
    /// (`docs/algorithm.md`). A clamped node's own full activation counts on
    /// its side: a subgoal stays the way to the goal, and a perceived node
    /// beats one merely near the robot.
    pub(super) fn activate(&mut self, ep: &Episode, csr: &Csr) -> Activations {
        let params = self.config.activation;
        let sources = sources(ep);
        activation::spread(csr, &sources, params, &mut self.scratch);
        let output = self.scratch.output().to_vec();
        let goal_side: Vec<Source> = sources
            .iter()
            .copied()
            .filter(|s| s.node == ep.goal_id || ep.subgoals.contains(&s.node))
            .collect();
        let input_side: Vec<Source> = sources
            .iter()
            .copied()
            .filter(|s| Some(s.node) == ep.location || ep.current_inputs.contains(&s.node))
            .collect();
        let mut from_goal = activation::spread(csr, &goal_side, params, &mut self.scratch).to_vec();
        for &s in &ep.subgoals {
            from_goal[s as usize] += 1.0;
        }
        // Robot policy: when nothing links the robot's side to the goal's
        // (an input far from where it is recorded can lead the chain
        // astray), the goal's side alone ranks the candidates rather than
        // the search giving up where it starts.
        let linked = |score: &[f32]| score.iter().any(|&x| x > 0.0);
        if input_side.is_empty() {
            return Activations {
                output,
                score: from_goal,
            };
        }
        let mut from_inputs =
            activation::spread(csr, &input_side, params, &mut self.scratch).to_vec();
        for &i in &ep.current_inputs {
            for (e, matched) in ep.bop.edges_of(i) {
                if e.kind == EdgeKind::Grounding {
                    from_inputs[matched as usize] += e.weight.get() as f32;
                }
            }
        }
        let score: Vec<f32> = from_goal
            .iter()
            .zip(&from_inputs)
            .map(|(g, i)| g * i)
            .collect();
        if self.config.policy == super::Policy::Robot && !linked(&score) {
            return Activations {
                output,
                score: from_goal,
            };
        }
        Activations { output, score }
    }

    /// eq. (11): the Action-class activation of the winner's actions, with
    /// the winner at full activation. An action gets the winner's coupling
    /// weight plus, for every BoP edge of the winner through a relation
    /// coupled with that action, the edge weight times the other end's
    /// output. Actions already carried out on the winner are left out, and
    /// on the goal only the goal action counts. Best first; ties by IRI.
    pub(super) fn action_activation(
        &self,
        ep: &Episode,
        winner: NodeId,
        output: &[f32],
    ) -> Vec<(NamedNode, f32)> {
        let node = ep.bop.node(winner);
        let mut scores: Vec<(NamedNode, f32)> = node
            .actions
            .iter()
            .filter(|a| !ep.done.contains(&(winner, a.action.clone())))
            .filter(|a| winner != ep.goal_id || a.action == ep.goal_action)
            .map(|a| {
                let mut s = a.weight.get() as f32;
                for (e, other) in ep.bop.edges_of(winner) {
                    if (e.kind.in_store() || e.kind == EdgeKind::Inferred)
                        && self.kb.schema.coupled_action(&e.predicate) == Some(&a.action)
                    {
                        // A node added after the activation (a place a goto resolved
                        // to) has none yet.
                        s += e.weight.get() as f32
                            * output.get(other as usize).copied().unwrap_or(0.0);
                    }
                }
                (a.action.clone(), s)
            })
            .collect();
        scores.sort_by(|a, b| {
            b.1.total_cmp(&a.1)
                .then_with(|| a.0.as_str().cmp(b.0.as_str()))
        });
        scores
    }
}

/// Whether a node is a candidate of the COS winner-take-all ([`winner`]): a live COS
/// node with an action not yet carried out on it, other than the robot's
/// place (and what contains it), and other than the goal unless the goal
/// action is ontic.
pub(super) fn is_candidate(ep: &Episode, id: NodeId, containers: &[NodeId]) -> bool {
    let n = ep.bop.node(id);
    let where_robot_is = ep.location == Some(id) || containers.contains(&id);
    if !n.class.is_cos() || n.removed || n.dummy || where_robot_is {
        return false;
    }
    if id == ep.goal_id {
        return ep.goal_ontic && !ep.done.contains(&(id, ep.goal_action.clone()));
    }
    n.actions
        .iter()
        .any(|a| !ep.done.contains(&(id, a.action.clone())))
}

/// eq. (10): the candidate with the highest positive score; among equal
/// scores the first in `candidates` (the engine passes the BoP's IRI
/// order), none when no candidate scores above 0.
///
/// # Example
/// ```
/// use wasn::engine::winner;
/// assert_eq!(winner(&[0.1, 0.7, 0.7], [0, 2, 1]), Some(2));
/// assert_eq!(winner(&[0.0, 0.0], [0, 1]), None);
/// ```
#[must_use]
pub fn winner(score: &[f32], candidates: impl IntoIterator<Item = NodeId>) -> Option<NodeId> {
    let mut best: Option<(NodeId, f32)> = None;
    for c in candidates {
        let a = score[c as usize];
        if a > 0.0 && best.is_none_or(|(_, b)| a > b) {
            best = Some((c, a));
        }
    }
    best.map(|(c, _)| c)
}

/// The five strongest COS link scores, for the explanation.
pub(super) fn top(ep: &Episode, order: &[NodeId], score: &[f32]) -> Vec<Scored> {
    let mut top: Vec<Scored> = order
        .iter()
        .filter(|&&id| ep.bop.node(id).class.is_cos() && !ep.bop.node(id).dummy)
        .map(|&id| Scored {
            node: ep.bop.node(id).iri.clone(),
            activation: score[id as usize],
        })
        .collect();
    top.sort_by(|a, b| b.activation.total_cmp(&a.activation));
    top.truncate(5);
    top
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_winner_is_the_first_best_positive_candidate() {
        // Ties go to the first candidate: the caller passes IRI order.
        assert_eq!(winner(&[0.1, 0.7, 0.7], [0, 2, 1]), Some(2));
        assert_eq!(winner(&[0.1, 0.7, 0.7], [1, 2]), Some(1));
        // Only candidates count, and a zero score never wins.
        assert_eq!(winner(&[0.9, 0.2, 0.0], [1, 2]), Some(1));
        assert_eq!(winner(&[0.0, 0.0], [0, 1]), None);
        assert_eq!(winner(&[0.5], []), None);
    }
}

#[cfg(test)]
mod rules {
    use super::super::fixture::{self, iri};
    use super::super::{Engine, Goal};
    use super::is_candidate;
    use crate::vocab::omrkf;
    use oxigraph::model::NamedNode;

    #[test]
    fn the_robots_place_and_its_room_are_never_candidates() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        let (ep, step) = fixture::start(&mut engine, "Mug_3", "Spot_1", &[]);
        let at = ep.bop.id(&iri("Spot_1")).expect("in the BoP");
        let room = ep.bop.id(&iri("Zone_1")).expect("in the BoP");
        let containers = ep.bop.containers(at);
        assert_eq!(containers, vec![room]);
        assert!(!is_candidate(&ep, at, &containers));
        assert!(!is_candidate(&ep, room, &containers));
        let next = ep.bop.id(&iri("Spot_2")).expect("in the BoP");
        assert!(is_candidate(&ep, next, &containers));
        let rec = step.recommendation.expect("searching");
        assert!(rec.target != iri("Spot_1") && rec.target != iri("Zone_1"));
    }

    #[test]
    fn the_goal_is_a_candidate_only_for_an_ontic_goal_action() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        // findObject is epistemic: the goal is reached by perceiving it.
        let (ep, _) = fixture::start(&mut engine, "Mug_2", "Spot_1", &[]);
        assert!(!is_candidate(&ep, ep.goal_id, &[]));
        // goto is ontic: the goal place is itself the thing to act on.
        let goal = Goal {
            target: iri("Spot_3"),
            action: Some(omrkf::GOTO.into_owned()),
        };
        let obs = fixture::observation("Spot_1", &[]);
        let id = NamedNode::new_unchecked("urn:wasn:episode:ontic");
        let (mut ep, _) = engine
            .start(id, &goal, &obs, "2026-01-01T00:00:00Z", None)
            .expect("a valid goal");
        assert!(is_candidate(&ep, ep.goal_id, &[]));
        ep.done.insert((ep.goal_id, omrkf::GOTO.into_owned()));
        assert!(!is_candidate(&ep, ep.goal_id, &[]));
    }

    #[test]
    fn actions_carried_out_are_not_offered_again() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        let (mut ep, _) = fixture::start(&mut engine, "Mug_3", "Spot_1", &[]);
        let node = ep.bop.id(&iri("Spot_2")).expect("in the BoP");
        let output = vec![0.0; ep.bop.nodes().count()];
        let offered = |engine: &Engine<'_>, ep: &super::Episode| -> Vec<String> {
            let scores = engine.action_activation(ep, node, &output);
            scores.iter().map(|(a, _)| a.as_str().to_owned()).collect()
        };
        assert_eq!(
            offered(&engine, &ep),
            [omrkf::GOTO.as_str(), omrkf::LOCALIZE.as_str()]
        );
        ep.done.insert((node, omrkf::GOTO.into_owned()));
        assert_eq!(offered(&engine, &ep), [omrkf::LOCALIZE.as_str()]);
        assert!(is_candidate(&ep, node, &[]));
        ep.done.insert((node, omrkf::LOCALIZE.into_owned()));
        assert!(!is_candidate(&ep, node, &[]));
    }

    #[test]
    fn eq_11_adds_each_coupled_relation_weighted_by_the_other_ends_output() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        let (ep, _) = fixture::start(&mut engine, "Mug_3", "Spot_1", &[]);
        let node = ep.bop.id(&iri("Spot_2")).expect("in the BoP");
        let n = ep.bop.nodes().count();
        let score = |output: &[f32], action: oxigraph::model::NamedNodeRef<'_>| {
            let scores = engine.action_activation(&ep, node, output);
            scores.iter().find(|(a, _)| *a == action).map(|(_, s)| *s)
        };
        // No activation: the class couplings of Space (goto 0.7, localize 0.4).
        assert_eq!(score(&vec![0.0; n], omrkf::GOTO), Some(0.7));
        assert_eq!(score(&vec![0.0; n], omrkf::LOCALIZE), Some(0.4));
        // Every other end at output 1: goto gains the weight of each of
        // Spot_2's relations coupled with goto (connectedTo, near) that the
        // BoP holds; nothing is coupled with localize.
        let goto_relations = [
            ("Spot_1", 0.8),
            ("Spot_3", 0.8),
            ("Shelf_2", 0.8),
            ("Mug_2", 0.7),
        ];
        let expected: f32 = 0.7
            + goto_relations
                .iter()
                .filter(|(other, _)| ep.bop.id(&iri(other)).is_some())
                .map(|(_, w)| *w as f32)
                .sum::<f32>();
        let goto = score(&vec![1.0; n], omrkf::GOTO).expect("offered");
        assert!((goto - expected).abs() < 1e-6, "{goto} != {expected}");
        assert!(
            expected > 0.7 + 1.5,
            "the fixture puts several relations in the BoP"
        );
        assert_eq!(score(&vec![1.0; n], omrkf::LOCALIZE), Some(0.4));
    }
}
