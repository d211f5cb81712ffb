//! The only module that talks to oxigraph: opening stores and
//! transactions here; beside it the named queries (`queries.rs`), loading
//! (`load.rs`), the engine's reads (`read.rs`), statistics and validation
//! (`inspect.rs`), the recorded episodes (`episodes.rs`), the user's query,
//! update and export (`export.rs`), a SELECT over quads that are no
//! knowledge base (`select.rs`, the map import's pose query), and
//! the errors of the boundary (`error.rs`).
//!
//! Architecture invariants:
//! - SPARQL text comes only from `queries/` or from the user (a mapping
//!   file's pose query counts as the user's). Terms are bound
//!   with `substitute_variable` or in the algebra; nothing is formatted into
//!   a query.
//! - A load writes every file or nothing: everything is parsed and validated
//!   first, then written in one atomic bulk load.
//! - Domain rules (node classes, inherited couplings, the strongest of
//!   several reifiers) live in [`crate::model`]; the store only fills its
//!   types.
//!
//! Layout: a knowledge base in the default graph, the OMRKF ontology and the
//! wasn vocabulary in [`ONTOLOGY_GRAPH`] (recreated by every store, left out
//! of exports), one named graph per episode.

pub mod depth;
mod episodes;
mod error;
mod export;
mod fleet;
mod guard;
mod hint;
mod inspect;
mod kill;
mod learn;
mod ledger;
mod limit;
mod load;
mod merge;
mod plan;
mod queries;
mod read;
pub mod remote;
mod rules;
mod select;
pub mod statement;
mod stream;

pub use episodes::{EpisodeDetail, EpisodeStatus, EpisodeSummary, Prune};
pub use error::{LoadError, StoreError};
pub use export::{ExportFormat, UnknownExportFormat};
pub use inspect::{Problem, Severity, Stats};
pub use learn::Learning;
pub use limit::Deadline;
pub use load::{LoadReport, LoadSource, ParseMode, format_from_path, parse_file, parse_slice};
pub use merge::Merge;
pub use plan::{MAX_PLAN_DEPTH, MAX_SPARQL_BYTES};
pub use queries::{Query, StoreProfile};
pub use read::NodeFacts;
pub use remote::{Endpoint, Post, RemoteError, RemoteOptions};
pub use select::{Selection, parse_select, select_over};
pub use stream::{Import, LOAD_BATCH};

use crate::vocab;
use crate::vocab::wasn;
use oxigraph::io::{RdfFormat, RdfParseError, RdfParser};
use oxigraph::model::vocab::rdf;
use oxigraph::model::{
    GraphName, GraphNameRef, Literal, NamedNode, NamedNodeRef, NamedOrBlankNode, Quad, Term, Triple,
};
use oxigraph::store::{StorageError, Store as OxStore, Transaction};
use std::path::Path;

/// The named graph the OMRKF ontology and the wasn vocabulary are kept in.
pub const ONTOLOGY_GRAPH: NamedNodeRef<'static> =
    NamedNodeRef::new_unchecked("https://w3id.org/wasn/omrkf");

/// A wASN store: oxigraph with the ontology loaded and the named queries
/// parsed.
pub struct Store {
    inner: OxStore,
    queries: queries::Parsed,
    /// A SPARQL endpoint that holds the knowledge base instead of `inner`
    /// (which then stays empty): see [`Store::connect`].
    remote: Option<Box<remote::Remote>>,
    /// The robot that writes through this store (`wasn:observedBy`).
    robot: Option<NamedNode>,
    /// The limit of the product's own queries ([`Store::set_query_limit`]).
    /// In milliseconds, `u64::MAX` for none.
    query_limit: std::sync::atomic::AtomicU64,
}

#[cfg(feature = "rocksdb")]
fn is_lock_error(e: &StorageError) -> bool {
    let text = e.to_string().to_lowercase();
    text.contains("lock") || text.contains("resource temporarily unavailable")
}

