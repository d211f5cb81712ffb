//! The three phases of the paper (Sections II and IV) as an explicit state
//! machine: initial deliberation, the improvisatory process (grounding,
//! growth, dummy nodes, activation) and knowledge acquisition.
//!
//! This is the one module that sequences store → bop → activation →
//! matching → learning. It keeps the BoP and the neighbour lists it has
//! fetched in memory and asks the store only for nodes it has not seen.
//! Every choice where the paper is vague is in `docs/algorithm.md`.

use crate::activation::{self, Csr, Params, ParamsError, Scratch, Source};
use crate::bop::{Bop, Edge, EdgeKind, Node, NodeId, Roles};
use crate::learning;
use crate::matching;
use crate::model::{
    ClassIndex, CoupledAction, Neighbour, NodeClass, RelationSchema, Weight, WeightUpdate,
};
use crate::store::{Store, StoreError};
use crate::vocab::{omrkf, wasn};
use oxigraph::model::{NamedNode, Triple};
use std::collections::{BTreeMap, HashMap, HashSet};

/// Engine settings. Defaults and their reasons are in `docs/algorithm.md`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Waves and decay in the BoP (eq. 9).
    pub activation: Params,
    /// Waves and decay over the whole wASN in the initial deliberation.
    pub deliberation: Params,
    /// Whether the initial deliberation looks for subgoals (0 turns it
    /// off; any other value keeps the chain through the best meeting node).
    pub subgoals: usize,
    /// Growth steps before an unmatched input gets a dummy (the paper: 3).
    pub growth_limit: usize,
    /// Recommendations before the episode gives up.
    pub iteration_limit: usize,
    /// SIM (eq. 7) a feature set needs to match a model.
    pub match_threshold: f64,
    /// η of eq. (12).
    pub learning_rate: f64,
    /// Dummy nodes for inputs that match nothing (this paper). Off, an
    /// unmatched individual is taken at face value and copied into the BoP,
    /// and an unmatched feature set is dropped: the authors' 2008 method.
    pub dummies: bool,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            activation: Params::default(),
            deliberation: Params {
                waves: 6,
                decay: 0.7,
            },
            subgoals: 1,
            growth_limit: 3,
            iteration_limit: 30,
            match_threshold: 0.75,
            learning_rate: 0.1,
            dummies: true,
        }
    }
}

impl Config {
    /// Checks every parameter's range.
    ///
    /// # Errors
    /// [`EngineError::Config`] naming the first bad parameter.
    pub fn validate(self) -> Result<Self, EngineError> {
        self.activation.validate()?;
        self.deliberation.validate()?;
        let bad = |m: String| Err(EngineError::Config(m));
        if !(self.match_threshold > 0.0 && self.match_threshold <= 1.0) {
            return bad(format!(
                "match_threshold {} not in (0,1]",
                self.match_threshold
            ));
        }
        if !(self.learning_rate > 0.0 && self.learning_rate <= 1.0) {
            return bad(format!("learning_rate {} not in (0,1]", self.learning_rate));
        }
        if self.iteration_limit == 0 {
            return bad("iteration_limit must be at least 1".into());
        }
        Ok(self)
    }
}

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
    #[error("the episode has ended ({0}); send its outcome")]
    Ended(&'static str),
    /// Bad activation parameters.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// A bad configuration value.
    #[error("invalid configuration: {0}")]
    Config(String),
}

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

/// A recommendation `action(target)`.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Recommendation {
    /// The action IRI.
    pub action: String,
    /// The target IRI.
    pub target: String,
    /// Whether the action is epistemic.
    pub epistemic: bool,
}

/// A node and its activation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Scored {
    /// The node.
    pub node: String,
    /// Its activation.
    pub activation: f32,
}

/// How one input was grounded.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Grounding {
    /// The input: a named individual, or the feature elements joined.
    pub input: String,
    /// The matched COS node.
    pub matched: Option<String>,
    /// SIM of the match (eq. 7; 1 for a named individual).
    pub sim: f64,
    /// `bop`, `neighbours`, `growth`, `dummy`, `confirmed`, `retracted`, or
    /// without dummy nodes `accepted` and `unmatched`.
    pub via: &'static str,
    /// Growth steps used.
    pub growth: usize,
}

/// A dummy node as the explanation shows it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DummyView {
    /// The dummy's IRI.
    pub iri: String,
    /// What it stands for.
    pub input: String,
    /// The previous winner it is linked to.
    pub winner: Option<String>,
    /// `pending`, `merged` or `retracted`.
    pub status: &'static str,
}

/// Why the engine recommends what it recommends.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Explanation {
    /// One sentence.
    pub reason: String,
    /// The strongest COS link scores, best first: the product of the
    /// activation (eq. 9) spread from the goal side and from the input side.
    pub top_activations: Vec<Scored>,
    /// The winner's action activations (eq. 11), best first.
    pub action_activations: Vec<Scored>,
    /// The current subgoals.
    pub subgoals: Vec<String>,
    /// Live BoP nodes.
    pub bop_size: usize,
    /// This observation's grounding.
    pub grounding: Vec<Grounding>,
    /// The episode's dummy nodes.
    pub dummies: Vec<DummyView>,
}

/// The answer to a goal or an observation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Step {
    /// The episode's state.
    pub status: Status,
    /// What to do next, while searching.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recommendation: Option<Recommendation>,
    /// Why.
    pub explanation: Explanation,
}

/// A weight change of the knowledge acquisition phase.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WeightChange {
    /// `subject predicate object`.
    pub edge: String,
    /// Before.
    pub before: f64,
    /// After.
    pub after: f64,
}

/// What the knowledge acquisition phase wrote.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Acquisition {
    /// The outcome.
    pub success: bool,
    /// The weight changes (eq. 12).
    pub changes: Vec<WeightChange>,
    /// Relations inferred from merged dummies, now in the wASN.
    pub inferred: Vec<String>,
}

/// What a dummy stands for.
#[derive(Debug, Clone, PartialEq)]
pub enum DummyInput {
    /// A recognised individual seen where the wASN does not expect it.
    Named(NamedNode),
    /// A feature set matching no model nearby.
    Features(Vec<String>),
}

/// Resolution of a dummy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DummyStatus {
    /// Awaiting the re-observation.
    Pending,
    /// Confirmed and merged.
    Merged,
    /// Not confirmed: a false positive.
    Retracted,
}

