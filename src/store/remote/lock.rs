//! Learners take turns on a server whose updates are not serializable.
//!
//! Oxigraph server 0.5 runs an update on a snapshot and commits a write
//! batch without a conflict check ("repeatable read", `Store` docs;
//! `storage/rocksdb_wrapper.rs`, `start_transaction`), so two concurrent
//! `DELETE/INSERT … WHERE` that read the same weight both commit and one
//! increment is lost (`tests/remote.rs` measured 13 of 120 without this).
//! A read-modify-write of weights therefore runs under a lease lock kept
//! on the server itself:
//!
//! 1. insert `locks:learning wasn:heldBy <token>` (with its lease);
//! 2. read every holder: if another live holder is there, withdraw the
//!    token, back off, retry; a holder past its lease is taken for dead;
//! 3. else send, as ONE update, the dead holders' removal, the learning,
//!    the lock's count of learning writes plus one, and the token's removal.
//!
//! The count is the order in which the server applied the learning writes
//! of every robot: what a serial replay follows (`wasn bench fleet`). A
//! learning write that carries a record of the nodes it touched
//! ([`touched_quads`]) gets it numbered by its place in that order, and the
//! record [`KEPT_CHANGES`] places back is removed in the same update: what
//! another robot's engine reads to drop only those nodes
//! (`queries/learning_changes.rq`).
//!
//! Safe because each step's read sees every committed write: of two
//! learners, the one whose read comes second sees the other's token. Three
//! round trips per learning write; on Jena/Fuseki, whose updates are
//! serializable, the lock costs those two round trips and changes nothing.

use super::{Remote, RemoteError, algebra};
use crate::store::StoreError;
use crate::vocab::wasn;
use oxigraph::model::vocab::xsd;
use oxigraph::model::{GraphName, Literal, NamedNode, NamedNodeRef, Quad, Term};
use spargebra::{GraphUpdateOperation, Update};
use std::collections::HashSet;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// The graph of a remote store's locks.
pub const LOCKS_GRAPH: NamedNodeRef<'static> =
    NamedNodeRef::new_unchecked("https://w3id.org/wasn/locks");
const LEARNING: NamedNodeRef<'static> =
    NamedNodeRef::new_unchecked("https://w3id.org/wasn/locks#learning");
/// The subject of a learning write's record of the nodes it touched, as
/// the writer sends it; the lock names it after the write's place.
const CHANGE: NamedNodeRef<'static> =
    NamedNodeRef::new_unchecked("https://w3id.org/wasn/locks#change");
/// Records kept in the locks graph: an engine that checks after more
/// learning writes than this drops everything it read.
pub(in crate::store) const KEPT_CHANGES: u64 = 128;
/// A holder past this is taken for dead (a learning write takes ms).
const LEASE: Duration = Duration::from_secs(30);
/// Turns waited for before giving up.
const ATTEMPTS: u32 = 400;

fn now_ms() -> u128 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis())
}

/// The record of the place `n` in the order of learning writes.
fn change(n: u64) -> NamedNode {
    NamedNode::new_unchecked(format!("{}-{n}", CHANGE.as_str()))
}

/// The quads that record, in a learning write, the nodes it touches: the
/// lock numbers them (`Remote::send_locked`).
pub(in crate::store) fn touched_quads(touched: impl IntoIterator<Item = NamedNode>) -> Vec<Quad> {
    let graph = GraphName::NamedNode(LOCKS_GRAPH.into_owned());
    touched
        .into_iter()
        .map(|n| Quad::new(CHANGE, wasn::TOUCHED, n, graph.clone()))
        .collect()
}

/// `operations` with their record of touched nodes named after the place
/// `next`, and whether they carried one.
fn numbered(operations: &[GraphUpdateOperation], next: u64) -> (Vec<GraphUpdateOperation>, bool) {
    let mut recorded = false;
    let named = change(next);
    let out = operations
        .iter()
        .cloned()
        .map(|op| match op {
            GraphUpdateOperation::InsertData { mut data } => {
                for q in &mut data {
                    if q.subject == CHANGE.into() {
                        q.subject = named.clone().into();
                        recorded = true;
                    }
                }
                GraphUpdateOperation::InsertData { data }
            }
            other => other,
        })
        .collect();
    (out, recorded)
}

