//! The SVG plots of a `wasn bench tasks` run (plotters, svg backend):
//! the household's learning curve, wrong declarations against the
//! perception rates, cost over the oracle's split by moved targets, and
//! decision time per agent on a log axis. Plotting only.

use super::WorkloadError;
use super::env::Dynamics;
use super::stats::wilson;
use super::tasks::{Grid, Summary};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

type PlotResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;
type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
/// (episode, mean, low, high) of a moving window.
type Band = Vec<(f64, f64, f64, f64)>;

/// The moving-average window of the learning curve, in episodes.
pub const WINDOW: usize = 25;

/// Draws every plot into `dir`.
///
/// # Errors
/// Plotting failures.
pub fn all(dir: &Path, grid: &Grid, rows: &[Summary]) -> Result<(), WorkloadError> {
    let household: Vec<&Summary> = rows
        .iter()
        .filter(|r| r.cell.household && r.cell.rooms == grid.household.rooms)
        .collect();
    learning_curve(&dir.join("learning_curve.svg"), &household).map_err(WorkloadError::Plot)?;
    moved_split(&dir.join("cost_ratio_moved.svg"), &household).map_err(WorkloadError::Plot)?;
    decision_time(&dir.join("decision_time.svg"), &household).map_err(WorkloadError::Plot)?;
    wrong_declarations(&dir.join("wrong_declarations.svg"), grid, rows).map_err(WorkloadError::Plot)
}

/// (episode, mean, low, high) over a trailing window: Wilson for success,
/// mean ± 1.96 standard errors for cost.
fn moving(values: &[f64], binary: bool) -> Band {
    (0..values.len())
        .map(|i| {
            let w = &values[i.saturating_sub(WINDOW - 1)..=i];
            let n = w.len() as f64;
            let m = w.iter().sum::<f64>() / n;
            let (lo, hi) = if binary {
                wilson(w.iter().filter(|&&x| x > 0.5).count(), w.len())
            } else {
                let var = w.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
                let half = 1.96 * (var / n).sqrt();
                (m - half, m + half)
            };
            ((i + 1) as f64, m, lo, hi)
        })
        .collect()
}

