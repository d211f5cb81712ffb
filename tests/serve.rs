//! `wasn serve` as robots and people's tools meet it: the real binary on an
//! ephemeral 127.0.0.1 port, stopped by a guard when the test ends.
//! Sessions give `wasn session`'s responses, concurrent robots lose no
//! learning, writes need the token, bad input writes nothing, and SPARQL
//! clients nobody here wrote (SPARQLWrapper, curl) work unchanged.

use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

const EX: &str = "ex=http://example.org/home#";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fixture(name: &str) -> PathBuf {
    root().join("tests/fixtures/serve").join(name)
}

fn wasn() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wasn"))
}

/// A store directory holding the paper's example knowledge base.
fn milk_store() -> Result<tempfile::TempDir> {
    let dir = tempfile::tempdir()?;
    let status = wasn()
        .arg("--store")
        .arg(dir.path().join("store"))
        .arg("load")
        .arg(root().join("examples/milk/kb.ttl"))
        .stdout(Stdio::null())
        .status()?;
    assert!(status.success(), "the example loads");
    Ok(dir)
}

/// The scenario's request lines (narration dropped).
fn scenario() -> Result<Vec<Value>> {
    let text = std::fs::read_to_string(root().join("examples/milk/scenario.jsonl"))?;
    Ok(text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with("//"))
        .map(serde_json::from_str)
        .collect::<std::result::Result<_, _>>()?)
}

