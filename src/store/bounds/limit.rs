//! Time limits for queries and updates: a [`Deadline`] stops the
//! evaluation once it passes, the user's (`--timeout`) and the product's
//! own (the session's default, [`Store::set_query_limit`]).
//!
//! Two stops, because oxigraph has one and it is not enough:
//! - oxigraph's `CancellationToken`, checked each time the evaluation reads
//!   the store (a quad of a pattern, a term). The [watchdog](watchdog)
//!   cancels it when the deadline passes.
//! - a check on every solution of every join, union, minus, lateral and
//!   filter input of the optimised plan ([`crate::store::guard`]): work done in
//!   memory between two reads (a cross product over `VALUES`, an
//!   expression evaluated on each row of one) is stopped too. Before this a
//!   cross product of four patterns took 58 s to stop after a 1 s limit.
//!
//! What is not stopped: one sort, one aggregate's final step, one
//! expression on one row and a `FILTER EXISTS` sub-pattern run to their end
//! (each bounded by the rows already checked, or by the query's text). An
//! update past its deadline is rolled back (it runs in a transaction that
//! is never committed). `INSERT DATA` / `DELETE DATA` are bounded by the
//! size of their text.
//!
//! This module does no IO but the one watchdog thread of the process,
//! started at the first deadline, which sleeps until the earliest one.

use crate::store::{Store, StoreError};
use oxigraph::sparql::CancellationToken;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Condvar, Mutex, OnceLock, PoisonError};
use std::time::{Duration, Instant};

/// A time limit for one query or update: past it, the evaluation is
/// stopped. Dropping the deadline forgets it.
pub struct Deadline {
    token: CancellationToken,
    after: Duration,
    at: Instant,
    id: u64,
}

impl Deadline {
    /// Starts a deadline `after` from now.
    ///
    /// # Errors
    /// When the watchdog thread cannot be started (the first time only).
    pub fn start(after: Duration) -> Result<Self, StoreError> {
        let token = CancellationToken::new();
        if after.is_zero() {
            token.cancel();
        }
        let at = Instant::now() + after;
        let id = watchdog()?.watch(at, token.clone());
        Ok(Self {
            token,
            after,
            at,
            id,
        })
    }

    /// Whether the deadline has passed (and the evaluation was cancelled).
    /// Reads the clock, so that it does not wait on the watchdog's wake-up.
    #[must_use]
    pub fn expired(&self) -> bool {
        if !self.token.is_cancelled() && Instant::now() >= self.at {
            self.token.cancel();
        }
        self.token.is_cancelled()
    }

    /// The limit this deadline was started with.
    #[must_use]
    pub const fn after(&self) -> Duration {
        self.after
    }

    /// The error that says the deadline cancelled a query.
    #[must_use]
    pub fn cancelled(&self) -> StoreError {
        StoreError::QueryCancelled {
            seconds: self.after.as_secs_f64(),
        }
    }

    /// The error that says the deadline cancelled an update (rolled back).
    #[must_use]
    pub fn cancelled_update(&self) -> StoreError {
        StoreError::UpdateCancelled {
            seconds: self.after.as_secs_f64(),
        }
    }

    pub(in crate::store) fn token(&self) -> CancellationToken {
        self.token.clone()
    }

    pub(in crate::store) const fn at(&self) -> Instant {
        self.at
    }
}

impl Drop for Deadline {
    fn drop(&mut self) {
        if let Some(w) = WATCHDOG.get() {
            w.forget(self.id);
        }
    }
}

impl Store {
    /// Sets the limit of the product's own queries (`queries/`, run by the
    /// engine in a session); `None`, the default, sets none. A query past
    /// it fails with [`StoreError::QueryCancelled`].
    /// A shared store takes it too (the session sets it on the store it
    /// was given).
    pub fn set_query_limit(&self, limit: Option<Duration>) {
        let millis = limit.map_or(u64::MAX, |l| {
            u64::try_from(l.as_millis()).unwrap_or(u64::MAX - 1)
        });
        self.query_limit.store(millis, Ordering::Relaxed);
    }

    /// The limit of the product's own queries, if one is set.
    #[must_use]
    pub fn query_limit(&self) -> Option<Duration> {
        match self.query_limit.load(Ordering::Relaxed) {
            u64::MAX => None,
            millis => Some(Duration::from_millis(millis)),
        }
    }

    /// A deadline for one of the product's own queries, when a limit is set.
    pub(in crate::store) fn internal_deadline(&self) -> Result<Option<Deadline>, StoreError> {
        self.query_limit().map(Deadline::start).transpose()
    }
}

