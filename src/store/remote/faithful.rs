//! Makes spargebra's serialization say what the algebra says.
//!
//! spargebra 0.4.8 writes arithmetic without parentheses (`Display` for
//! `Expression::Multiply(a, Subtract(b, c))` gives `a * b - c`), so a query
//! sent to a server as text could compute something else than the same
//! algebra on the embedded store. Every arithmetic (and `!`) operand that is
//! itself arithmetic is wrapped in a one-argument `COALESCE`, the identity,
//! which the serializer writes with its parentheses.

use spargebra::algebra::{AggregateExpression, Expression, GraphPattern, OrderExpression};
use spargebra::term::GraphNamePattern;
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

/// `update`, serialized faithfully; a `DELETE`/`INSERT` template writes
/// its `GRAPH` blocks with no `.` after them (optional in the grammar,
/// refused by Virtuoso 7).
pub(super) fn update_text(update: &Update) -> String {
    let mut text = String::new();
    if let Some(base) = &update.base_iri {
        text.push_str(&format!("BASE <{base}>\n"));
    }
    for op in &update.operations {
        let op = match op.clone() {
            GraphUpdateOperation::DeleteInsert {
                delete,
                insert,
                using,
                pattern,
            } => {
                let mut head = String::new();
                template(
                    &mut head,
                    "DELETE",
                    delete
                        .iter()
                        .map(|q| quad(&q.graph_name, &q.subject, &q.predicate, &q.object)),
                );
                template(
                    &mut head,
                    "INSERT",
                    insert
                        .iter()
                        .map(|q| quad(&q.graph_name, &q.subject, &q.predicate, &q.object)),
                );
                // spargebra's own text for what follows the templates.
                let tail = GraphUpdateOperation::DeleteInsert {
                    delete: Vec::new(),
                    insert: Vec::new(),
                    using,
                    pattern: Box::new(pattern_of(*pattern)),
                };
                format!("{head}{tail}")
            }
            other => other.to_string(),
        };
        text.push_str(&op);
        text.push_str(" ;\n");
    }
    text
}

/// A template quad as `(graph, triple)` text (no graph: the default).
fn quad(
    g: &GraphNamePattern,
    s: &impl std::fmt::Display,
    p: &impl std::fmt::Display,
    o: &impl std::fmt::Display,
) -> (Option<String>, String) {
    let graph = (*g != GraphNamePattern::DefaultGraph).then(|| g.to_string());
    (graph, format!("{s} {p} {o}"))
}

/// A `DELETE` or `INSERT` template of `(graph, triple)`s, each graph's
/// triples in one block.
fn template(
    out: &mut String,
    keyword: &str,
    quads: impl Iterator<Item = (Option<String>, String)>,
) {
    let quads: Vec<(Option<String>, String)> = quads.collect();
    if quads.is_empty() {
        return;
    }
    out.push_str(keyword);
    out.push_str(" {\n");
    let mut i = 0;
    while i < quads.len() {
        let graph = &quads[i].0;
        let mut j = i;
        while j < quads.len() && quads[j].0 == *graph {
            j += 1;
        }
        let triples: Vec<&str> = quads[i..j].iter().map(|q| q.1.as_str()).collect();
        match graph {
            Some(g) => out.push_str(&format!("\tGRAPH {g} {{ {} }}\n", triples.join(" . "))),
            None => {
                for t in triples {
                    out.push_str(&format!("\t{t} .\n"));
                }
            }
        }
        i = j;
    }
    out.push_str("}\n");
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

    /// An update's text parses back to its algebra, its templates'
    /// `GRAPH` blocks followed by no `.`.
    #[test]
    fn templates_have_no_dot_after_a_graph_block() -> Result<(), spargebra::SparqlSyntaxError> {
        let text = "PREFIX : <urn:x:> DELETE { GRAPH :g { ?s :w ?w } GRAPH :h { ?s :v 1 . ?s :u 2 } ?s :d 3 } \
            INSERT { GRAPH :g { ?s :w ?n } } USING :g WHERE { ?s :w ?w BIND(?w + 1 AS ?n) } ; \
            INSERT DATA { GRAPH :g { :a :b :c } }";
        let parsed = spargebra::SparqlParser::new().parse_update(text)?;
        let sent = update_text(&parsed);
        assert!(!sent.contains("} ."), "{sent}");
        // The same templates, and spargebra's own text for the rest.
        let back = spargebra::SparqlParser::new().parse_update(&sent)?;
        for (a, b) in back.operations.iter().zip(&parsed.operations) {
            match (a, b) {
                (
                    GraphUpdateOperation::DeleteInsert {
                        delete,
                        insert,
                        using,
                        ..
                    },
                    GraphUpdateOperation::DeleteInsert {
                        delete: d,
                        insert: i,
                        using: u,
                        ..
                    },
                ) => assert_eq!((delete, insert, using), (d, i, u)),
                _ => assert_eq!(a, b),
            }
        }
        let own = parsed.to_string();
        let tail = |t: &str| t[t.find("USING").unwrap_or(0)..].to_owned();
        assert_eq!(tail(&sent), tail(&own));
        Ok(())
    }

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
