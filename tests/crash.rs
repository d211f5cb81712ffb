//! Crash consistency: a `wasn load` of a generated
//! knowledge base and an outcome commit through `wasn session` are killed
//! with SIGKILL (`Child::kill`) at seeded random points; after each kill a
//! fresh `wasn` must open the store, find it all old or all new (the quad
//! count of the load, the weights of the session), and leave no file in the
//! store directory that an uninterrupted run does not have.
//!
//! Bounded: 10 kills of each, around the time an uninterrupted run takes. The assertions are on states, never on time: where a kill lands
//! only decides which of the two allowed states the store is in.
//!
//! Those kills land where the clock says, mostly outside the commit. So the
//! same runs are also killed at every kill point of the store's write path
//! (`src/store/embedded/kill.rs`: `WASN_TEST_KILL_AT=<point>:<n>`, the process
//! SIGKILLs itself after a write is staged and before it is committed, and
//! just after the commit): an uninterrupted run with
//! `WASN_TEST_KILL_AT=list` names the points it passes, and each is a kill.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

const KILLS: u64 = 10;

fn wasn(store: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_wasn"));
    c.arg("--store").arg(store).env_remove("WASN_STORE");
    c
}

/// Runs a command to its end; its standard output.
fn run(mut command: Command) -> Result<String> {
    let out = command.stdin(Stdio::null()).output()?;
    if !out.status.success() {
        return Err(format!(
            "{command:?} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        )
        .into());
    }
    Ok(String::from_utf8(out.stdout)?)
}

/// A query's CSV rows, sorted, without the header.
fn rows(store: &Path, query: &str) -> Result<Vec<String>> {
    let mut c = wasn(store);
    c.args(["query", "--union", "--format", "csv", query]);
    let mut rows: Vec<String> = run(c)?.lines().skip(1).map(str::to_owned).collect();
    rows.sort();
    Ok(rows)
}

fn quad_count(store: &Path) -> Result<Vec<String>> {
    rows(store, "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }")
}

fn weights(store: &Path) -> Result<Vec<String>> {
    // The default graph only: the episode graphs hold the BoP's own weights.
    // Each weight by the statement it weighs, not by its reifier's name:
    // a sighting's reifier is named after its episode, which differs from
    // run to run.
    let mut c = wasn(store);
    c.args([
        "query",
        "--format",
        "csv",
        "SELECT ?t ?w WHERE { ?r wasn:weight ?w OPTIONAL { ?r rdf:reifies ?t } }",
    ]);
    let mut rows: Vec<String> = run(c)?.lines().skip(1).map(str::to_owned).collect();
    rows.sort();
    Ok(rows)
}

/// The kinds of file in a store directory: digits folded, so that RocksDB's
/// numbered files (tables, logs, manifests, options, rotated LOGs) compare
/// across runs.
fn file_kinds(store: &Path) -> Result<BTreeSet<String>> {
    let mut kinds = BTreeSet::new();
    for entry in std::fs::read_dir(store)? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        let mut kind = String::new();
        for c in name.chars() {
            if !c.is_ascii_digit() {
                kind.push(c);
            } else if !kind.ends_with('N') {
                kind.push('N');
            }
        }
        kinds.insert(kind);
    }
    Ok(kinds)
}

fn copy_dir(from: &Path, to: &Path) -> Result {
    std::fs::create_dir_all(to)?;
    for entry in std::fs::read_dir(from)? {
        let entry = entry?;
        std::fs::copy(entry.path(), to.join(entry.file_name()))?;
    }
    Ok(())
}

/// A seeded xorshift: the kill points are the same on every run.
struct Points(u64);

impl Points {
    /// A point in `[span / 8, span * 9 / 8]`: the earliest land before the
    /// store is open, the latest after an uninterrupted run would have
    /// ended.
    fn next(&mut self, span: Duration) -> Duration {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        let fraction = 0.125 + (self.0 % 1000) as f64 / 1000.0;
        span.mul_f64(fraction)
    }
}

