//! `wasn bench fleet` (#14): robots that share one wASN on a SPARQL
//! server. Each robot is a process running persistent-household episodes
//! of one generated world through the engine agent, against the server,
//! for a bounded time; this module is one robot's run, the check that no
//! learning was lost (a serial replay of every robot's increments on an
//! embedded store gives the server's weights), and the table's row. The
//! processes and the server are the command line's (`src/cli/fleet.rs`).

use super::WorkloadError;
use super::agents::{AgentKind, End};
use super::engine_agent::run_engine;
use super::env::{Dynamics, Env};
use super::executor::Directory;
use super::household;
use super::stats::percentile;
use super::world::{World, WorldParams};
use crate::engine::Engine;
use crate::session::Session;
use crate::store::{Learning, Store};
use oxigraph::model::{NamedNode, Term, Triple};
use std::collections::HashMap;
use std::time::Instant;

/// What the robots run.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct FleetParams {
    /// The world's size in rooms.
    pub rooms: usize,
    /// The world's seed (every robot shares the world; robot k draws its
    /// episodes with `seed + 1 + k`).
    pub seed: u64,
    /// How long each robot runs, in seconds (an episode under way ends).
    pub seconds: f64,
    /// At most this many episodes per robot.
    pub max_episodes: usize,
}

/// One weight increment a robot sent: the triple's IRIs and Δ.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Increment {
    /// Subject, predicate, object.
    pub triple: [String; 3],
    /// Δ, the change its learner computed (eq. 12).
    pub delta: f64,
}

/// One robot's run.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RobotRun {
    /// Episodes run.
    pub episodes: usize,
    /// Episodes that found the target.
    pub successes: usize,
    /// Actions (steps) the robot took over all its episodes.
    pub steps: usize,
    /// One per request (a cycle: the goal, each observation, the outcome).
    pub latencies_ms: Vec<f64>,
    /// Requests to the server.
    pub round_trips: u64,
    /// Wall time of the episodes, seconds.
    pub seconds: f64,
    /// Every increment written, in order.
    pub increments: Vec<Increment>,
}

/// The world every robot of a fleet shares.
#[must_use]
pub fn world(params: &FleetParams) -> World {
    World::generate(WorldParams::rooms(params.rooms, params.seed))
}

/// Robot `index`'s run on `store` (already holding [`world`]): the engine
/// agent that keeps what it learns, with a persistent session.
///
/// # Errors
/// Store or session failures.
pub fn run_robot(
    store: &Store,
    params: &FleetParams,
    index: u64,
) -> Result<RobotRun, WorkloadError> {
    let world = world(params);
    let directory = Directory::new(&world);
    let dynamics = Dynamics::default();
    let specs = household::sequence(
        &world,
        dynamics,
        params.max_episodes,
        params.seed.wrapping_add(1 + index),
    );
    let engine = Engine::new(store, AgentKind::Learning.config())?;
    let mut session = Session::new(engine, true)?;
    let before = store.round_trips();
    let start = Instant::now();
    let mut run = RobotRun {
        episodes: 0,
        successes: 0,
        steps: 0,
        latencies_ms: Vec::new(),
        round_trips: 0,
        seconds: 0.0,
        increments: Vec::new(),
    };
    for spec in &specs {
        if start.elapsed().as_secs_f64() >= params.seconds {
            break;
        }
        let mut env = Env::new(&world, spec, dynamics);
        let result = run_engine(&mut session, &directory, &mut env)?;
        run.episodes += 1;
        run.successes += usize::from(result.end == End::Success);
        run.steps += result.steps;
        run.latencies_ms.extend(result.latencies_ms);
    }
    run.seconds = start.elapsed().as_secs_f64();
    run.round_trips = store.round_trips() - before;
    run.increments = store
        .sent_increments()
        .into_iter()
        .map(|(t, delta)| Increment {
            triple: [
                t.subject.to_string(),
                t.predicate.to_string(),
                t.object.to_string(),
            ]
            .map(|s| s.trim_start_matches('<').trim_end_matches('>').to_owned()),
            delta,
        })
        .collect();
    Ok(run)
}

