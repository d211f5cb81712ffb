//! The `wasn` command line: flags parsed into plain data by clap, then
//! handed to library calls. No logic of its own beyond formatting; not part
//! of the library.

mod args;
mod bench;
mod bench_serve;
mod episodes;
mod explain;
mod fleet;
mod fleet_args;
mod kb;
mod remote;
mod robot;
mod serve;
mod table;
mod transcript;

pub use args::Cli;
use args::Command;

use anyhow::{Context, Result};
use std::io::Write;
use std::path::PathBuf;
use wasn::rdf_io::profile::Profile;
use wasn::store::Store;

/// The default store directory.
#[must_use]
pub fn default_store_dir() -> PathBuf {
    dirs::data_dir()
        .unwrap_or_else(|| PathBuf::from("."))
        .join("wasn")
        .join("default")
}

/// Opens the store the flags name.
///
/// # Errors
/// When the store cannot be opened (held by another process, say).
pub fn open_store(cli: &Cli) -> Result<Store> {
    let store = if let Some(endpoint) = remote_endpoint(cli) {
        connect(cli, endpoint)?
    } else if cli.remote.profile()? != wasn::store::StoreProfile::Rdf12 {
        anyhow::bail!(
            "--store-profile is for a SPARQL server (--store http://…); an embedded store holds RDF 1.2"
        )
    } else if cli.memory {
        Store::in_memory()?
    } else {
        let dir = cli.store.clone().unwrap_or_else(default_store_dir);
        Store::open(&dir)?
    };
    Ok(match &cli.remote.robot {
        Some(id) => store.with_robot(id)?,
        None => store,
    })
}

// --- A fleet sharing one wASN ---

/// The SPARQL endpoint the flags name, if any: `--store http://…` or
/// `--sparql-query` with `--sparql-update`.
fn remote_endpoint(cli: &Cli) -> Option<wasn::store::Endpoint> {
    if let (Some(query), Some(update)) = (&cli.remote.sparql_query, &cli.remote.sparql_update) {
        return Some(wasn::store::Endpoint {
            query: query.clone(),
            update: update.clone(),
        });
    }
    let url = cli.store.as_ref()?.to_str()?;
    (url.starts_with("http://") || url.starts_with("https://"))
        .then(|| wasn::store::Endpoint::server(url))
}

/// Connects to a remote store, with the spool of this robot.
fn connect(cli: &Cli, endpoint: wasn::store::Endpoint) -> Result<Store> {
    let spool = cli.remote.spool.clone().unwrap_or_else(|| {
        dirs::data_dir()
            .unwrap_or_else(|| PathBuf::from("."))
            .join("wasn")
            .join("spool")
            .join(cli.remote.robot.as_deref().unwrap_or("default"))
    });
    let options = wasn::store::RemoteOptions {
        spool: Some(spool),
        timeout: std::time::Duration::from_secs_f64(cli.remote.remote_timeout.max(0.1)),
        profile: cli.remote.profile()?,
        post: cli.remote.sparql_post.into(),
        ..wasn::store::RemoteOptions::default()
    };
    let url = endpoint.query.clone();
    Store::connect(endpoint, &options).with_context(|| format!("cannot use the remote store {url}"))
}

/// Says on stderr, when dropped, what a remote store kept in its spool.
struct SpoolNotice<'s>(&'s Store);

impl Drop for SpoolNotice<'_> {
    fn drop(&mut self) {
        if let Some((n, dir)) = self.0.spooled().filter(|(n, _)| *n > 0) {
            eprintln!(
                "warning: the server did not answer; {n} write(s) kept in {} are re-sent at the next start",
                dir.display()
            );
        }
    }
}

// --- end of a fleet sharing one wASN ---

/// Reads `text`, or the file it names after `@`.
///
/// # Errors
/// When the file cannot be read.
pub fn text_or_file(text: &str) -> Result<String> {
    match text.strip_prefix('@') {
        Some(path) => std::fs::read_to_string(path).with_context(|| format!("cannot read {path}")),
        None => Ok(text.to_owned()),
    }
}

