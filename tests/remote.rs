//! A fleet sharing one wASN: the remote store against the reference
//! server, Oxigraph server (`oxigraph serve`, installed by
//! `scripts/setup-tests.sh` from PyPI), started on an ephemeral 127.0.0.1 port with a
//! temporary directory and stopped by a guard. Without the binary these
//! tests fail: the set-up installs it.

use assert_cmd::Command;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::Stdio;
use wasn::store::Store;

mod common;

use common::{Increments, Result, Server, iri, milk, root, stdout, weights};

/// `wasn` on the remote store of `server`, with its own spool.
fn wasn(server: &Server, spool: &Path) -> Command {
    let mut c = Command::cargo_bin("wasn").expect("binary built");
    c.arg("--store")
        .arg(server.url())
        .arg("--spool")
        .arg(spool)
        .arg("--remote-timeout")
        .arg("5")
        .env_remove("WASN_STORE")
        .env_remove("WASN_ROBOT");
    c
}

fn embedded(store: &Path) -> Command {
    let mut c = Command::cargo_bin("wasn").expect("binary built");
    c.arg("--store").arg(store).env_remove("WASN_STORE");
    c
}

/// A transcript with its episode ids (time, clock, process) dropped.
fn without_ids(transcript: &str) -> String {
    transcript
        .split_whitespace()
        .filter(|t| !t.contains("/dummy/"))
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn the_papers_scenario_runs_on_oxigraph_server_as_on_the_embedded_store() -> Result {
    let server = Server::start()?;
    let dir = tempfile::tempdir()?;
    let spool = dir.path().join("spool");
    let local = dir.path().join("local");
    let scenario = root().join("examples/milk/scenario.jsonl");
    stdout(wasn(&server, &spool).arg("load").arg(milk()))?;
    stdout(embedded(&local).arg("load").arg(milk()))?;
    let remote = stdout(
        wasn(&server, &spool)
            .args(["replay", "--policy", "paper"])
            .arg(&scenario),
    )?;
    let here = stdout(
        embedded(&local)
            .args(["replay", "--policy", "paper"])
            .arg(&scenario),
    )?;
    assert!(remote.contains("goal_reached"), "{remote}");
    assert!(remote.contains("omrkf:lookAround(Cocoball_1)"), "{remote}");
    assert_eq!(without_ids(&remote), without_ids(&here));
    let export = |c: &mut Command| stdout(c.args(["export", "--format", "nquads"]));
    let remote_weights = weights(&export(&mut wasn(&server, &spool))?);
    assert!(!remote_weights.is_empty());
    assert_eq!(remote_weights, weights(&export(&mut embedded(&local))?));
    Ok(())
}

#[test]
fn queries_and_updates_go_as_forms_or_as_direct_posts_alike() -> Result {
    let server = Server::start()?;
    let dir = tempfile::tempdir()?;
    let spool = dir.path().join("spool");
    let post = |how: &str| {
        let mut c = wasn(&server, &spool);
        c.args(["--sparql-post", how]);
        c
    };
    stdout(post("direct").arg("load").arg(milk()))?;
    let query = root().join("examples/milk/neighbours.rq");
    let arg = format!("@{}", query.display());
    let form = stdout(post("form").args(["query", &arg]))?;
    let direct = stdout(post("direct").args(["query", &arg]))?;
    assert!(form.contains("Cocoball_1"), "{form}");
    assert_eq!(form, direct);
    // An update sent one way is read the other.
    stdout(post("direct").args(["update", GOOD_UPDATE]))?;
    let spoons = stdout(post("form").args(["query", COUNT_SPOONS]))?;
    assert!(spoons.contains("0.4"), "{spoons}");
    Ok(())
}

const GOOD_UPDATE: &str = "PREFIX ex: <http://example.org/home#>
    PREFIX omrkf: <https://w3id.org/wasn/omrkf#> PREFIX wasn: <https://w3id.org/wasn#>
    INSERT DATA { ex:Spoon_9 a omrkf:PhysicalObject ; omrkf:on ex:Table_1 {| wasn:weight 0.4 |} }";
const BAD_UPDATE: &str = "PREFIX ex: <http://example.org/home#>
    PREFIX omrkf: <https://w3id.org/wasn/omrkf#> PREFIX wasn: <https://w3id.org/wasn#>
    INSERT DATA { ex:Fork_9 omrkf:on ex:Table_1 {| wasn:weight 1.5 |} }";
const COUNT_SPOONS: &str = "PREFIX ex: <http://example.org/home#>
    SELECT ?w WHERE { ex:Spoon_9 omrkf:on ex:Table_1 {| wasn:weight ?w |} }";

#[test]
fn every_command_runs_against_the_remote_store() -> Result {
    let server = Server::start()?;
    let dir = tempfile::tempdir()?;
    let spool = dir.path().join("spool");
    let w = || wasn(&server, &spool);
    stdout(w().arg("load").arg(milk()))?;
    stdout(w().args(["update", GOOD_UPDATE]))?;
    let rows = stdout(w().args(["query", "--format", "tsv", COUNT_SPOONS]))?;
    assert!(rows.contains("0.4"), "{rows}");
    // A weight the rules refuse is refused before the server sees it.
    let before = stdout(w().args(["export", "--format", "nquads"]))?;
    let refused = w().args(["update", BAD_UPDATE]).output()?;
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("invalid weight"));
    assert_eq!(stdout(w().args(["export", "--format", "nquads"]))?, before);
    let turtle = stdout(w().args(["export", "--format", "turtle"]))?;
    assert!(turtle.contains("Spoon_9"), "{turtle}");
    assert!(!turtle.contains("OMRKF"), "the ontology graph stays out");
    let stats = stdout(w().args(["stats", "--json"]))?;
    assert!(
        stats.contains("omrkf:on") || stats.contains("omrkf#on"),
        "{stats}"
    );
    stdout(w().arg("validate"))?;
    // The two endpoints named apart reach the same store.
    let apart = stdout(
        Command::cargo_bin("wasn")?
            .env_remove("WASN_STORE")
            .arg("--sparql-query")
            .arg([server.url().as_str(), "query"].concat())
            .arg("--sparql-update")
            .arg([server.url().as_str(), "update"].concat())
            .arg("--spool")
            .arg(&spool)
            .args(["stats", "--json"]),
    )?;
    assert_eq!(apart, stats);
    // A robot id that cannot name episodes is refused before anything runs.
    let bad = w().args(["--robot", "r 1", "stats"]).output()?;
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("invalid robot id"));
    let recommend = stdout(w().args([
        "recommend",
        "--goal",
        "http://example.org/home#Milk_1",
        "--at",
        "http://example.org/home#Node_1",
    ]))?;
    assert!(recommend.contains("omrkf:"), "{recommend}");
    // A persistent session of robot r1: its episode graph is named after it.
    let script = std::fs::read_to_string(root().join("examples/milk/scenario.jsonl"))?;
    let requests: String = script
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| [l, "\n"].concat())
        .collect();
    let session = stdout(
        w().args(["--robot", "r1", "session", "--policy", "paper"])
            .write_stdin(requests),
    )?;
    assert!(session.contains("goal_reached"), "{session}");
    let episodes = stdout(w().args(["episodes", "list", "--json"]))?;
    assert!(episodes.contains("urn:wasn:episode:r1:"), "{episodes}");
    let observed = stdout(w().args([
        "query",
        "--format",
        "tsv",
        "SELECT ?r WHERE { GRAPH ?episode { ?r wasn:observedBy <urn:wasn:robot:r1> } }",
    ]))?;
    // The relations the episode inferred (its dummies' links) name r1.
    assert!(observed.lines().count() > 1, "{observed}");
    Ok(())
}