impl DummyStatus {
    fn name(self) -> &'static str {
        match self {
            Self::Pending => "pending",
            Self::Merged => "merged",
            Self::Retracted => "retracted",
        }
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
    /// When it was created.
    pub time: String,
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

/// One episode: a goal pursued from its request to its outcome.
#[derive(Debug, Clone)]
pub struct Episode {
    /// The episode's IRI (and named graph).
    pub iri: NamedNode,
    /// The goal target.
    pub goal: NamedNode,
    /// The goal action.
    pub goal_action: NamedNode,
    /// The Board of Processing.
    pub bop: Bop,
    /// The state.
    pub status: Status,
    /// The outcome, once recorded.
    pub outcome: Option<bool>,
    /// Dummy nodes.
    pub dummies: Vec<Dummy>,
    /// Inferred relations.
    pub inferred: Vec<Inferred>,
    /// Recommendations given, in order.
    pub recommendations: Vec<Recommendation>,
    /// When the episode started.
    pub started: String,
    goal_id: NodeId,
    goal_ontic: bool,
    location: Option<NodeId>,
    subgoals: Vec<NodeId>,
    last_winner: Option<NodeId>,
    last: Option<(NodeId, NamedNode)>,
    done: HashSet<(NodeId, NamedNode)>,
    inputs_seen: BTreeMap<NodeId, f64>,
    current_inputs: Vec<NodeId>,
    last_output: Vec<f32>,
    minted: usize,
}

impl Episode {
    /// The current subgoals' IRIs.
    #[must_use]
    pub fn subgoals(&self) -> Vec<NamedNode> {
        self.subgoals
            .iter()
            .map(|&id| self.bop.node(id).iri.clone())
            .collect()
    }

    /// The robot's current place.
    #[must_use]
    pub fn location(&self) -> Option<&NamedNode> {
        self.location.map(|id| &self.bop.node(id).iri)
    }

    fn mint(&mut self, kind: &str) -> NamedNode {
        self.minted += 1;
        NamedNode::new_unchecked(format!("{}/{kind}/{}", self.iri.as_str(), self.minted))
    }
}

/// The whole wASN as arrays, for the initial deliberation (Section IV.A).
#[derive(Debug, Clone)]
struct Snapshot {
    ids: HashMap<NamedNode, u32>,
    iris: Vec<NamedNode>,
    csr: Csr,
    /// The pairs joined by more than one relation, with each one's weight.
    parallel: HashMap<(u32, u32), Vec<(NamedNode, f32)>>,
}

#[derive(Debug, Clone)]
struct NodeInfo {
    class: NodeClass,
    actions: Vec<CoupledAction>,
    features: Vec<Vec<String>>,
}

/// The engine: a store, the relation schema and the caches.
pub struct Engine<'s> {
    store: &'s Store,
    config: Config,
    schema: RelationSchema,
    classes: ClassIndex,
    epistemic: HashMap<NamedNode, bool>,
    snapshot: Option<Snapshot>,
    neighbours: HashMap<NamedNode, Vec<Neighbour>>,
    info: HashMap<NamedNode, NodeInfo>,
    scratch: Scratch,
}

impl<'s> Engine<'s> {
    /// An engine over `store`.
    ///
    /// # Errors
    /// On a bad configuration or storage failures.
    pub fn new(store: &'s Store, config: Config) -> Result<Self, EngineError> {
        let config = config.validate()?;
        Ok(Self {
            store,
            config,
            schema: store.relation_schema()?,
            classes: store.class_index()?,
            epistemic: HashMap::new(),
            snapshot: None,
            neighbours: HashMap::new(),
            info: HashMap::new(),
            scratch: Scratch::default(),
        })
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The store.
    #[must_use]
    pub fn store(&self) -> &'s Store {
        self.store
    }

    /// Brings the caches up to date with an applied acquisition: the
    /// snapshot's weights are patched in place (no rescan of the store) and
    /// the changed nodes' neighbour lists are refetched on demand. New edges
    /// (inferred relations) make the snapshot rebuild.
    ///
    /// # Errors
    /// Storage failures while rereading the relation schema.
    pub fn learned(
        &mut self,
        updates: &[WeightUpdate],
        new_edges: bool,
    ) -> Result<(), EngineError> {
        let mut ok = !new_edges;
        for u in updates {
            let (
                oxigraph::model::NamedOrBlankNode::NamedNode(s),
                oxigraph::model::Term::NamedNode(o),
            ) = (&u.triple.subject, &u.triple.object)
            else {
                continue;
            };
            self.neighbours.remove(s);
            self.neighbours.remove(o);
            if !ok {
                continue;
            }
            if let Some(snapshot) = self.snapshot.as_mut() {
                match (snapshot.ids.get(s), snapshot.ids.get(o)) {
                    (Some(&a), Some(&b)) => {
                        let mut w = u.weight.get() as f32;
                        if let Some(ws) = snapshot.parallel.get_mut(&(a.min(b), a.max(b))) {
                            for x in ws.iter_mut().filter(|x| x.0 == u.triple.predicate) {
                                x.1 = w;
                            }
                            w = ws.iter().map(|x| x.1).fold(0.0, f32::max);
                        }
                        ok &= snapshot.csr.set_weight(a, b, w)
                            && (a == b || snapshot.csr.set_weight(b, a, w));
                    }
                    _ => ok = false,
                }
            }
        }
        if !ok {
            self.snapshot = None;
        }
        Ok(())
    }

    // ---------------------------------------------------------------- store views

    fn info(&mut self, iri: &NamedNode) -> Result<NodeInfo, EngineError> {
        if let Some(i) = self.info.get(iri) {
            return Ok(i.clone());
        }
        // One query per node; classes and their couplings come from the
        // in-memory class index.
        let facts = self.store.node_facts(iri)?;
        let info = self.info_from(facts)?;
        self.info.insert(iri.clone(), info.clone());
        Ok(info)
    }

    fn info_from(&mut self, facts: crate::store::NodeFacts) -> Result<NodeInfo, EngineError> {
        let class = self.classes.node_class(&facts.types);
        let mut actions = Vec::new();
        let mut features = Vec::new();
        if class.is_cos() {
            let mut merged = self.classes.inherited(&facts.types);
            // An individual's own coupling overrides its classes'.
            let mut own: BTreeMap<String, (NamedNode, Weight)> = BTreeMap::new();
            for (a, w) in facts.actions {
                let e = own.entry(a.as_str().to_owned()).or_insert((a.clone(), w));
                if w > e.1 {
                    e.1 = w;
                }
            }
            merged.extend(own);
            actions = self.coupled(merged)?;
            features = facts.features;
        }
        Ok(NodeInfo {
            class,
            actions,
            features,
        })
    }

    fn coupled(
        &mut self,
        actions: BTreeMap<String, (NamedNode, Weight)>,
    ) -> Result<Vec<CoupledAction>, EngineError> {
        actions
            .into_values()
            .map(|(action, weight)| {
                Ok(CoupledAction {
                    epistemic: self.epistemic(&action)?,
                    action,
                    weight,
                })
            })
            .collect()
    }

    fn epistemic(&mut self, action: &NamedNode) -> Result<bool, EngineError> {
        if let Some(&e) = self.epistemic.get(action) {
            return Ok(e);
        }
        let e = self.store.is_epistemic(action)?;
        self.epistemic.insert(action.clone(), e);
        Ok(e)
    }

    /// Fetches in one query each the neighbours and the facts of the nodes
    /// not cached yet: a growth ring costs two round trips, not two per node.
    fn prefetch(&mut self, iris: &[NamedNode]) -> Result<(), EngineError> {
        let mut missing: Vec<NamedNode> = iris
            .iter()
            .filter(|i| !self.neighbours.contains_key(*i))
            .cloned()
            .collect();
        missing.sort_by(|a, b| a.as_str().cmp(b.as_str()));
        missing.dedup();
        for (n, list) in self.store.neighbours_batch(&missing, &self.schema)? {
            self.neighbours.insert(n, list);
        }
        let unknown: Vec<NamedNode> = iris
            .iter()
            .filter(|i| !self.info.contains_key(*i))
            .cloned()
            .collect();
        for (n, facts) in self.store.node_facts_batch(&unknown)? {
            let info = self.info_from(facts)?;
            self.info.insert(n, info);
        }
        Ok(())
    }

