//! The engine's neighbour reads: on a remote store `neighbours.rq`,
//! on the embedded one the same rows read straight from oxigraph's quad
//! indexes. The query cost 0.5–3 ms a node on RocksDB (planned at every
//! execution, each annotation a LATERAL lookup that turns the triple term
//! into strings and back); the index reads cost a few seeks a node
//! (`docs/performance.md`, the cycle section).
//!
//! Architecture invariant: both paths give the same rows up to duplicates,
//! which the grouping ignores (a strongest weight, an "every reifier says
//! inferred"); `neighbours/tests.rs` compares them node by node, and the
//! batch paths (lists read before, inferred reifiers read at once, threads)
//! with reading one node at a time.

use super::super::queries::Graphs;
use super::super::{Backend, ONTOLOGY_GRAPH, Query, Store, StoreError};
use crate::model::{self, Neighbour, RelationSchema, Weight};
use crate::vocab::wasn;
use oxigraph::model::vocab::rdf;
use oxigraph::model::{GraphNameRef, NamedNode, NamedOrBlankNode, Term, Triple};
use oxigraph::sparql::QuerySolution;
use oxigraph::store::Store as OxStore;
use std::collections::HashMap;
use std::time::Instant;

/// One row of `neighbours.rq`: `node p other` (`out`) or `other p node`,
/// with one weight of one reifier of that triple and one `wasn:inferred`
/// value of that reifier, when there are.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(super) struct Row {
    pub(super) node: NamedNode,
    pub(super) p: NamedNode,
    pub(super) other: NamedNode,
    pub(super) w: Option<Term>,
    pub(super) inf: Option<Term>,
    pub(super) out: bool,
}

/// One weight of a reifier and one of its `wasn:inferred` values.
type Annotation = (Option<Term>, Option<Term>);

/// Quads read between two looks at the clock of the query limit.
const CLOCK_EVERY: usize = 256;

impl Store {
    /// The weighted 1-hop neighbours of `node` through edge predicates.
    ///
    /// # Complexity
    /// O(degree) index seeks, whatever the store size.
    ///
    /// # Errors
    /// On storage failures, or a stored weight outside \[0,1\].
    pub fn neighbours(
        &self,
        node: &NamedNode,
        schema: &RelationSchema,
    ) -> Result<Vec<Neighbour>, StoreError> {
        let rows = match &self.backend {
            Backend::Remote(_) => {
                let rows = self.select(
                    Query::Neighbours,
                    Graphs::WithOntology,
                    &[("node", node.clone().into())],
                )?;
                self.remember_weights(&rows, schema);
                from_solutions(&rows)
            }
            Backend::Embedded(ox) => {
                self.index_rows(ox, std::slice::from_ref(node), schema, &HashMap::new())?
            }
        };
        Ok(group(rows, schema)?.remove(node).unwrap_or_default())
    }

    /// [`Store::neighbours`] of many nodes at once (one query on a remote
    /// store).
    ///
    /// # Complexity
    /// O(Σ degree): index seeks per node and direction, one round trip.
    ///
    /// # Errors
    /// As [`Store::neighbours`].
    pub fn neighbours_batch(
        &self,
        nodes: &[NamedNode],
        schema: &RelationSchema,
    ) -> Result<HashMap<NamedNode, Vec<Neighbour>>, StoreError> {
        self.neighbours_beside(nodes, schema, &HashMap::new())
    }

