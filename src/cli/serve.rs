//! `wasn serve`: the flags mapped onto [`wasn::serve::Options`]; the
//! server itself is the library's.

use super::args::ServeArgs;
use anyhow::{Context, Result};
use std::io::Write;
use wasn::store::Store;

/// Serves `store` until SIGTERM or Ctrl-C; prints the address once it
/// listens (`listening on http://127.0.0.1:7878`).
pub fn run(store: Store, args: &ServeArgs, out: &mut dyn Write) -> Result<bool> {
    let token = args
        .token_file
        .as_deref()
        .map(wasn::serve::read_token)
        .transpose()?;
    let mut prefixes = Vec::new();
    for p in &args.engine.prefixes {
        let (name, iri) = p
            .split_once('=')
            .with_context(|| format!("--prefix {p}: expected NAME=IRI"))?;
        prefixes.push((name.to_owned(), iri.to_owned()));
    }
    let options = wasn::serve::Options {
        bind: args.bind,
        token,
        read_only: args.read_only,
        engine: args.engine.config()?,
        prefixes,
        load_limit: args.load_limit << 20,
        query_timeout: std::time::Duration::from_secs(args.timeout),
        result_limit: args.result_limit << 20,
        sessions_per_client: args.sessions_per_client,
        header_timeout: std::time::Duration::from_secs(args.header_timeout),
    };
    let mut told = Ok(());
    wasn::serve::run(store, options, |addr| {
        told = writeln!(out, "listening on http://{addr}").and_then(|()| out.flush());
    })?;
    told?;
    Ok(true)
}