/// `DELETE WHERE` of every quad of `record` in the locks graph.
fn forget(record: NamedNode) -> GraphUpdateOperation {
    use spargebra::algebra::GraphPattern;
    use spargebra::term::{
        GraphNamePattern, GroundQuadPattern, GroundTermPattern, NamedNodePattern, TermPattern,
        TriplePattern, Variable,
    };
    let (p, o) = (Variable::new_unchecked("p"), Variable::new_unchecked("o"));
    let locks = LOCKS_GRAPH.into_owned();
    GraphUpdateOperation::DeleteInsert {
        delete: vec![GroundQuadPattern {
            subject: GroundTermPattern::NamedNode(record.clone()),
            predicate: NamedNodePattern::Variable(p.clone()),
            object: GroundTermPattern::Variable(o.clone()),
            graph_name: GraphNamePattern::NamedNode(locks.clone()),
        }],
        insert: Vec::new(),
        using: None,
        pattern: Box::new(GraphPattern::Graph {
            name: NamedNodePattern::NamedNode(locks),
            inner: Box::new(GraphPattern::Bgp {
                patterns: vec![TriplePattern {
                    subject: TermPattern::NamedNode(record),
                    predicate: NamedNodePattern::Variable(p),
                    object: TermPattern::Variable(o),
                }],
            }),
        }),
    }
}

/// Whether `update` reads and writes the store (a `DELETE/INSERT … WHERE`),
/// and so must hold the lock.
pub(super) fn reads_and_writes(update: &Update) -> bool {
    update
        .operations
        .iter()
        .any(|op| matches!(op, GraphUpdateOperation::DeleteInsert { .. }))
}

fn token() -> NamedNode {
    use std::hash::{BuildHasher, Hasher};
    // A random 64-bit id from the std's per-process random hasher keys,
    // mixed with the clock and the process.
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(now_ms());
    h.write_u32(std::process::id());
    NamedNode::new_unchecked(format!("urn:wasn:lock-holder:{:016x}", h.finish()))
}

/// What the holders' read found.
struct Survey {
    /// The holders past their lease, as the quads to remove.
    dead: Vec<Quad>,
    /// Whether another live holder is there.
    others: bool,
    /// The learning writes so far, and the literal that says so.
    count: Option<(u64, Literal)>,
}

impl Remote {
    /// Reads the lock's holders and count (step 2).
    fn survey(&self, token: &NamedNode, graph: &GraphName) -> Result<Survey, StoreError> {
        let now = now_ms();
        let mut survey = Survey {
            dead: Vec::new(),
            others: false,
            count: None,
        };
        for row in self.rows(&self.lock_query)? {
            if let Some(Term::Literal(n)) = row.get("seq") {
                survey.count = Some((n.value().parse::<u64>().unwrap_or(0), n.clone()));
            }
            let Some(Term::NamedNode(holder)) = row.get("holder") else {
                continue;
            };
            if holder == token {
                continue;
            }
            let expires = row.get("expires");
            let until = match expires {
                Some(Term::Literal(l)) => l.value().parse::<u128>().unwrap_or(0),
                _ => 0,
            };
            if until < now {
                let held = Quad::new(LEARNING, wasn::HELD_BY, holder.clone(), graph.clone());
                survey.dead.push(held);
                if let Some(e) = expires {
                    let lease = Quad::new(holder.clone(), wasn::EXPIRES, e.clone(), graph.clone());
                    survey.dead.push(lease);
                }
            } else {
                survey.others = true;
            }
        }
        Ok(survey)
    }

