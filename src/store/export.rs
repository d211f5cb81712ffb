//! What users run and take out: their SPARQL queries and updates, exports
//! in the RDF 1.2 syntaxes, and the canonical dump tests compare.
//!
//! Architecture invariant: the user's text is parsed as given, with the
//! [`PREFIXES`](crate::vocab::PREFIXES) predeclared; nothing is added to it. The
//! ontology graph never leaves through an export (every store recreates it).
//! No command-line type lives here: the binary maps its flags onto
//! [`ExportFormat`].

use super::Backend;
use super::depth::{self, Language};
use super::guard;
use super::limit::Deadline;
use super::plan;
use super::queries::{PREFIXES, evaluator};
use super::{ONTOLOGY_GRAPH, Store, StoreError};
use oxigraph::io::{RdfFormat, RdfSerializer};
use oxigraph::model::{GraphName, GraphNameRef};
use oxigraph::sparql::QueryResults;
use std::fmt;
use std::io::Write;
use std::str::FromStr;

/// An export syntax.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportFormat {
    /// Turtle 1.2 (default graph).
    Turtle,
    /// TriG 1.2 (all graphs).
    Trig,
    /// N-Quads 1.2 (all graphs).
    Nquads,
    /// N-Triples 1.2 (default graph).
    Ntriples,
}

impl ExportFormat {
    /// Every export syntax.
    pub const ALL: [Self; 4] = [Self::Turtle, Self::Trig, Self::Nquads, Self::Ntriples];

    /// The name users type (`turtle`, `trig`, `nquads`, `ntriples`).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Turtle => "turtle",
            Self::Trig => "trig",
            Self::Nquads => "nquads",
            Self::Ntriples => "ntriples",
        }
    }

    /// The RDF syntax written.
    #[must_use]
    pub const fn rdf_format(self) -> RdfFormat {
        match self {
            Self::Turtle => RdfFormat::Turtle,
            Self::Trig => RdfFormat::TriG,
            Self::Nquads => RdfFormat::NQuads,
            Self::Ntriples => RdfFormat::NTriples,
        }
    }

    /// Whether the syntax carries named graphs (TriG, N-Quads) or only the
    /// default graph (Turtle, N-Triples).
    #[must_use]
    pub const fn has_graphs(self) -> bool {
        matches!(self, Self::Trig | Self::Nquads)
    }
}

impl fmt::Display for ExportFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is no [`ExportFormat`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown export format {0:?} (expected turtle, trig, nquads or ntriples)")]
pub struct UnknownExportFormat(pub String);

impl FromStr for ExportFormat {
    type Err = UnknownExportFormat;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| UnknownExportFormat(s.to_owned()))
    }
}