    /// [`Store::neighbours_batch`] given the lists of nodes already read:
    /// a relation to one of them takes its weight from that node's list
    /// instead of from the store (both ends of a triple have the same
    /// reifiers): a growing region reads most of its relations from both
    /// ends.
    ///
    /// # Errors
    /// As [`Store::neighbours`].
    pub fn neighbours_beside(
        &self,
        nodes: &[NamedNode],
        schema: &RelationSchema,
        known: &HashMap<NamedNode, Vec<Neighbour>>,
    ) -> Result<HashMap<NamedNode, Vec<Neighbour>>, StoreError> {
        if nodes.is_empty() {
            return Ok(HashMap::new());
        }
        let rows = match &self.backend {
            Backend::Remote(_) => self.query_rows(nodes, schema)?,
            Backend::Embedded(ox) => self.index_rows(ox, nodes, schema, known)?,
        };
        let mut out: HashMap<NamedNode, Vec<Neighbour>> =
            nodes.iter().map(|n| (n.clone(), Vec::new())).collect();
        out.extend(group(rows, schema)?);
        Ok(out)
    }

    /// `neighbours.rq`'s rows for `nodes`, batched (`VALUES … LATERAL`).
    pub(super) fn query_rows(
        &self,
        nodes: &[NamedNode],
        schema: &RelationSchema,
    ) -> Result<Vec<Row>, StoreError> {
        let rows = self.select_batch(Query::Neighbours, "node", nodes)?;
        self.remember_weights(&rows, schema);
        Ok(from_solutions(&rows))
    }

    /// `neighbours.rq`'s rows for `nodes` from the embedded store's indexes:
    /// the triples with the node as subject or object in the knowledge base
    /// and the ontology graph (the query's default graph), then each edge's
    /// reifiers and their weights and `wasn:inferred` values in either
    /// graph. Rows of predicates that are no edge of `schema` are left out
    /// (the grouping drops them anyway). A relation to a node of `known`
    /// gets one row that groups as that node's list says.
    ///
    /// # Errors
    /// On storage failures, and past the store's query limit.
    pub(super) fn index_rows(
        &self,
        ox: &OxStore,
        nodes: &[NamedNode],
        schema: &RelationSchema,
        known: &HashMap<NamedNode, Vec<Neighbour>>,
    ) -> Result<Vec<Row>, StoreError> {
        let limit = self.query_limit().map(|l| (Instant::now() + l, l));
        let large = nodes.len() >= 2 * PARALLEL_CHUNK;
        // A reifier's `wasn:inferred` is a seek of its own, nearly always
        // empty: when the knowledge base marks no more reifiers than a
        // large batch has nodes, one scan reads them all (at most that many
        // quads read in vain when it marks more).
        let inferred = if large {
            Reader::new(ox, limit, known, None).inferred_reifiers(nodes.len())?
        } else {
            None
        };
        let reader = || Reader::new(ox, limit, known, inferred.as_ref());
        if !large {
            return reader().rows(nodes, schema);
        }
        let threads = std::thread::available_parallelism().map_or(1, usize::from);
        let chunks = threads.min(nodes.len() / PARALLEL_CHUNK).max(1);
        if chunks == 1 {
            return reader().rows(nodes, schema);
        }
        // A large batch (a deliberation's ring) is read on every core: the
        // reads are index seeks and string look-ups that share nothing. Each
        // thread takes the next slice when it is done with one, so a slice
        // of heavy nodes (rooms) does not leave a core idle.
        use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
        let next = AtomicUsize::new(0);
        let failed = AtomicBool::new(false);
        let slices: Vec<&[NamedNode]> = nodes.chunks(PARALLEL_CHUNK).collect();
        let worker = || -> Result<Vec<Slice>, StoreError> {
            let mut reader = reader();
            let mut done = Vec::new();
            loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= slices.len() || failed.load(Ordering::Relaxed) {
                    return Ok(done);
                }
                match reader.rows(slices[i], schema) {
                    Ok(rows) => done.push((i, rows)),
                    Err(e) => {
                        failed.store(true, Ordering::Relaxed);
                        return Err(e);
                    }
                }
            }
        };
        let parts: Vec<Result<Vec<Slice>, StoreError>> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..chunks).map(|_| scope.spawn(worker)).collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .collect()
        });
        let mut done = Vec::with_capacity(slices.len());
        for part in parts {
            done.extend(part?);
        }
        done.sort_unstable_by_key(|d| d.0);
        let rows = done.into_iter().flat_map(|d| d.1).collect();
        Ok(rows)
    }
}

