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
    /// `substitute_variable` does (SEP-0006, in the SPARQL 1.2 drafts;
    /// Oxigraph, Jena).
    Lateral,
    /// `VALUES …` first in each group of the pattern ([`with_values_first`]),
    /// plain SPARQL 1.1, for a server without `LATERAL`.
    Join,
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
    if meet == Meet::Join {
        return with_values_first(pattern, variables, bindings);
    }
    let values = GraphPattern::Values {
        variables,
        bindings,
    };
    let lateral = |inner: GraphPattern| GraphPattern::Lateral {
        left: Box::new(values),
        right: Box::new(inner),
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

/// `VALUES (variables) { rows }` joined first in each group of `pattern`
/// that binds them: below its filters, binds and optionals, so that they
/// see the block's columns (in plain SPARQL 1.1 a `BIND` sees only what
/// comes before it in its group), and into both branches of a union, so
/// that a simple planner starts every branch from the bound rows.
///
/// The same answer as `substitute_variable` where every variable of the
/// block is bound by the leftmost pattern of each branch (or is a group
/// key), as in the named queries of `queries/reification/`.
pub(in crate::store) fn with_values_first(
    pattern: GraphPattern,
    variables: Vec<Variable>,
    bindings: Vec<Vec<Option<GroundTerm>>>,
) -> GraphPattern {
    let down = |p: Box<GraphPattern>, v: &[Variable], b: &[Vec<Option<GroundTerm>>]| {
        Box::new(with_values_first(*p, v.to_vec(), b.to_vec()))
    };
    let (v, b) = (&variables, &bindings);
    match pattern {
        GraphPattern::Filter { expr, inner } => GraphPattern::Filter {
            expr,
            inner: down(inner, v, b),
        },
        GraphPattern::Extend {
            inner,
            variable,
            expression,
        } => GraphPattern::Extend {
            inner: down(inner, v, b),
            variable,
            expression,
        },
        GraphPattern::LeftJoin {
            left,
            right,
            expression,
        } => GraphPattern::LeftJoin {
            left: down(left, v, b),
            right,
            expression,
        },
        GraphPattern::Join { left, right } => GraphPattern::Join {
            left: down(left, v, b),
            right,
        },
        GraphPattern::Union { left, right } => GraphPattern::Union {
            left: down(left, v, b),
            right: down(right, v, b),
        },
        // Into the graph's group, so that a filter there sees the block.
        GraphPattern::Graph { name, inner } => GraphPattern::Graph {
            name,
            inner: down(inner, v, b),
        },
        GraphPattern::Project { inner, variables } => GraphPattern::Project {
            inner: down(inner, v, b),
            variables,
        },
        GraphPattern::Distinct { inner } => GraphPattern::Distinct {
            inner: down(inner, v, b),
        },
        GraphPattern::OrderBy { inner, expression } => GraphPattern::OrderBy {
            inner: down(inner, v, b),
            expression,
        },
        GraphPattern::Group {
            inner,
            variables: keys,
            aggregates,
        } if v.iter().all(|x| keys.contains(x)) => GraphPattern::Group {
            inner: down(inner, v, b),
            variables: keys,
            aggregates,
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

/// `pattern` with each `OPTIONAL { X }` (without a condition) as `LATERAL
/// { OPTIONAL { X } }`: the same rows, but a server that has `LATERAL`
/// looks `X` up from each row's bound terms instead of planning it as a
/// join with every match of `X` in the store (Oxigraph server does: 1.3 s
/// against 13 ms for one growth ring of a 39,000-quad wASN).
pub(in crate::store) fn lateral_optionals(pattern: GraphPattern) -> GraphPattern {
    let down = |p: Box<GraphPattern>| Box::new(lateral_optionals(*p));
    match pattern {
        GraphPattern::LeftJoin {
            left,
            right,
            expression: None,
        } => GraphPattern::Lateral {
            left: down(left),
            right: Box::new(GraphPattern::LeftJoin {
                left: Box::new(GraphPattern::Bgp {
                    patterns: Vec::new(),
                }),
                right: down(right),
                expression: None,
            }),
        },
        GraphPattern::Filter { expr, inner } => GraphPattern::Filter {
            expr,
            inner: down(inner),
        },
        GraphPattern::Extend {
            inner,
            variable,
            expression,
        } => GraphPattern::Extend {
            inner: down(inner),
            variable,
            expression,
        },
        GraphPattern::Join { left, right } => GraphPattern::Join {
            left: down(left),
            right: down(right),
        },
        GraphPattern::Union { left, right } => GraphPattern::Union {
            left: down(left),
            right: down(right),
        },
        GraphPattern::Project { inner, variables } => GraphPattern::Project {
            inner: down(inner),
            variables,
        },
        GraphPattern::Group {
            inner,
            variables,
            aggregates,
        } => GraphPattern::Group {
            inner: down(inner),
            variables,
            aggregates,
        },
        GraphPattern::OrderBy { inner, expression } => GraphPattern::OrderBy {
            inner: down(inner),
            expression,
        },
        other => other,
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
