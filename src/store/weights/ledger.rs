//! The weight rules of [`crate::store::rules`] checked while a load streams: a
//! weight is a number in \[0,1\], on a node that reifies a triple (in the
//! load or in the store), one per reifier.
//!
//! Architecture invariant: the ledger keeps no quad of the load. Per
//! reifier it keeps one 16-byte key (a keyed 128-bit hash of the reifier
//! and its graph) and 16 bytes of state (reified yet, the weight's hash and
//! value, the file of the weight), about 33 bytes per reifier, never the
//! quads; a blank reifier's entry goes at the end of its file, since
//! renamed blank nodes never recur in another file or in the store. Its
//! table holds at most [`BOUND`] reifiers (`WASN_LOAD_LEDGER_BOUND`): a
//! full table is spilled to disk as a sorted run ([`spill`]) and emptied,
//! so the ledger's memory is flat in the input size. The runs are merged
//! once, at the end of the load, for what only they can show (a second
//! weight on a reifier whose first weight was spilled). The only quads it
//! holds are the weights whose reifier is not reified yet (a reifier stated
//! after its weight), until it is.
//!
//! Why one pass and not two (validate every file, then load every file):
//! the checks that need the whole input — a weight whose reifier is stated
//! in a later file, a second weight on a reifier, a weight the store holds —
//! need the same per-reifier state either way, and all a first pass would
//! add is the certainty before the first quad is staged. The bulk loader
//! gives that certainty anyway (nothing is visible before its commit, and a
//! dropped loader removes its files). A second pass costs a second parse of
//! every file — measured at 15 % of a whole load's CPU time at 1e6 quads
//! (docs/performance.md, "Bulk load"), which alone would take the load
//! below 0.9× oxigraph's bulk loader — and standard input cannot be read
//! twice.

use crate::model::Weight;
use crate::store::rules::WeightRule;
use crate::store::{LoadError, Store};
use crate::vocab::wasn;
use oxigraph::model::vocab::rdf;
use oxigraph::model::{BlankNode, GraphName, NamedOrBlankNode, Quad, Term, Triple};
use std::collections::{HashMap, HashSet, VecDeque};
use std::hash::{BuildHasher, Hash, Hasher, RandomState};

mod spill;

/// Reifiers the ledger's table holds before it spills a run: 7/8 of 2¹⁸,
/// hashbrown's load factor, so the table never grows past 2¹⁸ slots
/// (8.6 MB). A generated world of 1e6 quads has 176 093 reifiers and never
/// spills; 1e7 has 1.76 million and spills 7 runs (docs/performance.md,
/// "Bulk load").
pub const BOUND: usize = 229_376;

/// The bound in effect: [`BOUND`], or `WASN_LOAD_LEDGER_BOUND` (tests
/// spill small inputs with it).
fn bound() -> usize {
    std::env::var("WASN_LOAD_LEDGER_BOUND")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|b| *b > 0)
        .unwrap_or(BOUND)
}

/// A keyed 128-bit hash: two SipHash-1-3 keyed at random. Two distinct
/// reifiers share a key with odds of about n²/2¹²⁹, for n reifiers.
#[derive(Clone)]
pub(in crate::store) struct Hash128(RandomState, RandomState);

impl Hash128 {
    pub(in crate::store) fn new() -> Self {
        Self(RandomState::new(), RandomState::new())
    }

    fn of(&self, value: &impl Hash) -> Key {
        Key(self.0.hash_one(value), self.1.hash_one(value))
    }

    /// A blank node renamed as `rename_blank_nodes` would, without its
    /// map: the same label gives the same node within one file (one
    /// `Hash128`), another file's keys give another node. The top nibble
    /// is set so the label starts with a letter, as RDF/XML requires.
    pub(in crate::store) fn rename(&self, node: &BlankNode) -> BlankNode {
        let Key(a, b) = self.of(&node.as_str());
        let id = (u128::from(a) << 64 | u128::from(b)) | (0xa << 124);
        BlankNode::new_from_unique_id(id)
    }
}

/// A reifier in a graph, hashed.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
struct Key(u64, u64);

impl Hash for Key {
    fn hash<H: Hasher>(&self, state: &mut H) {
        // Already a keyed hash: the map's hasher passes it through.
        state.write_u64(self.0);
    }
}

/// The map's hasher: the key's first half as it is.
#[derive(Default, Clone, Copy)]
struct PassThrough(u64);

impl Hasher for PassThrough {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = self.0.rotate_left(8) ^ u64::from(*b);
        }
    }
    fn write_u64(&mut self, n: u64) {
        self.0 = n;
    }
}

#[derive(Default, Clone, Copy)]
struct PassThroughState;

impl BuildHasher for PassThroughState {
    type Hasher = PassThrough;
    fn build_hasher(&self) -> PassThrough {
        PassThrough(0)
    }
}

