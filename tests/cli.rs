//! The foundation through the `wasn` binary: load, query, update, export,
//! stats, validate, their errors and atomicity, and a held store.

use assert_cmd::Command;
use predicates::prelude::*;
use std::path::{Path, PathBuf};

type Result = std::result::Result<(), Box<dyn std::error::Error>>;

fn fixture(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(path)
}

fn milk() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/milk/kb.ttl")
}

/// A fresh store in a temporary directory, loaded with the paper's KB (the
/// directory lives as long as the returned guard).
fn milk_store()
-> std::result::Result<(tempfile::TempDir, std::path::PathBuf), Box<dyn std::error::Error>> {
    let dir = tempfile::tempdir()?;
    let store = dir.path().join("s");
    wasn(&store).arg("load").arg(milk()).assert().success();
    Ok((dir, store))
}

/// `wasn session` under the paper's policy, with the `ex:` prefix, fed
/// `input`.
fn paper_session(
    store: &std::path::Path,
    input: impl Into<Vec<u8>>,
) -> std::result::Result<std::process::Output, Box<dyn std::error::Error>> {
    Ok(wasn(store)
        .args([
            "session",
            "--policy",
            "paper",
            "--prefix",
            "ex=http://example.org/home#",
        ])
        .write_stdin(input)
        .output()?)
}

fn wasn(store: &Path) -> Command {
    let mut c = Command::cargo_bin("wasn").expect("binary built");
    c.arg("--store").arg(store).env_remove("WASN_STORE");
    c
}

