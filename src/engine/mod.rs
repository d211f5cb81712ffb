//! The three phases of the paper (Sections II and IV) as a state machine
//! over an [`Episode`]: [`Engine::start`] runs the initial deliberation
//! (`deliberation.rs`) and a first cycle, [`Engine::observe`] one
//! improvisation cycle (grounding, growth, dummy nodes, activation and the
//! two winner-take-alls: `grounding.rs`, `growth.rs`, `dummy.rs`,
//! `selection.rs`), and [`Engine::outcome`] the knowledge acquisition
//! (`acquisition.rs`, eq. 12).
//!
//! Architecture invariant: the engine is the only caller of store writes.
//! A call that writes (given the request to log) writes the episode graph,
//! and for an outcome the learning, in one transaction, and brings its own
//! caches up to date; a call that fails leaves the episode and the store
//! as they were. Every choice where the paper is vague is in
//! `docs/algorithm.md`.

mod acquisition;
mod choice;
mod config;
mod coverage;
mod deliberation;
mod detection;
mod dummy;
mod episode;
mod explanation;
mod feasibility;
#[cfg(test)]
mod fixture;
mod grounding;
mod growth;
mod kb_view;
mod record;
mod selection;
mod sharing;
mod sightings;
mod snapshot;
mod travel;

pub use config::{Config, ConfigError, Policy, Scope, Search, Travel};
pub use detection::{Detection, DetectionError, FrameTime, Hypothesis};
pub use episode::{
    Dummy, DummyInput, DummyStatus, Episode, Event, FeatureSet, Goal, Inferred, Observation, Status,
};
pub use explanation::{
    Acquisition, Alternative, DummyView, Explanation, Grounding, Lost, Recommendation, Scored,
    Step, Via, WeightChange,
};
pub use feasibility::Blocked;
pub use record::episode_quads;
pub use selection::winner;

use crate::algo::activation::Scratch;
use crate::bop::NodeId;
use crate::model::NodeClass;
use crate::store::{Store, StoreError};
use crate::vocab::omrkf;
use explanation::ended;
use kb_view::KbView;
use oxigraph::model::NamedNode;

/// Errors of the engine. A failed call leaves the episode as it was.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EngineError {
    /// The store failed or an IRI is unknown.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The goal target is not a Context, Object or Space individual.
    #[error(
        "<{0}> is not a context, object or space individual (give it an rdf:type under omrkf:COS)"
    )]
    NotCos(String),
    /// An IRI that must be an action is not one.
    #[error("<{0}> is not an omrkf:Action")]
    NotAction(String),
    /// The episode already has an outcome.
    #[error("the episode already has an outcome")]
    Finished,
    /// The episode ended; only an outcome is accepted.
    #[error("the episode has ended ({}); send its outcome", .0.name())]
    Ended(Status),
    /// A bad configuration value.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A detection that does not make sense, naming its field.
    #[error(transparent)]
    Detection(DetectionError),
}

/// How much of the store an engine has read (its caches' sizes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Reads {
    /// Nodes whose wASN neighbours were read.
    pub neighbour_lists: usize,
    /// Nodes in the whole-wASN snapshot, when one was built.
    pub snapshot_nodes: Option<usize>,
}

/// The engine: a store, what it has read of it, and the settings.
pub struct Engine<'s> {
    config: Config,
    kb: KbView<'s>,
    scratch: Scratch,
    frame_time: FrameTime,
}

impl<'s> Engine<'s> {
    /// An engine over `store`.
    ///
    /// # Errors
    /// On a bad configuration or storage failures.
    pub fn new(store: &'s Store, config: Config) -> Result<Self, EngineError> {
        Ok(Self {
            config: config.validate()?,
            kb: KbView::new(store)?,
            scratch: Scratch::default(),
            frame_time: FrameTime::default(),
        })
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// What the engine has read of the store so far.
    #[must_use]
    pub fn reads(&self) -> Reads {
        self.kb.reads()
    }

    /// The store.
    #[must_use]
    pub fn store(&self) -> &'s Store {
        self.kb.store
    }