const REIFIED: u32 = 1 << 31;
const BLANK: u32 = 1 << 30;
/// The bits of [`Entry::meta`] that hold a file number.
const FILE: u32 = BLANK - 1;

/// What the ledger knows of one reifier.
#[derive(Default, Clone, Copy)]
struct Entry {
    /// Which weight literal (0: no weight yet): [`INTERNED`] and an index
    /// into the ledger's literals, or a hash of the literal.
    weight: u64,
    /// Its value, to show a weight that is known by its hash.
    value: f32,
    /// [`REIFIED`], [`BLANK`], and the number of the file of the weight.
    meta: u32,
}

impl Entry {
    fn file(self) -> usize {
        (self.meta & FILE) as usize
    }
}

/// How many recent `rdf:reifies` statements are kept whole, to name the
/// triple in a message (annotations state it just before the weight; a
/// named reifier's second weight is often in the next file).
const RECENT: usize = 256;

/// How many distinct weight literals are kept whole, to show them in a
/// message as written (a knowledge base has few: generated ones 51 in
/// 176 093 weights); past that, a weight is known by its hash and shown by
/// its value.
const LITERALS: usize = 1 << 16;
const INTERNED: u64 = 1 << 63;

/// A second weight on a reifier: reported at the end of its file, with
/// every weight the reifier has by then, as [`crate::store::rules::check`] does.
struct Conflict {
    key: Key,
    triple: String,
    values: Vec<String>,
}

/// The weight rules over a stream of quads (see the module doc).
pub(in crate::store) struct Ledger<'s> {
    store: &'s Store,
    /// Whether the store's weights count (a plain load, on a store that
    /// holds weights; a merge resolves them instead).
    stored: bool,
    hash: Hash128,
    reifiers: HashMap<Key, Entry, PassThroughState>,
    /// Weights whose reifier reifies nothing yet, with their file.
    pending: Vec<(Key, Quad, usize)>,
    recent: VecDeque<(Key, Triple)>,
    literals: HashMap<Term, u32>,
    literal_list: Vec<Term>,
    conflict: Option<Conflict>,
    /// Reifiers the table holds before it spills.
    bound: usize,
    runs: spill::Runs,
    /// A spill that failed: reported at the end of the file.
    spill_failed: Option<std::io::Error>,
}

impl<'s> Ledger<'s> {
    /// A ledger for a load into `store`; `stored`: the weights the store
    /// holds count against the loaded ones.
    pub(in crate::store) fn new(store: &'s Store, stored: bool) -> Self {
        Self::with_bound(store, stored, bound())
    }

    /// [`Ledger::new`], spilling past `bound` reifiers.
    fn with_bound(store: &'s Store, stored: bool, bound: usize) -> Self {
        Self {
            store,
            stored,
            hash: Hash128::new(),
            reifiers: HashMap::with_hasher(PassThroughState),
            pending: Vec::new(),
            recent: VecDeque::with_capacity(RECENT),
            literals: HashMap::new(),
            literal_list: Vec::new(),
            conflict: None,
            bound,
            runs: spill::Runs::default(),
            spill_failed: None,
        }
    }

    fn key(&self, reifier: &NamedOrBlankNode, graph: &GraphName) -> Key {
        self.hash.of(&(reifier, graph))
    }

    /// Notes one quad of file number `file`.
    ///
    /// # Errors
    /// The first rule the quad breaks.
    pub(in crate::store) fn see(&mut self, q: &Quad, file: usize) -> Result<(), WeightRule> {
        if q.predicate == rdf::REIFIES {
            if let Term::Triple(t) = &q.object {
                let key = self.key(&q.subject, &q.graph_name);
                let entry = self.entry(key, &q.subject);
                entry.meta |= REIFIED;
                if self.recent.len() == RECENT {
                    self.recent.pop_front();
                }
                self.recent.push_back((key, (**t).clone()));
            }
        } else if q.predicate == wasn::WEIGHT {
            self.weight(q, file)?;
        }
        Ok(())
    }

    fn entry(&mut self, key: Key, reifier: &NamedOrBlankNode) -> &mut Entry {
        if self.reifiers.len() >= self.bound && !self.reifiers.contains_key(&key) {
            self.spill();
        }
        let blank = matches!(reifier, NamedOrBlankNode::BlankNode(_));
        self.reifiers.entry(key).or_insert(Entry {
            meta: if blank { BLANK } else { 0 },
            ..Entry::default()
        })
    }