/// A running `wasn serve`, killed when dropped.
struct Server {
    child: Child,
    base: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Server {
    /// Starts the server on `store` with `flags`, on a port the OS picks,
    /// and waits until `/health` answers.
    fn start(store: &Path, flags: &[&str]) -> Result<Self> {
        let mut child = wasn()
            .arg("--store")
            .arg(store)
            .args(["serve", "--bind", "127.0.0.1:0", "--prefix", EX])
            .args(flags)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()?;
        let mut line = String::new();
        let stdout = child.stdout.take().ok_or("no stdout")?;
        BufReader::new(stdout).read_line(&mut line)?;
        let Some(base) = line.trim().strip_prefix("listening on ").map(str::to_owned) else {
            let _ = child.kill();
            let out = child.wait_with_output()?;
            return Err(format!(
                "the server did not start: {line:?} {}",
                String::from_utf8_lossy(&out.stderr)
            )
            .into());
        };
        let server = Self { child, base };
        for _ in 0..100 {
            if server.get("/health", None)?.status == 200 {
                return Ok(server);
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        Err("the server never became healthy".into())
    }

    fn store(dir: &tempfile::TempDir) -> PathBuf {
        dir.path().join("store")
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    fn get(&self, path: &str, accept: Option<&str>) -> Result<Reply> {
        let mut request = agent().get(&self.url(path));
        if let Some(a) = accept {
            request = request.header("Accept", a);
        }
        Reply::of(request.call()?)
    }

    fn post(
        &self,
        path: &str,
        content_type: &str,
        body: &str,
        headers: &[(&str, &str)],
    ) -> Result<Reply> {
        let mut request = agent()
            .post(&self.url(path))
            .header("Content-Type", content_type);
        for (k, v) in headers {
            request = request.header(*k, *v);
        }
        Reply::of(request.send(body)?)
    }

    fn post_json(&self, path: &str, body: &Value) -> Result<Reply> {
        self.post(path, "application/json", &body.to_string(), &[])
    }

    /// A query's SPARQL JSON results.
    fn select(&self, query: &str) -> Result<Value> {
        let reply = self.post("/query", "application/sparql-query", query, &[])?;
        assert_eq!(reply.status, 200, "{}", reply.body);
        Ok(serde_json::from_str(&reply.body)?)
    }

    /// The export, to compare before and after a refused write.
    fn dump(&self) -> Result<String> {
        let reply = self.get("/store", Some("application/n-quads"))?;
        assert_eq!(reply.status, 200);
        let mut lines: Vec<&str> = reply.body.lines().collect();
        lines.sort_unstable();
        Ok(lines.join("\n"))
    }
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .build()
        .into()
}

/// A reply: status, body, and the headers the tests look at.
struct Reply {
    status: u16,
    body: String,
    content_type: String,
    authenticate: Option<String>,
}

impl Reply {
    fn of(mut response: ureq::http::Response<ureq::Body>) -> Result<Self> {
        let header = |name: &str| {
            response
                .headers()
                .get(name)
                .and_then(|v| v.to_str().ok())
                .map(str::to_owned)
        };
        let content_type = header("content-type").unwrap_or_default();
        let authenticate = header("www-authenticate");
        Ok(Self {
            status: response.status().as_u16(),
            body: response.body_mut().read_to_string()?,
            content_type,
            authenticate,
        })
    }

    fn json(&self) -> Result<Value> {
        Ok(serde_json::from_str(&self.body)?)
    }
}

/// Runs the scenario through the session routes; the responses, and the
/// session id.
fn run_scenario(server: &Server, lines: &[Value]) -> Result<(String, Vec<Value>)> {
    let first = server.post_json("/sessions", &lines[0])?;
    assert_eq!(first.status, 201, "{}", first.body);
    let first = first.json()?;
    let id = first["session_id"]
        .as_str()
        .ok_or("no session id")?
        .to_owned();
    let mut responses = vec![first];
    for line in &lines[1..] {
        let op = line["op"].as_str().ok_or("no op")?;
        let reply = server.post_json(&format!("/sessions/{id}/{op}"), line)?;
        assert_eq!(reply.status, 200, "{}", reply.body);
        responses.push(reply.json()?);
    }
    Ok((id, responses))
}

/// A response with its episode IRI (minted from the clock) replaced, and
/// the keys only one front end has removed.
fn comparable(response: &Value) -> Result<Value> {
    let mut value = response.clone();
    if let Some(object) = value.as_object_mut() {
        object.remove("session_id");
        object.remove("notice");
    }
    let episode = response["episode"].as_str().unwrap_or("none").to_owned();
    let text = value.to_string().replace(&episode, "EPISODE");
    Ok(serde_json::from_str(&text)?)
}

#[test]
fn the_papers_scenario_over_http_answers_as_wasn_session_does() -> Result {
    let lines = scenario()?;
    let stdin_dir = milk_store()?;
    let mut child = wasn()
        .arg("--store")
        .arg(Server::store(&stdin_dir))
        .args(["session", "--prefix", EX])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()?;
    {
        let mut stdin = child.stdin.take().ok_or("no stdin")?;
        for line in &lines {
            writeln!(stdin, "{line}")?;
        }
    }
    let out = child.wait_with_output()?;
    let by_stdin: Vec<Value> = String::from_utf8(out.stdout)?
        .lines()
        .map(serde_json::from_str)
        .collect::<std::result::Result<_, _>>()?;
    let http_dir = milk_store()?;
    let server = Server::start(&Server::store(&http_dir), &[])?;
    let (id, by_http) = run_scenario(&server, &lines)?;
    assert_eq!(by_http.len(), by_stdin.len());
    for (h, s) in by_http.iter().zip(&by_stdin) {
        assert_eq!(comparable(h)?, comparable(s)?);
    }
    assert_eq!(by_http.last().ok_or("no reply")?["status"], "finished");
    // The session is kept, finished, for GET; another outcome conflicts.
    let status = server.get(&format!("/sessions/{id}"), None)?.json()?;
    assert_eq!(status["status"], "idle");
    let again = server.post_json(
        &format!("/sessions/{id}/outcome"),
        &json!({"success": true}),
    )?;
    assert_eq!(again.status, 409, "{}", again.body);
    // Both stores learnt the same weights.
    let weights = std::fs::read_to_string(fixture("weights.rq"))?;
    drop(server);
    let stdin_server = Server::start(&Server::store(&stdin_dir), &[])?;
    let http_server = Server::start(&Server::store(&http_dir), &[])?;
    assert_eq!(
        stdin_server.select(&weights)?,
        http_server.select(&weights)?
    );
    Ok(())
}

/// Runs `robots` copies of the scenario, concurrently (every goal, then
/// every observation, then every outcome at once) or one after another.
fn learn(robots: usize, concurrently: bool) -> Result<(Value, Vec<Value>)> {
    let lines = scenario()?;
    let dir = milk_store()?;
    let server = Server::start(&Server::store(&dir), &[])?;
    let mut reports = Vec::new();
    if concurrently {
        let barrier = std::sync::Barrier::new(robots);
        std::thread::scope(|scope| -> Result {
            let handles: Vec<_> = (0..robots)
                .map(|_| {
                    scope.spawn(|| -> std::result::Result<Value, String> {
                        let fail = |e: Box<dyn std::error::Error>| e.to_string();
                        let first = server.post_json("/sessions", &lines[0]).map_err(fail)?;
                        let first = first.json().map_err(fail)?;
                        let id = first["session_id"].as_str().unwrap_or_default().to_owned();
                        let (outcome, observations) = lines[1..].split_last().ok_or("empty")?;
                        for line in observations {
                            let reply = server
                                .post_json(&format!("/sessions/{id}/observe"), line)
                                .map_err(fail)?;
                            assert_eq!(reply.status, 200, "{}", reply.body);
                        }
                        barrier.wait();
                        let reply = server
                            .post_json(&format!("/sessions/{id}/outcome"), outcome)
                            .map_err(fail)?;
                        reply.json().map_err(fail)
                    })
                })
                .collect();
            for h in handles {
                reports.push(h.join().map_err(|_| "a robot panicked")??);
            }
            Ok(())
        })?;
    } else {
        for _ in 0..robots {
            let (_, responses) = run_scenario(&server, &lines)?;
            reports.push(responses.last().cloned().ok_or("no reply")?);
        }
    }
    let weights = server.select(&std::fs::read_to_string(fixture("weights.rq"))?)?;
    Ok((weights, reports))
}

#[test]
fn concurrent_robots_lose_no_learning() -> Result {
    const ROBOTS: usize = 6;
    let (before, _) = learn(0, false)?;
    let (sequential, reports) = learn(ROBOTS, false)?;
    let (concurrent, concurrent_reports) = learn(ROBOTS, true)?;
    assert!(concurrent_reports.iter().all(|r| r["status"] == "finished"));
    assert_ne!(sequential, before, "the episodes learn");
    // Every outcome's update landed, in some order: the final weights are
    // the sequential run's, not those one outcome alone leaves (what
    // outcomes all computed from the weight they read would leave).
    assert_eq!(concurrent, sequential);
    let one = &reports[0]["acquisition"]["changes"];
    let last = &reports[ROBOTS - 1]["acquisition"]["changes"];
    assert!(one.as_array().is_some_and(|c| !c.is_empty()));
    assert_ne!(one, last, "later outcomes start from earlier ones' weights");
    Ok(())
}

#[test]
fn a_restarted_server_resumes_the_active_episode() -> Result {
    let lines = scenario()?;
    let dir = milk_store()?;
    let server = Server::start(&Server::store(&dir), &[])?;
    let first = server.post_json("/sessions", &lines[0])?.json()?;
    let id = first["session_id"].as_str().ok_or("no id")?.to_owned();
    let observed = server.post_json(&format!("/sessions/{id}/observe"), &lines[1])?;
    assert_eq!(observed.status, 200);
    // SIGTERM: a graceful stop; the episode stays in the store.
    let mut server = server;
    let pid = server.child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-TERM", &pid])
            .status()?
            .success()
    );
    assert!(server.child.wait()?.success(), "a graceful stop");
    drop(server);
    let server = Server::start(&Server::store(&dir), &[])?;
    let status = server.get(&format!("/sessions/{id}"), None)?.json()?;
    assert_eq!(status["status"], "searching", "{status}");
    assert_eq!(status["episode"], first["episode"]);
    for line in &lines[2..] {
        let op = line["op"].as_str().ok_or("no op")?;
        let reply = server.post_json(&format!("/sessions/{id}/{op}"), line)?;
        assert_eq!(reply.status, 200, "{}", reply.body);
    }
    Ok(())
}

fn token_file(dir: &Path, mode: u32) -> Result<PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    let path = dir.join("token");
    std::fs::write(&path, "s3cret-token\n")?;
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode))?;
    Ok(path)
}

