//! What a server can do, asked once at connect, and the writes shaped to
//! it: blank nodes in `INSERT DATA` become skolem IRIs (RDF 1.1, 3.5) on a
//! server that refuses them, and are blank nodes again when read back;
//! long `INSERT DATA` and `DELETE DATA` go as several operations of one
//! request. Chosen by what the server answers, never by its name.

use super::{Remote, RemoteError, faithful};
use crate::store::StoreError;
use crate::vocab::wasn;
use oxigraph::model::{BlankNode, Literal, NamedNode, NamedOrBlankNode, Quad, Term, Triple};
use spargebra::term::{GraphName as SparGraph, Quad as SparQuad};
use spargebra::{GraphUpdateOperation, Update};
use std::sync::atomic::Ordering;

/// Where skolem IRIs live: the well-known path of RDF 1.1 Concepts 3.5,
/// under the project's namespace; the rest of the IRI is the blank node's
/// (unique) label.
pub const GENID: &str = "https://w3id.org/wasn/.well-known/genid/";

/// The graph the connect-time probes write to and drop.
const PROBE_GRAPH: &str = "https://w3id.org/wasn/probe";

/// Quads per `INSERT DATA` or `DELETE DATA` operation: Virtuoso 7.2 fails
/// one of more than about 1,000 ("the length of generated SQL text has
/// exceeded 10000 lines"), several of 800 in one request pass.
const CHUNK: usize = 800;

/// What the server was found to do at connect.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Capabilities {
    /// `LATERAL` (SEP-0006), asked on the reification profile.
    pub lateral: bool,
    /// Blank nodes in `INSERT DATA` (else they are sent as skolem IRIs).
    pub blank_nodes_in_data: bool,
}

impl Remote {
    /// Asks whether the server takes a blank node in `INSERT DATA`: one
    /// request that inserts one into a probe graph and drops the graph.
    ///
    /// # Errors
    /// The server not answering (a refusal is the answer "no").
    pub(in crate::store) fn probe_blank_nodes(&self) -> Result<bool, StoreError> {
        let graph = NamedNode::new_unchecked(PROBE_GRAPH);
        let update = Update {
            base_iri: None,
            operations: vec![
                GraphUpdateOperation::InsertData {
                    data: vec![SparQuad {
                        subject: BlankNode::default().into(),
                        predicate: wasn::STATUS.into_owned(),
                        object: Literal::from(1).into(),
                        graph_name: SparGraph::NamedNode(graph.clone()),
                    }],
                },
                GraphUpdateOperation::Drop {
                    silent: true,
                    graph: spargebra::algebra::GraphTarget::NamedNode(graph),
                },
            ],
        };
        let has = match self.send(&faithful::update_text(&update)) {
            Ok(()) => true,
            Err(RemoteError::Status { status, .. }) if status < 500 => false,
            Err(e) => return Err(e.into()),
        };
        self.blank_data.store(has, Ordering::Relaxed);
        Ok(has)
    }

    /// What the server was found to do.
    pub(in crate::store) fn capabilities(&self) -> Capabilities {
        Capabilities {
            lateral: self.lateral.load(Ordering::Relaxed),
            blank_nodes_in_data: self.blank_data.load(Ordering::Relaxed),
        }
    }

    /// `update` as this server is sent it: skolemized where it refuses
    /// blank nodes in data, its long data operations split.
    pub(super) fn update_text(&self, update: &Update) -> String {
        let skolem = !self.blank_data.load(Ordering::Relaxed);
        let mut operations = Vec::with_capacity(update.operations.len());
        for op in &update.operations {
            match op {
                GraphUpdateOperation::InsertData { data } => {
                    let data: Vec<SparQuad> = if skolem {
                        data.iter().cloned().map(skolem_quad).collect()
                    } else {
                        data.clone()
                    };
                    // A blank node is scoped to its operation: data with one
                    // goes whole.
                    if data.iter().any(has_blank) {
                        operations.push(GraphUpdateOperation::InsertData { data });
                        continue;
                    }
                    for chunk in data.chunks(CHUNK) {
                        operations.push(GraphUpdateOperation::InsertData {
                            data: chunk.to_vec(),
                        });
                    }
                }
                GraphUpdateOperation::DeleteData { data } => {
                    for chunk in data.chunks(CHUNK) {
                        operations.push(GraphUpdateOperation::DeleteData {
                            data: chunk.to_vec(),
                        });
                    }
                }
                other => operations.push(other.clone()),
            }
        }
        faithful::update_text(&Update {
            base_iri: update.base_iri.clone(),
            operations,
        })
    }
}

/// Whether `q` has a blank node, inside a triple term too.
fn has_blank(q: &SparQuad) -> bool {
    fn term(t: &Term) -> bool {
        match t {
            Term::BlankNode(_) => true,
            Term::Triple(t) => t.subject.is_blank_node() || term(&t.object),
            _ => false,
        }
    }
    q.subject.is_blank_node() || term(&q.object)
}

/// The skolem IRI of a blank node.
fn skolem(b: &BlankNode) -> NamedNode {
    NamedNode::new_unchecked([GENID, b.as_str()].concat())
}

fn skolem_subject(s: NamedOrBlankNode) -> NamedOrBlankNode {
    match s {
        NamedOrBlankNode::BlankNode(b) => skolem(&b).into(),
        named => named,
    }
}

