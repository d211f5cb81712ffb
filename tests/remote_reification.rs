//! A fleet sharing one wASN on a server without triple terms (part
//! 2): `--store-profile reification`, the weights as RDF 1.1
//! `rdf:Statement`s, every request plain SPARQL 1.1. Run against the
//! reference server, Oxigraph server, which then holds RDF 1.1 data only,
//! so it proves the path the SPARQL 1.1 stores (Neptune, GraphDB,
//! Virtuoso, Stardog) take, and against Debian's Virtuoso 7.2. As
//! `tests/remote.rs`: each server on ephemeral 127.0.0.1 ports with a
//! temporary directory, stopped by a guard.

use assert_cmd::Command;
use oxigraph::model::NamedNode;
use std::path::Path;
use wasn::store::{RemoteOptions, Store, StoreProfile};

mod common;

use common::{
    Increments, Kind, Result, Server, assert_same_weights, fast, iri, milk, root, stdout, weights,
};

/// A store on `server`'s reification profile; with `plain`, sent the
/// requests of a server without `LATERAL`.
fn reification(server: &Server, plain: bool) -> Result<Store> {
    server.connect_with(&RemoteOptions {
        plain_sparql: plain,
        profile: StoreProfile::Reification,
        ..fast()
    })
}

/// `wasn` on the reification profile of `server`, with its own spool.
fn wasn(server: &Server, spool: &Path) -> Command {
    let mut c = Command::cargo_bin("wasn").expect("binary built");
    c.arg("--store")
        .arg(server.url())
        .args(["--store-profile", "reification"])
        .arg("--spool")
        .arg(spool)
        .args(["--remote-timeout", "5"])
        .env_remove("WASN_STORE")
        .env_remove("WASN_ROBOT")
        .env_remove("WASN_STORE_PROFILE");
    c
}

fn embedded(store: &Path) -> Command {
    let mut c = Command::cargo_bin("wasn").expect("binary built");
    c.arg("--store")
        .arg(store)
        .env_remove("WASN_STORE")
        .env_remove("WASN_STORE_PROFILE");
    c
}

/// A transcript with its episode ids (time, clock, process) dropped.
fn without_ids(transcript: &str) -> String {
    let mut rest = transcript;
    let mut out = String::new();
    while let Some(at) = rest.find("urn:wasn:episode:") {
        out.push_str(&rest[..at]);
        let tail = &rest[at..];
        rest = &tail[tail.find(['"', '/', ' ']).unwrap_or(tail.len())..];
    }
    out.push_str(rest);
    out
}

/// The scenario's requests, one a line.
fn requests() -> Result<String> {
    let script = std::fs::read_to_string(root().join("examples/milk/scenario.jsonl"))?;
    Ok(script
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| [l, "\n"].concat())
        .collect())
}

#[test]
fn the_papers_scenario_on_a_reification_server_recommends_as_the_embedded_store() -> Result {
    papers_scenario(Kind::Oxigraph)
}

#[test]
fn the_papers_scenario_on_virtuoso_recommends_as_the_embedded_store() -> Result {
    papers_scenario(Kind::Virtuoso)
}

fn papers_scenario(kind: Kind) -> Result {
    let server = Server::of(kind)?;
    let dir = tempfile::tempdir()?;
    let spool = dir.path().join("spool");
    let local = dir.path().join("local");
    stdout(wasn(&server, &spool).arg("load").arg(milk()))?;
    stdout(embedded(&local).arg("load").arg(milk()))?;
    let session = |c: &mut Command| -> Result<String> {
        stdout(
            c.args(["session", "--policy", "paper"])
                .write_stdin(requests()?),
        )
    };
    let remote = session(&mut wasn(&server, &spool))?;
    let here = session(&mut embedded(&local))?;
    assert!(remote.contains("goal_reached"), "{remote}");
    assert!(remote.contains("lookAround"), "{remote}");
    assert_eq!(without_ids(&remote), without_ids(&here));
    // What the outcome learnt is the embedded store's, weight for weight.
    let export = |c: &mut Command| stdout(c.args(["export", "--format", "nquads"]));
    let remote_weights = weights(&export(&mut wasn(&server, &spool))?);
    assert!(!remote_weights.is_empty());
    assert_same_weights(&remote_weights, &weights(&export(&mut embedded(&local))?));
    Ok(())
}

