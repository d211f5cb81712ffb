//! Time limits for the user's queries and updates: a [`Deadline`] cancels
//! the evaluation through oxigraph's `CancellationToken` once it passes.
//!
//! What is cancelled: oxigraph checks the token each time the evaluation
//! reads the store (a quad of a pattern, a term), in a query and in the
//! `WHERE` of an update; an update past its deadline is rolled back (it runs
//! in a transaction that is never committed). The check is oxigraph's, not
//! a preemption: work done in memory between two reads runs on, so a
//! cross product of four patterns (joined in memory after reading each
//! pattern once) overruns by the time the inner product takes, while one of
//! three stops within a second. `INSERT DATA` / `DELETE DATA` do
//! not look at the token, but they are bounded by the size of their text;
//! an update whose deadline passes before its commit is not committed.
//!
//! What is not limited: the product's own queries (`queries/`), which the
//! engine runs during a session. oxigraph binds the token when a query is
//! prepared, and those are prepared once at open for the life of the store,
//! so a per-call deadline would cost a parse per call; they are the
//! product's bounded lookups, not user text.
//!
//! This module does no IO but the one timer thread per deadline, which ends
//! when the deadline passes or is dropped.

use super::StoreError;
use oxigraph::sparql::CancellationToken;
use std::sync::mpsc;
use std::time::Duration;

/// A time limit for one query or update: past it, the evaluation is
/// cancelled. Dropping the deadline stops its timer.
pub struct Deadline {
    token: CancellationToken,
    after: Duration,
    /// Dropped with the deadline, which wakes the timer to end it.
    _stop: mpsc::Sender<()>,
}

impl Deadline {
    /// Starts a deadline `after` from now.
    ///
    /// # Errors
    /// When the timer thread cannot be started.
    pub fn start(after: Duration) -> Result<Self, StoreError> {
        let token = CancellationToken::new();
        let (stop, stopped) = mpsc::channel::<()>();
        let timer = token.clone();
        std::thread::Builder::new()
            .name("wasn-deadline".into())
            .spawn(move || {
                if let Err(mpsc::RecvTimeoutError::Timeout) = stopped.recv_timeout(after) {
                    timer.cancel();
                }
            })
            .map_err(|source| StoreError::Io {
                path: "deadline timer".to_owned(),
                source,
            })?;
        Ok(Self {
            token,
            after,
            _stop: stop,
        })
    }

    /// Whether the deadline has passed (and the evaluation was cancelled).
    #[must_use]
    pub fn expired(&self) -> bool {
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

    pub(super) fn token(&self) -> CancellationToken {
        self.token.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dropped_deadline_never_cancels_and_a_passed_one_does() -> Result<(), StoreError> {
        let short = Deadline::start(Duration::from_millis(1))?;
        let long = Deadline::start(Duration::from_secs(3600))?;
        let token = long.token();
        drop(long);
        // Wait on the short one's own token rather than a clock: it is
        // cancelled by its timer, whenever the scheduler runs it.
        while !short.expired() {
            std::thread::yield_now();
        }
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
