//! The Board of Processing (Section III.C): the working-memory subgraph of
//! one episode, interned to dense ids.
//!
//! Architecture invariant: a BoP holds a subset of the wASN's nodes and
//! edges plus the episode's own input, dummy and inferred nodes and edges; ids
//! are never reused (a retracted node is marked removed), so ids recorded in
//! the episode stay valid. No IO here: the engine fetches from the store.

use crate::algo::activation::Csr;
use crate::model::{CoupledAction, NodeClass, Weight};
use oxigraph::model::NamedNode;
use std::collections::{HashMap, HashSet};
use std::sync::Arc;

/// Dense node id inside one BoP.
pub type NodeId = u32;

/// Where an edge comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EdgeKind {
    /// A triple of the wASN, copied with its weight.
    Stored,
    /// A relation the episode inferred (a merged dummy, Section V.A).
    Inferred,
    /// A triple of the wASN that an earlier episode inferred
    /// (`wasn:inferred`): stored and weighted like [`EdgeKind::Stored`],
    /// but a lead on where to look, not a record of what is seen where.
    Learnt,
    /// `input hasFeature node`, weighted by SIM (eq. 7).
    Grounding,
    /// A dummy's link to its input or to the previous winner (eq. 6).
    Dummy,
}

impl EdgeKind {
    /// A triple of the wASN (authored or learnt), the edges eq. (12) updates.
    #[must_use]
    pub fn in_store(self) -> bool {
        matches!(self, Self::Stored | Self::Learnt)
    }
}

/// An edge of the BoP. Activation spreads along it both ways.
#[derive(Debug, Clone, PartialEq)]
pub struct Edge {
    /// Subject end.
    pub from: NodeId,
    /// Object end.
    pub to: NodeId,
    /// The predicate.
    pub predicate: NamedNode,
    /// The weight.
    pub weight: Weight,
    /// Origin.
    pub kind: EdgeKind,
}

/// A node of the BoP.
#[derive(Debug, Clone)]
pub struct Node {
    /// Its IRI (minted by the episode for inputs and dummies).
    pub iri: NamedNode,
    /// Its knowledge class.
    pub class: NodeClass,
    /// Its `rdf:type`s (empty for the episode's own input and dummy nodes).
    pub types: Arc<[NamedNode]>,
    /// A dummy node (eq. 5).
    pub dummy: bool,
    /// Removed (a retracted dummy or its input, or a merged dummy).
    pub removed: bool,
    /// The actions coupled with it.
    pub actions: Arc<[CoupledAction]>,
    /// Its model feature sets.
    pub features: Arc<[Vec<String>]>,
    /// Whether its wASN neighbours have been copied in (growth).
    pub expanded: bool,
}

/// The Board of Processing.
#[derive(Debug, Clone, Default)]
pub struct Bop {
    nodes: Vec<Node>,
    index: HashMap<NamedNode, NodeId>,
    edges: Vec<Edge>,
    edge_keys: HashSet<(NodeId, NamedNode, NodeId)>,
}

impl Bop {
    /// An empty BoP.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The id of `iri`, when present.
    #[must_use]
    pub fn id(&self, iri: &NamedNode) -> Option<NodeId> {
        self.index.get(iri).copied()
    }

    /// Inserts a node (or returns the existing id, reviving a removed one).
    pub fn insert(&mut self, node: Node) -> NodeId {
        if let Some(id) = self.id(&node.iri) {
            self.nodes[id as usize].removed = false;
            return id;
        }
        let id = NodeId::try_from(self.nodes.len()).expect("a BoP holds fewer than 2^32 nodes");
        self.index.insert(node.iri.clone(), id);
        self.nodes.push(node);
        id
    }

    /// Inserts an edge unless the same (from, predicate, to) is present;
    /// returns whether it was new.
    pub fn insert_edge(&mut self, edge: Edge) -> bool {
        let key = (edge.from, edge.predicate.clone(), edge.to);
        if self.edge_keys.insert(key) {
            self.edges.push(edge);
            true
        } else {
            false
        }
    }

    /// The node of `id`.
    #[must_use]
    pub fn node(&self, id: NodeId) -> &Node {
        &self.nodes[id as usize]
    }

    /// The node of `id`, mutable.
    pub fn node_mut(&mut self, id: NodeId) -> &mut Node {
        &mut self.nodes[id as usize]
    }

    /// Every node ever inserted, removed ones included, by id.
    pub fn nodes(&self) -> impl Iterator<Item = (NodeId, &Node)> {
        self.nodes.iter().enumerate().map(|(i, n)| (i as NodeId, n))
    }

    /// The live nodes in IRI order: the deterministic candidate order of WTA.
    #[must_use]
    pub fn live_by_iri(&self) -> Vec<NodeId> {
        let mut ids: Vec<NodeId> = self
            .nodes()
            .filter(|(_, n)| !n.removed)
            .map(|(i, _)| i)
            .collect();
        ids.sort_by(|a, b| self.node(*a).iri.as_str().cmp(self.node(*b).iri.as_str()));
        ids
    }

    /// Number of live nodes.
    #[must_use]
    pub fn len(&self) -> usize {
        self.nodes.iter().filter(|n| !n.removed).count()
    }

    /// Whether no node is live.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every edge between live nodes.
    pub fn live_edges(&self) -> impl Iterator<Item = &Edge> {
        self.edges
            .iter()
            .filter(|e| !self.nodes[e.from as usize].removed && !self.nodes[e.to as usize].removed)
    }

