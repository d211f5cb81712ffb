//! The activation table of `wasn bench activation`: every graph and
//! size of [`super::bench_activation`], scipy.sparse run on the edge lists
//! just written, in the same run, and the cells both the command line and
//! `benches/activation_table.rs` print.

use super::bench_activation::{ActivationRow, RowOptions, activation_row, final_rounds};
use std::path::{Path, PathBuf};

/// The scipy peer, `benches/scipy_csr.py`, compiled in so that the binary
/// runs it from anywhere.
const SCIPY_SCRIPT: &str = include_str!("../../benches/scipy_csr.py");

/// A running `benches/scipy_csr.py --serve`: it has loaded the edge lists
/// and times list `k` on request. Stopped (stdin closed, waited for) on
/// drop.
pub struct ScipyPeer {
    child: std::process::Child,
    reply: std::io::BufReader<std::process::ChildStdout>,
    script: PathBuf,
}

impl ScipyPeer {
    /// Starts the peer on `files` (the script is written beside them);
    /// `None` when python3, numpy or scipy is missing.
    ///
    /// # Errors
    /// When the script cannot be written, or starts but fails to load.
    pub fn start(files: &[PathBuf], runs: usize) -> std::io::Result<Option<Self>> {
        use std::process::{Command, Stdio};
        let probe = Command::new(super::tools::python())
            .args(["-c", "import numpy, scipy.sparse"])
            .stderr(Stdio::null())
            .status();
        if !probe.is_ok_and(|s| s.success()) || files.is_empty() {
            return Ok(None);
        }
        let dir = files[0].parent().unwrap_or(Path::new("."));
        let script = dir.join("scipy_csr.py");
        std::fs::write(&script, SCIPY_SCRIPT)?;
        let mut child = Command::new(super::tools::python())
            .arg(&script)
            .arg("--serve")
            .arg(format!("--runs={}", runs.max(1)))
            .args(files)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()?;
        let stdout = child
            .stdout
            .take()
            .ok_or_else(|| std::io::Error::other("no stdout"))?;
        let mut peer = Self {
            child,
            reply: std::io::BufReader::new(stdout),
            script,
        };
        let first = peer.line()?;
        if first.trim() != "ready" {
            return Err(peer.error(&format!("expected \"ready\", got {first:?}")));
        }
        Ok(Some(peer))
    }

    fn line(&mut self) -> std::io::Result<String> {
        use std::io::BufRead;
        let mut line = String::new();
        if self.reply.read_line(&mut line)? == 0 {
            return Err(self.error("stopped (see its error output above)"));
        }
        Ok(line)
    }

    fn error(&self, message: &str) -> std::io::Error {
        std::io::Error::other(format!("{}: {message}", self.script.display()))
    }

    /// scipy's median pass on edge list `k`, ms (the faster of its public
    /// mat-vec and its kernel into a preallocated vector).
    ///
    /// # Errors
    /// When the peer stopped or answered something unreadable.
    pub fn time(&mut self, k: usize) -> std::io::Result<f64> {
        use std::io::Write;
        let stdin = self
            .child
            .stdin
            .as_mut()
            .ok_or_else(|| std::io::Error::other("no stdin"))?;
        writeln!(stdin, "{k}")?;
        stdin.flush()?;
        let line = self.line()?;
        line.split('\t')
            .find_map(|f| f.trim().strip_prefix("scipy_ms="))
            .and_then(|t| t.parse().ok())
            .ok_or_else(|| self.error(&format!("unreadable answer {line:?}")))
    }
}

impl Drop for ScipyPeer {
    fn drop(&mut self) {
        drop(self.child.stdin.take());
        let _ = self.child.wait();
    }
}

/// Every graph at every size: the survey of [`activation_row`], then
/// [`final_rounds`] with scipy taking its turns on the edge lists just
/// written when `peer_scipy` (the lists go to a temporary folder unless
/// `options.edge_lists` names one, and temporary ones are removed).
///
/// # Errors
/// IO errors, or a failing scipy run.
pub fn activation_table(
    edges: &[usize],
    options: &RowOptions,
    peer_scipy: bool,
    mut progress: impl FnMut(&ActivationRow),
) -> std::io::Result<Vec<ActivationRow>> {
    let temporary = peer_scipy && options.edge_lists.is_none();
    let mut options = options.clone();
    if temporary {
        let dir = std::env::temp_dir().join(format!("wasn-activation-{}", std::process::id()));
        options.edge_lists = Some(dir);
    }
    let mut rows = Vec::new();
    for &e in edges {
        for graph in ["random", "world"] {
            if !options.graphs.is_empty() && !options.graphs.iter().any(|g| g == graph) {
                continue;
            }
            let (mut row, contenders) = activation_row(graph, e, &options)?;
            let mut peer = match peer_scipy {
                true => ScipyPeer::start(&contenders.files, round_runs(options.runs))?,
                false => None,
            };
            let mut time = |k: usize| peer.as_mut().map_or(Ok(f64::NAN), |p| p.time(k));
            let scipy: Option<&mut dyn FnMut(usize) -> std::io::Result<f64>> =
                peer_scipy.then_some(&mut time);
            final_rounds(
                &mut row,
                &contenders,
                ROUNDS,
                round_runs(options.runs),
                scipy,
            )?;
            if row.scipy_ms.is_some_and(f64::is_nan) {
                (row.scipy_ms, row.scipy_best_order_ms) = (None, None);
                (row.scipy_ratio, row.scipy_best_order_ratio) = (None, None);
            }
            if temporary {
                contenders
                    .files
                    .iter()
                    .for_each(|f| drop(std::fs::remove_file(f)));
            }
            progress(&row);
            rows.push(row);
        }
    }
    if let (true, Some(dir)) = (temporary, &options.edge_lists) {
        let _ = std::fs::remove_dir_all(dir);
    }
    Ok(rows)
}

