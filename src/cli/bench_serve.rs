//! `wasn bench serve`: N robots run scripted episodes on a generated world
//! for a bounded time, over loopback against `wasn serve` and, as the
//! baseline measured in the same run, in-process through the same
//! `Session`s on the same store. Per-cycle latency (one observation's
//! round trip), cycles per second and errors.

use super::table::table;
use anyhow::{Context, Result};
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use wasn::engine::{Config, Engine};
use wasn::session::Session;
use wasn::store::Store;
use wasn::workload::stats::percentile;
use wasn::workload::world::{World, WorldParams};

/// What one mode measured for one client count.
struct Row {
    episodes: usize,
    cycles: Vec<f64>,
    goals: Vec<f64>,
    errors: usize,
    seconds: f64,
}

/// Client `c`'s `e`-th episode: a goal, `steps` observations where it
/// stands (nothing seen), a failed outcome.
fn script(world: &World, c: usize, e: usize, steps: usize) -> Vec<Value> {
    let object = (c * 31 + e * 7) % world.objects.len();
    let node = world.furniture[world.objects[object].furniture].node;
    let at = World::node_iri(node);
    let mut lines = vec![json!({"op": "goal", "target": World::object_iri(object), "at": at})];
    lines.extend((0..steps).map(|_| json!({"op": "observe", "at": at, "objects": []})));
    lines.push(json!({"op": "outcome", "success": false}));
    lines
}

