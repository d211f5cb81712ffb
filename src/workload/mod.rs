//! Workloads: the seeded household generator, the incomplete-knowledge
//! simulator and its agents, the task benchmark grid and its reports, and
//! the measurements behind `wasn bench`. Behind the `workload` cargo
//! feature, so a program using wasn as a library does not compile them.
//!
//! Architecture invariant: engine agents reach the engine through the
//! session protocol only, as a robot would; everything is seeded, so the
//! same seed gives the same table (latencies aside).

pub mod activation_order;
pub mod agents;
pub mod beliefs;
pub mod bench;
pub mod bench_activation;
pub mod bench_activation_graphs;
pub mod bench_activation_peer;
#[cfg(feature = "rocksdb")]
pub mod bench_cycle;
#[cfg(feature = "rocksdb")]
pub mod bench_load;
pub mod detector;
mod drift;
pub mod engine_agent;
pub mod env;
pub mod executor;
pub mod export;
pub mod fleet;
pub mod household;
pub mod plot;
pub mod report;
pub mod stats;
pub mod tasks;
pub mod tools;
#[cfg(feature = "explain")]
pub mod trace;
pub mod world;

use crate::engine::EngineError;
use crate::session::SessionError;
use crate::store::StoreError;

/// Errors of a workload run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WorkloadError {
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The engine refused (a bug: workloads send known IRIs only).
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// A session request was refused.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The engine broke the protocol.
    #[error("protocol violation: {0}")]
    Protocol(&'static str),
    /// Writing results failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// Writing JSON results failed.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// The oxigraph bulk loader, the load benchmark's baseline, failed.
    #[error("the oxigraph baseline failed: {0}")]
    Baseline(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// An outside agent's summary file is malformed.
    #[error("{}:{line}: {message}", path.display())]
    Peer {
        /// The file.
        path: std::path::PathBuf,
        /// The 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Drawing a plot failed.
    #[error("plotting failed: {0}")]
    Plot(#[source] Box<dyn std::error::Error + Send + Sync>),
}
