//! The engine's reads: neighbours (`read/neighbours.rs`), node facts, the class index, the
//! relation schema, the whole-wASN edges, reifiers, mean weights, and the
//! recorded episodes. Each is one named query of `queries/`, its rows turned
//! into the types of [`crate::model`].
//!
//! Architecture invariant: reads only; no write goes through here, and no
//! rule of the engine is decided here (the strongest weight over reifiers is
//! [`model::strongest`], the coupling inherited along the class hierarchy is
//! [`ClassIndex`]'s).

mod individuals;
mod neighbours;
pub(in crate::store) use neighbours::is_true;

use super::queries::Graphs;
use super::{Query, Store, StoreError};
use crate::model::{
    self, ActionRules, ClassIndex, DEFAULT_WEIGHT, RelationSchema, Weight, WeightedEdge,
};
use oxigraph::model::{NamedNode, NamedOrBlankNode, Term, Triple};
use oxigraph::sparql::QuerySolution;
use std::collections::{BTreeMap, HashMap};
use std::hash::Hash;

/// What `node_info.rq` returns for one node.
#[derive(Debug, Clone, Default)]
pub struct NodeFacts {
    /// Its `rdf:type`s.
    pub types: Vec<NamedNode>,
    /// Actions stated on it, with their weights.
    pub actions: Vec<(NamedNode, Weight)>,
    /// Its model feature sets, each sorted.
    pub features: Vec<Vec<String>>,
}

impl Store {
    /// Whether `node` appears in any triple.
    ///
    /// # Errors
    /// On storage failures.
    pub fn exists(&self, node: &NamedNode) -> Result<bool, StoreError> {
        self.ask(Query::NodeExists, &[("node", node.clone().into())])
    }

    /// Whether `action` is an `omrkf:EpistemicAction`.
    ///
    /// # Errors
    /// On storage failures.
    pub fn is_epistemic(&self, action: &NamedNode) -> Result<bool, StoreError> {
        self.ask(
            Query::ActionIsEpistemic,
            &[("action", action.clone().into())],
        )
    }

    /// Fails with [`StoreError::UnknownIri`] unless `node` is known.
    ///
    /// # Errors
    /// When the IRI appears in no triple.
    pub fn require(&self, node: &NamedNode) -> Result<(), StoreError> {
        if self.exists(node)? {
            Ok(())
        } else {
            Err(StoreError::UnknownIri(node.as_str().to_owned()))
        }
    }

    /// The edge predicates and their coupled actions.
    ///
    /// # Errors
    /// On storage failures.
    pub fn relation_schema(&self) -> Result<RelationSchema, StoreError> {
        let mut parents: HashMap<NamedNode, Vec<NamedNode>> = HashMap::new();
        let mut own: HashMap<NamedNode, NamedNode> = HashMap::new();
        for s in self.select(Query::RelationSchema, Graphs::WithOntology, &[])? {
            let Some(Term::NamedNode(p)) = s.get("p") else {
                continue;
            };
            let list = parents.entry(p.clone()).or_default();
            if let Some(Term::NamedNode(parent)) = s.get("parent") {
                if !list.contains(parent) {
                    list.push(parent.clone());
                }
            }
            if let Some(Term::NamedNode(a)) = s.get("action") {
                own.insert(p.clone(), a.clone());
            }
        }
        Ok(RelationSchema::from_hierarchy(&parents, &own))
    }

    /// Episodes still searching, newest first; with a robot named
    /// ([`Store::with_robot`]), that robot's only: a robot resumes its own
    /// episode, never another's on a shared store.
    ///
    /// # Errors
    /// On storage failures.
    pub fn active_episodes(&self) -> Result<Vec<NamedNode>, StoreError> {
        let own = self.robot_episode_prefix();
        Ok(self
            .select(Query::ActiveEpisode, Graphs::KnowledgeBase, &[])?
            .into_iter()
            .filter_map(|s| match s.get("episode") {
                Some(Term::NamedNode(n)) => Some(n.clone()),
                _ => None,
            })
            .filter(|n| {
                own.as_ref()
                    .is_none_or(|p| n.as_str().starts_with(p.as_str()))
            })
            .collect())
    }

