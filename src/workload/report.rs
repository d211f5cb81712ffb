//! The files of a `wasn bench tasks` run: CSV, JSON and SVG plots.
//! Formatting and plotting only; the simulation is `tasks.rs`.

use super::WorkloadError;
use super::tasks::{Grid, Summary};
use plotters::prelude::*;
use std::io::Write;
use std::path::Path;

/// Writes `results.csv`, `results.json` and the SVG plots into `dir`.
///
/// # Errors
/// IO or plotting failures.
pub fn write(dir: &Path, grid: &Grid, rows: &[Summary]) -> Result<(), WorkloadError> {
    std::fs::create_dir_all(dir)?;
    let mut csv = std::io::BufWriter::new(std::fs::File::create(dir.join("results.csv"))?);
    writeln!(
        csv,
        "rooms,p_move,p_fp,agent,episodes,success,success_low,success_high,cost,cost_ratio,epistemic,fp_failures,latency_p50_ms,latency_p99_ms"
    )?;
    for r in rows {
        writeln!(
            csv,
            "{},{},{},{},{},{:.4},{:.4},{:.4},{:.3},{:.3},{:.3},{},{:.3},{:.3}",
            r.cell.rooms,
            r.cell.p_move,
            r.cell.p_fp,
            r.agent,
            r.episodes,
            r.success,
            r.success_low,
            r.success_high,
            r.cost,
            r.cost_ratio,
            r.epistemic,
            r.fp_failures,
            r.latency_p50_ms,
            r.latency_p99_ms
        )?;
    }
    csv.flush()?;
    serde_json::to_writer_pretty(
        std::fs::File::create(dir.join("results.json"))?,
        &serde_json::json!({ "grid": grid, "results": rows }),
    )?;
    let rooms = grid.rooms[grid.rooms.len() - 1];
    let mid_move = grid.p_move[grid.p_move.len() / 2];
    let mid_fp = grid.p_fp[grid.p_fp.len() / 2];
    line_plot(
        &dir.join("success_vs_fp.svg"),
        &format!("success vs false-positive rate ({rooms} rooms, p_move {mid_move})"),
        "p_fp",
        rows.iter()
            .filter(|r| r.cell.rooms == rooms && r.cell.p_move == mid_move)
            .map(|r| (r.agent, r.cell.p_fp, r.success)),
    )
    .map_err(WorkloadError::Plot)?;
    line_plot(
        &dir.join("success_vs_move.svg"),
        &format!("success vs move probability ({rooms} rooms, p_fp {mid_fp})"),
        "p_move",
        rows.iter()
            .filter(|r| r.cell.rooms == rooms && r.cell.p_fp == mid_fp)
            .map(|r| (r.agent, r.cell.p_move, r.success)),
    )
    .map_err(WorkloadError::Plot)?;
    line_plot(
        &dir.join("cost_ratio.svg"),
        &format!("cost / oracle vs false-positive rate ({rooms} rooms, p_move {mid_move})"),
        "p_fp",
        rows.iter()
            .filter(|r| r.cell.rooms == rooms && r.cell.p_move == mid_move)
            .map(|r| (r.agent, r.cell.p_fp, r.cost_ratio)),
    )
    .map_err(WorkloadError::Plot)?;
    // Learning curve: cumulative success over episodes, dummy vs learning.
    let curve = |agent: &str| -> Vec<(f64, f64)> {
        let mut sums: Vec<(usize, usize)> = Vec::new();
        for r in rows
            .iter()
            .filter(|r| r.agent == agent && r.cell.rooms == rooms)
        {
            for (i, ok) in r.curve.iter().enumerate() {
                if sums.len() <= i {
                    sums.push((0, 0));
                }
                sums[i].0 += usize::from(*ok);
                sums[i].1 += 1;
            }
        }
        // A moving window of 10 episodes.
        (0..sums.len())
            .map(|i| {
                let lo = i.saturating_sub(9);
                let (s, n) = sums[lo..=i]
                    .iter()
                    .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
                (i as f64 + 1.0, s as f64 / n.max(1) as f64)
            })
            .collect()
    };
    let mut points = Vec::new();
    for agent in ["dummy", "learning"] {
        for (x, y) in curve(agent) {
            points.push((
                if agent == "dummy" {
                    "dummy"
                } else {
                    "learning"
                },
                x,
                y,
            ));
        }
    }
    line_plot(
        &dir.join("learning_curve.svg"),
        &format!("success over episodes, 10-episode window ({rooms} rooms, all cells)"),
        "episode",
        points.into_iter(),
    )
    .map_err(WorkloadError::Plot)?;
    Ok(())
}

fn line_plot<'a>(
    path: &Path,
    title: &str,
    x_label: &str,
    points: impl Iterator<Item = (&'a str, f64, f64)>,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let mut series: Vec<(&str, Vec<(f64, f64)>)> = Vec::new();
    for (agent, x, y) in points {
        match series.iter_mut().find(|s| s.0 == agent) {
            Some(s) => s.1.push((x, y)),
            None => series.push((agent, vec![(x, y)])),
        }
    }
    let (mut x_max, mut y_max) = (0.0f64, 1.0f64);
    for (_, pts) in &mut series {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(x, y) in pts.iter() {
            x_max = x_max.max(x);
            y_max = y_max.max(y);
        }
    }
    let root = SVGBackend::new(path, (720, 440)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..x_max.max(1e-9) * 1.05, 0.0..y_max * 1.05)?;
    chart.configure_mesh().x_desc(x_label).draw()?;
    for (i, (agent, pts)) in series.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))?
            .label(*agent)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
            });
        chart.draw_series(
            pts.iter()
                .map(|&(x, y)| Circle::new((x, y), 3, colour.filled())),
        )?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}
