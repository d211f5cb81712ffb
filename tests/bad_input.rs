//! The bad-input corpus through the real binary: every case of
//! `tests/fixtures/bad/cases.tsv` runs on a fresh store loaded with
//! `examples/milk/kb.ttl`, must exit with its code (never by a signal), say
//! its message, and leave the store byte-identical (`export --format
//! nquads`, sorted).

use assert_cmd::Command;
use std::path::{Path, PathBuf};

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

/// One line of the manifest.
struct Case {
    file: String,
    command: Vec<String>,
    exit: i32,
    fragment: String,
}

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bad")
}

fn cases() -> Result<Vec<Case>> {
    let text = std::fs::read_to_string(corpus().join("cases.tsv"))?;
    let mut cases = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let [file, command, exit, fragment] = line.split('\t').collect::<Vec<_>>()[..] else {
            return Err(format!("cases.tsv:{}: expected 4 tab-separated columns", n + 1).into());
        };
        cases.push(Case {
            file: file.to_owned(),
            command: command.split(' ').map(str::to_owned).collect(),
            exit: exit.parse()?,
            fragment: fragment.replace("\\\"", "\""),
        });
    }
    Ok(cases)
}

fn wasn(store: &Path) -> Result<Command> {
    let mut c = Command::cargo_bin("wasn")?;
    c.arg("--store").arg(store).env_remove("WASN_STORE");
    Ok(c)
}

fn dump(store: &Path) -> Result<String> {
    let out = wasn(store)?
        .args(["export", "--format", "nquads"])
        .output()?;
    if !out.status.success() {
        return Err(format!("export failed: {}", String::from_utf8_lossy(&out.stderr)).into());
    }
    let mut lines: Vec<String> = String::from_utf8(out.stdout)?
        .lines()
        .map(str::to_owned)
        .collect();
    lines.sort();
    Ok(lines.join("\n"))
}

fn copy_dir(from: &Path, to: &Path) -> Result {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_dir(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), target)?;
        }
    }
    Ok(())
}

/// The input file of a case: from the corpus, or made here (`gen:`) when
/// it is too large to keep in the repository.
fn input(case: &Case, scratch: &Path) -> Result<Option<PathBuf>> {
    match case.file.as_str() {
        "-" => Ok(None),
        "gen:session_huge_line.jsonl" => {
            let path = scratch.join("session_huge_line.jsonl");
            let mut bytes = vec![b'x'; 2 << 20];
            bytes.push(b'\n');
            std::fs::write(&path, bytes)?;
            Ok(Some(path))
        }
        other if other.starts_with("gen:") => Err(format!("no generator for {other}").into()),
        other => Ok(Some(corpus().join(other))),
    }
}

/// Runs one case on `store`; what is wrong with its result, if anything.
fn run(case: &Case, store: &Path, scratch: &Path) -> Result<Vec<String>> {
    let file = input(case, scratch)?;
    let mut command = wasn(store)?;
    command.current_dir(corpus());
    for arg in &case.command {
        match (arg.as_str(), &file) {
            ("{}", Some(f)) => {
                command.arg(f);
            }
            ("@{}", Some(f)) => {
                command.arg(format!("@{}", f.display()));
            }
            ("<{}", Some(f)) => {
                command.write_stdin(std::fs::read(f)?);
            }
            (a, _) if a.contains("{}") => return Err(format!("{a} needs a file").into()),
            (a, _) => {
                command.arg(a);
            }
        }
    }
    if case.command[0] == "session" {
        command.args(["--prefix", "ex=http://example.org/home#"]);
    }
    let out = command.output()?;
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    let mut wrong = Vec::new();
    match out.status.code() {
        Some(code) if code == case.exit => {}
        Some(code) => wrong.push(format!("exit {code}, expected {}: {stderr}", case.exit)),
        None => wrong.push(format!("killed by a signal ({:?}): {stderr}", out.status)),
    }
    // A session says it in its responses' `error`, every one of which must
    // be an error; a command on its standard error.
    let said = if case.command[0] == "session" {
        let mut errors = String::new();
        for line in stdout.lines() {
            match serde_json::from_str::<serde_json::Value>(line) {
                Ok(v) if v["status"] == "error" => {
                    errors.push_str(v["error"].as_str().unwrap_or_default());
                    errors.push('\n');
                }
                Ok(v) => wrong.push(format!("a response that is not an error: {v}")),
                Err(e) => wrong.push(format!("a response that is not JSON ({e}): {line}")),
            }
        }
        errors
    } else {
        stderr.into_owned()
    };
    if !said.contains(&case.fragment) {
        wrong.push(format!("expected {:?} in: {said}", case.fragment));
    }
    Ok(wrong)
}

#[test]
fn every_bad_input_is_refused_with_its_message_and_changes_nothing() -> Result {
    let cases = cases()?;
    assert!(cases.len() >= 100, "the corpus has {} cases", cases.len());
    let dir = tempfile::tempdir()?;
    let template = dir.path().join("template");
    let milk = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/milk/kb.ttl");
    let loaded = wasn(&template)?.arg("load").arg(milk).output()?;
    assert!(
        loaded.status.success(),
        "{}",
        String::from_utf8_lossy(&loaded.stderr)
    );
    let before = dump(&template)?;
    assert!(before.lines().count() > 50, "the example is loaded");
    let mut failures = Vec::new();
    for (n, case) in cases.iter().enumerate() {
        let store = dir.path().join(format!("case-{n}"));
        copy_dir(&template, &store)?;
        let mut wrong = run(case, &store, dir.path())?;
        if dump(&store)? != before {
            wrong.push("the store changed".into());
        }
        for w in wrong {
            failures.push(format!("{} ({}): {w}", case.file, case.command.join(" ")));
        }
        std::fs::remove_dir_all(&store)?;
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    Ok(())
}

#[test]
fn every_corpus_file_is_a_case() -> Result {
    let listed: Vec<String> = cases()?.into_iter().map(|c| c.file).collect();
    for entry in std::fs::read_dir(corpus())? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        if name == "cases.tsv" || name == "generate.py" {
            continue;
        }
        assert!(listed.contains(&name), "{name} is in no case of cases.tsv");
    }
    Ok(())
}
