//! `wasn explain`: an episode's BoP drawn at every step, and the
//! episode page. Formatting only: the work is `wasn::explain`'s.

use super::args::{EngineArgs, ExplainFormat};
use super::kb;
use anyhow::{Context, Result};
use oxigraph::model::NamedNode;
use std::io::Write;
use std::path::Path;
use wasn::explain::{self, Trace};
use wasn::rdf_io::profile::Profile;
use wasn::session::Status;
use wasn::store::Store;

/// `wasn explain --episode IRI` or `--replay FILE` on the store's KB.
pub fn run(
    store: &Store,
    episode: Option<&str>,
    replay: Option<&Path>,
    dir: &Path,
    format: ExplainFormat,
    engine: &EngineArgs,
    out: &mut dyn Write,
) -> Result<bool> {
    let trace = match (episode, replay) {
        (Some(iri), _) => {
            let iri =
                NamedNode::new(iri).with_context(|| format!("--episode {iri}: not an IRI"))?;
            explain::replay_episode(store, engine.config()?, &iri)?
        }
        (None, Some(file)) => {
            let text = std::fs::read_to_string(file)
                .with_context(|| format!("cannot read {}", file.display()))?;
            // Not persisting: explaining writes nothing to the store.
            let mut session = engine.session(store, false)?;
            explain::replay_script(&mut session, &file.display().to_string(), &text)
        }
        (None, None) => anyhow::bail!("give --episode IRI or --replay FILE"),
    };
    write(&trace, dir, format, out)
}

/// `wasn explain --replay FILE --load KB…`: the script on a throw-away
/// store holding the files.
pub fn replay_loaded(
    file: &Path,
    load: &[std::path::PathBuf],
    dir: &Path,
    format: ExplainFormat,
    engine: &EngineArgs,
    out: &mut dyn Write,
) -> Result<bool> {
    let store = Store::in_memory()?;
    // The load report goes to stderr: stdout says what was written.
    kb::load(&store, load, None, Profile::Rdf12, &mut std::io::stderr())?;
    run(&store, None, Some(file), dir, format, engine, out)
}

/// Writes the files and says what was written; false when a step failed.
pub fn write(
    trace: &Trace,
    dir: &Path,
    format: ExplainFormat,
    out: &mut dyn Write,
) -> Result<bool> {
    let written = explain::write(trace, dir, format.into())?;
    for note in &trace.notes {
        eprintln!("note: {note}");
    }
    let failed: Vec<&wasn::explain::TraceStep> = trace
        .steps
        .iter()
        .filter(|s| s.response.status == Status::Error)
        .collect();
    for step in &failed {
        let why = step.response.error.as_deref().unwrap_or("refused");
        eprintln!("{}: {why}", step.place);
    }
    writeln!(
        out,
        "wrote {} file(s) for {} step(s) to {}",
        written.len(),
        trace.steps.len(),
        dir.display()
    )?;
    Ok(failed.is_empty())
}

/// `wasn bench tasks --trace-episode N`: one simulated episode drawn.
pub fn bench_trace(what: &super::args::BenchCommand, out: &mut dyn Write) -> Result<bool> {
    use wasn::workload::tasks::Grid;
    let super::args::BenchCommand::Tasks {
        quick,
        seed,
        episodes,
        household_episodes,
        trace_episode: Some(n),
        trace_cell,
        trace_out,
        ..
    } = what
    else {
        anyhow::bail!("not a traced `bench tasks`");
    };
    // The grid as `bench tasks` makes it, so the episode is the table's.
    let mut grid = if *quick {
        Grid::quick(*seed)
    } else {
        Grid::full(*seed)
    };
    if let Some(e) = episodes {
        grid.episodes = *e;
    }
    if let Some(e) = household_episodes {
        grid.household.episodes = *e;
    }
    let dynamics = wasn::workload::env::Dynamics::default();
    let (cell, result, trace) =
        wasn::workload::trace::trace_episode(&grid, dynamics, trace_cell.as_deref(), *n)?;
    let dir = trace_out
        .clone()
        .unwrap_or_else(|| format!("trace-episode-{n}").into());
    writeln!(
        out,
        "{} episode {n}: {:?} (cost {:.1})",
        cell.label(),
        result.end,
        result.cost
    )?;
    write(&trace, &dir, ExplainFormat::Svg, out)
}
