//! RDF 1.1 statement reification, the form a reifier takes where triple
//! terms cannot go: `r rdf:reifies <<( s p o )>>` becomes `r a
//! rdf:Statement ; rdf:subject s ; rdf:predicate p ; rdf:object o`, and
//! the reifier's other statements (its `wasn:weight`) stay on `r`.
//!
//! One mapping for two users, so that they agree: the `reification`
//! export profile (`src/rdf_io/profile.rs`, which also uses the OWL
//! axiom's terms in the same shape) and the remote store's
//! `--store-profile reification`, whose server holds RDF 1.1 data.
//!
//! Architecture invariant: pure quads in, quads out; no IO, no SPARQL.

use oxigraph::model::vocab::rdf;
use oxigraph::model::{GraphName, NamedNode, NamedOrBlankNode, Quad, Term, Triple};
use std::collections::{HashMap, HashSet};

/// The four terms of a statement form: the node's class and the
/// properties naming the reified triple's subject, predicate and object.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Form {
    /// `rdf:Statement` (or `owl:Axiom`).
    pub class: NamedNode,
    /// `rdf:subject` (or `owl:annotatedSource`).
    pub subject: NamedNode,
    /// `rdf:predicate` (or `owl:annotatedProperty`).
    pub predicate: NamedNode,
    /// `rdf:object` (or `owl:annotatedTarget`).
    pub object: NamedNode,
}

impl Form {
    /// RDF 1.1 reification (RDF 1.1 Semantics §D.1).
    #[must_use]
    pub fn reification() -> Self {
        Self {
            class: rdf::STATEMENT.into_owned(),
            subject: rdf::SUBJECT.into_owned(),
            predicate: rdf::PREDICATE.into_owned(),
            object: rdf::OBJECT.into_owned(),
        }
    }

    /// The four triples saying that `node` stands for `triple`.
    #[must_use]
    pub fn describe(&self, node: &NamedOrBlankNode, triple: &Triple) -> [Triple; 4] {
        [
            Triple::new(node.clone(), rdf::TYPE, self.class.clone()),
            Triple::new(node.clone(), self.subject.clone(), triple.subject.clone()),
            Triple::new(
                node.clone(),
                self.predicate.clone(),
                triple.predicate.clone(),
            ),
            Triple::new(node.clone(), self.object.clone(), triple.object.clone()),
        ]
    }

    /// Whether `quad` is one of the four of [`Form::describe`].
    fn is_structural(&self, quad: &Quad) -> bool {
        quad.predicate == self.subject
            || quad.predicate == self.predicate
            || quad.predicate == self.object
            || (quad.predicate == rdf::TYPE && quad.object == Term::from(self.class.clone()))
    }
}

/// `quads` with every `r rdf:reifies <<( s p o )>>` written in the RDF
/// 1.1 form of [`Form::reification`], in the same graph; every other quad
/// as it is (the reifier keeps its name, blank or not).
#[must_use]
pub fn to_statements(quads: &[Quad]) -> Vec<Quad> {
    let form = Form::reification();
    let mut out = Vec::with_capacity(quads.len() * 2);
    for q in quads {
        match (&q.object, q.predicate == rdf::REIFIES) {
            (Term::Triple(t), true) => out.extend(
                form.describe(&q.subject, t)
                    .into_iter()
                    .map(|d| d.in_graph(q.graph_name.clone())),
            ),
            _ => out.push(q.clone()),
        }
    }
    out
}

/// The inverse of [`to_statements`] for `form`: every node with a
/// subject, a predicate (an IRI) and an object in a graph becomes a
/// reifier of that triple there, keeping its other statements as
/// annotations; the form's own four statements go. A node that lacks one
/// of the three stays as it is.
#[must_use]
pub fn to_reifiers(quads: Vec<Quad>, form: &Form) -> Vec<Quad> {
    type Key = (NamedOrBlankNode, GraphName);
    let mut parts: HashMap<Key, [Option<Term>; 3]> = HashMap::new();
    for q in &quads {
        let slot = if q.predicate == form.subject {
            0
        } else if q.predicate == form.predicate {
            1
        } else if q.predicate == form.object {
            2
        } else {
            continue;
        };
        parts
            .entry((q.subject.clone(), q.graph_name.clone()))
            .or_default()[slot] = Some(q.object.clone());
    }
    let mut triples: HashMap<Key, Triple> = HashMap::new();
    for (key, [s, p, o]) in parts {
        let (Some(s), Some(Term::NamedNode(p)), Some(o)) = (s, p, o) else {
            continue;
        };
        let subject = match s {
            Term::NamedNode(n) => NamedOrBlankNode::from(n),
            Term::BlankNode(b) => NamedOrBlankNode::from(b),
            _ => continue,
        };
        triples.insert(key, Triple::new(subject, p, o));
    }
    let mut out = Vec::with_capacity(quads.len());
    let mut reified = HashSet::new();
    for q in quads {
        let key = (q.subject.clone(), q.graph_name.clone());
        let Some(t) = triples.get(&key) else {
            out.push(q);
            continue;
        };
        if reified.insert(key) {
            out.push(Quad::new(
                q.subject.clone(),
                rdf::REIFIES,
                Term::Triple(Box::new(t.clone())),
                q.graph_name.clone(),
            ));
        }
        if !form.is_structural(&q) {
            out.push(q);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vocab::wasn;
    use oxigraph::model::{BlankNode, Literal};

    fn iri(local: &str) -> NamedNode {
        NamedNode::new_unchecked(["http://example.org/t#", local].concat())
    }

    #[test]
    fn reifiers_go_to_statements_and_back() {
        let g = GraphName::NamedNode(iri("episode"));
        let t = Triple::new(iri("a"), iri("p"), iri("b"));
        let blank: NamedOrBlankNode = BlankNode::new_unchecked("r").into();
        let named: NamedOrBlankNode = iri("r2").into();
        let quads = vec![
            Quad::new(iri("a"), iri("p"), iri("b"), GraphName::DefaultGraph),
            Quad::new(
                blank.clone(),
                rdf::REIFIES,
                t.clone(),
                GraphName::DefaultGraph,
            ),
            Quad::new(
                blank,
                wasn::WEIGHT,
                Literal::from(0.5),
                GraphName::DefaultGraph,
            ),
            Quad::new(named.clone(), rdf::REIFIES, t, g.clone()),
            Quad::new(named, wasn::WEIGHT, Literal::from(1.0), g),
        ];
        let statements = to_statements(&quads);
        assert_eq!(statements.len(), 1 + 4 + 1 + 4 + 1);
        assert!(
            statements
                .iter()
                .all(|q| !matches!(q.object, Term::Triple(_))),
            "{statements:?}"
        );
        let mut back = to_reifiers(statements, &Form::reification());
        let mut expected = quads;
        back.sort_by_key(ToString::to_string);
        expected.sort_by_key(ToString::to_string);
        assert_eq!(back, expected);
    }

    #[test]
    fn a_node_missing_part_of_its_triple_stays_as_it_is() {
        let quads = vec![
            Quad::new(iri("r"), rdf::SUBJECT, iri("a"), GraphName::DefaultGraph),
            Quad::new(iri("r"), rdf::PREDICATE, iri("p"), GraphName::DefaultGraph),
        ];
        assert_eq!(to_reifiers(quads.clone(), &Form::reification()), quads);
    }
}
