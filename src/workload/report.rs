//! The files of a `wasn bench tasks` run: CSV and JSON, and the summary
//! rows of outside agents read back from their CSV. Formatting only; the
//! simulation is `tasks.rs`, the plots `plot.rs`.

use super::WorkloadError;
use super::tasks::{Cell, Grid, Summary};
use std::io::Write;
use std::path::Path;

/// The columns of `results.csv`, which outside agents write too.
pub const COLUMNS: &str = "world,rooms,p_move,p_fp,p_confuse,agent,episodes,success,success_low,success_high,cost,cost_ratio,cost_ratio_moved,cost_ratio_still,moved_episodes,epistemic,wrong_declarations,infeasible,pointless,fp_failures,latency_p50_ms,latency_p99_ms";

fn csv_row(r: &Summary) -> String {
    let c = &r.cell;
    format!(
        "{},{},{},{},{},{},{},{:.4},{:.4},{:.4},{:.3},{:.3},{:.3},{:.3},{},{:.3},{:.4},{:.3},{:.3},{},{:.3},{:.3}",
        if c.household {
            "household"
        } else {
            "independent"
        },
        c.rooms,
        c.p_move,
        c.p_fp,
        c.p_confuse,
        r.agent,
        r.episodes,
        r.success,
        r.success_low,
        r.success_high,
        r.cost,
        r.cost_ratio,
        r.cost_ratio_moved,
        r.cost_ratio_still,
        r.moved_episodes,
        r.epistemic,
        r.wrong_declarations,
        r.infeasible,
        r.pointless,
        r.fp_failures,
        r.latency_p50_ms,
        r.latency_p99_ms
    )
}

/// Writes `results.csv`, `results.json` and the SVG plots into `dir`.
///
/// # Errors
/// IO or plotting failures.
pub fn write(dir: &Path, grid: &Grid, rows: &[Summary]) -> Result<(), WorkloadError> {
    std::fs::create_dir_all(dir)?;
    let mut csv = std::io::BufWriter::new(std::fs::File::create(dir.join("results.csv"))?);
    writeln!(csv, "{COLUMNS}")?;
    for r in rows {
        writeln!(csv, "{}", csv_row(r))?;
    }
    csv.flush()?;
    serde_json::to_writer_pretty(
        std::io::BufWriter::new(std::fs::File::create(dir.join("results.json"))?),
        &serde_json::json!({ "grid": grid, "results": rows }),
    )?;
    super::plot::all(dir, grid, rows)
}

/// Reads summary rows in the columns of `results.csv` (an outside agent's,
/// e.g. `benches/pomdp_search.py --summary`).
///
/// # Errors
/// IO failures, a header other than [`COLUMNS`], or a malformed row
/// (`WorkloadError::Peer` with its line).
pub fn read_peer(path: &Path) -> Result<Vec<Summary>, WorkloadError> {
    let text = std::fs::read_to_string(path)?;
    let bad = |line: usize, message: String| WorkloadError::Peer {
        path: path.to_owned(),
        line,
        message,
    };
    let mut lines = text.lines();
    if lines.next().map(str::trim) != Some(COLUMNS) {
        return Err(bad(1, "the header is not that of results.csv".into()));
    }
    let mut out = Vec::new();
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        out.push(parse_row(line).map_err(|m| bad(i + 2, m))?);
    }
    Ok(out)
}

fn parse_row(line: &str) -> Result<Summary, String> {
    let f: Vec<&str> = line.trim().split(',').collect();
    if f.len() != COLUMNS.split(',').count() {
        return Err(format!(
            "{} fields, expected {}",
            f.len(),
            COLUMNS.split(',').count()
        ));
    }
    let num = |i: usize| -> Result<f64, String> {
        f[i].parse::<f64>()
            .map_err(|e| format!("field {} ({:?}): {e}", i + 1, f[i]))
    };
    let int = |i: usize| -> Result<usize, String> { Ok(num(i)? as usize) };
    Ok(Summary {
        cell: Cell {
            household: f[0] == "household",
            rooms: int(1)?,
            p_move: num(2)?,
            p_fp: num(3)?,
            p_confuse: num(4)?,
        },
        agent: f[5].to_owned(),
        episodes: int(6)?,
        success: num(7)?,
        success_low: num(8)?,
        success_high: num(9)?,
        cost: num(10)?,
        cost_ratio: num(11)?,
        cost_ratio_moved: num(12)?,
        cost_ratio_still: num(13)?,
        moved_episodes: int(14)?,
        // Not in the CSV that peers write.
        moved_room_episodes: 0,
        moved_room_found: 0,
        moved_room_seen: 0,
        moved_room_seen_found: 0,
        epistemic: num(15)?,
        wrong_declarations: num(16)?,
        infeasible: num(17)?,
        pointless: num(18)?,
        fp_failures: int(19)?,
        latency_p50_ms: num(20)?,
        latency_p99_ms: num(21)?,
        curve: Vec::new(),
        cost_curve: Vec::new(),
        knowledge_quads: None,
    })
}
