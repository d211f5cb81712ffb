//! `wasn bench cycle`: the first goal and the improvisation cycles on
//! on-disk stores of growing size, with what the slow cycles do (how many
//! nodes they read from the store) and, as the baselines in the same run,
//! the first goal over a snapshot of the whole wASN and the cycles without
//! reading ahead.

use super::WorkloadError;
use super::agents::EpisodeResult;
use super::detector::Perception;
use super::engine_agent::run_engine_with;
use super::env::{Dynamics, Env, EpisodeSpec};
use super::executor::Directory;
use super::stats::percentile;
use super::world::{World, WorldParams};
use crate::engine::{Config, Engine, Scope};
use crate::session::Session;
use crate::store::{LoadSource, Store};
use oxigraph::io::RdfFormat;

/// One row of the cycle table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CycleRow {
    /// Quads in the store.
    pub quads: usize,
    /// Seconds the load of the store took, its compaction included.
    pub load_s: f64,
    /// Seconds of that the compaction took (`Store::settle`, as `wasn
    /// load` ends; 0 with `--no-settle`).
    pub settle_s: f64,
    /// Cycles measured (observations; goals and outcomes apart).
    pub cycles: usize,
    /// Median cycle, milliseconds.
    pub p50_ms: f64,
    /// 99th percentile, milliseconds.
    pub p99_ms: f64,
    /// 99th percentile of the cycles that read nothing from the store.
    pub p99_cached_ms: f64,
    /// Share of cycles that read some node's neighbours.
    pub reading_share: f64,
    /// Mean nodes read by the slowest 5 % of the cycles, and by all.
    pub slow_reads: f64,
    /// Mean nodes read per cycle.
    pub mean_reads: f64,
    /// Median goal request after the first, milliseconds.
    pub goal_p50_ms: f64,
    /// The first goal of a fresh engine (bounded deliberation), ms.
    pub first_goal_ms: f64,
    /// Nodes the first goal read.
    pub first_goal_reads: usize,
    /// The same first goal over the whole-wASN snapshot (the baseline),
    /// when measured.
    pub whole_first_goal_ms: Option<f64>,
    /// p50 and p99 of the same episodes without reading ahead (the
    /// baseline), when measured.
    pub without_read_ahead: Option<(f64, f64)>,
    /// Requests with detections, and the p50 and p99 of the time the
    /// engine spent checking and grounding them, ms
    /// (`Engine::last_frame`).
    pub frames: (usize, f64, f64),
}

/// What [`cycle_row`] runs in a world of a given size.
#[derive(Debug, Clone, Copy)]
pub struct CycleSpec {
    /// Episodes (objects moved with probability 0.3, the simulator's
    /// default perception errors).
    pub episodes: usize,
    /// The world's and the episodes' seed.
    pub seed: u64,
    /// The baselines run when the store has at most this many quads.
    pub baselines_up_to: usize,
    /// Each store is compacted after its load, as `wasn load` ends by
    /// default.
    pub settle: bool,
    /// How the simulated recogniser reports what it sees.
    pub perception: Perception,
    /// With detections: each frame is filled to this many
    /// (`Env::with_frame`; 0 leaves frames as the robot sees them).
    pub frame: usize,
}

/// Loads the world of `rooms` rooms (and its classes, with detections)
/// into an on-disk store at `dir` as `wasn load` does: streamed, then
/// compacted when `spec.settle` (the default of `wasn load`). The seconds
/// of both, and of the compaction.
fn world_store(
    dir: &std::path::Path,
    rooms: usize,
    spec: &CycleSpec,
) -> Result<(World, Store, f64, f64), WorkloadError> {
    let world = World::generate(WorldParams::rooms(rooms, spec.seed));
    let source = |name: &str, turtle: String| LoadSource {
        name: name.into(),
        reader: Box::new(std::io::Cursor::new(turtle.into_bytes())),
        format: RdfFormat::Turtle,
    };
    let mut sources = vec![source("world.ttl", world.to_turtle())];
    if spec.perception == Perception::Detections {
        sources.push(source("classes.ttl", world.classes_turtle()));
    }
    let start = std::time::Instant::now();
    let store = Store::open(dir)?;
    store.load(sources)?;
    let loaded = start.elapsed().as_secs_f64();
    if spec.settle {
        store.settle()?;
    }
    let total = start.elapsed().as_secs_f64();
    Ok((world, store, total, total - loaded))
}

