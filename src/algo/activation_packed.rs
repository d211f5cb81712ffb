//! The pass of eq. (9) in a packed sliced form (#15): [`super::activation_sliced`]
//! with fewer bytes per edge, since at 1e7 edges that pass runs at the
//! streaming bound. Slice `c` is rows `8c … 8c+7` as numbered (no row or
//! length array: callers number nodes in slice order first,
//! [`super::activation_order::slice_order`]); a slice whose sources lie
//! within 2^16 of its smallest stores them as `u16` offsets from it; and a
//! graph with at most 256 distinct weights stores each as a `u8` code into
//! a table of the exact `f32`s. Nothing is rounded: every product and every
//! add is `Csr::pull`'s, in its order (`tests/activation_packed.rs`).
//!
//! Padding slots repeat their lane's last source with weight 0, so the
//! gathers need no mask: each adds `0 · O_j = ±0`, which leaves a sum of
//! `Csr::pull` unchanged (such a sum is never `-0`). This holds for finite
//! outputs, which eq. (9)'s are (in \[0,1\]).
//!
//! Architecture invariant: a [`PackedCsr`] is a read-only copy; the
//! engine's `Csr` stays the one that learning changes.

use super::activation::{Csr, Params, Scratch, Source};
use std::collections::HashMap;

/// Rows summed side by side: one 256-bit vector of `f32`.
pub const LANES: usize = 8;

/// `bases[c]` of a slice stored with `u32` sources.
const WIDE: u32 = u32::MAX;

/// The weights of the slots: the `f32`s, or codes into a table of them.
#[derive(Debug, Clone, PartialEq)]
enum Weights {
    Full(Vec<f32>),
    /// `table` has 256 entries (unused ones 0), so any `u8` code is in it.
    Coded { table: Vec<f32>, codes: Vec<u8> },
}

/// A pull-form graph in slices of [`LANES`] consecutive rows, each stored
/// column by column and padded to its longest row.
///
/// Invariants, set by [`PackedCsr::from_csr`]:
/// - `slots.len() == bases.len() + 1 == at.len() + 1`, `slots` are
///   non-decreasing multiples of [`LANES`], `slots[last]` is the slot count;
/// - slice `c` has `(slots[c+1] - slots[c]) / LANES` steps; its sources are
///   `narrow[at[c] ..]` added to `bases[c]`, or `wide[at[c] ..]` when
///   `bases[c] == WIDE`, one per slot, each `< node_count`;
/// - lane `l` of slice `c` computes node `8c + l`; slots past a row's end
///   repeat its last source (or the slice's base) with weight `+0`.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedCsr {
    node_count: usize,
    slots: Vec<u32>,
    bases: Vec<u32>,
    at: Vec<u32>,
    narrow: Vec<u16>,
    wide: Vec<u32>,
    weights: Weights,
}

impl PackedCsr {
    /// The packed copy of `graph`, rows sliced as numbered.
    ///
    /// # Complexity
    /// **O(|V| + |E| + padding)**.
    ///
    /// # Panics
    /// When the graph has 2^31 nodes or more (the gathers' indices are
    /// signed) or over 2^32 slots.
    #[must_use]
    pub fn from_csr(graph: &Csr) -> Self {
        let n = graph.node_count();
        assert!(n < 1 << 31, "over 2^31 nodes");
        let slices = n.div_ceil(LANES);
        let table = code_table(graph);
        let mut p = Self {
            node_count: n,
            slots: Vec::with_capacity(slices + 1),
            bases: Vec::with_capacity(slices),
            at: Vec::with_capacity(slices),
            narrow: Vec::new(),
            wide: Vec::new(),
            weights: match &table {
                Some((t, _)) => Weights::Coded {
                    table: t.clone(),
                    codes: Vec::new(),
                },
                None => Weights::Full(Vec::new()),
            },
        };
        p.slots.push(0);
        let mut rows: Vec<Vec<(u32, f32)>> = vec![Vec::new(); LANES];
        for c in 0..slices {
            for (l, row) in rows.iter_mut().enumerate() {
                row.clear();
                let v = c * LANES + l;
                if v < n {
                    row.extend(graph.incoming(v as u32));
                }
            }
            p.push_slice(&rows, table.as_ref().map(|(_, m)| m));
        }
        p
    }

    /// Appends one slice of [`LANES`] rows.
    fn push_slice(&mut self, rows: &[Vec<(u32, f32)>], codes: Option<&HashMap<u32, u8>>) {
        let width = rows.iter().map(Vec::len).max().unwrap_or(0);
        let (lo, hi) = rows
            .iter()
            .flatten()
            .fold((u32::MAX, 0), |(a, b), &(s, _)| (a.min(s), b.max(s)));
        let base = if lo > hi { 0 } else { lo };
        let narrow = hi.saturating_sub(base) <= u32::from(u16::MAX);
        self.bases.push(if narrow { base } else { WIDE });
        let at = if narrow { self.narrow.len() } else { self.wide.len() };
        self.at.push(u32::try_from(at).expect("over 2^32 slots"));
        for j in 0..width {
            for row in rows {
                let (s, w) = match row.get(j) {
                    Some(&e) => e,
                    None => (row.last().map_or(base, |e| e.0), 0.0),
                };
                if narrow {
                    self.narrow.push((s - base) as u16);
                } else {
                    self.wide.push(s);
                }
                match (&mut self.weights, codes) {
                    (Weights::Coded { codes: c, .. }, Some(m)) => c.push(m[&w.to_bits()]),
                    (Weights::Full(f), _) => f.push(w),
                    (Weights::Coded { .. }, None) => unreachable!("a code table was built"),
                }
            }
        }
        let last = *self.slots.last().unwrap_or(&0) as usize;
        self.slots
            .push(u32::try_from(last + width * LANES).expect("over 2^32 slots"));
    }