/// One thread that cancels the tokens of passed deadlines, rather than a
/// thread per deadline: the engine runs many short queries per request.
struct Watchdog {
    state: Mutex<Watched>,
    wake: Condvar,
}

#[derive(Default)]
struct Watched {
    /// Deadlines by time; an id no longer in `tokens` was dropped.
    queue: BinaryHeap<Reverse<(Instant, u64)>>,
    tokens: HashMap<u64, CancellationToken>,
}

static WATCHDOG: OnceLock<Watchdog> = OnceLock::new();
static NEXT_ID: AtomicU64 = AtomicU64::new(0);

/// The process's watchdog, started at the first call.
fn watchdog() -> Result<&'static Watchdog, StoreError> {
    if let Some(w) = WATCHDOG.get() {
        return Ok(w);
    }
    let w = WATCHDOG.get_or_init(|| Watchdog {
        state: Mutex::new(Watched::default()),
        wake: Condvar::new(),
    });
    static STARTED: OnceLock<Result<(), String>> = OnceLock::new();
    STARTED
        .get_or_init(|| {
            std::thread::Builder::new()
                .name("wasn-deadline".into())
                .spawn(|| WATCHDOG.get().map_or((), Watchdog::run))
                .map(drop)
                .map_err(|e| e.to_string())
        })
        .clone()
        .map_err(|e| StoreError::Io {
            path: "deadline watchdog".to_owned(),
            source: std::io::Error::other(e),
        })?;
    Ok(w)
}

impl Watchdog {
    fn watch(&self, at: Instant, token: CancellationToken) -> u64 {
        let id = NEXT_ID.fetch_add(1, Ordering::Relaxed);
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        state.queue.push(Reverse((at, id)));
        state.tokens.insert(id, token);
        drop(state);
        self.wake.notify_one();
        id
    }

    fn forget(&self, id: u64) {
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        state.tokens.remove(&id);
        // Dropped deadlines leave their queue entries: clear them out when
        // nothing is watched, so the queue does not grow with a long
        // session's many short queries.
        if state.tokens.is_empty() {
            state.queue.clear();
        }
    }

    fn run(&self) {
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        loop {
            let now = Instant::now();
            while let Some(Reverse((at, id))) = state.queue.peek().copied() {
                if at > now {
                    break;
                }
                state.queue.pop();
                if let Some(token) = state.tokens.remove(&id) {
                    token.cancel();
                }
            }
            state = match state.queue.peek() {
                Some(Reverse((at, _))) => {
                    let wait = at.saturating_duration_since(now);
                    self.wake
                        .wait_timeout(state, wait)
                        .unwrap_or_else(PoisonError::into_inner)
                        .0
                }
                None => self
                    .wake
                    .wait(state)
                    .unwrap_or_else(PoisonError::into_inner),
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::Store;
    use oxigraph::model::{GraphName, NamedNode, Quad};

    #[test]
    fn the_products_own_scan_stops_at_its_deadline() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        let node = |i: usize| NamedNode::new_unchecked(format!("urn:x-wasn-test:n{i}"));
        let p = NamedNode::new_unchecked("urn:x-wasn-test:p");
        let chain: Vec<Quad> = (0..200_000)
            .map(|i| Quad::new(node(i), p.clone(), node(i + 1), GraphName::DefaultGraph))
            .collect();
        store.apply(&chain, &[])?;
        let schema = store.relation_schema()?;
        store.set_query_limit(Some(Duration::from_millis(1)));
        let stopped = store.all_edges(&schema);
        assert!(
            matches!(stopped, Err(StoreError::QueryCancelled { .. })),
            "{stopped:?}"
        );
        store.set_query_limit(None);
        assert!(store.all_edges(&schema).is_ok());
        Ok(())
    }

    #[test]
    fn a_dropped_deadline_never_cancels_and_a_passed_one_does() -> Result<(), StoreError> {
        let short = Deadline::start(Duration::from_millis(1))?;
        let long = Deadline::start(Duration::from_secs(3600))?;
        let token = long.token();
        drop(long);
        // Wait on the short one's own token rather than a clock: it is
        // cancelled by the watchdog, whenever the scheduler runs it.
        while !short.token.is_cancelled() {
            std::thread::yield_now();
        }
        assert!(short.expired());
        assert!(!token.is_cancelled());
        assert!(
            short
                .cancelled()
                .to_string()
                .starts_with("query cancelled after")
        );
        Ok(())
    }
}
