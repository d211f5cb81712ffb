//! The only module that talks to oxigraph. A [`Store`] holds one
//! backend, the embedded oxigraph store (`embedded/`) or a SPARQL server
//! (`remote/`), and dispatches each call to it. Beside them, by role: the
//! weights' rules and eq. (12) (`weights/`), the load pipeline (`load/`),
//! the bounds on user input and time (`bounds/`), the engine's reads
//! (`read/`); and the named queries (`queries.rs`), statistics and
//! validation (`inspect.rs`), the recorded episodes (`episodes.rs`), the
//! user's query, update and export (`export.rs`), a SELECT over quads that
//! are no knowledge base (`select.rs`), the fleet's needs (`fleet.rs`) and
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

mod bounds;
mod embedded;
mod episodes;
mod error;
mod export;
mod fleet;
mod hint;
mod inspect;
mod load;
mod queries;
mod read;
pub mod remote;
mod select;
mod weights;

pub use bounds::depth;
use bounds::{guard, limit, plan};
pub use load::statement;
use load::{merge, stream};
use weights::{learn, ledger, rules};

pub use episodes::{EpisodeDetail, EpisodeStatus, EpisodeSummary, Prune};
pub use error::{LoadError, StoreError};
pub use export::{ExportFormat, UnknownExportFormat};
pub use fleet::OthersLearning;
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
use embedded::{check_all_in, kill};
use oxigraph::io::{RdfFormat, RdfParseError, RdfParser};
use oxigraph::model::vocab::rdf;
use oxigraph::model::{
    GraphName, GraphNameRef, Literal, NamedNode, NamedNodeRef, NamedOrBlankNode, Quad, Term, Triple,
};
use oxigraph::store::{StorageError, Store as OxStore};
use std::path::Path;

/// The named graph the OMRKF ontology and the wasn vocabulary are kept in.
pub const ONTOLOGY_GRAPH: NamedNodeRef<'static> =
    NamedNodeRef::new_unchecked("https://w3id.org/wasn/omrkf");

/// Where a store keeps its knowledge base. The two are peers: every call
/// of the store goes to exactly one of them.
enum Backend {
    /// oxigraph in this process, in memory or on RocksDB (`embedded/`).
    Embedded(OxStore),
    /// A SPARQL 1.1 server, shared by a fleet (`remote/`,
    /// [`Store::connect`]).
    Remote(Box<remote::Remote>),
}

/// A wASN store: a backend with the ontology loaded and the named queries
/// parsed.
pub struct Store {
    backend: Backend,
    queries: queries::Parsed,
    /// The robot that writes through this store (`wasn:observedBy`).
    robot: Option<NamedNode>,
    /// The limit of the product's own queries ([`Store::set_query_limit`]).
    /// In milliseconds, `u64::MAX` for none.
    query_limit: std::sync::atomic::AtomicU64,
}

impl Store {
    /// Opens (creating when missing) an on-disk RocksDB store.
    ///
    /// # Errors
    /// [`StoreError::Locked`] when another process holds it.
    #[cfg(feature = "rocksdb")]
    pub fn open(path: impl AsRef<Path>) -> Result<Self, StoreError> {
        Self::init(Backend::Embedded(embedded::open(path.as_ref())?))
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
        Self::init(Backend::Embedded(OxStore::new()?))
    }

    /// A store on `backend`, with the ontology graph as this build has it.
    fn init(backend: Backend) -> Result<Self, StoreError> {
        let store = Self {
            backend,
            queries: queries::Parsed::new()?,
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
        if let Backend::Embedded(ox) = &self.backend
            && ox.contains(&marker)?
        {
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
        let ox = match &self.backend {
            Backend::Remote(remote) => return self.remote_ensure_ontology(remote, &marker, &quads),
            Backend::Embedded(ox) => ox,
        };
        let mut transaction = ox.start_transaction()?;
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
        match &self.backend {
            Backend::Remote(remote) => self.remote_len(remote),
            Backend::Embedded(ox) => Ok(ox.len()?),
        }
    }

    /// Whether the store holds nothing but the ontology.
    ///
    /// # Errors
    /// On storage failures.
    pub fn is_empty(&self) -> Result<bool, StoreError> {
        let ox = match &self.backend {
            Backend::Remote(remote) => {
                let kb = GraphName::DefaultGraph;
                let pattern = remote::Pattern {
                    graph: Some(&kb),
                    limit: Some(1),
                    ..remote::Pattern::default()
                };
                return Ok(self.remote_quads(remote, &pattern)?.is_empty());
            }
            Backend::Embedded(ox) => ox,
        };
        Ok(ox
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
        match &self.backend {
            Backend::Remote(remote) => self.remote_apply(remote, insert, remove),
            Backend::Embedded(ox) => embedded::apply(ox, insert, remove),
        }
    }

    /// What `reifier` reifies in `graph`, as stored.
    pub(crate) fn stored_reified(
        &self,
        reifier: &NamedOrBlankNode,
        graph: &GraphName,
    ) -> Option<Triple> {
        let ox = match &self.backend {
            Backend::Remote(remote) => {
                let pattern = remote::Pattern {
                    subject: Some(reifier),
                    predicate: Some(&rdf::REIFIES.into_owned()),
                    graph: Some(graph),
                    ..remote::Pattern::default()
                };
                let quads = self.remote_quads(remote, &pattern).ok()?;
                return reified_in(quads.into_iter().map(Ok));
            }
            Backend::Embedded(ox) => ox,
        };
        reified_in(ox.quads_for_pattern(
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
        let ox = match &self.backend {
            Backend::Remote(remote) => {
                let pattern = remote::Pattern {
                    subject: Some(reifier),
                    predicate: Some(&wasn::WEIGHT.into_owned()),
                    graph: Some(graph),
                    ..remote::Pattern::default()
                };
                return self.remote_quads(remote, &pattern).unwrap_or_default();
            }
            Backend::Embedded(ox) => ox,
        };
        ox.quads_for_pattern(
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
        let ox = match &self.backend {
            Backend::Remote(remote) => {
                let g = GraphName::NamedNode(graph.clone());
                let pattern = remote::Pattern {
                    graph: Some(&g),
                    ..remote::Pattern::default()
                };
                return self.remote_quads(remote, &pattern);
            }
            Backend::Embedded(ox) => ox,
        };
        Ok(ox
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
        let ox = match &self.backend {
            Backend::Remote(remote) => {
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
            Backend::Embedded(ox) => ox,
        };
        Ok(ox
            .quads_for_pattern(
                subject.map(Into::into),
                predicate.map(Into::into),
                object.map(Into::into),
                Some(GraphNameRef::DefaultGraph),
            )
            .collect::<Result<Vec<_>, _>>()?)
    }
}

/// The embedded oxigraph store of a test's store.
#[cfg(test)]
impl Store {
    fn ox(&self) -> &OxStore {
        match &self.backend {
            Backend::Embedded(ox) => ox,
            Backend::Remote(_) => unreachable!("the store's unit tests run embedded"),
        }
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

#[cfg(test)]
mod tests {
    use super::*;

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