fn skolem_term(t: Term) -> Term {
    match t {
        Term::BlankNode(b) => skolem(&b).into(),
        Term::Triple(t) => Term::Triple(Box::new(Triple::new(
            skolem_subject(t.subject),
            t.predicate,
            skolem_term(t.object),
        ))),
        other => other,
    }
}

fn skolem_quad(q: SparQuad) -> SparQuad {
    SparQuad {
        subject: skolem_subject(q.subject),
        object: skolem_term(q.object),
        ..q
    }
}

/// A skolem IRI's blank node again (anything else as it is).
fn unskolem_subject(s: NamedOrBlankNode) -> NamedOrBlankNode {
    match s {
        NamedOrBlankNode::NamedNode(n) => match n.as_str().strip_prefix(GENID) {
            Some(label) => BlankNode::new(label).map_or(n.clone().into(), Into::into),
            None => n.into(),
        },
        blank => blank,
    }
}

fn unskolem_term(t: Term) -> Term {
    match t {
        Term::NamedNode(n) => match unskolem_subject(n.into()) {
            NamedOrBlankNode::NamedNode(n) => n.into(),
            NamedOrBlankNode::BlankNode(b) => b.into(),
        },
        Term::Triple(t) => Term::Triple(Box::new(Triple::new(
            unskolem_subject(t.subject),
            t.predicate,
            unskolem_term(t.object),
        ))),
        other => other,
    }
}

/// A term read from a server, its skolem IRIs blank nodes again.
pub(super) fn unskolem(t: Term) -> Term {
    unskolem_term(t)
}

/// A triple read from a server, its skolem IRIs blank nodes again.
pub(super) fn unskolem_triple(t: Triple) -> Triple {
    Triple::new(
        unskolem_subject(t.subject),
        t.predicate,
        unskolem_term(t.object),
    )
}

/// An XML results body with Virtuoso's blank-node labels
/// (`<bnode>nodeID://b10003</bnode>`) as labels a parser takes (`b10003`).
pub(super) fn bnode_labels(body: Vec<u8>) -> Vec<u8> {
    const VIRTUOSO: &[u8] = b"<bnode>nodeID://";
    const PLAIN: &[u8] = b"<bnode>";
    if !body.windows(VIRTUOSO.len()).any(|w| w == VIRTUOSO) {
        return body;
    }
    let mut out = Vec::with_capacity(body.len());
    let mut i = 0;
    while i < body.len() {
        if body[i..].starts_with(VIRTUOSO) {
            out.extend_from_slice(PLAIN);
            i += VIRTUOSO.len();
        } else {
            out.push(body[i]);
            i += 1;
        }
    }
    out
}

/// `quads` read from a server with their skolem IRIs blank nodes again.
pub(super) fn unskolemized(quads: Vec<Quad>) -> Vec<Quad> {
    if !quads.iter().any(mentions_genid) {
        return quads;
    }
    quads
        .into_iter()
        .map(|q| {
            Quad::new(
                unskolem_subject(q.subject),
                q.predicate,
                unskolem_term(q.object),
                q.graph_name,
            )
        })
        .collect()
}

fn mentions_genid(q: &Quad) -> bool {
    let t = |t: &Term| match t {
        Term::NamedNode(n) => n.as_str().starts_with(GENID),
        Term::Triple(_) => true,
        _ => false,
    };
    matches!(&q.subject, NamedOrBlankNode::NamedNode(n) if n.as_str().starts_with(GENID))
        || t(&q.object)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn virtuosos_blank_node_labels_parse() {
        // As Virtuoso 7.2.5 answers `SELECT ?s ?o` over one triple.
        let body = br#"<sparql xmlns="http://www.w3.org/2005/sparql-results#">
 <head><variable name="s"/><variable name="o"/></head>
 <results distinct="false" ordered="true">
  <result>
   <binding name="s"><bnode>nodeID://b10003</bnode></binding>
   <binding name="o"><literal datatype="http://www.w3.org/2001/XMLSchema#integer">1</literal></binding>
  </result>
 </results>
</sparql>"#;
        let parsed = oxigraph::sparql::results::QueryResultsParser::from_format(
            oxigraph::sparql::results::QueryResultsFormat::Xml,
        )
        .for_reader(std::io::Cursor::new(bnode_labels(body.to_vec())))
        .expect("parses");
        let oxigraph::sparql::results::ReaderQueryResultsParserOutput::Solutions(mut rows) = parsed
        else {
            panic!("a table");
        };
        let row = rows.next().expect("one row").expect("valid");
        assert_eq!(
            row.get("s"),
            Some(&BlankNode::new_unchecked("b10003").into())
        );
    }

    #[test]
    fn a_skolem_iri_reads_back_as_its_blank_node() {
        let b = BlankNode::default();
        let p = NamedNode::new_unchecked("urn:x:p");
        let inner = Triple::new(b.clone(), p.clone(), b.clone());
        let q = SparQuad {
            subject: b.clone().into(),
            predicate: p.clone(),
            object: Term::Triple(Box::new(inner.clone())),
            graph_name: SparGraph::DefaultGraph,
        };
        let sent = skolem_quad(q);
        let NamedOrBlankNode::NamedNode(s) = &sent.subject else {
            panic!("skolemized");
        };
        assert!(s.as_str().starts_with(GENID));
        let back = unskolemized(vec![Quad::new(
            sent.subject.clone(),
            sent.predicate.clone(),
            sent.object.clone(),
            oxigraph::model::GraphName::DefaultGraph,
        )]);
        assert_eq!(back[0].subject, b.clone().into());
        assert_eq!(back[0].object, Term::Triple(Box::new(inner)));
    }
}
