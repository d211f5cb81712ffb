//! The choice of a cycle (Section IV.B): a dummy made in this cycle, or
//! the two winner-take-alls — as the paper publishes them, or as a robot
//! can carry them out (only feasible actions, searched places left out).

use super::episode::{DummyInput, Episode};
use super::explanation::{
    Alternative, Explanation, Grounding, Recommendation, Scored, Step, ended,
};
use super::feasibility::{self, Blocked};
use super::selection::{self, Activations};
use super::{Engine, EngineError, Policy, Status};
use crate::bop::NodeId;
use oxigraph::model::NamedNode;

/// What the explanation says beyond the choice: why the alternatives
/// lost, and how many actions the preconditions refused.
#[derive(Default)]
pub(super) struct Explained {
    alternatives: Vec<Alternative>,
    refused: usize,
}

impl Engine<'_> {
    /// Selection: activation, then a dummy made in this cycle wins (acting
    /// on a percept that may be false is the failure the paper's dummy
    /// nodes exist to prevent); otherwise the two winner-take-alls.
    pub(super) fn select(
        &mut self,
        ep: &mut Episode,
        new_dummy: Option<NodeId>,
        grounding: Vec<Grounding>,
        cover: bool,
    ) -> Result<Step, EngineError> {
        // What contains the robot's place (its room) links everything in it
        // to everything else: it says nothing about direction, so it does
        // not carry activation (docs/algorithm.md).
        let containers: Vec<NodeId> = ep
            .location
            .map(|l| ep.bop.containers(l))
            .unwrap_or_default();
        let muted = self.muted(ep, &containers);
        let csr = ep.bop.csr(&muted);
        let act = self.activate(ep, &csr);
        ep.last_output.clone_from(&act.output);
        let order = ep.bop.live_by_iri();
        let top = selection::top(ep, &order, &act.score);
        let mut explained = Explained::default();
        let choice = match (new_dummy, self.config.policy) {
            (Some(d), Policy::Paper) => self.dummy_choice(ep, d),
            (_, Policy::Robot) => {
                let goal_place = match self.config.travel {
                    super::Travel::Direct => self.goal_place(ep)?,
                    super::Travel::Subgoal => None,
                };
                let search =
                    self.robot_search(ep, &act, &order, &containers, goal_place, &mut explained)?;
                let weak = search.as_ref().and_then(|c| self.weak_lead(ep, &act, c));
                // Once the record's places are searched, the robot's own
                // sightings and the goal's classes' habits outrank the
                // activation's leads around them.
                let yields = self.config.search == super::Search::Coverage
                    && weak.is_none()
                    && search.as_ref().is_some_and(|c| self.lead_yields(ep, c))
                    && self.named_place_left(ep)?;
                // At a place where the wASN records the goal, what is seen
                // there is looked behind before a lead leads away.
                let stay = self.config.search == super::Search::Coverage
                    && search
                        .as_ref()
                        .is_some_and(|c| c.action == crate::vocab::omrkf::GOTO)
                    && ep
                        .location
                        .is_some_and(|l| feasibility::recorded_at(ep, ep.goal_id, l));
                let search = if cover && (search.is_none() || weak.is_some()) {
                    self.coverage_choice(ep, &containers, true)?
                } else if stay {
                    match self.coverage_choice(ep, &containers, false)? {
                        Some(c) => Some(c),
                        None if yields => self.coverage_choice(ep, &containers, true)?,
                        None => search,
                    }
                } else if let Some(reason) = weak {
                    return Ok(ended(ep, Status::GaveUp, grounding, reason));
                } else if yields {
                    self.coverage_choice(ep, &containers, true)?
                } else {
                    search
                };
                match (new_dummy, search) {
                    (Some(d), Some(c)) if !check_later(ep, d, &c) => self.dummy_choice(ep, d),
                    (Some(d), None) => self.dummy_choice(ep, d),
                    (_, Some(c)) => c,
                    (None, None) => {
                        let reason = if cover {
                            "every place reachable from the robot's is searched"
                        } else {
                            "no node of the BoP linked to the goal has an action the robot can carry out"
                        };
                        return Ok(ended(ep, Status::GaveUp, grounding, reason.into()));
                    }
                }
            }
            (None, Policy::Paper) => {
                let candidates = order
                    .iter()
                    .copied()
                    .filter(|&id| selection::is_candidate(ep, id, &containers));
                let Some(winner) = selection::winner(&act.score, candidates) else {
                    let reason =
                        "no node of the BoP is linked to the goal with an action left to try";
                    return Ok(ended(ep, Status::GaveUp, grounding, reason.into()));
                };
                let scores = self.action_activation(ep, winner, &act.output);
                let Some(best) = scores.first().cloned() else {
                    let reason = "the winner has no action left".into();
                    return Ok(ended(ep, Status::GaveUp, grounding, reason));
                };
                let reason = format!(
                    "{} wins the COS activation ({:.3}) and {} its actions ({:.3})",
                    ep.bop.node(winner).iri,
                    act.score[winner as usize],
                    best.0,
                    best.1
                );
                Choice {
                    winner,
                    target_id: winner,
                    target: ep.bop.node(winner).iri.clone(),
                    action: best.0,
                    scores: scores
                        .into_iter()
                        .map(|(node, activation)| Scored { node, activation })
                        .collect(),
                    reason,
                }
            }
        };
        self.recommend(ep, choice, top, grounding, explained)
    }

    /// Why the robot policy gives up on `c`: its COS activation is below
    /// `give_up_below` of the episode's first lead's, so the search has
    /// nothing left that the knowledge points at strongly.
    fn weak_lead(&self, ep: &mut Episode, act: &Activations, c: &Choice) -> Option<String> {
        let score = act.score[c.winner as usize];
        let first = *ep.first_lead.get_or_insert(score);
        let limit = self.config.give_up_below as f32 * first;
        // Only travel: a look where the robot stands costs little.
        (score < limit && c.action == crate::vocab::omrkf::GOTO).then(|| {
            format!(
                "the strongest lead, {} ({score:.3}), is below {} of the first lead's activation ({first:.3})",
                ep.bop.node(c.winner).iri,
                self.config.give_up_below
            )
        })
    }

    /// Whether the lead `c` is a goto and every place where the wASN
    /// records the goal was searched without it.
    fn lead_yields(&self, ep: &Episode, c: &Choice) -> bool {
        let places = feasibility::recorded_places(ep, ep.goal_id);
        c.action == crate::vocab::omrkf::GOTO
            && !places.is_empty()
            && places
                .iter()
                .all(|(p, _)| ep.exhausted.contains(p) || Some(*p) == ep.location)
    }

    /// The robot policy's choice, with a goto to a container resolved to a
    /// place in it not searched yet; a container with none left counts as
    /// searched and the choice is made again without it.
    fn robot_search(
        &mut self,
        ep: &mut Episode,
        act: &Activations,
        order: &[NodeId],
        containers: &[NodeId],
        mut goal_place: Option<NodeId>,
        explained: &mut Explained,
    ) -> Result<Option<Choice>, EngineError> {
        loop {
            *explained = Explained::default();
            let Some(c) = self.robot_choice(ep, act, order, containers, goal_place, explained)
            else {
                return Ok(None);
            };
            match self.resolve_goto(ep, c)? {
                super::coverage::Resolved::To(c) => return Ok(Some(c)),
                super::coverage::Resolved::Searched(room) => {
                    if goal_place == Some(room) {
                        goal_place = None;
                    }
                    // Each round searches one more container: it ends.
                    if !ep.exhausted.insert(room) {
                        return Ok(None);
                    }
                }
            }
        }
    }

    /// The robot policy's choice: the candidates in score order (eq. 10,
    /// ties by IRI), each with its actions in eq. (11) order; the first
    /// feasible action wins, a look out of view becoming the goto that
    /// brings its target into view. Places searched without the goal are
    /// not candidates.
    fn robot_choice(
        &self,
        ep: &Episode,
        act: &Activations,
        order: &[NodeId],
        containers: &[NodeId],
        goal_place: Option<NodeId>,
        explained: &mut Explained,
    ) -> Option<Choice> {
        let mut candidates: Vec<NodeId> = order
            .iter()
            .copied()
            .filter(|&id| selection::is_candidate(ep, id, containers))
            .filter(|&id| act.score[id as usize] > 0.0)
            .collect();
        // Stable: equal scores keep the IRI order.
        candidates.sort_by(|a, b| act.score[*b as usize].total_cmp(&act.score[*a as usize]));
        let mut refused = Vec::new();
        let mut chosen: Option<Choice> = None;
        // At a place where the wASN records the goal, every look there comes
        // before a goto away (a hidden goal is seen only by looking around
        // what hides it).
        let at_recorded = ep
            .location
            .is_some_and(|l| feasibility::recorded_at(ep, ep.goal_id, l));
        let mut leave: Option<Choice> = None;
        for &c in &candidates {
            if chosen.is_some() {
                if explained.alternatives.len() < 3 {
                    explained
                        .alternatives
                        .push(Alternative::lower(ep, c, act.score[c as usize]));
                }
                continue;
            }
            if ep.exhausted.contains(&c) {
                refused.push((ep.bop.node(c).iri.clone(), None, Blocked::Exhausted));
                continue;
            }
            let scores = self.action_activation(ep, c, &act.output);
            let mut why = Vec::new();
            let found = self.feasible(ep, c, &scores, containers, &mut why);
            refused.extend(why.into_iter().map(|(n, a, b)| (n, Some(a), b)));
            if let Some(f) = found {
                let f = match self.config.travel {
                    super::Travel::Direct => direct(ep, f, containers, goal_place),
                    super::Travel::Subgoal => f,
                };
                let choice = self.robot_reason(ep, c, act, f, scores);
                let cap = self.config.looks_per_place;
                if cap > 0 && ep.looks_here >= cap && choice.action != crate::vocab::omrkf::GOTO {
                    let iri = ep.bop.node(c).iri.clone();
                    refused.push((iri, Some(choice.action), Blocked::Exhausted));
                    continue;
                }
                if at_recorded && choice.action == crate::vocab::omrkf::GOTO {
                    leave.get_or_insert(choice);
                } else if leave.is_none() || beside_the_goal(ep, c) {
                    chosen = Some(choice);
                }
            }
        }
        let chosen = chosen.or(leave);
        explained.refused = refused.len();
        for (node, action, why) in refused.into_iter().take(3) {
            explained
                .alternatives
                .insert(0, Alternative::blocked(node, action, why));
        }
        explained.alternatives.truncate(3);
        chosen
    }

    fn robot_reason(
        &self,
        ep: &Episode,
        winner: NodeId,
        act: &Activations,
        f: feasibility::Feasible,
        scores: Vec<(NamedNode, f32)>,
    ) -> Choice {
        let w = &ep.bop.node(winner).iri;
        let mut reason = format!(
            "{w} wins the COS activation ({:.3}) and {} is the best of its actions the robot can carry out",
            act.score[winner as usize], f.action
        );
        if let Some(look) = &f.for_look {
            reason = format!(
                "{w} wins the COS activation ({:.3}) and {look} its actions, but it is not in view: {} {} brings it into view",
                act.score[winner as usize],
                f.action,
                ep.bop.node(f.target).iri
            );
        }
        Choice {
            winner,
            target_id: f.target,
            target: ep.bop.node(f.target).iri.clone(),
            action: f.action,
            scores: feasibility::scored(scores),
            reason,
        }
    }

    /// The choice when a dummy was made in this cycle: its epistemic action
    /// on what was sensed (the named individual, or the dummy standing for
    /// an anonymous feature set).
    fn dummy_choice(&self, ep: &Episode, d: NodeId) -> Choice {
        let dummy = ep.dummies.iter().find(|x| x.node == d).expect("just made");
        let target = match &dummy.input {
            DummyInput::Named(x) => x.clone(),
            DummyInput::Features(_) | DummyInput::Detected { .. } => ep.bop.node(d).iri.clone(),
        };
        let reason = if dummy.input == DummyInput::Named(ep.goal.clone())
            && self.config.policy == Policy::Robot
        {
            format!(
                "the goal {} is reported: a dummy node asks for {} before it is declared (verified sighting)",
                ep.goal, dummy.action
            )
        } else {
            format!(
                "{} matched nothing in the BoP or within {} growth steps: a dummy node couples it with the epistemic action {}",
                dummy.input.describe(),
                self.config.growth_limit,
                dummy.action
            )
        };
        Choice {
            winner: d,
            target_id: d,
            target,
            action: dummy.action.clone(),
            scores: Vec::new(),
            reason,
        }
    }

    /// Records the choice: the winner becomes a subgoal (the recursion of
    /// IV.B) and the recommendation is given.
    fn recommend(
        &mut self,
        ep: &mut Episode,
        choice: Choice,
        top_activations: Vec<Scored>,
        grounding: Vec<Grounding>,
        explained: Explained,
    ) -> Result<Step, EngineError> {
        let winner = choice.winner;
        if !ep.bop.node(winner).dummy {
            if winner != ep.goal_id && !ep.subgoals.contains(&winner) {
                ep.subgoals.push(winner);
            }
            ep.last_winner = Some(winner);
        }
        let recommendation = Recommendation {
            epistemic: self.kb.epistemic(&choice.action)?,
            action: choice.action.clone(),
            target: choice.target,
        };
        if recommendation.epistemic && !ep.bop.node(winner).dummy {
            ep.looks_here += 1;
        }
        ep.last = Some((choice.target_id, choice.action));
        ep.recommendations.push(recommendation.clone());
        let mut explanation = Explanation::of(ep, choice.reason, grounding);
        explanation.top_activations = top_activations;
        explanation.action_activations = choice.scores;
        explanation.alternatives = explained.alternatives;
        explanation.refused = explained.refused;
        Ok(Step {
            status: Status::Searching,
            recommendation: Some(recommendation),
            explanation,
        })
    }
}

