//! The fuzz targets' inputs that once broke wasn (and the cases the
//! bad-input corpus found of the same kinds), replayed through the targets'
//! own entry functions (`fuzz/src/lib.rs`) in the ordinary `cargo test`:
//! CI covers them without a fuzzer. A file under `fuzz/regressions/<target>/`
//! is one input; the entry function panics when wasn breaks a promise on it.

#[path = "../fuzz/src/lib.rs"]
mod entry;

use std::path::Path;

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Runs every input of `target` through `run`; how many there were.
fn replay(target: &str, run: fn(&[u8])) -> Result<usize> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/regressions")
        .join(target);
    let mut n = 0;
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let data = std::fs::read(&path)?;
        eprintln!("{}", path.display());
        run(&data);
        n += 1;
    }
    Ok(n)
}

#[test]
fn session_inputs_that_once_failed_are_answered() -> Result {
    assert!(replay("session", entry::session)? > 0);
    Ok(())
}

#[test]
fn load_inputs_that_once_failed_are_refused_or_loaded_cleanly() -> Result {
    assert!(replay("load", entry::load)? > 0);
    Ok(())
}

#[test]
fn query_inputs_that_once_failed_are_answered_or_refused() -> Result {
    assert!(replay("query", entry::query)? > 0);
    Ok(())
}
