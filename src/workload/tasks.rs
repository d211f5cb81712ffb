//! `wasn bench tasks`: the grid of simulator cells, every agent on the same
//! episodes of each cell, and the summary of each agent per cell.

use super::WorkloadError;
use super::agents::{AgentKind, End, EpisodeResult, run_engine, run_oracle, run_static, run_sweep};
use super::env::{Dynamics, Env};
use super::stats::{mean, percentile, wilson};
use super::world::{World, WorldParams};
use crate::engine::{Config, Engine};
use crate::session::Session;
use crate::store::Store;
use std::collections::HashMap;

/// The grid of a run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Grid {
    /// World sizes in rooms.
    pub rooms: Vec<usize>,
    /// Move probabilities.
    pub p_move: Vec<f64>,
    /// False-positive probabilities.
    pub p_fp: Vec<f64>,
    /// Episodes per cell.
    pub episodes: usize,
    /// Seed.
    pub seed: u64,
}

impl Grid {
    /// The full grid.
    #[must_use]
    pub fn full(seed: u64) -> Self {
        Self {
            rooms: vec![8, 40],
            p_move: vec![0.0, 0.3, 0.6],
            p_fp: vec![0.0, 0.1, 0.2, 0.4],
            episodes: 60,
            seed,
        }
    }

    /// A run under a minute.
    #[must_use]
    pub fn quick(seed: u64) -> Self {
        Self {
            rooms: vec![8],
            p_move: vec![0.3],
            p_fp: vec![0.0, 0.2, 0.4],
            episodes: 20,
            seed,
        }
    }

    /// Every cell.
    #[must_use]
    pub fn cells(&self) -> Vec<Cell> {
        let mut out = Vec::new();
        for &rooms in &self.rooms {
            for &p_move in &self.p_move {
                for &p_fp in &self.p_fp {
                    out.push(Cell {
                        rooms,
                        p_move,
                        p_fp,
                    });
                }
            }
        }
        out
    }
}

/// Runs the grid, calling `started` before each cell (for progress).
///
/// # Errors
/// Simulation failures.
pub fn run(
    grid: &Grid,
    dynamics: Dynamics,
    mut started: impl FnMut(&Cell, usize),
) -> Result<Vec<Summary>, WorkloadError> {
    let cells = grid.cells();
    let mut all = Vec::new();
    for (i, cell) in cells.iter().enumerate() {
        started(cell, i);
        // One world per size and the same episode seeds in every cell, so
        // cells differ only in their rates (common random numbers).
        all.extend(run_cell(
            *cell,
            grid.episodes,
            grid.seed.wrapping_add(cell.rooms as u64),
            dynamics,
        )?);
    }
    Ok(all)
}

/// One cell of the grid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Cell {
    /// Rooms in the world.
    pub rooms: usize,
    /// Move probability.
    pub p_move: f64,
    /// False-positive probability.
    pub p_fp: f64,
}

/// The aggregate of one agent in one cell.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    /// The cell.
    pub cell: Cell,
    /// The agent.
    pub agent: &'static str,
    /// Episodes.
    pub episodes: usize,
    /// Success rate.
    pub success: f64,
    /// Wilson 95 % interval, low end.
    pub success_low: f64,
    /// Wilson 95 % interval, high end.
    pub success_high: f64,
    /// Mean cost.
    pub cost: f64,
    /// Mean cost over the oracle's mean cost in the same cell.
    pub cost_ratio: f64,
    /// Mean epistemic actions.
    pub epistemic: f64,
    /// Failures in which the agent acted on a spurious detection.
    pub fp_failures: usize,
    /// Decision latency p50, milliseconds (engine agents).
    pub latency_p50_ms: f64,
    /// Decision latency p99, milliseconds.
    pub latency_p99_ms: f64,
    /// Success per episode index (the learning curve).
    pub curve: Vec<bool>,
}

/// Every agent's episodes on one cell: `episodes` episodes on one world,
/// the same episodes (seeds) for every agent.
///
/// # Errors
/// Store or session failures.
pub fn run_agents(
    cell: Cell,
    episodes: usize,
    seed: u64,
    dynamics: Dynamics,
) -> Result<HashMap<AgentKind, Vec<EpisodeResult>>, WorkloadError> {
    let world = World::generate(WorldParams::rooms(cell.rooms, seed));
    let ttl = world.to_turtle();
    let dynamics = Dynamics {
        p_move: cell.p_move,
        p_fp: cell.p_fp,
        ..dynamics
    };
    let recorded: Vec<usize> = world.objects.iter().map(|o| o.furniture).collect();
    let mut results: HashMap<AgentKind, Vec<EpisodeResult>> = HashMap::new();
    for kind in AgentKind::ALL {
        let store = Store::in_memory()?;
        store.load_turtle("world.ttl", &ttl)?;
        let config = Config {
            dummies: kind != AgentKind::NoDummy,
            ..Config::default()
        };
        let engine = Engine::new(&store, config)?;
        // Only the learning agent keeps what it learns.
        let learns = kind == AgentKind::Learning;
        let mut session = Session::new(engine, learns)?;
        // Every agent meets the same episodes (same seeds); the learning
        // agent alone keeps its weights from one episode to the next.
        let list = results.entry(kind).or_default();
        for e in 0..episodes {
            let episode_seed = seed.wrapping_mul(1_000_003).wrapping_add(e as u64);
            let mut env = Env::new(&world, &recorded, dynamics, episode_seed);
            let r = match kind {
                AgentKind::Static => run_static(&mut env),
                AgentKind::Sweep => {
                    // The sweep is the success ceiling: no step budget.
                    env.dynamics.budget = usize::MAX;
                    run_sweep(&mut env)
                }
                AgentKind::Oracle => run_oracle(&mut env),
                _ => run_engine(&mut session, &mut env)?,
            };
            list.push(r);
        }
    }
    Ok(results)
}

/// Runs every agent on one cell and summarises.
///
/// # Errors
/// Store or session failures.
pub fn run_cell(
    cell: Cell,
    episodes: usize,
    seed: u64,
    dynamics: Dynamics,
) -> Result<Vec<Summary>, WorkloadError> {
    let results = run_agents(cell, episodes, seed, dynamics)?;
    let oracle_cost = mean(results[&AgentKind::Oracle].iter().map(|r| r.cost));
    Ok(AgentKind::ALL
        .iter()
        .map(|kind| {
            let rs = &results[kind];
            let wins = rs.iter().filter(|r| r.end == End::Success).count();
            let (lo, hi) = wilson(wins, rs.len());
            let cost = mean(rs.iter().map(|r| r.cost));
            let mut lat: Vec<f64> = rs
                .iter()
                .flat_map(|r| r.latencies_ms.iter().copied())
                .collect();
            Summary {
                cell,
                agent: kind.name(),
                episodes: rs.len(),
                success: wins as f64 / rs.len().max(1) as f64,
                success_low: lo,
                success_high: hi,
                cost,
                cost_ratio: if oracle_cost > 0.0 {
                    cost / oracle_cost
                } else {
                    0.0
                },
                epistemic: mean(rs.iter().map(|r| r.epistemic as f64)),
                fp_failures: rs
                    .iter()
                    .filter(|r| r.end != End::Success && r.acted_on_spurious)
                    .count(),
                latency_p50_ms: percentile(&mut lat, 0.5),
                latency_p99_ms: percentile(&mut lat, 0.99),
                curve: rs.iter().map(|r| r.end == End::Success).collect(),
            }
        })
        .collect())
}
