//! The hard stop of a [`Deadline`]: a check on every solution that passes
//! through a join, union, minus, lateral or into a filter, which oxigraph's
//! own cancellation (checked at store reads only) does not give.
//!
//! How: the query is optimised here (sparopt, the optimiser oxigraph runs),
//! each such node of the optimised plan is wrapped in an `Extend` that
//! binds a fresh variable to a custom function call, and the result is
//! evaluated with oxigraph's optimiser off, so that the checks stay where
//! they were put (the optimiser would push a variable-free check down to
//! the leaves, below the cross product it should stop). Past the deadline
//! the function unwinds with [`Passed`]; the unwind is caught where the
//! store calls oxigraph ([`stopped`], [`Guarded`]) and becomes oxigraph's
//! `Cancelled` error. A custom function cannot stop an evaluation any
//! other way: its `None` would only leave its variable unbound.
//!
//! Architecture invariant: the checks' variables are named outside SPARQL's
//! variable syntax (`wasn-alive-N`), so they can never meet a variable of
//! the query's, and every query form drops them (`SELECT` projects, the
//! others never show bindings).

use crate::store::limit::Deadline;
use oxigraph::model::{Literal, NamedNode, Term, Variable};
use oxigraph::sparql::{
    CancellationToken, QueryEvaluationError, QueryResults, QuerySolutionIter, QueryTripleIter,
    SparqlEvaluator,
};
use sparopt::Optimizer;
use sparopt::algebra::{Expression, Function, GraphPattern};
use std::any::Any;
use std::panic::{self, AssertUnwindSafe};
use std::sync::Once;
use std::time::Instant;

/// The custom function of the checks. An IRI of no vocabulary: a query
/// that calls it itself gets an ordinary `true`.
const ALIVE: &str = "urn:x-wasn:deadline-alive";

/// The payload of the unwind that stops an evaluation past its deadline.
struct Passed;

/// `evaluator` with `deadline`'s two stops: oxigraph's token and the
/// checks' function. Queries for it must come from [`query`] or [`update`]
/// (already optimised: the evaluator's own optimiser is off).
pub(in crate::store) fn evaluator(
    evaluator: SparqlEvaluator,
    deadline: &Deadline,
) -> SparqlEvaluator {
    with_checks(evaluator, deadline.token(), deadline.at(), None)
}

/// `evaluator` stopped past `deadline` by oxigraph's token alone, its
/// optimiser on: for the product's own named queries, which are index
/// lookups and scans that read the store as they go (where the token is
/// checked) and never a cross product of what they read. The checks'
/// rewrite, planned before the bindings are known and then frozen, turned
/// their lookups into scans: a deliberation at 1e6 quads took 19 s against
/// 43 ms. The results must keep `deadline` watched ([`owning`]).
pub(in crate::store) fn cancellable(
    evaluator: SparqlEvaluator,
    deadline: &Deadline,
) -> SparqlEvaluator {
    evaluator.with_cancellation_token(deadline.token())
}

/// `results` that keep `deadline` watched for as long as they are read.
pub(in crate::store) fn owning(
    results: QueryResults<'static>,
    deadline: Deadline,
) -> QueryResults<'static> {
    match results {
        QueryResults::Solutions(s) => {
            let variables = s.variables().into();
            QuerySolutionIter::new(
                variables,
                s.inspect(move |_| {
                    let _watched = &deadline;
                }),
            )
            .into()
        }
        other => other,
    }
}

fn with_checks(
    evaluator: SparqlEvaluator,
    token: CancellationToken,
    at: Instant,
    keep: Option<Deadline>,
) -> SparqlEvaluator {
    quiet_passed_unwinds();
    evaluator
        .with_cancellation_token(token.clone())
        .without_optimizations()
        .with_custom_function(NamedNode::new_unchecked(ALIVE), move |_| {
            let _watched = &keep;
            if token.is_cancelled() || Instant::now() >= at {
                token.cancel();
                panic::panic_any(Passed);
            }
            Some(Term::from(Literal::from(true)))
        })
}