    /// The recorded requests of an episode: (JSON, time) in order.
    ///
    /// # Errors
    /// On storage failures.
    pub fn episode_events(&self, episode: &NamedNode) -> Result<Vec<(String, String)>, StoreError> {
        let rows = self.select(
            Query::EpisodeEvents,
            Graphs::KnowledgeBase,
            &[("episode", episode.clone().into())],
        )?;
        Ok(rows
            .iter()
            .filter_map(|s| match (s.get("request"), s.get("time")) {
                (Some(Term::Literal(r)), Some(Term::Literal(t))) => {
                    Some((r.value().to_owned(), t.value().to_owned()))
                }
                _ => None,
            })
            .collect())
    }

    /// The class hierarchy and class-level couplings.
    ///
    /// # Errors
    /// On storage failures, or a stored weight outside \[0,1\].
    pub fn class_index(&self) -> Result<ClassIndex, StoreError> {
        let mut index = ClassIndex::default();
        for s in self.select(Query::ClassHierarchy, Graphs::WithOntology, &[])? {
            if let (Some(Term::NamedNode(t)), Some(Term::NamedNode(c))) =
                (s.get("type"), s.get("super"))
            {
                let list = index.supers.entry(t.clone()).or_default();
                if !list.contains(c) {
                    list.push(c.clone());
                }
            }
        }
        for s in self.select(Query::ClassCouplings, Graphs::WithOntology, &[])? {
            let (Some(Term::NamedNode(c)), Some(Term::NamedNode(a))) =
                (s.get("class"), s.get("action"))
            else {
                continue;
            };
            let w = row_weight(&s, || format!("<{c}> omrkf:hasAction <{a}>"))?.unwrap_or_default();
            index
                .couplings
                .entry(c.clone())
                .or_default()
                .push((a.clone(), w));
        }
        Ok(index)
    }

    /// Every action's preconditions (`wasn:precondition`) and the classes it
    /// is not for (`wasn:notForClass`), from the ontology and the user's KB.
    ///
    /// # Errors
    /// On storage failures.
    pub fn action_rules(&self) -> Result<HashMap<NamedNode, ActionRules>, StoreError> {
        let mut rules: HashMap<NamedNode, ActionRules> = HashMap::new();
        for s in self.select(Query::ActionPreconditions, Graphs::WithOntology, &[])? {
            let Some(Term::NamedNode(a)) = s.get("action") else {
                continue;
            };
            let entry = rules.entry(a.clone()).or_default();
            if let Some(Term::NamedNode(p)) = s.get("precondition") {
                entry.needs.push(p.clone());
            }
            if let Some(Term::NamedNode(c)) = s.get("excluded") {
                entry.not_for.push(c.clone());
            }
        }
        for r in rules.values_mut() {
            r.needs.sort_by(|a, b| a.as_str().cmp(b.as_str()));
            r.not_for.sort_by(|a, b| a.as_str().cmp(b.as_str()));
        }
        Ok(rules)
    }

    /// Types, own actions and features of `node` in one query.
    ///
    /// # Errors
    /// On storage failures, or a stored weight outside \[0,1\].
    pub fn node_facts(&self, node: &NamedNode) -> Result<NodeFacts, StoreError> {
        let rows = self.select(
            Query::NodeInfo,
            Graphs::WithOntology,
            &[("node", node.clone().into())],
        )?;
        Ok(facts_rows(&rows)?.remove(node).unwrap_or_default())
    }

    /// [`Store::node_facts`] of many nodes in one query.
    ///
    /// # Errors
    /// As [`Store::node_facts`].
    pub fn node_facts_batch(
        &self,
        nodes: &[NamedNode],
    ) -> Result<HashMap<NamedNode, NodeFacts>, StoreError> {
        if nodes.is_empty() {
            return Ok(HashMap::new());
        }
        let rows = self.select_batch(Query::NodeInfo, "node", nodes)?;
        let mut out = facts_rows(&rows)?;
        for n in nodes {
            out.entry(n.clone()).or_default();
        }
        Ok(out)
    }