    fn neighbours_of(&mut self, iri: &NamedNode) -> Result<&[Neighbour], EngineError> {
        if !self.neighbours.contains_key(iri) {
            let list = self.store.neighbours(iri, &self.schema)?;
            self.neighbours.insert(iri.clone(), list);
        }
        Ok(&self.neighbours[iri])
    }

    fn snapshot(&mut self) -> Result<&Snapshot, EngineError> {
        if self.snapshot.is_none() {
            let edges = self.store.all_edges(&self.schema)?;
            let mut ids: HashMap<NamedNode, u32> = HashMap::new();
            let mut iris = Vec::new();
            // One association per pair of nodes: parallel relations (a left
            // b, a behind b) count once, with the strongest weight.
            let mut pairs: HashMap<(u32, u32), Vec<(NamedNode, f32)>> = HashMap::new();
            let skip = [omrkf::HAS_ACTION, omrkf::HAS_FEATURE];
            for e in &edges {
                // Actions and features are not paths between places.
                if skip.contains(&e.predicate.as_ref()) {
                    continue;
                }
                let mut id = |n: &NamedNode| {
                    *ids.entry(n.clone()).or_insert_with(|| {
                        iris.push(n.clone());
                        (iris.len() - 1) as u32
                    })
                };
                let (a, b) = (id(&e.subject), id(&e.object));
                let key = (a.min(b), a.max(b));
                pairs
                    .entry(key)
                    .or_default()
                    .push((e.predicate.clone(), e.weight.get() as f32));
            }
            // In id order: the pass sums in the same order every run.
            let mut keys: Vec<(u32, u32)> = pairs.keys().copied().collect();
            keys.sort_unstable();
            let mut list = Vec::with_capacity(pairs.len() * 2);
            for (a, b) in keys {
                let ws = &pairs[&(a, b)];
                let w = ws.iter().map(|x| x.1).fold(0.0, f32::max);
                list.push((a, b, w));
                if a != b {
                    list.push((b, a, w));
                }
            }
            pairs.retain(|_, ws| ws.len() > 1);
            let csr = Csr::from_edges(iris.len(), &list);
            self.snapshot = Some(Snapshot {
                ids,
                iris,
                csr,
                parallel: pairs,
            });
        }
        Ok(self.snapshot.as_ref().expect("just built"))
    }

    /// Adds a wASN node to the BoP with its edges to nodes already there.
    /// Only COS individuals enter; actions and features ride on them.
    fn add_node(
        &mut self,
        ep: &mut Episode,
        iri: &NamedNode,
    ) -> Result<Option<NodeId>, EngineError> {
        if let Some(id) = ep.bop.id(iri) {
            if !ep.bop.node(id).roles.removed {
                return Ok(Some(id));
            }
        }
        let info = self.info(iri)?;
        if !info.class.is_cos() {
            return Ok(None);
        }
        let id = ep.bop.insert(Node {
            iri: iri.clone(),
            class: info.class,
            roles: Roles::default(),
            actions: info.actions,
            features: info.features,
            expanded: false,
        });
        let neighbours = self.neighbours_of(iri)?.to_vec();
        for n in neighbours {
            if let Some(other) = ep.bop.id(&n.other) {
                let (from, to) = if n.outgoing { (id, other) } else { (other, id) };
                ep.bop.insert_edge(Edge {
                    from,
                    to,
                    predicate: n.predicate.clone(),
                    weight: n.weight,
                    kind: EdgeKind::Stored,
                });
            }
        }
        Ok(Some(id))
    }

    /// Copies the immediate wASN neighbours of `id` into the BoP (growth).
    fn expand(&mut self, ep: &mut Episode, id: NodeId) -> Result<Vec<NodeId>, EngineError> {
        let iri = ep.bop.node(id).iri.clone();
        ep.bop.node_mut(id).expanded = true;
        let neighbours = self.neighbours_of(&iri)?.to_vec();
        let others: Vec<NamedNode> = neighbours.iter().map(|n| n.other.clone()).collect();
        self.prefetch(&others)?;
        let mut added = Vec::new();
        for n in neighbours {
            if let Some(nid) = self.add_node(ep, &n.other)? {
                added.push(nid);
            }
        }
        Ok(added)
    }

    fn require_cos(&mut self, iri: &NamedNode) -> Result<NodeInfo, EngineError> {
        self.store.require(iri)?;
        let info = self.info(iri)?;
        if info.class.is_cos() {
            Ok(info)
        } else {
            Err(EngineError::NotCos(iri.as_str().to_owned()))
        }
    }

    fn validate_observation(&mut self, obs: &Observation) -> Result<(), EngineError> {
        if let Some(at) = &obs.at {
            self.require_cos(at)?;
        }
        for o in &obs.objects {
            self.require_cos(o)?;
        }
        Ok(())
    }

    // ---------------------------------------------------------------- phase 1

    /// Initial deliberation (Section IV.A): spreads activation over the whole
    /// wASN from the goal and from the initial observation, takes the nodes
    /// both reach most strongly as subgoals, and fills the BoP with the goal,
    /// the inputs, the subgoals, their neighbours and their actions. Then runs
    /// a first improvisation cycle on the initial observation.
    ///
    /// # Errors
    /// Unknown IRIs, a goal that is not a COS individual, an action that is
    /// not an Action, storage failures.
    pub fn start(
        &mut self,
        iri: NamedNode,
        goal: &NamedNode,
        goal_action: Option<&NamedNode>,
        observation: &Observation,
        time: &str,
    ) -> Result<(Episode, Step), EngineError> {
        self.require_cos(goal)?;
        self.validate_observation(observation)?;
        let goal_action = goal_action
            .cloned()
            .unwrap_or_else(|| omrkf::FIND_OBJECT.into_owned());
        self.store.require(&goal_action)?;
        if self.info(&goal_action)?.class != NodeClass::Action {
            return Err(EngineError::NotAction(goal_action.as_str().to_owned()));
        }
        let goal_ontic = !self.epistemic(&goal_action)?;

        let mut ep = Episode {
            iri,
            goal: goal.clone(),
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
            minted: 0,
        };

        // Subgoals: the nodes linking the observation to the goal.
        let mut inputs: Vec<NamedNode> = observation.at.iter().cloned().collect();
        inputs.extend(observation.objects.iter().cloned());
        let subgoals = self.deliberate(goal, &inputs)?;

        let goal_id = self
            .add_node(&mut ep, goal)?
            .expect("the goal is a COS node");
        ep.goal_id = goal_id;
        ep.bop.node_mut(goal_id).roles.goal = true;
        let mut seeds = vec![goal_id];
        for i in &inputs {
            if let Some(id) = self.add_node(&mut ep, i)? {
                seeds.push(id);
            }
        }
        for s in &subgoals {
            if let Some(id) = self.add_node(&mut ep, s)? {
                ep.bop.node_mut(id).roles.subgoal = true;
                ep.subgoals.push(id);
                seeds.push(id);
            }
        }
        for id in seeds {
            self.expand(&mut ep, id)?;
        }
        let step = self.cycle(&mut ep, observation, time)?;
        Ok((ep, step))
    }