    /// The robot's place must be a known COS individual; a recognised
    /// individual the KB does not know is an unmatched input (a false
    /// positive, or something new), not an error — but a known IRI that is
    /// no COS individual (a class, an action) is.
    fn validate_observation(&mut self, obs: &Observation) -> Result<(), EngineError> {
        if let Some(at) = &obs.at {
            self.kb.require_cos(at)?;
        }
        for o in &obs.objects {
            if self.kb.exists(o)? {
                self.kb.cos(o)?;
            }
        }
        self.check_detections(&obs.detections)
    }

    /// Starts an episode: initial deliberation (Section IV.A) over the whole
    /// wASN from the goal and the initial observation, then a first
    /// improvisation cycle. With `log` (the request as the episode graph
    /// logs it), the episode graph is written.
    ///
    /// # Errors
    /// Unknown IRIs, a goal that is not a COS individual, an action that is
    /// not an Action, storage failures.
    pub fn start(
        &mut self,
        iri: NamedNode,
        goal: &Goal,
        observation: &Observation,
        time: &str,
        log: Option<&str>,
    ) -> Result<(Episode, Step), EngineError> {
        // What other robots learnt since reaches this episode.
        self.kb.refresh()?;
        let goal_action = goal
            .action
            .clone()
            .unwrap_or_else(|| omrkf::FIND_OBJECT.into_owned());
        // What the first cycle reads of the goal and of the robot's view,
        // one batch each (on a server two round trips, not two per node).
        let mut first: Vec<NamedNode> = vec![goal.target.clone()];
        first.extend(observation.at.iter().cloned());
        first.extend(observation.objects.iter().cloned());
        self.kb.prefetch_neighbours(&first)?;
        first.push(goal_action.clone());
        self.kb.prefetch_named(&first)?;
        self.kb.require_cos(&goal.target)?;
        self.validate_observation(observation)?;
        if !self.kb.exists(&goal_action)? {
            self.kb.store.require(&goal_action)?;
        }
        if self.kb.info(&goal_action)?.class != NodeClass::Action {
            return Err(EngineError::NotAction(goal_action.as_str().to_owned()));
        }
        let goal_ontic = !self.kb.epistemic(&goal_action)?;
        let mut ep = Episode::new(iri, goal.target.clone(), goal_action, goal_ontic, time);
        ep.goal_classes = sightings::user_classes(&self.kb.info(&goal.target)?.types);
        let mut inputs: Vec<NamedNode> = observation.at.iter().cloned().collect();
        inputs.extend(observation.objects.iter().cloned());
        self.seed(&mut ep, &inputs)?;
        let step = self.cycle(&mut ep, observation, time)?;
        if let Some(request) = log {
            self.log_step(&mut ep, request, time)?;
        }
        Ok((ep, step))
    }

    /// One improvisation cycle on an observation (Section IV.B). With
    /// `log`, the episode graph is updated.
    ///
    /// # Errors
    /// Unknown IRIs, an ended episode, storage failures. On error the episode
    /// is unchanged.
    pub fn observe(
        &mut self,
        ep: &mut Episode,
        observation: &Observation,
        time: &str,
        log: Option<&str>,
    ) -> Result<Step, EngineError> {
        if ep.outcome.is_some() {
            return Err(EngineError::Finished);
        }
        if ep.status != Status::Searching {
            return Err(EngineError::Ended(ep.status));
        }
        // The facts of what is seen and not read yet, in one batch.
        let seen: Vec<NamedNode> = observation
            .at
            .iter()
            .chain(&observation.objects)
            .cloned()
            .collect();
        self.kb.prefetch_named(&seen)?;
        self.validate_observation(observation)?;
        // The log lags by one answer at most (`Config::answer_first`).
        self.flush(ep)?;
        let backup = ep.backup();
        let result = self.observe_inner(ep, observation, time).and_then(|step| {
            if let Some(request) = log {
                self.log_step(ep, request, time)?;
            }
            Ok(step)
        });
        if result.is_err() {
            ep.restore(backup);
        }
        result
    }

