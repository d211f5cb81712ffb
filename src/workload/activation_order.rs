//! Node orders and row orders for the activation pass: which id a
//! node gets decides which gathers of eq. (9) hit cache, and the order of
//! sources within a row decides how far apart consecutive gathers land.
//! Each function returns `order[new] = old`, for [`Csr::permuted`].
//!
//! Here and not in `algo/` because only the benchmarks and their tests
//! renumber graphs: the engine spreads its BoP in the order it reads it.
//!
//! Architecture invariant: these build new graphs and never change an
//! existing one; the engine's own CSRs (and their summation order within a
//! row) are untouched by anything here.

use crate::algo::activation::Csr;

/// The node orders measured by `wasn bench activation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeOrder {
    /// The ids as they came (the generator's, or the snapshot's).
    Given,
    /// [`Csr::bfs_order`]: breadth-first from low-degree starts.
    Bfs,
    /// [`rcm_order`]: reverse Cuthill–McKee.
    Rcm,
    /// [`degree_order`]: by decreasing degree.
    Degree,
    /// [`cluster_order`]: breadth-first clusters of bounded depth, seeds in
    /// id order.
    Clusters,
}

impl NodeOrder {
    /// Every order, in the table's order.
    pub const ALL: [Self; 5] = [
        Self::Given,
        Self::Bfs,
        Self::Rcm,
        Self::Degree,
        Self::Clusters,
    ];

    /// The short name printed in tables.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Given => "given",
            Self::Bfs => "BFS",
            Self::Rcm => "RCM",
            Self::Degree => "degree",
            Self::Clusters => "clusters",
        }
    }

    /// `order[new] = old` for `graph`.
    #[must_use]
    pub fn order(self, graph: &Csr) -> Vec<u32> {
        match self {
            Self::Given => (0..graph.node_count() as u32).collect(),
            Self::Bfs => graph.bfs_order(),
            Self::Rcm => rcm_order(graph),
            Self::Degree => degree_order(graph),
            Self::Clusters => cluster_order(graph, CLUSTER_DEPTH),
        }
    }
}

/// Reverse Cuthill–McKee: each component is walked breadth-first from a
/// pseudo-peripheral node (the last node of a first sweep from a minimum
/// degree node), neighbours by increasing degree, and the whole order is
/// reversed. This narrows the band of the matrix more than
/// [`Csr::bfs_order`], whose starts are only of low degree.
///
/// # Complexity
/// **O(|V| log |V| + |E| log Δ)**: two sweeps per component.
#[must_use]
pub fn rcm_order(graph: &Csr) -> Vec<u32> {
    let n = graph.node_count();
    let degree: Vec<u32> = (0..n as u32)
        .map(|v| graph.incoming(v).count() as u32)
        .collect();
    let mut starts: Vec<u32> = (0..n as u32).collect();
    starts.sort_by_key(|&v| degree[v as usize]);
    let mut mark = vec![0u32; n];
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut scratch = Vec::new();
    let mut stamp = 0u32;
    for s in starts {
        if placed[s as usize] {
            continue;
        }
        // The first sweep only finds a far node of this component.
        stamp += 1;
        let head = order.len();
        let mut walk = Sweep {
            graph,
            degree: &degree,
            placed: &placed,
            mark: &mut mark,
            next: &mut scratch,
        };
        walk.run(s, stamp, &mut order);
        let far = *order.last().unwrap_or(&s);
        order.truncate(head);
        stamp += 1;
        walk.run(far, stamp, &mut order);
        if mark[s as usize] != stamp {
            // On a directed graph the far node need not reach `s` back.
            Sweep {
                graph,
                degree: &degree,
                placed: &placed,
                mark: &mut mark,
                next: &mut scratch,
            }
            .run(s, stamp, &mut order);
        }
        for &v in &order[head..] {
            placed[v as usize] = true;
        }
    }
    order.reverse();
    order
}

/// The state of breadth-first sweeps over one graph.
struct Sweep<'a> {
    graph: &'a Csr,
    degree: &'a [u32],
    /// Nodes of earlier components: a directed graph's sweep can reach them.
    placed: &'a [bool],
    /// `mark[v] == stamp`: seen in the current sweep.
    mark: &'a mut [u32],
    next: &'a mut Vec<u32>,
}