fn dump(store: &Path) -> String {
    let out = wasn(store)
        .args(["export", "--format", "nquads"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let mut lines: Vec<String> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect();
    lines.sort();
    lines.join("\n")
}

#[test]
fn loads_every_format_in_one_transaction() -> Result {
    let dir = tempfile::tempdir()?;
    let store = dir.path().join("s");
    let files = ["kb.ttl", "kb.trig", "kb.nt", "kb.nq", "kb.rdf"];
    let mut cmd = wasn(&store);
    cmd.arg("load");
    for f in files {
        cmd.arg(fixture(&format!("formats/{f}")));
    }
    cmd.assert()
        .success()
        .stdout(predicate::str::contains("loaded 5 file(s)"))
        .stdout(predicate::str::contains("3 weighted edges").not())
        .stdout(predicate::str::contains("4 weighted edges"));
    // One individual from each file is there, with its weight where it has one.
    let q = "PREFIX ex: <http://example.org/t#>
        SELECT ?x ?w WHERE {
          VALUES ?x { ex:Cup_1 ex:Cup_2 ex:Box_1 ex:Jar_1 ex:Plate_1 }
          ?x ?p ?o . FILTER(?p != rdf:type)
          OPTIONAL { ?x ?p ?o {| wasn:weight ?w |} }
        } ORDER BY ?x";
    wasn(&store)
        .args(["query", q, "--format", "csv"])
        .assert()
        .success()
        .stdout(predicate::str::contains("http://example.org/t#Box_1,0.35"))
        .stdout(predicate::str::contains("http://example.org/t#Cup_1,0.6"))
        .stdout(predicate::str::contains("http://example.org/t#Cup_2,0.4"))
        .stdout(predicate::str::contains("http://example.org/t#Jar_1,0.9"))
        .stdout(predicate::str::contains(
            "http://example.org/t#Plate_1,\r\n",
        ));
    // The named graphs of TriG and N-Quads are kept.
    wasn(&store)
        .args([
            "query",
            "ASK { GRAPH <http://example.org/t#Notes> { ?s ?p ?o } }",
        ])
        .assert()
        .success()
        .stdout("true\n");
    Ok(())
}

#[test]
fn format_flag_overrides_the_extension() -> Result {
    let dir = tempfile::tempdir()?;
    let copy = dir.path().join("kb.data");
    std::fs::copy(fixture("formats/kb.ttl"), &copy)?;
    let store = dir.path().join("s");
    wasn(&store)
        .arg("load")
        .arg(&copy)
        .assert()
        .failure()
        .stderr(predicate::str::contains("unknown RDF format"));
    wasn(&store)
        .args(["load", "--format", "turtle"])
        .arg(&copy)
        .assert()
        .success();
    Ok(())
}

#[test]
fn query_in_every_result_format() -> Result {
    let (dir, store) = milk_store()?;
    let q = "PREFIX ex: <http://example.org/home#>
        SELECT ?o ?w WHERE { ex:Milk_1 omrkf:right ?o {| wasn:weight ?w |} }";
    wasn(&store)
        .args(["query", q])
        .assert()
        .success()
        .stdout(predicate::str::contains("Cocoball_1"))
        .stdout(predicate::str::contains("0.77"))
        .stdout(predicate::str::contains("1 row(s)"));
    let json = wasn(&store)
        .args(["query", q, "--format", "json"])
        .output()?;
    let v: serde_json::Value = serde_json::from_slice(&json.stdout)?;
    assert_eq!(v["head"]["vars"], serde_json::json!(["o", "w"]));
    assert_eq!(
        v["results"]["bindings"][0]["o"]["value"],
        "http://example.org/home#Cocoball_1"
    );
    wasn(&store)
        .args(["query", q, "--format", "csv"])
        .assert()
        .success()
        .stdout("o,w\r\nhttp://example.org/home#Cocoball_1,0.77\r\n");
    wasn(&store)
        .args(["query", q, "--format", "tsv"])
        .assert()
        .success()
        .stdout(predicate::str::starts_with(
            "?o\t?w\n<http://example.org/home#Cocoball_1>\t",
        ));
    wasn(&store)
        .args(["query", q, "--format", "xml"])
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "<uri>http://example.org/home#Cocoball_1</uri>",
        ));
    wasn(&store)
        .args(["query", "ASK { ?s omrkf:right ?o }", "--format", "json"])
        .assert()
        .success()
        .stdout(predicate::str::contains("\"boolean\":true"));
    wasn(&store)
        .args([
            "query",
            "PREFIX ex: <http://example.org/home#> CONSTRUCT { ex:Milk_1 omrkf:right ?o } WHERE { ex:Milk_1 omrkf:right ?o }",
        ])
        .assert()
        .success()
        .stdout(predicate::str::contains("omrkf:right"));
    // @FILE reads the query from a file.
    let file = dir.path().join("q.rq");
    std::fs::write(&file, q)?;
    wasn(&store)
        .args(["query", &format!("@{}", file.display()), "--format", "csv"])
        .assert()
        .success()
        .stdout(predicate::str::contains("Cocoball_1"));
    Ok(())
}

#[test]
fn update_is_applied_and_a_broken_one_changes_nothing() -> Result {
    let (_dir, store) = milk_store()?;
    wasn(&store)
        .args([
            "update",
            "PREFIX ex: <http://example.org/home#>
             DELETE { ?r wasn:weight ?w } INSERT { ?r wasn:weight 0.5 }
             WHERE { ?r rdf:reifies <<( ex:Milk_1 omrkf:right ex:Cocoball_1 )>> ; wasn:weight ?w }",
        ])
        .assert()
        .success();
    wasn(&store)
        .args([
            "query",
            "PREFIX ex: <http://example.org/home#> SELECT ?w WHERE { ex:Milk_1 omrkf:right ex:Cocoball_1 {| wasn:weight ?w |} }",
            "--format",
            "csv",
        ])
        .assert()
        .success()
        .stdout("w\r\n0.5\r\n");
    let before = dump(&store);
    wasn(&store)
        .args(["update", "INSERT DATA { <http://x> <http://y> "])
        .assert()
        .failure()
        .stderr(predicate::str::contains("invalid SPARQL: error at 1:"));
    assert_eq!(before, dump(&store));
    Ok(())
}