#[test]
fn two_concurrent_learners_both_count() -> Result {
    const PER_LEARNER: usize = 60;
    let server = Server::start()?;
    let steps = std::sync::Arc::new(Increments::milk()?);
    server.connect()?.load_turtle("kb.ttl", &steps.kb)?;
    let learner = || {
        let (store, steps) = (server.connect().map_err(|e| e.to_string()), steps.clone());
        move || -> std::result::Result<(), String> {
            steps.learn(&store?, PER_LEARNER).map_err(|e| e.to_string())
        }
    };
    let a = std::thread::spawn(learner());
    let b = std::thread::spawn(learner());
    a.join().map_err(|_| "learner a panicked")??;
    b.join().map_err(|_| "learner b panicked")??;
    steps.assert_none_lost(&server.connect()?, PER_LEARNER)
}

#[test]
fn an_outcome_written_while_the_server_is_down_is_resent_when_it_is_back() -> Result {
    let mut server = Server::start()?;
    let dir = tempfile::tempdir()?;
    let spool = dir.path().join("spool");
    let local = dir.path().join("local");
    stdout(wasn(&server, &spool).arg("load").arg(milk()))?;
    stdout(embedded(&local).arg("load").arg(milk()))?;
    let script = std::fs::read_to_string(root().join("examples/milk/scenario.jsonl"))?;
    let requests: Vec<&str> = script.lines().filter(|l| l.starts_with('{')).collect();
    let (outcome, steps) = requests.split_last().ok_or("empty scenario")?;
    // The embedded store's run of the same scenario is the reference.
    let all: String = requests.iter().map(|l| [*l, "\n"].concat()).collect();
    stdout(
        embedded(&local)
            .args(["session", "--policy", "paper"])
            .write_stdin(all),
    )?;
    let mut session = std::process::Command::new(assert_cmd::cargo::cargo_bin("wasn"))
        .arg("--store")
        .arg(server.url())
        .arg("--spool")
        .arg(&spool)
        .args([
            "--remote-timeout",
            "2",
            "--robot",
            "r1",
            "session",
            "--policy",
            "paper",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()?;
    let mut input = session.stdin.take().ok_or("no stdin")?;
    let mut output = BufReader::new(session.stdout.take().ok_or("no stdout")?);
    let mut line = String::new();
    for step in steps {
        writeln!(input, "{step}")?;
        line.clear();
        output.read_line(&mut line)?;
        assert!(
            line.contains("\"ok\":true") || !line.contains("error"),
            "{line}"
        );
    }
    // Mid-episode: the server goes away before the outcome.
    server.kill();
    writeln!(input, "{outcome}")?;
    line.clear();
    output.read_line(&mut line)?;
    drop(input);
    let finished = session.wait_with_output()?;
    let stderr = String::from_utf8_lossy(&finished.stderr);
    assert!(
        line.contains("goal_reached") || line.contains("success"),
        "{line} {stderr}"
    );
    assert!(stderr.contains("re-sent at the next start"), "{stderr}");
    assert!(
        std::fs::read_dir(&spool)?.count() > 0,
        "the outcome is spooled"
    );
    // While it is down, a read says so after its retries, and exits non-zero.
    let down = wasn(&server, &spool).arg("stats").output()?;
    assert!(!down.status.success());
    let said = String::from_utf8_lossy(&down.stderr);
    assert!(
        said.contains("does not answer") && said.contains(&server.url()),
        "{said}"
    );
    assert!(std::fs::read_dir(&spool)?.count() > 0, "the spool is kept");
    // Back: the next start re-sends it, and nothing is lost.
    server.spawn()?;
    let export = stdout(wasn(&server, &spool).args(["export", "--format", "nquads"]))?;
    assert_eq!(std::fs::read_dir(&spool)?.count(), 0, "the spool is empty");
    let reference = stdout(embedded(&local).args(["export", "--format", "nquads"]))?;
    assert_eq!(weights(&export), weights(&reference));
    Ok(())
}

#[test]
fn a_growth_ring_costs_one_round_trip() -> Result {
    let server = Server::start()?;
    let store = server.connect()?;
    store.load_turtle("kb.ttl", &std::fs::read_to_string(milk())?)?;
    let schema = store.relation_schema()?;
    let ring = [iri("Milk_1"), iri("Table_1"), iri("Node_1")];
    let before = store.round_trips();
    let neighbours = store.neighbours_batch(&ring, &schema)?;
    assert_eq!(store.round_trips() - before, 1, "one request for the ring");
    assert!(
        ring.iter().all(|n| !neighbours[n].is_empty()),
        "{neighbours:?}"
    );
    // The same as the embedded store answers.
    let local = Store::in_memory()?;
    local.load_turtle("kb.ttl", &std::fs::read_to_string(milk())?)?;
    let here = local.neighbours_batch(&ring, &local.relation_schema()?)?;
    for n in &ring {
        assert_eq!(neighbours[n], here[n], "{n}");
    }
    Ok(())
}

#[test]
fn the_fleet_bench_says_how_soon_each_wasn_believed_the_moves() -> Result {
    let server = Server::start()?;
    let out = Command::cargo_bin("wasn")?
        .args(["bench", "fleet", "--server"])
        .arg(server.url())
        .args(["--robots", "2", "--seconds", "1", "--rooms", "6"])
        .args(["--rounds", "2", "--round-episodes", "3", "--p-move", "0.3"])
        .args(["--remote-timeout", "10"])
        .env_remove("WASN_STORE")
        .output()?;
    let table = String::from_utf8(out.stdout)?;
    assert!(
        out.status.success(),
        "{table}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cells = |row: &str| -> Result<Vec<String>> {
        let line = table
            .lines()
            .find(|l| l.contains(row))
            .ok_or(format!("no row {row}: {table}"))?;
        Ok(line
            .trim_matches(|c: char| c == '│' || c.is_whitespace())
            .split("  ")
            .map(str::trim)
            .filter(|c| !c.is_empty())
            .map(str::to_owned)
            .collect())
    };
    let share = |row: &[String]| -> Result<f64> { Ok(row[row.len() - 2].parse()?) };
    let floor = cells("never (the records as authored)")?;
    for mode in ["shared, every cycle", "shared, at each goal", "alone"] {
        let row = cells(mode)?;
        // Two robots, two rounds of three episodes each.
        assert_eq!(row[2], "12", "{row:?}");
        let noticed = share(&row)?;
        assert!((0.0..=1.0).contains(&noticed), "{row:?}");
        let episodes: f64 = row[row.len() - 1].parse()?;
        assert!(
            episodes >= 1.0,
            "a move is noticed after its episode at the earliest: {row:?}"
        );
    }
    // A wASN that keeps its records notices a move back to them at once.
    let back = share(&floor)?;
    assert!((0.0..=1.0).contains(&back), "{floor:?}");
    if back > 0.0 {
        assert_eq!(floor[floor.len() - 1], "1.00", "{floor:?}");
    }
    Ok(())
}