    fn observe_inner(
        &mut self,
        ep: &mut Episode,
        observation: &Observation,
        time: &str,
    ) -> Result<Step, EngineError> {
        self.share_in_cycle(ep)?;
        // The last recommendation is carried out, unless it was a goto whose
        // destination the robot has not reached yet.
        if let Some((target, action)) = ep.last.take() {
            // At the target, or at a place in it (a node of the room).
            let arrived = observation.at.as_ref().is_some_and(|at| {
                *at == ep.bop.node(target).iri
                    || ep
                        .bop
                        .id(at)
                        .is_some_and(|a| ep.bop.containers(a).contains(&target))
            });
            if action == omrkf::GOTO && !arrived {
                ep.last = Some((target, action));
            } else {
                // Direct travel has passed the chain's places on the way:
                // they are no longer the way to the goal (docs/algorithm.md).
                let direct = self.config.policy == Policy::Robot
                    && self.config.travel == Travel::Direct
                    && action == omrkf::GOTO;
                if direct {
                    let bop = &ep.bop;
                    ep.subgoals
                        .retain(|&s| bop.node(s).class != NodeClass::Space);
                }
                // A look around something covers what rests on it (the
                // executor's contract): those looks are done too.
                if self.config.policy == Policy::Robot && action == omrkf::LOOK_AROUND {
                    let covered: Vec<NodeId> = ep
                        .bop
                        .edges_of(target)
                        .filter(|(e, _)| {
                            e.to == target && (e.predicate == omrkf::ON || e.predicate == omrkf::IN)
                        })
                        .map(|(_, y)| y)
                        .collect();
                    for y in covered {
                        ep.done.insert((y, action.clone()));
                    }
                }
                ep.done.insert((target, action));
                ep.drop_subgoal(target);
            }
        }
        self.cycle(ep, observation, time)
    }

    /// Knowledge acquisition (Section IV.C): the weight updates of the
    /// episode's edges (`acquisition.rs`). With `log`, the weight changes, the relations inferred from
    /// merged dummies and the episode graph are written in one transaction,
    /// and the engine's caches follow.
    ///
    /// # Errors
    /// [`EngineError::Finished`] for a second outcome; storage failures
    /// (nothing is written then, and the episode is unchanged).
    pub fn outcome(
        &mut self,
        ep: &mut Episode,
        success: bool,
        time: &str,
        log: Option<&str>,
    ) -> Result<Acquisition, EngineError> {
        if ep.outcome.is_some() {
            return Err(EngineError::Finished);
        }
        // A success reported without the goal declared: found where the
        // robot last was.
        if success && ep.found_at.is_none() {
            ep.found_at = ep.location;
        }
        let (report, updates) =
            acquisition::weight_updates(ep, success, self.config.learning_rate, self.config.policy);
        ep.outcome = Some(success);
        if let Some(request) = log {
            let written = acquisition::quads(self.kb.store, ep, &updates, time, self.config.policy)
                .map_err(EngineError::from)
                .and_then(|(insert, remove)| {
                    let event = Event {
                        request: request.to_owned(),
                        time: time.to_owned(),
                    };
                    self.write_graph(ep, Some(event), insert, remove)
                });
            if let Err(e) = written {
                ep.outcome = None;
                return Err(e);
            }
            let inferred: Vec<_> = ep.inferred.iter().map(|i| i.triple.clone()).collect();
            self.kb.learned(&updates, &inferred);
        }
        Ok(report)
    }

