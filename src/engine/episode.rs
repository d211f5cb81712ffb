//! One episode's state: a goal pursued from its request to its outcome,
//! with its BoP, dummy nodes, inferred relations and request journal.
//!
//! Architecture invariant: only the engine mutates an episode; a caller
//! reads it. Node ids recorded here are BoP ids, valid for the episode.

use crate::bop::{Bop, NodeId};
use crate::model::Weight;
use oxigraph::model::{NamedNode, Quad, Triple};
use std::collections::{BTreeMap, BTreeSet, HashSet};

/// One perceived feature set.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeatureSet {
    /// The feature elements, compared by equality (eq. 7).
    pub elements: Vec<String>,
}

/// What the robot perceived: where it is, the individuals a recogniser
/// named (SIM = 1) and anonymous feature sets.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Observation {
    /// The robot's place, when the localiser knows it.
    pub at: Option<NamedNode>,
    /// Recognised individuals.
    pub objects: Vec<NamedNode>,
    /// Unidentified feature sets.
    pub features: Vec<FeatureSet>,
    /// A detector's reports: classes with scores (`detection.rs`).
    pub detections: Vec<super::Detection>,
}

/// The goal of an episode: a target and the action to achieve on it.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    /// The target COS individual.
    pub target: NamedNode,
    /// The goal action (`omrkf:findObject` when none is given).
    pub action: Option<NamedNode>,
}

/// The episode's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Still improvising.
    Searching,
    /// The goal was perceived.
    GoalReached,
    /// The iteration threshold was reached, or nothing is left to try.
    GaveUp,
}

impl Status {
    /// The protocol name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Searching => "searching",
            Self::GoalReached => "goal_reached",
            Self::GaveUp => "gave_up",
        }
    }
}

/// What a dummy stands for.
#[derive(Debug, Clone, PartialEq)]
pub enum DummyInput {
    /// A recognised individual seen where the wASN does not expect it.
    Named(NamedNode),
    /// A feature set matching no model nearby.
    Features(Vec<String>),
    /// A detection of a class no individual of the KB explains.
    Detected {
        /// The detected class.
        class: NamedNode,
        /// The detection's feature elements.
        features: Vec<String>,
    },
}

impl DummyInput {
    /// How the explanation names it.
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            Self::Named(x) => x.as_str().to_owned(),
            Self::Features(f) => format!("features [{}]", f.join(", ")),
            Self::Detected { class, .. } => format!("a new {class}"),
        }
    }
}

/// Resolution of a dummy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DummyStatus {
    /// Awaiting the re-observation.
    Pending,
    /// Confirmed and merged.
    Merged,
    /// Not confirmed: a false positive.
    Retracted,
}

impl std::fmt::Display for DummyStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Pending => "pending",
            Self::Merged => "merged",
            Self::Retracted => "retracted",
        })
    }
}

/// A dummy node of the episode (eq. 5–6).
#[derive(Debug, Clone, PartialEq)]
pub struct Dummy {
    /// Its BoP node.
    pub node: NodeId,
    /// Its sensory input node.
    pub input_node: NodeId,
    /// What it stands for.
    pub input: DummyInput,
    /// The previous winner it is linked to.
    pub winner: Option<NodeId>,
    /// Its epistemic action.
    pub action: NamedNode,
    /// Its state.
    pub status: DummyStatus,
    /// The individual it merged with.
    pub merged_with: Option<NamedNode>,
    /// Re-observations that did not show it yet (a goal's sighting gets a
    /// second chance under the robot policy: a true sighting is missed at
    /// the check one time in ten).
    pub misses: u8,
    /// When it was created.
    pub time: String,
    /// The evidence of the looks so far (1 for a recogniser naming the
    /// input; a detection's score times SIM, combined over looks).
    pub evidence: f64,
}

/// A relation inferred by a merge (Section V.A), written to the wASN at the
/// end of the episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Inferred {
    /// The triple.
    pub triple: Triple,
    /// Its weight, copied from the wASN's prior for the predicate.
    pub weight: Weight,
    /// When it was inferred.
    pub time: String,
}

/// A request as the episode graph logs it, for replay after a restart.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Event {
    /// The request, as a JSON line with full IRIs.
    pub request: String,
    /// When it arrived (`xsd:dateTime`).
    pub time: String,
}

