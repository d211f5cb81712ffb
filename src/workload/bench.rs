//! Measurements behind `wasn bench` and `benches/`: activation passes
//! against their baselines and improvisation cycles on growing stores
//! (loads against oxigraph's own bulk loader: `bench_load`). Every figure is reported as a
//! ratio to a baseline measured in the same run, because this machine is
//! noisy.

use super::WorkloadError;
use super::engine_agent::run_engine;
use super::env::{Dynamics, Env, EpisodeSpec};
use super::executor::Directory;
use super::stats::percentile;
use super::world::{World, WorldParams};
use crate::algo::activation::{self, Csr, Params, Scratch, Source};
use crate::engine::{Config, Engine};
use crate::session::Session;
use crate::store::{LoadSource, Store};
use oxigraph::io::RdfFormat;
use petgraph::graph::{Graph, NodeIndex};
use petgraph::visit::EdgeRef;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::{Duration, Instant};

/// A random directed graph with average in-degree 8: `(nodes, edges)`.
#[must_use]
pub fn random_graph(edges: usize, seed: u64) -> (usize, Vec<(u32, u32, f32)>) {
    let n = (edges / 8).max(1);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let list = (0..edges)
        .map(|_| {
            (
                rng.random_range(0..n as u32),
                rng.random_range(0..n as u32),
                rng.random_range(0.0f32..1.0),
            )
        })
        .collect();
    (n, list)
}

/// A world graph of about `edges` directed edges, in the generator's order.
#[must_use]
pub fn world_graph(edges: usize, seed: u64) -> (usize, Vec<(u32, u32, f32)>) {
    // About 50 directed edges per room.
    let rooms = (edges / 50).max(1);
    World::generate(WorldParams::rooms(rooms, seed)).graph()
}

/// Shuffles node ids: the world graph as a store snapshot with IRI-ordered
/// ids would see it.
#[must_use]
pub fn shuffled(n: usize, edges: &[(u32, u32, f32)], seed: u64) -> Vec<(u32, u32, f32)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut perm: Vec<u32> = (0..n as u32).collect();
    for i in (1..n).rev() {
        perm.swap(i, rng.random_range(0..=i));
    }
    edges
        .iter()
        .map(|&(a, b, w)| (perm[a as usize], perm[b as usize], w))
        .collect()
}

/// The straightforward petgraph implementation: a `Graph`, activation
/// pushed along each node's out-edges, wave by wave.
#[must_use]
pub fn petgraph_spread(graph: &Graph<(), f32>, sources: &[Source], params: Params) -> Vec<f32> {
    let n = graph.node_count();
    let mut output = vec![0f32; n];
    let mut act = vec![0f32; n];
    for s in sources {
        output[s.node as usize] = s.output;
    }
    for _ in 0..params.waves {
        act.iter_mut().for_each(|a| *a = 0.0);
        for v in graph.node_indices() {
            let o = output[v.index()];
            if o == 0.0 {
                continue;
            }
            for e in graph.edges(v) {
                act[e.target().index()] += e.weight() * o;
            }
        }
        for (o, a) in output.iter_mut().zip(&act) {
            *o = params.decay * a.min(1.0);
        }
        for s in sources {
            output[s.node as usize] = s.output;
        }
    }
    act
}

/// The petgraph form of an edge list.
#[must_use]
pub fn to_petgraph(n: usize, edges: &[(u32, u32, f32)]) -> Graph<(), f32> {
    let mut g = Graph::with_capacity(n, edges.len());
    for _ in 0..n {
        g.add_node(());
    }
    for &(a, b, w) in edges {
        g.add_edge(NodeIndex::new(a as usize), NodeIndex::new(b as usize), w);
    }
    g
}

/// Median of `runs` timings of `f`.
pub fn median(runs: usize, mut f: impl FnMut()) -> Duration {
    let mut times: Vec<Duration> = (0..runs.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .collect();
    times.sort();
    times[times.len() / 2]
}

/// One row of the activation table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ActivationRow {
    /// `random` or `world`.
    pub graph: &'static str,
    /// Directed edges.
    pub edges: usize,
    /// One full pass, milliseconds: gather bound, CSR on one thread, CSR on
    /// all threads, CSR after BFS reordering (world ids shuffled first),
    /// petgraph.
    pub gather_ms: f64,
    /// CSR, one thread.
    pub csr_ms: f64,
    /// CSR, rayon.
    pub csr_parallel_ms: f64,
    /// CSR with shuffled ids (the store snapshot's IRI order).
    pub csr_shuffled_ms: f64,
    /// CSR with shuffled ids, then BFS-reordered.
    pub csr_reordered_ms: f64,
    /// petgraph push, one pass.
    pub petgraph_ms: f64,
    /// 10 waves + WTA over all nodes, CSR one thread.
    pub waves10_wta_ms: f64,
}