/// A slice of a parallel neighbour read: its place in the batch, its rows.
type Slice = (usize, Vec<Row>);

/// Nodes a thread of a parallel neighbour read takes at a time: below
/// twice this a batch is read on the calling thread (a thread costs tens
/// of microseconds, a node's read about a hundred).
const PARALLEL_CHUNK: usize = 16;

/// The graphs `neighbours.rq` reads as its default graph.
const GRAPHS: [GraphNameRef<'static>; 2] = [
    GraphNameRef::DefaultGraph,
    GraphNameRef::NamedNode(ONTOLOGY_GRAPH),
];

/// Index reads under the store's query limit.
struct Reader<'a> {
    store: &'a oxigraph::store::Store,
    /// When the limit passes, and the limit.
    limit: Option<(Instant, std::time::Duration)>,
    read: usize,
    /// Lists read before, whose relations need no second look-up.
    known: &'a HashMap<NamedNode, Vec<Neighbour>>,
    /// The annotations of the triples this reader looked up, for the
    /// other end when it is in the same batch.
    seen: HashMap<Triple, Vec<Annotation>>,
    /// Every reifier the two graphs mark `wasn:inferred`, with the values,
    /// when they were few enough to read at once.
    inferred: Option<&'a HashMap<NamedOrBlankNode, Vec<Term>>>,
}

impl<'a> Reader<'a> {
    fn new(
        store: &'a OxStore,
        limit: Option<(Instant, std::time::Duration)>,
        known: &'a HashMap<NamedNode, Vec<Neighbour>>,
        inferred: Option<&'a HashMap<NamedOrBlankNode, Vec<Term>>>,
    ) -> Self {
        Self {
            store,
            limit,
            read: 0,
            known,
            seen: HashMap::new(),
            inferred,
        }
    }

    /// The rows of `nodes`, in their order.
    fn rows(
        &mut self,
        nodes: &[NamedNode],
        schema: &RelationSchema,
    ) -> Result<Vec<Row>, StoreError> {
        let mut rows = Vec::new();
        for node in nodes {
            for (p, other, out) in self.edges(node, schema)? {
                let triple = if out {
                    Triple::new(node.clone(), p.clone(), other.clone())
                } else {
                    Triple::new(other.clone(), p.clone(), node.clone())
                };
                let annotations = match self.beside(node, &p, &other, out) {
                    Some(known) => known,
                    None => match self.seen.get(&triple) {
                        Some(a) => a.clone(),
                        None => {
                            let a = self.annotations(triple.clone())?;
                            self.seen.insert(triple, a.clone());
                            a
                        }
                    },
                };
                let row = |(w, inf)| Row {
                    node: node.clone(),
                    p: p.clone(),
                    other: other.clone(),
                    w,
                    inf,
                    out,
                };
                if annotations.is_empty() {
                    rows.push(row((None, None)));
                }
                rows.extend(annotations.into_iter().map(row));
            }
        }
        Ok(rows)
    }

    /// The annotation of `node p other` (or `other p node`) as the list of
    /// `other`, read before, states it: one row that groups to the same
    /// weight and "inferred" ([`group`]).
    fn beside(
        &self,
        node: &NamedNode,
        p: &NamedNode,
        other: &NamedNode,
        out: bool,
    ) -> Option<Vec<Annotation>> {
        let n = self
            .known
            .get(other)?
            .iter()
            .find(|n| n.other == *node && n.predicate == *p && n.outgoing != out)?;
        let w = Term::from(n.weight.to_literal());
        let inf = n
            .inferred
            .then(|| Term::from(oxigraph::model::Literal::from(true)));
        Some(vec![(Some(w), inf)])
    }