    /// Number of nodes.
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.node_count
    }

    /// Slots stored, padding included.
    #[must_use]
    pub fn slot_count(&self) -> usize {
        *self.slots.last().unwrap_or(&0) as usize
    }

    /// The share of slices stored with `u16` sources.
    #[must_use]
    pub fn narrow_share(&self) -> f64 {
        let narrow = self.bases.iter().filter(|&&b| b != WIDE).count();
        narrow as f64 / self.bases.len().max(1) as f64
    }

    /// Whether the weights are stored as `u8` codes.
    #[must_use]
    pub fn coded(&self) -> bool {
        matches!(self.weights, Weights::Coded { .. })
    }

    /// Bytes the pass streams: sources, weights (and their table), slice
    /// starts, bases and offsets.
    #[must_use]
    pub fn bytes(&self) -> usize {
        let weights = match &self.weights {
            Weights::Full(f) => f.len() * 4,
            Weights::Coded { table, codes } => table.len() * 4 + codes.len(),
        };
        self.narrow.len() * 2 + self.wide.len() * 4 + weights + self.slots.len() * 12
    }

    /// One pass of eq. (9), `next[i] = Σ_j w_ij · output[j]`, each row
    /// summed in its `Csr` order, each product rounded before its add.
    ///
    /// # Complexity
    /// **O(|V| + slots)**, one 8-wide gather per step of a slice.
    pub fn pull(&self, output: &[f32], next: &mut [f32]) {
        assert_eq!(output.len(), self.node_count);
        assert_eq!(next.len(), self.node_count);
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above), and the
            // invariants of `PackedCsr` bound every index (see `x86`).
            unsafe { x86::pull(self, output, next) };
            return;
        }
        self.pull_scalar(output, next);
    }

    /// Slice `c`'s source at slot `k` (counted from the slice's start).
    fn source(&self, c: usize, k: usize) -> u32 {
        let at = self.at[c] as usize + k;
        match self.bases[c] {
            WIDE => self.wide[at],
            base => base + u32::from(self.narrow[at]),
        }
    }

    fn weight(&self, slot: usize) -> f32 {
        match &self.weights {
            Weights::Full(f) => f[slot],
            Weights::Coded { table, codes } => table[codes[slot] as usize],
        }
    }

    /// [`PackedCsr::pull`] without SIMD: the same slots, the same sums.
    pub fn pull_scalar(&self, output: &[f32], next: &mut [f32]) {
        assert_eq!(output.len(), self.node_count);
        assert_eq!(next.len(), self.node_count);
        for c in 0..self.bases.len() {
            let (lo, hi) = (self.slots[c] as usize, self.slots[c + 1] as usize);
            for (l, slot) in next.iter_mut().skip(c * LANES).take(LANES).enumerate() {
                let mut sum = 0f32;
                for k in (l..hi - lo).step_by(LANES) {
                    sum += self.weight(lo + k) * output[self.source(c, k) as usize];
                }
                *slot = sum;
            }
        }
    }

    /// The gather floor of this layout: the same index arrays and 8-wide
    /// gathers, without weights or multiply-add. Returns a checksum so the
    /// gathers cannot be optimised away.
    #[must_use]
    pub fn gather_bound(&self, output: &[f32]) -> u32 {
        assert_eq!(output.len(), self.node_count);
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: as in `pull`.
            return unsafe { x86::gather(self, output) };
        }
        (0..self.bases.len())
            .flat_map(|c| (0..(self.slots[c + 1] - self.slots[c]) as usize).map(move |k| (c, k)))
            .fold(0u32, |acc, (c, k)| {
                acc ^ output[self.source(c, k) as usize].to_bits()
            })
    }
}

/// The exact weights of `graph` and padding's `+0` as a table of 256 with
/// each one's code, or `None` when there are more than 256.
fn code_table(graph: &Csr) -> Option<(Vec<f32>, HashMap<u32, u8>)> {
    let mut table = vec![0f32];
    let mut codes = HashMap::from([(0f32.to_bits(), 0u8)]);
    for v in 0..graph.node_count() as u32 {
        for (_, w) in graph.incoming(v) {
            if let std::collections::hash_map::Entry::Vacant(e) = codes.entry(w.to_bits()) {
                e.insert(u8::try_from(table.len()).ok()?);
                table.push(w);
            }
        }
    }
    table.resize(256, 0.0);
    Some((table, codes))
}

/// [`super::activation::spread`] over a packed graph: the same waves, the
/// same output rule, and the same bits.
pub fn spread_packed<'s>(
    graph: &PackedCsr,
    sources: &[Source],
    params: Params,
    scratch: &'s mut Scratch,
) -> &'s [f32] {
    super::activation::waves_with(graph.node_count(), sources, params, scratch, |o, n| {
        graph.pull(o, n)
    })
}

#[cfg(target_arch = "x86_64")]
mod x86;
