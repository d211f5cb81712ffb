//! Streaming, atomic loads through the real binary:
//! several files are one load, all of it or nothing, whichever file breaks
//! and however much was staged before it; the checks that need the whole
//! input (a reifier stated in a later file, a second weight in another
//! file) hold across files.

use assert_cmd::Command;
use std::path::{Path, PathBuf};

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/load")
        .join(name)
}

fn wasn(store: &Path) -> Result<Command> {
    let mut c = Command::cargo_bin("wasn")?;
    c.arg("--store")
        .arg(store)
        .env_remove("WASN_STORE")
        .env_remove("WASN_TEST_KILL_AT");
    Ok(c)
}

/// The store's quads as N-Quads, sorted.
fn dump(store: &Path) -> Result<String> {
    let out = wasn(store)?
        .args(["export", "--format", "nquads"])
        .output()?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut lines: Vec<String> = String::from_utf8(out.stdout)?
        .lines()
        .map(str::to_owned)
        .collect();
    lines.sort();
    Ok(lines.join("\n"))
}

/// A store holding the example knowledge base.
fn store(dir: &Path) -> Result<PathBuf> {
    let store = dir.join("store");
    let milk = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/milk/kb.ttl");
    wasn(&store)?.arg("load").arg(milk).assert().success();
    Ok(store)
}

/// The files a bulk load stages in a store directory.
fn staged(store: &Path) -> Result<Vec<String>> {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(store)? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        if name.starts_with("bulk-") {
            names.push(name);
        }
    }
    Ok(names)
}

/// Runs `load`, which must be refused as bad input (exit 2) and leave
/// `store` as `before` with no staged file; its stderr.
fn refused(load: &mut Command, store: &Path, before: &str) -> Result<String> {
    let out = load.output()?;
    let stderr = String::from_utf8(out.stderr)?;
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(staged(store)?, Vec::<String>::new(), "the staged files go");
    assert_eq!(dump(store)?, before, "nothing of the load is in the store");
    Ok(stderr)
}

#[test]
fn a_load_whose_last_file_breaks_at_a_line_names_it_and_leaves_the_store_byte_identical() -> Result
{
    let dir = tempfile::tempdir()?;
    let store = store(dir.path())?;
    let big = dir.path().join("generated.ttl");
    generated(&big, 300)?;
    let before = dump(&store)?;
    // Listing the kill points makes the loader stage small batches and say
    // when it hands one over: the error comes after staged batches.
    let stderr = refused(
        wasn(&store)?
            .env("WASN_TEST_KILL_AT", "list")
            .arg("load")
            .arg(&big)
            .arg(fixture("more.ttl"))
            .arg(fixture("broken.ttl")),
        &store,
        &before,
    )?;
    assert!(
        stderr.contains("broken.ttl:6:1: "),
        "file:line:column: {stderr}"
    );
    let batches = stderr.matches("wasn-kill-point load-batch").count();
    assert!(
        batches >= 4,
        "batches were staged before the error: {stderr}"
    );
    assert!(
        !stderr.contains("load-staged"),
        "nothing reached the commit"
    );
    // The same files without the broken one load, and change the store.
    wasn(&store)?
        .arg("load")
        .arg(&big)
        .arg(fixture("more.ttl"))
        .assert()
        .success();
    assert_ne!(dump(&store)?, before);
    Ok(())
}

#[test]
fn a_second_weight_in_a_later_file_is_refused_naming_that_file() -> Result {
    let dir = tempfile::tempdir()?;
    let store = store(dir.path())?;
    let before = dump(&store)?;
    let stderr = refused(
        wasn(&store)?
            .arg("load")
            .arg(fixture("more.ttl"))
            .arg(fixture("conflicting.ttl")),
        &store,
        &before,
    )?;
    assert!(
        stderr.contains(
            "conflicting.ttl: 2 weights (\"0.6\"^^<http://www.w3.org/2001/XMLSchema#decimal>, \"0.7\"^^<http://www.w3.org/2001/XMLSchema#decimal>) on one reifier of <http://example.org/load#box1> <https://w3id.org/wasn/omrkf#in> <http://example.org/load#room1>"
        ),
        "{stderr}"
    );
    // Once the first file is stored, the second conflicts with the store.
    wasn(&store)?
        .arg("load")
        .arg(fixture("more.ttl"))
        .assert()
        .success();
    let loaded = dump(&store)?;
    let stderr = refused(
        wasn(&store)?.arg("load").arg(fixture("conflicting.ttl")),
        &store,
        &loaded,
    )?;
    assert!(
        stderr.contains("conflicting.ttl: 2 weights (\"0.6\""),
        "{stderr}"
    );
    Ok(())
}

