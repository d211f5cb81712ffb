//! The remote backend's queries and updates, built in spargebra's algebra
//! from the parsed files of `queries/` and from oxigraph terms, then
//! serialized by spargebra: bindings become a one-row `VALUES … LATERAL`,
//! the knowledge base's graph is named explicitly (`FROM`, `GRAPH`), and
//! the engine's quads become `INSERT DATA` / `DELETE DATA`.
//!
//! Architecture invariant: no text is assembled here; every term reaches
//! the server through the algebra's serializer.

use super::{KB_GRAPH, RemoteError};
use crate::store::ONTOLOGY_GRAPH;
use crate::store::queries::StoreProfile;
use oxigraph::model::{GraphName, NamedNode, Quad, Term, Variable};
use spargebra::algebra::{GraphPattern, QueryDataset};
use spargebra::term::{
    GraphName as SparGraph, GraphNamePattern, GroundQuad, GroundTerm, GroundTriple,
    Quad as SparQuad,
};
use spargebra::{GraphUpdateOperation, Query};

/// `term` as a term a `VALUES` row or `DELETE DATA` can hold (no blank
/// node: a server labels blank nodes per answer, so one cannot be
/// addressed in a later request).
///
/// # Errors
/// [`RemoteError::Unsupported`] for a blank node.
pub(in crate::store) fn ground(term: &Term) -> Result<GroundTerm, RemoteError> {
    match term {
        Term::NamedNode(n) => Ok(GroundTerm::NamedNode(n.clone())),
        Term::Literal(l) => Ok(GroundTerm::Literal(l.clone())),
        Term::Triple(t) => {
            let subject = match &t.subject {
                oxigraph::model::NamedOrBlankNode::NamedNode(n) => n.clone(),
                oxigraph::model::NamedOrBlankNode::BlankNode(_) => return Err(blank()),
            };
            Ok(GroundTerm::Triple(Box::new(GroundTriple {
                subject,
                predicate: t.predicate.clone(),
                object: ground(&t.object)?,
            })))
        }
        Term::BlankNode(_) => Err(blank()),
    }
}

fn blank() -> RemoteError {
    RemoteError::Unsupported("a blank node, which a server labels anew in every answer")
}

/// How a `VALUES` block meets the pattern it binds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(in crate::store) enum Meet {
    /// `VALUES … LATERAL { pattern }`: the pattern evaluated per row, as
    /// `substitute_variable` does (SPARQL 1.2 draft; Oxigraph, Jena).
    Lateral,
    /// `VALUES …` joined with the pattern (plain SPARQL 1.1): the same
    /// answer for the named queries of `queries/reification/`, where every
    /// bound variable is bound by a triple pattern of each branch.
    Join,
}

impl Meet {
    /// The meeting a server of `profile` is sent.
    pub(in crate::store) const fn of(profile: StoreProfile) -> Self {
        match profile {
            StoreProfile::Rdf12 => Self::Lateral,
            StoreProfile::Reification => Self::Join,
        }
    }
}

/// `pattern` evaluated once per row of `VALUES (variables) { rows }`, as
/// `substitute_variable` does on the embedded store; a projection stays
/// outermost so the query's columns do not change.
pub(in crate::store) fn with_values(
    pattern: GraphPattern,
    variables: Vec<Variable>,
    bindings: Vec<Vec<Option<GroundTerm>>>,
    meet: Meet,
) -> GraphPattern {
    let values = GraphPattern::Values {
        variables,
        bindings,
    };
    let lateral = |inner: GraphPattern| match meet {
        Meet::Lateral => GraphPattern::Lateral {
            left: Box::new(values),
            right: Box::new(inner),
        },
        Meet::Join => GraphPattern::Join {
            left: Box::new(values),
            right: Box::new(inner),
        },
    };
    match pattern {
        GraphPattern::Project { inner, variables } => GraphPattern::Project {
            inner: Box::new(lateral(*inner)),
            variables,
        },
        GraphPattern::Distinct { inner } => GraphPattern::Distinct {
            inner: Box::new(with_values_inner(*inner, lateral)),
        },
        GraphPattern::Reduced { inner } => GraphPattern::Reduced {
            inner: Box::new(with_values_inner(*inner, lateral)),
        },
        other => lateral(other),
    }
}