/// Runs `clients` robots until `seconds` pass; `send` answers one line
/// (the response's status, or none for a transport error) for a client.
fn drive<S: Send>(
    world: &World,
    clients: usize,
    seconds: f64,
    steps: usize,
    mut make: impl FnMut() -> Result<S>,
    send: impl Fn(&mut S, &Value) -> Option<String> + Sync,
) -> Result<Row> {
    let states = (0..clients).map(|_| make()).collect::<Result<Vec<S>>>()?;
    let end = Instant::now() + Duration::from_secs_f64(seconds);
    let started = Instant::now();
    let rows: Vec<(usize, Vec<f64>, Vec<f64>, usize)> = std::thread::scope(|scope| {
        let handles: Vec<_> = states
            .into_iter()
            .enumerate()
            .map(|(c, mut state)| {
                let send = &send;
                scope.spawn(move || {
                    let (mut episodes, mut cycles, mut goals, mut errors) =
                        (0, Vec::new(), Vec::new(), 0);
                    while Instant::now() < end {
                        for line in script(world, c, episodes, steps) {
                            let t = Instant::now();
                            let status = send(&mut state, &line);
                            let ms = t.elapsed().as_secs_f64() * 1e3;
                            match line["op"].as_str() {
                                Some("observe") => cycles.push(ms),
                                Some("goal") => goals.push(ms),
                                _ => {}
                            }
                            if matches!(status.as_deref(), Some("error") | None) {
                                errors += 1;
                            }
                        }
                        episodes += 1;
                    }
                    (episodes, cycles, goals, errors)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or((0, Vec::new(), Vec::new(), 1)))
            .collect()
    });
    let mut row = Row {
        episodes: 0,
        cycles: Vec::new(),
        goals: Vec::new(),
        errors: 0,
        seconds: started.elapsed().as_secs_f64(),
    };
    for (e, c, g, x) in rows {
        row.episodes += e;
        row.cycles.extend(c);
        row.goals.extend(g);
        row.errors += x;
    }
    Ok(row)
}

/// The baseline: the same robots in this process, each a `Session` on one
/// store, outcomes ordered by a lock after a re-read of their weights as
/// the server orders them.
fn in_process(
    store: &Store,
    world: &World,
    clients: usize,
    seconds: f64,
    steps: usize,
) -> Result<Row> {
    let learning = Mutex::new(());
    drive(
        world,
        clients,
        seconds,
        steps,
        || Ok(Session::detached(Engine::new(store, Config::default())?)),
        |session, line| {
            let text = line.to_string();
            let response = if line["op"] == "outcome" {
                let _order = learning.lock().ok()?;
                session.reread_weights().ok()?;
                session.handle_line(&text)
            } else {
                session.handle_line(&text)
            };
            Some(response.status.to_string())
        },
    )
}

/// The server on `dir`, its base URL, killed when dropped.
struct Served(std::process::Child, String);

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn serve(dir: &Path, clients: usize) -> Result<Served> {
    let mut child = Command::new(std::env::current_exe()?)
        .arg("--store")
        .arg(dir)
        .args(["serve", "--bind", "127.0.0.1:0", "--sessions-per-client"])
        .arg((clients + 1).to_string())
        .stdout(Stdio::piped())
        .spawn()?;
    let mut line = String::new();
    BufReader::new(child.stdout.take().context("no stdout")?).read_line(&mut line)?;
    let base = line
        .trim()
        .strip_prefix("listening on ")
        .context("the server did not start")?
        .to_owned();
    Ok(Served(child, base))
}

/// One robot over HTTP: its agent and its session id.
struct Client {
    agent: ureq::Agent,
    session: String,
}

fn over_http(base: &str, world: &World, clients: usize, seconds: f64, steps: usize) -> Result<Row> {
    drive(
        world,
        clients,
        seconds,
        steps,
        || {
            let agent: ureq::Agent = ureq::Agent::config_builder()
                .http_status_as_error(false)
                .build()
                .into();
            Ok(Client {
                agent,
                session: String::new(),
            })
        },
        |client, line| {
            let op = line["op"].as_str()?;
            let url = if op == "goal" {
                format!("{base}/sessions")
            } else {
                format!("{base}/sessions/{}/{op}", client.session)
            };
            let mut reply = client
                .agent
                .post(&url)
                .header("Content-Type", "application/json")
                .send(line.to_string())
                .ok()?;
            let body: Value =
                serde_json::from_str(&reply.body_mut().read_to_string().ok()?).ok()?;
            if let Some(id) = body["session_id"].as_str() {
                client.session = id.to_owned();
            }
            body["status"].as_str().map(str::to_owned)
        },
    )
}

/// `wasn bench serve`.
pub fn run(
    clients: &[usize],
    seconds: f64,
    rooms: usize,
    steps: usize,
    out: &mut dyn Write,
) -> Result<()> {
    let world = World::generate(WorldParams::rooms(rooms, 7));
    let dir = std::env::temp_dir().join(format!("wasn-bench-serve-{}", std::process::id()));
    let quads = {
        let store = Store::open(&dir)?;
        store.load_turtle("world.ttl", &world.to_turtle())?;
        store.len()?
    };
    let mut t = table(&[
        "clients",
        "mode",
        "episodes",
        "cycles",
        "cycles/s",
        "p50 ms",
        "p99 ms",
        "p50 / in-process",
        "goal p50 ms",
        "errors",
    ]);
    for &n in clients {
        let local = {
            let store = Store::open(&dir)?;
            in_process(&store, &world, n, seconds, steps)?
        };
        let server = serve(&dir, n)?;
        let remote = over_http(&server.1, &world, n, seconds, steps)?;
        drop(server);
        let mut base = local.cycles.clone();
        let base_p50 = percentile(&mut base, 0.5);
        for (mode, mut row) in [("in-process", local), ("http", remote)] {
            let p50 = percentile(&mut row.cycles, 0.5);
            t.add_row([
                n.to_string(),
                mode.to_owned(),
                row.episodes.to_string(),
                row.cycles.len().to_string(),
                format!("{:.0}", row.cycles.len() as f64 / row.seconds),
                format!("{p50:.2}"),
                format!("{:.2}", percentile(&mut row.cycles, 0.99)),
                format!("{:.2}", p50 / base_p50),
                format!("{:.1}", percentile(&mut row.goals, 0.5)),
                row.errors.to_string(),
            ]);
        }
        eprintln!("{n} client(s): done");
    }
    let _ = std::fs::remove_dir_all(&dir);
    writeln!(
        out,
        "{quads} quads, {steps} observations per episode, {seconds} s per row"
    )?;
    writeln!(out, "{t}")?;
    Ok(())
}
