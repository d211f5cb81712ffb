//! `wasn bench tasks`: the grid of simulator cells (independent episodes)
//! and the persistent household, every agent on the same episodes of each
//! cell, and the summary of each agent per cell.

use super::WorkloadError;
use super::agents::{
    AgentKind, End, EpisodeResult, run_exhaustive_sweep, run_greedy, run_nearest_sweep, run_oracle,
    run_static,
};
use super::engine_agent::run_engine;
use super::env::{Dynamics, Env, EpisodeSpec};
use super::executor::Directory;
use super::household;
use super::stats::{mean, percentile, wilson};
use super::world::{World, WorldParams};
use crate::engine::Engine;
use crate::session::Session;
use crate::store::Store;
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;

/// The persistent household of a run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct HouseholdSetup {
    /// Rooms in the world.
    pub rooms: usize,
    /// Episodes in the sequence.
    pub episodes: usize,
    /// Probability that people move each object between two episodes.
    pub p_move: f64,
}

/// The grid of a run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Grid {
    /// World sizes in rooms.
    pub rooms: Vec<usize>,
    /// Move probabilities.
    pub p_move: Vec<f64>,
    /// False-positive probabilities.
    pub p_fp: Vec<f64>,
    /// Look-alike confusion probabilities, swept at the middle `p_move`
    /// and `p_fp` (the other cells use the default).
    pub p_confuse: Vec<f64>,
    /// Episodes per independent cell.
    pub episodes: usize,
    /// The persistent household.
    pub household: HouseholdSetup,
    /// Small persistent homes beside it, by rooms: worlds of their own
    /// (not the independent cells'), the household's episodes and rates.
    pub homes: Vec<usize>,
    /// Seed.
    pub seed: u64,
}

/// The headline household: 40 rooms, 200 episodes, each object moved by
/// people with probability 0.1 between two episodes.
const HOUSEHOLD: HouseholdSetup = HouseholdSetup {
    rooms: 40,
    episodes: 200,
    p_move: 0.1,
};

impl Grid {
    /// The full grid.
    #[must_use]
    pub fn full(seed: u64) -> Self {
        Self {
            rooms: vec![8, 40],
            p_move: vec![0.0, 0.3, 0.6],
            p_fp: vec![0.0, 0.1, 0.2, 0.4],
            p_confuse: vec![0.0, 0.1, 0.3],
            episodes: 60,
            household: HOUSEHOLD,
            homes: vec![6, 8, 10],
            seed,
        }
    }

    /// A run under a minute in a debug build: the household as in the full
    /// grid, fewer independent cells.
    #[must_use]
    pub fn quick(seed: u64) -> Self {
        Self {
            rooms: vec![8],
            p_move: vec![0.3],
            p_fp: vec![0.0, 0.2, 0.4],
            p_confuse: vec![0.0, 0.1, 0.3],
            episodes: 20,
            household: HOUSEHOLD,
            homes: vec![6, 8, 10],
            seed,
        }
    }

    /// Every cell: the independent grid at the default `p_confuse`, the
    /// `p_confuse` sweep, then the household.
    #[must_use]
    pub fn cells(&self) -> Vec<Cell> {
        let default_confuse = Dynamics::default().p_confuse;
        let mid_move = self.p_move[self.p_move.len() / 2];
        let mid_fp = self.p_fp[self.p_fp.len() / 2];
        let mut out = Vec::new();
        for &rooms in &self.rooms {
            let cell = |p_move, p_fp, p_confuse| Cell {
                household: false,
                rooms,
                p_move,
                p_fp,
                p_confuse,
            };
            for &p_move in &self.p_move {
                for &p_fp in &self.p_fp {
                    out.push(cell(p_move, p_fp, default_confuse));
                }
            }
            for &c in self.p_confuse.iter().filter(|&&c| c != default_confuse) {
                out.push(cell(mid_move, mid_fp, c));
            }
        }
        let home = |rooms| Cell {
            household: true,
            rooms,
            p_move: self.household.p_move,
            p_fp: Dynamics::default().p_fp,
            p_confuse: default_confuse,
        };
        out.push(home(self.household.rooms));
        out.extend(
            self.homes
                .iter()
                .filter(|&&r| r != self.household.rooms)
                .map(|&r| home(r)),
        );
        out
    }
}

