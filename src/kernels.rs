//! The activation kernel this CPU runs for a graph of a shape, chosen by
//! measurement once ([`crate::algo::kernel::measure`]) and kept per CPU
//! model and shape in a small JSON file (`$XDG_CACHE_HOME/wasn/kernels.json`,
//! else `~/.cache/wasn/`), so that a robot whose integrator bought an AMD
//! box, an Intel NUC or an ARM board runs its fastest pass.
//!
//! Architecture invariant: the cache only ever names a kernel of
//! [`Kernel::ALL`]; a cache that cannot be read or written costs the
//! measurement again, never a wrong pass (every kernel gives the CSR's bits).

use crate::algo::activation::Csr;
pub use crate::algo::kernel::{Kernel, Layout};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Graphs below this many edges are pulled by the scalar CSR: building
/// another layout costs more than it saves (a BoP has hundreds of edges).
pub const MEASURE_FROM_EDGES: usize = 1 << 16;

/// This CPU's model, as the kernel cache keys it (`/proc/cpuinfo`'s
/// `model name`, else the architecture).
#[must_use]
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|info| {
            info.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_owned())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_owned())
}

/// A graph's shape, as the cache keys it: its size and mean in-degree,
/// each rounded to a power of two.
#[must_use]
pub fn shape(graph: &Csr) -> String {
    let n = graph.node_count().max(1);
    let e = graph.edge_count();
    let log = |x: usize| usize::BITS - x.max(1).leading_zeros();
    format!("2^{} nodes, degree 2^{}", log(n), log(e / n))
}

fn cache_file() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
    Some(base.join("wasn").join("kernels.json"))
}

type Cache = BTreeMap<String, Kernel>;

fn read_cache(file: Option<&Path>) -> Cache {
    file.and_then(|f| std::fs::read(f).ok())
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default()
}

/// The kernel for `graph` on this CPU: the scalar CSR below
/// [`MEASURE_FROM_EDGES`]; else the one cached for this CPU model and
/// shape, or, the first time, the fastest of
/// [`measure`](crate::algo::kernel::measure) (then cached; a
/// cache that cannot be written only costs the measurement again).
#[must_use]
pub fn choose(graph: &Csr) -> Kernel {
    choose_cached_in(graph, cache_file().as_deref())
}

/// [`choose`] with the cache in `file` (none: measured every time).
#[must_use]
pub fn choose_cached_in(graph: &Csr, file: Option<&Path>) -> Kernel {
    if graph.edge_count() < MEASURE_FROM_EDGES {
        return Kernel::Csr;
    }
    let key = format!("{} | {}", cpu_model(), shape(graph));
    let mut cache = read_cache(file);
    if let Some(&k) = cache.get(&key) {
        return k;
    }
    let best = crate::algo::kernel::measure(graph, 3)
        .first()
        .map_or(Kernel::Csr, |&(k, _)| k);
    cache.insert(key, best);
    if let Some(f) = file {
        let written = f
            .parent()
            .map(std::fs::create_dir_all)
            .and_then(Result::ok)
            .and_then(|()| serde_json::to_vec_pretty(&cache).ok())
            .map(|b| {
                // Written aside and renamed: a reader never sees half a file.
                let tmp = f.with_extension(format!("json.{}", std::process::id()));
                std::fs::write(&tmp, b).and_then(|()| std::fs::rename(&tmp, f))
            });
        drop(written);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algo::kernel::graph;

    #[test]
    fn a_small_graph_runs_the_scalar_csr_and_a_large_one_is_measured_and_cached() {
        let dir = std::env::temp_dir().join(format!("wasn-kernels-{}", std::process::id()));
        let file = dir.join("wasn").join("kernels.json");
        assert_eq!(choose_cached_in(&graph(100, 3), Some(&file)), Kernel::Csr);
        assert!(!file.exists(), "a small graph is not measured");
        let big = graph(20_000, 8);
        let first = choose_cached_in(&big, Some(&file));
        let cached: Cache =
            serde_json::from_slice(&std::fs::read(&file).expect("written")).expect("JSON");
        assert_eq!(cached.values().copied().collect::<Vec<_>>(), [first]);
        assert!(cached.keys().all(|k| k.contains(&shape(&big))));
        // Another kernel written for the shape is what is read back.
        let other = Kernel::ALL
            .into_iter()
            .find(|&k| k != first)
            .expect("three");
        let key = cached.keys().next().expect("one").clone();
        std::fs::write(
            &file,
            serde_json::to_vec(&Cache::from([(key, other)])).expect("JSON"),
        )
        .expect("written");
        assert_eq!(
            choose_cached_in(&big, Some(&file)),
            other,
            "read from the cache"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
