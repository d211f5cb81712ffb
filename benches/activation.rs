//! One full activation pass (eq. 9) on random and world graphs: the
//! engine's CSR on the given ids, the sliced pass on the graph's best node
//! order (`docs/performance.md`), the packed pass, and the floors, in the
//! same group. The aims compare the packed pass with scipy.sparse, which
//! criterion cannot run: `benches/activation_table.rs` puts both in one
//! run. Set WASN_BENCH_LARGE=1 to add 1e7 edges.
//!
//! ```sh
//! cargo bench --no-default-features --features workload --bench activation
//! ```

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use wasn::algo::activation::{Csr, Params, Source};
use wasn::algo::activation_packed::PackedCsr;
use wasn::algo::activation_sliced::SlicedCsr;
use wasn::workload::activation_order::{NodeOrder, slice_order, sorted_rows};
use wasn::workload::bench_activation::{bench_graph, bench_output, petgraph_spread, to_petgraph};

fn sizes() -> Vec<usize> {
    let mut s = vec![100_000, 1_000_000];
    if std::env::var_os("WASN_BENCH_LARGE").is_some() {
        s.push(10_000_000);
    }
    s
}

/// The order whose sliced pass measured fastest most often in the table's
/// survey (`docs/performance.md`), on both kinds of graph.
const BEST_ORDER: NodeOrder = NodeOrder::Degree;

fn pass(c: &mut Criterion) {
    for graph in ["random", "world"] {
        let mut group = c.benchmark_group(format!("pass/{graph}"));
        group.sample_size(20);
        for edges in sizes() {
            let (n, list) = bench_graph(graph, edges);
            let csr = Csr::from_edges(n, &list);
            let output = bench_output(n);
            let mut next = vec![0f32; n];
            group.throughput(Throughput::Elements(list.len() as u64));
            group.bench_function(BenchmarkId::new("csr", edges), |b| {
                b.iter(|| csr.pull(black_box(&output), &mut next))
            });
            group.bench_function(BenchmarkId::new("csr-parallel", edges), |b| {
                b.iter(|| csr.pull_parallel(black_box(&output), &mut next))
            });
            let best = sorted_rows(&csr.permuted(&BEST_ORDER.order(&csr)));
            let sliced = SlicedCsr::from_csr(&best, 256);
            group.bench_function(BenchmarkId::new("sliced-best-order", edges), |b| {
                b.iter(|| sliced.pull(black_box(&output), &mut next))
            });
            group.bench_function(BenchmarkId::new("gather-bound-best-order", edges), |b| {
                b.iter(|| black_box(sliced.gather_bound(black_box(&output))))
            });
            drop((best, sliced));
            // The packed pass on the given ids in slice order: the table's
            // best order for world graphs in most runs (docs/performance.md).
            let given = sorted_rows(&csr.permuted(&slice_order(&csr, 256)));
            let packed = PackedCsr::from_csr(&given);
            group.bench_function(BenchmarkId::new("packed-given-order", edges), |b| {
                b.iter(|| packed.pull(black_box(&output), &mut next))
            });
            drop((given, packed));
            let pg = to_petgraph(n, &list);
            let sources: Vec<Source> = (0..n as u32)
                .map(|node| Source {
                    node,
                    output: output[node as usize],
                })
                .collect();
            let one = Params {
                waves: 1,
                decay: 0.7,
            };
            group.bench_function(BenchmarkId::new("petgraph", edges), |b| {
                b.iter(|| black_box(petgraph_spread(&pg, &sources, one)))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, pass);
criterion_main!(benches);
