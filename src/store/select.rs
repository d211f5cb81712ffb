//! A SELECT over quads that are not a knowledge base: `wasn import-map`
//! runs a mapping's pose query on the parsed source map, held in a
//! throwaway in-memory oxigraph store so that oxigraph stays behind this
//! module.

use super::StoreError;
use super::depth::{self, Language};
use oxigraph::model::{Quad, Variable};
use oxigraph::sparql::{QueryResults, QuerySolution, SparqlEvaluator};
use oxigraph::store::Store as OxStore;

/// The rows of a SELECT and the variables it projects.
#[derive(Debug, Default)]
pub struct Selection {
    /// The projected variables, in the query's order.
    pub variables: Vec<Variable>,
    /// The rows, in evaluation order.
    pub rows: Vec<QuerySolution>,
}

/// Parses a SELECT given as text from outside `queries/` (a mapping
/// file's pose query): scanned for depth first, a syntax error positioned
/// inside the text and shortened as for the user's queries.
///
/// # Errors
/// [`StoreError::TooDeep`], [`StoreError::PlanTooDeep`],
/// [`StoreError::Syntax`], or
/// [`StoreError::NotASelect`] for another query form.
pub fn parse_select(text: &str) -> Result<spargebra::Query, StoreError> {
    depth::check(text.as_bytes(), Language::Sparql)?;
    // On a large stack, its plan's depth bounded, as the user's queries.
    let query = super::plan::bare_query(text)?;
    match query {
        spargebra::Query::Select { .. } => Ok(query),
        _ => Err(StoreError::NotASelect),
    }
}

/// Runs `query` (already parsed, a SELECT) on `quads` alone: the default
/// graph is the quads' default graph, the ontology is not there.
///
/// # Errors
/// An evaluation error, or [`StoreError::NotASelect`] for another query
/// form.
///
/// # Complexity
/// Loads the quads once (O(|quads|) index insertions), then whatever the
/// query costs.
pub fn select_over(quads: &[Quad], query: &spargebra::Query) -> Result<Selection, StoreError> {
    let store = OxStore::new()?;
    store.extend(quads.iter().cloned())?;
    match SparqlEvaluator::new()
        .for_query(query.clone())
        .on_store(&store)
        .execute()?
    {
        QueryResults::Solutions(s) => {
            let variables = s.variables().to_vec();
            let rows = s.collect::<Result<Vec<_>, _>>()?;
            Ok(Selection { variables, rows })
        }
        _ => Err(StoreError::NotASelect),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use oxigraph::model::{GraphName, Literal, NamedNode};

    #[test]
    fn a_select_runs_on_the_given_quads_only() -> Result<(), Box<dyn std::error::Error>> {
        let s = NamedNode::new("http://example.org/s")?;
        let p = NamedNode::new("http://example.org/p")?;
        let quads = [Quad::new(
            s.clone(),
            p,
            Literal::from(2.5),
            GraphName::DefaultGraph,
        )];
        let query = spargebra::SparqlParser::new().parse_query(
            "SELECT ?s ?v WHERE { ?s <http://example.org/p> ?v . \
             OPTIONAL { ?s a ?c } FILTER(!BOUND(?c)) }",
        )?;
        let got = select_over(&quads, &query)?;
        assert_eq!(got.variables.len(), 2);
        assert_eq!(got.rows.len(), 1);
        assert_eq!(got.rows[0].get("s"), Some(&s.into()));
        Ok(())
    }

    #[test]
    fn an_ask_is_refused() -> Result<(), Box<dyn std::error::Error>> {
        let query = spargebra::SparqlParser::new().parse_query("ASK { ?s ?p ?o }")?;
        assert!(matches!(
            select_over(&[], &query),
            Err(StoreError::NotASelect)
        ));
        assert!(matches!(
            parse_select("ASK { ?s ?p ?o }"),
            Err(StoreError::NotASelect)
        ));
        Ok(())
    }

    #[test]
    fn a_broken_select_is_positioned_and_short() {
        let Err(e) = parse_select("SELECT ?x WHERE {\n  ?x ex:p ?y }") else {
            panic!("an undeclared prefix parses");
        };
        let text = e.to_string();
        assert!(text.contains("2:"), "{text}");
        assert!(text.chars().count() < 300, "{text}");
    }
}