/// A server on the store of `dir` whose writes need the token of
/// [`token_file`].
fn guarded(dir: &tempfile::TempDir, flags: &[&str]) -> Result<Server> {
    let token = token_file(dir.path(), 0o600)?;
    let mut all = vec!["--token-file", token.to_str().ok_or("path")?];
    all.extend_from_slice(flags);
    Server::start(&Server::store(dir), &all)
}

#[test]
fn writes_need_the_token_and_a_refused_one_changes_nothing() -> Result {
    let update = std::fs::read_to_string(fixture("insert.ru"))?;
    let dir = milk_store()?;
    // No token: updates and loads are refused, sessions still run.
    let open = Server::start(&Server::store(&dir), &[])?;
    let before = open.dump()?;
    let refused = open.post("/update", "application/sparql-update", &update, &[])?;
    assert_eq!(refused.status, 403, "{}", refused.body);
    assert!(
        refused.json()?["error"]
            .as_str()
            .is_some_and(|e| e.contains("--token-file"))
    );
    let load = open.post(
        "/store",
        "text/turtle",
        "<http://e/a> <http://e/b> <http://e/c> .",
        &[],
    )?;
    assert_eq!(load.status, 403);
    assert_eq!(open.dump()?, before);
    drop(open);
    // A token file others can read is refused at start.
    let loose = token_file(dir.path(), 0o644)?;
    let out = wasn()
        .arg("--store")
        .arg(Server::store(&dir))
        .args(["serve", "--bind", "127.0.0.1:0", "--token-file"])
        .arg(&loose)
        .output()?;
    assert!(!out.status.success());
    assert!(String::from_utf8(out.stderr)?.contains("readable by others"));
    // So is an engine setting out of range, before any robot sees it.
    let out = wasn()
        .arg("--store")
        .arg(Server::store(&dir))
        .args(["serve", "--bind", "127.0.0.1:0", "--eta", "5"])
        .output()?;
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8(out.stderr)?.contains("learning_rate"));
    let token = token_file(dir.path(), 0o600)?;
    let token = token.to_str().ok_or("path")?;
    let guarded = Server::start(&Server::store(&dir), &["--token-file", token])?;
    let missing = guarded.post("/update", "application/sparql-update", &update, &[])?;
    assert_eq!(missing.status, 401);
    assert_eq!(
        missing.authenticate.as_deref(),
        Some("Bearer realm=\"wasn\"")
    );
    let wrong = [("Authorization", "Bearer s3cret-tokem")];
    assert_eq!(
        guarded
            .post("/update", "application/sparql-update", &update, &wrong)?
            .status,
        401
    );
    let session = guarded.post_json("/sessions", &scenario()?[0])?;
    assert_eq!(session.status, 401, "with a token, sessions need it too");
    assert_eq!(guarded.dump()?, before);
    let right = [("Authorization", "Bearer s3cret-token")];
    let applied = guarded.post("/update", "application/sparql-update", &update, &right)?;
    assert_eq!(applied.status, 204, "{}", applied.body);
    assert_ne!(guarded.dump()?, before);
    drop(guarded);
    let read_only = Server::start(
        &Server::store(&dir),
        &["--token-file", token, "--read-only"],
    )?;
    let refused = read_only.post("/update", "application/sparql-update", &update, &right)?;
    assert_eq!(refused.status, 403);
    assert_eq!(
        read_only.post_json("/sessions", &scenario()?[0])?.status,
        403
    );
    Ok(())
}