    /// Counts a quad read; past the limit, the error a cancelled query gives.
    fn tick(&mut self) -> Result<(), StoreError> {
        self.read += 1;
        match self.limit {
            Some((at, limit)) if self.read % CLOCK_EVERY == 0 && Instant::now() >= at => {
                Err(StoreError::QueryCancelled {
                    seconds: limit.as_secs_f64(),
                })
            }
            _ => Ok(()),
        }
    }

    /// `(p, other, out)` of every edge triple with `node` at one end and
    /// an IRI at the other, in both graphs.
    fn edges(
        &mut self,
        node: &NamedNode,
        schema: &RelationSchema,
    ) -> Result<Vec<(NamedNode, NamedNode, bool)>, StoreError> {
        let mut edges = Vec::new();
        for g in GRAPHS {
            for q in self
                .store
                .quads_for_pattern(Some(node.as_ref().into()), None, None, Some(g))
            {
                let q = q?;
                self.tick()?;
                if let Term::NamedNode(o) = q.object {
                    if schema.is_edge(&q.predicate) {
                        edges.push((q.predicate, o, true));
                    }
                }
            }
            for q in self
                .store
                .quads_for_pattern(None, None, Some(node.as_ref().into()), Some(g))
            {
                let q = q?;
                self.tick()?;
                if let NamedOrBlankNode::NamedNode(s) = q.subject {
                    if schema.is_edge(&q.predicate) {
                        edges.push((q.predicate, s, false));
                    }
                }
            }
        }
        edges.sort_by(|a, b| {
            (a.0.as_str(), a.1.as_str(), a.2).cmp(&(b.0.as_str(), b.1.as_str(), b.2))
        });
        edges.dedup();
        Ok(edges)
    }

    /// `(w, inf)` for every reifier of `triple` with a weight: each weight
    /// with each `wasn:inferred` value (none when it has none), as the
    /// query's nested OPTIONALs give them.
    fn annotations(&mut self, triple: Triple) -> Result<Vec<Annotation>, StoreError> {
        let term = Term::Triple(Box::new(triple));
        let mut reifiers: Vec<NamedOrBlankNode> = Vec::new();
        // One scan over every graph, kept to the two: a reifier's quads are
        // few, and an empty seek costs as much as a short scan.
        for q in self
            .store
            .quads_for_pattern(None, Some(rdf::REIFIES), Some(term.as_ref()), None)
        {
            let q = q?;
            self.tick()?;
            if GRAPHS.contains(&q.graph_name.as_ref()) && !reifiers.contains(&q.subject) {
                reifiers.push(q.subject);
            }
        }
        let mut out = Vec::new();
        for r in &reifiers {
            let weights = self.values(r, wasn::WEIGHT.into_owned())?;
            if weights.is_empty() {
                continue;
            }
            let infs = match self.inferred {
                Some(all) => all.get(r).cloned().unwrap_or_default(),
                None => self.values(r, wasn::INFERRED.into_owned())?,
            };
            for w in weights {
                if infs.is_empty() {
                    out.push((Some(w.clone()), None));
                }
                out.extend(infs.iter().map(|i| (Some(w.clone()), Some(i.clone()))));
            }
        }
        Ok(out)
    }

    /// The subjects of `? wasn:inferred ?` in both graphs with their
    /// distinct values, or `None` past `cap` quads.
    fn inferred_reifiers(
        &mut self,
        cap: usize,
    ) -> Result<Option<HashMap<NamedOrBlankNode, Vec<Term>>>, StoreError> {
        let mut all: HashMap<NamedOrBlankNode, Vec<Term>> = HashMap::new();
        let mut read = 0;
        for g in GRAPHS {
            for q in self
                .store
                .quads_for_pattern(None, Some(wasn::INFERRED), None, Some(g))
            {
                let q = q?;
                self.tick()?;
                read += 1;
                if read > cap {
                    return Ok(None);
                }
                let values = all.entry(q.subject).or_default();
                if !values.contains(&q.object) {
                    values.push(q.object);
                }
            }
        }
        Ok(Some(all))
    }