#[test]
fn a_weight_whose_reifier_a_later_file_states_loads_and_alone_is_refused() -> Result {
    let dir = tempfile::tempdir()?;
    let store = store(dir.path())?;
    let before = dump(&store)?;
    let stderr = refused(
        wasn(&store)?.arg("load").arg(fixture("weight_first.ttl")),
        &store,
        &before,
    )?;
    assert!(
        stderr.contains(
            "weight_first.ttl: a weight on <http://example.org/load#r2>, which reifies no triple"
        ),
        "{stderr}"
    );
    wasn(&store)?
        .arg("load")
        .arg(fixture("weight_first.ttl"))
        .arg(fixture("reifier_later.ttl"))
        .assert()
        .success();
    let after = dump(&store)?;
    assert!(after.contains("<http://example.org/load#r2> <https://w3id.org/wasn#weight>"));
    Ok(())
}

/// A generated world of `rooms` at `path` (60 spill a small ledger).
fn generated(path: &Path, rooms: usize) -> Result {
    let mut generate = Command::cargo_bin("wasn")?;
    let rooms = rooms.to_string();
    generate
        .args(["generate", "--rooms", &rooms, "-o"])
        .arg(path);
    generate.assert().success();
    Ok(())
}

/// The sorted lines of a dump with blank node labels (random per load)
/// blanked out.
fn without_labels(dump: &str) -> Vec<String> {
    let mut lines: Vec<String> = dump
        .lines()
        .map(|l| {
            l.split(' ')
                .map(|t| if t.starts_with("_:") { "_:" } else { t })
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    lines.sort();
    lines
}

#[test]
fn a_load_past_the_ledgers_bound_spills_and_stores_what_an_unbounded_one_stores() -> Result {
    let dir = tempfile::tempdir()?;
    let big = dir.path().join("generated.ttl");
    generated(&big, 60)?;
    let spills = dir.path().join("spills");
    std::fs::create_dir(&spills)?;
    let mut dumps = Vec::new();
    for (name, bound) in [("whole", None), ("spilled", Some("50"))] {
        let store = store(&dir.path().join(name))?;
        let mut load = wasn(&store)?;
        if let Some(bound) = bound {
            load.env("WASN_LOAD_LEDGER_BOUND", bound)
                .env("TMPDIR", &spills);
        }
        // A weight before its reifier's file, across the spilled runs.
        load.arg("load")
            .arg(fixture("weight_first.ttl"))
            .arg(&big)
            .arg(fixture("reifier_later.ttl"))
            .arg(fixture("more.ttl"))
            .assert()
            .success();
        dumps.push(without_labels(&dump(&store)?));
    }
    assert!(dumps[0].len() > 1000, "the world was loaded");
    assert_eq!(dumps[0], dumps[1]);
    let left = std::fs::read_dir(&spills)?.count();
    assert_eq!(left, 0, "no run outlives its load");
    Ok(())
}

#[test]
fn a_second_weight_found_only_across_spilled_runs_names_its_file_and_writes_nothing() -> Result {
    let dir = tempfile::tempdir()?;
    let store = store(dir.path())?;
    let big = dir.path().join("generated.ttl");
    generated(&big, 60)?;
    let before = dump(&store)?;
    let load = |bound: &str| -> Result<String> {
        // The first weight is spilled with the world before the second.
        let mut load = wasn(&store)?;
        load.env("WASN_LOAD_LEDGER_BOUND", bound)
            .arg("load")
            .arg(fixture("more.ttl"))
            .arg(&big)
            .arg(fixture("conflicting.ttl"));
        refused(&mut load, &store, &before)
    };
    let spilled = load("50")?;
    assert!(
        spilled.contains(
            "conflicting.ttl: 2 weights (\"0.6\"^^<http://www.w3.org/2001/XMLSchema#decimal>, \"0.7\"^^<http://www.w3.org/2001/XMLSchema#decimal>) on one reifier of a triple whose earlier weight the load spilled to disk"
        ),
        "{spilled}"
    );
    // Unspilled, the same conflict names its reifier (its statement is
    // past the ledger's recent ones).
    let whole = load("100000000")?;
    assert!(
        whole.contains("conflicting.ttl: 2 weights (\"0.6\"")
            && whole.contains("on one reifier of the triple <http://example.org/load#r1> reifies"),
        "{whole}"
    );
    // A weight no file reifies, its reifier's state spilled: refused.
    let stderr = refused(
        wasn(&store)?
            .env("WASN_LOAD_LEDGER_BOUND", "50")
            .arg("load")
            .arg(fixture("weight_first.ttl"))
            .arg(&big),
        &store,
        &before,
    )?;
    assert!(
        stderr.contains(
            "weight_first.ttl: a weight on <http://example.org/load#r2>, which reifies no triple"
        ),
        "{stderr}"
    );
    Ok(())
}
