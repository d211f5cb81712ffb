//! The pass of eq. (9) in sliced ELLPACK form (SELL-8-σ): eight rows
//! are summed side by side, one edge of each per step, so one 8-wide gather
//! serves eight rows and short rows cost no branch each. Built from a
//! [`Csr`], it keeps every row's sources in the `Csr`'s order and adds
//! each product separately rounded, as [`Csr::pull`] does: the sums are the
//! same bits (`tests/activation_sliced.rs`).
//!
//! 16-bit weights (`half`'s f16 and bf16) and software prefetching were
//! measured in this layout and removed: neither was faster from run to run
//! (`docs/performance.md`).
//!
//! Architecture invariant: an [`SlicedCsr`] is a read-only copy; the
//! engine's `Csr` stays the one that learning changes.

use super::activation::{Csr, Params, Scratch, Source};

/// Rows summed side by side: one 256-bit vector of `f32`.
pub const LANES: usize = 8;

/// A pull-form graph in slices of [`LANES`] rows, each slice stored column
/// by column and padded to its longest row.
///
/// Invariants, set by [`SlicedCsr::from_csr`]:
/// - `starts.len() == slices + 1`, non-decreasing multiples of [`LANES`],
///   `starts[slices] == sources.len() == weights.len()`;
/// - `rows.len() == lens.len() == slices · LANES`; lane `l` of slice `c`
///   computes node `rows[c·LANES + l]` (or nothing: `u32::MAX`, length 0)
///   from its first `lens[…]` slots `starts[c] + j·LANES + l`;
/// - every node is computed by exactly one lane, every source is
///   `< node_count`, padding slots have source 0 and weight 0.
#[derive(Debug, Clone, PartialEq)]
pub struct SlicedCsr {
    node_count: usize,
    starts: Vec<u32>,
    rows: Vec<u32>,
    lens: Vec<u32>,
    sources: Vec<u32>,
    weights: Vec<f32>,
}

impl SlicedCsr {
    /// The sliced copy of `graph`. Within windows of `sigma` consecutive
    /// rows (rounded up to a multiple of [`LANES`]), rows are sorted by
    /// decreasing length before slicing, so a slice pads little; `sigma`
    /// of [`LANES`] or less keeps the rows in place.
    ///
    /// # Complexity
    /// **O(|V| log σ + |E| + padding)**.
    #[must_use]
    pub fn from_csr(graph: &Csr, sigma: usize) -> Self {
        let n = graph.node_count();
        let len = |v: u32| graph.incoming(v).count() as u32;
        let sigma = sigma.max(LANES).div_ceil(LANES) * LANES;
        let slices = n.div_ceil(LANES);
        let mut rows: Vec<u32> = (0..n as u32).collect();
        for window in rows.chunks_mut(sigma) {
            if sigma > LANES {
                // Stable: rows of equal length keep their id order.
                window.sort_by_key(|&v| std::cmp::Reverse(len(v)));
            }
        }
        rows.resize(slices * LANES, u32::MAX);
        let lens: Vec<u32> = rows
            .iter()
            .map(|&v| if v == u32::MAX { 0 } else { len(v) })
            .collect();
        let mut starts = Vec::with_capacity(slices + 1);
        starts.push(0u32);
        for lane_lens in lens.chunks(LANES) {
            let width = lane_lens.iter().copied().max().unwrap_or(0) as usize;
            let last = *starts.last().unwrap_or(&0) as usize;
            starts.push(u32::try_from(last + width * LANES).expect("over 2^32 slots"));
        }
        let total = *starts.last().unwrap_or(&0) as usize;
        let mut sources = vec![0u32; total];
        let mut weights = vec![0f32; total];
        for (c, lanes) in rows.chunks(LANES).enumerate() {
            for (l, &v) in lanes.iter().enumerate().filter(|(_, v)| **v != u32::MAX) {
                for (j, (s, w)) in graph.incoming(v).enumerate() {
                    let k = starts[c] as usize + j * LANES + l;
                    sources[k] = s;
                    weights[k] = w;
                }
            }
        }
        Self {
            node_count: n,
            starts,
            rows,
            lens,
            sources,
            weights,
        }
    }