    /// The distinct objects of `r predicate ?` in both graphs.
    fn values(
        &mut self,
        r: &NamedOrBlankNode,
        predicate: NamedNode,
    ) -> Result<Vec<Term>, StoreError> {
        let mut values = Vec::new();
        for q in
            self.store
                .quads_for_pattern(Some(r.as_ref()), Some(predicate.as_ref()), None, None)
        {
            let q = q?;
            self.tick()?;
            if GRAPHS.contains(&q.graph_name.as_ref()) && !values.contains(&q.object) {
                values.push(q.object);
            }
        }
        Ok(values)
    }
}

/// `neighbours.rq`'s solutions as rows (solutions without the three IRIs
/// are no edge and left out).
fn from_solutions(rows: &[QuerySolution]) -> Vec<Row> {
    rows.iter()
        .filter_map(|s| {
            let iri = |c: &str| match s.get(c) {
                Some(Term::NamedNode(n)) => Some(n.clone()),
                _ => None,
            };
            Some(Row {
                node: iri("node")?,
                p: iri("p")?,
                other: iri("other")?,
                w: s.get("w").cloned(),
                inf: s.get("inf").cloned(),
                out: is_true(s.get("out")),
            })
        })
        .collect()
}

/// A result term's effective boolean value (SPARQL 1.1, 17.2.2): a
/// boolean `true` or `1`, or a number other than zero. Virtuoso answers
/// `BIND(true AS ?x)` with the integer 1.
pub(in crate::store) fn is_true(t: Option<&Term>) -> bool {
    use oxigraph::model::vocab::xsd;
    let Some(Term::Literal(l)) = t else {
        return false;
    };
    let d = l.datatype();
    if d == xsd::BOOLEAN {
        return matches!(l.value(), "true" | "1");
    }
    let numeric = [
        xsd::INTEGER,
        xsd::DECIMAL,
        xsd::DOUBLE,
        xsd::FLOAT,
        xsd::INT,
        xsd::LONG,
        xsd::SHORT,
        xsd::BYTE,
    ];
    numeric.contains(&d) && l.value().parse::<f64>().is_ok_and(|v| v != 0.0)
}

/// Groups rows by node: one entry per (predicate, other, direction) of an
/// edge predicate, with the strongest weight over the triple's reifiers
/// ([`model::strongest`]), inferred when every row says so (one authored
/// reifier makes it a record), sorted by other, predicate, direction.
pub(super) fn group(
    rows: Vec<Row>,
    schema: &RelationSchema,
) -> Result<HashMap<NamedNode, Vec<Neighbour>>, StoreError> {
    type Key = (NamedNode, NamedNode, NamedNode, bool);
    let mut by_edge: HashMap<Key, (Option<Weight>, bool)> = HashMap::new();
    for r in rows {
        if !schema.is_edge(&r.p) {
            continue;
        }
        let w =
            r.w.as_ref()
                .map(Weight::from_term)
                .transpose()
                .map_err(|e| StoreError::Weight {
                    triple: format!("<{}> <{}> <{}>", r.node, r.p, r.other),
                    source: e,
                })?;
        let inferred = is_true(r.inf.as_ref());
        let slot = by_edge
            .entry((r.node, r.p, r.other, r.out))
            .or_insert((None, true));
        slot.0 = model::strongest(slot.0, w);
        slot.1 &= inferred;
    }
    let mut out: HashMap<NamedNode, Vec<Neighbour>> = HashMap::new();
    for ((node, predicate, other, outgoing), (w, inferred)) in by_edge {
        out.entry(node).or_default().push(Neighbour {
            predicate,
            other,
            weight: w.unwrap_or_default(),
            outgoing,
            inferred,
        });
    }
    for list in out.values_mut() {
        list.sort_by(|a, b| {
            (a.other.as_str(), a.predicate.as_str(), a.outgoing).cmp(&(
                b.other.as_str(),
                b.predicate.as_str(),
                b.outgoing,
            ))
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
