//! Measurements behind `wasn bench` and `benches/`: the deliberation's
//! chain, and what the others share (cycles: `bench_cycle.rs`, loads:
//! `bench_load.rs`, activation passes: `bench_activation.rs`). Every figure
//! is reported as a
//! ratio to a baseline measured in the same run, because this machine is
//! noisy.

use super::bench_activation::world_graph;
use crate::algo::activation::Csr;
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
