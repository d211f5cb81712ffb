//! A SPARQL 1.1 Protocol endpoint as the store's backend: the same
//! named queries as the embedded store, sent as serialized algebra, their
//! answers read by oxigraph's own parsers (sparesults for results, oxrdfio
//! for RDF). A fleet of robots shares one knowledge base this way on a
//! server people already run (Oxigraph server is the reference).
//!
//! Layout on the server: the knowledge base is the named graph
//! [`KB_GRAPH`] (a server's default graph cannot be named beside the
//! ontology graph in a query's dataset), the ontology is
//! [`ONTOLOGY_GRAPH`](super::ONTOLOGY_GRAPH), each episode its own graph.
//!
//! Architecture invariants:
//! - A read is retried with backoff; a write is sent once, and one that
//!   got no answer is kept in the spool and re-sent, in order, before any
//!   later write and at the next connect.
//! - A weight change is sent as an increment the server applies to the
//!   weight it holds (`queries/learn.ru`), never as an absolute value, so
//!   concurrent learners do not overwrite each other.
//! - Every request is counted ([`Store::round_trips`](super::Store::round_trips)).

mod algebra;
mod error;
mod faithful;
mod lock;
mod reification;
mod server;
mod spool;
mod transport;
mod user;
mod write;

pub use error::RemoteError;
pub use lock::LOCKS_GRAPH;
pub use server::{Capabilities, GENID};
pub use transport::{Http, Post};

pub(in crate::store) use algebra::{
    Meet, ground, to_server_layout, with_values, with_values_first,
};
pub(in crate::store) use write::{Pattern, learning_record};

use super::StoreError;
use super::learn::Learning;
use super::queries::StoreProfile;
use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::{NamedNodeRef, NamedOrBlankNode, Triple};
use oxigraph::sparql::results::{QueryResultsFormat, QueryResultsParser};
use oxigraph::sparql::{QueryResults, QuerySolution, QueryTripleIter};
use spargebra::Update;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;
use transport::Kind;

/// The named graph that holds the knowledge base on a remote store.
pub const KB_GRAPH: NamedNodeRef<'static> = NamedNodeRef::new_unchecked("https://w3id.org/wasn/kb");

/// A SPARQL 1.1 Protocol endpoint: where queries and updates go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoint {
    /// The query operation's URL.
    pub query: String,
    /// The update operation's URL.
    pub update: String,
}

impl Endpoint {
    /// A server's endpoints under `base` (`http://host:port/`): `base/query`
    /// and `base/update`, as Oxigraph server has them.
    #[must_use]
    pub fn server(base: &str) -> Self {
        let base = base.trim_end_matches('/');
        Self {
            query: [base, "/query"].concat(),
            update: [base, "/update"].concat(),
        }
    }
}

/// How a remote store behaves when the server is slow or down.
#[derive(Debug, Clone)]
pub struct RemoteOptions {
    /// Where writes that got no answer are kept (none: such a write fails).
    pub spool: Option<PathBuf>,
    /// The longest one request may take.
    pub timeout: Duration,
    /// Attempts for a read.
    pub read_attempts: u32,
    /// The wait before the first retry of a read; doubled after each.
    pub backoff: Duration,
    /// How the server holds the weights: RDF 1.2 reifiers (the default)
    /// or RDF 1.1 reification, for servers without triple terms.
    pub profile: StoreProfile,
    /// With the reification profile, send plain SPARQL 1.1 even to a
    /// server that has `LATERAL`: the path of the servers without it,
    /// testable on one that has it.
    pub plain_sparql: bool,
    /// How queries and updates travel: URL-encoded forms (the default) or
    /// direct POSTs.
    pub post: Post,
}

impl Default for RemoteOptions {
    fn default() -> Self {
        Self {
            spool: None,
            timeout: Duration::from_secs(30),
            read_attempts: 4,
            backoff: Duration::from_millis(200),
            profile: StoreProfile::Rdf12,
            plain_sparql: false,
            post: Post::default(),
        }
    }
}

/// What the engine was told, remembered so that its writes can be sent as
/// increments and its reifier lookups need no request.
#[derive(Debug, Default)]
struct Seen {
    /// The weight served for each triple (none: stated without one).
    weights: HashMap<Triple, Option<f64>>,
    /// The stand-in reifier handed out for a triple: a server's blank
    /// reifiers cannot be addressed, so the write names the triple instead.
    stand_ins: HashMap<NamedOrBlankNode, Triple>,
    /// Every learning write sent (with its place in the server's order)
    /// or spooled (none): what a serial replay applies (`wasn bench fleet`).
    sent: Vec<(Option<u64>, Vec<Learning>)>,
    /// How many of `sent` went out (a place in the server's order).
    sent_out: u64,
    /// The knowledge-base triples a write gave a new reifier (an inferred
    /// relation, a first weight), outside the learning order.
    reified: Vec<Triple>,
}