/// One cell of the grid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Cell {
    /// A persistent household (else independent episodes).
    pub household: bool,
    /// Rooms in the world.
    pub rooms: usize,
    /// Move probability (per episode; in a household, between episodes).
    pub p_move: f64,
    /// False-positive probability.
    pub p_fp: f64,
    /// Look-alike confusion probability.
    pub p_confuse: f64,
}

impl Cell {
    /// A short label, also the directory name of exported worlds.
    #[must_use]
    pub fn label(&self) -> String {
        format!(
            "{}-r{}-m{}-fp{}-c{}",
            if self.household {
                "household"
            } else {
                "independent"
            },
            self.rooms,
            self.p_move,
            self.p_fp,
            self.p_confuse
        )
    }

    /// The dynamics of this cell.
    #[must_use]
    pub fn dynamics(&self, base: Dynamics) -> Dynamics {
        Dynamics {
            p_move: self.p_move,
            p_fp: self.p_fp,
            p_confuse: self.p_confuse,
            ..base
        }
    }
}

/// What a run does besides the table.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// Write every episode of every cell here as JSON.
    pub export_worlds: Option<PathBuf>,
    /// The agents to run (all when empty); the oracle, the cost
    /// reference, always runs.
    pub agents: Vec<AgentKind>,
    /// Only the persistent household, not the independent cells.
    pub household_only: bool,
    /// How the simulated recogniser reports (the engine agents').
    pub perception: super::detector::Perception,
}

/// The world and the episodes of one cell, drawn before any agent runs.
#[must_use]
pub fn episodes(cell: Cell, grid: &Grid, dynamics: Dynamics) -> (World, Vec<EpisodeSpec>) {
    // One world per size and the same episode seeds in every cell, so
    // cells differ only in their rates (common random numbers); a small
    // home is a world of its own.
    let home = cell.household && cell.rooms != grid.household.rooms;
    let seed = grid
        .seed
        .wrapping_add(cell.rooms as u64)
        .wrapping_add(if home { 0x686f_6d65 } else { 0 });
    let world = World::generate(WorldParams::rooms(cell.rooms, seed));
    let d = cell.dynamics(dynamics);
    let specs = if cell.household {
        household::sequence(&world, d, grid.household.episodes, seed)
    } else {
        (0..grid.episodes)
            .map(|e| {
                let s = seed.wrapping_mul(1_000_003).wrapping_add(e as u64);
                EpisodeSpec::independent(&world, d, s)
            })
            .collect()
    };
    (world, specs)
}

/// Runs the grid, calling `started` before each cell (for progress).
///
/// # Errors
/// Simulation or export failures.
pub fn run(
    grid: &Grid,
    dynamics: Dynamics,
    options: &Options,
    mut started: impl FnMut(&Cell, usize),
) -> Result<Vec<Summary>, WorkloadError> {
    let dynamics = Dynamics {
        perception: options.perception,
        ..dynamics
    };
    let mut all = Vec::new();
    let cells = grid.cells();
    let cells = cells
        .iter()
        .filter(|c| c.household || !options.household_only);
    for (i, cell) in cells.enumerate() {
        started(cell, i);
        let (world, specs) = episodes(*cell, grid, dynamics);
        if let Some(dir) = &options.export_worlds {
            super::export::write_cell(
                &dir.join(cell.label()),
                cell,
                &world,
                &specs,
                cell.dynamics(dynamics),
            )?;
        }
        let results = run_agents(&world, &specs, cell.dynamics(dynamics), &options.agents)?;
        all.extend(summarise(*cell, &results));
    }
    Ok(all)
}