#[test]
fn bad_requests_get_the_clis_located_messages_and_write_nothing() -> Result {
    let dir = milk_store()?;
    let server = guarded(&dir, &["--load-limit", "1"])?;
    let auth = [("Authorization", "Bearer s3cret-token")];
    let before = server.dump()?;
    // Malformed JSON: the session's own message, with its position.
    let reply = server.post("/sessions", "application/json", "{\"op\":\"goal\",", &auth)?;
    assert_eq!(reply.status, 400);
    let error = reply.json()?["error"]
        .as_str()
        .unwrap_or_default()
        .to_owned();
    assert!(
        error.contains("malformed request") && error.contains("line 1"),
        "{error}"
    );
    // An unknown goal.
    let unknown = json!({"op":"goal","target":"ex:Nothing_9","at":"ex:Node_1"});
    let reply = server.post("/sessions", "application/json", &unknown.to_string(), &auth)?;
    assert_eq!(reply.status, 400, "{}", reply.body);
    assert!(reply.body.contains("Nothing_9"), "{}", reply.body);
    // Another op than the route's.
    let outcome = json!({"op":"outcome","success":true});
    let reply = server.post("/sessions", "application/json", &outcome.to_string(), &auth)?;
    assert_eq!(reply.status, 400);
    assert_eq!(server.get("/sessions/none", None)?.status, 404);
    // Bad SPARQL: the position and the hint the CLI gives.
    let reply = server.post(
        "/query",
        "application/sparql-query",
        "SELEKT * WHERE { ?s ?p ?o }",
        &[],
    )?;
    assert_eq!(reply.status, 400);
    assert!(reply.body.contains("did you mean SELECT"), "{}", reply.body);
    assert_eq!(server.dump()?, before);
    Ok(())
}

#[test]
fn bad_loads_and_bodies_over_the_limits_write_nothing() -> Result {
    let dir = milk_store()?;
    let server = guarded(&dir, &["--load-limit", "1"])?;
    let auth = [("Authorization", "Bearer s3cret-token")];
    let before = server.dump()?;
    // A load with a syntax error on line 2, and one with a weight of 1.7.
    let broken = std::fs::read_to_string(fixture("broken.ttl"))?;
    let reply = server.post("/store", "text/turtle", &broken, &auth)?;
    assert_eq!(reply.status, 400);
    assert!(reply.body.contains("POST /store:2:"), "{}", reply.body);
    let heavy = std::fs::read_to_string(fixture("heavy.ttl"))?;
    let reply = server.post("/store", "text/turtle", &heavy, &auth)?;
    assert_eq!(reply.status, 400, "{}", reply.body);
    assert!(reply.body.contains("weight"), "{}", reply.body);
    let reply = server.post(
        "/update",
        "application/sparql-update",
        "INSERT DATA { <http://e/r> wasn:weight 2 }",
        &auth,
    )?;
    assert_eq!(reply.status, 400, "{}", reply.body);
    // Bodies over the limits: 413, as JSON. Through curl, whose
    // `Expect: 100-continue` lets the server refuse before the body is
    // sent (a client that sends it all may see the connection closed).
    let big = dir.path().join("big.ttl");
    std::fs::write(&big, "#".repeat(2 << 20))?;
    for (path, kind) in [("/store", "text/turtle"), ("/sessions", "application/json")] {
        let (code, body) = curl_post(
            &server.url(path),
            kind,
            &big,
            "Authorization: Bearer s3cret-token",
        )?;
        assert_eq!(code, "413", "{path}: {body}");
        assert!(body.contains("\"status\":\"error\""), "{body}");
    }
    let reply = server.post("/store", "image/png", "x", &auth)?;
    assert_eq!(reply.status, 415);
    assert_eq!(server.dump()?, before);
    // A good load goes in whole.
    let good = std::fs::read_to_string(fixture("cup.nt"))?;
    assert_eq!(
        server
            .post("/store", "application/n-triples", &good, &auth)?
            .status,
        204
    );
    assert_ne!(server.dump()?, before);
    Ok(())
}

