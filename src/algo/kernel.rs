//! Which pass of eq. (9) runs on this CPU, chosen by measurement: the
//! scalar CSR pull, the sliced form (8-wide gathers) and the packed form
//! (narrow sources and weight codes). Every one gives the CSR's bits
//! (`tests/activation_*.rs`), so the choice changes time only; sorting a
//! row's sources (faster on some graphs) changes the order of its sums and
//! so its bits, and is no choice here. Which is fastest depends on the CPU (AVX2 gathers are
//! slow on some AMD cores, fast on Intel's) and on the graph's shape:
//! [`measure`] times them all, and `crate::kernels` keeps the winner per
//! CPU model and shape.
//!
//! Architecture invariant: a layout's `pull` writes exactly what
//! [`Csr::pull`] writes.

use super::activation::Csr;
use super::activation_packed::PackedCsr;
use super::activation_sliced::SlicedCsr;
use std::time::{Duration, Instant};

/// The sliced form's sorting window.
const SIGMA: usize = 256;

/// A pass of eq. (9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kernel {
    /// [`Csr::pull`].
    Csr,
    /// [`SlicedCsr::pull`].
    Sliced,
    /// [`PackedCsr::pull`].
    Packed,
}

impl Kernel {
    /// Every kernel, in the order they are timed.
    pub const ALL: [Self; 3] = [Self::Csr, Self::Sliced, Self::Packed];

    /// The name in tables and in the cache.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Csr => "csr",
            Self::Sliced => "sliced",
            Self::Packed => "packed",
        }
    }
}

/// A graph laid out for one kernel.
#[derive(Debug, Clone)]
pub enum Layout {
    /// The CSR.
    Csr(Csr),
    /// The sliced form.
    Sliced(SlicedCsr),
    /// The packed form.
    Packed(PackedCsr),
}

impl Layout {
    /// `graph` laid out for `kernel`.
    #[must_use]
    pub fn new(kernel: Kernel, graph: &Csr) -> Self {
        match kernel {
            Kernel::Csr => Self::Csr(graph.clone()),
            Kernel::Sliced => Self::Sliced(SlicedCsr::from_csr(graph, SIGMA)),
            Kernel::Packed => Self::Packed(PackedCsr::from_csr(graph)),
        }
    }

    /// One pass of eq. (9): what [`Csr::pull`] writes.
    pub fn pull(&self, output: &[f32], next: &mut [f32]) {
        match self {
            Self::Csr(g) => g.pull(output, next),
            Self::Sliced(g) => g.pull(output, next),
            Self::Packed(g) => g.pull(output, next),
        }
    }

    /// Nodes.
    #[must_use]
    pub fn node_count(&self) -> usize {
        match self {
            Self::Csr(g) => g.node_count(),
            Self::Sliced(g) => g.node_count(),
            Self::Packed(g) => g.node_count(),
        }
    }

    /// Eq. (9)'s waves from `sources` in this layout: what
    /// [`super::activation::spread`] gives on the CSR, bit for bit.
    pub fn spread<'s>(
        &self,
        sources: &[super::activation::Source],
        params: super::activation::Params,
        scratch: &'s mut super::activation::Scratch,
    ) -> &'s [f32] {
        super::activation::waves_with(self.node_count(), sources, params, scratch, |o, n| {
            self.pull(o, n);
        })
    }
}

/// The median of `runs` passes of `layout` over a fixed input.
fn time(layout: &Layout, n: usize, runs: usize) -> Duration {
    let output: Vec<f32> = (0..n).map(|i| ((i % 97) as f32) / 97.0).collect();
    let mut next = vec![0f32; n];
    let mut times: Vec<Duration> = (0..runs.max(1))
        .map(|_| {
            let t = Instant::now();
            layout.pull(std::hint::black_box(&output), &mut next);
            std::hint::black_box(&next);
            t.elapsed()
        })
        .collect();
    times.sort_unstable();
    times[times.len() / 2]
}

/// Every kernel's median pass on `graph` (`runs` passes each, after one
/// to warm the caches), fastest first.
#[must_use]
pub fn measure(graph: &Csr, runs: usize) -> Vec<(Kernel, Duration)> {
    let n = graph.node_count();
    let mut out: Vec<(Kernel, Duration)> = Kernel::ALL
        .iter()
        .map(|&k| {
            let layout = Layout::new(k, graph);
            layout.pull(&vec![0.0; n], &mut vec![0.0; n]);
            (k, time(&layout, n, runs))
        })
        .collect();
    out.sort_by_key(|&(_, d)| d);
    out
}

/// A test graph of `n` nodes, each with `degree` incoming edges.
#[cfg(test)]
pub(crate) fn graph(n: u32, degree: u32) -> Csr {
    let edges: Vec<(u32, u32, f32)> = (0..n)
        .flat_map(|v| {
            (0..degree).map(move |k| ((v * 7 + k * 131) % n, v, ((v + k) % 10) as f32 / 10.0))
        })
        .collect();
    Csr::from_edges(n as usize, &edges)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_layout_pulls_the_csr_bits() {
        let g = graph(5_000, 9);
        let n = g.node_count();
        let output: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
        let mut want = vec![0f32; n];
        g.pull(&output, &mut want);
        for k in Kernel::ALL {
            let mut got = vec![1f32; n];
            Layout::new(k, &g).pull(&output, &mut got);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "{}", k.name());
        }
    }
}