/// Runs the commands that need no store; `None` for the others.
fn without_store(command: &Command, out: &mut dyn Write) -> Option<Result<bool>> {
    Some(match command {
        Command::Generate {
            rooms,
            seed,
            output,
        } => kb::generate(*rooms, *seed, output.as_deref(), out),
        Command::Bench { what } => bench::run(what, out),
        Command::Diff { a, b } => kb::diff(a, b, out),
        Command::Query {
            query,
            format,
            union,
            server: Some(url),
            ..
        } => text_or_file(query).and_then(|q| remote::query(url, &q, *union, *format, out)),
        Command::Export {
            format,
            output,
            server: Some(url),
            ..
        } => remote::export(url, (*format).into(), output.as_deref(), out),
        Command::ImportMap {
            file,
            mapping,
            output: Some(path),
            allow_partial,
        } => kb::import_map(
            None,
            file,
            mapping.as_deref(),
            Some(path),
            *allow_partial,
            out,
        ),
        // A script with its own KB runs on a throw-away store.
        Command::Explain {
            replay: Some(file),
            load,
            out: dir,
            format,
            engine,
            ..
        } if !load.is_empty() => explain::replay_loaded(file, load, dir, *format, engine, out),
        _ => return None,
    })
}

/// Runs one command.
///
/// # Errors
/// Whatever the command fails with; the caller prints the chain.
pub fn run(cli: Cli, out: &mut dyn Write) -> Result<bool> {
    if let Some(done) = without_store(&cli.command, out) {
        return done;
    }
    let store = open_store(&cli)?;
    // The server owns the store for as long as it runs.
    if let Command::Serve(args) = &cli.command {
        return serve::run(store, args, out);
    }
    // Says on stderr, when the command ends, what was spooled.
    let _notice = SpoolNotice(&store);
    match cli.command {
        Command::Load {
            files,
            format,
            profile,
            merge,
            no_settle,
        } => {
            let loaded =
                kb::load_merging(&store, &files, format, profile.into(), merge.into(), out)?;
            // Compacted before the first query needs it (Store::settle).
            if loaded && !no_settle {
                store.settle()?;
            }
            Ok(loaded)
        }
        Command::Query {
            query,
            format,
            union,
            timeout,
            ..
        } => kb::query(&store, &text_or_file(&query)?, union, timeout, format, out),
        Command::Update { update, timeout } => {
            kb::update(&store, &text_or_file(&update)?, timeout, out)
        }
        Command::Export {
            format,
            output,
            profile,
            pretty,
            ..
        } => kb::export(
            &store,
            format.into(),
            profile.into(),
            pretty,
            output.as_deref(),
            out,
        ),
        Command::Stats { json } => kb::stats(&store, json, out),
        Command::Validate => kb::validate(&store, out),
        Command::ImportMap {
            file,
            mapping,
            allow_partial,
            ..
        } => kb::import_map(
            Some(&store),
            &file,
            mapping.as_deref(),
            None,
            allow_partial,
            out,
        ),
        Command::Episodes { what } => episodes::run(&store, &what, out),
        Command::Session { engine } => robot::session(&store, &engine, out),
        Command::Recommend {
            goal,
            action,
            at,
            observe,
            engine,
        } => {
            let request = wasn::session::Request::Goal {
                target: goal,
                action,
                at,
                objects: observe,
                features: Vec::new(),
                detections: Vec::new(),
            };
            robot::recommend(&store, &request, &engine, out)
        }
        Command::Replay {
            file,
            load,
            json,
            engine,
        } => {
            if !load.is_empty() {
                kb::load(&store, &load, None, Profile::Rdf12, out)?;
            }
            robot::replay(&store, &file, json, &engine, out)
        }
        Command::Explain {
            episode,
            replay,
            out: dir,
            format,
            engine,
            ..
        } => explain::run(
            &store,
            episode.as_deref(),
            replay.as_deref(),
            &dir,
            format,
            &engine,
            out,
        ),
        Command::Serve(_)
        | Command::Generate { .. }
        | Command::Bench { .. }
        | Command::Diff { .. } => {
            unreachable!("handled before opening a store")
        }
    }
}