impl Store {
    /// Opens (creating when missing) an on-disk RocksDB store.
    ///
    /// # Errors
    /// [`StoreError::Locked`] when another process holds it.
    #[cfg(feature = "rocksdb")]
    pub fn open(path: impl AsRef<Path>) -> Result<Self, StoreError> {
        let path = path.as_ref().to_path_buf();
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|source| StoreError::Io {
                path: parent.display().to_string(),
                source,
            })?;
        }
        let inner = OxStore::open(&path).map_err(|source| {
            if is_lock_error(&source) {
                StoreError::Locked { path: path.clone() }
            } else {
                StoreError::Open {
                    path: path.clone(),
                    source,
                }
            }
        })?;
        remove_files_a_kill_left(&path)?;
        Self::init(inner)
    }

    /// Without the `rocksdb` feature there is no on-disk store.
    ///
    /// # Errors
    /// Always [`StoreError::NoDiskStore`].
    #[cfg(not(feature = "rocksdb"))]
    pub fn open(path: impl AsRef<Path>) -> Result<Self, StoreError> {
        Err(StoreError::NoDiskStore {
            path: path.as_ref().to_path_buf(),
        })
    }

    /// A fresh in-memory store (tests, benchmarks, one-shot runs).
    ///
    /// # Errors
    /// Only on allocation failures of the backend.
    pub fn in_memory() -> Result<Self, StoreError> {
        Self::init(OxStore::new()?)
    }

    fn init(inner: OxStore) -> Result<Self, StoreError> {
        let store = Self {
            inner,
            queries: queries::Parsed::new()?,
            remote: None,
            robot: None,
            query_limit: std::sync::atomic::AtomicU64::new(u64::MAX),
        };
        store.ensure_ontology()?;
        Ok(store)
    }

    /// Loads the embedded ontology into [`ONTOLOGY_GRAPH`] when it is missing
    /// or of another version, in one transaction.
    fn ensure_ontology(&self) -> Result<(), StoreError> {
        let version = Literal::new_simple_literal(ontology_version());
        let marker = Quad::new(
            ONTOLOGY_GRAPH,
            NamedNode::new_unchecked("http://www.w3.org/2002/07/owl#versionInfo"),
            version,
            ONTOLOGY_GRAPH,
        );
        if self.remote.is_none() && self.inner.contains(&marker)? {
            return Ok(());
        }
        let mut quads = Vec::new();
        for (name, text) in [
            ("omrkf.ttl", vocab::OMRKF_TTL),
            ("wasn.ttl", vocab::WASN_TTL),
        ] {
            let parser = RdfParser::from_format(RdfFormat::Turtle)
                .with_default_graph(ONTOLOGY_GRAPH)
                .rename_blank_nodes();
            for quad in parser.for_slice(text) {
                quads
                    .push(quad.map_err(|e| LoadError::from_parse(name, RdfParseError::Syntax(e)))?);
            }
        }
        if let Some(remote) = self.remote() {
            return self.remote_ensure_ontology(remote, &marker, &quads);
        }
        let mut transaction = self.inner.start_transaction()?;
        transaction.clear_graph(ONTOLOGY_GRAPH)?;
        transaction.extend(quads.iter());
        transaction.commit()?;
        Ok(())
    }

    /// Number of quads in all graphs.
    ///
    /// # Errors
    /// On storage failures.
    pub fn len(&self) -> Result<usize, StoreError> {
        if let Some(remote) = self.remote() {
            return self.remote_len(remote);
        }
        Ok(self.inner.len()?)
    }

    /// Whether the store holds nothing but the ontology.
    ///
    /// # Errors
    /// On storage failures.
    pub fn is_empty(&self) -> Result<bool, StoreError> {
        if let Some(remote) = self.remote() {
            let kb = GraphName::DefaultGraph;
            let pattern = remote::Pattern {
                graph: Some(&kb),
                limit: Some(1),
                ..remote::Pattern::default()
            };
            return Ok(self.remote_quads(remote, &pattern)?.is_empty());
        }
        Ok(self
            .inner
            .quads_for_pattern(None, None, None, Some(GraphNameRef::DefaultGraph))
            .next()
            .is_none())
    }

    /// Inserts `quads` in one transaction, under the weight rules that
    /// every write keeps (an importer's output, say).
    ///
    /// # Errors
    /// On storage failures or a weight the rules refuse; nothing is
    /// written then.
    pub fn insert(&self, quads: &[Quad]) -> Result<(), StoreError> {
        self.apply(quads, &[])
    }

    /// Applies quads to insert and remove in one transaction: the engine's
    /// and the loader's writes, which know what they remove.
    ///
    /// # Errors
    /// On storage failures; nothing is written then.
    pub(crate) fn apply(&self, insert: &[Quad], remove: &[Quad]) -> Result<(), StoreError> {
        let observed = self.observed_by(insert);
        let insert: &[Quad] = if observed.is_empty() {
            insert
        } else {
            &[insert, &observed].concat()
        };
        if let Some(remote) = self.remote() {
            return self.remote_apply(remote, insert, remove);
        }
        let mut transaction = self.inner.start_transaction()?;
        for q in remove {
            transaction.remove(q);
        }
        for q in insert {
            transaction.insert(q);
        }
        // The reifiers whose weights or statements the change touches.
        let touched: Vec<(NamedOrBlankNode, GraphName)> = insert
            .iter()
            .chain(remove)
            .filter(|q| q.predicate == wasn::WEIGHT || q.predicate == rdf::REIFIES)
            .map(|q| (q.subject.clone(), q.graph_name.clone()))
            .collect();
        check_in(&transaction, &touched)?;
        kill::point(kill::Point::WriteStaged);
        transaction.commit()?;
        kill::point(kill::Point::WriteCommitted);
        Ok(())
    }

    /// What `reifier` reifies in `graph`, as stored.
    pub(crate) fn stored_reified(
        &self,
        reifier: &NamedOrBlankNode,
        graph: &GraphName,
    ) -> Option<Triple> {
        if let Some(remote) = self.remote() {
            let pattern = remote::Pattern {
                subject: Some(reifier),
                predicate: Some(&rdf::REIFIES.into_owned()),
                graph: Some(graph),
                ..remote::Pattern::default()
            };
            let quads = self.remote_quads(remote, &pattern).ok()?;
            return reified_in(quads.into_iter().map(Ok));
        }
        reified_in(self.inner.quads_for_pattern(
            Some(reifier.as_ref()),
            Some(rdf::REIFIES),
            None,
            Some(graph.as_ref()),
        ))
    }

    /// The weight quads of `reifier` in `graph`, as stored.
    pub(crate) fn stored_weights(
        &self,
        reifier: &NamedOrBlankNode,
        graph: &GraphName,
    ) -> Vec<Quad> {
        if let Some(remote) = self.remote() {
            let pattern = remote::Pattern {
                subject: Some(reifier),
                predicate: Some(&wasn::WEIGHT.into_owned()),
                graph: Some(graph),
                ..remote::Pattern::default()
            };
            return self.remote_quads(remote, &pattern).unwrap_or_default();
        }
        self.inner
            .quads_for_pattern(
                Some(reifier.as_ref()),
                Some(wasn::WEIGHT),
                None,
                Some(graph.as_ref()),
            )
            .filter_map(Result::ok)
            .collect()
    }

    /// The quads of one named graph.
    ///
    /// # Errors
    /// On storage failures.
    pub fn graph_quads(&self, graph: &NamedNode) -> Result<Vec<Quad>, StoreError> {
        if let Some(remote) = self.remote() {
            let g = GraphName::NamedNode(graph.clone());
            let pattern = remote::Pattern {
                graph: Some(&g),
                ..remote::Pattern::default()
            };
            return self.remote_quads(remote, &pattern);
        }
        Ok(self
            .inner
            .quads_for_pattern(None, None, None, Some(graph.as_ref().into()))
            .collect::<Result<Vec<_>, _>>()?)
    }

    /// Quads matching a pattern in the default graph.
    ///
    /// # Errors
    /// On storage failures.
    pub fn default_graph_quads(
        &self,
        subject: Option<&NamedOrBlankNode>,
        predicate: Option<&NamedNode>,
        object: Option<&Term>,
    ) -> Result<Vec<Quad>, StoreError> {
        if let Some(remote) = self.remote() {
            if subject.is_some_and(|s| remote.stood_in(s).is_some()) {
                // A stand-in reifier's old values are the server's to
                // replace (`queries/learn.ru`).
                return Ok(Vec::new());
            }
            let kb = GraphName::DefaultGraph;
            let pattern = remote::Pattern {
                subject,
                predicate,
                object,
                graph: Some(&kb),
                limit: None,
            };
            return self.remote_quads(remote, &pattern);
        }
        Ok(self
            .inner
            .quads_for_pattern(
                subject.map(Into::into),
                predicate.map(Into::into),
                object.map(Into::into),
                Some(GraphNameRef::DefaultGraph),
            )
            .collect::<Result<Vec<_>, _>>()?)
    }
}