    /// Every edge of the wASN as the tuple `predicate(subject, object,
    /// weight)` of eq. (1), for the whole-graph snapshot; a triple without
    /// a weight (an RDF tuple, eq. 2) weighs [`Weight::default`].
    ///
    /// # Complexity
    /// A scan of every IRI-to-IRI triple: O(triples). Run once per store
    /// change, never per cycle.
    ///
    /// # Errors
    /// On storage failures, or a stored weight outside \[0,1\].
    pub fn all_edges(&self, schema: &RelationSchema) -> Result<Vec<WeightedEdge>, StoreError> {
        let rows = self
            .stream(Query::AllEdges, Graphs::WithOntology, &[])?
            .map(|r| r.map_err(|e| self.internal_cancelled(e)));
        let by_edge = strongest_by_edge(rows, ["s", "p", "o"], schema, |[s, p, o], _| {
            (s.clone(), p.clone(), o.clone())
        })?;
        let mut edges: Vec<WeightedEdge> = by_edge
            .into_iter()
            .map(|((subject, predicate, object), w)| WeightedEdge {
                subject,
                predicate,
                object,
                weight: w.unwrap_or_default(),
                explicit: w.is_some(),
            })
            .collect();
        if let Some(remote) = self.remote() {
            for e in &edges {
                let triple = Triple::new(e.subject.clone(), e.predicate.clone(), e.object.clone());
                remote.saw(triple, e.explicit.then(|| e.weight.get()));
            }
        }
        edges.sort_by(|a, b| {
            (a.subject.as_str(), a.predicate.as_str(), a.object.as_str()).cmp(&(
                b.subject.as_str(),
                b.predicate.as_str(),
                b.object.as_str(),
            ))
        });
        Ok(edges)
    }

    /// The reifiers of `triple` and their weights.
    ///
    /// # Errors
    /// On storage failures.
    pub fn reifiers(
        &self,
        triple: &Triple,
    ) -> Result<Vec<(NamedOrBlankNode, Option<Term>)>, StoreError> {
        if let Some(remote) = self.remote() {
            // A server's blank reifiers cannot be addressed: the engine
            // gets a stand-in that its write names by the triple.
            return self.remote_stand_ins(remote, triple);
        }
        let rows = self.select(
            Query::EdgeReifiers,
            Graphs::WithOntology,
            &[
                ("s", triple.subject.clone().into()),
                ("p", triple.predicate.clone().into()),
                ("o", triple.object.clone()),
            ],
        )?;
        Ok(rows
            .into_iter()
            .filter_map(|s| {
                let r = match s.get("r")? {
                    Term::NamedNode(n) => NamedOrBlankNode::from(n.clone()),
                    Term::BlankNode(b) => NamedOrBlankNode::from(b.clone()),
                    _ => return None,
                };
                Some((r, s.get("w").cloned()))
            })
            .collect())
    }

    /// The mean stored weight of `predicate` over its first 1 000 weighted
    /// triples (a bounded read), or [`DEFAULT_WEIGHT`] when no triple of it
    /// is weighted.
    ///
    /// # Errors
    /// On storage failures.
    pub fn mean_weight(&self, predicate: &NamedNode) -> Result<Weight, StoreError> {
        let rows = self.select(
            Query::PredicateMeanWeight,
            Graphs::WithOntology,
            &[("p", predicate.clone().into())],
        )?;
        let weights: Vec<f64> = rows
            .iter()
            .filter_map(|s| match s.get("w") {
                Some(Term::Literal(l)) => l.value().parse::<f64>().ok(),
                _ => None,
            })
            .collect();
        if weights.is_empty() {
            return Ok(Weight::saturating(DEFAULT_WEIGHT));
        }
        let mean = weights.iter().sum::<f64>() / weights.len() as f64;
        Ok(Weight::saturating(mean))
    }
}