#[test]
fn broken_query_names_its_position() -> Result {
    let dir = tempfile::tempdir()?;
    let store = dir.path().join("s");
    wasn(&store)
        .args(["query", "SELECT * WHERE {\n ?s ?p }"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("error at 2:"));
    Ok(())
}

#[test]
fn export_round_trips_through_every_format() -> Result {
    let dir = tempfile::tempdir()?;
    let store = dir.path().join("s");
    wasn(&store)
        .arg("load")
        .arg(milk())
        .arg(fixture("formats/kb.trig"))
        .assert()
        .success();
    let reference = wasn(&store)
        .args(["export", "--format", "nquads"])
        .output()?
        .stdout;
    let reference_default = wasn(&store)
        .args(["export", "--format", "ntriples"])
        .output()?
        .stdout;
    for (format, ext, all_graphs) in [
        ("turtle", "ttl", false),
        ("trig", "trig", true),
        ("nquads", "nq", true),
        ("ntriples", "nt", false),
    ] {
        let file = dir.path().join(format!("out.{ext}"));
        wasn(&store)
            .args(["export", "--format", format, "-o"])
            .arg(&file)
            .assert()
            .success();
        let fresh = dir.path().join(format!("fresh-{format}"));
        wasn(&fresh).arg("load").arg(&file).assert().success();
        let (what, expected) = if all_graphs {
            ("nquads", &reference)
        } else {
            ("ntriples", &reference_default)
        };
        let got = wasn(&fresh)
            .args(["export", "--format", what])
            .output()?
            .stdout;
        assert!(
            wasn::rdf_io::diff::isomorphic_nquads(
                std::str::from_utf8(expected)?,
                std::str::from_utf8(&got)?
            )?,
            "{format} export does not load back as the same dataset"
        );
    }
    // Annotations survive: the Turtle export still carries the weight.
    let ttl = std::fs::read_to_string(dir.path().join("out.ttl"))?;
    assert!(ttl.contains("rdf:reifies") || ttl.contains("{|"));
    assert!(ttl.contains("0.77"));
    Ok(())
}

#[test]
fn malformed_turtle_names_file_line_and_column_and_changes_nothing() -> Result {
    let (_dir, store) = milk_store()?;
    let before = dump(&store);
    let bad = fixture("errors/syntax.ttl");
    wasn(&store)
        .arg("load")
        .arg(fixture("formats/kb.ttl"))
        .arg(&bad)
        .assert()
        .code(2)
        .stderr(predicate::str::contains(format!("{}:4:", bad.display())));
    assert_eq!(
        before,
        dump(&store),
        "a failed load must leave the store as it was"
    );
    Ok(())
}

#[test]
fn weights_outside_the_unit_interval_are_refused() -> Result {
    let (_dir, store) = milk_store()?;
    let before = dump(&store);
    for (file, shown) in [
        ("errors/weight_high.ttl", "1.5"),
        ("errors/weight_nan.ttl", "NaN"),
        ("errors/weight_text.ttl", "high"),
    ] {
        wasn(&store)
            .arg("load")
            .arg(fixture(file))
            .assert()
            .code(2)
            .stderr(predicate::str::contains("invalid weight on"))
            .stderr(predicate::str::contains(shown))
            .stderr(predicate::str::contains(file));
        assert_eq!(before, dump(&store));
    }
    Ok(())
}

#[test]
fn validate_accepts_the_example_and_reports_a_bad_kb() -> Result {
    let dir = tempfile::tempdir()?;
    let good = dir.path().join("good");
    wasn(&good).arg("load").arg(milk()).assert().success();
    wasn(&good)
        .arg("validate")
        .assert()
        .success()
        .stdout(predicate::str::contains("0 problem(s)"));

    let bad = dir.path().join("bad");
    wasn(&bad)
        .arg("load")
        .arg(fixture("errors/invalid_kb.ttl"))
        .assert()
        .success();
    // A weight out of range is refused by an update as by a load.
    wasn(&bad)
        .args([
            "update",
            "INSERT DATA { <http://example.org/t#A> omrkf:on <http://example.org/t#B> {| wasn:weight 2.0 |} }",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("invalid weight on <http://example.org/t#A>"));
    wasn(&bad)
        .arg("validate")
        .assert()
        .code(1)
        .stdout(predicate::str::contains(
            "hasAction target is not an omrkf:Action",
        ))
        .stdout(predicate::str::contains("http://example.org/t#Dance"))
        .stdout(predicate::str::contains("has no class"))
        .stdout(predicate::str::contains("Untyped_1"))
        .stdout(predicate::str::contains("2 problem(s)"));
    Ok(())
}

#[test]
fn stats_counts_classes_predicates_and_weights() -> Result {
    let (_dir, store) = milk_store()?;
    let out = wasn(&store).args(["stats", "--json"]).output()?;
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    let classes = v["classes"].as_array().unwrap();
    assert!(classes.contains(&serde_json::json!([
        "https://w3id.org/wasn/omrkf#TopologicalNode",
        4
    ])));
    let hist: u64 = v["weight_histogram"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .sum();
    assert_eq!(
        hist, 22,
        "every weighted edge of the example is counted once"
    );
    Ok(())
}

#[test]
fn a_store_held_by_another_process_gives_a_clear_error() -> Result {
    let (_dir, store) = milk_store()?;
    // A session holds the store while it waits on stdin.
    let mut holder = std::process::Command::new(assert_cmd::cargo::cargo_bin("wasn"))
        .arg("--store")
        .arg(&store)
        .arg("session")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()?;
    // Wait until the holder has opened the store: it answers a request.
    {
        use std::io::{BufRead, Write};
        let stdin = holder.stdin.as_mut().unwrap();
        writeln!(stdin, "{{\"op\":\"outcome\",\"success\":true}}")?;
        stdin.flush()?;
        let mut line = String::new();
        std::io::BufReader::new(holder.stdout.as_mut().unwrap()).read_line(&mut line)?;
        assert!(line.contains("no active episode"), "{line}");
    }
    let result = wasn(&store).arg("stats").assert().code(2);
    let stderr = String::from_utf8(result.get_output().stderr.clone())?;
    drop(holder.stdin.take());
    holder.wait()?;
    assert!(stderr.contains("in use by another process"), "{stderr}");
    assert!(!stderr.contains("panicked"));
    Ok(())
}

#[test]
fn store_directory_comes_from_the_environment() -> Result {
    let dir = tempfile::tempdir()?;
    let store = dir.path().join("from-env");
    Command::cargo_bin("wasn")?
        .env("WASN_STORE", &store)
        .arg("load")
        .arg(milk())
        .assert()
        .success();
    assert!(store.exists());
    Ok(())
}

/// The commands a `--help` text lists, with their one-line descriptions
/// (continuation lines joined), `help` itself left out.
fn listed_commands(help: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    let section = help.split("Commands:").nth(1).unwrap_or("");
    // The rest of the "Commands:" line, then one line a command.
    for line in section.lines().skip(1) {
        if line.trim().is_empty() || !line.starts_with(' ') {
            break;
        }
        let text = line.trim_start();
        let indent = line.len() - text.len();
        match text.split_once("  ") {
            Some((name, about)) if indent == 2 => out.push((name.into(), about.trim().into())),
            None if indent == 2 => out.push((text.into(), String::new())),
            _ => {
                if let Some(last) = out.last_mut() {
                    last.1.push(' ');
                    last.1.push_str(text);
                }
            }
        }
    }
    out.retain(|(name, _)| name != "help");
    out
}

/// Checks the help of `wasn <path…>` and of every subcommand below it: each
/// is listed with a description, its own help starts with that
/// description and shows its usage, and every flag it takes is described.
fn check_help(path: &[String], checked: &mut Vec<String>) -> Result {
    let out = Command::cargo_bin("wasn")?
        .args(path)
        .arg("--help")
        .output()?;
    assert!(out.status.success(), "{path:?} --help failed");
    let help = String::from_utf8(out.stdout)?;
    let usage = format!("Usage: wasn {}", path.join(" "));
    assert!(
        help.contains(usage.trim_end()),
        "{path:?}: no usage line in\n{help}"
    );
    let lines: Vec<&str> = help.lines().collect();
    for (i, line) in lines.iter().enumerate() {
        let flag = line.trim_start();
        let indent = line.len() - flag.len();
        // Flags stand at clap's option indent; deeper lines are descriptions.
        let is_flag =
            flag.starts_with("--") || (flag.starts_with('-') && flag.get(2..4) == Some(", "));
        if is_flag && indent <= 6 {
            // Described on the same line, or (long help) on the next, deeper.
            let same = flag
                .split_once("  ")
                .is_some_and(|(_, d)| !d.trim().is_empty());
            let next = lines
                .get(i + 1)
                .is_some_and(|n| !n.trim().is_empty() && n.len() - n.trim_start().len() > indent);
            assert!(same || next, "{path:?}: undocumented flag {flag:?}");
        }
    }
    for (name, about) in listed_commands(&help) {
        assert!(!about.is_empty(), "{path:?} {name}: no description");
        let mut sub = path.to_vec();
        sub.push(name.clone());
        let out = Command::cargo_bin("wasn")?
            .args(&sub)
            .arg("--help")
            .output()?;
        let own = String::from_utf8(out.stdout)?;
        let first: String = about
            .split_whitespace()
            .take(4)
            .collect::<Vec<_>>()
            .join(" ");
        let own_first: String = own.split_whitespace().take(4).collect::<Vec<_>>().join(" ");
        assert_eq!(
            own_first, first,
            "{sub:?}: its help does not open with its description"
        );
        checked.push(sub.join(" "));
        check_help(&sub, checked)?;
    }
    Ok(())
}

#[test]
fn every_command_has_help() -> Result {
    let mut checked = Vec::new();
    check_help(&[], &mut checked)?;
    // Every command of the README's tour, and the benchmarks below `bench`.
    for cmd in [
        "load",
        "query",
        "update",
        "export",
        "diff",
        "stats",
        "validate",
        "import-map",
        "generate",
        "bench",
        "bench tasks",
        "bench cycle",
        "session",
        "recommend",
        "replay",
    ] {
        assert!(
            checked.iter().any(|c| c == cmd),
            "{cmd} not listed: {checked:?}"
        );
    }
    Ok(())
}

#[test]
fn replay_prints_the_transcript_of_the_paper_scenario() -> Result {
    let dir = tempfile::tempdir()?;
    let store = dir.path().join("s");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    wasn(&store)
        .args(["replay", "--policy", "paper"])
        .arg(root.join("examples/milk/scenario.jsonl"))
        .arg("--load")
        .arg(milk())
        .assert()
        .success()
        .stdout(predicate::str::contains("searching: omrkf:goto(Node_2)"))
        .stdout(predicate::str::contains(
            "omrkf:recognizeObject(Coffee_1)  [epistemic]",
        ))
        .stdout(predicate::str::contains("omrkf:lookAround(Cocoball_1)"))
        .stdout(predicate::str::contains("goal_reached"))
        .stdout(predicate::str::contains("# Section V"))
        .stdout(predicate::str::contains(
            "Milk_1 omrkf:right Cocoball_1: 0.770 → 0.793",
        ));
    Ok(())
}

#[test]
fn session_speaks_json_lines_and_survives_bad_lines() -> Result {
    let (_dir, store) = milk_store()?;
    let input = "{\"op\":\"goal\",\"target\":\"ex:Milk_1\",\"at\":\"ex:Node_1\"}\n\
                 {oops\n\
                 {\"op\":\"observe\",\"at\":\"ex:Node_2\",\"objects\":[\"ex:Milk_1\"]}\n\
                 {\"op\":\"outcome\",\"success\":true}\n";
    let out = paper_session(&store, input)?;
    assert!(out.status.success());
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)?
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4);
    assert_eq!(lines[0]["status"], "searching");
    assert_eq!(
        lines[0]["recommendation"]["target"],
        "http://example.org/home#Node_2"
    );
    assert_eq!(lines[1]["status"], "error");
    assert!(
        lines[1]["error"]
            .as_str()
            .unwrap()
            .contains("malformed request")
    );
    assert_eq!(lines[2]["status"], "goal_reached");
    assert_eq!(lines[3]["status"], "finished");
    Ok(())
}

#[test]
fn recommend_answers_once_and_rejects_unknown_iris() -> Result {
    let (_dir, store) = milk_store()?;
    let before = dump(&store);
    wasn(&store)
        .args([
            "recommend",
            "--goal",
            "http://example.org/home#Milk_1",
            "--at",
            "http://example.org/home#Node_1",
            "--observe",
            "http://example.org/home#Waffle_1",
        ])
        .assert()
        .success()
        .stdout(predicate::str::contains("searching: omrkf:goto(Node_2)"));
    wasn(&store)
        .args([
            "recommend",
            "--goal",
            "http://example.org/home#Nope",
            "--at",
            "http://example.org/home#Node_1",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "unknown IRI <http://example.org/home#Nope>",
        ));
    assert_eq!(before, dump(&store), "recommend writes nothing");
    Ok(())
}

/// A line of invalid UTF-8 once ended the session; an over-long line
/// was held whole. Both are answered with an error and the session goes on.
#[test]
fn session_answers_invalid_utf8_and_over_long_lines_and_goes_on() -> Result {
    let (_dir, store) = milk_store()?;
    let mut input = Vec::new();
    input.extend_from_slice(b"{\"op\":\"goal\",\"target\":\"ex:Milk_1\",\"at\":\"ex:Node_1\"}\n");
    input.extend_from_slice(b"{\"op\":\"observe\",\"at\":\"ex:Node_\xff\xfe\"}\n");
    input.extend(std::iter::repeat_n(b' ', 10 << 20));
    input.extend_from_slice(b"\n");
    input.extend_from_slice(
        b"\r\n{\"op\":\"observe\",\"at\":\"ex:Node_2\",\"objects\":[\"ex:Milk_1\"]}\r\n",
    );
    input.extend_from_slice(b"{\"op\":\"outcome\",\"success\":true}\n");
    input.extend(std::iter::repeat_n(b'x', 2 << 20));
    let out = paper_session(&store, input)?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)?
        .lines()
        .map(serde_json::from_str)
        .collect::<std::result::Result<_, _>>()?;
    let statuses: Vec<&str> = lines
        .iter()
        .map(|l| l["status"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(
        statuses,
        [
            "searching",
            "error",
            "error",
            "goal_reached",
            "finished",
            "error"
        ]
    );
    let error = |i: usize| lines[i]["error"].as_str().unwrap_or("").to_owned();
    assert!(error(1).contains("not UTF-8 at byte 30"), "{}", error(1));
    assert!(
        error(2).contains("too long: 10485760 bytes"),
        "{}",
        error(2)
    );
    assert!(error(5).contains("too long: 2097152 bytes"), "{}", error(5));
    Ok(())
}

fn session_lines(
    store: &Path,
    input: &str,
) -> std::result::Result<Vec<serde_json::Value>, Box<dyn std::error::Error>> {
    let out = wasn(store)
        .args(["session", "--prefix", "ex=http://example.org/home#"])
        .write_stdin(input)
        .output()?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(String::from_utf8(out.stdout)?
        .lines()
        .map(serde_json::from_str)
        .collect::<std::result::Result<_, _>>()?)
}

/// A KB changed under an active episode once locked every session out
/// at start-up; `wasn episodes` lets a person look and end an episode.
#[test]
fn episodes_are_listed_shown_abandoned_and_never_lock_a_session_out() -> Result {
    let (_dir, store) = milk_store()?;
    let lines = session_lines(
        &store,
        "{\"op\":\"goal\",\"target\":\"ex:Milk_1\",\"at\":\"ex:Node_1\",\"objects\":[\"ex:Waffle_1\"]}\n",
    )?;
    let episode = lines[0]["episode"].as_str().ok_or("an episode")?.to_owned();
    wasn(&store)
        .args(["episodes", "list"])
        .assert()
        .success()
        .stdout(predicate::str::contains(episode.as_str()).and(predicate::str::contains("active")));
    wasn(&store)
        .args(["episodes", "show", &episode])
        .assert()
        .success()
        .stdout(
            predicate::str::contains("\"op\":\"goal\"")
                .and(predicate::str::contains("omrkf:goto(Node_2)")),
        );
    // The KB changes under the episode: the next session abandons it.
    wasn(&store)
        .args([
            "update",
            "DELETE WHERE { <http://example.org/home#Milk_1> ?p ?o }",
        ])
        .assert()
        .success();
    let lines = session_lines(&store, "{\"op\":\"status\"}\n")?;
    assert_eq!(lines[0]["status"], "idle");
    let notice = lines[0]["notice"].as_str().unwrap_or("");
    assert!(
        notice.contains("was abandoned") && notice.contains("Milk_1"),
        "{notice}"
    );
    let list = wasn(&store).args(["episodes", "list", "--json"]).output()?;
    let list: serde_json::Value = serde_json::from_slice(&list.stdout)?;
    assert_eq!(list[0]["status"], "abandoned");
    assert!(
        list[0]["reason"]
            .as_str()
            .unwrap_or("")
            .contains("cannot be resumed")
    );
    wasn(&store)
        .args(["episodes", "abandon", &episode])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("is not active (it is abandoned)"));
    wasn(&store)
        .args(["episodes", "show", "urn:wasn:episode:none"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "no episode <urn:wasn:episode:none>",
        ));
    Ok(())
}

#[test]
fn an_active_episode_is_abandoned_by_hand_and_not_resumed() -> Result {
    let (_dir, store) = milk_store()?;
    let lines = session_lines(
        &store,
        "{\"op\":\"goal\",\"target\":\"ex:Milk_1\",\"at\":\"ex:Node_1\"}\n",
    )?;
    let episode = lines[0]["episode"].as_str().ok_or("an episode")?.to_owned();
    wasn(&store)
        .args([
            "episodes",
            "abandon",
            &episode,
            "--reason",
            "the robot was carried away",
        ])
        .assert()
        .success();
    let lines = session_lines(&store, "{\"op\":\"status\"}\n")?;
    assert_eq!(lines[0]["status"], "idle");
    assert_eq!(lines[0]["session"]["active"], false);
    assert!(lines[0].get("notice").is_none(), "nothing to resume");
    wasn(&store)
        .args(["episodes", "list"])
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "abandoned: the robot was carried away",
        ));
    Ok(())
}