/// The benchmark graph `graph` (`world`, else random) of about `edges`
/// edges, seed 7: the same graphs in `wasn bench` and `benches/`.
#[must_use]
pub fn bench_graph(graph: &str, edges: usize) -> (usize, Vec<(u32, u32, f32)>) {
    if graph == "world" {
        world_graph(edges, 7)
    } else {
        random_graph(edges, 7)
    }
}

/// Measures one full activation pass and a 10-wave spread with WTA.
#[must_use]
pub fn activation_row(graph: &'static str, edges: usize, runs: usize) -> ActivationRow {
    let (n, list) = bench_graph(graph, edges);
    let csr = Csr::from_edges(n, &list);
    let output: Vec<f32> = (0..n).map(|i| (i % 7) as f32 / 7.0).collect();
    let mut next = vec![0f32; n];
    let gather = median(runs, || {
        std::hint::black_box(csr.gather_bound(std::hint::black_box(&output)));
    });
    let serial = median(runs, || csr.pull(std::hint::black_box(&output), &mut next));
    let parallel = median(runs, || {
        csr.pull_parallel(std::hint::black_box(&output), &mut next)
    });
    let shuffled_list = shuffled(n, &list, 11);
    let shuffled_csr = Csr::from_edges(n, &shuffled_list);
    let csr_shuffled = median(runs, || shuffled_csr.pull(&output, &mut next));
    let reordered = shuffled_csr.permuted(&shuffled_csr.bfs_order());
    let csr_reordered = median(runs, || reordered.pull(&output, &mut next));
    let pg = to_petgraph(n, &list);
    let one = Params {
        waves: 1,
        decay: 0.7,
    };
    let sources: Vec<Source> = (0..n as u32)
        .map(|node| Source {
            node,
            output: output[node as usize],
        })
        .collect();
    let petgraph = median(runs, || {
        std::hint::black_box(petgraph_spread(&pg, &sources, one));
    });
    let mut scratch = Scratch::default();
    let ten = Params {
        waves: 10,
        decay: 0.7,
    };
    let few = [Source {
        node: 0,
        output: 1.0,
    }];
    let waves = median(runs, || {
        let a = activation::spread(&csr, &few, ten, &mut scratch);
        std::hint::black_box(crate::engine::winner(a, 0..n as u32));
    });
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    ActivationRow {
        graph,
        edges: list.len(),
        gather_ms: ms(gather),
        csr_ms: ms(serial),
        csr_parallel_ms: ms(parallel),
        csr_shuffled_ms: ms(csr_shuffled),
        csr_reordered_ms: ms(csr_reordered),
        petgraph_ms: ms(petgraph),
        waves10_wta_ms: ms(waves),
    }
}

/// Writes an edge list as text (`from to weight` per line) for the scipy
/// peer measurement in `benches/scipy_csr.py`.
///
/// # Errors
/// On IO errors.
pub fn write_edge_list(
    path: &std::path::Path,
    n: usize,
    edges: &[(u32, u32, f32)],
) -> std::io::Result<()> {
    use std::io::Write;
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "{n}")?;
    for (a, b, x) in edges {
        writeln!(w, "{a} {b} {x}")?;
    }
    w.flush()
}

/// Peak resident memory of this process so far, in MiB (Linux `VmHWM`).
#[must_use]
pub fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// One row of the cycle table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CycleRow {
    /// Quads in the store.
    pub quads: usize,
    /// Cycles measured.
    pub cycles: usize,
    /// Median cycle, milliseconds.
    pub p50_ms: f64,
    /// 99th percentile, milliseconds.
    pub p99_ms: f64,
    /// Median goal request (initial deliberation), milliseconds, once the
    /// snapshot is cached.
    pub goal_p50_ms: f64,
    /// Building the whole-wASN snapshot once, milliseconds.
    pub snapshot_ms: f64,
}

/// Runs episodes on a world of `rooms` rooms in an on-disk store, through
/// the same driver as the task benchmark on a world that does not drift
/// and a perception that does not fail, and times each observation cycle
/// (grounding, growth, activation, WTA and the write-back of the episode
/// graph).
///
/// # Errors
/// Store failures.
pub fn cycle_row(
    dir: &std::path::Path,
    rooms: usize,
    episodes: usize,
    seed: u64,
) -> Result<CycleRow, WorkloadError> {
    cycle_row_with(dir, rooms, episodes, seed, true)
}