/// What a cycle chose.
pub(super) struct Choice {
    /// The COS winner (or the dummy), which becomes a subgoal.
    pub(super) winner: NodeId,
    /// What the action is on: the winner, or the place that brings it
    /// into view.
    pub(super) target_id: NodeId,
    pub(super) target: NamedNode,
    pub(super) action: NamedNode,
    pub(super) scores: Vec<Scored>,
    pub(super) reason: String,
}

impl Engine<'_> {
    /// The nodes that carry no activation this cycle: what contains the
    /// robot's place; under the robot policy, once the goal's recorded
    /// place is searched, not the goal's own room — a moved object is most
    /// often elsewhere in the same room.
    fn muted(&self, ep: &Episode, containers: &[NodeId]) -> Vec<NodeId> {
        if self.config.policy != Policy::Robot || !recorded_place_searched(ep) {
            return containers.to_vec();
        }
        let goal_rooms: Vec<NodeId> = ep
            .bop
            .edges_of(ep.goal_id)
            .flat_map(|(_, o)| ep.bop.containers(o))
            .collect();
        containers
            .iter()
            .copied()
            .filter(|c| !goal_rooms.contains(c))
            .collect()
    }
}

/// Travel goes where the chain leads (robot policy): a goto to a subgoal
/// place on the deliberation's chain becomes the goto to the chain's last
/// place not yet reached — the navigation stack plans the path between, and
/// stopping at every node on the way only perceives more false positives
/// (docs/algorithm.md, "Direct travel").
fn direct(
    ep: &Episode,
    f: feasibility::Feasible,
    containers: &[NodeId],
    goal_place: Option<NodeId>,
) -> feasibility::Feasible {
    let goto = crate::vocab::omrkf::GOTO;
    if f.action != goto || f.for_look.is_some() {
        return f;
    }
    // Where the wASN places the goal comes first: its look is what the
    // search is for.
    if let Some(p) = goal_place {
        return feasibility::Feasible { target: p, ..f };
    }
    if !ep.subgoals.contains(&f.target) {
        return f;
    }
    let reachable = |p: NodeId| {
        ep.bop.node(p).class == crate::model::NodeClass::Space
            && Some(p) != ep.location
            && !containers.contains(&p)
            && !ep.exhausted.contains(&p)
            && !ep.done.contains(&(p, goto.into_owned()))
    };
    match ep.subgoals.iter().rev().copied().find(|&p| reachable(p)) {
        Some(p) => feasibility::Feasible { target: p, ..f },
        None => f,
    }
}

