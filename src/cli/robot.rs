//! The robot-facing commands: a JSON-lines session, a one-shot
//! recommendation, and a scripted replay with its transcript.

use super::args::EngineArgs;
use super::transcript;
use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;
use wasn::session::{LINE_LIMIT, Request, Status, read_line};
use wasn::store::Store;

/// `wasn session`: requests on stdin, one response line each on stdout.
pub fn session(store: &Store, engine: &EngineArgs, out: &mut dyn Write) -> Result<bool> {
    let mut session = engine.session(store, true)?;
    // Resumed, or abandoned and why; the first response says it too.
    if let Some(notice) = session.notice() {
        eprintln!("{notice}");
    }
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    // A line that is too long or not UTF-8 is answered, never fatal.
    while let Some(line) = read_line(&mut input, LINE_LIMIT)? {
        let response = match line {
            Ok(text) if text.trim().is_empty() => continue,
            Ok(text) => session.handle_line(text.trim()),
            Err(refused) => session.refuse(&refused),
        };
        serde_json::to_writer(&mut *out, &response)?;
        writeln!(out)?;
        out.flush()?;
        // The robot is carrying the recommendation out now: read what the
        // next cycle will need (bounded; changes no answer).
        session.read_ahead();
    }
    Ok(true)
}

/// `wasn recommend`: one goal, its first recommendation, nothing written.
pub fn recommend(
    store: &Store,
    request: &Request,
    engine: &EngineArgs,
    out: &mut dyn Write,
) -> Result<bool> {
    let mut session = engine.session(store, false)?;
    let response = session.handle(request)?;
    transcript::write_response(out, None, &response)?;
    Ok(response.status != Status::Error)
}

/// `wasn replay`: a script of request lines (`//` lines narrate it).
pub fn replay(
    store: &Store,
    file: &Path,
    json: bool,
    engine: &EngineArgs,
    out: &mut dyn Write,
) -> Result<bool> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let mut session = engine.session(store, true)?;
    let mut ok = true;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(comment) = line.strip_prefix("//") {
            if !json {
                writeln!(out, "\n# {}", comment.trim())?;
            }
            continue;
        }
        let response = session.handle_line(line);
        ok &= response.status != Status::Error;
        if json {
            serde_json::to_writer(&mut *out, &response)?;
            writeln!(out)?;
        } else {
            let place = format!("{}:{}", file.display(), n + 1);
            transcript::write_response(out, Some((&place, line)), &response)?;
        }
    }
    Ok(ok)
}