/// POSTs `file` with curl; the status code and the body.
fn curl_post(url: &str, content_type: &str, file: &Path, header: &str) -> Result<(String, String)> {
    let body = file.with_extension("reply");
    let out = Command::new("curl")
        .args(["-sS", "-o"])
        .arg(&body)
        .args(["-w", "%{http_code}", "-H"])
        .arg(format!("Content-Type: {content_type}"))
        .args(["-H", header, "--data-binary"])
        .arg(format!("@{}", file.display()))
        .arg(url)
        .output()?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok((
        String::from_utf8(out.stdout)?,
        std::fs::read_to_string(body)?,
    ))
}

#[test]
fn queries_negotiate_every_result_format() -> Result {
    let dir = milk_store()?;
    let server = Server::start(&Server::store(&dir), &[])?;
    let query = std::fs::read_to_string(fixture("milk_neighbours.rq"))?;
    let json = server.select(&query)?;
    let rows = json["results"]["bindings"].as_array().map_or(0, Vec::len);
    assert!(rows > 0);
    for (accept, media) in [
        (
            "application/sparql-results+json",
            "application/sparql-results+json",
        ),
        ("application/json", "application/sparql-results+json"),
        (
            "application/sparql-results+xml",
            "application/sparql-results+xml",
        ),
        ("text/csv", "text/csv"),
        ("text/tab-separated-values", "text/tab-separated-values"),
        (
            "text/csv;q=0.2, text/tab-separated-values;q=0.9",
            "text/tab-separated-values",
        ),
    ] {
        let reply = Reply::of(
            agent()
                .get(&server.url("/query"))
                .query("query", &query)
                .header("Accept", accept)
                .call()?,
        )?;
        assert_eq!(reply.status, 200, "{accept}: {}", reply.body);
        assert!(
            reply.content_type.starts_with(media),
            "{accept}: {}",
            reply.content_type
        );
        let count = match media {
            "application/sparql-results+json" => reply.json()?["results"]["bindings"]
                .as_array()
                .map_or(0, Vec::len),
            "application/sparql-results+xml" => reply.body.matches("<result>").count(),
            _ => reply.body.trim().lines().count() - 1,
        };
        assert_eq!(count, rows, "{accept}");
    }
    let refused = agent()
        .get(&server.url("/query"))
        .query("query", &query)
        .header("Accept", "image/png")
        .call()?;
    assert_eq!(refused.status().as_u16(), 406);
    let construct = "CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o } LIMIT 3";
    for (accept, media) in [
        ("text/turtle", "text/turtle"),
        ("application/n-triples", "application/n-triples"),
        ("application/rdf+xml", "application/rdf+xml"),
    ] {
        let reply = agent()
            .post(&server.url("/query"))
            .header("Content-Type", "application/sparql-query")
            .header("Accept", accept)
            .send(construct)?;
        let reply = Reply::of(reply)?;
        assert_eq!(reply.status, 200);
        assert!(reply.content_type.starts_with(media));
    }
    // The export in every syntax of wasn export.
    for media in [
        "text/turtle",
        "application/trig",
        "application/n-quads",
        "application/n-triples",
    ] {
        let reply = server.get("/store", Some(media))?;
        assert_eq!(reply.status, 200);
        assert!(reply.content_type.starts_with(media));
        assert!(reply.body.contains("Milk_1"));
    }
    Ok(())
}

/// The rows of a query's SPARQL JSON results as plain values, sorted.
fn plain_rows(results: &Value) -> Vec<Value> {
    let mut rows: Vec<Value> = results
        .as_array()
        .into_iter()
        .flatten()
        .map(|row| {
            let object = row.as_object().cloned().unwrap_or_default();
            let plain = object.into_iter().map(|(k, v)| {
                let value = if v.is_object() { v["value"].clone() } else { v };
                (k, value)
            });
            Value::Object(plain.collect())
        })
        .collect();
    rows.sort_by_key(Value::to_string);
    rows
}

