//! A fleet sharing one wASN: the remote store against the reference
//! server, Oxigraph server (`oxigraph serve`, installed by
//! `scripts/setup-tests.sh` from PyPI), started on an ephemeral 127.0.0.1 port with a
//! temporary directory and stopped by a guard. Without the binary these
//! tests fail: the set-up installs it.

use assert_cmd::Command;
use oxigraph::model::{NamedNode, Triple};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::Stdio;
use wasn::store::{Learning, Store};

mod common;

use common::{Increments, Result, Server, iri, milk, root, stdout, weight_of, weights};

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

/// The weight the BoP of `episode` holds for the edge `from p to`.
fn bop_weight(episode: &wasn::engine::Episode, from: &NamedNode, to: &NamedNode) -> Option<f64> {
    let (a, b) = (episode.bop().id(from)?, episode.bop().id(to)?);
    episode
        .bop()
        .edges_of(a)
        .find(|(e, other)| *other == b && e.from == a)
        .map(|(e, _)| e.weight.get())
}

/// A server holding the milk KB, and its edge `Milk_1 right Cocoball_1`.
fn milk_server() -> Result<(Server, NamedNode, NamedNode, Triple)> {
    let server = Server::start()?;
    server
        .connect()?
        .load_turtle("kb.ttl", &std::fs::read_to_string(milk())?)?;
    let (milk_1, cocoball) = (iri("Milk_1"), iri("Cocoball_1"));
    let edge = Triple::new(
        milk_1.clone(),
        NamedNode::new_unchecked("https://w3id.org/wasn/omrkf#right"),
        cocoball.clone(),
    );
    Ok((server, milk_1, cocoball, edge))
}

#[test]
fn another_robots_learning_reaches_an_engine_at_its_next_goal() -> Result {
    use wasn::engine::{Config, Engine, Goal, Observation};
    let (server, milk_1, cocoball, edge) = milk_server()?;
    let mine = server.connect()?;
    let mut engine = Engine::new(&mine, Config::default())?;
    let goal = Goal {
        target: milk_1.clone(),
        action: None,
    };
    let at = Observation {
        at: Some(iri("Node_1")),
        objects: vec![iri("Waffle_1")],
        ..Observation::default()
    };
    let start = |engine: &mut Engine<'_>, n: &str| {
        engine.start(
            NamedNode::new_unchecked(["urn:wasn:episode:test:", n].concat()),
            &goal,
            &at,
            "2026-01-01T00:00:00Z",
            None,
        )
    };
    let (first, _) = start(&mut engine, "1")?;
    let before = bop_weight(&first, &milk_1, &cocoball).ok_or("the edge is in the BoP")?;
    // Another robot learns on the same server.
    let other = server.connect()?;
    let change = Learning {
        triple: edge.clone(),
        target: 0.0,
        activation: 1.0,
        eta: 0.5,
        expected: None,
    };
    other.learn(
        &[change],
        "2026-01-01T00:00:00Z",
        &NamedNode::new_unchecked("urn:wasn:episode:other:1"),
    )?;
    let now = weight_of(&other, &edge)?;
    assert!((now - before).abs() > 0.1, "{before} -> {now}");
    let (second, _) = start(&mut engine, "2")?;
    assert_eq!(bop_weight(&second, &milk_1, &cocoball), Some(now));
    Ok(())
}

#[test]
fn another_robots_learning_of_an_individuals_own_action_reaches_the_next_goal() -> Result {
    use wasn::engine::{Config, Engine, Goal, Observation};
    let (server, milk_1, _, _) = milk_server()?;
    // Milk_1 states a coupling of its own, a relation eq. (12) weighs.
    let recognize = NamedNode::new_unchecked("https://w3id.org/wasn/omrkf#recognizeObject");
    server.connect()?.load_turtle(
        "own.ttl",
        "@prefix omrkf: <https://w3id.org/wasn/omrkf#> . @prefix wasn: <https://w3id.org/wasn#> .\n\
         <http://example.org/home#Milk_1> omrkf:hasAction omrkf:recognizeObject {| wasn:weight 0.5 |} .",
    )?;
    let coupling = Triple::new(
        milk_1.clone(),
        NamedNode::new_unchecked("https://w3id.org/wasn/omrkf#hasAction"),
        recognize.clone(),
    );
    let mine = server.connect()?;
    let mut engine = Engine::new(&mine, Config::default())?;
    let goal = Goal {
        target: milk_1.clone(),
        action: None,
    };
    let at = Observation {
        at: Some(iri("Node_1")),
        ..Observation::default()
    };
    let weight = |ep: &wasn::engine::Episode| -> Option<f64> {
        let node = ep.bop().node(ep.bop().id(&milk_1)?);
        node.actions
            .iter()
            .find(|a| a.action == recognize)
            .map(|a| a.weight.get())
    };
    let name = |n: &str| NamedNode::new_unchecked(["urn:wasn:episode:own:", n].concat());
    let (first, _) = engine.start(name("1"), &goal, &at, "2026-01-01T00:00:00Z", None)?;
    assert_eq!(weight(&first), Some(0.5));
    let other = server.connect()?;
    other.learn(
        &[Learning {
            triple: coupling.clone(),
            target: 0.0,
            activation: 1.0,
            eta: 0.5,
            expected: None,
        }],
        "2026-01-01T00:00:00Z",
        &NamedNode::new_unchecked("urn:wasn:episode:other:own"),
    )?;
    let now = weight_of(&other, &coupling)?;
    assert!((now - 0.5).abs() > 0.1, "0.5 -> {now}");
    let (second, _) = engine.start(name("2"), &goal, &at, "2026-01-01T00:00:01Z", None)?;
    assert_eq!(weight(&second), Some(now));
    Ok(())
}