impl Store {
    /// Runs a user's SPARQL query without a time limit; see
    /// [`Store::query_within`].
    ///
    /// # Errors
    /// As [`Store::query_within`].
    pub fn query(&self, text: &str, union: bool) -> Result<QueryResults<'static>, StoreError> {
        self.query_within(text, union, None)
    }

    /// Runs a user's SPARQL query, cancelled at `deadline`: the results are
    /// lazy, and a row asked for past the deadline is an error (which
    /// [`Deadline::cancelled`] names). The dataset is the query's own when
    /// it has `FROM` or `FROM NAMED`; otherwise the default graph is the
    /// knowledge base plus the ontology graph, or every graph with `union`
    /// (refused together with `FROM`: the two say different things).
    ///
    /// # Errors
    /// Syntax errors carry the position and a hint; `union` with `FROM` is
    /// [`StoreError::UnionWithFrom`].
    pub fn query_within(
        &self,
        text: &str,
        union: bool,
        deadline: Option<&Deadline>,
    ) -> Result<QueryResults<'static>, StoreError> {
        depth::check(text.as_bytes(), Language::Sparql)?;
        let parsed = plan::query(text, deadline.is_some())?;
        let ox = match &self.backend {
            Backend::Remote(remote) => return self.remote_user_query(remote, text, union),
            Backend::Embedded(ox) => ox,
        };
        let mut prepared = match deadline {
            Some(d) => guard::evaluator(evaluator(), d).for_query(parsed),
            None => evaluator().for_query(parsed),
        };
        let own_dataset = !prepared.dataset().is_default_dataset();
        match (own_dataset, union) {
            (true, true) => return Err(StoreError::UnionWithFrom),
            // FROM / FROM NAMED: oxigraph evaluates the query's dataset.
            (true, false) => {}
            (false, true) => prepared.dataset_mut().set_default_graph_as_union(),
            (false, false) => prepared.dataset_mut().set_default_graph(vec![
                GraphName::DefaultGraph,
                ONTOLOGY_GRAPH.into_owned().into(),
            ]),
        }
        let bound = prepared.on_store(ox);
        let results = match deadline {
            Some(_) => guard::stopped(|| bound.execute()).map(guard::results),
            None => bound.execute(),
        };
        results.map_err(|e| cancelled_or(deadline, e.into()))
    }

    /// Runs a SPARQL update without a time limit; see
    /// [`Store::update_within`].
    ///
    /// # Errors
    /// As [`Store::update_within`].
    pub fn update(&self, text: &str) -> Result<(), StoreError> {
        self.update_within(text, None)
    }

    /// Runs a SPARQL update atomically, refused when it would leave a
    /// weight that breaks a rule, and rolled back when `deadline` passes
    /// before it commits (oxigraph checks the deadline while it evaluates
    /// a `WHERE`; see [`Deadline`]).
    ///
    /// # Errors
    /// Syntax errors carry the position and a hint; a failing, refused or
    /// cancelled update changes nothing.
    ///
    /// # Complexity
    /// The update, then O(weights) lookups to check every weight.
    pub fn update_within(&self, text: &str, deadline: Option<&Deadline>) -> Result<(), StoreError> {
        depth::check(text.as_bytes(), Language::Sparql)?;
        let parsed = plan::update(text, deadline.is_some())?;
        let ox = match &self.backend {
            Backend::Remote(remote) => return self.remote_user_update(remote, text),
            Backend::Embedded(ox) => ox,
        };
        let update = match deadline {
            Some(d) => guard::evaluator(evaluator(), d).for_update(parsed),
            None => evaluator().for_update(parsed),
        };
        // In a transaction, so that an update leaving a weight that breaks
        // a rule (1.7, "abc", a second weight on a reifier) is undone.
        let mut transaction = ox.start_transaction()?;
        let cancelled = |d: &Deadline| d.cancelled_update();
        let applied = guard::stopped(|| {
            Ok(update
                .on_transaction(&mut transaction)
                .execute()
                .map_err(StoreError::from))
        });
        match (applied, deadline) {
            // Dropping the transaction rolls it back.
            (Err(_), Some(d)) => return Err(cancelled(d)),
            (Ok(Err(_)), Some(d)) if d.expired() => return Err(cancelled(d)),
            (Ok(result), _) => result?,
            (Err(e), None) => return Err(e.into()),
        }
        super::check_all_in(&transaction)?;
        if let Some(deadline) = deadline.filter(|d| d.expired()) {
            // Dropping the transaction rolls it back.
            return Err(deadline.cancelled_update());
        }
        super::kill::point(super::kill::Point::WriteStaged);
        transaction.commit()?;
        super::kill::point(super::kill::Point::WriteCommitted);
        Ok(())
    }

    /// Writes the store. Turtle and N-Triples write the default graph (the
    /// knowledge base); TriG and N-Quads write every graph but the ontology
    /// graph, which every store recreates itself.
    ///
    /// # Errors
    /// On IO or storage failures.
    pub fn export(&self, format: ExportFormat, writer: impl Write) -> Result<(), StoreError> {
        let io = |source: std::io::Error| StoreError::Io {
            path: "export".to_owned(),
            source,
        };
        let mut serializer = RdfSerializer::from_format(format.rdf_format());
        for (prefix, iri) in PREFIXES {
            serializer = serializer
                .with_prefix(*prefix, *iri)
                .expect("static prefixes are valid");
        }
        let ox = match &self.backend {
            Backend::Remote(remote) => {
                return self.remote_export(remote, format, serializer, writer);
            }
            Backend::Embedded(ox) => ox,
        };
        if !format.has_graphs() {
            ox.dump_graph_to_writer(GraphNameRef::DefaultGraph, serializer, writer)
                .map_err(|e| io(e.into()))?;
            return Ok(());
        }
        let mut w = serializer.for_writer(writer);
        for quad in ox.iter() {
            let quad = quad?;
            if quad.graph_name.as_ref() != GraphNameRef::NamedNode(ONTOLOGY_GRAPH) {
                w.serialize_quad(&quad).map_err(io)?;
            }
        }
        w.finish().map_err(io)?;
        Ok(())
    }

    /// Every quad in N-Quads, sorted: a byte-comparable snapshot for tests
    /// that check a failed operation left the store as it was.
    ///
    /// # Errors
    /// On storage failures.
    pub fn canonical_dump(&self) -> Result<String, StoreError> {
        let ox = match &self.backend {
            Backend::Remote(remote) => return self.remote_dump(remote),
            Backend::Embedded(ox) => ox,
        };
        let mut lines = ox
            .iter()
            .map(|q| q.map(|q| q.to_string()))
            .collect::<Result<Vec<_>, _>>()?;
        lines.sort();
        Ok(lines.join(" .\n"))
    }
}

