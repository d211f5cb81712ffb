//! The wASN as arrays for the initial deliberation (Section IV.A): either
//! the whole wASN, or the bounded region around the goal and the inputs
//! that the deliberation provably needs (`deliberation.rs`).
//!
//! Invariant: ids follow IRI order and each row lists its sources in id
//! order, so a region and the whole wASN sum eq. (9) in the same order and
//! settle ties the same way: the same subgoals from either.

use crate::algo::activation::Csr;
use crate::model::Weight;
use crate::vocab::omrkf;
use oxigraph::model::NamedNode;
use std::collections::{BTreeSet, HashMap};

/// A graph of wASN nodes as arrays.
#[derive(Debug, Clone)]
pub(super) struct Snapshot {
    pub(super) ids: HashMap<NamedNode, u32>,
    pub(super) iris: Vec<NamedNode>,
    pub(super) csr: Csr,
    /// Whether a node's every relation is in `csr` (always, for the whole
    /// wASN; in a region, the nodes whose neighbours were read).
    pub(super) complete: Vec<bool>,
    /// The pairs joined by more than one relation, with each one's weight.
    parallel: HashMap<(u32, u32), Vec<(NamedNode, f32)>>,
    /// The layout of `csr` the kernel chosen for this CPU runs
    /// (`crate::kernels`; none: the CSR itself), built at the first spread
    /// and dropped when a weight is patched.
    layout: std::sync::OnceLock<Option<crate::kernels::Layout>>,
}

/// One relation: subject, predicate, object, weight.
pub(super) type Edge = (NamedNode, NamedNode, NamedNode, f32);

/// The strongest of several parallel relations' weights: one association
/// per pair.
fn strongest_relation(ws: impl IntoIterator<Item = f32>) -> f32 {
    ws.into_iter().fold(0.0, f32::max)
}

impl Snapshot {
    /// The graph of `edges` (each relation once). `complete` says which
    /// nodes have all their relations among them (`None`: every node).
    pub(super) fn build(edges: &[Edge], complete: Option<&BTreeSet<NamedNode>>) -> Self {
        // Actions and features are not paths between places.
        let skip = [omrkf::HAS_ACTION, omrkf::HAS_FEATURE];
        let kept: Vec<&Edge> = edges
            .iter()
            .filter(|e| !skip.contains(&e.1.as_ref()))
            .collect();
        let mut refs: Vec<&NamedNode> = kept.iter().flat_map(|e| [&e.0, &e.2]).collect();
        refs.sort_unstable_by(|a, b| a.as_str().cmp(b.as_str()));
        refs.dedup();
        let iris: Vec<NamedNode> = refs.into_iter().cloned().collect();
        let ids: HashMap<NamedNode, u32> = iris
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i as u32))
            .collect();
        // One association per pair of nodes: parallel relations (a left
        // b, a behind b) count once, with the strongest weight. In id
        // order: every row sums in IRI order, in a region as in the whole
        // wASN.
        let mut by_pair: Vec<(u32, u32, &NamedNode, f32)> = kept
            .iter()
            .map(|(s, p, o, w)| {
                let (a, b) = (ids[s], ids[o]);
                (a.min(b), a.max(b), p, *w)
            })
            .collect();
        by_pair.sort_unstable_by_key(|&(a, b, _, _)| (a, b));
        let mut list = Vec::with_capacity(by_pair.len() * 2);
        let mut pairs: HashMap<(u32, u32), Vec<(NamedNode, f32)>> = HashMap::new();
        for group in by_pair.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
            let (a, b) = (group[0].0, group[0].1);
            let w = strongest_relation(group.iter().map(|g| g.3));
            list.push((a, b, w));
            if a != b {
                list.push((b, a, w));
            }
            if group.len() > 1 {
                pairs.insert((a, b), group.iter().map(|g| (g.2.clone(), g.3)).collect());
            }
        }
        let complete = iris
            .iter()
            .map(|n| complete.is_none_or(|c| c.contains(n)))
            .collect();
        Self {
            csr: Csr::from_edges(iris.len(), &list),
            ids,
            iris,
            complete,
            parallel: pairs,
            layout: std::sync::OnceLock::new(),
        }
    }

    /// Eq. (9)'s waves from `sources` over the snapshot, in the kernel
    /// chosen for this CPU and the graph's shape (the same bits in every
    /// kernel).
    pub(super) fn spread<'s>(
        &self,
        sources: &[crate::algo::activation::Source],
        params: crate::algo::activation::Params,
        scratch: &'s mut crate::algo::activation::Scratch,
    ) -> &'s [f32] {
        let layout = self.layout.get_or_init(|| {
            let kernel = crate::kernels::choose(&self.csr);
            (kernel != crate::kernels::Kernel::Csr)
                .then(|| crate::kernels::Layout::new(kernel, &self.csr))
        });
        match layout {
            Some(l) => l.spread(sources, params, scratch),
            None => crate::algo::activation::spread(&self.csr, sources, params, scratch),
        }
    }

    /// Sets the weight of `s p o` in both directions; false when the pair
    /// is not in the snapshot (it must be rebuilt then).
    pub(super) fn patch(
        &mut self,
        s: &NamedNode,
        p: &NamedNode,
        o: &NamedNode,
        weight: Weight,
    ) -> bool {
        let (Some(&a), Some(&b)) = (self.ids.get(s), self.ids.get(o)) else {
            return false;
        };
        let mut w = weight.get() as f32;
        if let Some(ws) = self.parallel.get_mut(&(a.min(b), a.max(b))) {
            for x in ws.iter_mut().filter(|x| x.0 == *p) {
                x.1 = w;
            }
            w = strongest_relation(ws.iter().map(|x| x.1));
        }
        self.layout = std::sync::OnceLock::new();
        self.csr.set_weight(a, b, w) && (a == b || self.csr.set_weight(b, a, w))
    }

    /// The nodes within `hops` of any of `from` (breadth-first over the
    /// snapshot's relations) whose relations are not all known.
    pub(super) fn incomplete_within(&self, from: &[u32], hops: usize) -> Vec<u32> {
        let mut depth = vec![usize::MAX; self.iris.len()];
        let mut ring: Vec<u32> = from.to_vec();
        for &f in from {
            depth[f as usize] = 0;
        }
        let mut out = Vec::new();
        for d in 0..=hops {
            let mut next = Vec::new();
            for &v in &ring {
                if !self.complete[v as usize] {
                    out.push(v);
                    continue;
                }
                for (u, _) in self.csr.incoming(v) {
                    if depth[u as usize] == usize::MAX {
                        depth[u as usize] = d + 1;
                        next.push(u);
                    }
                }
            }
            ring = next;
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}