    /// One improvisation cycle (Section IV.B): the robot's place, dummy
    /// resolution, grounding, the goal test, then selection.
    fn cycle(
        &mut self,
        ep: &mut Episode,
        observation: &Observation,
        time: &str,
    ) -> Result<Step, EngineError> {
        ep.current_inputs.clear();
        if let Some(at) = &observation.at {
            self.locate(ep, at)?;
        }
        let mut grounding = Vec::new();
        let mut frame = self.timed(|e| e.ground_detections(ep, &observation.detections))?;
        let mut named: Vec<NamedNode> = observation.objects.clone();
        named.extend(frame.strong.iter().map(|m| m.individual.clone()));
        let reported = named.clone();
        let mut features: Vec<FeatureSet> = observation.features.clone();
        let recheck = self.resolve_dummies(
            ep,
            &mut named,
            &mut features,
            &mut frame,
            &mut grounding,
            time,
        )?;
        // A sighting of the goal confirmed by a second look (robot policy).
        let confirmed = grounding
            .iter()
            .any(|g| g.via == Via::Confirmed && g.matched.as_ref() == Some(&ep.goal));
        let mut goal_seen = ep.goal_ontic && ep.location == Some(ep.goal_id);
        let mut new_dummies = Vec::new();
        if self.config.policy == Policy::Robot {
            // Everything recognised is evidence of where it is, checked or
            // not (the outcome writes it as a sighting, acquisition.rs).
            if let Some(at) = ep.location {
                for x in reported.iter().filter(|&x| *x != ep.goal) {
                    let evidence = frame.strong_of(x).map_or(1.0, |(e, _)| e);
                    ep.glimpsed.insert(x.clone(), (at, evidence));
                }
                for (x, share) in frame.shared.iter().filter(|(x, _)| *x != ep.goal) {
                    ep.glimpsed.entry(x.clone()).or_insert((at, *share));
                }
            }
        }
        for x in &named {
            let (evidence, label) = frame.strong_of(x).unwrap_or((1.0, x.as_str()));
            let label = label.to_owned();
            let g = self.ground_named(ep, x, evidence, label, time, &mut new_dummies)?;
            let seen = g.matched.as_ref().filter(|_| g.via != Via::Dummy);
            if let Some(id) = seen.and_then(|m| ep.bop.id(m)) {
                if self.config.policy == Policy::Robot && id != ep.goal_id {
                    self.record_sighting(ep, id, time)?;
                }
            }
            goal_seen |= g.matched.as_ref() == Some(&ep.goal) && g.via != Via::Dummy;
            grounding.push(g);
        }
        for f in &features {
            let g = self.ground_features(ep, &f.elements, time, &mut new_dummies)?;
            goal_seen |= g.matched.as_ref() == Some(&ep.goal);
            grounding.push(g);
        }
        self.timed(|e| e.ground_rest(ep, frame, &mut grounding, time, &mut new_dummies))?;
        let robot = self.config.policy == Policy::Robot;
        let threshold = self.config.match_threshold;
        let mut predicted = ep.location.is_some_and(|at| {
            feasibility::recorded_at(ep, ep.goal_id, at) && !lookalike_at(ep, at, threshold)
        });
        if goal_seen && predicted && robot && self.config.search == Search::Coverage {
            // The robot's own newer sightings place the goal elsewhere
            // more strongly than the record here: not what it predicts.
            predicted = !self.sighted_elsewhere(ep)?;
        }
        if goal_seen && robot && self.config.dummies && !ep.goal_ontic && !confirmed && !predicted {
            // Verified sightings: a look-alike or a confused recogniser
            // reports the goal too; where the wASN does not place the goal,
            // a dummy for it (eq. 5–6) asks for a second look before the
            // goal is declared.
            let class = self.kb.info(&ep.goal.clone())?.class;
            let input = DummyInput::Named(ep.goal.clone());
            self.make_dummy(ep, input, class, time, &mut new_dummies)?;
            goal_seen = false;
        }
        if goal_seen || confirmed {
            ep.found_at = ep.location;
            let reason = format!("the goal {} is perceived", ep.goal);
            return Ok(ended(ep, Status::GoalReached, grounding, reason));
        }
        let limit = self.config.iteration_limit;
        if ep.recommendations.len() >= limit {
            let reason = format!("the iteration threshold ({limit}) is reached");
            return Ok(ended(ep, Status::GaveUp, grounding, reason));
        }
        if robot {
            self.know_the_goals_places(ep)?;
        }
        // A dummy made in this cycle is checked first (the robot policy
        // lets another input's check wait for a look in view, choice.rs):
        // acting on a percept that may be false is what dummy nodes exist
        // to prevent.
        let check = new_dummies.last().copied().or(recheck);
        self.select_or_grow(ep, check, grounding)
    }

    /// Selection; under the robot policy, with nothing left to try, the
    /// search goes outward (a growth ring around the places of the BoP)
    /// before it gives up.
    fn select_or_grow(
        &mut self,
        ep: &mut Episode,
        check: Option<NodeId>,
        grounding: Vec<Grounding>,
    ) -> Result<Step, EngineError> {
        let robot = self.config.policy == Policy::Robot;
        let cover = robot && self.config.search == Search::Coverage;
        let mut step = self.select(ep, check, grounding.clone(), ep.covering)?;
        let mut rings = 0;
        while robot
            && !ep.covering
            && step.status == Status::GaveUp
            && rings < self.config.growth_limit
        {
            if !self.grow_outward(ep)? {
                break;
            }
            rings += 1;
            ep.status = Status::Searching;
            step = self.select(ep, None, grounding.clone(), false)?;
        }
        // The leads are spent: the coverage search (coverage.rs) instead
        // of giving up while unsearched places remain.
        if cover && !ep.covering && step.status == Status::GaveUp {
            ep.status = Status::Searching;
            ep.covering = true;
            step = self.select(ep, check, grounding, true)?;
        }
        Ok(step)
    }