/// Starts `command`, feeding it `stdin`, and kills it after `after`
/// unless it ended before; whether it was killed.
fn kill_after(mut command: Command, stdin: &[u8], after: Duration) -> Result<bool> {
    use std::io::Write;
    let mut child = command
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()?;
    if let Some(mut pipe) = child.stdin.take() {
        // A session that is killed first closes the pipe: not an error.
        let _ = pipe.write_all(stdin);
    }
    let start = Instant::now();
    while start.elapsed() < after {
        if child.try_wait()?.is_some() {
            return Ok(false);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill()?;
    child.wait()?;
    Ok(true)
}

/// An uninterrupted run on a copy of `template`: its time, and the store.
fn uninterrupted(
    template: &Path,
    at: PathBuf,
    command: impl Fn(&Path) -> Command,
    stdin: &[u8],
) -> Result<(Duration, PathBuf)> {
    copy_dir(template, &at)?;
    let start = Instant::now();
    let finished = !kill_after(command(&at), stdin, Duration::from_secs(600))?;
    assert!(finished, "the uninterrupted run ends");
    Ok((start.elapsed(), at))
}

/// Kills `command` on copies of `template`, checking each store with
/// `state` (which must be `old` or `new`) and its files against `done`.
fn kill_and_check(
    dir: &Path,
    template: &Path,
    command: impl Fn(&Path) -> Command,
    stdin: &[u8],
    state: impl Fn(&Path) -> Result<Vec<String>>,
    seed: u64,
) -> Result {
    let old = state(template)?;
    let (span, done) = uninterrupted(template, dir.join("done"), &command, stdin)?;
    let new = state(&done)?;
    assert_ne!(old, new, "the run changes the store");
    let allowed = file_kinds(&done)?;
    let mut points = Points(seed);
    let mut failures = Vec::new();
    let (mut killed_old, mut killed_new, mut ended) = (0, 0, 0);
    for n in 0..KILLS {
        let store = dir.join(format!("kill-{n}"));
        copy_dir(template, &store)?;
        let after = points.next(span);
        let killed = kill_after(command(&store), stdin, after)?;
        let now = state(&store)?;
        match (killed, now == old, now == new) {
            (false, _, _) => ended += 1,
            (true, true, _) => killed_old += 1,
            (true, _, true) => killed_new += 1,
            (true, false, false) => {
                failures.push(format!("kill {n} at {after:?}: a partial state"));
            }
        }
        let stray: Vec<String> = file_kinds(&store)?.difference(&allowed).cloned().collect();
        if !stray.is_empty() {
            failures.push(format!("kill {n} at {after:?}: files {stray:?} left"));
        }
        std::fs::remove_dir_all(&store)?;
    }
    // Where the kills landed, for whoever reads the log; not asserted.
    eprintln!(
        "uninterrupted {span:?}; killed: {killed_old} old, {killed_new} new; {ended} ended first"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    Ok(())
}

#[test]
fn a_killed_load_leaves_the_store_all_old_or_all_new_and_no_staged_files() -> Result {
    let dir = tempfile::tempdir()?;
    let kb = dir.path().join("f.ttl");
    let mut generate = Command::new(env!("CARGO_BIN_EXE_wasn"));
    generate.args(["generate", "--rooms", "300", "-o"]).arg(&kb);
    run(generate)?;
    let template = dir.path().join("template");
    quad_count(&template)?; // an empty store with its ontology
    let load = |store: &Path| {
        let mut c = wasn(store);
        c.arg("load").arg(&kb);
        c
    };
    kill_and_check(dir.path(), &template, load, b"", quad_count, 0x5eed_0001)
}

#[test]
fn a_killed_outcome_leaves_every_weight_old_or_every_weight_learned() -> Result {
    let dir = tempfile::tempdir()?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let template = dir.path().join("template");
    let mut load = wasn(&template);
    load.arg("load").arg(root.join("examples/milk/kb.ttl"));
    run(load)?;
    let scenario = std::fs::read_to_string(root.join("examples/milk/scenario.jsonl"))?;
    let requests: String = scenario
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| format!("{l}\n"))
        .collect();
    let session = |store: &Path| {
        let mut c = wasn(store);
        c.arg("session");
        c
    };
    kill_and_check(
        dir.path(),
        &template,
        session,
        requests.as_bytes(),
        weights,
        0x5eed_0002,
    )
}

/// The kill points an uninterrupted run of `command` passes, in order
/// (`WASN_TEST_KILL_AT=list` prints them).
fn kill_points(
    template: &Path,
    at: PathBuf,
    command: &impl Fn(&Path) -> Command,
    stdin: &[u8],
) -> Result<Vec<String>> {
    use std::io::Write;
    copy_dir(template, &at)?;
    let mut c = command(&at);
    let mut child = c
        .env("WASN_TEST_KILL_AT", "list")
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()?;
    if let Some(mut pipe) = child.stdin.take() {
        pipe.write_all(stdin)?;
    }
    let out = child.wait_with_output()?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(String::from_utf8(out.stderr)?
        .lines()
        .filter_map(|l| l.strip_prefix("wasn-kill-point "))
        .map(|l| l.replacen(' ', ":", 1))
        .collect())
}

/// Kills `command` at each kill point it passes, on copies of `template`:
/// each kill must land (the process dies by SIGKILL), and leave the store
/// all old or all new, with no file an uninterrupted run does not leave.
/// Both states must occur: kills before a commit and after it.
fn kill_at_points(
    dir: &Path,
    template: &Path,
    command: impl Fn(&Path) -> Command,
    stdin: &[u8],
    state: impl Fn(&Path) -> Result<Vec<String>>,
) -> Result {
    use std::io::Write;
    use std::os::unix::process::ExitStatusExt;
    let old = state(template)?;
    let points = kill_points(template, dir.join("listed"), &command, stdin)?;
    let new = state(&dir.join("listed"))?;
    assert_ne!(old, new, "the run changes the store");
    let allowed = file_kinds(&dir.join("listed"))?;
    assert!(
        points.iter().any(|p| p.ends_with("-staged:1")),
        "{points:?}"
    );
    let (mut olds, mut news, mut failures) = (0, 0, Vec::new());
    for (n, point) in points.iter().enumerate() {
        let store = dir.join(format!("point-{n}"));
        copy_dir(template, &store)?;
        let mut c = command(&store);
        let mut child = c
            .env("WASN_TEST_KILL_AT", point)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()?;
        if let Some(mut pipe) = child.stdin.take() {
            let _ = pipe.write_all(stdin);
        }
        let status = child.wait()?;
        if status.signal() != Some(9) {
            failures.push(format!("{point}: not killed there ({status:?})"));
        }
        let now = state(&store)?;
        match (now == old, now == new) {
            (true, _) => olds += 1,
            (_, true) => news += 1,
            _ => failures.push(format!("{point}: a partial state")),
        }
        let stray: Vec<String> = file_kinds(&store)?.difference(&allowed).cloned().collect();
        if !stray.is_empty() {
            failures.push(format!("{point}: files {stray:?} left"));
        }
        std::fs::remove_dir_all(&store)?;
    }
    eprintln!("{} kill points: {olds} old, {news} new", points.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(
        olds > 0 && news > 0,
        "kills before and after a commit: {olds} old, {news} new"
    );
    Ok(())
}

#[test]
fn a_load_killed_between_staging_and_commit_is_all_old_and_leaves_no_staged_file() -> Result {
    let dir = tempfile::tempdir()?;
    let kb = dir.path().join("f.ttl");
    let mut generate = Command::new(env!("CARGO_BIN_EXE_wasn"));
    generate.args(["generate", "--rooms", "300", "-o"]).arg(&kb);
    run(generate)?;
    let template = dir.path().join("template");
    quad_count(&template)?;
    let load = |store: &Path| {
        let mut c = wasn(store);
        c.arg("load").arg(&kb);
        c
    };
    kill_at_points(dir.path(), &template, load, b"", quad_count)
}

#[test]
fn a_session_killed_inside_any_commit_leaves_every_weight_old_or_every_weight_learned() -> Result {
    let dir = tempfile::tempdir()?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let template = dir.path().join("template");
    let mut load = wasn(&template);
    load.arg("load").arg(root.join("examples/milk/kb.ttl"));
    run(load)?;
    let scenario = std::fs::read_to_string(root.join("examples/milk/scenario.jsonl"))?;
    let requests: String = scenario
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| format!("{l}\n"))
        .collect();
    let session = |store: &Path| {
        let mut c = wasn(store);
        c.arg("session");
        c
    };
    kill_at_points(dir.path(), &template, session, requests.as_bytes(), weights)
}

/// The bulk loader's staged files in a store directory.
fn staged_files(store: &Path) -> Result<Vec<String>> {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(store)? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        if name.starts_with("bulk-") && name.ends_with(".sst") {
            names.push(name);
        }
    }
    Ok(names)
}

/// The store's quads as N-Quads, sorted.
fn dump(store: &Path) -> Result<Vec<String>> {
    let mut c = wasn(store);
    c.args(["export", "--format", "nquads"]);
    let mut lines: Vec<String> = run(c)?.lines().map(str::to_owned).collect();
    lines.sort();
    Ok(lines)
}

#[test]
fn a_load_killed_between_two_of_its_batches_leaves_a_readable_store_with_nothing_of_it() -> Result {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir()?;
    let kb = dir.path().join("f.ttl");
    let mut generate = Command::new(env!("CARGO_BIN_EXE_wasn"));
    generate.args(["generate", "--rooms", "300", "-o"]).arg(&kb);
    run(generate)?;
    let store = dir.path().join("store");
    let mut milk = wasn(&store);
    milk.arg("load")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/milk/kb.ttl"));
    run(milk)?;
    let before = dump(&store)?;
    // Killed after its third batch was handed to the loader: the first is
    // written to staged files by then (the loader runs two at a time).
    let status = wasn(&store)
        .env("WASN_TEST_KILL_AT", "load-batch:3")
        .arg("load")
        .arg(&kb)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()?;
    assert_eq!(status.signal(), Some(9), "killed mid-way: {status:?}");
    assert!(
        !staged_files(&store)?.is_empty(),
        "the kill left staged files"
    );
    // A later command opens the store, reads it and finds it as it was.
    assert_eq!(dump(&store)?, before, "nothing of the killed load");
    assert_eq!(
        staged_files(&store)?,
        Vec::<String>::new(),
        "open removed them"
    );
    let mut again = wasn(&store);
    again.arg("load").arg(&kb);
    run(again)?;
    assert!(
        dump(&store)?.len() > before.len() + 30_000,
        "the load, rerun, is whole"
    );
    Ok(())
}