/// Every triple term on the server, in any graph: none on RDF 1.1 data.
const TRIPLE_TERMS: &str = "SELECT (COUNT(*) AS ?n) WHERE {
    { GRAPH ?g { ?s ?p ?o } } UNION { ?s ?p ?o } FILTER(isTRIPLE(?o)) }";
/// The knowledge base as the server holds it.
const KB_GRAPH: &str =
    "CONSTRUCT { ?s ?p ?o } WHERE { GRAPH <https://w3id.org/wasn/kb> { ?s ?p ?o } }";
/// The statements the server holds instead.
const STATEMENTS: &str = "SELECT (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?r a rdf:Statement } }";
const GOOD_UPDATE: &str = "PREFIX ex: <http://example.org/home#>
    PREFIX omrkf: <https://w3id.org/wasn/omrkf#> PREFIX wasn: <https://w3id.org/wasn#>
    INSERT DATA { ex:Spoon_9 a omrkf:PhysicalObject ; omrkf:on ex:Table_1 {| wasn:weight 0.4 |} }";
const BAD_UPDATE: &str = "PREFIX ex: <http://example.org/home#>
    PREFIX omrkf: <https://w3id.org/wasn/omrkf#> PREFIX wasn: <https://w3id.org/wasn#>
    INSERT DATA { ex:Fork_9 omrkf:on ex:Table_1 {| wasn:weight 1.5 |} }";
/// The user's query sees the data as the server holds it.
const SPOON_WEIGHT: &str = "PREFIX ex: <http://example.org/home#>
    SELECT ?w WHERE { ?r rdf:subject ex:Spoon_9 ; rdf:predicate omrkf:on ;
    rdf:object ex:Table_1 ; wasn:weight ?w }";

/// The one number of a `SELECT (COUNT(*) AS ?n)` in TSV.
fn count(tsv: &str) -> Result<u64> {
    let cell = tsv.lines().nth(1).ok_or("no row")?;
    let digits: String = cell.chars().filter(char::is_ascii_digit).collect();
    Ok(digits.parse()?)
}

#[test]
fn every_command_runs_against_a_reification_server_and_it_holds_rdf_1_1() -> Result {
    every_command(Kind::Oxigraph)
}

#[test]
fn every_command_runs_against_virtuoso() -> Result {
    every_command(Kind::Virtuoso)
}