/// Two reifiers weighing one triple differently once passed
/// `validate` silently; now they are a warning, and validation still passes.
#[test]
fn validate_warns_about_one_triple_weighed_differently() -> Result {
    let dir = tempfile::tempdir()?;
    let store = dir.path().join("s");
    let kb = dir.path().join("merged.ttl");
    std::fs::write(
        &kb,
        "@prefix ex: <http://example.org/home#> . @prefix wasn: <https://w3id.org/wasn#> .\n\
         @prefix omrkf: <https://w3id.org/wasn/omrkf#> .\n\
         ex:Waffle_1 omrkf:right ex:Coffee_1 ~ ex:r1 {| wasn:weight 0.9 |} ~ ex:r2 {| wasn:weight 0.25 |} .\n",
    )?;
    wasn(&store)
        .arg("load")
        .arg(milk())
        .arg(&kb)
        .assert()
        .success();
    wasn(&store)
        .arg("validate")
        .assert()
        .success()
        .stdout(predicate::str::contains(
            "warning: 2 reifiers weigh one triple differently (0.25, 0.9)",
        ))
        .stdout(predicate::str::contains(
            "<http://example.org/home#Coffee_1>",
        ))
        .stdout(predicate::str::contains("0 problem(s), 1 warning(s)"));
    Ok(())
}