/// The ontology version the store must hold (owl:versionInfo of omrkf.ttl).
fn ontology_version() -> &'static str {
    vocab::OMRKF_TTL
        .split("owl:versionInfo \"")
        .nth(1)
        .and_then(|rest| rest.split('"').next())
        .unwrap_or("0")
}

/// The triple the first `rdf:reifies` quad of `quads` reifies.
fn reified_in(quads: impl Iterator<Item = Result<Quad, StorageError>>) -> Option<Triple> {
    quads.filter_map(Result::ok).find_map(|q| match q.object {
        Term::Triple(t) => Some(*t),
        _ => None,
    })
}

/// The weight rules on the reifiers `touched`, as the transaction would
/// leave them: what a write has not touched was checked when it was written.
fn check_in(
    t: &Transaction<'_>,
    touched: &[(NamedOrBlankNode, GraphName)],
) -> Result<(), StoreError> {
    let mut weights = Vec::new();
    for (r, g) in touched {
        for q in t.quads_for_pattern(Some(r.as_ref()), Some(wasn::WEIGHT), None, Some(g.as_ref())) {
            weights.push(q?);
        }
    }
    let lookup = |r: &NamedOrBlankNode, g: &GraphName| {
        reified_in(t.quads_for_pattern(
            Some(r.as_ref()),
            Some(rdf::REIFIES),
            None,
            Some(g.as_ref()),
        ))
    };
    rules::check(&weights, &lookup)?;
    Ok(())
}