/// The columns of the named queries that carry weights, sent as the
/// weight's lexical form (`STR`): a server may write a double with fewer
/// digits than it holds (Virtuoso 7, six).
const WEIGHT_COLUMNS: [&str; 2] = ["w", "mean"];

/// A weight column's string as the double it spells.
fn exact_double(t: oxigraph::model::Term) -> oxigraph::model::Term {
    use oxigraph::model::{Literal, Term, vocab::xsd};
    match t {
        Term::Literal(l) if l.datatype() == xsd::STRING && l.value().parse::<f64>().is_ok() => {
            Literal::new_typed_literal(l.value(), xsd::DOUBLE).into()
        }
        other => other,
    }
}

/// The remote backend.
pub(super) struct Remote {
    endpoint: Endpoint,
    http: Http,
    spool: Option<spool::Spool>,
    round_trips: AtomicU64,
    spooled: AtomicU64,
    seen: Mutex<Seen>,
    /// `queries/lock_holders.rq`, parsed.
    lock_query: spargebra::Query,
    /// How the server holds the weights.
    profile: StoreProfile,
    /// Whether the server has `LATERAL` (asked at connect for the
    /// reification profile; the rdf12 queries need it anyway).
    lateral: AtomicBool,
    /// Whether the server takes blank nodes in `INSERT DATA` (asked at
    /// connect; else they go as skolem IRIs, `server.rs`).
    blank_data: AtomicBool,
    /// [`RemoteOptions::plain_sparql`].
    plain_sparql: bool,
}

impl Remote {
    pub(super) fn new(
        endpoint: Endpoint,
        options: &RemoteOptions,
        lock_query: spargebra::Query,
    ) -> Self {
        Self {
            lock_query,
            profile: options.profile,
            lateral: AtomicBool::new(true),
            blank_data: AtomicBool::new(true),
            plain_sparql: options.plain_sparql,
            endpoint,
            http: Http::new(
                options.timeout,
                options.read_attempts,
                options.backoff,
                options.post,
            ),
            spool: options.spool.clone().map(spool::Spool::new),
            round_trips: AtomicU64::new(0),
            spooled: AtomicU64::new(0),
            seen: Mutex::new(Seen::default()),
        }
    }

    /// The query endpoint's URL.
    pub(in crate::store) fn query_url(&self) -> &str {
        &self.endpoint.query
    }

    /// How the server holds the weights.
    pub(in crate::store) fn profile(&self) -> StoreProfile {
        self.profile
    }

    /// How a `VALUES` block meets the pattern it binds on this server.
    pub(in crate::store) fn meet(&self) -> Meet {
        if self.lateral.load(Ordering::Relaxed) {
            Meet::Lateral
        } else {
            Meet::Join
        }
    }

    /// Asks the server whether it has `LATERAL` (`queries/probe_lateral.rq`)
    /// and sends plain SPARQL 1.1 from then on when it has not.
    ///
    /// # Errors
    /// The server not answering (a refusal is the answer "no").
    pub(in crate::store) fn probe_lateral(
        &self,
        probe: &spargebra::Query,
    ) -> Result<bool, StoreError> {
        if self.plain_sparql {
            self.lateral.store(false, Ordering::Relaxed);
            return Ok(false);
        }
        let has = match self.query(probe) {
            Ok(QueryResults::Boolean(b)) => b,
            Ok(_) => false,
            Err(StoreError::Remote(RemoteError::Status { status, .. })) if status < 500 => false,
            Err(e) => return Err(e),
        };
        self.lateral.store(has, Ordering::Relaxed);
        Ok(has)
    }

    pub(super) fn round_trips(&self) -> u64 {
        self.round_trips.load(Ordering::Relaxed)
    }

    pub(super) fn spooled(&self) -> u64 {
        self.spooled.load(Ordering::Relaxed)
    }

    fn seen(&self) -> std::sync::MutexGuard<'_, Seen> {
        self.seen
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Remembers the weight served for `triple`.
    pub(super) fn saw(&self, triple: Triple, weight: Option<f64>) {
        self.seen().weights.insert(triple, weight);
    }

    /// The weight served for `triple`, if it was.
    pub(super) fn served(&self, triple: &Triple) -> Option<Option<f64>> {
        self.seen().weights.get(triple).copied()
    }

    /// Journals the learning of a write that went out as the server's
    /// `order`-th learning write (none: spooled).
    pub(super) fn journal(&self, order: Option<u64>, learning: Vec<Learning>) {
        let mut seen = self.seen();
        seen.sent_out += u64::from(order.is_some());
        seen.sent.push((order, learning));
    }

