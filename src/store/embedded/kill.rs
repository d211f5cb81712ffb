//! Kill points for the crash-consistency test (`tests/crash.rs`): the
//! places in the store's write paths between staging a write and committing
//! it, and just after the commit, where a crash is most telling.
//!
//! `WASN_TEST_KILL_AT=<point>:<n>` makes the process SIGKILL itself the
//! `n`-th time (from 1) it passes `<point>`; `WASN_TEST_KILL_AT=list`
//! prints every point it passes to standard error
//! (`wasn-kill-point <point> <n>`), for the test to choose from. Compiled
//! in every build and inert unless the variable is set: the variable is
//! read once, and an unset one costs one atomic load per write.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

/// A place in a write path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(in crate::store) enum Point {
    /// A batch of a load's quads is handed to the bulk loader (its files
    /// are being written), more are to come.
    LoadBatch,
    /// A load's quads are staged (the bulk loader's files are written),
    /// not yet committed.
    LoadStaged,
    /// A load is committed.
    LoadCommitted,
    /// A transaction (the engine's writes, an update, a merge) is staged
    /// and checked, not yet committed.
    WriteStaged,
    /// A transaction is committed.
    WriteCommitted,
}

impl Point {
    const ALL: [Self; 5] = [
        Self::LoadBatch,
        Self::LoadStaged,
        Self::LoadCommitted,
        Self::WriteStaged,
        Self::WriteCommitted,
    ];

    const fn name(self) -> &'static str {
        match self {
            Self::LoadBatch => "load-batch",
            Self::LoadStaged => "load-staged",
            Self::LoadCommitted => "load-committed",
            Self::WriteStaged => "write-staged",
            Self::WriteCommitted => "write-committed",
        }
    }
}

enum Plan {
    Inert,
    List,
    Kill(Point, u64),
}

fn plan() -> &'static Plan {
    static PLAN: OnceLock<Plan> = OnceLock::new();
    PLAN.get_or_init(|| {
        let Ok(value) = std::env::var("WASN_TEST_KILL_AT") else {
            return Plan::Inert;
        };
        if value == "list" {
            return Plan::List;
        }
        value
            .split_once(':')
            .and_then(|(name, n)| {
                let point = Point::ALL.into_iter().find(|p| p.name() == name)?;
                Some(Plan::Kill(point, n.parse().ok()?))
            })
            .unwrap_or(Plan::Inert)
    })
}

static PASSED: [AtomicU64; 5] = [const { AtomicU64::new(0) }; 5];

/// Whether a kill test runs (`WASN_TEST_KILL_AT` set): loads then stage
/// small batches, so that a small file has kill points between them.
pub(in crate::store) fn armed() -> bool {
    !matches!(plan(), Plan::Inert)
}

/// Passes `point`: dies there when the plan says so.
pub(in crate::store) fn point(point: Point) {
    let plan = plan();
    if matches!(plan, Plan::Inert) {
        return;
    }
    let n = PASSED[point as usize].fetch_add(1, Ordering::SeqCst) + 1;
    match plan {
        Plan::List => eprintln!("wasn-kill-point {} {n}", point.name()),
        Plan::Kill(at, k) if *at == point && *k == n => die(),
        _ => {}
    }
}

/// SIGKILL to this process: no destructor, no flush, as a power cut or the
/// kernel's OOM killer would stop it.
fn die() -> ! {
    #[cfg(unix)]
    // SAFETY: kill(2) on our own pid with a constant signal touches no
    // memory of ours.
    unsafe {
        libc::kill(libc::getpid(), libc::SIGKILL);
    }
    std::process::abort()
}
