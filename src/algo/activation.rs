//! Spreading activation on arrays: eq. (9) and its output rule. The
//! winner-take-alls that read the result (eq. 10–11) are the engine's
//! (`engine/selection.rs`).
//!
//! Architecture invariant: no RDF and no IO here. Graphs arrive as dense
//! `u32` ids with `f32` weights; once [`Params`] are validated nothing in
//! this module can fail.

/// A graph in compressed sparse row form, read by pulling: row `i` lists the
/// nodes `j` that send activation to `i` with the weight `w_ij`.
///
/// Invariants, checked by [`Csr::from_edges`]:
/// - `offsets.len() == node_count + 1`, `offsets[0] == 0`, non-decreasing,
///   and `offsets[node_count] == sources.len() == weights.len()`;
/// - every `sources[k] < node_count`;
/// - every weight is finite and in \[0,1\].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Csr {
    offsets: Vec<u32>,
    sources: Vec<u32>,
    weights: Vec<f32>,
}

impl Csr {
    /// Builds the pull form of directed edges `(from, to, weight)`.
    /// Pass both directions for an undirected edge.
    ///
    /// # Complexity
    /// **O(|V| + |E|)** (a counting sort by target).
    ///
    /// # Panics
    /// When an id is out of range or a weight is not in \[0,1\]: callers build
    /// edges from validated [`crate::model::Weight`]s and interned ids.
    #[must_use]
    pub fn from_edges(node_count: usize, edges: &[(u32, u32, f32)]) -> Self {
        let mut offsets = vec![0u32; node_count + 1];
        for &(from, to, w) in edges {
            assert!((from as usize) < node_count && (to as usize) < node_count);
            assert!((0.0..=1.0).contains(&w), "weight {w} outside [0,1]");
            offsets[to as usize + 1] += 1;
        }
        for i in 0..node_count {
            offsets[i + 1] += offsets[i];
        }
        let mut cursor = offsets.clone();
        let mut sources = vec![0u32; edges.len()];
        let mut weights = vec![0f32; edges.len()];
        for &(from, to, w) in edges {
            let k = cursor[to as usize] as usize;
            sources[k] = from;
            weights[k] = w;
            cursor[to as usize] += 1;
        }
        Self {
            offsets,
            sources,
            weights,
        }
    }

    /// Number of nodes.
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Number of directed edges.
    #[must_use]
    pub fn edge_count(&self) -> usize {
        self.sources.len()
    }

    /// The `(source, weight)` pairs sending activation to `node`.
    pub fn incoming(&self, node: u32) -> impl Iterator<Item = (u32, f32)> + '_ {
        let (lo, hi) = (
            self.offsets[node as usize] as usize,
            self.offsets[node as usize + 1] as usize,
        );
        self.sources[lo..hi]
            .iter()
            .copied()
            .zip(self.weights[lo..hi].iter().copied())
    }

    /// Sets the weight of the one edge `from → to`. Returns false (and
    /// changes nothing) unless exactly one such edge exists.
    ///
    /// # Complexity
    /// **O(in-degree of `to`)**.
    pub fn set_weight(&mut self, from: u32, to: u32, weight: f32) -> bool {
        assert!(
            (0.0..=1.0).contains(&weight),
            "weight {weight} outside [0,1]"
        );
        let (lo, hi) = (
            self.offsets[to as usize] as usize,
            self.offsets[to as usize + 1] as usize,
        );
        let mut hits = (lo..hi).filter(|&k| self.sources[k] == from);
        match (hits.next(), hits.next()) {
            (Some(k), None) => {
                self.weights[k] = weight;
                true
            }
            _ => false,
        }
    }

    /// One pass of eq. (9) over every node: `next[i] = Σ_j w_ij · output[j]`.
    ///
    /// # Complexity
    /// **O(|V| + |E|)**, one random 4-byte gather per edge.
    pub fn pull(&self, output: &[f32], next: &mut [f32]) {
        assert_eq!(output.len(), self.node_count());
        assert_eq!(next.len(), self.node_count());
        for (slot, row) in next.iter_mut().zip(self.offsets.windows(2)) {
            *slot = self.row_sum(row[0] as usize, row[1] as usize, output);
        }
    }

    /// `Σ_k weights[k] · output[sources[k]]` over one row.
    #[inline]
    fn row_sum(&self, lo: usize, hi: usize, output: &[f32]) -> f32 {
        let mut sum = 0f32;
        for (&s, &w) in self.sources[lo..hi].iter().zip(&self.weights[lo..hi]) {
            debug_assert!((s as usize) < output.len());
            // SAFETY: every source is < node_count (the invariant checked
            // by `from_edges` and kept by `set_weight`, which changes weights
            // only), and callers pass `output.len() == node_count`.
            sum += w * unsafe { *output.get_unchecked(s as usize) };
        }
        sum
    }
}

