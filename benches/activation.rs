//! One full activation pass (eq. 9) on random and world graphs, against the
//! gather bound and a straightforward petgraph implementation measured in
//! the same group. Set WASN_BENCH_LARGE=1 to add 1e7 edges.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use wasn::algo::activation::{Csr, Params, Source};
use wasn::workload::bench::{bench_graph, petgraph_spread, to_petgraph};

fn sizes() -> Vec<usize> {
    let mut s = vec![100_000, 1_000_000];
    if std::env::var_os("WASN_BENCH_LARGE").is_some() {
        s.push(10_000_000);
    }
    s
}

fn pass(c: &mut Criterion) {
    for graph in ["random", "world"] {
        let mut group = c.benchmark_group(format!("pass/{graph}"));
        group.sample_size(20);
        for edges in sizes() {
            let (n, list) = bench_graph(graph, edges);
            let csr = Csr::from_edges(n, &list);
            let output: Vec<f32> = (0..n).map(|i| (i % 7) as f32 / 7.0).collect();
            let mut next = vec![0f32; n];
            group.throughput(Throughput::Elements(list.len() as u64));
            group.bench_function(BenchmarkId::new("gather-bound", edges), |b| {
                b.iter(|| black_box(csr.gather_bound(black_box(&output))))
            });
            group.bench_function(BenchmarkId::new("csr", edges), |b| {
                b.iter(|| csr.pull(black_box(&output), &mut next))
            });
            group.bench_function(BenchmarkId::new("csr-parallel", edges), |b| {
                b.iter(|| csr.pull_parallel(black_box(&output), &mut next))
            });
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