impl Sweep<'_> {
    /// Appends to `order` every node reachable from `start` that is neither
    /// placed nor marked `stamp`, breadth-first, neighbours by increasing
    /// degree.
    fn run(&mut self, start: u32, stamp: u32, order: &mut Vec<u32>) {
        let mut head = order.len();
        self.mark[start as usize] = stamp;
        order.push(start);
        while head < order.len() {
            let v = order[head];
            head += 1;
            self.next.clear();
            for (u, _) in self.graph.incoming(v) {
                let u_ = u as usize;
                if self.mark[u_] != stamp && !self.placed[u_] {
                    self.mark[u_] = stamp;
                    self.next.push(u);
                }
            }
            self.next.sort_by_key(|&u| self.degree[u as usize]);
            order.extend_from_slice(self.next);
        }
    }
}

/// Nodes by decreasing in-degree (ties by id): rows of equal length become
/// neighbours, and the hubs' outputs, gathered most often, share cache
/// lines.
///
/// # Complexity
/// **O(|V| log |V|)**.
#[must_use]
pub fn degree_order(graph: &Csr) -> Vec<u32> {
    let mut order: Vec<u32> = (0..graph.node_count() as u32).collect();
    order.sort_by_key(|&v| std::cmp::Reverse(graph.incoming(v).count()));
    order
}

/// How far [`cluster_order`] walks from a seed: a world's room reaches
/// its nodes and furniture in one step and the objects on them in two.
pub const CLUSTER_DEPTH: u32 = 2;

/// Breadth-first clusters: from each unplaced node in id order, a
/// breadth-first walk over incoming edges places every unplaced node
/// within `depth` steps. A node's neighbourhood gets nearby ids and the
/// given order's locality between clusters is kept; BFS and RCM lose it on
/// graphs with a few long edges (a world's extra doors), whose levels grow
/// wide, so that a slice's sources spread over more than 2^16 ids
/// (`docs/performance.md`).
///
/// # Complexity
/// **O(|V| + |E|)**.
#[must_use]
pub fn cluster_order(graph: &Csr, depth: u32) -> Vec<u32> {
    let n = graph.node_count();
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut level = Vec::with_capacity(n);
    for seed in 0..n as u32 {
        if std::mem::replace(&mut placed[seed as usize], true) {
            continue;
        }
        let mut head = order.len();
        order.push(seed);
        level.push(0u32);
        while head < order.len() {
            let (v, d) = (order[head], level[head]);
            head += 1;
            if d == depth {
                continue;
            }
            for (u, _) in graph.incoming(v) {
                if !std::mem::replace(&mut placed[u as usize], true) {
                    order.push(u);
                    level.push(d + 1);
                }
            }
        }
    }
    order
}

/// The slice order of the sliced passes: within windows of `sigma`
/// consecutive nodes (rounded up to a multiple of 8), nodes by decreasing
/// in-degree, ties in id order. A graph numbered so has its rows where
/// [`crate::algo::activation_sliced::SlicedCsr`] would put them, and
/// [`crate::algo::activation_packed::PackedCsr`] pads it little.
///
/// # Complexity
/// **O(|V| log σ)**.
#[must_use]
pub fn slice_order(graph: &Csr, sigma: usize) -> Vec<u32> {
    let sigma = sigma.max(8).div_ceil(8) * 8;
    let mut order: Vec<u32> = (0..graph.node_count() as u32).collect();
    for window in order.chunks_mut(sigma) {
        window.sort_by_key(|&v| std::cmp::Reverse(graph.incoming(v).count()));
    }
    order
}

/// `first` followed by `second`, an order of the graph renumbered by
/// `first`: `order[new] = first[second[new]]`.
#[must_use]
pub fn then(first: &[u32], second: &[u32]) -> Vec<u32> {
    second.iter().map(|&v| first[v as usize]).collect()
}

