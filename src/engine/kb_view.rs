//! The engine's view of the wASN: what it has read from the store, kept so
//! that a node is fetched once per engine, and the array snapshot of the
//! whole wASN the initial deliberation spreads over.
//!
//! Architecture invariant: every store read of the engine goes through
//! here; after an acquisition, [`KbView::learned`] brings the caches up to
//! date (the snapshot patched in place, changed neighbour lists dropped).

use super::EngineError;
use crate::algo::activation::Csr;
use crate::model::{
    ActionRules, ClassIndex, CoupledAction, Couplings, Neighbour, NodeClass, RelationSchema,
    Weight, WeightUpdate,
};
use crate::store::{NodeFacts, Store};
use crate::vocab::omrkf;
use oxigraph::model::{NamedNode, NamedOrBlankNode, Term, Triple};
use std::collections::HashMap;

/// The whole wASN as arrays, for the initial deliberation (Section IV.A).
#[derive(Debug, Clone)]
pub(super) struct Snapshot {
    pub(super) ids: HashMap<NamedNode, u32>,
    pub(super) iris: Vec<NamedNode>,
    pub(super) csr: Csr,
    /// The pairs joined by more than one relation, with each one's weight.
    parallel: HashMap<(u32, u32), Vec<(NamedNode, f32)>>,
}

/// What the engine knows of one node: its class, coupled actions and
/// model feature sets.
#[derive(Debug, Clone)]
pub(super) struct NodeInfo {
    pub(super) class: NodeClass,
    pub(super) types: Vec<NamedNode>,
    pub(super) actions: Vec<CoupledAction>,
    pub(super) features: Vec<Vec<String>>,
}

/// The store and what has been read from it.
pub(super) struct KbView<'s> {
    pub(super) store: &'s Store,
    pub(super) schema: RelationSchema,
    classes: ClassIndex,
    rules: HashMap<NamedNode, ActionRules>,
    epistemic: HashMap<NamedNode, bool>,
    snapshot: Option<Snapshot>,
    neighbours: HashMap<NamedNode, Vec<Neighbour>>,
    info: HashMap<NamedNode, NodeInfo>,
}

/// The strongest of several parallel relations: one association per pair.
fn strongest_relation(ws: &[(NamedNode, f32)]) -> f32 {
    ws.iter().map(|x| x.1).fold(0.0, f32::max)
}

impl<'s> KbView<'s> {
    pub(super) fn new(store: &'s Store) -> Result<Self, EngineError> {
        Ok(Self {
            store,
            schema: store.relation_schema()?,
            classes: store.class_index()?,
            rules: store.action_rules()?,
            epistemic: HashMap::new(),
            snapshot: None,
            neighbours: HashMap::new(),
            info: HashMap::new(),
        })
    }

    /// What `action` needs before a robot can carry it out.
    pub(super) fn rules(&self, action: &NamedNode) -> Option<&ActionRules> {
        self.rules.get(action)
    }

    /// Whether an individual of `types` is a `class`.
    pub(super) fn is_a(&self, types: &[NamedNode], class: &NamedNode) -> bool {
        self.classes.is_a(types, class.as_ref())
    }