#[test]
fn another_robots_learning_reaches_a_running_episode_within_one_cycle() -> Result {
    use wasn::engine::{Config, Engine, Goal, Observation};
    let (server, milk_1, cocoball, edge) = milk_server()?;
    let at = Observation {
        at: Some(iri("Node_1")),
        objects: vec![iri("Waffle_1")],
        ..Observation::default()
    };
    let goal = Goal {
        target: milk_1.clone(),
        action: None,
    };
    // Per cycle, and (the setting off) only at the next goal.
    for every_cycle in [true, false] {
        let mine = server.connect()?;
        let config = Config {
            share_every_cycle: every_cycle,
            ..Config::default()
        };
        let mut engine = Engine::new(&mine, config)?;
        let name = format!("urn:wasn:episode:cycle:{every_cycle}");
        let (mut ep, _) = engine.start(
            NamedNode::new_unchecked(name),
            &goal,
            &at,
            "2026-01-01T00:00:00Z",
            None,
        )?;
        let before = bop_weight(&ep, &milk_1, &cocoball).ok_or("the edge is in the BoP")?;
        let other = server.connect()?;
        other.learn(
            &[Learning {
                triple: edge.clone(),
                target: 0.0,
                activation: 1.0,
                eta: 0.5,
                expected: None,
            }],
            "2026-01-01T00:00:00Z",
            &NamedNode::new_unchecked("urn:wasn:episode:other:2"),
        )?;
        let now = weight_of(&other, &edge)?;
        assert!((now - before).abs() > 0.01, "{before} -> {now}");
        let asked = mine.round_trips();
        engine.observe(&mut ep, &at, "2026-01-01T00:00:01Z", None)?;
        let shared = mine.round_trips() - asked;
        let seen = bop_weight(&ep, &milk_1, &cocoball);
        if every_cycle {
            assert_eq!(seen, Some(now));
        } else {
            assert_eq!(seen, Some(before));
        }
        // The same cycle again, nobody else learning since.
        let asked = mine.round_trips();
        engine.observe(&mut ep, &at, "2026-01-01T00:00:02Z", None)?;
        let quiet = mine.round_trips() - asked;
        if every_cycle {
            // To ask, to read the BoP's relations and the goal's sightings
            // again; what learning cannot change (the nodes' facts) is not
            // read again, then or in the next cycle.
            assert!(shared <= 3, "{shared} requests");
            assert_eq!(quiet, 1, "only the question");
        } else {
            assert_eq!((shared, quiet), (0, 0));
        }
    }
    Ok(())
}

#[test]
fn answering_first_a_quiet_cycle_asks_nothing_and_another_robots_learning_still_reaches_it()
-> Result {
    use wasn::engine::{Config, Engine, Goal, Observation};
    let (server, milk_1, cocoball, edge) = milk_server()?;
    let at = Observation {
        at: Some(iri("Node_1")),
        objects: vec![iri("Waffle_1")],
        ..Observation::default()
    };
    let goal = Goal {
        target: milk_1.clone(),
        action: None,
    };
    let mine = server.connect()?;
    let config = Config {
        answer_first: true,
        ..Config::default()
    };
    let mut engine = Engine::new(&mine, config)?;
    let name = NamedNode::new_unchecked("urn:wasn:episode:first:1");
    let (mut ep, _) = engine.start(name.clone(), &goal, &at, "2026-01-01T00:00:00Z", Some("g"))?;
    let events = |store: &wasn::store::Store| -> Result<usize> {
        let quads = store.graph_quads(&name)?;
        Ok(quads
            .iter()
            .filter(|q| q.predicate.as_str() == "https://w3id.org/wasn#event")
            .count())
    };
    assert_eq!((ep.unwritten(), events(&mine)?), (1, 0));
    let before = bop_weight(&ep, &milk_1, &cocoball).ok_or("the edge is in the BoP")?;
    let other = server.connect()?;
    other.learn(
        &[Learning {
            triple: edge.clone(),
            target: 0.0,
            activation: 1.0,
            eta: 0.5,
            expected: None,
        }],
        "2026-01-01T00:00:00Z",
        &NamedNode::new_unchecked("urn:wasn:episode:other:3"),
    )?;
    let now = weight_of(&other, &edge)?;
    assert!((now - before).abs() > 0.01, "{before} -> {now}");
    // The cycle after the learning, then a quiet one.
    for t in ["2026-01-01T00:00:01Z", "2026-01-01T00:00:02Z"] {
        // While the robot acts: the answer's write, the check, the re-read.
        engine.flush(&mut ep)?;
        assert_eq!(ep.unwritten(), 0);
        engine.read_ahead(&ep)?;
        let asked = mine.round_trips();
        engine.observe(&mut ep, &at, t, Some("o"))?;
        assert_eq!(mine.round_trips() - asked, 0, "the cycle at {t} asked");
        assert_eq!(bop_weight(&ep, &milk_1, &cocoball), Some(now));
    }
    engine.flush(&mut ep)?;
    assert_eq!(events(&mine)?, 3);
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
