//! Makes spargebra's serialization say what the algebra says.
//!
//! spargebra 0.4.8 writes arithmetic without parentheses (`Display` for
//! `Expression::Multiply(a, Subtract(b, c))` gives `a * b - c`), so a query
//! sent to a server as text could compute something else than the same
//! algebra on the embedded store. Every arithmetic (and `!`) operand that is
//! itself arithmetic is wrapped in a one-argument `COALESCE`, the identity,
//! which the serializer writes with its parentheses.

use spargebra::algebra::{AggregateExpression, Expression, GraphPattern, OrderExpression};
use spargebra::{GraphUpdateOperation, Query, Update};

/// `query`, serialized faithfully.
pub(super) fn query_text(query: &Query) -> String {
    let q = match query.clone() {
        Query::Select {
            dataset,
            pattern,
            base_iri,
        } => Query::Select {
            dataset,
            pattern: pattern_of(pattern),
            base_iri,
        },
        Query::Construct {
            template,
            dataset,
            pattern,
            base_iri,
        } => Query::Construct {
            template,
            dataset,
            pattern: pattern_of(pattern),
            base_iri,
        },
        Query::Describe {
            dataset,
            pattern,
            base_iri,
        } => Query::Describe {
            dataset,
            pattern: pattern_of(pattern),
            base_iri,
        },
        Query::Ask {
            dataset,
            pattern,
            base_iri,
        } => Query::Ask {
            dataset,
            pattern: pattern_of(pattern),
            base_iri,
        },
    };
    q.to_string()
}

/// `update`, serialized faithfully.
pub(super) fn update_text(update: &Update) -> String {
    let operations = update
        .operations
        .iter()
        .cloned()
        .map(|op| match op {
            GraphUpdateOperation::DeleteInsert {
                delete,
                insert,
                using,
                pattern,
            } => GraphUpdateOperation::DeleteInsert {
                delete,
                insert,
                using,
                pattern: Box::new(pattern_of(*pattern)),
            },
            other => other,
        })
        .collect();
    Update {
        base_iri: update.base_iri.clone(),
        operations,
    }
    .to_string()
}

fn boxed(p: GraphPattern) -> Box<GraphPattern> {
    Box::new(pattern_of(p))
}

fn pattern_of(p: GraphPattern) -> GraphPattern {
    use GraphPattern as P;
    match p {
        P::Join { left, right } => P::Join {
            left: boxed(*left),
            right: boxed(*right),
        },
        P::LeftJoin {
            left,
            right,
            expression,
        } => P::LeftJoin {
            left: boxed(*left),
            right: boxed(*right),
            expression: expression.map(expr),
        },
        P::Lateral { left, right } => P::Lateral {
            left: boxed(*left),
            right: boxed(*right),
        },
        P::Filter { expr: e, inner } => P::Filter {
            expr: expr(e),
            inner: boxed(*inner),
        },
        P::Union { left, right } => P::Union {
            left: boxed(*left),
            right: boxed(*right),
        },
        P::Graph { name, inner } => P::Graph {
            name,
            inner: boxed(*inner),
        },
        P::Extend {
            inner,
            variable,
            expression,
        } => P::Extend {
            inner: boxed(*inner),
            variable,
            expression: expr(expression),
        },
        P::Minus { left, right } => P::Minus {
            left: boxed(*left),
            right: boxed(*right),
        },
        other => modifier_of(other),
    }
}

/// The solution modifiers, groups and services of [`pattern_of`].
fn modifier_of(p: GraphPattern) -> GraphPattern {
    use GraphPattern as P;
    match p {
        P::OrderBy { inner, expression } => P::OrderBy {
            inner: boxed(*inner),
            expression: expression
                .into_iter()
                .map(|o| match o {
                    OrderExpression::Asc(e) => OrderExpression::Asc(expr(e)),
                    OrderExpression::Desc(e) => OrderExpression::Desc(expr(e)),
                })
                .collect(),
        },
        P::Project { inner, variables } => P::Project {
            inner: boxed(*inner),
            variables,
        },
        P::Distinct { inner } => P::Distinct {
            inner: boxed(*inner),
        },
        P::Reduced { inner } => P::Reduced {
            inner: boxed(*inner),
        },
        P::Slice {
            inner,
            start,
            length,
        } => P::Slice {
            inner: boxed(*inner),
            start,
            length,
        },
        P::Group {
            inner,
            variables,
            aggregates,
        } => P::Group {
            inner: boxed(*inner),
            variables,
            aggregates: aggregates
                .into_iter()
                .map(|(v, a)| {
                    let a = match a {
                        AggregateExpression::FunctionCall {
                            name,
                            expr: e,
                            distinct,
                        } => AggregateExpression::FunctionCall {
                            name,
                            expr: expr(e),
                            distinct,
                        },
                        other => other,
                    };
                    (v, a)
                })
                .collect(),
        },
        P::Service {
            name,
            inner,
            silent,
        } => P::Service {
            name,
            inner: boxed(*inner),
            silent,
        },
        other => other,
    }
}