/// A KB merged from two robots' exports once doubled the learned
/// weights silently; `--merge` keeps one weight per triple.
#[test]
fn load_merge_keeps_one_weight_per_triple() -> Result {
    let (dir, store) = milk_store()?;
    let other = dir.path().join("other.ttl");
    std::fs::write(
        &other,
        "@prefix ex: <http://example.org/home#> . @prefix omrkf: <https://w3id.org/wasn/omrkf#> .\n\
         @prefix wasn: <https://w3id.org/wasn#> .\n\
         ex:Milk_1 omrkf:right ex:Cocoball_1 {| wasn:weight 0.9 |} .\n",
    )?;
    wasn(&store)
        .args(["load", "--merge", "mean"])
        .arg(&other)
        .assert()
        .success();
    let weights = "SELECT ?w WHERE { <http://example.org/home#Milk_1> omrkf:right \
                   <http://example.org/home#Cocoball_1> {| wasn:weight ?w |} }";
    wasn(&store)
        .args(["query", weights, "--format", "csv"])
        .assert()
        .success()
        .stdout(predicate::str::contains("0.835"))
        .stdout(predicate::str::contains("0.77").not())
        .stdout(predicate::str::contains("0.9\n").not());
    wasn(&store)
        .arg("validate")
        .assert()
        .success()
        .stdout(predicate::str::contains("0 warning(s)"));
    Ok(())
}

