//! The engine's view of the wASN: what it has read from the store, kept so
//! that a node is fetched once per engine, and the array snapshot of the
//! whole wASN the initial deliberation spreads over.
//!
//! Architecture invariant: every store read of the engine goes through
//! here; after an acquisition, [`KbView::learned`] brings the caches up to
//! date (the snapshot patched in place, changed neighbour lists dropped).

use super::EngineError;
use super::sightings::Kind;
use super::snapshot::{Edge, Snapshot};
use crate::model::{
    ActionRules, ClassIndex, CoupledAction, Couplings, Neighbour, NodeClass, RelationSchema,
    Weight, WeightUpdate,
};
use crate::store::{NodeFacts, Store};
use crate::vocab::omrkf;
use oxigraph::model::{NamedNode, NamedOrBlankNode, Term, Triple};
use std::collections::{HashMap, HashSet};
use std::sync::Arc;

/// What the engine knows of one node: its class, coupled actions and
/// model feature sets.
#[derive(Debug, Clone)]
pub(super) struct NodeInfo {
    pub(super) class: NodeClass,
    pub(super) types: Arc<[NamedNode]>,
    pub(super) actions: Arc<[CoupledAction]>,
    pub(super) features: Arc<[Vec<String>]>,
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
    /// The nodes of `info` that state actions of their own: eq. (12) can
    /// weigh those couplings (`omrkf:hasAction` is a relation of the
    /// wASN), so they are read again after learning.
    own_actions: std::collections::HashSet<NamedNode>,
    /// IRIs the store was seen to know (a perceived object is checked at
    /// every request; an IRI stays known while the caches hold).
    known: std::collections::HashSet<NamedNode>,
    /// The wASN's mean weight per predicate (a dummy's prior, V.A).
    means: HashMap<NamedNode, Weight>,
    /// The individuals asserted of a class, as read (at most 64, and
    /// whether more), for grounding detections far from the robot.
    individuals: HashMap<NamedNode, (Vec<NamedNode>, bool)>,
    /// Other robots' learning writes, and every robot's, when the caches
    /// were last known good (a remote store's; `None`: not asked yet, or
    /// embedded).
    others: Option<(u64, u64)>,
    /// A check made while the robot acted (`Config::answer_first`):
    /// whether it dropped the caches, for the next cycle to take.
    ahead: Option<bool>,
    /// The places a node's beliefs of a kind name (`sightings::places`,
    /// keyed by the kind's name), as read: learning changes them, so they
    /// go with the node's neighbour list.
    beliefs: HashMap<(&'static str, NamedNode), Vec<(NamedNode, f64)>>,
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
            own_actions: std::collections::HashSet::new(),
            known: std::collections::HashSet::new(),
            others: None,
            ahead: None,
            beliefs: HashMap::new(),
            means: HashMap::new(),
            individuals: HashMap::new(),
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

    /// Whether `class` is a class of contexts, objects or spaces.
    pub(super) fn is_cos_class(&self, class: &NamedNode) -> bool {
        self.class_of(class).is_cos()
    }

    /// The knowledge class of an individual of `class`.
    pub(super) fn class_of(&self, class: &NamedNode) -> NodeClass {
        self.classes.node_class(std::slice::from_ref(class))
    }

    /// `class` and every class the index knows under it, in IRI order.
    pub(super) fn subclasses(&self, class: &NamedNode) -> Vec<NamedNode> {
        let mut out: Vec<NamedNode> = self
            .classes
            .supers
            .iter()
            .filter(|(_, s)| s.contains(class))
            .map(|(t, _)| t.clone())
            .collect();
        out.push(class.clone());
        out.sort_by(|a, b| a.as_str().cmp(b.as_str()));
        out.dedup();
        out
    }

    /// The class, actions and features of `iri`, one query on a miss.
    pub(super) fn info(&mut self, iri: &NamedNode) -> Result<NodeInfo, EngineError> {
        if let Some(i) = self.info.get(iri) {
            return Ok(i.clone());
        }
        // One query per node; classes and their couplings come from the
        // in-memory class index.
        let facts = self.store.node_facts(iri)?;
        self.keep_info(iri.clone(), facts)
    }

    fn keep_info(&mut self, iri: NamedNode, facts: NodeFacts) -> Result<NodeInfo, EngineError> {
        if !facts.actions.is_empty() {
            self.own_actions.insert(iri.clone());
        }
        let info = self.info_from(facts)?;
        self.info.insert(iri, info.clone());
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
            types: facts.types.into(),
            actions: actions.into(),
            features: features.into(),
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
        self.prefetch_neighbours(iris)?;
        self.prefetch_facts(iris)
    }

    /// Fetches in one query the facts of the nodes not cached yet.
    pub(super) fn prefetch_facts(&mut self, iris: &[NamedNode]) -> Result<(), EngineError> {
        self.prefetch_kept(iris, true)
    }

    fn prefetch_kept(&mut self, iris: &[NamedNode], untyped: bool) -> Result<(), EngineError> {
        for (n, facts) in self.store.node_facts_batch(&uncached(iris, &self.info))? {
            if untyped || !facts.types.is_empty() {
                self.keep_info(n, facts)?;
            }
        }
        Ok(())
    }

    /// [`Self::prefetch_facts`] of what a request names (a goal, what is
    /// seen), keeping only typed nodes: an IRI the store does not know yet
    /// may be written by this engine's own outcome and is read again then.
    pub(super) fn prefetch_named(&mut self, iris: &[NamedNode]) -> Result<(), EngineError> {
        self.prefetch_kept(iris, false)
    }

    /// Reads in one query the individuals of the classes not cached yet.
    pub(super) fn prefetch_individuals(
        &mut self,
        classes: &[NamedNode],
    ) -> Result<(), EngineError> {
        let missing = uncached(classes, &self.individuals);
        self.individuals
            .extend(self.store.individuals_by_class(&missing)?);
        Ok(())
    }

    /// The individuals of any of `classes` (prefetched), in IRI order and
    /// without repeats, and whether some class has more than were read.
    pub(super) fn individuals_of(
        &mut self,
        classes: &[NamedNode],
    ) -> Result<(Vec<NamedNode>, bool), EngineError> {
        self.prefetch_individuals(classes)?;
        let mut out = Vec::new();
        let mut more = false;
        for c in classes {
            let (xs, m) = &self.individuals[c];
            out.extend(xs.iter().cloned());
            more |= *m;
        }
        out.sort_by(|a, b| a.as_str().cmp(b.as_str()));
        out.dedup();
        Ok((out, more))
    }

    /// Fetches in one query the neighbours of the nodes not cached yet.
    pub(super) fn prefetch_neighbours(&mut self, iris: &[NamedNode]) -> Result<(), EngineError> {
        let missing = uncached(iris, &self.neighbours);
        let read = self
            .store
            .neighbours_beside(&missing, &self.schema, &self.neighbours)?;
        for (n, list) in read {
            self.neighbours.insert(n, list);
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
        if !self.exists(iri)? {
            self.store.require(iri)?;
        }
        self.cos(iri)
    }

    /// Whether the knowledge base uses `iri` ([`Store::exists`]), asked once
    /// per IRI it knows.
    pub(super) fn exists(&mut self, iri: &NamedNode) -> Result<bool, EngineError> {
        // A node read with a type (by a growth ring, or ahead) is known.
        if self.known.contains(iri) || self.info.get(iri).is_some_and(|i| !i.types.is_empty()) {
            return Ok(true);
        }
        // The facts first: a typed node is known, and the cycle reads its
        // facts next (one request, not two, for a thing seen where no ring
        // read it). An untyped answer is not kept.
        if !self.info.contains_key(iri) {
            let facts = self.store.node_facts(iri)?;
            if !facts.types.is_empty() {
                self.keep_info(iri.clone(), facts)?;
                return Ok(true);
            }
        }
        let known = self.store.exists(iri)?;
        if known {
            self.known.insert(iri.clone());
        }
        Ok(known)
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

    /// Drops what was read of the wASN that other robots' learning can
    /// change, when they have learnt since (a remote store shared by a
    /// fleet); whether it did. Learning (eq. 12, a merge's relations, a
    /// new individual) changes relations, their weights and the members of
    /// classes, so the neighbour lists, the classes' individuals and the
    /// facts of nodes that state their own actions go, of the nodes the
    /// learning writes recorded as touched (all of them when a write left
    /// no record), and the snapshot. Other nodes' types, actions and
    /// features, the nodes known
    /// to exist, the predicates' mean weights (moved by at most η over the
    /// predicate's edge count per change, as the engine's own learning
    /// moves them) and the ontology stay. One request on a remote store,
    /// none on an embedded one.
    pub(super) fn refresh(&mut self) -> Result<bool, EngineError> {
        self.ahead = None;
        self.ask_others()
    }

    /// [`Self::refresh`] while the robot acts: the next cycle takes its
    /// answer ([`Self::refresh_in_cycle`]) and asks nothing.
    pub(super) fn refresh_ahead(&mut self) -> Result<bool, EngineError> {
        let dropped = self.ask_others()?;
        self.ahead = Some(self.ahead.unwrap_or(false) || dropped);
        Ok(dropped)
    }

    /// A cycle's check: the one made while the robot acted, or else one
    /// asked now.
    pub(super) fn refresh_in_cycle(&mut self) -> Result<bool, EngineError> {
        match self.ahead.take() {
            Some(dropped) => Ok(dropped),
            None => self.ask_others(),
        }
    }

    fn ask_others(&mut self) -> Result<bool, EngineError> {
        let since = self.others.map(|(_, sequence)| sequence);
        let Some(now) = self.store.others_learning(since)? else {
            return Ok(false);
        };
        let moved = self.others.is_some_and(|(others, _)| others != now.others);
        if moved {
            self.drop_learnt(now.touched.as_ref());
        }
        self.others = Some((now.others, now.sequence));
        Ok(moved)
    }

    /// Drops what other robots' learning changed: the reads of the nodes
    /// its writes recorded as touched, or, when one left no record, every
    /// read that learning can change.
    fn drop_learnt(&mut self, touched: Option<&HashSet<NamedNode>>) {
        self.snapshot = None;
        let Some(touched) = touched else {
            self.neighbours.clear();
            self.individuals.clear();
            self.beliefs.clear();
            for iri in self.own_actions.drain() {
                self.info.remove(&iri);
            }
            return;
        };
        self.beliefs.retain(|(_, of), _| !touched.contains(of));
        for iri in touched {
            self.neighbours.remove(iri);
            self.individuals.remove(iri);
            if self.own_actions.remove(iri) {
                self.info.remove(iri);
            }
        }
    }

    /// The places `of`'s beliefs of `kind` name, with their weights, read
    /// once until learning changes them.
    pub(super) fn beliefs(
        &mut self,
        kind: &Kind,
        of: &NamedNode,
    ) -> Result<&[(NamedNode, f64)], EngineError> {
        let key = (kind.name(), of.clone());
        if !self.beliefs.contains_key(&key) {
            let places = super::sightings::places(self.store, kind, of)?;
            self.beliefs.insert(key.clone(), places);
        }
        Ok(&self.beliefs[&key])
    }

    /// The wASN's mean weight of `predicate`, the prior of a relation a
    /// dummy's merge infers (V.A): a scan of the predicate's weights, so
    /// read once per engine (and again after other robots learnt), not at
    /// every merge. The engine's own learning moves it by at most η per
    /// changed edge over the predicate's edge count, which it ignores
    /// (`docs/algorithm.md`, "Reading ahead").
    pub(super) fn mean_weight(&mut self, predicate: &NamedNode) -> Result<Weight, EngineError> {
        if let Some(&w) = self.means.get(predicate) {
            return Ok(w);
        }
        let w = self.store.mean_weight(predicate)?;
        self.means.insert(predicate.clone(), w);
        Ok(w)
    }

    /// The caches' sizes.
    pub(super) fn reads(&self) -> super::Reads {
        super::Reads {
            neighbour_lists: self.neighbours.len(),
            snapshot_nodes: self.snapshot.as_ref().map(|s| s.iris.len()),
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
        let edges: Vec<Edge> = self
            .store
            .all_edges(&self.schema)?
            .into_iter()
            .map(|e| (e.subject, e.predicate, e.object, e.weight.get() as f32))
            .collect();
        Ok(Snapshot::build(&edges, None))
    }

    /// Brings the caches up to date with an applied acquisition: the
    /// snapshot's weights are patched in place (no rescan of the store) and
    /// the changed nodes' neighbour lists are refetched on demand. New edges
    /// (inferred relations) make the snapshot rebuild and their ends'
    /// neighbour lists refetch.
    pub(super) fn learned(&mut self, updates: &[WeightUpdate], inferred: &[Triple]) {
        // An outcome may have confirmed a new individual of a class, and
        // writes its episode's sightings and habits.
        self.individuals.clear();
        self.beliefs.clear();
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
            if u.triple.predicate == omrkf::HAS_ACTION && self.own_actions.remove(s) {
                self.info.remove(s);
            }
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

/// The IRIs of `iris` that `cache` lacks, in IRI order and without
/// repeats: what one batched read fetches.
fn uncached<V>(iris: &[NamedNode], cache: &HashMap<NamedNode, V>) -> Vec<NamedNode> {
    let mut out: Vec<NamedNode> = iris
        .iter()
        .filter(|i| !cache.contains_key(*i))
        .cloned()
        .collect();
    out.sort_by(|a, b| a.as_str().cmp(b.as_str()));
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::super::fixture::{self, iri};
    use super::super::sightings::{HABIT, SIGHTING};
    use super::KbView;
    use std::collections::HashSet;

    /// A sighting of `of` at `at`, as an episode's outcome writes one.
    fn sight(store: &crate::store::Store, of: &str, at: &str) {
        let ttl = format!(
            "@prefix t: <{}> . @prefix wasn: <https://w3id.org/wasn#> .\n\
             t:seen_{of} a wasn:Sighting ; wasn:sightingOf t:{of} ; wasn:seenAt t:{at} ;\n\
             wasn:weight 0.9 ; <http://www.w3.org/1999/02/22-rdf-syntax-ns#reifies> <<( t:{of} wasn:seenAt t:{at} )>> .",
            fixture::NS
        );
        store.load_turtle("sighting.ttl", &ttl).expect("a sighting");
    }

    fn places(kb: &mut KbView<'_>, of: &str) -> Vec<String> {
        let read = kb.beliefs(&SIGHTING, &iri(of)).expect("read");
        read.iter().map(|(p, _)| p.as_str().to_owned()).collect()
    }

    #[test]
    fn a_named_thing_is_known_by_its_facts_and_an_unknown_one_is_not_kept() {
        let store = fixture::store();
        let mut kb = KbView::new(&store).expect("a view");
        let (mug, ghost) = (iri("Mug_3"), iri("Ghost_1"));
        // One read gives the mug's existence and its facts.
        assert!(kb.exists(&mug).expect("read"));
        assert!(kb.info.get(&mug).is_some_and(|i| !i.types.is_empty()));
        // An IRI the store does not know is not kept as a node without a
        // type: the engine's own outcome may write it.
        assert!(!kb.exists(&ghost).expect("read"));
        assert!(!kb.info.contains_key(&ghost));
        kb.prefetch_named(&[iri("Tin_3"), ghost.clone()])
            .expect("read");
        assert!(kb.info.contains_key(&iri("Tin_3")));
        assert!(!kb.info.contains_key(&ghost));
    }

    #[test]
    fn beliefs_are_read_once_and_again_only_after_learning_touched_their_node() {
        let store = fixture::store();
        let mut kb = KbView::new(&store).expect("a view");
        assert!(places(&mut kb, "Mug_1").is_empty());
        assert!(places(&mut kb, "Tin_1").is_empty());
        kb.beliefs(&HABIT, &iri("Shelf_1")).expect("read");
        sight(&store, "Mug_1", "Spot_3");
        sight(&store, "Tin_1", "Spot_4");
        // Cached: what the store holds now is not read yet.
        assert!(places(&mut kb, "Mug_1").is_empty());
        // Learning that touched the mug drops its beliefs, not the tin's.
        let touched: HashSet<_> = [iri("Mug_1")].into_iter().collect();
        kb.drop_learnt(Some(&touched));
        assert_eq!(places(&mut kb, "Mug_1"), [iri("Spot_3").as_str()]);
        assert!(places(&mut kb, "Tin_1").is_empty());
        // A write that named no nodes drops every belief read.
        kb.drop_learnt(None);
        assert_eq!(places(&mut kb, "Tin_1"), [iri("Spot_4").as_str()]);
        // The engine's own outcome writes its sightings: all go.
        kb.beliefs(&HABIT, &iri("Shelf_1")).expect("read");
        kb.learned(&[], &[]);
        assert!(kb.beliefs.is_empty());
    }
}