impl Csr {
    /// [`Csr::pull`] with rows split over rayon's threads. Pays from about
    /// 1e5 edges on two cores (`docs/performance.md`).
    pub fn pull_parallel(&self, output: &[f32], next: &mut [f32]) {
        use rayon::prelude::*;
        const ROWS: usize = 4096;
        assert_eq!(output.len(), self.node_count());
        assert_eq!(next.len(), self.node_count());
        next.par_chunks_mut(ROWS)
            .enumerate()
            .for_each(|(c, chunk)| {
                let rows = &self.offsets[c * ROWS..];
                for (slot, row) in chunk.iter_mut().zip(rows.windows(2)) {
                    *slot = self.row_sum(row[0] as usize, row[1] as usize, output);
                }
            });
    }

    /// The memory-traffic floor of a pass: the same index arrays read and the
    /// same random 4-byte gathers, without the multiply-add. Returns a
    /// checksum so the gathers cannot be optimised away.
    #[must_use]
    pub fn gather_bound(&self, output: &[f32]) -> u32 {
        assert_eq!(output.len(), self.node_count());
        let mut acc = 0u32;
        for row in self.offsets.windows(2) {
            for &s in &self.sources[row[0] as usize..row[1] as usize] {
                // SAFETY: as in `row_sum`.
                acc ^= unsafe { output.get_unchecked(s as usize) }.to_bits();
            }
        }
        acc
    }

    /// A breadth-first order of the nodes (by increasing degree within each
    /// level, as Cuthill–McKee does): neighbours get nearby ids, so the
    /// gathers of a pass hit cache. Returns `order[new] = old`.
    ///
    /// # Complexity
    /// **O(|V| log |V| + |E|)**.
    #[must_use]
    pub fn bfs_order(&self) -> Vec<u32> {
        let n = self.node_count();
        let degree = |i: usize| self.offsets[i + 1] - self.offsets[i];
        let mut seen = vec![false; n];
        let mut order = Vec::with_capacity(n);
        let mut starts: Vec<u32> = (0..n as u32).collect();
        starts.sort_by_key(|&i| degree(i as usize));
        let mut next = Vec::new();
        for s in starts {
            if seen[s as usize] {
                continue;
            }
            seen[s as usize] = true;
            let mut head = order.len();
            order.push(s);
            while head < order.len() {
                let v = order[head] as usize;
                head += 1;
                next.clear();
                let (lo, hi) = (self.offsets[v] as usize, self.offsets[v + 1] as usize);
                for &u in &self.sources[lo..hi] {
                    if !seen[u as usize] {
                        seen[u as usize] = true;
                        next.push(u);
                    }
                }
                next.sort_by_key(|&u| degree(u as usize));
                order.extend_from_slice(&next);
            }
        }
        order
    }

    /// The same graph with node `order[new]` renamed `new`.
    ///
    /// # Panics
    /// When `order` is not a permutation of the node ids.
    #[must_use]
    pub fn permuted(&self, order: &[u32]) -> Self {
        let n = self.node_count();
        assert_eq!(order.len(), n);
        let mut new_id = vec![u32::MAX; n];
        for (new, &old) in order.iter().enumerate() {
            new_id[old as usize] = new as u32;
        }
        assert!(new_id.iter().all(|&x| x != u32::MAX), "not a permutation");
        let mut edges = Vec::with_capacity(self.edge_count());
        for to in 0..n {
            for (from, w) in self.incoming(to as u32) {
                edges.push((new_id[from as usize], new_id[to], w));
            }
        }
        Self::from_edges(n, &edges)
    }
}

/// Parameters of the wave loop (see `docs/algorithm.md`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Params {
    /// Number of waves: how far activation travels from the sources.
    pub waves: usize,
    /// Fraction of a node's (saturated) activation it passes on per wave.
    pub decay: f32,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            waves: 4,
            decay: 0.7,
        }
    }
}

/// Parameters outside their ranges.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum ParamsError {
    /// No wave, or more than 64.
    #[error("invalid activation parameters: waves {0} not in 1..=64")]
    Waves(usize),
    /// A decay outside (0,1].
    #[error("invalid activation parameters: decay {0} not in (0,1]")]
    Decay(f32),
}