/// What the episode graph holds in the store, so only changes are written:
/// the request log is append-only (each event's quads written once), the
/// BoP's membership is kept as the IRIs listed (most of the state, and it
/// changes by a few nodes a cycle), the rest of the state is diffed.
#[derive(Debug, Clone, Default)]
pub(super) struct Journal {
    pub(super) events: Vec<Event>,
    /// The IRIs the stored graph lists as in the BoP (`wasn:inBoP`).
    pub(super) members: HashSet<NamedNode>,
    /// The stored quads of the state, events and membership aside.
    pub(super) written: HashSet<Quad>,
    /// Requests answered but not written yet (`Config::answer_first`):
    /// the next write carries them, in order.
    pub(super) pending: Vec<Event>,
}

/// One episode: a goal pursued from its request to its outcome.
#[derive(Debug, Clone)]
pub struct Episode {
    /// The episode's IRI (and named graph).
    pub(crate) iri: NamedNode,
    /// The goal target.
    pub(crate) goal: NamedNode,
    /// The goal action.
    pub(crate) goal_action: NamedNode,
    /// The Board of Processing.
    pub(crate) bop: Bop,
    /// The state.
    pub(crate) status: Status,
    /// The outcome, once recorded.
    pub(crate) outcome: Option<bool>,
    /// Dummy nodes.
    pub(crate) dummies: Vec<Dummy>,
    /// Inferred relations.
    pub(crate) inferred: Vec<Inferred>,
    /// Recommendations given, in order.
    pub(crate) recommendations: Vec<super::Recommendation>,
    /// When the episode started.
    pub(crate) started: String,
    pub(super) goal_id: NodeId,
    pub(super) goal_ontic: bool,
    pub(super) location: Option<NodeId>,
    pub(super) subgoals: Vec<NodeId>,
    /// The last COS winner: a new dummy links to it (eq. 6).
    pub(super) last_winner: Option<NodeId>,
    /// The last recommendation, until it is carried out.
    pub(super) last: Option<(NodeId, NamedNode)>,
    /// Inhibition of return: the (node, action) pairs carried out.
    pub(super) done: HashSet<(NodeId, NamedNode)>,
    /// The best SIM each node was perceived with (A_j of eq. 12 on success).
    pub(super) inputs_seen: BTreeMap<NodeId, f64>,
    pub(super) current_inputs: Vec<NodeId>,
    /// The last cycle's outputs (A_j of eq. 12 on failure).
    pub(super) last_output: Vec<f32>,
    /// Places the robot left without perceiving the goal (negative
    /// evidence, robot policy).
    pub(super) exhausted: BTreeSet<NodeId>,
    /// Where the robot was when the goal was perceived.
    pub(super) found_at: Option<NodeId>,
    /// The first search choice's COS activation (eq. 10), the scale the
    /// robot policy's give-up compares later leads with.
    pub(super) first_lead: Option<f32>,
    /// Search looks recommended since the robot reached its place.
    pub(super) looks_here: usize,
    /// Whether the wASN's leads are spent and the coverage search runs
    /// (robot policy, `coverage.rs`).
    pub(super) covering: bool,
    /// Where earlier episodes saw the goal (`wasn:Sighting`s, with their
    /// weights), read once, when the coverage search first needs them.
    pub(super) goal_seen_at: Option<Vec<(NamedNode, f64)>>,
    /// Where things of the goal's classes were found (`wasn:Habit`s, with
    /// their weights), read with the sightings.
    pub(super) goal_habits: Vec<(NamedNode, f64)>,
    /// The goal's classes of the user's knowledge base (`sightings.rs`).
    pub(super) goal_classes: Vec<NamedNode>,
    /// Where each individual recognised by name in the episode was last
    /// perceived, the goal aside, and the evidence of that look (1 for an
    /// identity, a detection's evidence otherwise; robot policy).
    pub(super) glimpsed: BTreeMap<NamedNode, (NodeId, f64)>,
    /// The individual each tracker identity the KB does not know was
    /// grounded to, strongly, in an earlier frame (`detection.rs`).
    pub(super) tracks: BTreeMap<NamedNode, NamedNode>,
    /// How often each individual was perceived at a place the wASN does
    /// not record it at (robot policy).
    pub(super) sightings: BTreeMap<(NodeId, NodeId), u32>,
    /// Where each individual other than the goal was last perceived
    /// (robot policy).
    pub(super) seen_at: BTreeMap<NodeId, NodeId>,
    minted: usize,
    pub(super) journal: Journal,
}

