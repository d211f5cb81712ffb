//! Measurements behind `wasn bench activation` and `benches/activation*.rs`
//!: one pass of eq. (9) in every layout and node order this crate
//! has, against the gather and streaming floors and the peers (petgraph,
//! and scipy.sparse in the same run). Every figure is a median measured in
//! the same process as its baselines, because this machine is noisy.

use super::bench::median;
pub use super::bench_activation_graphs::{
    bench_graph, bench_output, petgraph_spread, random_graph, shuffled, to_petgraph, world_graph,
    write_edge_list, write_edge_list_binary,
};
use crate::algo::activation::{self, Csr, Params, Scratch, Source};
use crate::algo::activation_packed::{PANEL, PackedCsr};
use crate::algo::activation_sliced::SlicedCsr;
use crate::workload::activation_order::{NodeOrder, slice_order, sorted_rows, then};
use std::path::PathBuf;
use std::time::Duration;

/// One node order's timings, all on the same graph.
#[derive(Debug, Clone, serde::Serialize)]
pub struct OrderTiming {
    /// [`NodeOrder::name`], or `shuffled` (the store snapshot's IRI order).
    pub order: &'static str,
    /// CSR with each row's sources as given, one thread, ms.
    pub csr_ms: f64,
    /// CSR with sources sorted within each row, ms.
    pub csr_sorted_ms: f64,
    /// The sliced form of the sorted CSR (in slice order), ms.
    pub sliced_ms: f64,
    /// The packed form of the same graph, one panel, ms.
    pub packed_ms: f64,
    /// The packed form in panels of [`PANEL`] sources, ms.
    pub panels_ms: f64,
    /// Scalar gather floor on the sorted CSR, ms.
    pub gather_ms: f64,
    /// 8-wide gather floor on the sliced form, ms.
    pub sliced_gather_ms: f64,
    /// 8-wide gather floor on the packed form, ms.
    pub packed_gather_ms: f64,
    /// Slots of the sliced form over edges (1.0 = no padding).
    pub fill: f64,
    /// Share of the packed form's slices stored with `u16` sources.
    pub u16_share: f64,
    /// Bytes per edge of the packed form (its arrays only).
    pub packed_bytes_per_edge: f64,
}

/// One row of the activation table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ActivationRow {
    /// `random` or `world`.
    pub graph: &'static str,
    /// Nodes.
    pub nodes: usize,
    /// Directed edges.
    pub edges: usize,
    /// Per node order, [`OrderTiming`].
    pub orders: Vec<OrderTiming>,
    /// The order whose packed pass was fastest (followed by the slice
    /// order).
    pub best_order: &'static str,
    /// The gather floor: the fastest of the gather-only loops (scalar on
    /// sorted rows, 8-wide on the sliced form), on the best order in the
    /// final rounds or on any order in the survey, ms.
    pub gather_bound_ms: f64,
    /// Bytes a pass on the best layout must move, per edge: its arrays,
    /// the output read once and `next` written once.
    pub bytes_per_edge: f64,
    /// Sequential read bandwidth measured in this run on a buffer of that
    /// size, GB/s.
    pub bandwidth_gbs: f64,
    /// `bytes_per_edge · edges / bandwidth`, ms: the physical floor.
    pub stream_bound_ms: f64,
    /// The baseline: [`Csr::pull`] on the given order, as the engine runs.
    pub csr_ms: f64,
    /// The packed pass on the best order, ms: the fastest layout.
    pub best_ms: f64,
    /// The sliced pass on the best order, ms.
    pub sliced_ms: f64,
    /// The kernel chosen by measurement on this CPU (`sliced` or `packed`,
    /// the faster in more of the final rounds), which the scipy ratios
    /// compare with.
    pub kernel: &'static str,
    /// The chosen kernel's pass, ms.
    pub chosen_ms: f64,
    /// The packed pass storing around the caches
    /// ([`PackedCsr::pull_stores`]), ms.
    pub streaming_ms: f64,
    /// The best order's packed form: share of `u16` slices.
    pub u16_share: f64,
    /// The best order's packed form stores `u8` weight codes.
    pub coded: bool,
    /// The best packed form's panels.
    pub panels: usize,
    /// [`Csr::pull_parallel`] on the given order, ms.
    pub csr_parallel_ms: f64,
    /// petgraph push, one pass, ms.
    pub petgraph_ms: f64,
    /// 10 waves + WTA over all nodes, CSR, given order, ms.
    pub waves10_wta_ms: f64,
    /// scipy.sparse on the given order's edge list, when run, ms.
    pub scipy_ms: Option<f64>,
    /// scipy.sparse on the best order's edge list, when run, ms.
    pub scipy_best_order_ms: Option<f64>,
    /// The median over the rounds of scipy's time on the given list over
    /// the chosen kernel's pass in the same round.
    pub scipy_ratio: Option<f64>,
    /// The same with scipy on the best order's list.
    pub scipy_best_order_ratio: Option<f64>,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Times every layout on one ordering of the graph; the sliced and packed
