//! `wasn episodes list|show|prune|abandon`: the recorded episodes for
//! people. Formatting only; the reads and the writes are the store's.

use super::args::EpisodesCommand;
use super::table::table;
use anyhow::{Context, Result};
use oxigraph::model::NamedNode;
use std::io::Write;
use wasn::store::{EpisodeDetail, EpisodeSummary, Prune, Store};
use wasn::vocab::short;

/// Runs one `wasn episodes` subcommand.
pub fn run(store: &Store, what: &EpisodesCommand, out: &mut dyn Write) -> Result<bool> {
    match what {
        EpisodesCommand::List { json } => list(store, *json, out),
        EpisodesCommand::Show { iri, json } => show(store, &episode_iri(iri)?, *json, out),
        EpisodesCommand::Prune {
            before,
            keep,
            dry_run,
            json,
        } => {
            let prune = Prune {
                before: before.clone(),
                keep: *keep,
            };
            prune_episodes(store, &prune, *dry_run, *json, out)
        }
        EpisodesCommand::Abandon { iri, reason } => {
            let iri = episode_iri(iri)?;
            store.abandon_episode(&iri, reason, &wasn::session::now())?;
            writeln!(out, "abandoned {iri}: {reason}")?;
            Ok(true)
        }
    }
}

fn episode_iri(text: &str) -> Result<NamedNode> {
    let bare = text.trim_start_matches('<').trim_end_matches('>');
    NamedNode::new(bare).with_context(|| format!("invalid episode IRI {text:?}"))
}

fn list(store: &Store, json: bool, out: &mut dyn Write) -> Result<bool> {
    write_episodes(&store.episodes()?, json, out)
}

/// `wasn episodes prune`: what it removes (or would, with `dry_run`).
fn prune_episodes(
    store: &Store,
    prune: &Prune,
    dry_run: bool,
    json: bool,
    out: &mut dyn Write,
) -> Result<bool> {
    let (episodes, quads) = if dry_run {
        (store.prunable_episodes(prune)?, None)
    } else {
        let (episodes, quads) = store.prune_episodes(prune)?;
        (episodes, Some(quads))
    };
    if json {
        let report = serde_json::json!({
            "episodes": episodes,
            "removed_quads": quads,
            "dry_run": dry_run,
        });
        serde_json::to_writer_pretty(&mut *out, &report)?;
        writeln!(out)?;
        return Ok(true);
    }
    write_episodes(&episodes, false, out)?;
    match quads {
        Some(q) => writeln!(
            out,
            "pruned {} episode(s): {q} quads removed",
            episodes.len()
        )?,
        None => writeln!(
            out,
            "would prune {} episode(s) (dry run: nothing removed)",
            episodes.len()
        )?,
    }
    Ok(true)
}

fn write_episodes(episodes: &[EpisodeSummary], json: bool, out: &mut dyn Write) -> Result<bool> {
    if json {
        serde_json::to_writer_pretty(&mut *out, &episodes)?;
        writeln!(out)?;
        return Ok(true);
    }
    let mut t = table(&["episode", "status", "goal", "started", "updated"]);
    for e in episodes {
        t.add_row([
            e.iri.clone(),
            status(e),
            short(&e.goal),
            e.started.clone(),
            e.updated.clone().unwrap_or_default(),
        ]);
    }
    writeln!(out, "{t}")?;
    Ok(true)
}

/// The status as people read it: with the outcome or the reason.
fn status(e: &EpisodeSummary) -> String {
    match (&e.outcome, &e.reason) {
        (Some(true), _) => format!("{} (success)", e.status),
        (Some(false), _) => format!("{} (failure)", e.status),
        (None, Some(reason)) => format!("{}: {reason}", e.status),
        (None, None) => e.status.to_string(),
    }
}

fn show(store: &Store, iri: &NamedNode, json: bool, out: &mut dyn Write) -> Result<bool> {
    let detail: EpisodeDetail = store.episode_detail(iri)?;
    if json {
        serde_json::to_writer_pretty(&mut *out, &detail)?;
        writeln!(out)?;
        return Ok(true);
    }
    let e = &detail.summary;
    writeln!(out, "episode  {}", e.iri)?;
    writeln!(out, "status   {}", status(e))?;
    let action = e.goal_action.as_deref().map(short).unwrap_or_default();
    writeln!(out, "goal     {} {}", action, short(&e.goal))?;
    writeln!(out, "started  {}", e.started)?;
    if let Some(updated) = &e.updated {
        writeln!(out, "updated  {updated}")?;
    }
    writeln!(out, "\nrequests")?;
    for (n, (request, time)) in detail.events.iter().enumerate() {
        writeln!(out, "  {:>3}  {time}  {request}", n + 1)?;
    }
    writeln!(out, "\nrecommendations")?;
    for (n, (action, target)) in detail.recommendations.iter().enumerate() {
        writeln!(out, "  {:>3}  {}({})", n + 1, short(action), short(target))?;
    }
    Ok(true)
}