/// Whether `x` is where the goal could hide at its recorded place: what
/// the goal rests on, what rests on that, or a thing the wASN relates to
/// the goal directly (`left`, `behind`, …).
fn beside_the_goal(ep: &Episode, x: NodeId) -> bool {
    let g = ep.goal_id;
    let rests = |a: NodeId, b: NodeId| {
        ep.bop.edges_of(a).any(|(e, o)| {
            o == b
                && e.from == a
                && (e.predicate == crate::vocab::omrkf::ON
                    || e.predicate == crate::vocab::omrkf::IN)
        })
    };
    let supports: Vec<NodeId> = ep
        .bop
        .edges_of(g)
        .filter(|(e, _)| e.from == g)
        .map(|(_, o)| o)
        .filter(|&o| rests(g, o))
        .collect();
    supports.contains(&x)
        || supports.iter().any(|&y| rests(x, y))
        || ep.bop.edges_of(x).any(|(e, o)| o == g && e.kind.in_store())
}

/// Whether a dummy's check can wait for the search's next action (robot
/// policy). The goal's cannot (a verified sighting). Another input's waits
/// while the search's next action is a look where the robot stands: it
/// costs what the check costs, and the observation after it confirms or
/// retracts the dummy all the same (eq. 5–6). Before the robot moves on,
/// the dummy is checked, as the paper does (Section V.A).
fn check_later(ep: &Episode, d: NodeId, next: &Choice) -> bool {
    let goal = DummyInput::Named(ep.goal.clone());
    let for_goal = ep.dummies.iter().any(|x| x.node == d && x.input == goal);
    // While the coverage search runs, where the robot goes next does not
    // rest on the report: its check waits for the next observation.
    !for_goal && (next.action != crate::vocab::omrkf::GOTO || ep.covering)
}

/// Whether a place the goal is recorded near (itself, or through what it
/// rests on) has been searched without it.
fn recorded_place_searched(ep: &Episode) -> bool {
    ep.bop.edges_of(ep.goal_id).any(|(_, o)| {
        ep.exhausted.contains(&o)
            || ep.bop.edges_of(o).any(|(e, p)| {
                e.from == o && e.predicate == crate::vocab::omrkf::NEAR && ep.exhausted.contains(&p)
            })
    })
}

#[cfg(test)]
mod tests;