/// `VALUES (variables) { rows }` joined first in `pattern`'s group: below
/// its filters, binds and optionals, so that they see the block's columns
/// (an update template's `WHERE` in plain SPARQL 1.1, where a `BIND`
/// sees only what comes before it in its group).
pub(in crate::store) fn with_values_first(
    pattern: GraphPattern,
    variables: Vec<Variable>,
    bindings: Vec<Vec<Option<GroundTerm>>>,
) -> GraphPattern {
    let down = |p: GraphPattern, v, b| Box::new(with_values_first(p, v, b));
    match pattern {
        GraphPattern::Filter { expr, inner } => GraphPattern::Filter {
            expr,
            inner: down(*inner, variables, bindings),
        },
        GraphPattern::Extend {
            inner,
            variable,
            expression,
        } => GraphPattern::Extend {
            inner: down(*inner, variables, bindings),
            variable,
            expression,
        },
        GraphPattern::LeftJoin {
            left,
            right,
            expression,
        } => GraphPattern::LeftJoin {
            left: down(*left, variables, bindings),
            right,
            expression,
        },
        GraphPattern::Join { left, right } => GraphPattern::Join {
            left: down(*left, variables, bindings),
            right,
        },
        other => GraphPattern::Join {
            left: Box::new(GraphPattern::Values {
                variables,
                bindings,
            }),
            right: Box::new(other),
        },
    }
}

/// Below `DISTINCT`, the `VALUES` goes under the projection too.
fn with_values_inner(
    pattern: GraphPattern,
    lateral: impl FnOnce(GraphPattern) -> GraphPattern,
) -> GraphPattern {
    match pattern {
        GraphPattern::Project { inner, variables } => GraphPattern::Project {
            inner: Box::new(lateral(*inner)),
            variables,
        },
        other => lateral(other),
    }
}

/// `query` with `bindings` fixed (a one-row `VALUES`), as the embedded
/// store's `substitute_variable`.
///
/// # Errors
/// A blank node in `bindings`; a query form other than SELECT or ASK.
pub(in crate::store) fn bind(
    query: Query,
    bindings: &[(&str, Term)],
    meet: Meet,
) -> Result<Query, RemoteError> {
    if bindings.is_empty() {
        return Ok(query);
    }
    let variables = bindings
        .iter()
        .map(|(v, _)| Variable::new_unchecked(*v))
        .collect::<Vec<_>>();
    let row = bindings
        .iter()
        .map(|(_, t)| ground(t).map(Some))
        .collect::<Result<Vec<_>, _>>()?;
    map_pattern(query, |p| with_values(p, variables, vec![row], meet))
}

/// `query` with its pattern rewritten by `f`.
///
/// # Errors
/// A CONSTRUCT or DESCRIBE (no named query is one).
pub(in crate::store) fn map_pattern(
    query: Query,
    f: impl FnOnce(GraphPattern) -> GraphPattern,
) -> Result<Query, RemoteError> {
    Ok(match query {
        Query::Select {
            dataset,
            pattern,
            base_iri,
        } => Query::Select {
            dataset,
            pattern: f(pattern),
            base_iri,
        },
        Query::Ask {
            dataset,
            pattern,
            base_iri,
        } => Query::Ask {
            dataset,
            pattern: f(pattern),
            base_iri,
        },
        _ => return Err(RemoteError::Unsupported("a named CONSTRUCT or DESCRIBE")),
    })
}

/// The graphs a query on the server sees as its default graph, named:
/// the knowledge base lives in [`KB_GRAPH`] there (a server's own default
/// graph cannot be named beside another graph). `FROM` hides the named
/// graphs, so a query that reads them gets none
/// ([`Query::names_its_graphs`](crate::store::Query::names_its_graphs)).
pub(in crate::store) fn dataset(with_ontology: bool) -> QueryDataset {
    let mut default = vec![KB_GRAPH.into_owned()];
    if with_ontology {
        default.push(ONTOLOGY_GRAPH.into_owned());
    }
    QueryDataset {
        default,
        named: None,
    }
}

/// `query`'s dataset set to `dataset` unless it names its own.
pub(in crate::store) fn set_dataset(query: &mut Query, with: QueryDataset) {
    let slot = match query {
        Query::Select { dataset, .. }
        | Query::Ask { dataset, .. }
        | Query::Construct { dataset, .. }
        | Query::Describe { dataset, .. } => dataset,
    };
    if slot.is_none() {
        *slot = Some(with);
    }
}

