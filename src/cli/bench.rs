//! `wasn bench`: runs the measurements of `wasn::workload` and prints them.

use super::args::BenchCommand;
use super::table::{peak_rss, table};
use anyhow::Result;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

/// Runs one `wasn bench` measurement.
pub fn run(what: &BenchCommand, out: &mut dyn Write) -> Result<bool> {
    if let BenchCommand::Tasks {
        trace_episode: Some(_),
        ..
    } = what
    {
        return super::explain::bench_trace(what, out);
    }
    match what {
        BenchCommand::Chain { edges, runs } => chain(edges, *runs, out)?,
        BenchCommand::Activation {
            edges,
            runs,
            edge_lists,
            peer_scipy,
            sigma,
            graphs,
        } => {
            let options = wasn::workload::bench_activation::RowOptions {
                runs: *runs,
                sigma: *sigma,
                edge_lists: edge_lists.clone(),
                graphs: graphs.clone(),
            };
            activation(edges, &options, *peer_scipy, out)?;
        }
        BenchCommand::Cycle {
            rooms,
            episodes,
            baselines_up_to,
            no_settle,
            perception,
            frame,
        } => {
            let spec = wasn::workload::bench_cycle::CycleSpec {
                episodes: *episodes,
                seed: 5,
                baselines_up_to: *baselines_up_to,
                settle: !*no_settle,
                perception: *perception,
                frame: *frame,
            };
            cycle(rooms, &spec, out)?;
        }
        BenchCommand::Tasks {
            quick,
            seed,
            out: dir,
            episodes,
            household_episodes,
            export_worlds,
            peer,
            agents,
            household_only,
            perception,
            ..
        } => {
            let options = wasn::workload::tasks::Options {
                export_worlds: export_worlds.clone(),
                agents: agents.clone(),
                household_only: *household_only,
                perception: *perception,
            };
            tasks(
                *quick,
                *seed,
                dir.as_deref(),
                *episodes,
                *household_episodes,
                &options,
                peer,
                out,
            )?;
        }
        BenchCommand::Serve {
            clients,
            seconds,
            rooms,
            steps,
        } => super::bench_serve::run(clients, *seconds, *rooms, *steps, out)?,
        // A fleet sharing one wASN.
        BenchCommand::Fleet(args) => {
            let params = wasn::workload::fleet::FleetParams {
                rooms: args.rooms,
                seed: args.seed,
                seconds: args.seconds,
                max_episodes: 2_000,
                skip: 0,
                robots: 1,
                share_every_cycle: true,
                sample_beliefs: false,
                p_move: args.p_move,
                act_ms: args.act_ms,
                answer_first: args.answer_first,
            };
            return super::fleet::run(args, params, out);
        }
        BenchCommand::FleetRobot(args) => {
            return super::fleet::robot(args);
        }
        BenchCommand::Load { rooms, runs } => load(rooms, *runs, out)?,
        BenchCommand::LoadAlone { what, file, into } => load_alone(what, file, into, out)?,
    }
    Ok(true)
}

/// `wasn bench activation`: the summary, the node orders and the 16-bit
/// weights (`wasn::workload::bench_activation_peer::tables`).
fn activation(
    edges: &[usize],
    options: &wasn::workload::bench_activation::RowOptions,
    peer_scipy: bool,
    out: &mut dyn Write,
) -> Result<()> {
    use wasn::workload::bench_activation_peer::{activation_table, tables};
    let rows = activation_table(edges, options, peer_scipy, |r| {
        eprintln!("{} {}: done", r.graph, r.edges);
    })?;
    if peer_scipy && rows.iter().all(|r| r.scipy_ms.is_none()) {
        writeln!(
            out,
            "scipy: not run (python3 with numpy and scipy not found)"
        )?;
    }
    for (head, cells) in tables(&rows) {
        if cells.is_empty() {
            continue;
        }
        let mut t = table(&head);
        for row in cells {
            t.add_row(row);
        }
        writeln!(out, "{t}")?;
    }
    writeln!(out, "peak RSS MiB: {}", peak_rss())?;
    writeln!(out, "CPU: {}", wasn::kernels::cpu_model())?;
    Ok(())
}