    /// Number of nodes.
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.node_count
    }

    /// Slots stored, padding included: over the edge count, the cost of
    /// padding.
    #[must_use]
    pub fn slot_count(&self) -> usize {
        self.sources.len()
    }

    /// The share of slices whose sources all lie within `2^bits` of the
    /// slice's smallest: those whose indices would fit in `bits`-bit
    /// deltas from a per-slice base (the measure of the `u16` idea).
    #[must_use]
    pub fn narrow_share(&self, bits: u32) -> f64 {
        let slices = self.starts.len().saturating_sub(1);
        let narrow = self
            .starts
            .windows(2)
            .filter(|r| {
                let s = &self.sources[r[0] as usize..r[1] as usize];
                let (lo, hi) = s
                    .iter()
                    .fold((u32::MAX, 0), |(a, b), &x| (a.min(x), b.max(x)));
                s.is_empty() || u64::from(hi - lo) < 1u64 << bits
            })
            .count();
        narrow as f64 / slices.max(1) as f64
    }

    /// Bytes the pass streams: slots (source and weight), lane rows and
    /// lengths, slice starts.
    #[must_use]
    pub fn bytes(&self) -> usize {
        self.sources.len() * 8 + self.rows.len() * 8 + self.starts.len() * 4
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
        if x86::has_features() {
            // SAFETY: the CPU has the features checked just above, and the
            // invariants of `SlicedCsr` bound every index (see `x86`).
            unsafe { x86::pull(self, output, next) };
            return;
        }
        self.pull_scalar(output, next);
    }

    /// [`SlicedCsr::pull`] without SIMD: the same order, the same sums.
    pub fn pull_scalar(&self, output: &[f32], next: &mut [f32]) {
        assert_eq!(output.len(), self.node_count);
        assert_eq!(next.len(), self.node_count);
        for (c, lanes) in self.rows.chunks(LANES).enumerate() {
            let lo = self.starts[c] as usize;
            for (l, &v) in lanes.iter().enumerate().filter(|(_, v)| **v != u32::MAX) {
                let mut sum = 0f32;
                for j in 0..self.lens[c * LANES + l] as usize {
                    let k = lo + j * LANES + l;
                    sum += self.weights[k] * output[self.sources[k] as usize];
                }
                next[v as usize] = sum;
            }
        }
    }

    /// The gather floor of this layout: the same slices and the same 8-wide
    /// gathers, without weights or multiply-add. Returns a checksum so the
    /// gathers cannot be optimised away.
    #[must_use]
    pub fn gather_bound(&self, output: &[f32]) -> u32 {
        assert_eq!(output.len(), self.node_count);
        #[cfg(target_arch = "x86_64")]
        if x86::has_features() {
            // SAFETY: as in `pull`.
            return unsafe { x86::gather(self, output) };
        }
        self.sources
            .iter()
            .fold(0u32, |acc, &s| acc ^ output[s as usize].to_bits())
    }
}

/// [`super::activation::spread`] over a sliced graph: the same waves, the
/// same output rule, and (for `f32` weights) the same bits.
pub fn spread_sliced<'s>(
    graph: &SlicedCsr,
    sources: &[Source],
    params: Params,
    scratch: &'s mut Scratch,
) -> &'s [f32] {
    super::activation::waves_with(graph.node_count(), sources, params, scratch, |o, n| {
        graph.pull(o, n)
    })
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! The AVX2 kernels. Every slot index is `< sources.len()` (slices end
    //! at `starts[c + 1]`), every source `< node_count == output.len()`,
    //! and lanes without a row have length 0, so their gathers are masked
    //! off and nothing is written for them.

    use super::{LANES, SlicedCsr};
    use std::arch::x86_64::*;

    pub(super) fn has_features() -> bool {
        std::is_x86_feature_detected!("avx2")
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn pull(g: &SlicedCsr, output: &[f32], next: &mut [f32]) {
        let base = output.as_ptr();
        let mut sums = [0f32; LANES];
        for c in 0..g.rows.len() / LANES {
            // SAFETY: see the module comment.
            unsafe {
                let lens = _mm256_loadu_si256(g.lens.as_ptr().add(c * LANES).cast());
                let (lo, hi) = (g.starts[c] as usize, g.starts[c + 1] as usize);
                let mut sum = _mm256_setzero_ps();
                let mut step = _mm256_setzero_si256();
                let mut k = lo;
                while k < hi {
                    let idx = _mm256_loadu_si256(g.sources.as_ptr().add(k).cast());
                    let live = _mm256_castsi256_ps(_mm256_cmpgt_epi32(lens, step));
                    let x = _mm256_mask_i32gather_ps::<4>(_mm256_setzero_ps(), base, idx, live);
                    let w = _mm256_loadu_ps(g.weights.as_ptr().add(k));
                    // eq. (9), w_ij · O_j rounded, then added: no FMA, as in
                    // `Csr::pull`. A padded lane adds 0 · 0 = +0.
                    sum = _mm256_add_ps(sum, _mm256_mul_ps(w, x));
                    step = _mm256_sub_epi32(step, _mm256_set1_epi32(-1));
                    k += LANES;
                }
                _mm256_storeu_ps(sums.as_mut_ptr(), sum);
            }
            for (l, &s) in sums.iter().enumerate() {
                let v = g.rows[c * LANES + l];
                if v != u32::MAX {
                    next[v as usize] = s;
                }
            }
        }
    }

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn gather(g: &SlicedCsr, output: &[f32]) -> u32 {
        let base = output.as_ptr();
        let mut acc = _mm256_setzero_si256();
        for c in 0..g.rows.len() / LANES {
            // SAFETY: see the module comment.
            unsafe {
                let lens = _mm256_loadu_si256(g.lens.as_ptr().add(c * LANES).cast());
                let (lo, hi) = (g.starts[c] as usize, g.starts[c + 1] as usize);
                let mut step = _mm256_setzero_si256();
                let mut k = lo;
                while k < hi {
                    let idx = _mm256_loadu_si256(g.sources.as_ptr().add(k).cast());
                    let live = _mm256_cmpgt_epi32(lens, step);
                    let x = _mm256_mask_i32gather_epi32::<4>(
                        _mm256_setzero_si256(),
                        base.cast(),
                        idx,
                        live,
                    );
                    acc = _mm256_xor_si256(acc, x);
                    step = _mm256_sub_epi32(step, _mm256_set1_epi32(-1));
                    k += LANES;
                }
            }
        }
        let mut lanes = [0u32; LANES];
        // SAFETY: an 8-lane store into 8 u32.
        unsafe { _mm256_storeu_si256(lanes.as_mut_ptr().cast(), acc) };
        lanes.iter().fold(0, |a, &b| a ^ b)
    }
}