fn every_command(kind: Kind) -> Result {
    let server = Server::of(kind)?;
    let dir = tempfile::tempdir()?;
    let (spool, local) = (dir.path().join("spool"), dir.path().join("local"));
    let w = || wasn(&server, &spool);
    stdout(w().arg("load").arg(milk()))?;
    stdout(embedded(&local).arg("load").arg(milk()))?;
    stdout(w().args(["update", GOOD_UPDATE]))?;
    stdout(embedded(&local).args(["update", GOOD_UPDATE]))?;
    let rows = stdout(w().args(["query", "--format", "tsv", SPOON_WEIGHT]))?;
    assert!(rows.contains("0.4"), "{rows}");
    // A weight the rules refuse is refused before the server sees it.
    let before = stdout(w().args(["export", "--format", "nquads"]))?;
    let refused = w().args(["update", BAD_UPDATE]).output()?;
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("invalid weight"));
    assert_same_weights(
        &weights(&stdout(w().args(["export", "--format", "nquads"]))?),
        &weights(&before),
    );
    // The export is the RDF 1.2 knowledge base, as the embedded store's.
    let turtle = stdout(w().args(["export", "--format", "turtle"]))?;
    assert!(
        turtle.contains("Spoon_9") && turtle.contains("wasn:weight"),
        "{turtle}"
    );
    assert!(!turtle.contains("rdf:Statement"), "{turtle}");
    let here = stdout(embedded(&local).args(["export", "--format", "nquads"]))?;
    assert_same_weights(&weights(&before), &weights(&here));
    // The server's knowledge base is what the `reification` export profile
    // writes of the same data: one mapping for both.
    let server_kb = dir.path().join("server.ttl");
    std::fs::write(&server_kb, stdout(w().args(["query", KB_GRAPH]))?)?;
    let exported = dir.path().join("export.ttl");
    stdout(
        embedded(&local)
            .args(["export", "--profile", "reification", "-o"])
            .arg(&exported),
    )?;
    let same = stdout(
        Command::cargo_bin("wasn")?
            .arg("diff")
            .arg(&server_kb)
            .arg(&exported),
    )?;
    assert!(same.starts_with("same"), "{same}");
    // Statistics and validation read the statements as reifiers.
    let stats = stdout(w().args(["stats", "--json"]))?;
    let local_stats = stdout(embedded(&local).args(["stats", "--json"]))?;
    // The quad count differs: statements take more quads than reifiers.
    let trimmed = |s: &str| -> Result<String> {
        let mut v: serde_json::Value = serde_json::from_str(s)?;
        if let Some(o) = v.as_object_mut() {
            o.remove("quads");
        }
        Ok(v.to_string())
    };
    common::assert_same_json(&trimmed(&stats)?, &trimmed(&local_stats)?)?;
    assert_eq!(
        stdout(w().args(["validate"]))?,
        stdout(embedded(&local).args(["validate"]))?
    );
    let recommend = |c: &mut Command| {
        stdout(c.args([
            "recommend",
            "--goal",
            "http://example.org/home#Milk_1",
            "--at",
            "http://example.org/home#Node_1",
        ]))
    };
    assert_eq!(recommend(&mut w())?, recommend(&mut embedded(&local))?);
    let session = stdout(
        w().args(["--robot", "r1", "session", "--policy", "paper"])
            .write_stdin(requests()?),
    )?;
    assert!(session.contains("goal_reached"), "{session}");
    let episodes = stdout(w().args(["episodes", "list", "--json"]))?;
    assert!(episodes.contains("urn:wasn:episode:r1:"), "{episodes}");
    // RDF 1.1 data: no triple term in any graph (Virtuoso has none to
    // ask about), the weights on statements (the knowledge base's, the
    // ontology's couplings, the episode's).
    if kind == Kind::Oxigraph {
        let terms = stdout(w().args(["query", "--format", "tsv", TRIPLE_TERMS]))?;
        assert_eq!(count(&terms)?, 0, "{terms}");
    }
    let statements = stdout(w().args(["query", "--format", "tsv", STATEMENTS]))?;
    assert!(count(&statements)? > 10, "{statements}");
    // One server, one profile: reading it as rdf12 would see no weight.
    let other = Command::cargo_bin("wasn")?
        .env_remove("WASN_STORE_PROFILE")
        .arg("--store")
        .arg(server.url())
        .arg("--spool")
        .arg(&spool)
        .arg("stats")
        .output()?;
    assert!(!other.status.success());
    let said = String::from_utf8_lossy(&other.stderr);
    if kind == Kind::Oxigraph {
        assert!(said.contains("another store profile"), "{said}");
    }
    // An embedded store is RDF 1.2: the profile is refused there.
    let wrong = embedded(&local)
        .args(["--store-profile", "reification", "stats"])
        .output()?;
    assert!(!wrong.status.success());
    Ok(())
}

#[test]
fn two_concurrent_learners_both_count_on_a_reification_server() -> Result {
    concurrent_learners(Kind::Oxigraph)
}

#[test]
fn two_concurrent_learners_both_count_on_virtuoso() -> Result {
    concurrent_learners(Kind::Virtuoso)
}

fn concurrent_learners(kind: Kind) -> Result {
    const PER_LEARNER: usize = 40;
    let server = Server::of(kind)?;
    let steps = std::sync::Arc::new(Increments::milk()?);
    reification(&server, false)?.load_turtle("kb.ttl", &steps.kb)?;
    let learner = |plain: bool| {
        let store = reification(&server, plain).map_err(|e| e.to_string());
        let steps = steps.clone();
        move || -> std::result::Result<(), String> {
            steps.learn(&store?, PER_LEARNER).map_err(|e| e.to_string())
        }
    };
    // One learner sends plain SPARQL 1.1, the other uses LATERAL.
    let a = std::thread::spawn(learner(true));
    let b = std::thread::spawn(learner(false));
    a.join().map_err(|_| "learner a panicked")??;
    b.join().map_err(|_| "learner b panicked")??;
    let tolerance = if kind == Kind::Virtuoso { 1e-12 } else { 0.0 };
    steps.assert_none_lost_within(&reification(&server, false)?, PER_LEARNER, tolerance)
}