    /// The deliberation subgoals (IV.A): the nodes linking the inputs to the
    /// goal. Activation spreads over the whole wASN from the goal and from
    /// the inputs until the two wavefronts meet (the waves double up to 48);
    /// the subgoals are then the most reliable chain from the inputs to the
    /// goal (through the best meeting node when no chain avoids the robot's
    /// containers).
    fn deliberate(
        &mut self,
        goal: &NamedNode,
        inputs: &[NamedNode],
    ) -> Result<Vec<NamedNode>, EngineError> {
        let mut params = self.config.deliberation;
        let mut container_iris = Vec::new();
        for i in inputs {
            for n in self.neighbours_of(i)? {
                if n.outgoing && n.predicate == omrkf::IN {
                    container_iris.push(n.other.clone());
                }
            }
        }
        self.snapshot()?;
        let snapshot = self.snapshot.as_ref().expect("built above");
        let Some(&g) = snapshot.ids.get(goal) else {
            return Ok(Vec::new());
        };
        let input_ids: Vec<u32> = inputs
            .iter()
            .filter_map(|i| snapshot.ids.get(i).copied())
            .collect();
        if input_ids.is_empty() || self.config.subgoals == 0 {
            return Ok(Vec::new());
        }
        let containers: Vec<u32> = container_iris
            .iter()
            .filter_map(|c| snapshot.ids.get(c).copied())
            .collect();
        let meeting = loop {
            let from_goal = activation::spread(
                &snapshot.csr,
                &[Source {
                    node: g,
                    output: 1.0,
                }],
                params,
                &mut self.scratch,
            )
            .to_vec();
            let sources: Vec<Source> = input_ids
                .iter()
                .map(|&node| Source { node, output: 1.0 })
                .collect();
            let from_inputs =
                activation::spread(&snapshot.csr, &sources, params, &mut self.scratch);
            let iris = &snapshot.iris;
            let best = from_goal
                .iter()
                .zip(from_inputs)
                .enumerate()
                .filter(|(i, _)| {
                    let i = *i as u32;
                    i != g && !input_ids.contains(&i) && !containers.contains(&i)
                })
                .map(|(i, (a, b))| (a * b, i as u32))
                .filter(|(s, _)| *s > 0.0)
                .max_by(|a, b| {
                    a.0.total_cmp(&b.0)
                        .then_with(|| iris[b.1 as usize].as_str().cmp(iris[a.1 as usize].as_str()))
                });
            match best {
                Some((_, m)) => break Some(m),
                None if params.waves < 48 => params.waves = (params.waves * 2).min(48),
                None => break None,
            }
        };
        let Some(m) = meeting else {
            return Ok(Vec::new());
        };
        // The chain input … m … goal, by hops, not through what contains
        // an input: passing "through the room the robot is in" links
        // everything in it and leads nowhere.
        // The shortest chain from the inputs to the goal; through the
        // meeting node only when there is no direct one.
        let direct = shortest_path(&snapshot.csr, &input_ids, g, &containers);
        let chain = if direct.len() > 1 {
            direct
        } else {
            let mut via = shortest_path(&snapshot.csr, &input_ids, m, &containers);
            via.extend(
                shortest_path(&snapshot.csr, &[m], g, &containers)
                    .into_iter()
                    .skip(1),
            );
            via
        };
        let picked: Vec<NamedNode> = chain
            .into_iter()
            .filter(|&i| i != g && !input_ids.contains(&i))
            .map(|i| snapshot.iris[i as usize].clone())
            .collect();
        let mut out = Vec::new();
        for iri in picked {
            if self.info(&iri)?.class.is_cos() && !out.contains(&iri) {
                out.push(iri);
            }
        }
        Ok(out)
    }

    // ---------------------------------------------------------------- phase 2

    /// One improvisation cycle on an observation (Section IV.B).
    ///
    /// # Errors
    /// Unknown IRIs, an ended episode, storage failures. On error the episode
    /// is unchanged.
    pub fn observe(
        &mut self,
        ep: &mut Episode,
        observation: &Observation,
        time: &str,
    ) -> Result<Step, EngineError> {
        if ep.outcome.is_some() {
            return Err(EngineError::Finished);
        }
        if ep.status != Status::Searching {
            return Err(EngineError::Ended(ep.status.name()));
        }
        self.validate_observation(observation)?;
        let backup = ep.clone();
        let result = self.observe_inner(ep, observation, time);
        if result.is_err() {
            *ep = backup;
        }
        result
    }