/// The optional `?w` of a row as a weight; `triple` names the weighted
/// triple in the error.
fn row_weight(
    row: &QuerySolution,
    triple: impl FnOnce() -> String,
) -> Result<Option<Weight>, StoreError> {
    row.get("w")
        .map(Weight::from_term)
        .transpose()
        .map_err(|e| StoreError::Weight {
            triple: triple(),
            source: e,
        })
}

/// Folds rows that state one edge per reifier into one weight per edge:
/// the three IRIs of `columns` (subject-like, predicate, object-like) and
/// `key` make the edge, [`model::strongest`] its weight. Rows whose
/// predicate is not an edge of `schema` are skipped.
fn strongest_by_edge<K: Eq + Hash, E>(
    rows: impl IntoIterator<Item = Result<QuerySolution, E>>,
    columns: [&str; 3],
    schema: &RelationSchema,
    key: impl Fn([&NamedNode; 3], &QuerySolution) -> K,
) -> Result<HashMap<K, Option<Weight>>, StoreError>
where
    StoreError: From<E>,
{
    let mut by_edge: HashMap<K, Option<Weight>> = HashMap::new();
    for s in rows {
        let s = &s?;
        let [a, p, b] = columns.map(|c| s.get(c));
        let (Some(Term::NamedNode(a)), Some(Term::NamedNode(p)), Some(Term::NamedNode(b))) =
            (a, p, b)
        else {
            continue;
        };
        if !schema.is_edge(p) {
            continue;
        }
        let w = row_weight(s, || format!("<{a}> <{p}> <{b}>"))?;
        let slot = by_edge.entry(key([a, p, b], s)).or_insert(None);
        *slot = model::strongest(*slot, w);
    }
    Ok(by_edge)
}

