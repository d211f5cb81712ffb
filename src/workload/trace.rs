//! `wasn bench tasks --trace-episode N`: one simulated episode of
//! the default engine agent, run as the benchmark runs it and then drawn
//! step by step with [`crate::explain`], so a failure can be looked at.
//!
//! The engine agent answers through the session only and keeps no
//! responses, so the episode is run in a session that logs its requests
//! (as a robot's would be), and the log is replayed on a fresh copy of the
//! world's KB: the default agent learns nothing between episodes, so the
//! replay sees the weights the benchmark's episode saw. Behind the
//! `workload` and `explain` features.

use super::WorkloadError;
use super::agents::{AgentKind, EpisodeResult};
use super::engine_agent::run_engine;
use super::env::{Dynamics, Env};
use super::executor::Directory;
use super::tasks::{Cell, Grid, episodes};
use crate::engine::Engine;
use crate::explain::{self, ExplainError, Trace};
use crate::session::Session;
use crate::store::Store;

/// Errors of a traced episode.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TraceError {
    /// The simulation failed.
    #[error(transparent)]
    Workload(#[from] WorkloadError),
    /// The replay failed.
    #[error(transparent)]
    Explain(#[from] ExplainError),
    /// No cell of the grid has that label.
    #[error("no cell {0:?} in the grid; its cells: {1}")]
    UnknownCell(String, String),
    /// The cell has fewer episodes.
    #[error("episode {0} asked for, the cell has {1} (0-based)")]
    NoEpisode(usize, usize),
}

impl From<crate::store::StoreError> for TraceError {
    fn from(e: crate::store::StoreError) -> Self {
        Self::Workload(e.into())
    }
}

/// The agent traced: the engine's default (robot policy, dummy nodes).
pub const AGENT: AgentKind = AgentKind::Dummy;

/// Runs episode `n` (0-based) of the cell labelled `cell` (the grid's first
/// cell when none) for the default engine agent, and replays it step by
/// step; the cell, the simulator's verdict and the trace.
///
/// # Errors
/// An unknown cell or episode; simulation or store failures.
pub fn trace_episode(
    grid: &Grid,
    dynamics: Dynamics,
    cell: Option<&str>,
    n: usize,
) -> Result<(Cell, EpisodeResult, Trace), TraceError> {
    let cells = grid.cells();
    let chosen = match cell {
        None => cells.first().copied(),
        Some(label) => cells.iter().copied().find(|c| c.label() == label),
    };
    let Some(chosen) = chosen else {
        let labels: Vec<String> = cells.iter().map(Cell::label).collect();
        return Err(TraceError::UnknownCell(
            cell.unwrap_or_default().to_owned(),
            labels.join(", "),
        ));
    };
    let (world, specs) = episodes(chosen, grid, dynamics);
    let spec = specs.get(n).ok_or(TraceError::NoEpisode(n, specs.len()))?;
    let ttl = world.to_turtle();
    let fresh = || -> Result<Store, TraceError> {
        let store = Store::in_memory()?;
        store.load_turtle("world.ttl", &ttl)?;
        Ok(store)
    };
    let run_store = fresh()?;
    let mut session = Session::new(
        Engine::new(&run_store, AGENT.config()).map_err(WorkloadError::from)?,
        true,
    )
    .map_err(WorkloadError::from)?;
    let mut env = Env::new(&world, spec, chosen.dynamics(dynamics));
    let result = run_engine(&mut session, &Directory::new(&world), &mut env)?;
    drop(session);
    let recorded = run_store.episodes()?;
    let iri = recorded
        .first()
        .ok_or(ExplainError::Empty(chosen.label()))?;
    let detail = run_store.episode_detail(&oxigraph::model::NamedNode::new_unchecked(&iri.iri))?;
    let mut trace = explain::replay_log(&fresh()?, AGENT.config(), &detail)?;
    trace.title = format!("{} episode {n} ({})", chosen.label(), AGENT.name());
    trace.notes.insert(
        0,
        format!(
            "the simulator's verdict: {:?}, cost {:.1}, {} action(s), target moved: {}",
            result.end, result.cost, result.steps, result.moved
        ),
    );
    Ok((chosen, result, trace))
}
