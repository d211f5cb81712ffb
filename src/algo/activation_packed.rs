//! The pass of eq. (9) in a packed sliced form: [`super::activation_sliced`]
//! with fewer bytes per edge, since at 1e7 edges that pass runs at the
//! streaming bound. Slice `c` is rows `8c … 8c+7` as numbered (no row or
//! length array; a graph numbered in slice order first, as the benchmarks'
//! `workload::activation_order::slice_order` does, pads least); a slice whose sources lie in
//! two windows of 2^15 ids stores each as a `u16` (bit 15 the window, the
//! rest the offset from the window's base); and a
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

/// `bases[c][0]` of a slice stored with `u32` sources.
const WIDE: u32 = u32::MAX;

/// The span of one window of `u16` sources: bit 15 picks the window.
const WINDOW: u32 = 1 << 15;

/// The weights of the slots: the `f32`s, or codes into a table of them.
#[derive(Debug, Clone, PartialEq)]
enum Weights {
    Full(Vec<f32>),
    /// `table` has 256 entries (unused ones 0), so any `u8` code is in it.
    Coded {
        table: Vec<f32>,
        codes: Vec<u8>,
    },
}

/// A pull-form graph in slices of [`LANES`] consecutive rows, each stored
/// column by column and padded to its longest row.
///
/// Invariants of each panel, set by [`PackedCsr::with_panel`]:
/// - `slots.len() == bases.len() + 1`, `slots` are non-decreasing
///   multiples of [`LANES`], `slots[last]` is the panel's slot count;
/// - slice `c` has `(slots[c+1] - slots[c]) / LANES` steps; its sources
///   follow the previous slices' in `wide` when `bases[c][0] == WIDE`, else
///   in `narrow` as `u16` codes `v` (`bases[c][0] + v` below 2^15,
///   `bases[c][1] + v - 2^15` from it), one per slot, each `< node_count`;
/// - lane `l` of slice `c` computes node `8c + l`; slots past a row's end
///   repeat its last source (or the slice's first base) with weight `+0`.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedCsr {
    node_count: usize,
    /// Panel `p` holds the sources in `[p · width, (p+1) · width)`, each
    /// row's in its `Csr` order; a row's sum runs through the panels in
    /// turn, so a pass gathers from one cache-sized range at a time.
    panels: Vec<Panel>,
}

/// One panel's slices (the invariants of [`PackedCsr`]).
#[derive(Debug, Clone, PartialEq)]
struct Panel {
    slots: Vec<u32>,
    /// Per slice, the bases of its two windows of `u16` sources, or
    /// `[WIDE, _]`.
    bases: Vec<[u32; 2]>,
    narrow: Vec<u16>,
    wide: Vec<u32>,
    weights: Weights,
}

/// Sources per panel of [`PackedCsr::from_csr`]: 2^19 nodes, whose outputs
/// (2 MiB) stay in this machine's L2 (4 MiB) beside the streamed arrays.
pub const PANEL: usize = 1 << 19;

impl PackedCsr {
    /// The packed copy of `graph`, rows sliced as numbered, in panels of
    /// [`PANEL`] sources when every row's sources visit the panels in
    /// order (sorted rows do), else in one.
    ///
    /// # Complexity
    /// **O(panels · |V| + |E| + padding)**.
    ///
    /// # Panics
    /// When the graph has 2^31 nodes or more (the gathers' indices are
    /// signed) or a panel over 2^32 slots.
    #[must_use]
    pub fn from_csr(graph: &Csr) -> Self {
        Self::with_panel(graph, PANEL)
    }

    /// [`PackedCsr::from_csr`] with panels of `width` sources (`usize::MAX`:
    /// one panel).
    #[must_use]
    pub fn with_panel(graph: &Csr, width: usize) -> Self {
        let n = graph.node_count();
        assert!(n < 1 << 31, "over 2^31 nodes");
        let mut width = width.clamp(1, n.max(1));
        let in_order = (0..n as u32).all(|v| {
            let mut last = 0;
            graph.incoming(v).all(|(s, _)| {
                let p = s as usize / width;
                std::mem::replace(&mut last, p) <= p
            })
        });
        if !in_order {
            width = n.max(1);
        }
        let table = code_table(graph);
        let panels = (0..n.div_ceil(width).max(1))
            .map(|p| Panel::build(graph, p * width..(p + 1) * width, table.as_ref()))
            .collect();
        Self {
            node_count: n,
            panels,
        }
    }