    fn observe_inner(
        &mut self,
        ep: &mut Episode,
        observation: &Observation,
        time: &str,
    ) -> Result<Step, EngineError> {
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
            let en_route = action == omrkf::GOTO && !arrived;
            if en_route {
                ep.last = Some((target, action));
            } else {
                ep.done.insert((target, action));
                ep.subgoals.retain(|&s| s != target);
                ep.bop.node_mut(target).roles.subgoal = false;
            }
        }
        self.cycle(ep, observation, time)
    }

    fn cycle(
        &mut self,
        ep: &mut Episode,
        observation: &Observation,
        time: &str,
    ) -> Result<Step, EngineError> {
        let mut grounding = Vec::new();
        for id in std::mem::take(&mut ep.current_inputs) {
            ep.bop.node_mut(id).roles.input = false;
        }

        // The robot's place is a clamped input node.
        if let Some(at) = &observation.at {
            if let Some(old) = ep.location {
                ep.bop.node_mut(old).roles.location = false;
            }
            let id = self.add_node(ep, at)?.expect("validated COS node");
            if !ep.bop.node(id).expanded {
                self.expand(ep, id)?;
            }
            ep.bop.node_mut(id).roles.location = true;
            ep.location = Some(id);
            ep.subgoals.retain(|&s| s != id);
            ep.bop.node_mut(id).roles.subgoal = false;
            ep.inputs_seen.insert(id, 1.0);
        }

        let mut named: Vec<NamedNode> = observation.objects.clone();
        let mut features: Vec<FeatureSet> = observation.features.clone();
        self.resolve_dummies(ep, &mut named, &mut features, &mut grounding, time)?;

        let mut goal_seen = ep.goal_ontic && ep.location == Some(ep.goal_id);
        let mut new_dummies = Vec::new();
        for x in &named {
            let g = self.ground_named(ep, x, time, &mut new_dummies)?;
            goal_seen |= g.matched.as_deref() == Some(ep.goal.as_str()) && g.via != "dummy";
            grounding.push(g);
        }
        for f in &features {
            let g = self.ground_features(ep, &f.elements, time, &mut new_dummies)?;
            goal_seen |= g.matched.as_deref() == Some(ep.goal.as_str());
            grounding.push(g);
        }

        if goal_seen {
            ep.status = Status::GoalReached;
            let reason = format!("the goal {} is perceived", ep.goal);
            return Ok(ended(ep, grounding, reason));
        }
        if ep.recommendations.len() >= self.config.iteration_limit {
            ep.status = Status::GaveUp;
            return Ok(ended(
                ep,
                grounding,
                format!(
                    "the iteration threshold ({}) is reached",
                    self.config.iteration_limit
                ),
            ));
        }

        // Activation (eq. 9) from the clamped goal, subgoals and inputs.
        // What contains the robot's place (its room) links everything in it
        // to everything else: it says nothing about direction, so it does
        // not carry activation (docs/algorithm.md).
        let containers: Vec<NodeId> = ep
            .location
            .map(|l| ep.bop.containers(l))
            .unwrap_or_default();
        let csr = ep.bop.csr(&containers);
        let mut sources = vec![Source {
            node: ep.goal_id,
            output: 1.0,
        }];
        for &s in &ep.subgoals {
            sources.push(Source {
                node: s,
                output: 1.0,
            });
        }
        if let Some(l) = ep.location {
            sources.push(Source {
                node: l,
                output: 1.0,
            });
        }
        for &i in &ep.current_inputs {
            sources.push(Source {
                node: i,
                output: 1.0,
            });
        }
        let params = self.config.activation;
        let act = activation::spread(&csr, &sources, params, &mut self.scratch).to_vec();
        let clamped: HashSet<NodeId> = sources.iter().map(|s| s.node).collect();
        let output: Vec<f32> = act
            .iter()
            .enumerate()
            .map(|(i, a)| {
                if clamped.contains(&(i as NodeId)) {
                    1.0
                } else {
                    params.decay * a.min(1.0)
                }
            })
            .collect();
        ep.last_output.clone_from(&output);
        // The WTA score: where the goal's activation and the inputs' meet.
        // A plain sum lets everything near the robot outshine the nodes that
        // lead to the goal (see docs/algorithm.md).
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
        // A clamped node's own full activation counts on its side (the
        // paper assigns it to subgoals and to input COS nodes): a subgoal
        // stays the way to the goal, and a perceived node beats one merely
        // near the robot.
        let mut from_goal =
            activation::spread(&csr, &goal_side, params, &mut self.scratch).to_vec();
        for &s in &ep.subgoals {
            from_goal[s as usize] += 1.0;
        }
        let score: Vec<f32> = if input_side.is_empty() {
            from_goal
        } else {
            let mut from_inputs =
                activation::spread(&csr, &input_side, params, &mut self.scratch).to_vec();
            for &i in &ep.current_inputs {
                for (e, matched) in ep.bop.edges_of(i) {
                    if e.kind == EdgeKind::Grounding {
                        from_inputs[matched as usize] += e.weight.get() as f32;
                    }
                }
            }
            from_goal
                .iter()
                .zip(&from_inputs)
                .map(|(g, i)| g * i)
                .collect()
        };

        let order = ep.bop.live_by_iri();
        let mut top: Vec<Scored> = order
            .iter()
            .filter(|&&id| ep.bop.node(id).class.is_cos() && !ep.bop.node(id).roles.dummy)
            .map(|&id| Scored {
                node: ep.bop.node(id).iri.as_str().to_owned(),
                activation: score[id as usize],
            })
            .collect();
        top.sort_by(|a, b| b.activation.total_cmp(&a.activation));
        top.truncate(5);

        // A dummy made in this cycle wins: acting on a percept that may be
        // false is the failure the paper's dummy nodes exist to prevent.
        let (winner, target, action, action_scores, reason) = if let Some(&d) = new_dummies.last() {
            let dummy = ep.dummies.iter().find(|x| x.node == d).expect("just made");
            // The target is what was sensed: the named individual, or the
            // dummy standing for an anonymous feature set.
            let target = match &dummy.input {
                DummyInput::Named(x) => x.clone(),
                DummyInput::Features(_) => ep.bop.node(d).iri.clone(),
            };
            let reason = format!(
                "{} matched nothing in the BoP or within {} growth steps: a dummy node couples it with the epistemic action {}",
                describe_input(&dummy.input),
                self.config.growth_limit,
                dummy.action
            );
            (d, target, dummy.action.clone(), Vec::new(), reason)
        } else {
            let candidates: Vec<NodeId> = order
                .iter()
                .copied()
                .filter(|&id| Self::is_candidate(ep, id, &containers))
                .collect();
            let Some(winner) = activation::winner(&score, candidates) else {
                ep.status = Status::GaveUp;
                return Ok(ended(
                    ep,
                    grounding,
                    "no node of the BoP is linked to the goal with an action left to try".into(),
                ));
            };
            let scores = self.action_activation(ep, winner, &output);
            let Some(best) = scores.first().cloned() else {
                ep.status = Status::GaveUp;
                return Ok(ended(ep, grounding, "the winner has no action left".into()));
            };
            let reason = format!(
                "{} wins the COS activation ({:.3}) and {} its actions ({:.3})",
                ep.bop.node(winner).iri,
                score[winner as usize],
                best.0,
                best.1
            );
            let action_scores = scores
                .iter()
                .map(|(a, s)| Scored {
                    node: a.to_string(),
                    activation: *s,
                })
                .collect();
            (
                winner,
                ep.bop.node(winner).iri.clone(),
                best.0,
                action_scores,
                reason,
            )
        };

        // The recursion of IV.B: the winner becomes a subgoal.
        if !ep.bop.node(winner).roles.dummy
            && winner != ep.goal_id
            && !ep.subgoals.contains(&winner)
        {
            ep.subgoals.push(winner);
            ep.bop.node_mut(winner).roles.subgoal = true;
        }
        if !ep.bop.node(winner).roles.dummy {
            ep.last_winner = Some(winner);
        }
        let epistemic = self.epistemic(&action)?;
        let recommendation = Recommendation {
            action: action.as_str().to_owned(),
            target: target.as_str().to_owned(),
            epistemic,
        };
        ep.last = Some((winner, action));
        ep.recommendations.push(recommendation.clone());
        Ok(Step {
            status: Status::Searching,
            recommendation: Some(recommendation),
            explanation: Explanation {
                reason,
                top_activations: top,
                action_activations: action_scores,
                subgoals: ep
                    .subgoals()
                    .iter()
                    .map(|s| s.as_str().to_owned())
                    .collect(),
                bop_size: ep.bop.len(),
                grounding,
                dummies: dummy_views(ep),
            },
        })
    }

    /// Whether a node may win the COS WTA (eq. 10): a live COS node with an
    /// action not yet carried out on it, other than the robot's place (and
    /// what contains it), and other than the goal unless the goal action is
    /// ontic.
    fn is_candidate(ep: &Episode, id: NodeId, containers: &[NodeId]) -> bool {
        let n = ep.bop.node(id);
        let where_robot_is = ep.location == Some(id) || containers.contains(&id);
        if !n.class.is_cos() || n.roles.removed || n.roles.dummy || where_robot_is {
            return false;
        }
        if id == ep.goal_id {
            return ep.goal_ontic && !ep.done.contains(&(id, ep.goal_action.clone()));
        }
        n.actions
            .iter()
            .any(|a| !ep.done.contains(&(id, a.action.clone())))
    }

    /// eq. (11): the Action-class activation of the winner's actions, with
    /// the winner at full activation. An action gets the winner's coupling
    /// weight plus, for every BoP edge of the winner through a relation
    /// coupled with that action, the edge weight times the other end's
    /// output. Best first; ties by action IRI.
    fn action_activation(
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
                    if matches!(e.kind, EdgeKind::Stored | EdgeKind::Inferred)
                        && self.schema.coupled_action(&e.predicate) == Some(&a.action)
                    {
                        s += e.weight.get() as f32 * output[other as usize];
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

    /// The anchors of perception: the robot's place when known (what it sees
    /// is near it), else every COS node of the BoP.
    fn anchors(&self, ep: &Episode) -> Vec<NodeId> {
        match ep.location {
            Some(l) => vec![l],
            None => ep
                .bop
                .live_by_iri()
                .into_iter()
                .filter(|&id| ep.bop.node(id).class.is_cos() && !ep.bop.node(id).roles.dummy)
                .collect(),
        }
    }

    /// Spatial locality and growth (Section IV.B): rings of wASN nodes
    /// around the anchors, each copied into the BoP, until `found` matches
    /// in one or `growth_limit` rings are grown. Returns the match and the
    /// ring it was found in.
    fn search_rings(
        &mut self,
        ep: &mut Episode,
        mut found: impl FnMut(&Episode, &[NamedNode]) -> Option<(NodeId, f64)>,
    ) -> Result<Option<(NodeId, f64, usize)>, EngineError> {
        let anchors: Vec<NamedNode> = self
            .anchors(ep)
            .iter()
            .map(|&id| ep.bop.node(id).iri.clone())
            .collect();
        let mut visited: HashSet<NamedNode> = anchors.iter().cloned().collect();
        let mut frontier = anchors;
        for hop in 1..=self.config.growth_limit {
            frontier = self.grow_ring(ep, &frontier, &mut visited)?;
            if let Some((id, sim)) = found(ep, &frontier) {
                return Ok(Some((id, sim, hop)));
            }
            if frontier.is_empty() {
                break;
            }
        }
        Ok(None)
    }

    /// Growth (Section IV.B): the next ring of wASN nodes around the
    /// anchors, copied into the BoP.
    fn grow_ring(
        &mut self,
        ep: &mut Episode,
        frontier: &[NamedNode],
        visited: &mut HashSet<NamedNode>,
    ) -> Result<Vec<NamedNode>, EngineError> {
        let mut ring = Vec::new();
        self.prefetch(frontier)?;
        let next: Vec<NamedNode> = frontier
            .iter()
            .flat_map(|f| self.neighbours[f].iter().map(|n| n.other.clone()))
            .filter(|o| !visited.contains(o))
            .collect();
        self.prefetch(&next)?;
        for f in frontier {
            let neighbours = self.neighbours_of(f)?.to_vec();
            for n in neighbours {
                if visited.insert(n.other.clone()) && self.add_node(ep, &n.other)?.is_some() {
                    ring.push(n.other.clone());
                }
            }
        }
        ring.sort_by(|a, b| a.as_str().cmp(b.as_str()));
        Ok(ring)
    }

    fn mark_input(ep: &mut Episode, label: &str, matched: NodeId, sim: f64) {
        let iri = ep.mint("input");
        let input = ep.bop.insert(Node {
            iri,
            class: NodeClass::Perception,
            roles: Roles {
                input: true,
                ..Roles::default()
            },
            actions: Vec::new(),
            features: vec![vec![label.to_owned()]],
            expanded: true,
        });
        ep.bop.insert_edge(Edge {
            from: input,
            to: matched,
            predicate: omrkf::HAS_FEATURE.into_owned(),
            weight: Weight::saturating(sim),
            kind: EdgeKind::Grounding,
        });
        ep.current_inputs.push(input);
        let best = ep.inputs_seen.entry(matched).or_insert(0.0);
        *best = best.max(sim);
        // A recognition that named the node (SIM = 1) has just done what
        // recognizeObject would do.
        if sim >= 1.0 {
            ep.done
                .insert((matched, omrkf::RECOGNIZE_OBJECT.into_owned()));
        }
        let goal = ep.goal_id;
        ep.subgoals.retain(|&s| s != matched || s == goal);
    }

    fn ground_named(
        &mut self,
        ep: &mut Episode,
        x: &NamedNode,
        time: &str,
        new_dummies: &mut Vec<NodeId>,
    ) -> Result<Grounding, EngineError> {
        let label = x.as_str().to_owned();
        // Temporal locality: the BoP first.
        if let Some(id) = ep.bop.id(x).filter(|&id| !ep.bop.node(id).roles.removed) {
            Self::mark_input(ep, &label, id, 1.0);
            return Ok(Grounding {
                input: label,
                matched: Some(x.as_str().to_owned()),
                sim: 1.0,
                via: "bop",
                growth: 0,
            });
        }
        // Spatial locality, then growth: rings around the anchors.
        let found = self.search_rings(ep, |ep, ring| {
            ring.contains(x)
                .then(|| (ep.bop.id(x).expect("grown"), 1.0))
        })?;
        if let Some((id, sim, hop)) = found {
            Self::mark_input(ep, &label, id, sim);
            return Ok(Grounding {
                input: label,
                matched: Some(x.as_str().to_owned()),
                sim,
                via: if hop == 1 { "neighbours" } else { "growth" },
                growth: hop,
            });
        }
        if !self.config.dummies {
            let id = self.add_node(ep, x)?.expect("validated COS node");
            self.expand(ep, id)?;
            Self::mark_input(ep, &label, id, 1.0);
            return Ok(Grounding {
                input: label,
                matched: Some(x.as_str().to_owned()),
                sim: 1.0,
                via: "accepted",
                growth: self.config.growth_limit,
            });
        }
        let class = self.info(x)?.class;
        self.make_dummy(ep, DummyInput::Named(x.clone()), class, time, new_dummies)?;
        Ok(Grounding {
            input: label,
            matched: None,
            sim: 0.0,
            via: "dummy",
            growth: self.config.growth_limit,
        })
    }

    fn ground_features(
        &mut self,
        ep: &mut Episode,
        elements: &[String],
        time: &str,
        new_dummies: &mut Vec<NodeId>,
    ) -> Result<Grounding, EngineError> {
        let label = elements.join(" ");
        let threshold = self.config.match_threshold;
        let try_match = |ep: &Episode, ids: &[NodeId]| {
            let models: Vec<Vec<Vec<String>>> = ids
                .iter()
                .map(|&id| ep.bop.node(id).features.clone())
                .collect();
            matching::best_match(elements, &models, threshold).map(|(i, s)| (ids[i], s))
        };
        let bop_cos: Vec<NodeId> = ep
            .bop
            .live_by_iri()
            .into_iter()
            .filter(|&id| ep.bop.node(id).class.is_cos())
            .collect();
        if let Some((id, s)) = try_match(ep, &bop_cos) {
            Self::mark_input(ep, &label, id, s);
            return Ok(Grounding {
                input: label,
                matched: Some(ep.bop.node(id).iri.as_str().to_owned()),
                sim: s,
                via: "bop",
                growth: 0,
            });
        }
        let found = self.search_rings(ep, |ep, ring| {
            let ids: Vec<NodeId> = ring.iter().filter_map(|f| ep.bop.id(f)).collect();
            try_match(ep, &ids)
        })?;
        if let Some((id, s, hop)) = found {
            Self::mark_input(ep, &label, id, s);
            return Ok(Grounding {
                input: label,
                matched: Some(ep.bop.node(id).iri.as_str().to_owned()),
                sim: s,
                via: if hop == 1 { "neighbours" } else { "growth" },
                growth: hop,
            });
        }
        if !self.config.dummies {
            return Ok(Grounding {
                input: label,
                matched: None,
                sim: 0.0,
                via: "unmatched",
                growth: self.config.growth_limit,
            });
        }
        self.make_dummy(
            ep,
            DummyInput::Features(elements.to_vec()),
            NodeClass::Object,
            time,
            new_dummies,
        )?;
        Ok(Grounding {
            input: label,
            matched: None,
            sim: 0.0,
            via: "dummy",
            growth: self.config.growth_limit,
        })
    }

    /// eq. (5–6): a dummy linked to the sensory input and to the previous
    /// winner, coupled with the strongest epistemic action of the input's
    /// class (wasn:Dummy's, an Object's, for an anonymous feature set).
    fn make_dummy(
        &mut self,
        ep: &mut Episode,
        input: DummyInput,
        class: NodeClass,
        time: &str,
        new_dummies: &mut Vec<NodeId>,
    ) -> Result<(), EngineError> {
        let actions = match &input {
            DummyInput::Named(x) => self.info(x)?.actions,
            DummyInput::Features(_) => {
                let inherited = self.classes.inherited(&[wasn::DUMMY.into_owned()]);
                self.coupled(inherited)?
            }
        };
        let action = actions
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
            );
        let input_iri = ep.mint("input");
        let label = describe_input(&input);
        let input_node = ep.bop.insert(Node {
            iri: input_iri,
            class: NodeClass::Perception,
            roles: Roles {
                input: true,
                ..Roles::default()
            },
            actions: Vec::new(),
            features: vec![vec![label]],
            expanded: true,
        });
        let iri = ep.mint("dummy");
        let node = ep.bop.insert(Node {
            iri,
            class,
            roles: Roles {
                dummy: true,
                ..Roles::default()
            },
            actions: vec![CoupledAction {
                action: action.clone(),
                weight: Weight::ONE,
                epistemic: true,
            }],
            features: match &input {
                DummyInput::Features(f) => vec![f.clone()],
                DummyInput::Named(_) => Vec::new(),
            },
            expanded: true,
        });
        ep.bop.insert_edge(Edge {
            from: node,
            to: input_node,
            predicate: wasn::DUMMY_FOR.into_owned(),
            weight: Weight::ONE,
            kind: EdgeKind::Dummy,
        });
        let winner = ep.last_winner;
        if let Some(w) = winner {
            ep.bop.insert_edge(Edge {
                from: node,
                to: w,
                predicate: wasn::DUMMY_OF.into_owned(),
                weight: Weight::ONE,
                kind: EdgeKind::Dummy,
            });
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
            time: time.to_owned(),
        });
        new_dummies.push(node);
        Ok(())
    }

    /// Resolves pending dummies with the re-observation: an input seen again
    /// is confirmed (merged, and its relation to where it was seen inferred);
    /// one not seen again was a false positive and is retracted.
    fn resolve_dummies(
        &mut self,
        ep: &mut Episode,
        named: &mut Vec<NamedNode>,
        features: &mut Vec<FeatureSet>,
        grounding: &mut Vec<Grounding>,
        time: &str,
    ) -> Result<(), EngineError> {
        let pending: Vec<usize> = (0..ep.dummies.len())
            .filter(|&i| ep.dummies[i].status == DummyStatus::Pending)
            .collect();
        for i in pending {
            let dummy = ep.dummies[i].clone();
            let confirmed: Option<(Option<NamedNode>, f64)> = match &dummy.input {
                DummyInput::Named(x) => named.iter().position(|n| n == x).map(|p| {
                    named.remove(p);
                    (Some(x.clone()), 1.0)
                }),
                DummyInput::Features(f) => {
                    let models = vec![vec![f.clone()]];
                    features
                        .iter()
                        .position(|g| {
                            matching::best_match(&g.elements, &models, self.config.match_threshold)
                                .is_some()
                        })
                        .map(|p| {
                            let g = features.remove(p);
                            (None, matching::sim(&g.elements, f))
                        })
                }
            };
            let label = describe_input(&dummy.input);
            match confirmed {
                Some((individual, sim)) => {
                    // Merge: the individual (or, for an unknown object, the
                    // dummy itself) joins the BoP as a confirmed input.
                    let target = match &individual {
                        Some(x) => self.add_node(ep, x)?.expect("validated COS node"),
                        None => {
                            ep.bop.node_mut(dummy.node).roles.dummy = false;
                            dummy.node
                        }
                    };
                    ep.bop.node_mut(dummy.input_node).roles.removed = true;
                    if individual.is_some() {
                        ep.bop.node_mut(dummy.node).roles.removed = true;
                    }
                    // Where it was seen: the robot's place, else the winner
                    // the dummy was linked to.
                    let anchor = ep.location.or(dummy.winner).filter(|&a| a != target);
                    if let Some(a) = anchor {
                        let predicate = omrkf::NEAR.into_owned();
                        let weight = self.store.mean_weight(&predicate)?;
                        ep.bop.insert_edge(Edge {
                            from: target,
                            to: a,
                            predicate: predicate.clone(),
                            weight,
                            kind: EdgeKind::Inferred,
                        });
                        ep.inferred.push(Inferred {
                            triple: Triple::new(
                                ep.bop.node(target).iri.clone(),
                                predicate,
                                ep.bop.node(a).iri.clone(),
                            ),
                            weight,
                            time: time.to_owned(),
                        });
                    }
                    Self::mark_input(ep, &label, target, sim);
                    let d = &mut ep.dummies[i];
                    d.status = DummyStatus::Merged;
                    d.merged_with = Some(ep.bop.node(target).iri.clone());
                    grounding.push(Grounding {
                        input: label,
                        matched: Some(ep.bop.node(target).iri.as_str().to_owned()),
                        sim,
                        via: "confirmed",
                        growth: 0,
                    });
                }
                None => {
                    ep.bop.node_mut(dummy.node).roles.removed = true;
                    ep.bop.node_mut(dummy.input_node).roles.removed = true;
                    ep.dummies[i].status = DummyStatus::Retracted;
                    grounding.push(Grounding {
                        input: label,
                        matched: None,
                        sim: 0.0,
                        via: "retracted",
                        growth: 0,
                    });
                }
            }
        }
        Ok(())
    }

    // ---------------------------------------------------------------- phase 3

    /// Knowledge acquisition (Section IV.C): eq. (12) on the episode's edges,
    /// merged relations written to the wASN, all in one transaction.
    ///
    /// On success (t = 1) the stored BoP edges linked to an input node are
    /// updated with `A_j` the input's SIM; on failure (t = 0) every stored
    /// BoP edge is, with `A_j` the larger output of its two ends.
    ///
    /// # Errors
    /// [`EngineError::Finished`] for a second outcome; storage failures
    /// (nothing is written then).
    pub fn outcome(
        &mut self,
        ep: &mut Episode,
        success: bool,
    ) -> Result<(Acquisition, Vec<WeightUpdate>), EngineError> {
        if ep.outcome.is_some() {
            return Err(EngineError::Finished);
        }
        let eta = self.config.learning_rate;
        let target = if success { 1.0 } else { 0.0 };
        let mut updates = Vec::new();
        let mut changes = Vec::new();
        let mut seen = HashSet::new();
        for e in ep.bop.live_edges() {
            if e.kind != EdgeKind::Stored {
                continue;
            }
            let a_j = if success {
                let a = ep.inputs_seen.get(&e.from).copied();
                let b = ep.inputs_seen.get(&e.to).copied();
                match (a, b) {
                    (None, None) => continue,
                    (a, b) => a.unwrap_or(0.0).max(b.unwrap_or(0.0)),
                }
            } else {
                let o =
                    |id: NodeId| f64::from(ep.last_output.get(id as usize).copied().unwrap_or(0.0));
                o(e.from).max(o(e.to)).clamp(0.0, 1.0)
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
        ep.outcome = Some(success);
        Ok((
            Acquisition {
                success,
                changes,
                inferred,
            },
            updates,
        ))
    }
}

/// The most reliable chain from any of `from` to `to`, both ends included,
/// not through `avoid`; `[to]` alone when unreachable. A hop costs
/// `0.1 − ln w`: strong relations are the way (spatial locality "is
/// reflected in a high weight value", IV.B), and among equally strong ways
/// the shorter wins.
fn shortest_path(graph: &Csr, from: &[u32], to: u32, avoid: &[u32]) -> Vec<u32> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = graph.node_count();
    let mut cost = vec![f64::INFINITY; n];
    let mut parent = vec![u32::MAX; n];
    let mut blocked = vec![false; n];
    for &a in avoid {
        if a != to {
            blocked[a as usize] = true;
        }
    }
    let mut heap = BinaryHeap::new();
    for &f in from {
        cost[f as usize] = 0.0;
        parent[f as usize] = f;
        heap.push(Reverse((OrderedCost(0.0), f)));
    }
    while let Some(Reverse((OrderedCost(c), v))) = heap.pop() {
        if v == to {
            break;
        }
        if c > cost[v as usize] {
            continue;
        }
        for (u, w) in graph.incoming(v) {
            if blocked[u as usize] {
                continue;
            }
            let next = c + 0.1 - f64::from(w.max(0.01)).ln();
            if next < cost[u as usize] {
                cost[u as usize] = next;
                parent[u as usize] = v;
                heap.push(Reverse((OrderedCost(next), u)));
            }
        }
    }
    if parent[to as usize] == u32::MAX {
        return vec![to];
    }
    let mut path = vec![to];
    let mut v = to;
    while parent[v as usize] != v {
        v = parent[v as usize];
        path.push(v);
    }
    path.reverse();
    path
}