/// `query` optimised, with the checks in place.
pub(in crate::store) fn query(query: spargebra::Query) -> spargebra::Query {
    use spargebra::Query as Q;
    match query {
        Q::Select {
            dataset,
            pattern,
            base_iri,
        } => Q::Select {
            dataset,
            pattern: guard(&pattern),
            base_iri,
        },
        Q::Construct {
            template,
            dataset,
            pattern,
            base_iri,
        } => Q::Construct {
            template,
            dataset,
            pattern: guard(&pattern),
            base_iri,
        },
        Q::Describe {
            dataset,
            pattern,
            base_iri,
        } => Q::Describe {
            dataset,
            pattern: guard(&pattern),
            base_iri,
        },
        Q::Ask {
            dataset,
            pattern,
            base_iri,
        } => Q::Ask {
            dataset,
            pattern: guard(&pattern),
            base_iri,
        },
    }
}

/// `update` with every `WHERE` optimised and checked.
pub(in crate::store) fn update(mut update: spargebra::Update) -> spargebra::Update {
    for operation in &mut update.operations {
        if let spargebra::GraphUpdateOperation::DeleteInsert { pattern, .. } = operation {
            **pattern = guard(pattern);
        }
    }
    update
}

fn guard(pattern: &spargebra::algebra::GraphPattern) -> spargebra::algebra::GraphPattern {
    let optimised = Optimizer::optimize_graph_pattern(pattern.into());
    let mut n = 0;
    (&checked(optimised, &mut n)).into()
}

/// `pattern` with a check above every node that can produce many more
/// solutions than it reads (a join's product) or reject them unseen (a
/// filter's input).
fn checked(pattern: GraphPattern, n: &mut usize) -> GraphPattern {
    let mut rec = |p: Box<GraphPattern>| Box::new(checked(*p, n));
    let (pattern, check) = match pattern {
        GraphPattern::Join {
            left,
            right,
            algorithm,
        } => (
            GraphPattern::Join {
                left: rec(left),
                right: rec(right),
                algorithm,
            },
            true,
        ),
        GraphPattern::LeftJoin {
            left,
            right,
            expression,
            algorithm,
        } => (
            GraphPattern::LeftJoin {
                left: rec(left),
                right: rec(right),
                expression,
                algorithm,
            },
            true,
        ),
        GraphPattern::Lateral { left, right } => (
            GraphPattern::Lateral {
                left: rec(left),
                right: rec(right),
            },
            true,
        ),
        GraphPattern::Minus {
            left,
            right,
            algorithm,
        } => (
            GraphPattern::Minus {
                left: rec(left),
                right: rec(right),
                algorithm,
            },
            true,
        ),
        GraphPattern::Union { inner } => (
            GraphPattern::Union {
                inner: inner.into_iter().map(|p| checked(p, n)).collect(),
            },
            true,
        ),
        GraphPattern::Filter { inner, expression } => {
            // The filter's input is checked, not its output: a filter that
            // rejects every row of a product would hide the product.
            let inner = Box::new(check_above(checked(*inner, n), n));
            return GraphPattern::Filter { inner, expression };
        }
        other => (map_children(other, n), false),
    };
    if check {
        check_above(pattern, n)
    } else {
        pattern
    }
}

/// The nodes that pass their children's solutions on (or read none).
fn map_children(pattern: GraphPattern, n: &mut usize) -> GraphPattern {
    let mut rec = |p: Box<GraphPattern>| Box::new(checked(*p, n));
    match pattern {
        GraphPattern::Extend {
            inner,
            variable,
            expression,
        } => GraphPattern::Extend {
            inner: rec(inner),
            variable,
            expression,
        },
        GraphPattern::OrderBy { inner, expression } => GraphPattern::OrderBy {
            inner: rec(inner),
            expression,
        },
        GraphPattern::Project { inner, variables } => GraphPattern::Project {
            inner: rec(inner),
            variables,
        },
        GraphPattern::Distinct { inner } => GraphPattern::Distinct { inner: rec(inner) },
        GraphPattern::Reduced { inner } => GraphPattern::Reduced { inner: rec(inner) },
        GraphPattern::Slice {
            inner,
            start,
            length,
        } => GraphPattern::Slice {
            inner: rec(inner),
            start,
            length,
        },
        GraphPattern::Group {
            inner,
            variables,
            aggregates,
        } => GraphPattern::Group {
            inner: rec(inner),
            variables,
            aggregates,
        },
        GraphPattern::Service {
            name,
            inner,
            silent,
        } => GraphPattern::Service {
            name,
            inner: rec(inner),
            silent,
        },
        leaf => leaf,
    }
}