    /// The places where the wASN records the goal (through what it rests
    /// on or in) are in the BoP, so that the search can go to each in turn.
    fn know_the_goals_places(&mut self, ep: &mut Episode) -> Result<(), EngineError> {
        let g = ep.goal_id;
        let rests: Vec<NodeId> = ep
            .bop
            .edges_of(g)
            .filter(|(e, _)| e.from == g && (e.predicate == omrkf::ON || e.predicate == omrkf::IN))
            .map(|(_, y)| y)
            .filter(|&y| !ep.bop.node(y).expanded)
            .collect();
        for y in rests {
            self.expand(ep, y)?;
        }
        Ok(())
    }

    /// One growth ring outward: every place of the BoP not expanded yet
    /// gets its wASN neighbours. False when there was none.
    fn grow_outward(&mut self, ep: &mut Episode) -> Result<bool, EngineError> {
        let frontier: Vec<NodeId> = ep
            .bop
            .nodes()
            .filter(|(_, n)| n.class == NodeClass::Space && !n.expanded && !n.removed)
            .map(|(id, _)| id)
            .collect();
        let iris: Vec<NamedNode> = frontier
            .iter()
            .map(|&id| ep.bop.node(id).iri.clone())
            .collect();
        self.prefetch_reach(&iris)?;
        for &id in &frontier {
            self.expand(ep, id)?;
        }
        Ok(!frontier.is_empty())
    }

    /// The robot's place: a clamped input node, expanded on arrival.
    fn locate(&mut self, ep: &mut Episode, at: &NamedNode) -> Result<(), EngineError> {
        let id = self.add_node(ep, at)?.expect("validated COS node");
        // Negative evidence: a place left without the goal perceived.
        if let Some(old) = ep.location.filter(|&old| old != id) {
            ep.exhausted.insert(old);
        }
        if ep.location != Some(id) {
            ep.looks_here = 0;
        }
        if !ep.bop.node(id).expanded {
            self.expand(ep, id)?;
        }
        ep.location = Some(id);
        ep.drop_subgoal(id);
        ep.inputs_seen.insert(id, 1.0);
        Ok(())
    }
}

/// Whether the wASN records at `at` something that looks like the goal
/// (features matching the goal's at the match threshold, eq. 7) and that
/// is not perceived apart from it now: a sighting of the goal there may be
/// that look-alike. Seen side by side, the recogniser told them apart.
fn lookalike_at(ep: &Episode, at: NodeId, threshold: f64) -> bool {
    let goal = &ep.bop.node(ep.goal_id).features;
    let perceived = |x: NodeId| {
        ep.current_inputs.iter().any(|&i| {
            ep.bop
                .edges_of(i)
                .any(|(e, m)| m == x && e.kind == crate::bop::EdgeKind::Grounding)
        })
    };
    ep.bop.nodes().any(|(id, n)| {
        id != ep.goal_id
            && !n.removed
            && n.class == NodeClass::Object
            && n.features.iter().any(|f| {
                goal.iter()
                    .any(|g| crate::algo::matching::sim(f, g) >= threshold)
            })
            && feasibility::recorded_at(ep, id, at)
            && !perceived(id)
    })
}

#[cfg(test)]
mod tests {
    use super::fixture::{self, iri};
    use super::{EngineError, Status, Via};
    use crate::vocab::omrkf;