fn band_chart(area: &Area<'_>, title: &str, series: &[(&str, Band)]) -> PlotResult {
    let x_max = series.iter().map(|s| s.1.len()).max().unwrap_or(1) as f64;
    let y_max = series
        .iter()
        .flat_map(|s| s.1.iter().map(|p| p.3))
        .fold(1.0f64, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(32)
        .y_label_area_size(44)
        .build_cartesian_2d(0.0..x_max, 0.0..y_max * 1.05)?;
    chart.configure_mesh().x_desc("episode").draw()?;
    for (i, (name, pts)) in series.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let mut band: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.3)).collect();
        band.extend(pts.iter().rev().map(|p| (p.0, p.2.max(0.0))));
        chart.draw_series(std::iter::once(Polygon::new(
            band,
            colour.mix(0.2).filled(),
        )))?;
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|p| (p.0, p.1)),
                colour.stroke_width(2),
            ))?
            .label(*name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

fn learning_curve(path: &Path, household: &[&Summary]) -> PlotResult {
    let root = SVGBackend::new(path, (760, 720)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    let pick = |f: &dyn Fn(&Summary) -> Vec<f64>, binary| -> Vec<(&str, Vec<_>)> {
        household
            .iter()
            .filter(|r| r.agent == "dummy" || r.agent == "learning")
            .map(|r| (r.agent.as_str(), moving(&f(r), binary)))
            .collect()
    };
    let rooms = household.first().map_or(0, |r| r.cell.rooms);
    let success = pick(
        &|r| r.curve.iter().map(|&b| f64::from(u8::from(b))).collect(),
        true,
    );
    band_chart(
        &panels[0],
        &format!("success, {WINDOW}-episode moving average, 95 % band (household, {rooms} rooms)"),
        &success,
    )?;
    let cost = pick(&|r| r.cost_curve.clone(), false);
    band_chart(
        &panels[1],
        &format!("cost, {WINDOW}-episode moving average, 95 % band"),
        &cost,
    )?;
    root.present()?;
    Ok(())
}

/// Points per agent on a log y axis: `values` gives (legend, value) pairs.
fn agent_points(
    path: &Path,
    title: &str,
    y_desc: &str,
    rows: &[&Summary],
    values: &dyn Fn(&Summary) -> Vec<f64>,
    legends: &[&str],
) -> PlotResult {
    let names: Vec<&str> = rows.iter().map(|r| r.agent.as_str()).collect();
    let all: Vec<f64> = rows
        .iter()
        .flat_map(|r| values(r))
        .filter(|&v| v > 0.0)
        .collect();
    let lo = all.iter().copied().fold(f64::INFINITY, f64::min).min(1.0) / 2.0;
    let hi = all.iter().copied().fold(0.0f64, f64::max).max(lo * 10.0) * 2.0;
    let root = SVGBackend::new(path, (760, 440)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(-0.5..(names.len() as f64 - 0.5), (lo..hi).log_scale())?;
    let label = |x: &f64| {
        names
            .get(x.round() as usize)
            .map_or(String::new(), |s| (*s).to_owned())
    };
    chart
        .configure_mesh()
        .x_labels(names.len())
        .x_label_formatter(&label)
        .y_desc(y_desc)
        .draw()?;
    for (k, legend) in legends.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        let pts: Vec<(f64, f64)> = (rows.iter().enumerate())
            .filter_map(|(i, r)| {
                values(r)
                    .get(k)
                    .copied()
                    .filter(|&v| v > 0.0)
                    .map(|v| (i as f64, v))
            })
            .collect();
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 5, colour.filled())))?
            .label(*legend)
            .legend(move |(x, y)| Circle::new((x + 8, y), 5, colour.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn moved_split(path: &Path, household: &[&Summary]) -> PlotResult {
    agent_points(
        path,
        "cost / oracle, household: target moved vs where recorded",
        "cost / oracle (log)",
        household,
        &|r| vec![r.cost_ratio_moved, r.cost_ratio_still],
        &["target moved", "target where recorded"],
    )
}

fn decision_time(path: &Path, household: &[&Summary]) -> PlotResult {
    let timed: Vec<&Summary> = household
        .iter()
        .copied()
        .filter(|r| r.latency_p50_ms > 0.0)
        .collect();
    agent_points(
        path,
        "decision time per request or action, household",
        "milliseconds (log)",
        &timed,
        &|r| vec![r.latency_p50_ms, r.latency_p99_ms],
        &["p50", "p99"],
    )
}

fn wrong_declarations(path: &Path, grid: &Grid, rows: &[Summary]) -> PlotResult {
    let rooms = grid.rooms[grid.rooms.len() - 1];
    let mid_move = grid.p_move[grid.p_move.len() / 2];
    let mid_fp = grid.p_fp[grid.p_fp.len() / 2];
    let confuse = Dynamics::default().p_confuse;
    let base =
        |r: &&Summary| !r.cell.household && r.cell.rooms == rooms && r.cell.p_move == mid_move;
    let root = SVGBackend::new(path, (760, 720)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    let by_fp: Vec<(&str, f64, f64)> = (rows.iter().filter(base))
        .filter(|r| r.cell.p_confuse == confuse)
        .map(|r| (r.agent.as_str(), r.cell.p_fp, r.wrong_declarations))
        .collect();
    line_chart(
        &panels[0],
        &format!("wrong declarations per episode vs p_fp ({rooms} rooms, p_confuse {confuse})"),
        "p_fp",
        &by_fp,
    )?;
    let by_confuse: Vec<(&str, f64, f64)> = (rows.iter().filter(base))
        .filter(|r| r.cell.p_fp == mid_fp)
        .map(|r| (r.agent.as_str(), r.cell.p_confuse, r.wrong_declarations))
        .collect();
    line_chart(
        &panels[1],
        &format!("wrong declarations per episode vs p_confuse (p_fp {mid_fp})"),
        "p_confuse",
        &by_confuse,
    )?;
    root.present()?;
    Ok(())
}

fn line_chart(
    area: &Area<'_>,
    title: &str,
    x_label: &str,
    points: &[(&str, f64, f64)],
) -> PlotResult {
    let mut series: Vec<(&str, Vec<(f64, f64)>)> = Vec::new();
    for &(agent, x, y) in points {
        match series.iter_mut().find(|s| s.0 == agent) {
            Some(s) => s.1.push((x, y)),
            None => series.push((agent, vec![(x, y)])),
        }
    }
    let x_max = points.iter().map(|p| p.1).fold(1e-9, f64::max);
    let y_max = points.iter().map(|p| p.2).fold(0.1, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(32)
        .y_label_area_size(44)
        .build_cartesian_2d(0.0..x_max * 1.05, 0.0..y_max * 1.1)?;
    chart.configure_mesh().x_desc(x_label).draw()?;
    for (i, (agent, pts)) in series.iter_mut().enumerate() {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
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
    Ok(())
}