impl Params {
    /// Checks `waves` in 1..=64 and `decay` in (0,1].
    ///
    /// # Errors
    /// When a parameter is out of range.
    pub fn validate(self) -> Result<Self, ParamsError> {
        if self.waves == 0 || self.waves > 64 {
            return Err(ParamsError::Waves(self.waves));
        }
        if !(self.decay > 0.0 && self.decay <= 1.0) {
            return Err(ParamsError::Decay(self.decay));
        }
        Ok(self)
    }
}

/// A source clamped at a fixed output: goal, subgoals and inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Source {
    /// The node.
    pub node: u32,
    /// Its clamped output in \[0,1\].
    pub output: f32,
}

/// Reusable buffers, so the wave loop allocates nothing after set-up.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    output: Vec<f32>,
    activation: Vec<f32>,
}

impl Scratch {
    /// The outputs after the last spread's last wave: a source's clamped
    /// output, `decay · min(1, A_i)` for every other node.
    #[must_use]
    pub fn output(&self) -> &[f32] {
        &self.output
    }
}

/// Spreads activation from clamped sources for `params.waves` waves.
///
/// Each wave computes `A_i = Σ_j w_ij O_j` (eq. 9) for every node. A source
/// keeps its clamped output; any other node outputs
/// `O_i = decay · min(1, A_i)`, so activation fades with distance and
/// cycles cannot blow it up. The result is the last wave's `A` (sources
/// included: they receive activation too).
///
/// # Complexity
/// **O(waves · (|V| + |E|))**.
///
/// # Example
/// ```
/// use wasn::algo::activation::{Csr, Params, Scratch, Source, spread};
/// // 0 — 1 — 2, weights 0.5 and 1.0, both directions.
/// let g = Csr::from_edges(3, &[(0, 1, 0.5), (1, 0, 0.5), (1, 2, 1.0), (2, 1, 1.0)]);
/// let mut scratch = Scratch::default();
/// let a = spread(&g, &[Source { node: 0, output: 1.0 }], Params { waves: 2, decay: 1.0 }, &mut scratch);
/// assert_eq!(a[1], 0.5); // wave 2: 0.5 · O_0 + 1.0 · O_2, and O_2 = 0 after wave 1
/// assert_eq!(a[2], 0.5); // wave 2: 1.0 · O_1 = 1.0 · min(1, 0.5)
/// ```
pub fn spread<'s>(
    graph: &Csr,
    sources: &[Source],
    params: Params,
    scratch: &'s mut Scratch,
) -> &'s [f32] {
    waves_with(graph.node_count(), sources, params, scratch, |o, a| {
        graph.pull(o, a);
    })
}

/// The wave loop of [`spread`] with the pass `pull` over `n` nodes (the
/// sliced form's too, `super::activation_sliced`).
pub(crate) fn waves_with<'s>(
    n: usize,
    sources: &[Source],
    params: Params,
    scratch: &'s mut Scratch,
    pull: impl Fn(&[f32], &mut [f32]),
) -> &'s [f32] {
    scratch.output.clear();
    scratch.output.resize(n, 0.0);
    scratch.activation.clear();
    scratch.activation.resize(n, 0.0);
    for s in sources {
        scratch.output[s.node as usize] = s.output;
    }
    for _ in 0..params.waves {
        pull(&scratch.output, &mut scratch.activation);
        for (o, a) in scratch.output.iter_mut().zip(&scratch.activation) {
            *o = params.decay * a.min(1.0);
        }
        for s in sources {
            scratch.output[s.node as usize] = s.output;
        }
    }
    &scratch.activation
}

/// [`spread`] with each wave's pass split over rayon's threads.
pub fn spread_parallel<'s>(
    graph: &Csr,
    sources: &[Source],
    params: Params,
    scratch: &'s mut Scratch,
) -> &'s [f32] {
    waves_with(graph.node_count(), sources, params, scratch, |o, a| {
        graph.pull_parallel(o, a);
    })
}

/// The straightforward reference of [`spread`]: an edge list pushed wave by
/// wave. Kept for property tests and benchmarks.
#[must_use]
pub fn spread_reference(
    node_count: usize,
    edges: &[(u32, u32, f32)],
    sources: &[Source],
    params: Params,
) -> Vec<f32> {
    let mut output = vec![0f32; node_count];
    let mut activation = vec![0f32; node_count];
    for s in sources {
        output[s.node as usize] = s.output;
    }
    for _ in 0..params.waves {
        activation.iter_mut().for_each(|a| *a = 0.0);
        for &(from, to, w) in edges {
            activation[to as usize] += w * output[from as usize];
        }
        for i in 0..node_count {
            output[i] = params.decay * activation[i].min(1.0);
        }
        for s in sources {
            output[s.node as usize] = s.output;
        }
    }
    activation
}