/// The weights of the world's edges on `store`, by triple.
fn edge_weights(store: &Store) -> Result<HashMap<Triple, f64>, WorkloadError> {
    let schema = store.relation_schema()?;
    Ok(store
        .all_edges(&schema)?
        .into_iter()
        .filter(|e| e.explicit)
        .map(|e| {
            (
                Triple::new(e.subject, e.predicate, e.object),
                e.weight.get(),
            )
        })
        .collect())
}

/// How far the server's weights are from a serial replay of every robot's
/// increments on an embedded store of the same world: `(edges compared,
/// largest difference)`. Any difference beyond float rounding is a lost
/// (or doubled) update.
///
/// # Errors
/// Store failures; an increment naming no IRI.
pub fn replay_difference(
    server: &Store,
    params: &FleetParams,
    runs: &[RobotRun],
) -> Result<(usize, f64), WorkloadError> {
    let serial = Store::in_memory()?;
    serial.load_turtle("world.ttl", &world(params).to_turtle())?;
    let episode = NamedNode::new_unchecked("urn:wasn:episode:replay");
    let iri = |s: &str| {
        NamedNode::new(s).map_err(|_| WorkloadError::Protocol("an increment names no IRI"))
    };
    for inc in runs.iter().flat_map(|r| &r.increments) {
        let [s, p, o] = &inc.triple;
        let triple = Triple::new(iri(s)?, iri(p)?, Term::from(iri(o)?));
        let change = Learning::increment(triple, 0.0, inc.delta);
        // A pure increment: no learner's view to match on replay.
        let change = Learning {
            expected: None,
            ..change
        };
        serial.learn(&[change], "1970-01-01T00:00:00Z", &episode)?;
    }
    let replayed = edge_weights(&serial)?;
    let shared = edge_weights(server)?;
    let mut worst: f64 = 0.0;
    for (t, w) in &replayed {
        if let Some(v) = shared.get(t) {
            worst = worst.max((v - w).abs());
        }
    }
    Ok((replayed.len(), worst))
}

/// One row of the fleet table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FleetRow {
    /// The store: `embedded` (the baseline, one robot) or `server`.
    pub store: &'static str,
    /// Robots (processes).
    pub robots: usize,
    /// Episodes run by all of them.
    pub episodes: usize,
    /// Share of episodes that found the target.
    pub success: f64,
    /// Mean actions per episode (how fast the target is found).
    pub steps_per_episode: f64,
    /// Requests (cycles) answered by all of them.
    pub cycles: usize,
    /// Cycles per second of wall time, all robots together.
    pub cycles_per_s: f64,
    /// Median cycle, ms.
    pub p50_ms: f64,
    /// 99th percentile cycle, ms.
    pub p99_ms: f64,
    /// Requests to the server per cycle.
    pub round_trips_per_cycle: f64,
    /// Outcomes written per second (each one eq. 12 update).
    pub learning_updates_per_s: f64,
    /// Edges compared with the serial replay, and the largest difference.
    pub replay: (usize, f64),
}

/// The row of `runs`, which ran side by side for `wall` seconds.
#[must_use]
pub fn row(store: &'static str, runs: &[RobotRun], wall: f64, replay: (usize, f64)) -> FleetRow {
    let mut latencies: Vec<f64> = runs.iter().flat_map(|r| r.latencies_ms.clone()).collect();
    let cycles = latencies.len();
    let episodes: usize = runs.iter().map(|r| r.episodes).sum();
    let successes: usize = runs.iter().map(|r| r.successes).sum();
    let steps: usize = runs.iter().map(|r| r.steps).sum();
    let trips: u64 = runs.iter().map(|r| r.round_trips).sum();
    let per = |n: f64, d: f64| if d > 0.0 { n / d } else { 0.0 };
    FleetRow {
        store,
        robots: runs.len(),
        episodes,
        success: per(successes as f64, episodes as f64),
        steps_per_episode: per(steps as f64, episodes as f64),
        cycles,
        cycles_per_s: per(cycles as f64, wall),
        p50_ms: percentile(&mut latencies, 0.5),
        p99_ms: percentile(&mut latencies, 0.99),
        round_trips_per_cycle: per(trips as f64, cycles as f64),
        learning_updates_per_s: per(episodes as f64, wall),
        replay,
    }
}