/// The weight rules on every weight the transaction would leave: for a
/// user's update, whose changes are not known in advance.
///
/// # Complexity
/// O(weights) index lookups.
pub(crate) fn check_all_in(t: &Transaction<'_>) -> Result<(), StoreError> {
    let mut touched = Vec::new();
    for q in t.quads_for_pattern(None, Some(wasn::WEIGHT), None, None) {
        let q = q?;
        touched.push((q.subject, q.graph_name));
    }
    touched.sort_unstable_by_key(|a| (a.0.to_string(), a.1.to_string()));
    touched.dedup();
    check_in(t, &touched)
}

/// Removes the `bulk-<random>.sst` files a killed bulk load left in the
/// store directory. oxigraph's bulk loader writes them there
/// (`rocksdb_wrapper.rs`, `new_sst_file`) and removes them itself after
/// ingesting them or on an error (`rocksdb.rs`, `FileBulkLoader`), but a
/// kill skips both, so they stayed forever (5 killed loads left 75 MB).
/// Safe once the store is open: the open holds RocksDB's lock, so no other
/// process is staging files, and RocksDB ingests a file by copying it under
/// its own numbered name (`move_files` is off), so no `bulk-*` name is ever
/// part of the database.
///
/// Also the `OPTIONS-<n>.dbtmp` a kill during RocksDB's own open leaves
/// (`tests/crash.rs` found one; RocksDB does not remove it at the next
/// open). RocksDB writes options files only while opening and creating
/// column families, which oxigraph does only at open, so once the open has
/// returned none is in flight.
#[cfg(feature = "rocksdb")]
fn remove_files_a_kill_left(path: &Path) -> Result<(), StoreError> {
    let io = |source: std::io::Error| StoreError::Io {
        path: path.display().to_string(),
        source,
    };
    for entry in std::fs::read_dir(path).map_err(io)? {
        let entry = entry.map_err(io)?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let staged = name.starts_with("bulk-") && name.ends_with(".sst");
        let options = name.starts_with("OPTIONS-") && name.ends_with(".dbtmp");
        if staged || options {
            std::fs::remove_file(entry.path()).map_err(io)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(feature = "rocksdb")]
    fn open_removes_the_files_a_killed_bulk_load_staged() -> Result<(), StoreError> {
        let dir = tempfile::tempdir().map_err(|source| StoreError::Io {
            path: "tempdir".into(),
            source,
        })?;
        let path = dir.path().join("store");
        drop(Store::open(&path)?);
        let io = |source| StoreError::Io {
            path: "fixture".into(),
            source,
        };
        std::fs::write(path.join("bulk-1234.sst"), b"staged").map_err(io)?;
        std::fs::write(path.join("OPTIONS-000099.dbtmp"), b"half").map_err(io)?;
        std::fs::write(path.join("bulk-notes.txt"), b"kept").map_err(io)?;
        drop(Store::open(&path)?);
        assert!(!path.join("bulk-1234.sst").exists());
        assert!(!path.join("OPTIONS-000099.dbtmp").exists());
        assert!(path.join("bulk-notes.txt").exists(), "only bulk-*.sst goes");
        Ok(())
    }

    #[test]
    fn a_new_store_holds_the_ontology_and_nothing_else() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        assert!(store.is_empty()?);
        assert!(store.len()? > 0, "the ontology graph is loaded");
        assert!(!store.graph_quads(&ONTOLOGY_GRAPH.into_owned())?.is_empty());
        assert_ne!(ontology_version(), "0");
        Ok(())
    }

    #[test]
    fn apply_inserts_and_removes_in_one_transaction() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        let iri = |l: &str| NamedNode::new_unchecked(format!("http://example.org/t#{l}"));
        let quad = |o: &str| {
            Quad::new(
                iri("a"),
                iri("p"),
                iri(o),
                oxigraph::model::GraphName::DefaultGraph,
            )
        };
        store.apply(&[quad("b")], &[])?;
        store.apply(&[quad("c")], &[quad("b")])?;
        let left = store.default_graph_quads(None, None, None)?;
        assert_eq!(left, [quad("c")]);
        Ok(())
    }
}