fn check_above(pattern: GraphPattern, n: &mut usize) -> GraphPattern {
    if matches!(&pattern, GraphPattern::Extend { expression: Expression::FunctionCall(Function::Custom(f), _), .. } if f.as_str() == ALIVE)
    {
        return pattern;
    }
    *n += 1;
    GraphPattern::Extend {
        inner: Box::new(pattern),
        // Not a SPARQL VARNAME ('-'), so never one of the query's.
        variable: Variable::new_unchecked(format!("wasn-alive-{n}")),
        expression: Expression::FunctionCall(
            Function::Custom(NamedNode::new_unchecked(ALIVE)),
            Vec::new(),
        ),
    }
}

/// Runs `f`, turning a deadline's unwind into oxigraph's `Cancelled`; any
/// other panic goes on unwinding.
pub(in crate::store) fn stopped<T>(
    f: impl FnOnce() -> Result<T, QueryEvaluationError>,
) -> Result<T, QueryEvaluationError> {
    panic::catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|payload| Err(passed(payload)))
}

fn passed(payload: Box<dyn Any + Send>) -> QueryEvaluationError {
    if payload.is::<Passed>() {
        QueryEvaluationError::Cancelled
    } else {
        panic::resume_unwind(payload)
    }
}

/// Lazy results whose rows stop with `Cancelled` once the deadline passes.
pub(in crate::store) fn results(results: QueryResults<'static>) -> QueryResults<'static> {
    match results {
        QueryResults::Solutions(rows) => {
            let variables = rows.variables().to_vec().into();
            QueryResults::Solutions(QuerySolutionIter::new(variables, Guarded(Some(rows))))
        }
        QueryResults::Graph(triples) => {
            QueryResults::Graph(QueryTripleIter::new(Guarded(Some(triples))))
        }
        boolean @ QueryResults::Boolean(_) => boolean,
    }
}

/// An iterator of results that ends at the first deadline's unwind (it is
/// not resumed after one: oxigraph's state may be half-updated).
struct Guarded<I>(Option<I>);

impl<T, I: Iterator<Item = Result<T, QueryEvaluationError>>> Iterator for Guarded<I> {
    type Item = Result<T, QueryEvaluationError>;

    fn next(&mut self) -> Option<Self::Item> {
        let inner = self.0.as_mut()?;
        match panic::catch_unwind(AssertUnwindSafe(|| inner.next())) {
            Ok(next) => next,
            Err(payload) => {
                self.0 = None;
                Some(Err(passed(payload)))
            }
        }
    }
}

/// Keeps the deadline's unwinds off standard error: they are not bugs.
/// Every other panic reaches the hook that was there before.
fn quiet_passed_unwinds() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if !info.payload().is::<Passed>() {
                previous(info);
            }
        }));
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count_checks(p: &spargebra::algebra::GraphPattern) -> usize {
        p.to_string().matches(ALIVE).count()
    }

    #[test]
    fn a_filtered_join_is_checked_once_and_the_projection_is_kept()
    -> Result<(), oxigraph::sparql::SparqlSyntaxError> {
        let parsed = spargebra::SparqlParser::new().parse_query(
            "SELECT * WHERE { VALUES ?a { 1 2 } VALUES ?b { 3 4 } FILTER(?a < ?b) }",
        )?;
        let spargebra::Query::Select { pattern, .. } = query(parsed) else {
            panic!("a select stays a select");
        };
        assert_eq!(count_checks(&pattern), 1, "{pattern}");
        let spargebra::algebra::GraphPattern::Project { variables, .. } = &pattern else {
            panic!("the projection stays on top: {pattern}");
        };
        assert_eq!(variables.len(), 2, "no check variable is projected");
        Ok(())
    }

    #[test]
    fn a_plain_pattern_has_no_check() -> Result<(), oxigraph::sparql::SparqlSyntaxError> {
        let parsed = spargebra::SparqlParser::new().parse_query("ASK { ?s ?p ?o }")?;
        let spargebra::Query::Ask { pattern, .. } = query(parsed) else {
            panic!("an ask stays an ask");
        };
        assert_eq!(count_checks(&pattern), 0, "{pattern}");
        Ok(())
    }
}