/// Every agent (of `only`, when not empty, and the oracle) on the same
/// episodes of one world; the learning agents alone keep their store's
/// weights from one episode to the next.
///
/// # Errors
/// Store or session failures.
pub fn run_agents(
    world: &World,
    specs: &[EpisodeSpec],
    dynamics: Dynamics,
    only: &[AgentKind],
) -> Result<HashMap<AgentKind, Vec<EpisodeResult>>, WorkloadError> {
    let ttl = world.to_turtle();
    let classes = world.classes_turtle();
    let directory = Directory::new(world);
    let mut results: HashMap<AgentKind, Vec<EpisodeResult>> = HashMap::new();
    let run = |k: &AgentKind| only.is_empty() || *k == AgentKind::Oracle || only.contains(k);
    for kind in AgentKind::ALL.into_iter().filter(run) {
        let store = Store::in_memory()?;
        store.load_turtle("world.ttl", &ttl)?;
        if dynamics.perception == super::detector::Perception::Detections {
            store.load_turtle("classes.ttl", &classes)?;
        }
        let authored = store.default_graph_quads(None, None, None)?.len();
        let engine = Engine::new(&store, kind.config())?;
        let mut session = Session::new(engine, kind.learns())?;
        let list = results.entry(kind).or_default();
        // What this robot has truly seen where, over the home's episodes.
        let mut sighted: HashSet<(usize, usize)> = HashSet::new();
        for spec in specs {
            let mut env = Env::new(world, spec, dynamics);
            let before = sighted.contains(&(spec.target, spec.truth[spec.target].furniture));
            let mut result = match kind {
                AgentKind::Static => run_static(&mut env),
                AgentKind::ExhaustiveSweep => run_exhaustive_sweep(&mut env),
                AgentKind::NearestSweep => run_nearest_sweep(&mut env),
                AgentKind::Greedy => run_greedy(&mut env),
                AgentKind::Oracle => run_oracle(&mut env),
                _ => run_engine(&mut session, &directory, &mut env)?,
            };
            result.seen_there_before = before;
            sighted.extend(env.sighted.iter().copied());
            list.push(result);
        }
        if kind.learns() {
            if let Some(last) = list.last_mut() {
                let now = store.default_graph_quads(None, None, None)?.len();
                last.knowledge_quads = Some((authored, now));
            }
        }
    }
    Ok(results)
}

/// Runs every agent on one cell of `grid` and summarises.
///
/// # Errors
/// Store or session failures.
pub fn run_cell(
    cell: Cell,
    grid: &Grid,
    dynamics: Dynamics,
) -> Result<Vec<Summary>, WorkloadError> {
    let (world, specs) = episodes(cell, grid, dynamics);
    let results = run_agents(&world, &specs, cell.dynamics(dynamics), &[])?;
    Ok(summarise(cell, &results))
}

/// The aggregate of one agent in one cell.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    /// The cell.
    pub cell: Cell,
    /// The agent.
    pub agent: String,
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
    /// Mean cost over the oracle's mean cost on the same episodes.
    pub cost_ratio: f64,
    /// The same on the episodes whose target was moved.
    pub cost_ratio_moved: f64,
    /// The same on the episodes whose target was where recorded.
    pub cost_ratio_still: f64,
    /// Episodes whose target was moved.
    pub moved_episodes: usize,
    /// Episodes whose target was in another room than recorded.
    pub moved_room_episodes: usize,
    /// Of those, the ones it was found in.
    pub moved_room_found: usize,
    /// Of those, the ones whose target the agent's robot had seen at its
    /// present place in an earlier episode (persistent homes): what a
    /// learner could have known.
    pub moved_room_seen: usize,
    /// Of those, the ones it was found in.
    pub moved_room_seen_found: usize,
    /// Mean epistemic actions.
    pub epistemic: f64,
    /// Declarations with the target not in view, per episode.
    pub wrong_declarations: f64,
    /// Refused recommendations per episode.
    pub infeasible: f64,
    /// Pointless recommendations per episode.
    pub pointless: f64,
    /// Failures in which the agent acted on a report that was not true.
    pub fp_failures: usize,
    /// Decision latency p50, milliseconds (engine agents).
    pub latency_p50_ms: f64,
    /// Decision latency p99, milliseconds.
    pub latency_p99_ms: f64,
    /// Success per episode, in order (the learning curve).
    pub curve: Vec<bool>,
    /// Cost per episode, in order.
    pub cost_curve: Vec<f64>,
    /// A learning agent's knowledge base (default graph) after the run:
    /// (authored quads, quads now).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub knowledge_quads: Option<(usize, usize)>,
}

