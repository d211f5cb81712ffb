//! The user's query, update and export on a remote store: parsed as given
//! (with the project's prefixes), then only their dataset is moved to the
//! server's layout in the algebra, where the knowledge base is
//! [`KB_GRAPH`](super::KB_GRAPH).

use super::{Remote, RemoteError, algebra};
use crate::store::queries::PREFIXES;
use crate::store::{ExportFormat, ONTOLOGY_GRAPH, Store, StoreError};
use crate::vocab::wasn;
use oxigraph::io::RdfSerializer;
use oxigraph::model::vocab::rdf;
use oxigraph::model::{GraphName, NamedNode, NamedOrBlankNode, Quad, Term, Triple};
use oxigraph::sparql::QueryResults;
use spargebra::term::GraphName as SparGraph;
use spargebra::{GraphUpdateOperation, SparqlParser, Update};
use std::io::Write;

fn parser() -> SparqlParser {
    let mut p = SparqlParser::new();
    for (prefix, iri) in PREFIXES {
        p = p
            .with_prefix(*prefix, *iri)
            .expect("static prefixes are valid");
    }
    p
}

impl Store {
    /// The user's query (already checked to parse) on the server: the
    /// knowledge base plus the ontology as its default graph unless it
    /// names its own dataset.
    pub(in crate::store) fn remote_user_query(
        &self,
        remote: &Remote,
        text: &str,
        union: bool,
    ) -> Result<QueryResults<'static>, StoreError> {
        let mut query = parser()
            .parse_query(text)
            .map_err(|syntax| StoreError::Syntax { syntax, hint: None })?;
        if union {
            return Err(
                RemoteError::Unsupported("--union (name the graphs with FROM instead)").into(),
            );
        }
        // FROM hides the named graphs unless FROM NAMED lists them (SPARQL
        // 1.1 §13.2): every graph the server has, so `GRAPH ?g` still
        // sees the episodes.
        let mut with = algebra::dataset(true);
        with.named = Some(self.remote_graphs(remote)?);
        algebra::set_dataset(&mut query, with);
        remote.query(&query)
    }

    /// The graphs this store keeps on `remote` (`queries/graphs.rq`; on a
    /// server whose empty `GRAPH` pattern lists none, though the ontology
    /// graph is always there, `queries/graphs_by_quads.rq`).
    pub(in crate::store) fn remote_graphs(
        &self,
        remote: &Remote,
    ) -> Result<Vec<NamedNode>, StoreError> {
        let names = |q: crate::store::Query| -> Result<Vec<NamedNode>, StoreError> {
            Ok(remote
                .rows(&self.queries.algebra(q))?
                .iter()
                .filter_map(|r| match r.get("g") {
                    Some(Term::NamedNode(g)) => Some(g.clone()),
                    _ => None,
                })
                .collect())
        };
        let graphs = names(crate::store::Query::Graphs)?;
        if graphs.is_empty() {
            return names(crate::store::Query::GraphsByQuads);
        }
        Ok(graphs)
    }

    /// The user's update (already checked to parse) on the server, sent
    /// now (never spooled). The weights an `INSERT DATA` states are held to
    /// the weight rules first; a `WHERE` update's result cannot be checked
    /// before the server commits it (`wasn validate` reports it after).
    pub(in crate::store) fn remote_user_update(
        &self,
        remote: &Remote,
        text: &str,
    ) -> Result<(), StoreError> {
        let update = parser()
            .parse_update(text)
            .map_err(|syntax| StoreError::Syntax { syntax, hint: None })?;
        for op in &update.operations {
            if let GraphUpdateOperation::InsertData { data } = op {
                self.check_inserted(data)?;
            }
        }
        let operations = update
            .operations
            .into_iter()
            .map(|op| remote.outgoing_operation(op).map(algebra::to_server_layout))
            .collect::<Result<_, _>>()?;
        remote.write_now(&Update {
            base_iri: update.base_iri,
            operations,
        })
    }

    /// The weight rules on the weights `data` states.
    fn check_inserted(&self, data: &[spargebra::term::Quad]) -> Result<(), StoreError> {
        let local = |g: &SparGraph| match g {
            SparGraph::NamedNode(n) => GraphName::NamedNode(n.clone()),
            SparGraph::DefaultGraph => GraphName::DefaultGraph,
        };
        let quads: Vec<Quad> = data
            .iter()
            .map(|q| {
                Quad::new(
                    q.subject.clone(),
                    q.predicate.clone(),
                    q.object.clone(),
                    local(&q.graph_name),
                )
            })
            .collect();
        let weights: Vec<&Quad> = quads
            .iter()
            .filter(|q| q.predicate == wasn::WEIGHT)
            .collect();
        let lookup = |r: &NamedOrBlankNode, g: &GraphName| -> Option<Triple> {
            quads
                .iter()
                .find(|q| &q.subject == r && &q.graph_name == g && q.predicate == rdf::REIFIES)
                .and_then(|q| match &q.object {
                    Term::Triple(t) => Some((**t).clone()),
                    _ => None,
                })
                .or_else(|| self.stored_reified(r, g))
        };
        crate::store::rules::check(weights, &lookup)?;
        Ok(())
    }

    /// [`Store::export`] from the server: the knowledge base graph as the
    /// default graph, the ontology graph left out.
    pub(in crate::store) fn remote_export(
        &self,
        remote: &Remote,
        format: ExportFormat,
        serializer: RdfSerializer,
        writer: impl Write,
    ) -> Result<(), StoreError> {
        let io = |source: std::io::Error| StoreError::Io {
            path: "export".to_owned(),
            source,
        };
        let kb = GraphName::DefaultGraph;
        let pattern = super::Pattern {
            graph: (!format.has_graphs()).then_some(&kb),
            ..super::Pattern::default()
        };
        let mut w = serializer.for_writer(writer);
        for quad in self.remote_quads(remote, &pattern)? {
            if quad.graph_name.as_ref() == ONTOLOGY_GRAPH.into() {
                continue;
            }
            w.serialize_quad(&quad).map_err(io)?;
        }
        w.finish().map_err(io)?;
        Ok(())
    }

    /// Every quad on the server (the knowledge base as the default graph),
    /// in N-Quads, sorted.
    pub(in crate::store) fn remote_dump(&self, remote: &Remote) -> Result<String, StoreError> {
        let mut lines: Vec<String> = self
            .remote_quads(remote, &super::Pattern::default())?
            .iter()
            .map(ToString::to_string)
            .collect();
        lines.sort();
        Ok(lines.join(" .\n"))
    }
}