/// A graph of the local layout as the server's: the default graph (the
/// knowledge base) is [`KB_GRAPH`].
pub(in crate::store) fn server_graph(graph: &GraphName) -> SparGraph {
    match graph {
        GraphName::NamedNode(n) => SparGraph::NamedNode(n.clone()),
        _ => SparGraph::NamedNode(KB_GRAPH.into_owned()),
    }
}

/// A graph of the server as the local layout's.
pub(in crate::store) fn local_graph(graph: NamedNode) -> GraphName {
    if graph.as_ref() == KB_GRAPH {
        GraphName::DefaultGraph
    } else {
        GraphName::NamedNode(graph)
    }
}

/// `INSERT DATA` of `quads` in the server's layout.
pub(in crate::store) fn insert_data(quads: &[Quad]) -> GraphUpdateOperation {
    GraphUpdateOperation::InsertData {
        data: quads
            .iter()
            .map(|q| SparQuad {
                subject: q.subject.clone(),
                predicate: q.predicate.clone(),
                object: q.object.clone(),
                graph_name: server_graph(&q.graph_name),
            })
            .collect(),
    }
}

/// `DELETE DATA` of `quads` in the server's layout.
///
/// # Errors
/// A quad with a blank node (see [`ground`]).
pub(in crate::store) fn delete_data(quads: &[Quad]) -> Result<GraphUpdateOperation, RemoteError> {
    let data = quads
        .iter()
        .map(|q| {
            let subject = match &q.subject {
                oxigraph::model::NamedOrBlankNode::NamedNode(n) => n.clone(),
                oxigraph::model::NamedOrBlankNode::BlankNode(_) => return Err(blank()),
            };
            Ok(GroundQuad {
                subject,
                predicate: q.predicate.clone(),
                object: ground(&q.object)?,
                graph_name: server_graph(&q.graph_name),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(GraphUpdateOperation::DeleteData { data })
}

/// A user's or a template's update in the server's layout: what it says
/// of the default graph it says of [`KB_GRAPH`], and its `WHERE` reads the
/// knowledge base (`USING`) unless it names its own dataset.
pub(in crate::store) fn to_server_layout(op: GraphUpdateOperation) -> GraphUpdateOperation {
    use spargebra::algebra::GraphTarget;
    let kb = || KB_GRAPH.into_owned();
    let pattern_graph = |g: GraphNamePattern| match g {
        GraphNamePattern::DefaultGraph => GraphNamePattern::NamedNode(kb()),
        other => other,
    };
    let graph = |g: SparGraph| match g {
        SparGraph::DefaultGraph => SparGraph::NamedNode(kb()),
        other => other,
    };
    let target = |t: GraphTarget| match t {
        GraphTarget::DefaultGraph => GraphTarget::NamedNode(kb()),
        other => other,
    };
    match op {
        GraphUpdateOperation::InsertData { data } => GraphUpdateOperation::InsertData {
            data: data
                .into_iter()
                .map(|mut q| {
                    q.graph_name = graph(q.graph_name);
                    q
                })
                .collect(),
        },
        GraphUpdateOperation::DeleteData { data } => GraphUpdateOperation::DeleteData {
            data: data
                .into_iter()
                .map(|mut q| {
                    q.graph_name = graph(q.graph_name);
                    q
                })
                .collect(),
        },
        GraphUpdateOperation::DeleteInsert {
            delete,
            insert,
            using,
            pattern,
        } => GraphUpdateOperation::DeleteInsert {
            delete: delete
                .into_iter()
                .map(|mut q| {
                    q.graph_name = pattern_graph(q.graph_name);
                    q
                })
                .collect(),
            insert: insert
                .into_iter()
                .map(|mut q| {
                    q.graph_name = pattern_graph(q.graph_name);
                    q
                })
                .collect(),
            using: using.or_else(|| Some(dataset(false))),
            pattern,
        },
        GraphUpdateOperation::Load {
            silent,
            source,
            destination,
        } => GraphUpdateOperation::Load {
            silent,
            source,
            destination: graph(destination),
        },
        GraphUpdateOperation::Clear { silent, graph } => GraphUpdateOperation::Clear {
            silent,
            graph: target(graph),
        },
        GraphUpdateOperation::Drop { silent, graph } => GraphUpdateOperation::Drop {
            silent,
            graph: target(graph),
        },
        other @ GraphUpdateOperation::Create { .. } => other,
    }
}
