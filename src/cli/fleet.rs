//! `wasn bench fleet`: the server, the robot processes and the
//! table; each robot's run is `wasn::workload::fleet`.

use super::fleet_args::{FleetArgs, FleetRobotArgs, StoreProfileArg as Profile};
use super::table::table;
use anyhow::{Context, Result, bail};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use wasn::store::{Endpoint, RemoteOptions, Store};
use wasn::workload::fleet::{self, FleetParams, FleetRow, RobotRun};

/// A temporary directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Result<Self> {
        Ok(Self(super::bench::tempfile_dir()?))
    }

    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// An `oxigraph serve` of the benchmark's own, killed on drop.
struct Server {
    child: Child,
    url: String,
    _dir: TempDir,
}

impl Server {
    /// Starts `oxigraph serve` (`wasn::workload::tools::oxigraph`) on a free 127.0.0.1 port with a temporary directory.
    fn start() -> Result<Self> {
        let bin = wasn::workload::tools::oxigraph();
        let dir = TempDir::new()?;
        let port = std::net::TcpListener::bind("127.0.0.1:0")?
            .local_addr()?
            .port();
        let bind = format!("127.0.0.1:{port}");
        let child = Command::new(&bin)
            .arg("serve")
            .arg("--location")
            .arg(dir.path().join("db"))
            .arg("--bind")
            .arg(&bind)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .with_context(|| {
                format!(
                    "cannot start {} serve ({} installs it)",
                    bin.display(),
                    wasn::workload::tools::SETUP
                )
            })?;
        let deadline = Instant::now() + Duration::from_secs(30);
        while std::net::TcpStream::connect(&bind).is_err() {
            if Instant::now() > deadline {
                bail!("oxigraph serve did not listen on {bind} within 30 s");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        Ok(Self {
            child,
            url: format!("http://{bind}/"),
            _dir: dir,
        })
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// How far a server's weight may be from the serial replay's.
const REPLAY_TOLERANCE: f64 = 1e-12;

/// Runs the fleets of `args.robots` and prints the tables.
///
/// # Errors
/// A server that does not start, a robot that fails.
pub fn run(args: &FleetArgs, params: FleetParams, out: &mut dyn Write) -> Result<bool> {
    let (sizes, server) = (&args.robots, args.server.as_deref());
    let own = match server {
        Some(_) => None,
        None => Some(Server::start()?),
    };
    let url = server.map_or_else(
        || own.as_ref().map(|s| s.url.clone()),
        |u| Some(u.to_owned()),
    );
    let url = url.context("no server")?;
    let ttl = fleet::world(&params).to_turtle();
    let mut rows = Vec::new();
    // The baseline, in the same run: one robot on the embedded store.
    let local = Store::in_memory()?;
    local.load_turtle("world.ttl", &ttl)?;
    let start = Instant::now();
    let run = fleet::run_robot(&local, &params, 0)?;
    rows.push(fleet::row(
        "embedded",
        &[run],
        start.elapsed().as_secs_f64(),
        (0, 0.0),
    ));
    eprintln!("embedded: done");
    let mut ok = true;
    for &profile in &args.store_profile {
        for &n in sizes {
            let params = FleetParams {
                robots: n,
                ..params
            };
            let row = fleet_of(n, &url, &ttl, &params, profile)?;
            // The replay runs the server's own update in the server's
            // order: any difference is a lost or doubled update. One lost
            // step moves a weight by 1e-3 or more; Virtuoso's differ from
            // the replay's by 1e-16 (one rounding).
            ok &= row.replay.1 <= REPLAY_TOLERANCE;
            rows.push(row);
            eprintln!("{} {n} robot(s): done", profile.name());
        }
    }
    print_rows(&rows, out)?;
    if params.act_ms > 0.0 {
        writeln!(
            out,
            "each robot took {} ms to carry out each answer before its next request",
            params.act_ms
        )?;
    }
    if params.answer_first {
        writeln!(
            out,
            "each robot answered first: its step's write and sharing check ran while it acted"
        )?;
    }
    if !ok {
        writeln!(
            out,
            "LOST UPDATES: the server's weights differ from the serial replay"
        )?;
    }
    if args.rounds > 0 {
        let n = sizes.iter().copied().max().unwrap_or(1);
        let profile = args
            .store_profile
            .first()
            .copied()
            .unwrap_or(Profile::Rdf12);
        sharing(n, &url, &ttl, &params, args, profile, out)?;
    }
    Ok(ok)
}

/// The fleet's reason to exist: the same episodes of one household, dealt
/// to `n` robots in rounds of processes, once sharing the server's wASN
/// and once each learning alone on an embedded store of its own.
fn sharing(
    n: usize,
    url: &str,
    ttl: &str,
    params: &FleetParams,
    args: &FleetArgs,
    profile: Profile,
    out: &mut dyn Write,
) -> Result<()> {
    let dir = TempDir::new()?;
    let mut table = table(&[
        "robots learn",
        "robots",
        "episodes",
        "success",
        "steps/episode",
        "cost/episode",
        "cost per target found",
        "moves noticed",
        "episodes to a correct belief",
    ]);
    // Shared, read at every cycle; shared, read at each goal; alone.
    for (mode, share_every_cycle, alone) in [
        ("shared, every cycle", true, false),
        ("shared, at each goal", false, false),
        ("alone", true, true),
    ] {
        if !alone {
            reset(url, ttl, profile)?;
        }
        let mut runs: Vec<RobotRun> = Vec::new();
        for round in 0..args.rounds {
            let params = FleetParams {
                robots: n,
                skip: round * args.round_episodes,
                max_episodes: args.round_episodes,
                // Bounded by the episode count (JSON has no infinity).
                seconds: 1e9,
                share_every_cycle,
                sample_beliefs: true,
                // What the robots decide, not how long they wait.
                act_ms: 0.0,
                ..*params
            };
            let stores: Vec<Option<PathBuf>> = (0..n)
                .map(|k| alone.then(|| dir.path().join(format!("alone-{k}"))))
                .collect();
            runs.extend(robots(n, url, &params, dir.path(), &stores, profile)?);
        }
        // One wASN when shared; robot k's own (its runs k, k + n, …) alone.
        let kbs: Vec<Vec<_>> = if alone {
            (0..n)
                .map(|k| {
                    runs.iter()
                        .skip(k)
                        .step_by(n)
                        .flat_map(|r| r.beliefs.clone())
                        .collect()
                })
                .collect()
        } else {
            vec![runs.iter().flat_map(|r| r.beliefs.clone()).collect()]
        };
        let beliefs = fleet::belief_tally(params, &kbs, args.rounds * args.round_episodes * n);
        let sum = |f: &dyn Fn(&RobotRun) -> f64| runs.iter().map(f).sum::<f64>();
        let episodes = sum(&|r| r.episodes as f64).max(1.0);
        let found = sum(&|r| r.successes as f64);
        table.add_row([
            mode.to_owned(),
            n.to_string(),
            format!("{episodes:.0}"),
            format!("{:.3}", found / episodes),
            format!("{:.2}", sum(&|r| r.steps as f64) / episodes),
            format!("{:.2}", sum(&|r| r.cost) / episodes),
            format!("{:.2}", sum(&|r| r.cost) / found.max(1.0)),
            format!("{:.3}", beliefs.noticed_share()),
            format!("{:.2}", beliefs.mean_episodes()),
        ]);
        eprintln!("sharing: {mode} done");
    }
    // The floor: a wASN that keeps its records as authored notices only
    // the moves back to them.
    let frozen = fleet::belief_tally(params, &[Vec::new()], args.rounds * args.round_episodes * n);
    let mut row = vec!["never (the records as authored)".to_owned(), n.to_string()];
    row.extend(["–"; 5].map(str::to_owned));
    row.push(format!("{:.3}", frozen.noticed_share()));
    row.push(format!("{:.2}", frozen.mean_episodes()));
    table.add_row(row);
    writeln!(out, "{table}")?;
    Ok(())
}

/// A fresh knowledge base on the server: every graph dropped, the world
/// loaded.
fn reset(url: &str, ttl: &str, profile: Profile) -> Result<Store> {
    let options = |profile: Profile| RemoteOptions {
        profile: profile.into(),
        ..RemoteOptions::default()
    };
    // The previous row may have left the other profile there, which a
    // store of this one refuses to read.
    let wipe = Store::connect(Endpoint::server(url), &options(profile)).or_else(|_| {
        let other = match profile {
            Profile::Rdf12 => Profile::Reification,
            Profile::Reification => Profile::Rdf12,
        };
        Store::connect(Endpoint::server(url), &options(other))
    })?;
    wipe.drop_server_graphs()?;
    let store = Store::connect(Endpoint::server(url), &options(profile))?;
    store.load_turtle("world.ttl", ttl)?;
    Ok(store)
}

/// Runs `n` robot processes side by side (robot k on `stores[k]` when it
/// learns alone) and reads their runs.
fn robots(
    n: usize,
    url: &str,
    params: &FleetParams,
    dir: &Path,
    stores: &[Option<PathBuf>],
    profile: Profile,
) -> Result<Vec<RobotRun>> {
    let exe = std::env::current_exe()?;
    let json = serde_json::to_string(params)?;
    let mut children = Vec::new();
    for k in 0..n {
        let out = dir.join(format!("robot-{k}.json"));
        let mut command = Command::new(&exe);
        command
            .args(["bench", "fleet-robot", "--server", url, "--params", &json])
            .arg("--index")
            .arg(k.to_string())
            .arg("--spool")
            .arg(dir.join(format!("spool-{k}")))
            .arg("--out")
            .arg(&out)
            .args(["--store-profile", profile.name()])
            .stdout(Stdio::null());
        if let Some(Some(store)) = stores.get(k) {
            command.arg("--alone").arg(store);
        }
        children.push((command.spawn()?, out));
    }
    let mut runs = Vec::new();
    for (mut child, out) in children {
        if !child.wait()?.success() {
            bail!("a robot of the fleet failed (its error is above)");
        }
        runs.push(serde_json::from_slice(&std::fs::read(&out)?)?);
    }
    Ok(runs)
}

/// One fleet of `n` robot processes on a fresh knowledge base.
fn fleet_of(
    n: usize,
    url: &str,
    ttl: &str,
    params: &FleetParams,
    profile: Profile,
) -> Result<FleetRow> {
    let store = reset(url, ttl, profile)?;
    let dir = TempDir::new()?;
    let start = Instant::now();
    let runs = robots(n, url, params, dir.path(), &[], profile)?;
    let wall = start.elapsed().as_secs_f64();
    let replay = fleet::replay_difference(&store, params, &runs)?;
    let name = match profile {
        Profile::Rdf12 => "server rdf12",
        Profile::Reification => "server reification",
    };
    Ok(fleet::row(name, &runs, wall, replay))
}

fn print_rows(rows: &[FleetRow], out: &mut dyn Write) -> Result<()> {
    let mut t = table(&[
        "store",
        "robots",
        "episodes",
        "success",
        "steps/episode",
        "cycles",
        "cycles/s",
        "p50 ms",
        "p99 ms",
        "round trips/cycle",
        "learning updates/s",
        "replay: edges, max |Δw|",
    ]);
    for r in rows {
        t.add_row([
            r.store.to_owned(),
            r.robots.to_string(),
            r.episodes.to_string(),
            format!("{:.2}", r.success),
            format!("{:.1}", r.steps_per_episode),
            r.cycles.to_string(),
            format!("{:.1}", r.cycles_per_s),
            format!("{:.2}", r.p50_ms),
            format!("{:.2}", r.p99_ms),
            format!("{:.2}", r.round_trips_per_cycle),
            format!("{:.2}", r.learning_updates_per_s),
            format!("{}, {:.1e}", r.replay.0, r.replay.1),
        ]);
    }
    writeln!(out, "{t}")?;
    Ok(())
}

/// One robot: its run on the server (or alone on its own embedded
/// store), written as JSON.
///
/// # Errors
/// The server or the run failing.
pub fn robot(args: &FleetRobotArgs) -> Result<bool> {
    let params: FleetParams = serde_json::from_str(&args.params)?;
    let robot = format!("r{}", args.index);
    let store = match &args.alone {
        Some(dir) => {
            let store = Store::open(dir)?;
            if store.is_empty()? {
                store.load_turtle("world.ttl", &fleet::world(&params).to_turtle())?;
            }
            store
        }
        None => {
            let options = RemoteOptions {
                spool: Some(args.spool.clone()),
                profile: args
                    .store_profile
                    .first()
                    .copied()
                    .unwrap_or(Profile::Rdf12)
                    .into(),
                ..RemoteOptions::default()
            };
            Store::connect(Endpoint::server(&args.server), &options)?
        }
    }
    .with_robot(&robot)?;
    let run = fleet::run_robot(&store, &params, args.index)?;
    std::fs::write(&args.out, serde_json::to_vec(&run)?)?;
    Ok(true)
}
