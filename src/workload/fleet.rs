//! `wasn bench fleet`: robots that share one wASN on a SPARQL
//! server. Each robot is a process running persistent-household episodes
//! of one generated world through the engine agent, against the server,
//! for a bounded time; this module is one robot's run, the check that no
//! learning was lost (a serial replay of every robot's increments on an
//! embedded store gives the server's weights), and the table's row. The
//! processes and the server are the command line's (`src/cli/fleet.rs`).

use super::WorkloadError;
use super::agents::{AgentKind, End};
use super::beliefs;
use super::engine_agent::run_engine_paced;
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
    /// The world's seed. The robots share one household: its timeline of
    /// episodes (habits and moves drawn with `seed + 1`) is dealt out in
    /// turn, robot k running episodes k, k + robots, k + 2·robots, …
    pub seed: u64,
    /// How many robots the timeline is dealt to.
    pub robots: usize,
    /// How long each robot runs, in seconds (an episode under way ends).
    pub seconds: f64,
    /// At most this many episodes per robot.
    pub max_episodes: usize,
    /// Episodes of the robot's sequence run before (by earlier processes
    /// of the same robot): this run starts after them.
    pub skip: usize,
    /// Whether the robots' engines read what the others learnt at every
    /// cycle (`Config::share_every_cycle`) or only at each goal.
    pub share_every_cycle: bool,
    /// Whether each robot reads its wASN's belief of every object's place
    /// after each episode ([`beliefs::believed`]): two reads an episode.
    #[serde(default)]
    pub sample_beliefs: bool,
    /// The probability that people move each object before an episode.
    #[serde(default = "default_p_move")]
    pub p_move: f64,
    /// Milliseconds each robot takes to carry out an answer before its
    /// next request (0: requests back to back, the server saturated).
    #[serde(default)]
    pub act_ms: f64,
    /// Whether each robot answers first (`Config::answer_first`): the
    /// step's write and the sharing check happen while it acts.
    #[serde(default)]
    pub answer_first: bool,
}

fn default_p_move() -> f64 {
    Dynamics::default().p_move
}

impl FleetParams {
    /// The household's dynamics: the simulator's, with this `p_move`.
    #[must_use]
    pub fn dynamics(&self) -> Dynamics {
        Dynamics {
            p_move: self.p_move,
            ..Dynamics::default()
        }
    }
}

/// One edge's change of a learning write (a [`Learning`] as JSON). The
/// numbers travel as their bit patterns: serde_json's default float parser
/// can be one unit in the last place off (exact only with its
/// `float_roundtrip` feature), and the replay must be bit for bit.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Change {
    /// Subject, predicate, object IRIs.
    pub triple: [String; 3],
    /// t, A and η of eq. (12), as `f64::to_bits`.
    pub rule: [u64; 3],
    /// The learner's own `(before, after)`, as `f64::to_bits`.
    pub expected: Option<[u64; 2]>,
}

/// One learning write a robot sent: its place in the server's order of
/// every robot's learning writes (none: spooled), and its changes.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct LearningWrite {
    /// The place (1, 2, …) in the server's order.
    pub order: Option<u64>,
    /// The changes.
    pub changes: Vec<Change>,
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
    /// The simulator's cost of those actions (travel and looking).
    pub cost: f64,
    /// One per request (a cycle: the goal, each observation, the outcome).
    pub latencies_ms: Vec<f64>,
    /// Requests to the server.
    pub round_trips: u64,
    /// Wall time of the episodes, seconds.
    pub seconds: f64,
    /// Every learning write, in this robot's order.
    pub writes: Vec<LearningWrite>,
    /// The triples its writes gave a new reifier (inferred relations).
    pub reified: Vec<[String; 3]>,
    /// Its wASN's beliefs after each episode, when sampled.
    #[serde(default)]
    pub beliefs: Vec<beliefs::Sample>,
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
    let dynamics = params.dynamics();
    let robots = params.robots.max(1);
    let k = usize::try_from(index).unwrap_or(0) % robots;
    let timeline = household::sequence(
        &world,
        dynamics,
        (params.skip + params.max_episodes) * robots,
        params.seed.wrapping_add(1),
    );
    let specs: Vec<_> = timeline
        .into_iter()
        .skip(k)
        .step_by(robots)
        .skip(params.skip)
        .collect();
    let config = crate::engine::Config {
        share_every_cycle: params.share_every_cycle,
        answer_first: params.answer_first,
        ..AgentKind::Learning.config()
    };
    let engine = Engine::new(store, config)?;
    let mut session = Session::new(engine, true)?;
    let before = store.round_trips();
    let start = Instant::now();
    let mut run = RobotRun {
        episodes: 0,
        successes: 0,
        steps: 0,
        cost: 0.0,
        latencies_ms: Vec::new(),
        round_trips: 0,
        seconds: 0.0,
        writes: Vec::new(),
        reified: Vec::new(),
        beliefs: Vec::new(),
    };
    // Between requests the robot acts, and its session reads ahead, as
    // `wasn session` does.
    let act = std::time::Duration::try_from_secs_f64(params.act_ms / 1e3)
        .map_err(|_| WorkloadError::Protocol("act_ms is no duration"))?;
    for (j, spec) in specs.iter().enumerate() {
        if start.elapsed().as_secs_f64() >= params.seconds {
            break;
        }
        let mut env = Env::new(&world, spec, dynamics);
        let result = run_engine_paced(&mut session, &directory, &mut env, true, act)?;
        run.episodes += 1;
        run.successes += usize::from(result.end == End::Success);
        run.steps += result.steps;
        run.cost += result.cost;
        run.latencies_ms.extend(result.latencies_ms);
        if params.sample_beliefs {
            run.beliefs.push(beliefs::Sample {
                episode: k + (params.skip + j) * robots,
                places: beliefs::believed(store, &world)?,
            });
        }
    }
    run.seconds = start.elapsed().as_secs_f64();
    run.round_trips = store.round_trips() - before;
    let iri = |t: &Term| t.to_string().trim_matches(['<', '>']).to_owned();
    run.reified = store
        .sent_reifications()
        .into_iter()
        .map(|t| {
            [
                iri(&t.subject.clone().into()),
                iri(&t.predicate.clone().into()),
                iri(&t.object),
            ]
        })
        .collect();
    run.writes = store
        .sent_learning()
        .into_iter()
        .map(|(order, changes)| LearningWrite {
            order,
            changes: changes
                .into_iter()
                .map(|l| Change {
                    triple: [
                        iri(&l.triple.subject.clone().into()),
                        iri(&l.triple.predicate.clone().into()),
                        iri(&l.triple.object),
                    ],
                    rule: [l.target, l.activation, l.eta].map(f64::to_bits),
                    expected: l.expected.map(|(b, a)| [b.to_bits(), a.to_bits()]),
                })
                .collect(),
        })
        .collect();
    Ok(run)
}