    /// Writes the table as a sorted run and empties it. The pending
    /// weights it shows reified go first: the runs are not read again
    /// until the end of a file.
    fn spill(&mut self) {
        self.prune_pending();
        let mut entries: Vec<(Key, Entry)> = self.reifiers.iter().map(|(k, e)| (*k, *e)).collect();
        entries.sort_unstable_by_key(|(k, _)| spill::order(*k));
        match self.runs.write(&entries) {
            // Cleared, not shrunk: the next run reuses the slots.
            Ok(()) => self.reifiers.clear(),
            Err(e) => {
                // Kept in memory, and said at the end of the file.
                self.bound = usize::MAX;
                self.spill_failed = Some(e);
            }
        }
    }

    /// Drops the pending weights whose reifier the table shows reified.
    fn prune_pending(&mut self) {
        let reifiers = &self.reifiers;
        let is_reified = |k: &Key| reifiers.get(k).is_some_and(|e| e.meta & REIFIED != 0);
        self.pending.retain(|(k, _, _)| !is_reified(k));
    }

    /// Which weight literal `object` is (see [`Entry::weight`]).
    fn identity(&mut self, object: &Term) -> u64 {
        if let Some(i) = self.literals.get(object) {
            return INTERNED | u64::from(*i);
        }
        if let (true, Ok(i)) = (
            self.literal_list.len() < LITERALS,
            u32::try_from(self.literal_list.len()),
        ) {
            self.literals.insert(object.clone(), i);
            self.literal_list.push(object.clone());
            return INTERNED | u64::from(i);
        }
        (self.hash.of(object).0 & !INTERNED) | 1
    }

    /// A weight as a message shows it: as written, or by its value.
    fn shown(&self, weight: u64, value: f32) -> String {
        let interned = (weight & INTERNED != 0)
            .then(|| {
                self.literal_list
                    .get(usize::try_from(weight & !INTERNED).ok()?)
            })
            .flatten();
        interned.map_or_else(|| value.to_string(), Term::to_string)
    }

    fn weight(&mut self, q: &Quad, file: usize) -> Result<(), WeightRule> {
        let key = self.key(&q.subject, &q.graph_name);
        let value = Weight::from_term(&q.object).map_err(|source| WeightRule::Invalid {
            triple: match self.triple(key, q) {
                Some(t) => format!("{t} (weight {})", q.object),
                None => q.to_string(),
            },
            source,
        })?;
        let literal = self.identity(&q.object);
        let value = value.get() as f32;
        let entry = self.entry(key, &q.subject);
        let earlier = *entry;
        if entry.weight == 0 {
            entry.weight = literal;
            entry.value = value;
            entry.meta |= u32::try_from(file).map_or(FILE, |f| f.min(FILE));
            return self.first_weight(key, q, file);
        }
        if earlier.weight != literal {
            let values = vec![
                self.shown(earlier.weight, earlier.value),
                self.shown(literal, value),
            ];
            self.conflicting(key, q, values);
        }
        Ok(())
    }

    /// The first weight on a reifier in this load: checked against the
    /// store's, and noted as pending while nothing reifies the reifier.
    fn first_weight(&mut self, key: Key, q: &Quad, file: usize) -> Result<(), WeightRule> {
        let named = matches!(q.subject, NamedOrBlankNode::NamedNode(_));
        if named && self.stored {
            let mut values: Vec<String> = self
                .store
                .stored_weights(&q.subject, &q.graph_name)
                .into_iter()
                .filter(|w| w.object != q.object)
                .map(|w| w.object.to_string())
                .collect();
            if !values.is_empty() {
                values.push(q.object.to_string());
                self.conflicting(key, q, values);
            }
        }
        let reified = self
            .reifiers
            .get(&key)
            .is_some_and(|e| e.meta & REIFIED != 0);
        if reified {
            return Ok(());
        }
        if named
            && self
                .store
                .stored_reified(&q.subject, &q.graph_name)
                .is_some()
        {
            // Stated in the store: no need to wait for the load to state it.
            if let Some(e) = self.reifiers.get_mut(&key) {
                e.meta |= REIFIED;
            }
        } else {
            self.pending.push((key, q.clone(), file));
        }
        Ok(())
    }

    /// Notes weights `values` on the reifier of `q`: the first reifier
    /// with several is reported at the end of the file.
    fn conflicting(&mut self, key: Key, q: &Quad, values: Vec<String>) {
        if self.conflict.is_none() {
            // Past the recent statements and not stored: named by its
            // reifier.
            let triple = self.triple(key, q).map_or_else(
                || format!("the triple {} reifies", q.subject),
                |t| t.to_string(),
            );
            self.conflict = Some(Conflict {
                key,
                triple,
                values: Vec::new(),
            });
        }
        if let Some(c) = self.conflict.as_mut().filter(|c| c.key == key) {
            for v in values {
                if !c.values.contains(&v) {
                    c.values.push(v);
                }
            }
        }
    }