#[test]
fn curl_works_unchanged() -> Result {
    let dir = milk_store()?;
    let server = guarded(&dir, &[])?;
    let query = fixture("milk_neighbours.rq");
    let expected =
        plain_rows(&server.select(&std::fs::read_to_string(&query)?)?["results"]["bindings"]);
    // curl, as a person would type it.
    let out = Command::new("curl")
        .args(["-sS", "-H", "Accept: text/csv", "--data-urlencode"])
        .arg(format!("query@{}", query.display()))
        .arg(server.url("/query"))
        .output()?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = String::from_utf8(out.stdout)?;
    assert_eq!(csv.trim().lines().count() - 1, expected.len(), "{csv}");
    let update = |auth: &str| -> Result<String> {
        let out = Command::new("curl")
            .args(["-sS", "-o", "/dev/null", "-w", "%{http_code}", "-H", auth])
            .args([
                "-H",
                "Content-Type: application/sparql-update",
                "--data-binary",
            ])
            .arg(format!("@{}", fixture("insert.ru").display()))
            .arg(server.url("/update"))
            .output()?;
        Ok(String::from_utf8(out.stdout)?)
    };
    assert_eq!(update("X-Nothing: 1")?, "401");
    assert_eq!(update("Authorization: Bearer s3cret-token")?, "204");
    Ok(())
}

#[test]
fn sparqlwrapper_and_rdflib_work_unchanged() -> Result {
    let dir = milk_store()?;
    let server = guarded(&dir, &[])?;
    let query = fixture("milk_neighbours.rq");
    let expected =
        plain_rows(&server.select(&std::fs::read_to_string(&query)?)?["results"]["bindings"]);
    // scripts/setup-tests.sh installs both.
    let out = Command::new(wasn::workload::tools::python())
        .arg(fixture("sparql_clients.py"))
        .arg(&server.base)
        .arg("s3cret-token")
        .arg(&query)
        .arg(fixture("insert.ru"))
        .output()?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let seen: Value = serde_json::from_slice(&out.stdout)?;
    assert_eq!(plain_rows(&seen["select_json"]), expected, "SPARQLWrapper");
    assert_eq!(
        plain_rows(&seen["rdflib_rows"]),
        expected,
        "rdflib's SPARQLStore"
    );
    assert_eq!(seen["select_xml_rows"], expected.len());
    assert_eq!(seen["select_csv_rows"], expected.len());
    assert_eq!(seen["ask"], true);
    let turtle = seen["construct_turtle"].as_str().unwrap_or_default();
    assert!(turtle.contains("<http://example.org/home#"), "{turtle}");
    assert!(
        seen["bad_query"]
            .as_str()
            .is_some_and(|e| e.contains("SELECT")),
        "{seen}"
    );
    assert_eq!(seen["update_without_token"], 401);
    assert_eq!(seen["update_with_token"], "applied");
    let ask =
        "PREFIX ex: <http://example.org/home#> ASK { ex:Milk_1 rdfs:comment \"seen by a client\" }";
    assert_eq!(server.select(ask)?["boolean"], true);
    Ok(())
}

#[test]
fn service_and_load_are_refused() -> Result {
    let dir = milk_store()?;
    let server = Server::start(&Server::store(&dir), &[])?;
    // oxigraph is built without its HTTP client: SERVICE (and LOAD) cannot
    // reach out, whatever the endpoint.
    let query = std::fs::read_to_string(fixture("service.rq"))?;
    let reply = server.post("/query", "application/sparql-query", &query, &[])?;
    assert_eq!(reply.status, 400, "{}", reply.body);
    assert_eq!(reply.json()?["status"], "error");
    drop(server);
    let token = token_file(dir.path(), 0o600)?;
    let server = Server::start(
        &Server::store(&dir),
        &["--token-file", token.to_str().ok_or("path")?],
    )?;
    let before = server.dump()?;
    let load = std::fs::read_to_string(fixture("load.ru"))?;
    let auth = [("Authorization", "Bearer s3cret-token")];
    let reply = server.post("/update", "application/sparql-update", &load, &auth)?;
    assert_eq!(reply.status, 400, "{}", reply.body);
    assert_eq!(server.dump()?, before);
    Ok(())
}