/// How the wASNs' beliefs followed the household's moves over its first
/// `episodes` episodes: `kbs` holds each wASN's samples (one for a shared
/// wASN, one per robot for robots learning alone), their tallies summed.
#[must_use]
pub fn belief_tally(
    params: &FleetParams,
    kbs: &[Vec<beliefs::Sample>],
    episodes: usize,
) -> beliefs::Tally {
    let world = world(params);
    let timeline = household::sequence(
        &world,
        params.dynamics(),
        episodes,
        params.seed.wrapping_add(1),
    );
    let recorded: Vec<usize> = world
        .objects
        .iter()
        .map(|o| world.furniture[o.furniture].node)
        .collect();
    let truth = beliefs::true_nodes(&world, &timeline);
    kbs.iter()
        .map(|samples| beliefs::tally(&recorded, &truth, samples))
        .fold(beliefs::Tally::default(), beliefs::Tally::plus)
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

/// How far the server's weights are from a serial replay, on an embedded
/// store of the same world, of every robot's learning writes in the order
/// the server applied them: `(edges compared, largest difference)`. The
/// replay runs the same update (`queries/learn.ru`), so any difference is
/// a lost or doubled update. Edges a robot also gave a new reifier (an
/// inferred relation stated again) are left out: that insert is outside
/// the learning order, and the next learning moves both reifiers.
///
/// # Errors
/// Store failures; a change naming no IRI.
pub fn replay_difference(
    server: &Store,
    params: &FleetParams,
    runs: &[RobotRun],
) -> Result<(usize, f64), WorkloadError> {
    let serial = Store::in_memory()?;
    serial.load_turtle("world.ttl", &world(params).to_turtle())?;
    let episode = NamedNode::new_unchecked("urn:wasn:episode:replay");
    let iri =
        |s: &str| NamedNode::new(s).map_err(|_| WorkloadError::Protocol("a change names no IRI"));
    let mut writes: Vec<&LearningWrite> = runs.iter().flat_map(|r| &r.writes).collect();
    // Spooled writes (no place yet) went out after every placed one.
    writes.sort_by_key(|w| w.order.unwrap_or(u64::MAX));
    for w in writes {
        let mut changes = Vec::with_capacity(w.changes.len());
        for c in &w.changes {
            let [s, p, o] = &c.triple;
            let [target, activation, eta] = c.rule.map(f64::from_bits);
            changes.push(Learning {
                triple: Triple::new(iri(s)?, iri(p)?, Term::from(iri(o)?)),
                target,
                activation,
                eta,
                expected: c
                    .expected
                    .map(|[b, a]| (f64::from_bits(b), f64::from_bits(a))),
            });
        }
        serial.learn(&changes, "1970-01-01T00:00:00Z", &episode)?;
    }
    let mut replayed = edge_weights(&serial)?;
    for [s, p, o] in runs.iter().flat_map(|r| &r.reified) {
        // A triple with a literal object is no edge: nothing to leave out.
        if let (Ok(s), Ok(p), Ok(o)) = (iri(s), iri(p), iri(o)) {
            replayed.remove(&Triple::new(s, p, Term::from(o)));
        }
    }
    let shared = edge_weights(server)?;
    let mut worst: f64 = 0.0;
    for (t, w) in &replayed {
        if let Some(v) = shared.get(t) {
            if v != w && std::env::var_os("WASN_FLEET_DEBUG").is_some() {
                eprintln!("{t}: server {v:e} replay {w:e}");
            }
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
