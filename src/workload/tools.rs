//! Where the outside tools of the tests and benchmarks are: the Python
//! with the peers' packages (scipy, rdflib, …) and the Oxigraph server.
//! `scripts/setup-tests.sh` installs both into a virtual environment in
//! the cache, so the user's own Python is left alone; an environment
//! variable overrides each, and the PATH's is the last resort.

use std::path::PathBuf;

/// The set-up step that installs the tools, for error messages.
pub const SETUP: &str = "bash scripts/setup-tests.sh";

/// The tools' virtual environment: `~/.cache/wasn/venv`.
fn venv() -> Option<PathBuf> {
    let home = std::env::var_os("HOME")?;
    Some(PathBuf::from(home).join(".cache/wasn/venv/bin"))
}

/// `$WASN_PYTHON`, else the tools' virtual environment's `python3`, else
/// the PATH's.
#[must_use]
pub fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("WASN_PYTHON") {
        return p.into();
    }
    venv()
        .map(|v| v.join("python3"))
        .filter(|p| p.exists())
        .unwrap_or_else(|| "python3".into())
}

/// `$OXIGRAPH_BIN`, else the tools' virtual environment's `oxigraph`
/// (PyPI's wheel), else the one `cargo install oxigraph-cli` put in
/// `~/.cargo/bin`, else the PATH's.
#[must_use]
pub fn oxigraph() -> PathBuf {
    if let Some(p) = std::env::var_os("OXIGRAPH_BIN") {
        return p.into();
    }
    let cargo = std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo/bin/oxigraph"));
    venv()
        .map(|v| v.join("oxigraph"))
        .into_iter()
        .chain(cargo)
        .find(|p| p.exists())
        .unwrap_or_else(|| "oxigraph".into())
}