    /// How many of this store's learning writes went out to the server.
    pub(super) fn own_learning_writes(&self) -> u64 {
        self.seen().sent_out
    }

    /// Journals the triples a write gave a new reifier.
    pub(super) fn journal_reified(&self, triples: impl IntoIterator<Item = Triple>) {
        self.seen().reified.extend(triples);
    }

    /// The triples journalled as given a new reifier.
    pub(super) fn reified(&self) -> Vec<Triple> {
        self.seen().reified.clone()
    }

    /// The learning journalled so far.
    pub(super) fn sent(&self) -> Vec<(Option<u64>, Vec<Learning>)> {
        self.seen().sent.clone()
    }

    /// A stand-in reifier for `triple`, remembered.
    pub(super) fn stand_in(&self, triple: &Triple) -> NamedOrBlankNode {
        let r: NamedOrBlankNode = oxigraph::model::BlankNode::default().into();
        self.seen().stand_ins.insert(r.clone(), triple.clone());
        r
    }

    /// The triple a stand-in reifier was handed out for.
    pub(super) fn stood_in(&self, reifier: &NamedOrBlankNode) -> Option<Triple> {
        self.seen().stand_ins.get(reifier).cloned()
    }

    /// Sends a query and reads its answer.
    ///
    /// # Errors
    /// The endpoint's failures, after the read's retries.
    pub(super) fn query(
        &self,
        query: &spargebra::Query,
    ) -> Result<QueryResults<'static>, StoreError> {
        let graph = matches!(
            query,
            spargebra::Query::Construct { .. } | spargebra::Query::Describe { .. }
        );
        let accept = if graph {
            "application/n-triples"
        } else {
            // The results format every SPARQL server writes (SPARQL 1.0
            // had no other); Virtuoso 7.2 writes it 2–3× faster than JSON
            // (docs/performance.md).
            "application/sparql-results+xml"
        };
        let text = faithful::query_text(query);
        self.round_trips.fetch_add(1, Ordering::Relaxed);
        let body = self.http.post(
            Kind::Read,
            &self.endpoint.query,
            transport::Operation::Query,
            accept,
            &text,
        )?;
        let bad = |source: Box<dyn std::error::Error + Send + Sync>| RemoteError::Results {
            url: self.endpoint.query.clone(),
            source,
        };
        // What this store wrote as skolem IRIs is read as blank nodes.
        let skolem = !self.blank_data.load(Ordering::Relaxed);
        if graph {
            let mut triples = RdfParser::from_format(RdfFormat::NTriples)
                .for_slice(&body)
                .map(|q| q.map(Triple::from))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| bad(Box::new(e)))?;
            if skolem {
                triples = triples.into_iter().map(server::unskolem_triple).collect();
            }
            return Ok(QueryResults::Graph(QueryTripleIter::new(
                triples.into_iter().map(Ok),
            )));
        }
        let body = server::bnode_labels(body);
        let parsed: QueryResults<'static> =
            QueryResultsParser::from_format(QueryResultsFormat::Xml)
                .for_reader(std::io::Cursor::new(body))
                .map_err(|e| bad(Box::new(e)))?
                .into();
        match parsed {
            // Virtuoso answers some ASKs as a one-cell table.
            QueryResults::Solutions(mut rows) if matches!(query, spargebra::Query::Ask { .. }) => {
                let cell = rows.next().transpose().map_err(|e| bad(Box::new(e)))?;
                let value = cell.and_then(|r| r.values().first().cloned().flatten());
                Ok(QueryResults::Boolean(crate::store::read::is_true(
                    value.as_ref(),
                )))
            }
            QueryResults::Solutions(rows) if skolem => {
                let variables: std::sync::Arc<[oxigraph::sparql::Variable]> =
                    rows.variables().into();
                let rows: Vec<_> = rows
                    .map(|r| {
                        r.map(|r| {
                            r.values()
                                .iter()
                                .cloned()
                                .map(|v| v.map(server::unskolem))
                                .collect::<Vec<_>>()
                        })
                    })
                    .collect();
                Ok(QueryResults::Solutions(
                    oxigraph::sparql::QuerySolutionIter::from_tuples(variables, rows),
                ))
            }
            other => Ok(other),
        }
    }

    /// The rows of a SELECT, all read (a parse error is the endpoint's).
    ///
    /// # Errors
    /// As [`Remote::query`]; a non-SELECT answer.
    pub(super) fn rows(&self, query: &spargebra::Query) -> Result<Vec<QuerySolution>, StoreError> {
        match self.named_query(query)? {
            QueryResults::Solutions(s) => s.collect::<Result<Vec<_>, _>>().map_err(|e| {
                RemoteError::Results {
                    url: self.endpoint.query.clone(),
                    source: Box::new(e),
                }
                .into()
            }),
            _ => Err(RemoteError::Unsupported("an answer that is no table").into()),
        }
    }

    /// A named query's answer, its weight columns (sent as `STR`, see
    /// [`WEIGHT_COLUMNS`]) doubles again.
    ///
    /// # Errors
    /// As [`Remote::query`].
    pub(in crate::store) fn named_query(
        &self,
        query: &spargebra::Query,
    ) -> Result<QueryResults<'static>, StoreError> {
        let s = match self.query(query)? {
            QueryResults::Solutions(s) => s,
            other => return Ok(other),
        };
        let variables: std::sync::Arc<[oxigraph::sparql::Variable]> = s.variables().into();
        let weights: Vec<bool> = variables
            .iter()
            .map(|v| WEIGHT_COLUMNS.contains(&v.as_str()))
            .collect();
        if !weights.contains(&true) {
            return Ok(QueryResults::Solutions(s));
        }
        let rows: Vec<_> = s
            .map(|r| {
                r.map(|r| {
                    r.values()
                        .iter()
                        .zip(&weights)
                        .map(|(v, &w)| {
                            if w {
                                v.clone().map(exact_double)
                            } else {
                                v.clone()
                            }
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        Ok(QueryResults::Solutions(
            oxigraph::sparql::QuerySolutionIter::from_tuples(variables, rows),
        ))
    }

    /// Sends one update once.
    fn send(&self, text: &str) -> Result<(), RemoteError> {
        self.round_trips.fetch_add(1, Ordering::Relaxed);
        self.http
            .post(
                Kind::Write,
                &self.endpoint.update,
                transport::Operation::Update,
                "*/*",
                text,
            )
            .map(drop)
    }

    /// Whether a failed write may have failed for want of a server (and so
    /// is spooled) rather than because the server refused it.
    fn retriable(e: &RemoteError) -> bool {
        match e {
            RemoteError::Unreachable { .. } => true,
            RemoteError::Status { status, .. } => *status >= 500,
            _ => false,
        }
    }

    /// Re-sends the spooled writes, oldest first; stops at the first one
    /// that fails (it stays, with every later one).
    ///
    /// # Errors
    /// The first failure.
    pub(super) fn flush(&self) -> Result<usize, StoreError> {
        let Some(spool) = &self.spool else {
            return Ok(0);
        };
        let mut sent = 0;
        for path in spool.pending()? {
            let unreadable =
                |source: Box<dyn std::error::Error + Send + Sync>| RemoteError::Results {
                    url: path.display().to_string(),
                    source,
                };
            let text = std::fs::read_to_string(&path).map_err(|e| unreadable(Box::new(e)))?;
            // Our own serialization, parsed back so that a learning write
            // takes the lock again.
            let update = spargebra::SparqlParser::new()
                .parse_update(&text)
                .map_err(|e| unreadable(Box::new(e)))?;
            self.send_update(&update)?;
            // Sent: removing it cannot lose anything, failing to would resend.
            std::fs::remove_file(&path).map_err(|e| unreadable(Box::new(e)))?;
            sent += 1;
        }
        Ok(sent)
    }

    /// Sends `update` once, under the learning lock when it reads and
    /// writes (then with its place in the server's order).
    fn send_update(&self, update: &Update) -> Result<Option<u64>, StoreError> {
        if lock::reads_and_writes(update) {
            self.send_locked(update).map(Some)
        } else {
            self.send(&self.update_text(update))?;
            Ok(None)
        }
    }

    /// Writes `update`: after the spooled writes, and spooled itself when
    /// the server does not answer (then this returns `Ok`: the write is
    /// durable on local disk and goes out at the next chance).
    ///
    /// Returns the write's place in the server's order of learning writes
    /// when it was one and went out.
    ///
    /// # Errors
    /// A write the server refused; without a spool, any failure.
    pub(super) fn write(&self, update: Update) -> Result<Option<u64>, StoreError> {
        let result = self.flush().and_then(|_| self.send_update(&update));
        match (result, &self.spool) {
            (Ok(order), _) => Ok(order),
            (Err(StoreError::Remote(e)), Some(spool)) if Self::retriable(&e) => {
                spool.push(&self.update_text(&update))?;
                self.spooled.fetch_add(1, Ordering::Relaxed);
                Ok(None)
            }
            (Err(e), _) => Err(e),
        }
    }

    /// The spool directory, if any.
    pub(super) fn spool_dir(&self) -> Option<&std::path::Path> {
        self.spool.as_ref().map(spool::Spool::dir)
    }
}