/// `wasn bench tasks`: the grid, the household, the outside agents' rows.
#[expect(
    clippy::too_many_arguments,
    reason = "one argument per flag of the subcommand"
)]
fn tasks(
    quick: bool,
    seed: u64,
    dir: Option<&Path>,
    episodes: Option<usize>,
    household_episodes: Option<usize>,
    options: &wasn::workload::tasks::Options,
    peer: &[PathBuf],
    out: &mut dyn Write,
) -> Result<()> {
    use wasn::workload::tasks;
    let mut grid = if quick {
        tasks::Grid::quick(seed)
    } else {
        tasks::Grid::full(seed)
    };
    if let Some(e) = episodes {
        grid.episodes = e;
    }
    if let Some(e) = household_episodes {
        grid.household.episodes = e;
    }
    let mut rows = run_tasks(&grid, options)?;
    for p in peer {
        rows.extend(wasn::workload::report::read_peer(p)?);
    }
    writeln!(out, "{}", tasks_table(&rows))?;
    // What learning leaves in the knowledge base (episode graphs aside,
    // which `wasn episodes prune` removes).
    for r in &rows {
        if let Some((authored, now)) = r.knowledge_quads {
            writeln!(
                out,
                "{} {} rooms, {}: the knowledge base after {} episodes holds {now} quads, {:.2}× the {authored} authored",
                if r.cell.household {
                    "household"
                } else {
                    "independent"
                },
                r.cell.rooms,
                r.agent,
                r.episodes,
                now as f64 / authored.max(1) as f64
            )?;
        }
    }
    if let Some(dir) = dir {
        wasn::workload::report::write(dir, &grid, &rows)?;
        writeln!(out, "wrote {}", dir.display())?;
    }
    if let Some(dir) = &options.export_worlds {
        writeln!(out, "exported worlds to {}", dir.display())?;
    }
    Ok(())
}

/// Runs the grid with a progress bar on a terminal.
fn run_tasks(
    grid: &wasn::workload::tasks::Grid,
    options: &wasn::workload::tasks::Options,
) -> Result<Vec<wasn::workload::tasks::Summary>> {
    let cells = grid.cells().len() as u64;
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(cells)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let rows = wasn::workload::tasks::run(
        grid,
        wasn::workload::env::Dynamics::default(),
        options,
        |cell, i| {
            bar.set_position(i as u64);
            bar.set_message(cell.label());
        },
    )?;
    bar.finish_and_clear();
    Ok(rows)
}

/// `wasn bench load`: one row per world size, each load in its own
/// process.
fn load(rooms: &[usize], runs: usize, out: &mut dyn Write) -> Result<()> {
    let exe = std::env::current_exe()?;
    let dir = tempfile_dir()?;
    let mut t = table(&[
        "rooms",
        "quads",
        "file MiB",
        "wasn load s (CPU s)",
        "wasn RSS MiB",
        "oxigraph bulk s (CPU s)",
        "oxigraph RSS MiB",
        "parse alone s (CPU s)",
        "ratio wall",
        "ratio CPU",
        "--no-settle s (CPU s), RSS MiB",
        "its ratio wall",
    ]);
    let time =
        |r: &wasn::workload::bench_load::Ran| format!("{:.2} ({:.2})", r.seconds, r.cpu_seconds);
    for &n in rooms {
        let row = wasn::workload::bench_load::load_row(&exe, &dir, n, runs)?;
        t.add_row([
            row.rooms.to_string(),
            row.quads.to_string(),
            format!("{:.1}", row.file_mib),
            time(&row.wasn),
            format!("{:.0}", row.wasn.rss_mib),
            time(&row.oxigraph),
            format!("{:.0}", row.oxigraph.rss_mib),
            time(&row.parse),
            format!("{:.2}", row.ratio),
            format!("{:.2}", row.cpu_ratio),
            format!("{}, {:.0}", time(&row.unsettled), row.unsettled.rss_mib),
            format!("{:.2}", row.unsettled_ratio),
        ]);
    }
    let _ = std::fs::remove_dir_all(&dir);
    writeln!(out, "{t}")?;
    Ok(())
}

/// One child of `wasn bench load`: a baseline alone.
fn load_alone(what: &str, file: &Path, into: &Path, out: &mut dyn Write) -> Result<()> {
    use wasn::workload::bench_load::{Alone, alone};
    let what = match what {
        "oxigraph" => Alone::Oxigraph,
        "parse" => Alone::Parse,
        other => anyhow::bail!("unknown load-alone {other}"),
    };
    writeln!(out, "{}", alone(what, file, into)?)?;
    Ok(())
}