#[test]
fn limits_health_metrics_and_the_openapi_document() -> Result {
    let dir = milk_store()?;
    let server = Server::start(
        &Server::store(&dir),
        &[
            "--sessions-per-client",
            "1",
            "--timeout",
            "1",
            "--result-limit",
            "1",
        ],
    )?;
    let lines = scenario()?;
    let first = server.post_json("/sessions", &lines[0])?;
    assert_eq!(first.status, 201);
    let second = server.post_json("/sessions", &lines[0])?;
    assert_eq!(second.status, 429, "{}", second.body);
    let id = first.json()?["session_id"].as_str().ok_or("id")?.to_owned();
    let done = server.post_json(
        &format!("/sessions/{id}/outcome"),
        &json!({"success": false}),
    )?;
    assert_eq!(done.status, 200);
    assert_eq!(
        server.post_json("/sessions", &lines[0])?.status,
        201,
        "the outcome freed the slot"
    );
    // A query that runs past --timeout is cancelled.
    let slow = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }";
    let reply = server.post("/query", "application/sparql-query", slow, &[])?;
    assert_eq!(reply.status, 503, "{}", reply.body);
    assert!(reply.body.contains("cancelled"));
    // Results past --result-limit: refused, not held.
    let large = "SELECT * WHERE { ?a ?b ?c . ?d ?e ?f }";
    let reply = server.post("/query", "application/sparql-query", large, &[])?;
    assert_eq!(reply.status, 507, "{}", reply.body);
    assert!(reply.body.contains("--result-limit"));
    let health = server.get("/health", None)?.json()?;
    assert_eq!(health["status"], "ok");
    let metrics = server.get("/metrics", None)?;
    assert!(metrics.content_type.starts_with("text/plain"));
    assert!(
        metrics.body.contains(
            "wasn_http_requests_total{route=\"/sessions\",method=\"POST\",status=\"429\"} 1"
        ),
        "{}",
        metrics.body
    );
    assert!(
        metrics
            .body
            .contains("wasn_cycle_seconds_count{op=\"goal\"} 2"),
        "{}",
        metrics.body
    );
    assert!(
        metrics
            .body
            .contains("wasn_cycle_seconds_bucket{op=\"outcome\",le=\"+Inf\"} 1")
    );
    // No request carried detections.
    assert!(
        metrics
            .body
            .contains("wasn_detection_frame_seconds_count 0\n"),
        "{}",
        metrics.body
    );
    let api = server.get("/openapi.json", None)?.json()?;
    for path in [
        "/sessions",
        "/sessions/{id}/observe",
        "/sessions/{id}/outcome",
        "/query",
        "/update",
        "/store",
        "/health",
        "/metrics",
    ] {
        assert!(api["paths"].get(path).is_some(), "{path} is documented");
    }
    assert!(api["components"]["schemas"]["Request"].is_object());
    Ok(())
}

#[test]
fn query_and_export_go_through_the_server_that_holds_the_store() -> Result {
    let dir = milk_store()?;
    let store = Server::store(&dir);
    let server = Server::start(&store, &[])?;
    let query = fixture("milk_neighbours.rq");
    // The store is held: the error says where to go instead.
    let held = wasn().arg("--store").arg(&store).arg("stats").output()?;
    assert_eq!(held.status.code(), Some(2));
    assert!(String::from_utf8(held.stderr)?.contains("--server URL"));
    let remote = |args: &[&str]| -> Result<String> {
        let out = wasn()
            .args(args)
            .args(["--server", &server.base])
            .output()?;
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        Ok(String::from_utf8(out.stdout)?)
    };
    let at_query = format!("@{}", query.display());
    let json: Value = serde_json::from_str(&remote(&["query", &at_query, "--format", "json"])?)?;
    assert_eq!(json, server.select(&std::fs::read_to_string(&query)?)?);
    let rows = json["results"]["bindings"].as_array().map_or(0, Vec::len);
    let table = remote(&["query", &at_query])?;
    assert!(table.contains(&format!("{rows} row(s)")), "{table}");
    let exported = remote(&["export", "--format", "nquads"])?;
    let mut lines: Vec<&str> = exported.lines().collect();
    lines.sort_unstable();
    assert_eq!(lines.join("\n"), server.dump()?);
    let bad = wasn()
        .args(["query", "SELEKT *", "--server", &server.base])
        .output()?;
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8(bad.stderr)?.contains("did you mean SELECT"));
    Ok(())
}

#[test]
fn a_retried_outcome_is_answered_once_the_engine_went_on() -> Result {
    let mut lines = scenario()?;
    let dir = milk_store()?;
    let server = Server::start(&Server::store(&dir), &[])?;
    if let Some(outcome) = lines.last_mut() {
        outcome["request_id"] = json!("done-1");
    }
    let (first, responses) = run_scenario(&server, &lines)?;
    let answer = responses.last().cloned().ok_or("no reply")?;
    // The next goal takes over the finished session's engine (nothing was
    // written since its outcome): the first session keeps what it said.
    let (second, again) = run_scenario(&server, &lines)?;
    assert_ne!(first, second);
    assert_eq!(again.last().ok_or("no reply")?["status"], "finished");
    let metrics = server.get("/metrics", None)?.body;
    assert!(
        metrics.contains("wasn_engines_total{source=\"handed_on\"} 1"),
        "{metrics}"
    );
    let outcome = lines.last().ok_or("no outcome")?;
    let retried = server.post_json(&format!("/sessions/{first}/outcome"), outcome)?;
    assert_eq!(retried.status, 200, "{}", retried.body);
    assert_eq!(
        retried.json()?,
        answer,
        "the first response again, not applied twice"
    );
    let mut other = outcome.clone();
    other["success"] = json!(false);
    let reused = server.post_json(&format!("/sessions/{first}/outcome"), &other)?;
    assert_eq!(reused.status, 400, "{}", reused.body);
    assert!(reused.body.contains("already used"));
    let late = server.post_json(&format!("/sessions/{first}/observe"), &lines[1])?;
    assert_eq!(late.status, 409);
    let status = server.get(&format!("/sessions/{first}"), None)?.json()?;
    assert_eq!(status["status"], "idle");
    assert_eq!(status["session"]["last_request"]["op"], "outcome");
    Ok(())
}