    /// The lock's count, and the nodes the learning writes after `since`
    /// touched when every one of them left its record (`query`:
    /// `queries/learning_changes.rq`).
    ///
    /// # Errors
    /// The endpoint's failures.
    pub(in crate::store) fn learning_changes(
        &self,
        query: spargebra::Query,
        since: Option<u64>,
    ) -> Result<(u64, Option<HashSet<NamedNode>>), StoreError> {
        // An xsd:integer every server holds (Virtuoso's are 64-bit signed).
        let after = since.map_or(i64::MAX, |s| i64::try_from(s).unwrap_or(i64::MAX));
        let after = Literal::new_typed_literal(after.to_string(), xsd::INTEGER);
        let query = algebra::bind(query, &[("since", after.into())], self.meet())?;
        let (mut count, mut places, mut touched) = (0, HashSet::new(), HashSet::new());
        for row in self.rows(&query)? {
            let number = |v: &str| match row.get(v) {
                Some(Term::Literal(n)) => n.value().parse::<u64>().ok(),
                _ => None,
            };
            if let Some(n) = number("seq") {
                count = n;
            }
            if let (Some(n), Some(Term::NamedNode(x))) = (number("n"), row.get("touched")) {
                places.insert(n);
                touched.insert(x.clone());
            }
        }
        // Every write after `since` left its record: else nothing is known.
        let whole = since.is_some_and(|s| {
            s <= count
                && places.iter().all(|&n| n > s && n <= count)
                && u64::try_from(places.len()).is_ok_and(|k| k == count.saturating_sub(s))
        });
        Ok((count, whole.then_some(touched)))
    }

    /// Sends `update` while holding the learning lock, and returns its
    /// place in the server's order of learning writes (1, 2, …).
    ///
    /// # Errors
    /// The endpoint's failures; the lock held by others for
    /// [`ATTEMPTS`] turns.
    pub(super) fn send_locked(&self, update: &Update) -> Result<u64, StoreError> {
        let token = token();
        let graph = GraphName::NamedNode(LOCKS_GRAPH.into_owned());
        let mut wait = Duration::from_millis(5);
        for _ in 0..ATTEMPTS {
            let until = Literal::new_typed_literal(
                (now_ms() + LEASE.as_millis()).to_string(),
                xsd::INTEGER,
            );
            let mine = [
                Quad::new(LEARNING, wasn::HELD_BY, token.clone(), graph.clone()),
                Quad::new(token.clone(), wasn::EXPIRES, until, graph.clone()),
            ];
            self.send(&self.update_text(&Update {
                base_iri: None,
                operations: vec![algebra::insert_data(&mine)],
            }))?;
            let Survey {
                dead,
                others,
                count,
            } = self.survey(&token, &graph)?;
            if !others {
                let mut operations = Vec::new();
                if !dead.is_empty() {
                    operations.push(algebra::delete_data(&dead)?);
                }
                let next = count.as_ref().map_or(1, |(n, _)| n + 1);
                let (learning, recorded) = numbered(&update.operations, next);
                operations.extend(learning);
                if recorded {
                    let place = Literal::new_typed_literal(next.to_string(), xsd::INTEGER);
                    let record = Quad::new(change(next), wasn::SEQUENCE, place, graph.clone());
                    operations.push(algebra::insert_data(&[record]));
                }
                if next > KEPT_CHANGES {
                    operations.push(forget(change(next - KEPT_CHANGES)));
                }
                if let Some((_, old)) = count {
                    let old = Quad::new(LEARNING, wasn::SEQUENCE, old, graph.clone());
                    operations.push(algebra::delete_data(&[old])?);
                }
                let new = Literal::new_typed_literal(next.to_string(), xsd::INTEGER);
                operations.push(algebra::insert_data(&[Quad::new(
                    LEARNING,
                    wasn::SEQUENCE,
                    new,
                    graph.clone(),
                )]));
                operations.push(algebra::delete_data(&mine)?);
                self.send(&self.update_text(&Update {
                    base_iri: update.base_iri.clone(),
                    operations,
                }))?;
                return Ok(next);
            }
            self.send(&self.update_text(&Update {
                base_iri: None,
                operations: vec![algebra::delete_data(&mine)?],
            }))?;
            // Jitter from the clock's low bits, so two learners part ways.
            let jitter = Duration::from_micros(u64::try_from(now_ms() % 5).unwrap_or(0) * 1000);
            std::thread::sleep(wait + jitter);
            wait = (wait * 2).min(Duration::from_millis(200));
        }
        Err(RemoteError::Unsupported("a learning lock held by others for too long").into())
    }
}