/// Runs the episodes of `spec` in a world of `rooms` rooms in an on-disk
/// store through the session API, writing the episode graphs back and
/// reading ahead between requests, and times each request. When the store
/// has at most `spec.baselines_up_to` quads, the baselines run on a second
/// store loaded the same way: the first goal over the whole-wASN snapshot,
/// then the same episodes without reading ahead.
///
/// # Errors
/// Store failures.
pub fn cycle_row(
    dir: &std::path::Path,
    rooms: usize,
    spec: &CycleSpec,
) -> Result<CycleRow, WorkloadError> {
    let (world, store, load_s, settle_s) = world_store(&dir.join("a"), rooms, spec)?;
    let quads = store.len()?;
    let directory = Directory::new(&world);
    let dynamics = Dynamics {
        perception: spec.perception,
        ..Dynamics::default()
    };
    let seed = spec.seed;
    let episode = |e: usize| EpisodeSpec::independent(&world, dynamics, seed ^ 0x5eed ^ e as u64);
    let run = |store: &Store, read_ahead: bool| -> Result<Vec<EpisodeResult>, WorkloadError> {
        let mut session = Session::new(Engine::new(store, Config::default())?, true)?;
        (0..spec.episodes.max(1))
            .map(|e| {
                let mut env = Env::new(&world, &episode(e), dynamics).with_frame(spec.frame);
                run_engine_with(&mut session, &directory, &mut env, read_ahead)
            })
            .collect()
    };
    let results = run(&store, true)?;
    drop(store);
    let mut row = summarise(quads, &results);
    (row.load_s, row.settle_s) = (load_s, settle_s);
    if quads <= spec.baselines_up_to {
        let (_, base, _, _) = world_store(&dir.join("b"), rooms, spec)?;
        let config = Config {
            deliberation_scope: Scope::Whole,
            ..Config::default()
        };
        let mut fresh = Session::new(Engine::new(&base, config)?, false)?;
        let mut env = Env::new(&world, &episode(0), dynamics).with_frame(spec.frame);
        let whole = run_engine_with(&mut fresh, &directory, &mut env, false)?;
        row.whole_first_goal_ms = whole.latencies_ms.first().copied();
        drop(fresh);
        let plain = summarise(quads, &run(&base, false)?);
        row.without_read_ahead = Some((plain.p50_ms, plain.p99_ms));
    }
    Ok(row)
}

/// The row of a size from its episodes: `[goal, observations…, outcome]`
/// each.
fn summarise(quads: usize, results: &[EpisodeResult]) -> CycleRow {
    let mut cycles: Vec<(f64, usize)> = Vec::new();
    let mut goals = Vec::new();
    for r in results {
        let n = r.latencies_ms.len().saturating_sub(1);
        goals.push(r.latencies_ms.first().copied().unwrap_or(0.0));
        cycles.extend((1..n).map(|i| (r.latencies_ms[i], r.reads.get(i).copied().unwrap_or(0))));
    }
    let first_goal_reads = results
        .first()
        .and_then(|r| r.reads.first().copied())
        .unwrap_or(0);
    let first_goal_ms = goals.first().copied().unwrap_or(0.0);
    let mut later_goals = goals.get(1..).unwrap_or(&[]).to_vec();
    let mut times: Vec<f64> = cycles.iter().map(|c| c.0).collect();
    let mut cached: Vec<f64> = cycles.iter().filter(|c| c.1 == 0).map(|c| c.0).collect();
    let reading = cycles.iter().filter(|c| c.1 > 0).count();
    let mean = |xs: &[(f64, usize)]| {
        if xs.is_empty() {
            0.0
        } else {
            xs.iter().map(|c| c.1 as f64).sum::<f64>() / xs.len() as f64
        }
    };
    let mut frames: Vec<f64> = results.iter().flat_map(|r| r.frames_ms.clone()).collect();
    let mut by_time = cycles.clone();
    by_time.sort_by(|a, b| b.0.total_cmp(&a.0));
    let slowest = &by_time[..by_time.len().div_ceil(20)];
    CycleRow {
        quads,
        load_s: 0.0,
        settle_s: 0.0,
        cycles: cycles.len(),
        p50_ms: percentile(&mut times, 0.5),
        p99_ms: percentile(&mut times, 0.99),
        p99_cached_ms: percentile(&mut cached, 0.99),
        reading_share: reading as f64 / cycles.len().max(1) as f64,
        slow_reads: mean(slowest),
        mean_reads: mean(&cycles),
        goal_p50_ms: percentile(&mut later_goals, 0.5),
        first_goal_ms,
        first_goal_reads,
        whole_first_goal_ms: None,
        without_read_ahead: None,
        frames: (
            frames.len(),
            percentile(&mut frames, 0.5),
            percentile(&mut frames, 0.99),
        ),
    }
}