/// A total order on path costs (never NaN: sums of finite terms).
#[derive(Debug, Clone, Copy, PartialEq)]
struct OrderedCost(f64);

impl Eq for OrderedCost {}

impl PartialOrd for OrderedCost {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for OrderedCost {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The step of an episode that has ended (goal reached or given up): no
/// recommendation, the grounding and why.
fn ended(ep: &Episode, grounding: Vec<Grounding>, reason: String) -> Step {
    Step {
        status: ep.status,
        recommendation: None,
        explanation: Explanation {
            reason,
            bop_size: ep.bop.len(),
            grounding,
            dummies: dummy_views(ep),
            subgoals: ep
                .subgoals()
                .iter()
                .map(|s| s.as_str().to_owned())
                .collect(),
            ..Explanation::default()
        },
    }
}

fn describe_input(input: &DummyInput) -> String {
    match input {
        DummyInput::Named(x) => x.as_str().to_owned(),
        DummyInput::Features(f) => format!("features [{}]", f.join(", ")),
    }
}

fn dummy_views(ep: &Episode) -> Vec<DummyView> {
    ep.dummies
        .iter()
        .map(|d| DummyView {
            iri: ep.bop.node(d.node).iri.as_str().to_owned(),
            input: describe_input(&d.input),
            winner: d.winner.map(|w| ep.bop.node(w).iri.as_str().to_owned()),
            status: d.status.name(),
        })
        .collect()
}

/// Builds the quads of an outcome: weight updates on existing or new
/// reifiers and inferred statements with provenance, for one transaction.
///
/// # Errors
/// On storage failures while looking up reifiers.
pub fn acquisition_quads(
    store: &Store,
    episode: &Episode,
    updates: &[WeightUpdate],
    time: &str,
) -> Result<(Vec<oxigraph::model::Quad>, Vec<oxigraph::model::Quad>), StoreError> {
    use oxigraph::model::{BlankNode, GraphName, Literal, NamedOrBlankNode, Quad, Term};
    let dt = |t: &str| Literal::new_typed_literal(t, oxigraph::model::vocab::xsd::DATE_TIME);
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
        insert.push(Quad::new(r.clone(), wasn::UPDATED_AT, dt(time), g.clone()));
        insert.push(Quad::new(
            r.clone(),
            wasn::EPISODE,
            episode.iri.clone(),
            g.clone(),
        ));
    };
    for u in updates {
        let reifiers = store.reifiers(&u.triple)?;
        if reifiers.is_empty() {
            let r: NamedOrBlankNode = BlankNode::default().into();
            insert.push(Quad::new(
                r.clone(),
                oxigraph::model::vocab::rdf::REIFIES,
                Term::Triple(Box::new(u.triple.clone())),
                g.clone(),
            ));
            annotate(&r, u.weight, &mut insert);
        }
        for (r, _) in &reifiers {
            for p in [wasn::WEIGHT, wasn::UPDATED_AT, wasn::EPISODE] {
                remove.extend(store.default_graph_quads(Some(r), Some(&p.into_owned()), None)?);
            }
            annotate(r, u.weight, &mut insert);
        }
    }
    for inf in &episode.inferred {
        insert.push(Quad::new(
            inf.triple.subject.clone(),
            inf.triple.predicate.clone(),
            inf.triple.object.clone(),
            g.clone(),
        ));
        let r: NamedOrBlankNode = BlankNode::default().into();
        insert.push(Quad::new(
            r.clone(),
            oxigraph::model::vocab::rdf::REIFIES,
            Term::Triple(Box::new(inf.triple.clone())),
            g.clone(),
        ));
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
            dt(&inf.time),
            g.clone(),
        ));
        insert.push(Quad::new(
            r.clone(),
            wasn::EPISODE,
            episode.iri.clone(),
            g.clone(),
        ));
    }
    Ok((insert, remove))
}