/// A query's evaluation error, or the cancellation it is once `deadline`
/// passed.
fn cancelled_or(deadline: Option<&Deadline>, e: StoreError) -> StoreError {
    match deadline {
        Some(deadline) if deadline.expired() => deadline.cancelled(),
        _ => e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_names_round_trip() {
        for f in ExportFormat::ALL {
            assert_eq!(f.name().parse::<ExportFormat>(), Ok(f));
        }
        assert!("rdfxml".parse::<ExportFormat>().is_err());
    }

    fn count(store: &Store, query: &str, union: bool) -> Result<usize, StoreError> {
        match store.query(query, union)? {
            QueryResults::Solutions(rows) => Ok(rows.collect::<Result<Vec<_>, _>>()?.len()),
            _ => Err(StoreError::UnionWithFrom),
        }
    }

    #[test]
    fn from_and_from_named_are_honoured_and_refused_with_union() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        store.update(
            "INSERT DATA { <http://e/kb> <http://e/p> 1 . \
             GRAPH <http://e/g> { <http://e/a> <http://e/p> 2 . <http://e/b> <http://e/p> 3 } }",
        )?;
        let all = "SELECT * WHERE { ?s <http://e/p> ?o }";
        assert_eq!(count(&store, all, false)?, 1, "the knowledge base");
        assert_eq!(count(&store, all, true)?, 3, "every graph");
        let from = "SELECT * FROM <http://e/g> WHERE { ?s <http://e/p> ?o }";
        assert_eq!(count(&store, from, false)?, 2, "the graph FROM names");
        let named = "SELECT * FROM NAMED <http://e/g> WHERE { GRAPH ?g { ?s ?p ?o } }";
        assert_eq!(count(&store, named, false)?, 2);
        let refused = store.query(from, true).err().map(|e| e.to_string());
        assert!(
            refused
                .as_deref()
                .is_some_and(|m| m.contains("drop --union")),
            "{refused:?}"
        );
        Ok(())
    }

    #[test]
    fn a_passed_deadline_cancels_a_query_and_rolls_an_update_back() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        let deadline = Deadline::start(std::time::Duration::from_millis(1))?;
        while !deadline.expired() {
            std::thread::yield_now();
        }
        let before = store.canonical_dump()?;
        let e = store.update_within(
            "INSERT { <http://e/a> <http://e/p> ?o } WHERE { ?s ?p ?o }",
            Some(&deadline),
        );
        assert!(
            matches!(e, Err(StoreError::UpdateCancelled { .. })),
            "{e:?}"
        );
        assert_eq!(store.canonical_dump()?, before);
        let rows = store.query_within("SELECT * WHERE { ?s ?p ?o }", false, Some(&deadline));
        let cancelled = match rows {
            Err(StoreError::QueryCancelled { .. }) => true,
            Ok(QueryResults::Solutions(mut rows)) => rows.next().is_some_and(|r| r.is_err()),
            _ => false,
        };
        assert!(cancelled);
        Ok(())
    }

    /// Products of ten `VALUES` of ten (1e10 rows), joined in memory.
    const PRODUCTS: [&str; 3] = [
        include_str!("../../tests/fixtures/timeout/count_product.rq"),
        include_str!("../../tests/fixtures/timeout/rejected_product.rq"),
        include_str!("../../tests/fixtures/timeout/ask_product.rq"),
    ];

    fn first_row_or_answer(results: QueryResults<'static>) -> Result<(), StoreError> {
        match results {
            QueryResults::Solutions(mut rows) => rows.next().transpose().map(drop)?,
            QueryResults::Graph(mut triples) => triples.next().transpose().map(drop)?,
            QueryResults::Boolean(_) => {}
        }
        Ok(())
    }

    #[test]
    fn a_deadline_stops_queries_that_compute_without_reading() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        for query in PRODUCTS {
            let deadline = Deadline::start(std::time::Duration::from_millis(200))?;
            let e = store
                .query_within(query, false, Some(&deadline))
                .and_then(first_row_or_answer);
            // Cancelled at execute, or at the first row (the rows are lazy).
            let cancelled = matches!(
                e,
                Err(StoreError::QueryCancelled { .. }
                    | StoreError::Query(oxigraph::sparql::QueryEvaluationError::Cancelled))
            );
            assert!(cancelled, "{query}: {e:?}");
        }
        Ok(())
    }

    #[test]
    fn a_deadline_stops_an_update_that_computes_and_rolls_it_back() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        let before = store.canonical_dump()?;
        let update = include_str!("../../tests/fixtures/timeout/update_product.ru");
        let deadline = Deadline::start(std::time::Duration::from_millis(200))?;
        let e = store.update_within(update, Some(&deadline));
        assert!(
            matches!(e, Err(StoreError::UpdateCancelled { .. })),
            "{e:?}"
        );
        assert_eq!(store.canonical_dump()?, before);
        Ok(())
    }

    #[test]
    fn a_query_limit_stops_the_products_own_queries() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        store.set_query_limit(Some(std::time::Duration::ZERO));
        let e = store.stats();
        assert!(
            matches!(e, Err(StoreError::QueryCancelled { .. })),
            "{:?}",
            e.err()
        );
        store.set_query_limit(Some(std::time::Duration::from_secs(3600)));
        assert!(store.stats().is_ok(), "a limit not reached changes nothing");
        Ok(())
    }

    #[test]
    fn a_limited_query_gives_the_unlimited_answer() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        store.update(
            "INSERT DATA { <http://e/a> <http://e/p> 1, 2 . <http://e/b> <http://e/p> 3 . \
             <http://e/a> <http://e/q> 4 }",
        )?;
        let query = "SELECT ?s ?o ?x WHERE { ?s <http://e/p> ?o OPTIONAL { ?s <http://e/q> ?x } \
                     MINUS { ?s <http://e/p> 3 } FILTER(?o > 0) } ORDER BY ?s ?o";
        let rows = |deadline: Option<&Deadline>| -> Result<Vec<String>, StoreError> {
            match store.query_within(query, false, deadline)? {
                QueryResults::Solutions(rows) => Ok(rows
                    .map(|r| r.map(|r| format!("{:?}", r.values())))
                    .collect::<Result<_, _>>()?),
                _ => Ok(Vec::new()),
            }
        };
        let deadline = Deadline::start(std::time::Duration::from_secs(3600))?;
        let limited = rows(Some(&deadline))?;
        assert_eq!(limited, rows(None)?);
        assert_eq!(limited.len(), 2, "{limited:?}");
        Ok(())
    }

    #[test]
    fn an_export_leaves_the_ontology_out_and_reloads() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        store.load_turtle(
            "kb.ttl",
            "@prefix t: <http://example.org/t#> . @prefix wasn: <https://w3id.org/wasn#> .\n\
             t:a <https://w3id.org/wasn/omrkf#on> t:b ~ t:r {| wasn:weight 0.4 |} .\n",
        )?;
        for format in ExportFormat::ALL {
            let mut out = Vec::new();
            store.export(format, &mut out)?;
            let again = Store::in_memory()?;
            again.load(vec![super::super::LoadSource {
                name: format!("export.{format}"),
                reader: Box::new(out.as_slice()),
                format: format.rdf_format(),
            }])?;
            let sorted = |s: &Store| -> Result<Vec<String>, StoreError> {
                let mut quads: Vec<String> = s
                    .default_graph_quads(None, None, None)?
                    .iter()
                    .map(ToString::to_string)
                    .collect();
                quads.sort();
                Ok(quads)
            };
            assert_eq!(sorted(&again)?, sorted(&store)?, "{format}");
            // A leaked ontology graph would come back with its blank nodes
            // renamed: more quads.
            assert_eq!(again.len()?, store.len()?, "{format}");
        }
        Ok(())
    }
}
