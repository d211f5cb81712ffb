//! The graphs and peers of `wasn bench activation`: random and world
//! graphs as edge lists, their shuffled ids, the petgraph peer, and the
//! edge lists written for scipy. Re-exported by
//! [`super::bench_activation`].

use super::world::{World, WorldParams};
use crate::algo::activation::{Params, Source};
use petgraph::graph::{Graph, NodeIndex};
use petgraph::visit::EdgeRef;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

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

/// Writes an edge list in the binary form `benches/scipy_csr.py` reads
/// fast: the node count as a little-endian `u64`, then `(from: u32, to:
/// u32, weight: f32)` little-endian per edge.
///
/// # Errors
/// On IO errors.
pub fn write_edge_list_binary(
    path: &Path,
    n: usize,
    edges: &[(u32, u32, f32)],
) -> std::io::Result<()> {
    use std::io::Write;
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    w.write_all(&(n as u64).to_le_bytes())?;
    for (a, b, x) in edges {
        w.write_all(&a.to_le_bytes())?;
        w.write_all(&b.to_le_bytes())?;
        w.write_all(&x.to_le_bytes())?;
    }
    w.flush()
}

/// The output vector every pass reads: values in \[0,1), no zeros
/// pattern the hardware could exploit.
#[must_use]
pub fn bench_output(n: usize) -> Vec<f32> {
    (0..n).map(|i| (i % 7) as f32 / 7.0).collect()
}