    /// The triple a weight's reifier reifies, for messages: a recent
    /// statement of the load, else the store's.
    fn triple(&self, key: Key, q: &Quad) -> Option<Triple> {
        self.recent
            .iter()
            .rev()
            .find(|(k, _)| *k == key)
            .map(|(_, t)| t.clone())
            .or_else(|| self.store.stored_reified(&q.subject, &q.graph_name))
    }

    /// The first weight of `files`' quads whose reifier nothing reifies,
    /// among those that can no longer be: blank reifiers at the end of
    /// their file, every reifier at the end of the load (`last`).
    fn unreified(&mut self, last: bool) -> std::io::Result<Option<(usize, WeightRule)>> {
        self.prune_pending();
        if !self.runs.is_empty() && !self.pending.is_empty() {
            // Reified in a spilled run: one pass over the runs.
            let mut keys: Vec<Key> = self.pending.iter().map(|(k, _, _)| *k).collect();
            keys.sort_unstable_by_key(|k| spill::order(*k));
            keys.dedup();
            let reified: HashSet<(u64, u64)> = self
                .runs
                .reified(&keys)?
                .into_iter()
                .map(spill::order)
                .collect();
            self.pending
                .retain(|(k, _, _)| !reified.contains(&spill::order(*k)));
        }
        Ok(self.first_unreified(last))
    }

    fn first_unreified(&self, last: bool) -> Option<(usize, WeightRule)> {
        let (_, q, file) = self
            .pending
            .iter()
            .find(|(_, q, _)| last || matches!(q.subject, NamedOrBlankNode::BlankNode(_)))?;
        let node = q.subject.to_string();
        Some((*file, WeightRule::Unreified { node }))
    }

    /// Ends file number `file`, named `name`.
    ///
    /// # Errors
    /// A weight of the file on a blank node that reifies nothing.
    pub(in crate::store) fn end_file(&mut self, name: &str) -> Result<(), LoadError> {
        if let Some(source) = self.spill_failed.take() {
            return Err(self.io_error(source));
        }
        let unreified = self.unreified(false).map_err(|e| self.io_error(e))?;
        if let Some((_, rule)) = unreified {
            return Err(LoadError::rule(name, rule));
        }
        if let Some(Conflict { triple, values, .. }) = self.conflict.take() {
            return Err(LoadError::rule(name, several(triple, values)));
        }
        // Renamed blank nodes never recur: their entries can go.
        self.reifiers.retain(|_, e| e.meta & BLANK == 0);
        Ok(())
    }

    fn io_error(&self, source: std::io::Error) -> LoadError {
        LoadError::Io {
            path: format!(
                "{} (the load's spilled weight ledger)",
                spill::dir().display()
            ),
            source,
        }
    }

    /// Ends the load of `names`.
    ///
    /// # Errors
    /// A second weight on a reifier whose first weight was spilled, naming
    /// the file of the second; a weight on a named node that reifies
    /// nothing in the load or in the store, naming its file.
    pub(in crate::store) fn end_load(&mut self, names: &[String]) -> Result<(), LoadError> {
        if !self.runs.is_empty() {
            if !self.reifiers.is_empty() {
                self.spill();
            }
            if let Some(source) = self.spill_failed.take() {
                return Err(self.io_error(source));
            }
            if let Some((file, rule)) = self.spilled_conflict().map_err(|e| self.io_error(e))? {
                return Err(LoadError::rule(&names[file], rule));
            }
        }
        match self.unreified(true).map_err(|e| self.io_error(e))? {
            Some((file, rule)) => Err(LoadError::rule(&names[file], rule)),
            None => Ok(()),
        }
    }

    /// The first reifier with two different weights across the runs, and
    /// the file of the later one.
    fn spilled_conflict(&self) -> std::io::Result<Option<(usize, WeightRule)>> {
        let mut found = None;
        self.runs.merged(|_, entries| {
            let mut weighed = entries.iter().filter(|e| e.weight != 0);
            let Some(first) = weighed.next() else {
                return true;
            };
            let Some(second) = weighed.clone().find(|e| e.weight != first.weight) else {
                return true;
            };
            let mut values = vec![self.shown(first.weight, first.value)];
            for e in entries.iter().filter(|e| e.weight != 0) {
                let v = self.shown(e.weight, e.value);
                if !values.contains(&v) {
                    values.push(v);
                }
            }
            // The triple's statement was spilled with its hash only.
            let triple = "a triple whose earlier weight the load spilled to disk".to_owned();
            found = Some((second.file(), several(triple, values)));
            false
        })?;
        Ok(found)
    }
}

/// The rule of several weights on one reifier, its values sorted.
fn several(triple: String, mut values: Vec<String>) -> WeightRule {
    values.sort();
    WeightRule::Several {
        triple,
        count: values.len(),
        values: values.join(", "),
    }
}

#[cfg(test)]
mod tests;