    /// The class, actions and features of `iri`, one query on a miss.
    pub(super) fn info(&mut self, iri: &NamedNode) -> Result<NodeInfo, EngineError> {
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

    fn info_from(&mut self, facts: NodeFacts) -> Result<NodeInfo, EngineError> {
        let class = self.classes.node_class(&facts.types);
        let mut actions = Vec::new();
        let mut features = Vec::new();
        if class.is_cos() {
            // An individual's own coupling overrides its classes'.
            let merged = self
                .classes
                .effective_couplings(&facts.types, &facts.actions);
            actions = self.coupled(merged)?;
            features = facts.features;
        }
        Ok(NodeInfo {
            class,
            types: facts.types,
            actions,
            features,
        })
    }

    /// The actions coupled with the classes of `types` (a dummy's, say).
    pub(super) fn class_actions(
        &mut self,
        types: &[NamedNode],
    ) -> Result<Vec<CoupledAction>, EngineError> {
        let inherited = self.classes.inherited(types);
        self.coupled(inherited)
    }

    fn coupled(&mut self, actions: Couplings) -> Result<Vec<CoupledAction>, EngineError> {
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

    /// Whether `action` is an `omrkf:EpistemicAction`.
    pub(super) fn epistemic(&mut self, action: &NamedNode) -> Result<bool, EngineError> {
        if let Some(&e) = self.epistemic.get(action) {
            return Ok(e);
        }
        let e = self.store.is_epistemic(action)?;
        self.epistemic.insert(action.clone(), e);
        Ok(e)
    }

    /// Fetches in one query each the neighbours and the facts of the nodes
    /// not cached yet: a growth ring costs two round trips, not two per node.
    pub(super) fn prefetch(&mut self, iris: &[NamedNode]) -> Result<(), EngineError> {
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

    /// The weighted wASN neighbours of `iri`.
    pub(super) fn neighbours_of(&mut self, iri: &NamedNode) -> Result<&[Neighbour], EngineError> {
        if !self.neighbours.contains_key(iri) {
            let list = self.store.neighbours(iri, &self.schema)?;
            self.neighbours.insert(iri.clone(), list);
        }
        Ok(&self.neighbours[iri])
    }

    /// The neighbours of a node already fetched (by [`Self::prefetch`]).
    pub(super) fn fetched(&self, iri: &NamedNode) -> &[Neighbour] {
        &self.neighbours[iri]
    }

    /// Fails unless `iri` is a known COS individual.
    pub(super) fn require_cos(&mut self, iri: &NamedNode) -> Result<NodeInfo, EngineError> {
        self.store.require(iri)?;
        self.cos(iri)
    }

    /// Fails unless `iri`, known, is a COS individual.
    pub(super) fn cos(&mut self, iri: &NamedNode) -> Result<NodeInfo, EngineError> {
        let info = self.info(iri)?;
        if info.class.is_cos() {
            Ok(info)
        } else {
            Err(EngineError::NotCos(iri.as_str().to_owned()))
        }
    }

    /// The snapshot of the whole wASN, built on first use.
    pub(super) fn snapshot(&mut self) -> Result<&Snapshot, EngineError> {
        if self.snapshot.is_none() {
            self.snapshot = Some(self.build_snapshot()?);
        }
        Ok(self.snapshot.as_ref().expect("just built"))
    }

    fn build_snapshot(&self) -> Result<Snapshot, EngineError> {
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
            pairs
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push((e.predicate.clone(), e.weight.get() as f32));
        }
        // In id order: the pass sums in the same order every run.
        let mut keys: Vec<(u32, u32)> = pairs.keys().copied().collect();
        keys.sort_unstable();
        let mut list = Vec::with_capacity(pairs.len() * 2);
        for (a, b) in keys {
            let w = strongest_relation(&pairs[&(a, b)]);
            list.push((a, b, w));
            if a != b {
                list.push((b, a, w));
            }
        }
        pairs.retain(|_, ws| ws.len() > 1);
        let csr = Csr::from_edges(iris.len(), &list);
        Ok(Snapshot {
            ids,
            iris,
            csr,
            parallel: pairs,
        })
    }

    /// Brings the caches up to date with an applied acquisition: the
    /// snapshot's weights are patched in place (no rescan of the store) and
    /// the changed nodes' neighbour lists are refetched on demand. New edges
    /// (inferred relations) make the snapshot rebuild and their ends'
    /// neighbour lists refetch.
    pub(super) fn learned(&mut self, updates: &[WeightUpdate], inferred: &[Triple]) {
        let mut ok = inferred.is_empty();
        // The ends of a new edge have a neighbour more than their cached
        // lists say.
        for t in inferred {
            if let (NamedOrBlankNode::NamedNode(s), Term::NamedNode(o)) = (&t.subject, &t.object) {
                self.neighbours.remove(s);
                self.neighbours.remove(o);
            }
        }
        for u in updates {
            let (NamedOrBlankNode::NamedNode(s), Term::NamedNode(o)) =
                (&u.triple.subject, &u.triple.object)
            else {
                continue;
            };
            self.neighbours.remove(s);
            self.neighbours.remove(o);
            if ok {
                if let Some(snapshot) = self.snapshot.as_mut() {
                    ok = snapshot.patch(s, &u.triple.predicate, o, u.weight);
                }
            }
        }
        if !ok {
            self.snapshot = None;
        }
    }
}

impl Snapshot {
    /// Sets the weight of `s p o` in both directions; false when the pair
    /// is not in the snapshot (it must be rebuilt then).
    fn patch(&mut self, s: &NamedNode, p: &NamedNode, o: &NamedNode, weight: Weight) -> bool {
        let (Some(&a), Some(&b)) = (self.ids.get(s), self.ids.get(o)) else {
            return false;
        };
        let mut w = weight.get() as f32;
        if let Some(ws) = self.parallel.get_mut(&(a.min(b), a.max(b))) {
            for x in ws.iter_mut().filter(|x| x.0 == *p) {
                x.1 = w;
            }
            w = strongest_relation(ws);
        }
        self.csr.set_weight(a, b, w) && (a == b || self.csr.set_weight(b, a, w))
    }
}