impl Episode {
    pub(super) fn new(
        iri: NamedNode,
        goal: NamedNode,
        goal_action: NamedNode,
        goal_ontic: bool,
        time: &str,
    ) -> Self {
        Self {
            iri,
            goal,
            goal_action,
            bop: Bop::new(),
            status: Status::Searching,
            outcome: None,
            dummies: Vec::new(),
            inferred: Vec::new(),
            recommendations: Vec::new(),
            started: time.to_owned(),
            goal_id: 0,
            goal_ontic,
            location: None,
            subgoals: Vec::new(),
            last_winner: None,
            last: None,
            done: HashSet::new(),
            inputs_seen: BTreeMap::new(),
            current_inputs: Vec::new(),
            last_output: Vec::new(),
            exhausted: BTreeSet::new(),
            found_at: None,
            first_lead: None,
            looks_here: 0,
            covering: false,
            goal_seen_at: None,
            goal_habits: Vec::new(),
            goal_classes: Vec::new(),
            glimpsed: BTreeMap::new(),
            tracks: BTreeMap::new(),
            sightings: BTreeMap::new(),
            seen_at: BTreeMap::new(),
            minted: 0,
            journal: Journal::default(),
        }
    }

    /// The current subgoals' IRIs.
    #[must_use]
    pub fn subgoals(&self) -> Vec<NamedNode> {
        self.subgoals
            .iter()
            .map(|&id| self.bop.node(id).iri.clone())
            .collect()
    }

    /// The episode's IRI (and named graph).
    #[must_use]
    pub fn iri(&self) -> &NamedNode {
        &self.iri
    }

    /// The goal target.
    #[must_use]
    pub fn goal(&self) -> &NamedNode {
        &self.goal
    }

    /// The goal action.
    #[must_use]
    pub fn goal_action(&self) -> &NamedNode {
        &self.goal_action
    }

    /// The Board of Processing.
    #[must_use]
    pub fn bop(&self) -> &Bop {
        &self.bop
    }

    /// The state.
    #[must_use]
    pub fn status(&self) -> Status {
        self.status
    }

    /// The outcome, once recorded.
    #[must_use]
    pub fn outcome(&self) -> Option<bool> {
        self.outcome
    }

    /// The dummy nodes.
    #[must_use]
    pub fn dummies(&self) -> &[Dummy] {
        &self.dummies
    }

    /// The inferred relations.
    #[must_use]
    pub fn inferred(&self) -> &[Inferred] {
        &self.inferred
    }

    /// The recommendations given, in order.
    #[must_use]
    pub fn recommendations(&self) -> &[super::Recommendation] {
        &self.recommendations
    }

    /// When the episode started (`xsd:dateTime`).
    #[must_use]
    pub fn started(&self) -> &str {
        &self.started
    }

    /// The robot's current place.
    #[must_use]
    pub fn location(&self) -> Option<&NamedNode> {
        self.location.map(|id| &self.bop.node(id).iri)
    }

    /// The requests logged so far (written to the store).
    #[must_use]
    pub fn events(&self) -> &[Event] {
        &self.journal.events
    }

    /// Whether answered requests wait to be written
    /// (`Config::answer_first`).
    #[must_use]
    pub fn unwritten(&self) -> usize {
        self.journal.pending.len()
    }

    /// A fresh IRI under the episode's, for its input and dummy nodes.
    pub(super) fn mint(&mut self, kind: &str) -> NamedNode {
        self.minted += 1;
        NamedNode::new_unchecked(format!("{}/{kind}/{}", self.iri.as_str(), self.minted))
    }

    /// A copy to restore on error, without the journal (which only changes
    /// once the store has accepted a write).
    pub(super) fn backup(&mut self) -> Self {
        let journal = std::mem::take(&mut self.journal);
        let backup = self.clone();
        self.journal = journal;
        backup
    }

    /// Puts a backup back, keeping the journal.
    pub(super) fn restore(&mut self, backup: Self) {
        let journal = std::mem::take(&mut self.journal);
        *self = backup;
        self.journal = journal;
    }

    /// Drops `id` from the subgoals (reached, carried out, or perceived).
    pub(super) fn drop_subgoal(&mut self, id: NodeId) {
        self.subgoals.retain(|&s| s != id);
    }
}