/// [`cycle_row`], with or without writing the episode graph back.
///
/// # Errors
/// Store failures.
pub fn cycle_row_with(
    dir: &std::path::Path,
    rooms: usize,
    episodes: usize,
    seed: u64,
    write_back: bool,
) -> Result<CycleRow, WorkloadError> {
    let world = World::generate(WorldParams::rooms(rooms, seed));
    let store = Store::open(dir)?;
    store.load(vec![LoadSource {
        name: "world.ttl".into(),
        reader: Box::new(std::io::Cursor::new(world.to_turtle().into_bytes())),
        format: RdfFormat::Turtle,
    }])?;
    let quads = store.len()?;
    let engine = Engine::new(&store, Config::default())?;
    let mut session = Session::new(engine, write_back)?;
    let directory = Directory::new(&world);
    let truthful = Dynamics {
        p_move: 0.0,
        p_fp: 0.0,
        p_confuse: 0.0,
        miss: 0.0,
        budget: 10,
        ..Dynamics::default()
    };
    let (mut cycles, mut goals) = (Vec::new(), Vec::new());
    let mut snapshot_ms = 0.0;
    for e in 0..episodes.max(1) {
        let spec = EpisodeSpec::independent(&world, truthful, seed ^ 0x5eed ^ e as u64);
        let mut env = Env::new(&world, &spec, truthful);
        let r = run_engine(&mut session, &directory, &mut env)?;
        // [goal, observations…, outcome]
        let (goal, rest) = r.latencies_ms.split_first().unwrap_or((&0.0, &[]));
        if e == 0 {
            snapshot_ms = *goal;
        } else {
            goals.push(*goal);
        }
        cycles.extend_from_slice(&rest[..rest.len().saturating_sub(1)]);
    }
    Ok(CycleRow {
        quads,
        cycles: cycles.len(),
        p50_ms: percentile(&mut cycles, 0.5),
        p99_ms: percentile(&mut cycles, 0.99),
        goal_p50_ms: percentile(&mut goals, 0.5),
        snapshot_ms,
    })
}

/// One row of the chain table: the deliberation's most reliable chain as
/// the engine computes it (a copy into petgraph's CSR, Dijkstra, the chain
/// read back), and its two petgraph parts alone.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ChainRow {
    /// Directed edges.
    pub edges: usize,
    /// One chain as the engine computes it, milliseconds.
    pub chain_ms: f64,
    /// Building petgraph's `Csr` once, milliseconds.
    pub copy_build_ms: f64,
    /// One Dijkstra query on petgraph's `Csr`, milliseconds.
    pub copy_query_ms: f64,
}

/// Times chain queries between far-apart nodes of a world graph of about
/// `edges` edges, both ways.
#[must_use]
pub fn chain_row(edges: usize, runs: usize) -> ChainRow {
    let (n, list) = world_graph(edges, 7);
    let csr = Csr::from_edges(n, &list);
    let (from, to) = (0u32, (n as u32).saturating_sub(1));
    let chain = median(runs, || {
        std::hint::black_box(crate::algo::path::most_reliable_chain(
            &csr,
            &[from],
            to,
            &[],
        ));
    });
    // petgraph's CSR takes each pair once, sorted: the strongest weight,
    // as the engine's snapshot keeps it.
    let mut sorted = list.clone();
    sorted.sort_by(|x, y| (x.0, x.1).cmp(&(y.0, y.1)).then(y.2.total_cmp(&x.2)));
    sorted.dedup_by_key(|e| (e.0, e.1));
    let mut copy = None;
    let build = median(runs, || {
        copy =
            petgraph::csr::Csr::<(), f32, petgraph::Directed, u32>::from_sorted_edges(&sorted).ok();
    });
    let copy = copy.expect("the edges are sorted above");
    let query = median(runs, || {
        let cost = |e: petgraph::csr::EdgeReference<'_, f32, petgraph::Directed, u32>| {
            0.1 - f64::from(e.weight().max(0.01)).ln()
        };
        std::hint::black_box(petgraph::algo::dijkstra(&copy, from, Some(to), cost));
    });
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    ChainRow {
        edges: list.len(),
        chain_ms: ms(chain),
        copy_build_ms: ms(build),
        copy_query_ms: ms(query),
    }
}
