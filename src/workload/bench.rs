//! Measurements behind `wasn bench` and `benches/`: loads against
//! oxigraph's own bulk loader (cycles: `bench_cycle.rs`; the activation
//! passes: `bench_activation.rs`). Every figure is reported as a
//! ratio to a baseline measured in the same run, because this machine is
//! noisy.

#[cfg(feature = "rocksdb")]
use super::WorkloadError;
use super::bench_activation::world_graph;
#[cfg(feature = "rocksdb")]
use super::world::{World, WorldParams};
use crate::algo::activation::Csr;
#[cfg(feature = "rocksdb")]
use crate::store::{LoadSource, Store};
#[cfg(feature = "rocksdb")]
use oxigraph::io::RdfFormat;
use std::time::{Duration, Instant};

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
#[cfg(feature = "rocksdb")]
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