    #[test]
    fn a_goto_is_done_only_once_the_robot_arrives() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        let (mut ep, step) = fixture::start(&mut engine, "Mug_3", "Spot_1", &[]);
        let rec = step.recommendation.expect("searching");
        assert_eq!(rec.action, omrkf::GOTO);
        let target = ep.bop.id(&rec.target).expect("in the BoP");
        // Still where it was: the goto is under way, not done.
        let here = fixture::observation("Spot_1", &[]);
        engine.observe(&mut ep, &here, "t1", None).expect("valid");
        assert!(!ep.done.contains(&(target, omrkf::GOTO.into_owned())));
        let there = fixture::observation(&rec.target.as_str()[fixture::NS.len()..], &[]);
        engine.observe(&mut ep, &there, "t2", None).expect("valid");
        assert!(ep.done.contains(&(target, omrkf::GOTO.into_owned())));
    }

    #[test]
    fn a_failed_call_changes_nothing_and_the_paper_declares_at_first_sight() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |c| c.policy = super::Policy::Paper);
        let (mut ep, _) = fixture::start(&mut engine, "Mug_2", "Spot_1", &[]);
        let before = (ep.bop.len(), ep.recommendations.len(), ep.done.len());
        let mut bad = fixture::observation("Spot_2", &[]);
        bad.at = Some(iri("Nowhere"));
        assert!(engine.observe(&mut ep, &bad, "t1", None).is_err());
        assert_eq!(
            before,
            (ep.bop.len(), ep.recommendations.len(), ep.done.len())
        );
        let seen = fixture::observation("Spot_2", &["Mug_2"]);
        let step = engine.observe(&mut ep, &seen, "t2", None).expect("valid");
        assert_eq!(step.status, Status::GoalReached);
        assert!(step.recommendation.is_none());
        let again = engine.observe(&mut ep, &seen, "t3", None);
        assert!(matches!(
            again,
            Err(EngineError::Ended(Status::GoalReached))
        ));
    }

    #[test]
    fn the_robot_verifies_a_sighting_of_the_goal_with_a_second_chance() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        // Where the wASN places the goal, a sighting is what it predicts.
        let (mut ep, _) = fixture::start(&mut engine, "Mug_2", "Spot_1", &[]);
        let home = fixture::observation("Spot_2", &["Mug_2"]);
        let step = engine.observe(&mut ep, &home, "t1", None).expect("valid");
        assert_eq!(step.status, Status::GoalReached);
        // Elsewhere it is checked before it is declared.
        let (mut ep, _) = fixture::start(&mut engine, "Mug_2", "Spot_1", &[]);
        let seen = fixture::observation("Spot_3", &["Mug_2"]);
        let step = engine.observe(&mut ep, &seen, "t1", None).expect("valid");
        assert_eq!(step.status, Status::Searching);
        let rec = step.recommendation.expect("a check");
        assert_eq!(
            (rec.action, rec.target),
            (omrkf::RECOGNIZE_OBJECT.into_owned(), iri("Mug_2"))
        );
        // Missed once (a true sighting is missed now and then): checked again.
        let missed = fixture::observation("Spot_3", &[]);
        let step = engine.observe(&mut ep, &missed, "t2", None).expect("valid");
        let rec = step.recommendation.expect("a second check");
        assert_eq!(rec.target, iri("Mug_2"));
        let step = engine.observe(&mut ep, &seen, "t3", None).expect("valid");
        assert_eq!(step.status, Status::GoalReached);
        // A sighting not confirmed twice was a look-alike: the search goes on.
        let (mut ep, _) = fixture::start(&mut engine, "Mug_2", "Spot_1", &[]);
        engine.observe(&mut ep, &seen, "t1", None).expect("valid");
        engine.observe(&mut ep, &missed, "t2", None).expect("valid");
        let step = engine.observe(&mut ep, &missed, "t3", None).expect("valid");
        assert_eq!(step.status, Status::Searching);
        assert!(
            step.recommendation
                .is_some_and(|r| r.target != iri("Mug_2"))
        );
    }

    #[test]
    fn an_object_the_kb_does_not_know_is_an_unmatched_input() {
        let store = fixture::store();
        for dummies in [true, false] {
            let mut engine = fixture::engine(&store, |c| c.dummies = dummies);
            let (mut ep, _) = fixture::start(&mut engine, "Mug_3", "Spot_1", &[]);
            let mut seen = fixture::observation("Spot_1", &[]);
            seen.objects.push(iri("Stranger"));
            let step = engine
                .observe(&mut ep, &seen, "t1", None)
                .expect("not an error");
            let via = step.explanation.grounding[0].via;
            assert_eq!(via, if dummies { Via::Dummy } else { Via::Unmatched });
            // Seen again, the stranger becomes a new object of the BoP.
            let step = engine
                .observe(&mut ep, &seen, "t2", None)
                .expect("not an error");
            assert_eq!(step.status, Status::Searching);
        }
    }
}