    /// Number of nodes.
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.node_count
    }

    /// Number of panels.
    #[must_use]
    pub fn panel_count(&self) -> usize {
        self.panels.len()
    }

    /// Slots stored, padding included.
    #[must_use]
    pub fn slot_count(&self) -> usize {
        self.panels.iter().map(Panel::slot_count).sum()
    }

    /// The share of slices (over all panels) stored with `u16` sources.
    #[must_use]
    pub fn narrow_share(&self) -> f64 {
        let bases = self.panels.iter().flat_map(|p| &p.bases);
        let narrow = bases.clone().filter(|b| b[0] != WIDE).count();
        narrow as f64 / bases.count().max(1) as f64
    }

    /// Whether the weights are stored as `u8` codes.
    #[must_use]
    pub fn coded(&self) -> bool {
        matches!(self.panels[0].weights, Weights::Coded { .. })
    }

    /// Bytes the pass streams: sources, weights (and their table), slice
    /// starts, bases and offsets, and `next` read back by every panel but
    /// the first.
    #[must_use]
    pub fn bytes(&self) -> usize {
        let panels: usize = self.panels.iter().map(Panel::bytes).sum();
        panels + (self.panels.len() - 1) * 8 * self.node_count
    }

    /// One pass of eq. (9), `next[i] = Σ_j w_ij · output[j]`, each row
    /// summed in its `Csr` order, each product rounded before its add.
    ///
    /// # Complexity
    /// **O(panels · |V| + slots)**, one 8-wide gather per step of a slice.
    pub fn pull(&self, output: &[f32], next: &mut [f32]) {
        self.pull_stores(output, next, false);
    }

    /// [`PackedCsr::pull`], the last panel's sums stored around the caches
    /// (non-temporal stores, where `next` is 16-byte aligned) when
    /// `streaming`: the same bits either way, and no read of `next`'s lines
    /// for ownership. Not the default: on this machine it was faster in one
    /// run and slower in five (`docs/performance.md`).
    pub fn pull_stores(&self, output: &[f32], next: &mut [f32], streaming: bool) {
        let stream = streaming;
        assert_eq!(output.len(), self.node_count);
        assert_eq!(next.len(), self.node_count);
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            let aligned = next.as_ptr().align_offset(16) == 0;
            let last = self.panels.len() - 1;
            for (p, panel) in self.panels.iter().enumerate() {
                let mode = (p == 0, stream && aligned && p == last);
                // SAFETY: the CPU has AVX2 (checked just above), and the
                // invariants of `PackedCsr` bound every index (see `x86`).
                unsafe { x86::pull(panel, output, next, mode) };
            }
            return;
        }
        let _ = stream;
        self.pull_scalar(output, next);
    }

    /// [`PackedCsr::pull`] without SIMD: the same slots, the same sums.
    pub fn pull_scalar(&self, output: &[f32], next: &mut [f32]) {
        assert_eq!(output.len(), self.node_count);
        assert_eq!(next.len(), self.node_count);
        for (p, panel) in self.panels.iter().enumerate() {
            panel.each_slice(|c, lo, sources| {
                for (l, slot) in next.iter_mut().skip(c * LANES).take(LANES).enumerate() {
                    let mut sum = if p == 0 { 0f32 } else { *slot };
                    for k in (l..sources.len()).step_by(LANES) {
                        sum += panel.weight(lo + k) * output[sources[k] as usize];
                    }
                    *slot = sum;
                }
            });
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
            return self
                .panels
                .iter()
                .fold(0, |acc, p| acc ^ unsafe { x86::gather(p, output) });
        }
        let mut acc = 0u32;
        for p in &self.panels {
            p.each_slice(|_, _, sources| {
                for &s in sources {
                    acc ^= output[s as usize].to_bits();
                }
            });
        }
        acc
    }
}

impl Panel {
    /// The slices of `graph`'s rows restricted to sources in `range`.
    fn build(
        graph: &Csr,
        range: std::ops::Range<usize>,
        table: Option<&(Vec<f32>, HashMap<u32, u8>)>,
    ) -> Self {
        let n = graph.node_count();
        let slices = n.div_ceil(LANES);
        let mut p = Self {
            slots: Vec::with_capacity(slices + 1),
            bases: Vec::with_capacity(slices),
            narrow: Vec::new(),
            wide: Vec::new(),
            weights: match table {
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
                    let incoming = graph.incoming(v as u32);
                    row.extend(incoming.filter(|(s, _)| range.contains(&(*s as usize))));
                }
            }
            p.push_slice(&rows, table.map(|(_, m)| m));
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
        // The second window starts at the first source past the first's.
        let second = rows
            .iter()
            .flatten()
            .map(|e| e.0)
            .filter(|&s| s - base >= WINDOW)
            .min()
            .unwrap_or(base);
        let narrow = hi < second.saturating_add(WINDOW);
        self.bases
            .push(if narrow { [base, second] } else { [WIDE, 0] });
        for j in 0..width {
            for row in rows {
                let (s, w) = match row.get(j) {
                    Some(&e) => e,
                    None => (row.last().map_or(base, |e| e.0), 0.0),
                };
                if !narrow {
                    self.wide.push(s);
                } else if s - base < WINDOW {
                    self.narrow.push((s - base) as u16);
                } else {
                    self.narrow.push((WINDOW + s - second) as u16);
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

    fn slot_count(&self) -> usize {
        *self.slots.last().unwrap_or(&0) as usize
    }

    fn bytes(&self) -> usize {
        let weights = match &self.weights {
            Weights::Full(f) => f.len() * 4,
            Weights::Coded { table, codes } => table.len() * 4 + codes.len(),
        };
        self.narrow.len() * 2 + self.wide.len() * 4 + weights + self.slots.len() * 12
    }

    /// `f(c, first slot, sources in slot order)` for each slice `c`: the
    /// sequential walk the kernels make.
    fn each_slice(&self, mut f: impl FnMut(usize, usize, &[u32])) {
        let (mut narrow, mut wide, mut sources) = (0, 0, Vec::new());
        for c in 0..self.bases.len() {
            let (lo, hi) = (self.slots[c] as usize, self.slots[c + 1] as usize);
            sources.clear();
            if let [WIDE, _] = self.bases[c] {
                sources.extend_from_slice(&self.wide[wide..wide + hi - lo]);
                wide += hi - lo;
            } else {
                let [first, second] = self.bases[c];
                let codes = &self.narrow[narrow..narrow + hi - lo];
                sources.extend(codes.iter().map(|&v| match u32::from(v) {
                    v if v < WINDOW => first + v,
                    v => second + v - WINDOW,
                }));
                narrow += hi - lo;
            }
            f(c, lo, &sources);
        }
    }

    fn weight(&self, slot: usize) -> f32 {
        match &self.weights {
            Weights::Full(f) => f[slot],
            Weights::Coded { table, codes } => table[codes[slot] as usize],
        }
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