/// forms on it renumbered by [`slice_order`], which is returned.
fn order_timing(
    order: &'static str,
    csr: &Csr,
    sigma: usize,
    runs: usize,
) -> (OrderTiming, Vec<u32>) {
    let n = csr.node_count();
    let output = bench_output(n);
    let mut next = vec![0f32; n];
    let bb = std::hint::black_box::<&[f32]>;
    let csr_ms = ms(median(runs, || csr.pull(bb(&output), &mut next)));
    let sorted = sorted_rows(csr);
    let csr_sorted_ms = ms(median(runs, || sorted.pull(bb(&output), &mut next)));
    let gather_ms = ms(median(runs, || {
        std::hint::black_box(sorted.gather_bound(bb(&output)));
    }));
    drop(sorted);
    let slices = slice_order(csr, sigma);
    let sorted = sorted_rows(&csr.permuted(&slices));
    let sliced = SlicedCsr::from_csr(&sorted, sigma);
    let sliced_ms = ms(median(runs, || sliced.pull(bb(&output), &mut next)));
    let sliced_gather_ms = ms(median(runs, || {
        std::hint::black_box(sliced.gather_bound(bb(&output)));
    }));
    let fill = sliced.slot_count() as f64 / csr.edge_count().max(1) as f64;
    drop(sliced);
    let panels = PackedCsr::with_panel(&sorted, PANEL);
    let panels_ms = ms(median(runs, || panels.pull(bb(&output), &mut next)));
    drop(panels);
    let packed = PackedCsr::with_panel(&sorted, usize::MAX);
    drop(sorted);
    let packed_ms = ms(median(runs, || packed.pull(bb(&output), &mut next)));
    let packed_gather_ms = ms(median(runs, || {
        std::hint::black_box(packed.gather_bound(bb(&output)));
    }));
    let timing = OrderTiming {
        order,
        csr_ms,
        csr_sorted_ms,
        sliced_ms,
        packed_ms,
        panels_ms,
        gather_ms,
        sliced_gather_ms,
        packed_gather_ms,
        fill,
        u16_share: packed.narrow_share(),
        packed_bytes_per_edge: packed.bytes() as f64 / csr.edge_count().max(1) as f64,
    };
    (timing, slices)
}

/// Median time of a sequential read of `bytes` bytes, and its rate in GB/s.
#[must_use]
pub fn stream_read(bytes: usize, runs: usize) -> (Duration, f64) {
    // Sixteen independent sums, so that the adds vectorise and never wait
    // on each other: the loop is bound by the loads alone.
    const WIDTH: usize = 16;
    let words = vec![1u64; bytes.div_ceil(8 * WIDTH).max(1) * WIDTH];
    let t = median(runs, || {
        let mut acc = [0u64; WIDTH];
        for chunk in std::hint::black_box(&words).chunks_exact(WIDTH) {
            for (a, &b) in acc.iter_mut().zip(chunk) {
                *a = a.wrapping_add(b);
            }
        }
        std::hint::black_box(acc);
    });
    (t, (words.len() * 8) as f64 / t.as_secs_f64() / 1e9)
}

