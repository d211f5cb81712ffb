//! The architecture as ARCHITECTURE.md states it: every path it (and
//! docs/algorithm.md) names exists, and every module imports only the
//! layers before its own.

use std::path::{Path, PathBuf};

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

/// The library's layers, in the order data flows.
const LAYERS: &[&str] = &[
    "vocab", "model", "algo", "bop", "store", "rdf_io", "engine", "session", "explain", "serve",
    "workload",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The backquoted words of `text` that name a file or folder of the
/// repository: they contain a `/` or end in a known extension.
fn named_paths(text: &str) -> Vec<String> {
    const EXTENSIONS: &[&str] = &[".rs", ".ttl", ".rq", ".md", ".py", ".sh", ".jsonl", ".toml"];
    text.split('`')
        .skip(1)
        .step_by(2)
        .filter(|w| !w.contains(' ') && !w.contains("://") && !w.contains(':'))
        .filter(|w| w.contains('/') || EXTENSIONS.iter().any(|e| w.ends_with(e)))
        .filter(|w| !w.starts_with('/') && !w.contains('*') && !w.contains('…'))
        .map(str::to_owned)
        .collect()
}

#[test]
fn the_docs_name_only_paths_that_exist() -> Result {
    for doc in ["ARCHITECTURE.md", "docs/algorithm.md"] {
        let text = std::fs::read_to_string(root().join(doc))?;
        let paths = named_paths(&text);
        assert!(paths.len() > 10, "{doc}: too few paths found: {paths:?}");
        // A bare file name (`node_info.rq`) is looked up where such files live.
        let places = ["", "queries", "ontology", "src", "docs"];
        let missing: Vec<&String> = paths
            .iter()
            .filter(|p| !places.iter().any(|d| root().join(d).join(p).exists()))
            .collect();
        assert!(missing.is_empty(), "{doc} names missing paths: {missing:?}");
    }
    Ok(())
}

#[test]
fn the_path_finder_sees_what_it_must() {
    let found = named_paths("see `src/engine/mod.rs`, `queries/` and `omrkf:in` or `a b`");
    assert_eq!(found, ["src/engine/mod.rs", "queries/"]);
}

/// The layer a source file belongs to, from its path under `src/`.
fn layer_of(file: &Path) -> Option<&'static str> {
    let rel = file.strip_prefix(root().join("src")).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    let name = first.trim_end_matches(".rs");
    LAYERS.iter().copied().find(|l| *l == name)
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) -> Result {
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_dir() {
            rust_files(&path, out)?;
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
    Ok(())
}

#[test]
fn modules_import_only_the_layers_before_them() -> Result {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files)?;
    let mut checked = 0;
    for file in files {
        let Some(own) = layer_of(&file) else {
            continue; // lib.rs, and the binary (main.rs, cli/) sits on top
        };
        let rank = |l: &str| LAYERS.iter().position(|x| *x == l);
        let text = std::fs::read_to_string(&file)?;
        for (i, _) in text.match_indices("crate::") {
            let used: String = text[i + 7..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if let Some(r) = rank(&used) {
                assert!(
                    r <= rank(own).expect("a layer"),
                    "{} ({own}) imports {used}, a later layer",
                    file.display()
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 50, "only {checked} imports seen");
    Ok(())
}