#[test]
fn eight_concurrent_learners_lose_nothing_on_virtuoso() -> Result {
    const LEARNERS: usize = 8;
    const PER_LEARNER: usize = 10;
    let server = Server::virtuoso()?;
    let steps = std::sync::Arc::new(Increments::milk()?);
    reification(&server, false)?.load_turtle("kb.ttl", &steps.kb)?;
    let learners: Vec<_> = (0..LEARNERS)
        .map(|_| {
            let store = reification(&server, false).map_err(|e| e.to_string());
            let steps = steps.clone();
            std::thread::spawn(move || -> std::result::Result<(), String> {
                steps.learn(&store?, PER_LEARNER).map_err(|e| e.to_string())
            })
        })
        .collect();
    for l in learners {
        l.join().map_err(|_| "a learner panicked")??;
    }
    steps.assert_none_lost_of(&reification(&server, false)?, LEARNERS, PER_LEARNER, 1e-12)
}

#[test]
fn a_learning_write_records_the_nodes_it_touched_on_virtuoso() -> Result {
    let server = Server::virtuoso()?;
    let steps = Increments::milk()?;
    let (mine, other) = (reification(&server, false)?, reification(&server, false)?);
    mine.load_turtle("kb.ttl", &steps.kb)?;
    let first = mine.others_learning(None)?.ok_or("a remote store")?;
    steps.learn(&other, 2)?;
    let now = mine
        .others_learning(Some(first.sequence))?
        .ok_or("remote")?;
    assert_eq!((now.others, now.sequence), (2, first.sequence + 2));
    let touched = now.touched.ok_or("each write left its record")?;
    assert_eq!(
        touched,
        [iri("Milk_1"), iri("Cocoball_1")].into_iter().collect()
    );
    Ok(())
}

#[test]
fn the_fleet_bench_loses_no_update_on_virtuoso() -> Result {
    let server = Server::virtuoso()?;
    let out = Command::cargo_bin("wasn")?
        .args(["bench", "fleet", "--server"])
        .arg(server.url())
        .args([
            "--store-profile",
            "reification",
            "--robots",
            "2",
            "--seconds",
            "2",
        ])
        .args(["--rounds", "0", "--rooms", "6", "--remote-timeout", "10"])
        .env_remove("WASN_STORE")
        .output()?;
    let table = String::from_utf8(out.stdout)?;
    assert!(
        out.status.success(),
        "{table}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!table.contains("LOST UPDATES"), "{table}");
    let row = table
        .lines()
        .find(|l| l.contains("server reification"))
        .ok_or("no server row")?;
    // Both robots ran episodes and the replay compared edges.
    let cells: Vec<&str> = row.split_whitespace().collect();
    let episodes: usize = cells[4].parse()?;
    assert!(episodes > 0, "{row}");
    Ok(())
}

#[test]
fn a_growth_ring_costs_one_round_trip_on_a_reification_server() -> Result {
    growth_ring(Kind::Oxigraph)
}

#[test]
fn a_growth_ring_costs_one_round_trip_on_virtuoso() -> Result {
    growth_ring(Kind::Virtuoso)
}

fn growth_ring(kind: Kind) -> Result {
    let server = Server::of(kind)?;
    let kb = std::fs::read_to_string(milk())?;
    reification(&server, false)?.load_turtle("kb.ttl", &kb)?;
    let local = Store::in_memory()?;
    local.load_turtle("kb.ttl", &kb)?;
    let local_schema = local.relation_schema()?;
    let ring = [iri("Milk_1"), iri("Table_1"), iri("Node_1")];
    let here = local.neighbours_batch(&ring, &local_schema)?;
    let local_facts = local.node_facts_batch(&ring)?;
    // Both the requests with LATERAL and the plain SPARQL 1.1 ones.
    for plain in [false, true] {
        let store = reification(&server, plain)?;
        let schema = store.relation_schema()?;
        let before = store.round_trips();
        let neighbours = store.neighbours_batch(&ring, &schema)?;
        assert_eq!(store.round_trips() - before, 1, "one request for the ring");
        let facts = store.node_facts_batch(&ring)?;
        for n in &ring {
            assert!(!here[n].is_empty(), "{n}");
            assert_eq!(neighbours[n], here[n], "{n} plain={plain}");
            assert_eq!(facts[n].types, local_facts[n].types, "{n}");
            assert_eq!(facts[n].actions, local_facts[n].actions, "{n}");
        }
        assert_eq!(store.all_edges(&schema)?, local.all_edges(&local_schema)?);
        assert_eq!(
            store.class_index()?.couplings,
            local.class_index()?.couplings
        );
        let on = NamedNode::new_unchecked("https://w3id.org/wasn/omrkf#on");
        assert_eq!(store.mean_weight(&on)?, local.mean_weight(&on)?);
    }
    Ok(())
}