/// Options of [`activation_row`].
#[derive(Debug, Clone, Default)]
pub struct RowOptions {
    /// Runs per median.
    pub runs: usize,
    /// The sliced form's sorting window.
    pub sigma: usize,
    /// Where to write the given and best-order edge lists for scipy.
    pub edge_lists: Option<PathBuf>,
    /// The graphs to run (`random`, `world`); empty: both.
    pub graphs: Vec<String>,
}

/// What the final, interleaved rounds time: the baseline, the best order's
/// layouts and floors.
pub struct Contenders {
    csr: Csr,
    sorted: Csr,
    sliced: SlicedCsr,
    packed: PackedCsr,
    /// The edge lists written for scipy: given order, best order.
    pub files: Vec<PathBuf>,
}

/// Surveys one graph: every order and layout once (a median of
/// `options.runs` each), the peers in this process, and the edge lists for
/// scipy when asked. The figures the summary
/// compares come from [`final_rounds`] on the returned contenders.
///
/// # Errors
/// When an edge list cannot be written.
pub fn activation_row(
    graph: &'static str,
    edges: usize,
    options: &RowOptions,
) -> std::io::Result<(ActivationRow, Contenders)> {
    let runs = options.runs;
    let (n, list) = bench_graph(graph, edges);
    let csr = Csr::from_edges(n, &list);
    let mut row = baseline_row(graph, n, &list, &csr, runs);
    // (time, name, order, panel width) of each order's faster packed pass.
    let mut candidates: Vec<(f64, &'static str, Vec<u32>, usize)> = Vec::new();
    let mut variants: Vec<(&'static str, Option<Vec<u32>>)> = NodeOrder::ALL
        .iter()
        .map(|o| (o.name(), Some(o.order(&csr))))
        .collect();
    variants.push(("shuffled", None));
    for (name, order) in variants {
        let permuted = match &order {
            Some(o) => csr.permuted(o),
            None => Csr::from_edges(n, &shuffled(n, &list, 11)),
        };
        let (timing, slices) = order_timing(name, &permuted, options.sigma, runs);
        drop(permuted);
        let fastest = timing.packed_ms.min(timing.panels_ms);
        if let Some(o) = order {
            let width = if timing.panels_ms < timing.packed_ms {
                PANEL
            } else {
                usize::MAX
            };
            candidates.push((fastest, name, then(&o, &slices), width));
        }
        row.orders.push(timing);
    }
    let (name, order, width) = playoff(&csr, candidates, runs);
    row.best_order = name;
    let sorted = sorted_rows(&csr.permuted(&order));
    let mut files = Vec::new();
    if let Some(dir) = &options.edge_lists {
        std::fs::create_dir_all(dir)?;
        let given = dir.join(format!("{graph}-{edges}-given.bin"));
        write_edge_list_binary(&given, n, &list)?;
        let best_file = dir.join(format!("{graph}-{edges}-best.bin"));
        write_edge_list_binary(&best_file, n, &relabelled(&list, &order))?;
        files = vec![given, best_file];
    }
    let packed = PackedCsr::with_panel(&sorted, width);
    (row.u16_share, row.coded) = (packed.narrow_share(), packed.coded());
    row.panels = packed.panel_count();
    let contenders = Contenders {
        sliced: SlicedCsr::from_csr(&sorted, options.sigma),
        packed,
        csr,
        sorted,
        files,
    };
    Ok((row, contenders))
}

/// The median over `rounds` of each contender's median of `runs`, the
/// contenders (and scipy, through `scipy(k)` for edge list `k`) taking
/// turns within every round, so that a change in the machine's load
/// reaches all of them alike. Fills the row's summary figures.
///
/// # Errors
/// When scipy fails.
pub fn final_rounds(
    row: &mut ActivationRow,
    c: &Contenders,
    rounds: usize,
    runs: usize,
    mut scipy: Option<&mut dyn FnMut(usize) -> std::io::Result<f64>>,
) -> std::io::Result<()> {
    let n = c.csr.node_count();
    let output = bench_output(n);
    let mut next = vec![0f32; n];
    let bb = std::hint::black_box::<&[f32]>;
    let bytes = c.packed.bytes() + 8 * n;
    // [csr, sliced, scalar gather, 8-wide gather, stream, scipy given,
    //  scipy best, packed, packed gather, packed streaming]
    let mut t: [Vec<f64>; 10] = Default::default();
    for _ in 0..rounds.max(1) {
        t[0].push(ms(median(runs, || c.csr.pull(bb(&output), &mut next))));
        t[1].push(ms(median(runs, || c.sliced.pull(bb(&output), &mut next))));
        t[2].push(ms(median(runs, || {
            std::hint::black_box(c.sorted.gather_bound(bb(&output)));
        })));
        t[3].push(ms(median(runs, || {
            std::hint::black_box(c.sliced.gather_bound(bb(&output)));
        })));
        t[4].push(ms(stream_read(bytes, runs).0));
        t[7].push(ms(median(runs, || c.packed.pull(bb(&output), &mut next))));
        t[8].push(ms(median(runs, || {
            std::hint::black_box(c.packed.gather_bound(bb(&output)));
        })));
        t[9].push(ms(median(runs, || {
            c.packed.pull_stores(bb(&output), &mut next, true);
        })));
        if let Some(f) = scipy.as_mut() {
            t[5].push(f(0)?);
            t[6].push(f(1)?);
        }
    }
    let mid = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied()
    };
    // The kernel chosen by measurement on this CPU (crate::kernels):
    // of the two layouts of the best order, the one faster in more rounds.
    let sliced_wins = t[1].iter().zip(&t[7]).filter(|(s, p)| s < p).count();
    let chosen = if 2 * sliced_wins > t[1].len() { 1 } else { 7 };
    row.kernel = if chosen == 1 { "sliced" } else { "packed" };
    // Each round's scipy over the same round's chosen pass: a change in
    // the machine's load between rounds cancels out.
    let per_round = |k: usize| {
        let mut r: Vec<f64> = t[k].iter().zip(&t[chosen]).map(|(s, p)| s / p).collect();
        mid(&mut r)
    };
    row.scipy_ratio = per_round(5);
    row.scipy_best_order_ratio = per_round(6);
    let [
        csr,
        sliced,
        gather,
        gather8,
        stream,
        scipy_given,
        scipy_best,
        packed,
        gather_packed,
        streaming,
    ] = &mut t;
    row.streaming_ms = mid(streaming).unwrap_or(f64::NAN);
    row.csr_ms = mid(csr).unwrap_or(f64::NAN);
    row.sliced_ms = mid(sliced).unwrap_or(f64::NAN);
    row.best_ms = mid(packed).unwrap_or(f64::NAN);
    row.chosen_ms = if chosen == 1 {
        row.sliced_ms
    } else {
        row.best_ms
    };
    // A floor is the fastest the gather-only loops ever ran on this graph:
    // on the best order in these rounds, or on any order in the survey.
    row.gather_bound_ms = row
        .orders
        .iter()
        .flat_map(|o| [o.gather_ms, o.sliced_gather_ms, o.packed_gather_ms])
        .chain(mid(gather))
        .chain(mid(gather8))
        .chain(mid(gather_packed))
        .fold(f64::INFINITY, f64::min);
    row.stream_bound_ms = mid(stream).unwrap_or(f64::NAN);
    row.bytes_per_edge = bytes as f64 / c.csr.edge_count().max(1) as f64;
    row.bandwidth_gbs = bytes as f64 / row.stream_bound_ms / 1e6;
    row.scipy_ms = mid(scipy_given);
    row.scipy_best_order_ms = mid(scipy_best);
    Ok(())
}

/// The survey's two fastest packed passes timed in turns (five rounds of
/// a third of `runs`): one median of the survey is too noisy on this
/// machine to pick the order by. Returns the faster's name, order and
/// panel width.
fn playoff(
    csr: &Csr,
    mut candidates: Vec<(f64, &'static str, Vec<u32>, usize)>,
    runs: usize,
) -> (&'static str, Vec<u32>, usize) {
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
    candidates.truncate(2);
    let packed: Vec<PackedCsr> = candidates
        .iter()
        .map(|(_, _, order, width)| {
            PackedCsr::with_panel(&sorted_rows(&csr.permuted(order)), *width)
        })
        .collect();
    let output = bench_output(csr.node_count());
    let mut next = vec![0f32; csr.node_count()];
    let mut times = vec![Vec::new(); packed.len()];
    for _ in 0..5 {
        for (p, t) in packed.iter().zip(&mut times) {
            let bb = std::hint::black_box::<&[f32]>;
            t.push(ms(median(runs.div_ceil(3), || {
                p.pull(bb(&output), &mut next)
            })));
        }
    }
    let mid = |t: &mut Vec<f64>| {
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    };
    let medians: Vec<f64> = times.iter_mut().map(mid).collect();
    let k = usize::from(medians.len() > 1 && medians[1] < medians[0]);
    let (_, name, order, width) = candidates.swap_remove(k);
    (name, order, width)
}

/// `edges` with node `order[new]` renamed `new`.
fn relabelled(edges: &[(u32, u32, f32)], order: &[u32]) -> Vec<(u32, u32, f32)> {
    let mut new_id = vec![0u32; order.len()];
    for (new, &old) in order.iter().enumerate() {
        new_id[old as usize] = new as u32;
    }
    edges
        .iter()
        .map(|&(a, b, w)| (new_id[a as usize], new_id[b as usize], w))
        .collect()
}

/// The row's baselines on the given order: CSR, rayon, petgraph, waves.
fn baseline_row(
    graph: &'static str,
    n: usize,
    list: &[(u32, u32, f32)],
    csr: &Csr,
    runs: usize,
) -> ActivationRow {
    let output = bench_output(n);
    let mut next = vec![0f32; n];
    let bb = std::hint::black_box::<&[f32]>;
    let csr_ms = ms(median(runs, || csr.pull(bb(&output), &mut next)));
    let csr_parallel_ms = ms(median(runs, || csr.pull_parallel(bb(&output), &mut next)));
    let pg = to_petgraph(n, list);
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
    let petgraph_ms = ms(median(runs, || {
        std::hint::black_box(petgraph_spread(&pg, &sources, one));
    }));
    drop(pg);
    let mut scratch = Scratch::default();
    let ten = Params {
        waves: 10,
        decay: 0.7,
    };
    let few = [Source {
        node: 0,
        output: 1.0,
    }];
    let waves10_wta_ms = ms(median(runs, || {
        let a = activation::spread(csr, &few, ten, &mut scratch);
        std::hint::black_box(crate::engine::winner(a, 0..n as u32));
    }));
    ActivationRow {
        graph,
        nodes: n,
        edges: list.len(),
        orders: Vec::new(),
        best_order: "",
        gather_bound_ms: f64::INFINITY,
        bytes_per_edge: 0.0,
        bandwidth_gbs: 0.0,
        stream_bound_ms: 0.0,
        csr_ms,
        best_ms: f64::INFINITY,
        sliced_ms: f64::INFINITY,
        kernel: "",
        chosen_ms: f64::INFINITY,
        streaming_ms: f64::INFINITY,
        u16_share: 0.0,
        coded: false,
        panels: 1,
        csr_parallel_ms,
        petgraph_ms,
        waves10_wta_ms,
        scipy_ms: None,
        scipy_best_order_ms: None,
        scipy_ratio: None,
        scipy_best_order_ratio: None,
    }
}