/// Opens a session with the scenario's goal; its id.
fn open(server: &Server, lines: &[Value]) -> Result<String> {
    let reply = server.post_json("/sessions", &lines[0])?;
    assert_eq!(reply.status, 201, "{}", reply.body);
    Ok(reply.json()?["session_id"]
        .as_str()
        .ok_or("no id")?
        .to_owned())
}

/// Sends the scenario's other lines to session `id`.
fn finish(server: &Server, id: &str, lines: &[Value]) -> Result {
    for line in &lines[1..] {
        let op = line["op"].as_str().ok_or("no op")?;
        let reply = server.post_json(&format!("/sessions/{id}/{op}"), line)?;
        assert_eq!(reply.status, 200, "{}", reply.body);
    }
    Ok(())
}

#[test]
fn an_engine_goes_on_only_while_nobody_else_wrote() -> Result {
    let lines = scenario()?;
    let dir = milk_store()?;
    let server = Server::start(&Server::store(&dir), &[])?;
    let a = open(&server, &lines)?;
    finish(&server, &a, &lines)?;
    let b = open(&server, &lines)?; // takes a's engine
    let c = open(&server, &lines)?; // built: b holds the only clean one
    finish(&server, &b, &lines)?; // b's engine is the store's still
    finish(&server, &c, &lines)?; // c learnt after b: b's engine is stale now
    let _d = open(&server, &lines)?; // built
    let metrics = server.get("/metrics", None)?.body;
    assert!(
        metrics.contains("wasn_engines_total{source=\"handed_on\"} 1"),
        "{metrics}"
    );
    assert!(
        metrics.contains("wasn_engines_total{source=\"built\"} 3"),
        "{metrics}"
    );
    Ok(())
}

#[test]
fn an_abandoned_session_frees_its_slot_and_is_not_resumed() -> Result {
    let lines = scenario()?;
    let dir = milk_store()?;
    let flags = ["--sessions-per-client", "1"];
    let server = Server::start(&Server::store(&dir), &flags)?;
    let id = open(&server, &lines)?;
    let weights = std::fs::read_to_string(fixture("weights.rq"))?;
    let before = server.select(&weights)?;
    let delete = |id: &str| -> Result<Reply> {
        Reply::of(
            agent()
                .delete(&server.url(&format!("/sessions/{id}")))
                .call()?,
        )
    };
    let abandoned = delete(&id)?;
    assert_eq!(abandoned.status, 200, "{}", abandoned.body);
    assert_eq!(abandoned.json()?["status"], "abandoned");
    assert_eq!(delete(&id)?.status, 409, "abandoned once");
    assert_eq!(delete("none")?.status, 404);
    let late = server.post_json(&format!("/sessions/{id}/observe"), &lines[1])?;
    assert_eq!(late.status, 409);
    assert_eq!(server.select(&weights)?, before, "no learning");
    let episodes = "SELECT ?e WHERE { GRAPH ?e { ?e wasn:status wasn:Abandoned } }";
    let listed = server.select(episodes)?;
    assert_eq!(
        listed["results"]["bindings"].as_array().map_or(0, Vec::len),
        1
    );
    // The slot is free again; a restart resumes nothing abandoned.
    let second = open(&server, &lines)?;
    drop(server);
    let server = Server::start(&Server::store(&dir), &flags)?;
    assert_eq!(server.get(&format!("/sessions/{id}"), None)?.status, 404);
    assert_eq!(
        server.get(&format!("/sessions/{second}"), None)?.status,
        200
    );
    Ok(())
}

#[test]
fn a_client_that_never_finishes_its_headers_is_cut_off() -> Result {
    use std::io::Read;
    let dir = milk_store()?;
    let server = Server::start(&Server::store(&dir), &["--header-timeout", "1"])?;
    let addr = server.base.trim_start_matches("http://");
    let mut slow = std::net::TcpStream::connect(addr)?;
    // The start of a request, and then nothing (a slowloris client).
    slow.write_all(b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n")?;
    // Far past --header-timeout: the server must have closed it by then.
    slow.set_read_timeout(Some(std::time::Duration::from_secs(20)))?;
    let mut buf = [0u8; 256];
    let closed = match slow.read(&mut buf) {
        Ok(_) => true,
        Err(e) => e.kind() == std::io::ErrorKind::ConnectionReset,
    };
    assert!(closed, "the connection is still open");
    // Others are served meanwhile and after.
    assert_eq!(server.get("/health", None)?.status, 200);
    Ok(())
}