/// Rounds of [`final_rounds`]: each contender's figure is the median of
/// fifteen medians, each of a third of `--runs`, so that the contenders
/// take turns often and a burst of load on this shared machine reaches few
/// of one contender's runs only.
const ROUNDS: usize = 15;

fn round_runs(runs: usize) -> usize {
    runs.div_ceil(3).max(1)
}

/// A table: its header and its rows of cells.
pub type Table = (Vec<&'static str>, Vec<Vec<String>>);

fn f2(x: f64) -> String {
    format!("{x:.2}")
}

fn ratio(a: Option<f64>, b: f64) -> String {
    a.map_or_else(|| "-".into(), |a| f2(a / b))
}

/// The summary and the node orders, as cells.
#[must_use]
pub fn tables(rows: &[ActivationRow]) -> [Table; 2] {
    let summary = rows
        .iter()
        .map(|r| {
            vec![
                r.graph.to_owned(),
                r.edges.to_string(),
                f2(r.stream_bound_ms),
                f2(r.gather_bound_ms),
                f2(r.csr_ms),
                r.best_order.to_owned(),
                f2(r.sliced_ms),
                f2(r.best_ms),
                f2(r.streaming_ms),
                f2(r.best_ms / r.gather_bound_ms),
                f2(r.best_ms / r.stream_bound_ms),
                f2(r.csr_ms / r.best_ms),
                r.kernel.to_owned(),
                f2(r.chosen_ms),
                r.scipy_ms.map_or_else(|| "-".into(), f2),
                r.scipy_ratio.map_or_else(|| "-".into(), f2),
                r.scipy_best_order_ratio.map_or_else(|| "-".into(), f2),
                ratio(r.scipy_ms, r.sliced_ms),
                f2(r.csr_parallel_ms),
                f2(r.petgraph_ms / r.best_ms),
                f2(r.waves10_wta_ms),
                format!("{:.1}", r.bytes_per_edge),
                f2(r.u16_share),
                (if r.coded { "yes" } else { "no" }).to_owned(),
                r.panels.to_string(),
                format!("{:.1}", r.bandwidth_gbs),
            ]
        })
        .collect();
    let summary_head = vec![
        "graph",
        "edges",
        "stream bound ms",
        "gather bound ms",
        "CSR ms (given)",
        "best order",
        "sliced ms",
        "packed ms",
        "packed, streaming stores ms",
        "packed/gather",
        "packed/stream",
        "CSR/packed",
        "kernel (measured)",
        "kernel ms",
        "scipy ms (given)",
        "scipy/kernel",
        "scipy(best order)/kernel",
        "scipy/sliced",
        "CSR ×2 threads ms",
        "petgraph/packed",
        "10 waves+WTA ms",
        "bytes/edge",
        "u16 slices",
        "u8 weights",
        "panels",
        "read GB/s",
    ];
    let mut orders = Vec::new();
    for r in rows {
        for o in &r.orders {
            orders.push(vec![
                r.graph.to_owned(),
                r.edges.to_string(),
                o.order.to_owned(),
                f2(o.csr_ms),
                f2(o.csr_sorted_ms),
                f2(o.sliced_ms),
                f2(o.packed_ms),
                f2(o.panels_ms),
                f2(o.gather_ms),
                f2(o.sliced_gather_ms),
                f2(o.packed_gather_ms),
                f2(o.fill),
                f2(o.u16_share),
                format!("{:.1}", o.packed_bytes_per_edge),
            ]);
        }
    }
    let orders_head = vec![
        "graph",
        "edges",
        "order",
        "CSR ms",
        "sorted rows ms",
        "sliced ms",
        "packed ms",
        "panels ms",
        "gather ms",
        "8-wide gather ms",
        "packed gather ms",
        "slots/edge",
        "u16 slices",
        "packed bytes/edge",
    ];
    [(summary_head, summary), (orders_head, orders)]
}

/// [`tables`] as Markdown, for `docs/performance.md`.
#[must_use]
pub fn markdown(rows: &[ActivationRow]) -> String {
    let mut out = String::new();
    for (head, cells) in tables(rows) {
        if cells.is_empty() {
            continue;
        }
        out.push_str(&format!(
            "| {} |\n|{}\n",
            head.join(" | "),
            "---|".repeat(head.len())
        ));
        for row in cells {
            out.push_str(&format!("| {} |\n", row.join(" | ")));
        }
        out.push('\n');
    }
    out
}