/// Groups `node_info.rq` rows by ?node.
fn facts_rows(rows: &[QuerySolution]) -> Result<HashMap<NamedNode, NodeFacts>, StoreError> {
    let mut out: HashMap<NamedNode, NodeFacts> = HashMap::new();
    let mut sets: HashMap<NamedNode, BTreeMap<String, Vec<String>>> = HashMap::new();
    for s in rows {
        let Some(Term::NamedNode(node)) = s.get("node") else {
            continue;
        };
        let kind = match s.get("kind") {
            Some(Term::Literal(l)) => l.value().to_owned(),
            _ => continue,
        };
        let facts = out.entry(node.clone()).or_default();
        match (kind.as_str(), s.get("a")) {
            ("type", Some(Term::NamedNode(t))) if !facts.types.contains(t) => {
                facts.types.push(t.clone());
            }
            ("action", Some(Term::NamedNode(a))) => {
                let w = row_weight(s, || format!("<{node}> omrkf:hasAction <{a}>"))?
                    .unwrap_or_default();
                facts.actions.push((a.clone(), w));
            }
            ("feature", Some(f)) => {
                if let Some(Term::Literal(e)) = s.get("b") {
                    sets.entry(node.clone())
                        .or_default()
                        .entry(f.to_string())
                        .or_default()
                        .push(e.value().to_owned());
                }
            }
            _ => {}
        }
    }
    for (node, by_feature) in sets {
        out.entry(node).or_default().features = by_feature
            .into_values()
            .map(|mut v| {
                v.sort();
                v.dedup();
                v
            })
            .collect();
    }
    for facts in out.values_mut() {
        facts.types.sort_by(|a, b| a.as_str().cmp(b.as_str()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Neighbour, NodeClass};
    use crate::vocab::omrkf;

    const KB: &str = "@prefix t: <http://example.org/t#> .\n\
        @prefix omrkf: <https://w3id.org/wasn/omrkf#> .\n\
        @prefix wasn: <https://w3id.org/wasn#> .\n\
        @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n\
        t:Mug rdfs:subClassOf omrkf:PhysicalObject .\n\
        t:Mug_1 a t:Mug ; omrkf:on t:Table {| wasn:weight 0.3 |} {| wasn:weight 0.8 |} .\n\
        t:Table a omrkf:Furniture .\n";

    fn iri(local: &str) -> NamedNode {
        NamedNode::new_unchecked(format!("http://example.org/t#{local}"))
    }

    fn kitchen() -> Result<Store, StoreError> {
        let store = Store::in_memory()?;
        store.load_turtle("kb.ttl", KB)?;
        Ok(store)
    }

    #[test]
    fn a_triple_with_two_reifiers_weighs_as_the_strongest() -> Result<(), Box<dyn std::error::Error>>
    {
        let store = kitchen()?;
        let schema = store.relation_schema()?;
        let on = omrkf::ON.into_owned();
        assert_eq!(
            store
                .reifiers(&Triple::new(iri("Mug_1"), on.clone(), iri("Table")))?
                .len(),
            2
        );
        let neighbours = store.neighbours(&iri("Mug_1"), &schema)?;
        let to_table: Vec<&Neighbour> = neighbours.iter().filter(|n| n.predicate == on).collect();
        assert_eq!(to_table.len(), 1, "{neighbours:?}");
        assert_eq!(to_table[0].weight.get(), 0.8);
        assert!(to_table[0].outgoing);
        let edges = store.all_edges(&schema)?;
        let edge = edges
            .iter()
            .find(|e| e.subject == iri("Mug_1") && e.predicate == on)
            .ok_or("no edge Mug_1 on Table")?;
        assert_eq!(edge.weight.get(), 0.8);
        assert!(edge.explicit);
        let batch = store.neighbours_batch(&[iri("Table"), iri("Nowhere")], &schema)?;
        assert_eq!(batch[&iri("Table")][0].weight.get(), 0.8);
        assert!(!batch[&iri("Table")][0].outgoing);
        assert!(batch[&iri("Nowhere")].is_empty());
        Ok(())
    }

    #[test]
    fn the_class_index_knows_subclasses_of_the_kb_and_the_ontology() -> Result<(), StoreError> {
        let store = kitchen()?;
        let index = store.class_index()?;
        let facts = store.node_facts(&iri("Mug_1"))?;
        assert_eq!(facts.types, [iri("Mug")]);
        assert_eq!(index.node_class(&facts.types), NodeClass::Object);
        assert_eq!(
            index.node_class(&[omrkf::FURNITURE.into_owned()]),
            NodeClass::Object
        );
        // Class couplings of the ontology reach an individual of a subclass.
        let inherited = index.inherited(&facts.types);
        assert!(
            inherited.contains_key(omrkf::RECOGNIZE_OBJECT.as_str()),
            "{inherited:?}"
        );
        Ok(())
    }

    #[test]
    fn a_spatial_relation_is_an_edge_coupled_through_its_super_property() -> Result<(), StoreError>
    {
        let schema = kitchen()?.relation_schema()?;
        assert!(schema.is_edge(&omrkf::ON.into_owned()));
        assert_eq!(
            schema.coupled_action(&omrkf::ON.into_owned()),
            Some(&omrkf::LOOK_AROUND.into_owned()),
            "omrkf:on states no action; omrkf:spatialRelation does"
        );
        assert!(!schema.is_edge(&rdf_type()));
        Ok(())
    }

    fn rdf_type() -> NamedNode {
        oxigraph::model::vocab::rdf::TYPE.into_owned()
    }

    #[test]
    fn unknown_iris_are_refused() -> Result<(), StoreError> {
        let store = kitchen()?;
        assert!(store.exists(&iri("Mug_1"))?);
        store.require(&iri("Table"))?;
        assert!(matches!(
            store.require(&iri("Nowhere")),
            Err(StoreError::UnknownIri(_))
        ));
        assert!(store.active_episodes()?.is_empty());
        Ok(())
    }
}
