//! The fuzz targets' entry functions (#12), shared with the regression test
//! `tests/fuzz_regressions.rs`, which runs every committed crash input
//! through them in the ordinary `cargo test`. Each one panics when wasn
//! breaks a promise on its input: a refused write that changed the store,
//! an accepted weight that `validate` calls an error, a reader of stored
//! data that fails on what a load admitted. A crash of wasn itself (a
//! stack overflow, a panic) is caught by the fuzzer as it is.
//!
//! This file uses only `wasn`, `oxigraph` and `serde_json`, which both
//! crates have.

use oxigraph::io::RdfFormat;
use oxigraph::sparql::QueryResults;
use std::io::BufRead;
use wasn::engine::{Config, Engine};
use wasn::session::{LINE_LIMIT, Session, read_line};
use wasn::store::{Deadline, ExportFormat, LoadSource, Severity, Store};

/// The knowledge base the session and query targets run on.
pub const KB: &str = include_str!("../../tests/fixtures/row/kb.ttl");

/// Input syntaxes of the load target, chosen by the input's first byte.
const FORMATS: [RdfFormat; 4] = [
    RdfFormat::Turtle,
    RdfFormat::TriG,
    RdfFormat::NTriples,
    RdfFormat::NQuads,
];

fn store_with_kb() -> Store {
    let store = Store::in_memory().expect("an in-memory store");
    store.load_turtle("kb.ttl", KB).expect("the fixed KB loads");
    store
}

/// No weight the store holds breaks a rule. (Other errors of `validate`,
/// such as an individual without a class, are the user's to fix: a load
/// admits them by design.)
fn assert_valid(store: &Store, after: &str) {
    let problems = store.validate().expect("validate runs");
    let errors: Vec<_> = problems
        .iter()
        .filter(|p| p.severity == Severity::Error && p.shape == "wasn:WeightShape")
        .map(|p| format!("{}: {}", p.message, p.triple))
        .collect();
    assert!(errors.is_empty(), "{after} left {errors:?}");
}

/// Every reader of stored data survives what the store holds.
fn assert_readable(store: &Store) {
    for format in ExportFormat::ALL {
        store.export(format, std::io::sink()).expect("export");
    }
    store.stats().expect("stats");
}

/// The session target: request lines (any bytes) through the session's
/// line reader and request parser, on the fixed KB, every request
/// answered; afterwards the store's weights still valid.
pub fn session(data: &[u8]) {
    let store = store_with_kb();
    {
        let engine = Engine::new(&store, Config::default()).expect("an engine");
        let mut tick = 0u32;
        let mut session = Session::new(engine, true)
            .expect("a session")
            .with_clock(move || {
                tick += 1;
                format!("2026-01-01T00:{:02}:{:02}Z", (tick / 60) % 60, tick % 60)
            });
        session.add_prefix("t", "http://example.org/t#");
        let mut input: &[u8] = data;
        while let Some(line) = read_line(&mut input, LINE_LIMIT).expect("reading a slice") {
            let response = match line {
                Ok(text) if text.trim().is_empty() => continue,
                Ok(text) => session.handle_line(text.trim()),
                Err(refused) => session.refuse(&refused),
            };
            serde_json::to_string(&response).expect("a response serialises");
        }
        let _ = input.fill_buf();
    }
    assert_valid(&store, "the session");
    assert_readable(&store);
}

/// The load target: one file in the syntax its first byte picks, loaded
/// with validation into a fresh store. Refused: the store is unchanged.
/// Accepted: `validate` finds no error and every export runs.
pub fn load(data: &[u8]) {
    let Some((&first, body)) = data.split_first() else {
        return;
    };
    let format = FORMATS[usize::from(first) % FORMATS.len()];
    let store = Store::in_memory().expect("an in-memory store");
    let before = store.canonical_dump().expect("a dump");
    let loaded = store.load(vec![LoadSource {
        name: "fuzz".to_owned(),
        reader: Box::new(body),
        format,
    }]);
    match loaded {
        Ok(_) => {
            assert_valid(&store, "the load");
            assert_readable(&store);
        }
        Err(e) => {
            assert!(!e.to_string().is_empty());
            let after = store.canonical_dump().expect("a dump");
            assert!(after == before, "a refused load changed the store: {e}");
        }
    }
}

/// The query target: any text as a SPARQL query on the fixed KB, with a
/// deadline (a query may be slow, not endless), every row read.
pub fn query(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    thread_local! {
        static STORE: Store = store_with_kb();
    }
    STORE.with(|store| {
        let before = store.len().expect("a count");
        let deadline = Deadline::start(std::time::Duration::from_secs(2)).expect("a deadline");
        for union in [false, true] {
            if let Ok(results) = store.query_within(text, union, Some(&deadline)) {
                drain(results);
            }
        }
        assert_eq!(store.len().expect("a count"), before, "a query wrote");
    });
}

fn drain(results: QueryResults<'static>) {
    match results {
        QueryResults::Solutions(rows) => rows.take(10_000).for_each(drop),
        QueryResults::Graph(triples) => triples.take(10_000).for_each(drop),
        QueryResults::Boolean(_) => {}
    }
}
