//! The most reliable chain between nodes of a weighted graph, for the
//! initial deliberation's subgoals (Section IV.A): petgraph's Dijkstra over
//! a copy of the activation CSR into petgraph's own CSR, which measured
//! faster than visit traits implemented on ours (`wasn bench chain`,
//! release: 0.70–0.81× the time, copy included).
//!
//! Architecture invariant: no RDF and no IO; the graph is symmetric (the
//! wASN snapshot holds every edge both ways), which the path read-back
//! relies on.

use super::activation::Csr;
use petgraph::Directed;
use petgraph::csr::Csr as PetCsr;
use petgraph::visit::EdgeRef;
use std::ops::Add;

/// A path cost, ordered by value and then by the node it leads to, so that
/// equal costs are settled in id order and the chain is the same every run.
#[derive(Debug, Clone, Copy, Default, PartialEq, PartialOrd)]
struct Cost {
    value: f64,
    node: u32,
}

impl Add for Cost {
    type Output = Self;

    /// A path extended by a hop leads to the hop's node.
    fn add(self, hop: Self) -> Self {
        Self {
            value: self.value + hop.value,
            node: hop.node,
        }
    }
}

/// The least a hop costs: the cost `0.1 − ln w` of a weight of 1.
pub const MIN_HOP_COST: f64 = 0.1;

/// The cost of a hop over an edge of weight `w`: `0.1 − ln w`. Strong
/// relations are the way (spatial locality "is reflected in a high weight
/// value", IV.B), and among equally strong ways the shorter wins.
fn hop_cost(w: f32) -> f64 {
    MIN_HOP_COST - f64::from(w.max(0.01)).ln()
}

/// The search graph as petgraph's own CSR: every edge of `graph` reversed
/// into its pull direction (the snapshot is symmetric), none into a
/// blocked node, and one extra node, the virtual source, linked to every
/// start (weight −1: cost 0) — a multi-source search.
fn search_graph(graph: &Csr, blocked: &[bool], starts: &[u32]) -> PetCsr<(), f32, Directed, u32> {
    let n = graph.node_count() as u32;
    let mut edges: Vec<(u32, u32, f32)> = Vec::with_capacity(graph.edge_count() + starts.len());
    for v in 0..n {
        let mut row: Vec<(u32, u32, f32)> = graph
            .incoming(v)
            .filter(|&(u, _)| !blocked[u as usize])
            .map(|(u, w)| (v, u, w))
            .collect();
        row.sort_by_key(|e| e.1);
        row.dedup_by_key(|e| e.1);
        edges.extend(row);
    }
    let mut starts: Vec<u32> = starts.to_vec();
    starts.sort_unstable();
    starts.dedup();
    edges.extend(starts.into_iter().map(|f| (n, f, -1.0)));
    PetCsr::from_sorted_edges(&edges).expect("rows in order, targets sorted and distinct")
}

/// The costs of the most reliable ways from any of `from`, as far as the
/// search went before it settled `to`: what [`Reliability::chain`] reads the
/// chain from, and what a caller on part of a graph checks its part against.
#[derive(Debug, Clone)]
pub struct Reliability {
    costs: std::collections::HashMap<u32, f64>,
    blocked: Vec<bool>,
    from: Vec<u32>,
    to: u32,
}

/// Dijkstra from any of `from` towards `to`, not through `avoid` (`to`
/// itself excepted). A hop costs `0.1 − ln w`.
///
/// # Complexity
/// **O((|V| + |E|) log |V|)** (stopped at `to`).
#[must_use]
pub fn reliability(graph: &Csr, from: &[u32], to: u32, avoid: &[u32]) -> Reliability {
    search(graph, from, to, avoid, true)
}

/// [`reliability`] not stopped at `to`: the cost of every node reached. A
/// search over part of a graph uses it from both ends of a chain; the
/// chain read from it is [`reliability`]'s (a predecessor on it costs less
/// than `to`, and such costs are final when `to` is settled).
///
/// # Complexity
/// **O((|V| + |E|) log |V|)**.
#[must_use]
pub fn reliability_everywhere(graph: &Csr, from: &[u32], to: u32, avoid: &[u32]) -> Reliability {
    search(graph, from, to, avoid, false)
}

fn search(graph: &Csr, from: &[u32], to: u32, avoid: &[u32], stop: bool) -> Reliability {
    let mut blocked = vec![false; graph.node_count()];
    for &a in avoid {
        if a != to {
            blocked[a as usize] = true;
        }
    }
    let search = search_graph(graph, &blocked, from);
    let source = graph.node_count() as u32;
    let scores = petgraph::algo::dijkstra(&search, source, stop.then_some(to), |e| Cost {
        value: if *e.weight() < 0.0 {
            0.0
        } else {
            hop_cost(*e.weight())
        },
        node: e.target(),
    });
    let costs = scores
        .into_iter()
        .filter(|&(n, _)| n != source)
        .map(|(n, c)| (n, c.value))
        .collect();
    Reliability {
        costs,
        blocked,
        from: from.to_vec(),
        to,
    }
}

impl Reliability {
    /// The nodes the chain to `to` can depend on: those settled at a
    /// smaller cost than `to` (every node reached when `to` was not). A
    /// search on part of a graph is exact when all of them are whole there.
    #[must_use]
    pub fn settled_before_goal(&self) -> Vec<u32> {
        let bound = self.costs.get(&self.to).copied().unwrap_or(f64::INFINITY);
        let mut out: Vec<u32> = self
            .costs
            .iter()
            .filter(|&(_, &c)| c < bound)
            .map(|(&n, _)| n)
            .collect();
        out.sort_unstable();
        out
    }