/// `wasn episodes prune` removes ended episodes' graphs and nothing else: a
/// dry run lists them, a bad time is refused with the store unchanged, an
/// active episode is never removed, and the knowledge base keeps what the
/// pruned episodes taught.
#[test]
fn episodes_are_pruned_by_age_or_count_and_the_knowledge_stays() -> Result {
    let (_dir, store) = milk_store()?;
    for _ in 0..3 {
        wasn(&store)
            .args(["replay"])
            .arg(milk().with_file_name("scenario.jsonl"))
            .assert()
            .success();
    }
    session_lines(
        &store,
        "{\"op\":\"goal\",\"target\":\"ex:Milk_1\",\"at\":\"ex:Node_1\"}\n",
    )?;
    let listed = || -> std::result::Result<Vec<serde_json::Value>, Box<dyn std::error::Error>> {
        let out = wasn(&store).args(["episodes", "list", "--json"]).output()?;
        Ok(serde_json::from_slice(&out.stdout)?)
    };
    let all = listed()?;
    assert_eq!(all.len(), 4);
    let kb = || {
        let out = wasn(&store)
            .args(["export", "--format", "ntriples"])
            .output()
            .expect("export");
        String::from_utf8(out.stdout).expect("utf-8")
    };
    let (kb_before, before) = (kb(), dump(&store));
    let dry = wasn(&store)
        .args(["episodes", "prune", "--keep", "1", "--dry-run", "--json"])
        .output()?;
    let dry: serde_json::Value = serde_json::from_slice(&dry.stdout)?;
    // The newest ended episode is kept; the active one is never counted.
    let oldest: Vec<&serde_json::Value> =
        all.iter().filter(|e| e["status"] == "finished").collect();
    assert_eq!(dry["episodes"].as_array().map(Vec::len), Some(2));
    assert_eq!(dry["episodes"][0]["iri"], oldest[2]["iri"]);
    assert_eq!(dump(&store), before, "a dry run removes nothing");
    wasn(&store)
        .args(["episodes", "prune", "--before", "last week"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "\"last week\" is not an xsd:dateTime",
        ));
    assert_eq!(dump(&store), before);
    wasn(&store)
        .args(["episodes", "prune", "--before", "2000-01-01"])
        .assert()
        .success()
        .stdout(predicate::str::contains("pruned 0 episode(s)"));
    wasn(&store)
        .args(["episodes", "prune", "--keep", "1"])
        .assert()
        .success()
        .stdout(predicate::str::contains("pruned 2 episode(s)"));
    let left = listed()?;
    assert_eq!(left.len(), 2, "{left:?}");
    assert!(left.iter().any(|e| e["status"] == "active"));
    assert!(left.iter().any(|e| e["iri"] == oldest[0]["iri"]));
    assert_eq!(kb(), kb_before, "the knowledge base is untouched");
    wasn(&store)
        .args(["episodes", "prune", "--before", "2999-01-01T00:00:00Z"])
        .assert()
        .success()
        .stdout(predicate::str::contains("pruned 1 episode(s)"));
    let left = listed()?;
    assert_eq!(left.len(), 1);
    assert_eq!(left[0]["status"], "active");
    Ok(())
}