    /// Live edges touching `id`, with the other end.
    pub fn edges_of(&self, id: NodeId) -> impl Iterator<Item = (&Edge, NodeId)> {
        self.live_edges().filter_map(move |e| {
            if e.from == id {
                Some((e, e.to))
            } else if e.to == id {
                Some((e, e.from))
            } else {
                None
            }
        })
    }

    /// Sets the weight of every edge for which `weight` gives one (a front
    /// end re-reading stored weights another writer changed since the edge
    /// was copied in); ends, predicates and kinds stay as they are.
    pub fn reweigh(&mut self, mut weight: impl FnMut(&Edge) -> Option<Weight>) {
        for e in &mut self.edges {
            if let Some(w) = weight(e) {
                e.weight = w;
            }
        }
    }

    /// What contains `place`: the objects of its stored `omrkf:in` edges
    /// (the room of a node, the cupboard of a drawer).
    #[must_use]
    pub fn containers(&self, place: NodeId) -> Vec<NodeId> {
        self.edges_of(place)
            .filter(|(e, _)| {
                e.from == place && e.predicate == crate::vocab::omrkf::IN && e.kind.in_store()
            })
            .map(|(_, o)| o)
            .collect()
    }

    /// The activation graph: every live edge in both directions (activation
    /// spreads "from one node to all other nodes connected to it"), action
    /// nodes excluded — the Action class is activated apart (eq. 11).
    /// Edges touching `muted` are left out.
    #[must_use]
    pub fn csr(&self, muted: &[NodeId]) -> Csr {
        let mut list = Vec::with_capacity(self.edges.len() * 2);
        for e in self.live_edges() {
            let (a, b) = (self.node(e.from), self.node(e.to));
            if a.class == NodeClass::Action || b.class == NodeClass::Action {
                continue;
            }
            if muted.contains(&e.from) || muted.contains(&e.to) {
                continue;
            }
            let w = e.weight.get() as f32;
            list.push((e.from, e.to, w));
            list.push((e.to, e.from, w));
        }
        Csr::from_edges(self.nodes.len(), &list)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vocab::omrkf;

    fn node(iri: &str, class: NodeClass) -> Node {
        Node {
            iri: NamedNode::new_unchecked(iri),
            class,
            types: Arc::default(),
            dummy: false,
            removed: false,
            actions: Arc::default(),
            features: Arc::default(),
            expanded: false,
        }
    }

    fn edge(from: NodeId, to: NodeId, p: oxigraph::model::NamedNodeRef<'_>, w: f64) -> Edge {
        Edge {
            from,
            to,
            predicate: p.into_owned(),
            weight: Weight::new(w).expect("in range"),
            kind: EdgeKind::Stored,
        }
    }

    #[test]
    fn ids_are_never_reused_and_a_removed_node_revives() {
        let mut bop = Bop::new();
        let b = bop.insert(node("http://a/b", NodeClass::Object));
        let a = bop.insert(node("http://a/a", NodeClass::Object));
        assert_eq!((b, a), (0, 1));
        bop.node_mut(b).removed = true;
        assert_eq!(bop.len(), 1);
        assert_eq!(bop.live_by_iri(), vec![a]);
        assert_eq!(bop.insert(node("http://a/b", NodeClass::Object)), b);
        // Live nodes in IRI order, whatever the insertion order.
        assert_eq!(bop.live_by_iri(), vec![a, b]);
    }

    #[test]
    fn an_edge_is_kept_once_and_containers_are_stored_in_edges() {
        let mut bop = Bop::new();
        let place = bop.insert(node("http://a/place", NodeClass::Space));
        let room = bop.insert(node("http://a/room", NodeClass::Space));
        let table = bop.insert(node("http://a/table", NodeClass::Object));
        assert!(bop.insert_edge(edge(place, room, omrkf::IN, 0.9)));
        assert!(!bop.insert_edge(edge(place, room, omrkf::IN, 0.9)));
        bop.insert_edge(edge(table, place, omrkf::NEAR, 0.8));
        assert_eq!(bop.containers(place), vec![room]);
        assert!(bop.containers(table).is_empty());
        assert_eq!(bop.edges_of(place).count(), 2);
    }

    #[test]
    fn the_activation_graph_is_symmetric_without_actions_and_muted_nodes() {
        let mut bop = Bop::new();
        let place = bop.insert(node("http://a/place", NodeClass::Space));
        let room = bop.insert(node("http://a/room", NodeClass::Space));
        let table = bop.insert(node("http://a/table", NodeClass::Object));
        let action = bop.insert(node("http://a/goto", NodeClass::Action));
        bop.insert_edge(edge(place, room, omrkf::IN, 0.9));
        bop.insert_edge(edge(table, place, omrkf::NEAR, 0.8));
        bop.insert_edge(edge(table, action, omrkf::HAS_ACTION, 0.5));
        let all = bop.csr(&[]);
        assert_eq!(all.edge_count(), 4);
        let pulls = |csr: &Csr, n| csr.incoming(n).collect::<Vec<_>>();
        assert_eq!(pulls(&all, place), vec![(room, 0.9), (table, 0.8)]);
        assert_eq!(pulls(&all, table), vec![(place, 0.8)]);
        let muted = bop.csr(&[room]);
        assert_eq!(muted.edge_count(), 2);
    }
}