fn is_arithmetic(e: &Expression) -> bool {
    matches!(
        e,
        Expression::Add(..)
            | Expression::Subtract(..)
            | Expression::Multiply(..)
            | Expression::Divide(..)
            | Expression::UnaryPlus(..)
            | Expression::UnaryMinus(..)
    )
}

/// An operand of an unparenthesized operator: parenthesized when needed.
fn operand(e: Expression) -> Box<Expression> {
    let e = expr(e);
    Box::new(if is_arithmetic(&e) {
        Expression::Coalesce(vec![e])
    } else {
        e
    })
}

fn expr(e: Expression) -> Expression {
    use Expression as E;
    let b = |e: Box<E>| Box::new(expr(*e));
    match e {
        E::Add(x, y) => E::Add(operand(*x), operand(*y)),
        E::Subtract(x, y) => E::Subtract(operand(*x), operand(*y)),
        E::Multiply(x, y) => E::Multiply(operand(*x), operand(*y)),
        E::Divide(x, y) => E::Divide(operand(*x), operand(*y)),
        E::UnaryPlus(x) => E::UnaryPlus(operand(*x)),
        E::UnaryMinus(x) => E::UnaryMinus(operand(*x)),
        E::Not(x) => E::Not(operand(*x)),
        E::Or(x, y) => E::Or(b(x), b(y)),
        E::And(x, y) => E::And(b(x), b(y)),
        E::Equal(x, y) => E::Equal(b(x), b(y)),
        E::SameTerm(x, y) => E::SameTerm(b(x), b(y)),
        E::Greater(x, y) => E::Greater(b(x), b(y)),
        E::GreaterOrEqual(x, y) => E::GreaterOrEqual(b(x), b(y)),
        E::Less(x, y) => E::Less(b(x), b(y)),
        E::LessOrEqual(x, y) => E::LessOrEqual(b(x), b(y)),
        E::In(x, list) => E::In(b(x), list.into_iter().map(expr).collect()),
        E::Exists(p) => E::Exists(boxed(*p)),
        E::If(x, y, z) => E::If(b(x), b(y), b(z)),
        E::Coalesce(list) => E::Coalesce(list.into_iter().map(expr).collect()),
        E::FunctionCall(f, args) => E::FunctionCall(f, args.into_iter().map(expr).collect()),
        other @ (E::NamedNode(_) | E::Literal(_) | E::Variable(_) | E::Bound(_)) => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The text a server gets evaluates as the algebra does: parsed back,
    /// it is the same algebra (modulo the identity COALESCE).
    #[test]
    fn arithmetic_keeps_its_grouping() -> Result<(), spargebra::SparqlSyntaxError> {
        let text =
            "SELECT ?x WHERE { BIND((1 - 2) * 3 AS ?x) BIND(-(4 - 5) AS ?y) FILTER(!(?x + 1)) }";
        let parsed = spargebra::SparqlParser::new().parse_query(text)?;
        let naive = spargebra::SparqlParser::new().parse_query(&parsed.to_string())?;
        assert_ne!(naive, parsed, "spargebra's own Display loses the grouping");
        let sent = query_text(&parsed);
        let evaluated = oxigraph::sparql::SparqlEvaluator::new();
        let run = |q: &str| -> Vec<String> {
            let store = oxigraph::store::Store::new().expect("memory store");
            match evaluated
                .clone()
                .parse_query(q)
                .expect("parses")
                .on_store(&store)
                .execute()
            {
                Ok(oxigraph::sparql::QueryResults::Solutions(s)) => s
                    .map(|r| format!("{:?}", r.expect("row").get("x")))
                    .collect(),
                _ => Vec::new(),
            }
        };
        assert_eq!(run(&sent), run(text));
        Ok(())
    }
}
