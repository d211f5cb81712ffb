//! The activation table of `wasn bench activation` in a release build that
//! needs no RocksDB: every node order and layout, the gather and
//! streaming floors, and scipy.sparse on the same edge lists in the same
//! run, printed as Markdown for `docs/performance.md`.
//!
//! ```sh
//! cargo bench --no-default-features --features workload \
//!     --bench activation_table -- --edges 100000,1000000,10000000 --peer-scipy
//! ```
//! Flags: `--edges N,N,…`, `--runs N` (median of, default 9), `--sigma N`
//! (the sliced form's sorting window, default 256), `--graphs
//! random,world` (both unless given), `--peer-scipy`,
//! `--json FILE` (the rows as JSON too). Others (cargo's `--bench`) are
//! ignored.

use wasn::workload::bench_activation::RowOptions;
use wasn::workload::bench_activation_peer::{activation_table, markdown};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut edges = vec![100_000, 1_000_000];
    let mut options = RowOptions {
        runs: 9,
        sigma: 256,
        edge_lists: None,
        graphs: Vec::new(),
    };
    let (mut peer, mut json) = (false, None);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--edges" => {
                let list = args.next().ok_or("--edges needs a list")?;
                edges = list.split(',').map(str::parse).collect::<Result<_, _>>()?;
            }
            "--runs" => options.runs = args.next().ok_or("--runs needs N")?.parse()?,
            "--sigma" => options.sigma = args.next().ok_or("--sigma needs N")?.parse()?,
            "--graphs" => {
                let list = args.next().ok_or("--graphs needs a list")?;
                options.graphs = list.split(',').map(str::to_owned).collect();
            }
            "--peer-scipy" => peer = true,
            "--json" => json = Some(args.next().ok_or("--json needs a file")?),
            _ => {}
        }
    }
    let rows = activation_table(&edges, &options, peer, |r| {
        eprintln!("{} {}: done", r.graph, r.edges);
    })?;
    println!("{}", markdown(&rows));
    if let Some(path) = json {
        std::fs::write(path, serde_json::to_string_pretty(&rows)?)?;
    }
    Ok(())
}
