//! The most reliable chain between nodes of a weighted graph, for the
//! initial deliberation's subgoals (Section IV.A): petgraph's Dijkstra over
//! the activation CSR, through a zero-copy adapter that implements
//! petgraph's visit traits.
//!
//! Architecture invariant: no RDF and no IO; the graph is symmetric (the
//! wASN snapshot holds every edge both ways), which the path read-back
//! relies on.

use super::activation::Csr;
use petgraph::visit::{
    Data, EdgeRef, GraphBase, GraphRef, IntoEdgeReferences, IntoEdges, IntoNeighbors, VisitMap,
    Visitable,
};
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

/// The cost of a hop over an edge of weight `w`: `0.1 − ln w`. Strong
/// relations are the way (spatial locality "is reflected in a high weight
/// value", IV.B), and among equally strong ways the shorter wins.
fn hop_cost(w: f32) -> f64 {
    0.1 - f64::from(w.max(0.01)).ln()
}

/// The CSR seen as a petgraph graph with one extra node, the virtual
/// source, linked at cost 0 to every start node (a multi-source search).
/// Edges into blocked nodes are left out.
#[derive(Clone, Copy)]
struct Chains<'a> {
    csr: &'a Csr,
    blocked: &'a [bool],
    starts: &'a [u32],
}

impl Chains<'_> {
    fn virtual_source(&self) -> u32 {
        self.csr.node_count() as u32
    }
}

/// One hop of a search.
#[derive(Debug, Clone, Copy)]
struct Hop {
    from: u32,
    to: u32,
    cost: Cost,
}

impl EdgeRef for Hop {
    type NodeId = u32;
    type EdgeId = (u32, u32);
    type Weight = Cost;

    fn source(&self) -> u32 {
        self.from
    }

    fn target(&self) -> u32 {
        self.to
    }

    fn weight(&self) -> &Cost {
        &self.cost
    }

    fn id(&self) -> (u32, u32) {
        (self.from, self.to)
    }
}

impl GraphBase for Chains<'_> {
    type EdgeId = (u32, u32);
    type NodeId = u32;
}

impl GraphRef for Chains<'_> {}

impl Data for Chains<'_> {
    type NodeWeight = ();
    type EdgeWeight = Cost;
}

impl<'a> IntoEdges for Chains<'a> {
    type Edges = Box<dyn Iterator<Item = Hop> + 'a>;

    fn edges(self, from: u32) -> Self::Edges {
        if from == self.virtual_source() {
            return Box::new(self.starts.iter().map(move |&to| Hop {
                from,
                to,
                cost: Cost {
                    value: 0.0,
                    node: to,
                },
            }));
        }
        let blocked = self.blocked;
        Box::new(
            self.csr
                .incoming(from)
                .filter(move |&(to, _)| !blocked[to as usize])
                .map(move |(to, w)| Hop {
                    from,
                    to,
                    cost: Cost {
                        value: hop_cost(w),
                        node: to,
                    },
                }),
        )
    }
}

impl<'a> IntoNeighbors for Chains<'a> {
    type Neighbors = Box<dyn Iterator<Item = u32> + 'a>;

    fn neighbors(self, a: u32) -> Self::Neighbors {
        Box::new(self.edges(a).map(|h| h.to))
    }
}

impl<'a> IntoEdgeReferences for Chains<'a> {
    type EdgeRef = Hop;
    type EdgeReferences = Box<dyn Iterator<Item = Hop> + 'a>;

    fn edge_references(self) -> Self::EdgeReferences {
        Box::new((0..=self.virtual_source()).flat_map(move |n| self.edges(n)))
    }
}

/// A visit map over dense ids.
struct Visited(Vec<bool>);

impl VisitMap<u32> for Visited {
    fn visit(&mut self, a: u32) -> bool {
        !std::mem::replace(&mut self.0[a as usize], true)
    }

    fn is_visited(&self, a: &u32) -> bool {
        self.0[*a as usize]
    }

    fn unvisit(&mut self, a: u32) -> bool {
        std::mem::replace(&mut self.0[a as usize], false)
    }
}

impl Visitable for Chains<'_> {
    type Map = Visited;

    fn visit_map(&self) -> Visited {
        Visited(vec![false; self.csr.node_count() + 1])
    }

    fn reset_map(&self, map: &mut Visited) {
        map.0.clear();
        map.0.resize(self.csr.node_count() + 1, false);
    }
}

/// The most reliable chain from any of `from` to `to`, both ends included,
/// not through `avoid` (`to` itself excepted); `[to]` alone when `to` is
/// unreachable or is one of `from`. A hop costs `0.1 − ln w`.
///
/// `graph` must be symmetric: the chain is read back from the costs along
/// edges in the reverse direction. Among equally good predecessors the one
/// with the smaller cost, then the smaller id, is taken.
///
/// # Complexity
/// **O((|V| + |E|) log |V|)** (Dijkstra, stopped at `to`).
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
    let mut blocked = vec![false; graph.node_count()];
    for &a in avoid {
        if a != to {
            blocked[a as usize] = true;
        }
    }
    let chains = Chains {
        csr: graph,
        blocked: &blocked,
        starts: from,
    };
    let found = petgraph::algo::dijkstra::with_dynamic_goal(
        chains,
        chains.virtual_source(),
        |&n| n == to,
        |hop: Hop| hop.cost,
    );
    if found.goal_node.is_none() || from.contains(&to) {
        return vec![to];
    }
    let cost = |n: u32| found.scores.get(&n).map(|c| c.value);
    let mut path = vec![to];
    let mut v = to;
    while !from.contains(&v) {
        let here = cost(v).expect("on the settled chain");
        // The predecessor: a neighbour whose cost plus the hop is exactly
        // this node's cost (the hop that settled it).
        let parent = graph
            .incoming(v)
            .filter(|&(u, _)| !blocked[u as usize] || from.contains(&u))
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
}