/// The same graph with each row's sources in increasing id order (a
/// source's parallel edges keep their order). The sum of a row then runs
/// in that order, which is a different rounding from the original order's:
/// a graph for callers that choose it, never a silent replacement.
///
/// # Complexity
/// **O(|E| log Δ)**, Δ the largest in-degree.
#[must_use]
pub fn sorted_rows(graph: &Csr) -> Csr {
    let n = graph.node_count();
    let mut edges = Vec::with_capacity(graph.edge_count());
    let mut row = Vec::new();
    for to in 0..n as u32 {
        row.clear();
        row.extend(graph.incoming(to));
        row.sort_by_key(|&(from, _)| from);
        edges.extend(row.iter().map(|&(from, w)| (from, to, w)));
    }
    // `from_edges` is a stable counting sort by target: rows keep this order.
    Csr::from_edges(n, &edges)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn is_permutation(order: &[u32], n: usize) -> bool {
        let mut seen = vec![false; n];
        order.len() == n
            && order
                .iter()
                .all(|&v| !std::mem::replace(&mut seen[v as usize], true))
    }

    /// A path 0–1–2–3–4 given with shuffled ids, and a lone node 5.
    fn path() -> Csr {
        let ids = [3u32, 0, 4, 1, 2];
        let mut edges = Vec::new();
        for w in ids.windows(2) {
            edges.push((w[0], w[1], 0.5));
            edges.push((w[1], w[0], 0.5));
        }
        Csr::from_edges(6, &edges)
    }

    #[test]
    fn every_order_is_a_permutation() {
        let g = path();
        for o in NodeOrder::ALL {
            assert!(is_permutation(&o.order(&g), 6), "{}", o.name());
        }
    }

    #[test]
    fn rcm_places_every_node_of_a_directed_graph() {
        // 0 → 1 ← 2: a sweep over incoming edges from 1 reaches 0 and 2,
        // from 0 or 2 nothing.
        let g = Csr::from_edges(4, &[(0, 1, 1.0), (2, 1, 1.0), (3, 3, 1.0)]);
        assert!(is_permutation(&rcm_order(&g), 4));
    }

    #[test]
    fn rcm_gives_a_path_consecutive_ids() {
        let g = path();
        let p = g.permuted(&rcm_order(&g));
        for v in 0..6u32 {
            for (u, _) in p.incoming(v) {
                assert_eq!(u.abs_diff(v), 1, "edge {u}–{v} is not between neighbours");
            }
        }
    }

    #[test]
    fn clusters_keep_a_neighbourhood_together() {
        // Two stars, centres 0 and 1, leaves interleaved: 2, 4 on 0; 3, 5 on 1.
        let mut edges = Vec::new();
        for (c, leaf) in [(0, 2), (0, 4), (1, 3), (1, 5)] {
            edges.push((c, leaf, 1.0));
            edges.push((leaf, c, 1.0));
        }
        let g = Csr::from_edges(6, &edges);
        assert_eq!(cluster_order(&g, 1), [0, 2, 4, 1, 3, 5]);
        assert!(is_permutation(&cluster_order(&g, 0), 6));
        assert_eq!(cluster_order(&path(), 1), [0, 3, 4, 1, 2, 5]);
    }

    #[test]
    fn slice_order_sorts_within_windows_only() {
        // In-degrees: 3 has one, 9 two, 12 one; windows 0..8 and 8..16.
        let edges = [(0, 9, 1.0), (1, 9, 1.0), (2, 3, 1.0), (0, 12, 1.0)];
        let g = Csr::from_edges(16, &edges);
        let o = slice_order(&g, 8);
        assert_eq!(&o[..3], [3, 0, 1]);
        assert_eq!(&o[8..11], [9, 12, 8]);
        assert!(is_permutation(&o, 16));
        assert_eq!(then(&[2, 0, 1], &[1, 2, 0]), [0, 1, 2]);
    }

    #[test]
    fn degree_order_puts_the_hub_first() {
        let g = Csr::from_edges(4, &[(1, 2, 1.0), (0, 2, 1.0), (3, 2, 1.0), (2, 0, 1.0)]);
        assert_eq!(degree_order(&g)[0], 2);
    }

    #[test]
    fn sorted_rows_sort_sources_and_keep_weights() {
        let g = Csr::from_edges(3, &[(2, 0, 0.2), (1, 0, 0.1), (2, 0, 0.3), (0, 1, 1.0)]);
        let s = sorted_rows(&g);
        let row: Vec<(u32, f32)> = s.incoming(0).collect();
        assert_eq!(row, [(1, 0.1), (2, 0.2), (2, 0.3)]);
        assert_eq!(s.incoming(1).collect::<Vec<_>>(), [(0, 1.0)]);
    }
}