/// Summaries of every agent of one cell, in table order.
#[must_use]
pub fn summarise(cell: Cell, results: &HashMap<AgentKind, Vec<EpisodeResult>>) -> Vec<Summary> {
    let empty = Vec::new();
    let oracle = results.get(&AgentKind::Oracle).unwrap_or(&empty);
    AgentKind::ALL
        .iter()
        .filter_map(|kind| Some(summary(cell, kind.name(), results.get(kind)?, oracle)))
        .collect()
}

/// Mean cost of `rs` over the oracle's on the episodes `pick` selects.
fn ratio(
    rs: &[EpisodeResult],
    oracle: &[EpisodeResult],
    pick: impl Fn(&EpisodeResult) -> bool,
) -> f64 {
    let sel = |v: &[EpisodeResult]| mean(v.iter().filter(|r| pick(r)).map(|r| r.cost));
    let o = sel(oracle);
    if o > 0.0 { sel(rs) / o } else { 0.0 }
}

/// The summary of one agent's episodes, against the oracle's.
#[must_use]
pub fn summary(cell: Cell, agent: &str, rs: &[EpisodeResult], oracle: &[EpisodeResult]) -> Summary {
    let n = rs.len().max(1) as f64;
    let wins = rs.iter().filter(|r| r.end == End::Success).count();
    let (lo, hi) = wilson(wins, rs.len());
    let mut lat: Vec<f64> = rs
        .iter()
        .flat_map(|r| r.latencies_ms.iter().copied())
        .collect();
    let per_episode = |f: fn(&EpisodeResult) -> usize| rs.iter().map(f).sum::<usize>() as f64 / n;
    Summary {
        cell,
        agent: agent.to_owned(),
        episodes: rs.len(),
        success: wins as f64 / n,
        success_low: lo,
        success_high: hi,
        cost: mean(rs.iter().map(|r| r.cost)),
        cost_ratio: ratio(rs, oracle, |_| true),
        cost_ratio_moved: ratio(rs, oracle, |r| r.moved),
        cost_ratio_still: ratio(rs, oracle, |r| !r.moved),
        moved_episodes: rs.iter().filter(|r| r.moved).count(),
        moved_room_episodes: rs.iter().filter(|r| r.moved_room).count(),
        moved_room_found: rs
            .iter()
            .filter(|r| r.moved_room && r.end == End::Success)
            .count(),
        moved_room_seen: rs
            .iter()
            .filter(|r| r.moved_room && r.seen_there_before)
            .count(),
        moved_room_seen_found: rs
            .iter()
            .filter(|r| r.moved_room && r.seen_there_before && r.end == End::Success)
            .count(),
        epistemic: per_episode(|r| r.epistemic),
        wrong_declarations: per_episode(|r| usize::from(r.end == End::WrongDeclaration)),
        infeasible: per_episode(|r| r.infeasible),
        pointless: per_episode(|r| r.pointless),
        fp_failures: rs
            .iter()
            .filter(|r| r.end != End::Success && r.acted_on_spurious)
            .count(),
        latency_p50_ms: percentile(&mut lat, 0.5),
        latency_p99_ms: percentile(&mut lat, 0.99),
        curve: rs.iter().map(|r| r.end == End::Success).collect(),
        cost_curve: rs.iter().map(|r| r.cost).collect(),
        knowledge_quads: rs.last().and_then(|r| r.knowledge_quads),
    }
}