    /// The cost of the way to `node`, when the search reached it.
    #[must_use]
    pub fn cost(&self, node: u32) -> Option<f64> {
        self.costs.get(&node).copied()
    }

    /// The nodes reached, with their costs (in no order).
    pub fn reached(&self) -> impl Iterator<Item = (u32, f64)> + '_ {
        self.costs.iter().map(|(&n, &c)| (n, c))
    }

    /// The most reliable chain, both ends included; `[to]` alone when `to`
    /// is unreachable or is one of `from`. Among equally good predecessors
    /// the one with the smaller cost, then the smaller id, is taken.
    /// `graph` must be the one searched, and symmetric: the chain is read
    /// back from the costs along edges in the reverse direction.
    #[must_use]
    pub fn chain(&self, graph: &Csr) -> Vec<u32> {
        let (from, to) = (&self.from, self.to);
        if !self.costs.contains_key(&to) || from.contains(&to) {
            return vec![to];
        }
        let cost = |n: u32| self.costs.get(&n).copied();
        let mut path = vec![to];
        let mut v = to;
        while !from.contains(&v) {
            let here = cost(v).expect("on the settled chain");
            // The predecessor: a neighbour whose cost plus the hop is exactly
            // this node's cost (the hop that settled it).
            let parent = graph
                .incoming(v)
                .filter(|&(u, _)| !self.blocked[u as usize] || from.contains(&u))
                .filter_map(|(u, w)| {
                    let c = cost(u)?;
                    (c + hop_cost(w) == here).then_some((c, u))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let Some((_, u)) = parent else {
                unreachable!("a settled node has a settling neighbour")
            };
            path.push(u);
            v = u;
        }
        path.reverse();
        path
    }
}

/// The most reliable chain from any of `from` to `to`, both ends included,
/// not through `avoid` (`to` itself excepted): [`reliability`] then
/// [`Reliability::chain`].
///
/// # Example
/// ```
/// use wasn::algo::activation::Csr;
/// use wasn::algo::path::most_reliable_chain;
/// // 0 — 1 — 3 strong, 0 — 2 — 3 weak.
/// let e = [(0, 1, 0.9), (1, 3, 0.9), (0, 2, 0.2), (2, 3, 0.2)];
/// let both: Vec<_> = e.iter().flat_map(|&(a, b, w)| [(a, b, w), (b, a, w)]).collect();
/// let g = Csr::from_edges(4, &both);
/// assert_eq!(most_reliable_chain(&g, &[0], 3, &[]), vec![0, 1, 3]);
/// assert_eq!(most_reliable_chain(&g, &[0], 3, &[1]), vec![0, 2, 3]);
/// ```
#[must_use]
pub fn most_reliable_chain(graph: &Csr, from: &[u32], to: u32, avoid: &[u32]) -> Vec<u32> {
    reliability(graph, from, to, avoid).chain(graph)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn symmetric(n: usize, edges: &[(u32, u32, f32)]) -> Csr {
        let both: Vec<_> = edges
            .iter()
            .flat_map(|&(a, b, w)| [(a, b, w), (b, a, w)])
            .collect();
        Csr::from_edges(n, &both)
    }

    #[test]
    fn strong_ways_beat_short_ones_and_ties_go_to_smaller_ids() {
        // 0 — 3 directly at 0.1, or 0 — 1 — 3 and 0 — 2 — 3 at 0.9.
        let g = symmetric(
            4,
            &[
                (0, 3, 0.1),
                (0, 1, 0.9),
                (1, 3, 0.9),
                (0, 2, 0.9),
                (2, 3, 0.9),
            ],
        );
        assert_eq!(most_reliable_chain(&g, &[0], 3, &[]), vec![0, 1, 3]);
        assert_eq!(most_reliable_chain(&g, &[0], 3, &[1]), vec![0, 2, 3]);
        assert_eq!(most_reliable_chain(&g, &[0], 3, &[1, 2]), vec![0, 3]);
    }

    #[test]
    fn several_starts_unreachable_and_trivial_goals() {
        let g = symmetric(5, &[(0, 1, 0.5), (1, 2, 0.5), (3, 2, 0.9)]);
        // The nearer start wins.
        assert_eq!(most_reliable_chain(&g, &[0, 3], 2, &[]), vec![3, 2]);
        assert_eq!(most_reliable_chain(&g, &[0], 4, &[]), vec![4]);
        assert_eq!(most_reliable_chain(&g, &[2], 2, &[]), vec![2]);
        // The goal is reachable even when listed among the avoided.
        assert_eq!(most_reliable_chain(&g, &[0], 2, &[2]), vec![0, 1, 2]);
    }

    #[test]
    fn the_chain_read_from_a_search_to_the_end_is_the_stopped_searchs() {
        // A ladder with ties: several equally reliable ways to each rung.
        let mut edges = Vec::new();
        for r in 0..6u32 {
            let (a, b) = (2 * r, 2 * r + 1);
            edges.extend([
                (a, b, 0.9),
                (a, a + 2, 0.8),
                (b, b + 2, 0.8),
                (a, b + 2, 0.5),
            ]);
        }
        let g = symmetric(14, &edges);
        for to in 1..14 {
            for avoid in [vec![], vec![3], vec![4, 7]] {
                let stopped = most_reliable_chain(&g, &[0], to, &avoid);
                let everywhere = reliability_everywhere(&g, &[0], to, &avoid);
                assert_eq!(everywhere.chain(&g), stopped, "to {to}, avoid {avoid:?}");
                assert_eq!(
                    everywhere.cost(to),
                    reliability(&g, &[0], to, &avoid).cost(to)
                );
            }
        }
    }
}
