//! Measurements behind `wasn bench` and `benches/`: activation passes
//! against their baselines and loads against oxigraph's own bulk loader
//! (cycles: `bench_cycle.rs`). Every figure is reported as a
//! ratio to a baseline measured in the same run, because this machine is
//! noisy.

use super::WorkloadError;
use super::world::{World, WorldParams};
use crate::algo::activation::{self, Csr, Params, Scratch, Source};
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

/// One row of the load table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LoadRow {
    /// Quads in the file.
    pub quads: usize,
    /// `wasn load` (validation, atomic bulk load), seconds.
    pub wasn_s: f64,
    /// oxigraph's bulk loader on the same file, seconds.
    pub oxigraph_s: f64,
    /// Throughput ratio wasn / oxigraph (1.0 = as fast).
    pub ratio: f64,
}

/// Loads the same generated Turtle file with `wasn load` and with
/// oxigraph's bulk loader, each into a fresh on-disk store.
///
/// # Errors
/// Store or IO failures.
pub fn load_row(dir: &std::path::Path, rooms: usize) -> Result<LoadRow, WorkloadError> {
    let file = dir.join("world.ttl");
    std::fs::write(
        &file,
        World::generate(WorldParams::rooms(rooms, 3)).to_turtle(),
    )?;
    let t = Instant::now();
    let ours = Store::open(dir.join("wasn"))?;
    let report = ours.load(vec![LoadSource {
        name: file.display().to_string(),
        reader: Box::new(std::io::BufReader::new(std::fs::File::open(&file)?)),
        format: RdfFormat::Turtle,
    }])?;
    let wasn_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let baseline = |e: Box<dyn std::error::Error + Send + Sync>| WorkloadError::Baseline(e);
    let theirs =
        oxigraph::store::Store::open(dir.join("oxigraph")).map_err(|e| baseline(e.into()))?;
    let mut loader = theirs.bulk_loader();
    loader
        .load_from_reader(
            oxigraph::io::RdfParser::from_format(RdfFormat::Turtle),
            std::io::BufReader::new(std::fs::File::open(&file)?),
        )
        .map_err(|e| baseline(e.into()))?;
    loader.commit().map_err(|e| baseline(e.into()))?;
    let oxigraph_s = t.elapsed().as_secs_f64();
    Ok(LoadRow {
        quads: report.quads,
        wasn_s,
        oxigraph_s,
        ratio: oxigraph_s / wasn_s,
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