pub(super) fn tempfile_dir() -> Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!(
        "wasn-bench-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    ));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

/// The table of `wasn bench tasks`.
fn tasks_table(rows: &[wasn::workload::tasks::Summary]) -> comfy_table::Table {
    let mut t = table(&[
        "world",
        "rooms",
        "p_move",
        "p_fp",
        "p_conf",
        "agent",
        "success",
        "95% CI",
        "other room found",
        "cost",
        "cost/oracle",
        "moved",
        "not moved",
        "wrong decl.",
        "infeasible",
        "pointless",
        "p50 ms",
        "p99 ms",
    ]);
    for r in rows {
        let c = &r.cell;
        t.add_row([
            (if c.household { "household" } else { "indep." }).to_owned(),
            c.rooms.to_string(),
            format!("{:.2}", c.p_move),
            format!("{:.1}", c.p_fp),
            format!("{:.1}", c.p_confuse),
            r.agent.clone(),
            format!("{:.2}", r.success),
            format!("[{:.2}, {:.2}]", r.success_low, r.success_high),
            if c.household {
                format!(
                    "{} of {} ({} of {} seen)",
                    r.moved_room_found,
                    r.moved_room_episodes,
                    r.moved_room_seen_found,
                    r.moved_room_seen
                )
            } else {
                format!("{} of {}", r.moved_room_found, r.moved_room_episodes)
            },
            format!("{:.1}", r.cost),
            format!("{:.2}", r.cost_ratio),
            format!("{:.2}", r.cost_ratio_moved),
            format!("{:.2}", r.cost_ratio_still),
            format!("{:.3}", r.wrong_declarations),
            format!("{:.2}", r.infeasible),
            format!("{:.2}", r.pointless),
            format!("{:.2}", r.latency_p50_ms),
            format!("{:.2}", r.latency_p99_ms),
        ]);
    }
    t
}

/// `wasn bench chain`: the deliberation's chain and its petgraph parts.
fn chain(edges: &[usize], runs: usize, out: &mut dyn Write) -> Result<()> {
    let mut t = table(&[
        "edges",
        "chain ms (engine)",
        "petgraph Csr build ms",
        "petgraph Dijkstra ms",
        "chain / (build + Dijkstra)",
    ]);
    for &e in edges {
        let r = wasn::workload::bench::chain_row(e, runs);
        t.add_row([
            r.edges.to_string(),
            format!("{:.2}", r.chain_ms),
            format!("{:.2}", r.copy_build_ms),
            format!("{:.2}", r.copy_query_ms),
            format!("{:.2}", r.chain_ms / (r.copy_build_ms + r.copy_query_ms)),
        ]);
    }
    writeln!(out, "{t}")?;
    Ok(())
}

/// `wasn bench cycle`: one row per world size (`spec` at each size of
/// `rooms`), each on a fresh store.
fn cycle(
    rooms: &[usize],
    spec: &wasn::workload::bench_cycle::CycleSpec,
    out: &mut dyn Write,
) -> Result<()> {
    let mut t = table(&[
        "quads",
        "load s (settle s)",
        "cycles",
        "p50 ms",
        "p99 ms",
        "p50 / p50(smallest)",
        "p99 of cycles reading nothing ms",
        "cycles reading",
        "nodes read, slowest 5 % / all",
        "goal p50 ms",
        "first goal ms (nodes read)",
        "first goal, whole snapshot ms",
        "without read-ahead p50 / p99 ms",
        "frames with detections: grounding p50 / p99 ms",
        "peak RSS MiB",
    ]);
    let mut base = None;
    for &r in rooms {
        let dir = tempfile_dir()?;
        let row = wasn::workload::bench_cycle::cycle_row(&dir, r, spec)?;
        let _ = std::fs::remove_dir_all(&dir);
        let b = *base.get_or_insert(row.p50_ms);
        t.add_row([
            row.quads.to_string(),
            format!("{:.1} ({:.1})", row.load_s, row.settle_s),
            row.cycles.to_string(),
            format!("{:.3}", row.p50_ms),
            format!("{:.3}", row.p99_ms),
            format!("{:.2}", row.p50_ms / b),
            format!("{:.3}", row.p99_cached_ms),
            format!("{:.0} %", row.reading_share * 100.0),
            format!("{:.1} / {:.1}", row.slow_reads, row.mean_reads),
            format!("{:.2}", row.goal_p50_ms),
            format!("{:.1} ({})", row.first_goal_ms, row.first_goal_reads),
            row.whole_first_goal_ms
                .map_or("-".into(), |w| format!("{w:.0}")),
            row.without_read_ahead
                .map_or("-".into(), |(a, b)| format!("{a:.3} / {b:.3}")),
            match row.frames {
                (0, ..) => "-".into(),
                (n, p50, p99) => format!("{n}: {p50:.3} / {p99:.3}"),
            },
            peak_rss(),
        ]);
        eprintln!("{r} rooms: done");
    }
    writeln!(out, "{t}")?;
    Ok(())
}
