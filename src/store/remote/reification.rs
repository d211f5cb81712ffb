//! A server of `--store-profile reification` holds RDF 1.1 data: the
//! quads the store sends have their reifiers written as `rdf:Statement`s
//! (`store::statement`, the mapping the `reification` export profile
//! uses), and the quads it reads back are turned into reifiers again, so
//! that every layer above sees the same RDF 1.2 dataset on either profile.
//! The weights' reads and eq. (12) are the named queries of
//! `queries/reification/` ([`Query::in_profile`](crate::store::Query::in_profile)).
//!
//! Architecture invariant: no triple term reaches such a server from the
//! store's own writes (a user's `WHERE` update is sent as written).

use super::{Remote, RemoteError, algebra};
use crate::store::queries::StoreProfile;
use crate::store::statement::{self, Form};
use oxigraph::model::{GraphName, NamedOrBlankNode, Quad, Term, Triple};
use spargebra::GraphUpdateOperation;
use spargebra::term::{GraphName as SparGraph, GroundQuad, GroundTerm, Quad as SparQuad};
use std::borrow::Cow;

impl Remote {
    /// `quads` as this server holds them.
    pub(super) fn outgoing<'q>(&self, quads: &'q [Quad]) -> Cow<'q, [Quad]> {
        match self.profile() {
            StoreProfile::Rdf12 => Cow::Borrowed(quads),
            StoreProfile::Reification => Cow::Owned(statement::to_statements(quads)),
        }
    }

    /// `quads` this server answered, as the store's layers hold them.
    pub(super) fn incoming(&self, quads: Vec<Quad>) -> Vec<Quad> {
        let quads = super::server::unskolemized(quads);
        match self.profile() {
            StoreProfile::Rdf12 => quads,
            StoreProfile::Reification => statement::to_reifiers(quads, &Form::reification()),
        }
    }

    /// A user's `INSERT DATA` or `DELETE DATA` as this server holds its
    /// quads; any other operation as it is.
    ///
    /// # Errors
    /// A blank node in `DELETE DATA` once written out (none can be there).
    pub(super) fn outgoing_operation(
        &self,
        op: GraphUpdateOperation,
    ) -> Result<GraphUpdateOperation, RemoteError> {
        if self.profile() == StoreProfile::Rdf12 {
            return Ok(op);
        }
        Ok(match op {
            GraphUpdateOperation::InsertData { data } => {
                let quads: Vec<Quad> = data.into_iter().map(local_quad).collect();
                GraphUpdateOperation::InsertData {
                    data: statement::to_statements(&quads)
                        .into_iter()
                        .map(|q| SparQuad {
                            subject: q.subject,
                            predicate: q.predicate,
                            object: q.object,
                            graph_name: spar_graph(q.graph_name),
                        })
                        .collect(),
                }
            }
            GraphUpdateOperation::DeleteData { data } => {
                let quads: Vec<Quad> = data.into_iter().map(local_ground_quad).collect();
                let data = statement::to_statements(&quads)
                    .into_iter()
                    .map(|q| {
                        let NamedOrBlankNode::NamedNode(subject) = q.subject else {
                            return Err(RemoteError::Unsupported("a blank node in DELETE DATA"));
                        };
                        Ok(GroundQuad {
                            subject,
                            predicate: q.predicate,
                            object: algebra::ground(&q.object)?,
                            graph_name: spar_graph(q.graph_name),
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                GraphUpdateOperation::DeleteData { data }
            }
            other => other,
        })
    }
}

fn local_graph(g: SparGraph) -> GraphName {
    match g {
        SparGraph::NamedNode(n) => GraphName::NamedNode(n),
        SparGraph::DefaultGraph => GraphName::DefaultGraph,
    }
}

fn spar_graph(g: GraphName) -> SparGraph {
    match g {
        GraphName::NamedNode(n) => SparGraph::NamedNode(n),
        _ => SparGraph::DefaultGraph,
    }
}

fn local_quad(q: SparQuad) -> Quad {
    Quad::new(q.subject, q.predicate, q.object, local_graph(q.graph_name))
}

fn local_ground_quad(q: GroundQuad) -> Quad {
    Quad::new(
        q.subject,
        q.predicate,
        local_term(q.object),
        local_graph(q.graph_name),
    )
}

fn local_term(t: GroundTerm) -> Term {
    match t {
        GroundTerm::NamedNode(n) => n.into(),
        GroundTerm::Literal(l) => l.into(),
        GroundTerm::Triple(t) => Term::Triple(Box::new(Triple::new(
            t.subject,
            t.predicate,
            local_term(t.object),
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Meet, faithful};
    use super::algebra;
    use crate::store::learn::{self, Learning};
    use crate::store::queries::{Parsed, Query, StoreProfile};
    use oxigraph::model::{NamedNode, Triple, Variable};
    use spargebra::term::GroundTerm;

    fn iri(local: &str) -> NamedNode {
        NamedNode::new_unchecked(["http://example.org/t#", local].concat())
    }

    /// What a server without `LATERAL` is sent on the reification profile:
    /// every read and eq. (12)'s update, bound, then serialized.
    #[test]
    fn a_plain_request_is_sparql_1_1_on_the_wire() -> Result<(), Box<dyn std::error::Error>> {
        let parsed = Parsed::new()?;
        let rows = vec![vec![Some(GroundTerm::NamedNode(iri("a")))]];
        let mut texts = Vec::new();
        for q in Query::ALL {
            let other = q.in_profile(StoreProfile::Reification);
            if other == *q {
                continue;
            }
            let bound = algebra::map_pattern(parsed.algebra(other), |p| {
                algebra::with_values(
                    p,
                    vec![Variable::new_unchecked("node")],
                    rows.clone(),
                    Meet::Join,
                )
            })?;
            texts.push(faithful::query_text(&bound));
        }
        let change = Learning::increment(Triple::new(iri("a"), iri("p"), iri("b")), 0.5, 0.6);
        let update = learn::update(
            &[change],
            "2026-01-01T00:00:00Z",
            &iri("episode"),
            StoreProfile::Reification,
        )?;
        let update = faithful::update_text(&update);
        // The block comes before the BINDs that read its columns.
        let (values, bind) = (update.find("VALUES"), update.find("BIND"));
        assert!(values.is_some() && values < bind, "{update}");
        texts.push(update);
        assert_eq!(texts.len(), 13);
        for text in &texts {
            for not_1_1 in ["LATERAL", "<<", "{|", "reifies"] {
                assert!(!text.contains(not_1_1), "{not_1_1} in {text}");
            }
        }
        // The LATERAL form, where a server has it, only moves the OPTIONALs:
        // per direction the weight's and, within it, the inferred flag's.
        let neighbours = parsed.algebra(Query::ReificationNeighbours);
        let lateral = algebra::map_pattern(neighbours, algebra::lateral_optionals)?;
        let text = faithful::query_text(&lateral);
        assert_eq!(text.matches("LATERAL").count(), 4, "{text}");
        assert!(!text.contains("<<"), "{text}");
        Ok(())
    }
}
