//! The incomplete-knowledge household simulator behind `wasn bench tasks`:
//! the true state of a generated world drifts away from the robot's
//! knowledge base (objects moved, hidden behind others), perception misses
//! and lies, and agents — a static planner, an exhaustive sweep, the wASN
//! engine without and with dummy nodes, with learning, and an oracle — try
//! to find a target. Engine agents use only the public session API.
//!
//! Everything is driven by seeded generators: the same seed gives the same
//! table, latencies aside.

use crate::engine::{Config, Engine};
use crate::session::{Request, Response, Session, Status};
use crate::store::Store;
use crate::world::{World, WorldParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::{HashMap, VecDeque};
use std::time::Instant;

/// What the agents cannot see directly: how the world drifts and how
/// perception fails. Defaults are house-like, see `docs/benchmarks.md`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Dynamics {
    /// Probability that the target (and each other object) was moved since
    /// the knowledge base recorded it.
    pub p_move: f64,
    /// Of moves: hidden behind a neighbour on the same furniture.
    pub move_behind: f64,
    /// Of moves: to other furniture in the same room (the rest: another room).
    pub move_same_room: f64,
    /// Probability per perception of one spurious detection.
    pub p_fp: f64,
    /// Of spurious detections: a known object that is elsewhere (the rest:
    /// unknown features).
    pub fp_known: f64,
    /// Probability that an object in view is not detected.
    pub miss: f64,
    /// Step budget per episode.
    pub budget: usize,
}

impl Default for Dynamics {
    fn default() -> Self {
        Self {
            p_move: 0.3,
            move_behind: 0.4,
            move_same_room: 0.4,
            p_fp: 0.2,
            fp_known: 0.7,
            miss: 0.1,
            budget: 30,
        }
    }
}

/// Where an object truly is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Place {
    furniture: usize,
    /// Hidden behind this object (visible after lookAround on it).
    behind: Option<usize>,
}

/// What the robot perceived.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Percept {
    /// Recognised objects (true detections and spurious known ones).
    pub objects: Vec<usize>,
    /// Spurious unknown feature sets.
    pub features: Vec<Vec<String>>,
    /// Whether a spurious detection is in this percept.
    pub spurious: bool,
}

/// One episode's environment: the truth, the robot, the cost so far.
pub struct Env<'w> {
    world: &'w World,
    truth: Vec<Place>,
    dynamics: Dynamics,
    rng: ChaCha8Rng,
    /// The robot's node.
    pub at: usize,
    /// The target object.
    pub target: usize,
    /// Cost so far (path length for goto, 1 per look, 0.5 per recognition).
    pub cost: f64,
    /// Actions so far.
    pub steps: usize,
    /// Epistemic actions so far.
    pub epistemic: usize,
    /// Objects revealed by lookAround at the current node.
    revealed: Vec<usize>,
    /// Objects reported only by spurious detections this episode.
    pub spurious_seen: Vec<usize>,
    /// Whether the agent acted on a spurious detection.
    pub acted_on_spurious: bool,
    adjacency: Vec<Vec<usize>>,
}

impl<'w> Env<'w> {
    /// A new episode: the world drifts from its record, the robot starts a
    /// few rooms from the target's recorded room.
    #[must_use]
    pub fn new(world: &'w World, truth: &[usize], dynamics: Dynamics, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let target = rng.random_range(0..world.objects.len());
        let mut places: Vec<Place> = truth
            .iter()
            .map(|&f| Place {
                furniture: f,
                behind: None,
            })
            .collect();
        // Other agents move objects (false negatives of the KB).
        for o in 0..world.objects.len() {
            if rng.random_bool(dynamics.p_move) {
                places[o] = moved(world, &places, o, dynamics, &mut rng);
            }
        }
        let room = world.furniture[world.objects[target].furniture].room;
        let start_room = room.saturating_sub(rng.random_range(1..=3));
        let at = world.rooms[start_room][0];
        let mut adjacency = vec![Vec::new(); world.nodes.len()];
        for &(a, b, _) in &world.links {
            adjacency[a].push(b);
            adjacency[b].push(a);
        }
        Self {
            world,
            truth: places,
            dynamics,
            rng,
            at,
            target,
            cost: 0.0,
            steps: 0,
            epistemic: 0,
            revealed: Vec::new(),
            spurious_seen: Vec::new(),
            acted_on_spurious: false,
            adjacency,
        }
    }

    /// The world.
    #[must_use]
    pub fn world(&self) -> &'w World {
        self.world
    }

    /// Whether the step budget is spent.
    #[must_use]
    pub fn exhausted(&self) -> bool {
        self.steps >= self.dynamics.budget
    }

    /// Whether the target is truly in view now.
    #[must_use]
    pub fn target_in_view(&self) -> bool {
        self.visible(self.target)
    }

    fn visible(&self, o: usize) -> bool {
        let p = self.truth[o];
        self.world.furniture[p.furniture].node == self.at
            && (p.behind.is_none() || self.revealed.contains(&o))
    }

    /// The true node of an object (the oracle's knowledge).
    #[must_use]
    pub fn true_node(&self, o: usize) -> usize {
        self.world.furniture[self.truth[o].furniture].node
    }

    /// The object the target is truly hidden behind.
    #[must_use]
    pub fn true_occluder(&self, o: usize) -> Option<usize> {
        self.truth[o].behind
    }

    /// Hops between two nodes.
    #[must_use]
    pub fn distance(&self, a: usize, b: usize) -> usize {
        if a == b {
            return 0;
        }
        let mut seen = vec![usize::MAX; self.adjacency.len()];
        seen[a] = 0;
        let mut q = VecDeque::from([a]);
        while let Some(v) = q.pop_front() {
            for &u in &self.adjacency[v] {
                if seen[u] == usize::MAX {
                    seen[u] = seen[v] + 1;
                    if u == b {
                        return seen[u];
                    }
                    q.push_back(u);
                }
            }
        }
        self.adjacency.len()
    }

    /// Moves the robot; cost is the path length.
    pub fn goto(&mut self, node: usize) {
        self.steps += 1;
        self.cost += self.distance(self.at, node) as f64;
        if node != self.at {
            self.revealed.clear();
        }
        self.at = node;
    }

    /// Looks around an object: reveals what is hidden behind it when it is
    /// truly in view. Cost 1.
    pub fn look_around(&mut self, o: usize) {
        self.steps += 1;
        self.epistemic += 1;
        self.cost += 1.0;
        if self.visible(o) {
            for (x, p) in self.truth.iter().enumerate() {
                if p.behind == Some(o) {
                    self.revealed.push(x);
                }
            }
        }
    }

    /// Re-runs recognition (cost 0.5); the next percept is the check.
    pub fn recognize(&mut self) {
        self.steps += 1;
        self.epistemic += 1;
        self.cost += 0.5;
    }

    /// What the recogniser reports at the robot's node.
    pub fn perceive(&mut self) -> Percept {
        let mut p = Percept::default();
        for o in 0..self.truth.len() {
            if self.visible(o) && !self.rng.random_bool(self.dynamics.miss) {
                p.objects.push(o);
            }
        }
        if self.rng.random_bool(self.dynamics.p_fp) {
            p.spurious = true;
            if self.rng.random_bool(self.dynamics.fp_known) {
                let o = self.rng.random_range(0..self.truth.len());
                if !self.visible(o) && !p.objects.contains(&o) {
                    p.objects.push(o);
                    self.spurious_seen.push(o);
                }
            } else {
                let n = self.rng.random_range(2..=4);
                let f = (0..n)
                    .map(|_| format!("f{}", self.rng.random_range(0..100)))
                    .collect();
                p.features.push(f);
            }
        }
        p
    }
}

fn moved(world: &World, places: &[Place], o: usize, d: Dynamics, rng: &mut ChaCha8Rng) -> Place {
    let here = places[o].furniture;
    let room = world.furniture[here].room;
    let r: f64 = rng.random();
    if r < d.move_behind {
        let neighbours: Vec<usize> = world.furniture[here]
            .objects
            .iter()
            .copied()
            .filter(|&x| x != o && places[x].furniture == here && places[x].behind.is_none())
            .collect();
        if !neighbours.is_empty() {
            return Place {
                furniture: here,
                behind: Some(neighbours[rng.random_range(0..neighbours.len())]),
            };
        }
    }
    let candidates: Vec<usize> = if r < d.move_behind + d.move_same_room {
        (0..world.furniture.len())
            .filter(|&f| f != here && world.furniture[f].room == room)
            .collect()
    } else {
        (0..world.furniture.len())
            .filter(|&f| world.furniture[f].room != room)
            .collect()
    };
    if candidates.is_empty() {
        return places[o];
    }
    Place {
        furniture: candidates[rng.random_range(0..candidates.len())],
        behind: None,
    }
}

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum End {
    /// Declared found with the target in view.
    Success,
    /// Declared found without the target in view.
    WrongDeclaration,
    /// Gave up.
    GaveUp,
    /// Ran out of steps.
    Budget,
}

/// One episode's result.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodeResult {
    /// How it ended.
    pub end: End,
    /// Its cost.
    pub cost: f64,
    /// Epistemic actions taken.
    pub epistemic: usize,
    /// Whether the agent acted on a spurious detection.
    pub acted_on_spurious: bool,
    /// Engine decision latencies, milliseconds.
    pub latencies_ms: Vec<f64>,
}

fn finish(env: &Env<'_>, end: End, latencies_ms: Vec<f64>) -> EpisodeResult {
    EpisodeResult {
        end,
        cost: env.cost,
        epistemic: env.epistemic,
        acted_on_spurious: env.acted_on_spurious,
        latencies_ms,
    }
}

/// The agents compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum AgentKind {
    /// Goes to the recorded place, looks, declares or fails.
    Static,
    /// Visits every node, looking around everything in view.
    Sweep,
    /// The wASN engine without dummy nodes (the 2008 method).
    NoDummy,
    /// The wASN engine with dummy nodes (this paper).
    Dummy,
    /// The dummy engine on one house over a sequence of episodes, learning.
    Learning,
    /// Knows the true location.
    Oracle,
}

impl AgentKind {
    /// Every agent, in table order.
    pub const ALL: [Self; 6] = [
        Self::Static,
        Self::Sweep,
        Self::NoDummy,
        Self::Dummy,
        Self::Learning,
        Self::Oracle,
    ];

    /// The table name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Static => "static",
            Self::Sweep => "sweep",
            Self::NoDummy => "no-dummy",
            Self::Dummy => "dummy",
            Self::Learning => "learning",
            Self::Oracle => "oracle",
        }
    }
}

fn declare(env: &Env<'_>, latencies: Vec<f64>) -> EpisodeResult {
    let end = if env.target_in_view() {
        End::Success
    } else {
        End::WrongDeclaration
    };
    finish(env, end, latencies)
}

/// The classical planner that trusts its KB.
pub fn run_static(env: &mut Env<'_>) -> EpisodeResult {
    let recorded = env.world().furniture[env.world().objects[env.target].furniture].node;
    env.goto(recorded);
    let p = env.perceive();
    if p.objects.contains(&env.target) {
        if p.spurious && env.spurious_seen.contains(&env.target) {
            env.acted_on_spurious = true;
        }
        declare(env, Vec::new())
    } else {
        finish(env, End::GaveUp, Vec::new())
    }
}

/// The oracle: straight to the true place, looks behind the occluder.
pub fn run_oracle(env: &mut Env<'_>) -> EpisodeResult {
    let node = env.true_node(env.target);
    env.goto(node);
    if let Some(o) = env.true_occluder(env.target) {
        env.look_around(o);
    }
    declare(env, Vec::new())
}

/// The exhaustive sweep: every node, nearest first, looking around every
/// object in view; declares on the first detection of the target.
pub fn run_sweep(env: &mut Env<'_>) -> EpisodeResult {
    let mut order: Vec<usize> = (0..env.world().nodes.len()).collect();
    let start = env.at;
    order.sort_by_key(|&n| (env.distance(start, n), n));
    for n in order {
        if env.exhausted() {
            return finish(env, End::Budget, Vec::new());
        }
        env.goto(n);
        let mut p = env.perceive();
        if p.objects.contains(&env.target) {
            return declare(env, Vec::new());
        }
        let here: Vec<usize> = p.objects.drain(..).collect();
        for o in here {
            if env.exhausted() {
                return finish(env, End::Budget, Vec::new());
            }
            env.look_around(o);
            if env.perceive().objects.contains(&env.target) {
                return declare(env, Vec::new());
            }
        }
    }
    finish(env, End::GaveUp, Vec::new())
}

fn index_of(iri: &str, prefix: &str) -> Option<usize> {
    iri.strip_prefix(crate::world::NAMESPACE)?
        .strip_prefix(prefix)?
        .parse()
        .ok()
}

/// An engine agent's episode through the session API.
///
/// # Errors
/// Session errors (a bug: the simulator only sends known IRIs).
pub fn run_engine(session: &mut Session<'_>, env: &mut Env<'_>) -> Result<EpisodeResult, String> {
    let world = env.world();
    let mut latencies = Vec::new();
    let percept_request = |env: &Env<'_>, p: &Percept, goal: bool| {
        let objects = p.objects.iter().map(|&o| World::object_iri(o)).collect();
        let features = p
            .features
            .iter()
            .map(|f| crate::engine::FeatureSet {
                elements: f.clone(),
            })
            .collect();
        if goal {
            Request::Goal {
                target: World::object_iri(env.target),
                action: None,
                at: Some(World::node_iri(env.at)),
                objects,
                features,
            }
        } else {
            Request::Observe {
                at: Some(World::node_iri(env.at)),
                objects,
                features,
            }
        }
    };
    let mut timed = |session: &mut Session<'_>, r: &Request| -> Result<Response, String> {
        let t = Instant::now();
        let resp = session.handle(r).map_err(|e| e.to_string())?;
        latencies.push(t.elapsed().as_secs_f64() * 1e3);
        Ok(resp)
    };
    let p = env.perceive();
    if std::env::var_os("WASN_SIM_TRACE").is_some() {
        let recorded = world.furniture[world.objects[env.target].furniture].node;
        eprintln!(
            "episode: target object{} recorded at node{recorded}, start node{}",
            env.target, env.at
        );
    }
    let mut resp = timed(session, &percept_request(env, &p, true))?;
    let result = loop {
        match resp.status {
            Status::GoalReached => {
                if std::env::var_os("WASN_SIM_TRACE").is_some() {
                    eprintln!("  declared: in view = {}", env.target_in_view());
                }
                break declare(env, Vec::new());
            }
            Status::GaveUp => break finish(env, End::GaveUp, Vec::new()),
            _ => {}
        }
        if env.exhausted() {
            break finish(env, End::Budget, Vec::new());
        }
        let rec = resp
            .step
            .as_ref()
            .and_then(|s| s.recommendation.clone())
            .ok_or("searching without a recommendation")?;
        let action = rec.action.as_str().rsplit('#').next().unwrap_or("");
        let target = rec.target.as_str();
        if std::env::var_os("WASN_SIM_TRACE").is_some() {
            eprintln!(
                "  at node{} target object{} (truly at node{}{}): {action}({})",
                env.at,
                env.target,
                env.true_node(env.target),
                env.true_occluder(env.target)
                    .map_or(String::new(), |o| format!(" behind object{o}")),
                crate::vocab::short(target)
            );
        }
        // Acting on a spurious detection: going to it or looking around it,
        // not checking it (which is what a dummy node asks for).
        if let Some(o) = index_of(target, "object") {
            if action != "recognizeObject" && env.spurious_seen.contains(&o) && !env.visible(o) {
                env.acted_on_spurious = true;
            }
        }
        match action {
            "goto" => {
                let node = index_of(target, "node")
                    .or_else(|| index_of(target, "room").map(|r| world.rooms[r][0]))
                    .or_else(|| index_of(target, "furniture").map(|f| world.furniture[f].node))
                    .or_else(|| {
                        index_of(target, "object")
                            .map(|o| world.furniture[world.objects[o].furniture].node)
                    })
                    .unwrap_or(env.at);
                env.goto(node);
            }
            "lookAround" => match index_of(target, "object") {
                Some(o) => env.look_around(o),
                None => {
                    // Around furniture or a place: look at everything there.
                    env.steps += 1;
                    env.epistemic += 1;
                    env.cost += 1.0;
                }
            },
            _ => env.recognize(),
        }
        let p = env.perceive();
        resp = timed(session, &percept_request(env, &p, false))?;
    };
    let success = result.end == End::Success;
    timed(session, &Request::Outcome { success })?;
    Ok(EpisodeResult {
        latencies_ms: latencies,
        ..result
    })
}

/// One cell of the grid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Cell {
    /// Rooms in the world.
    pub rooms: usize,
    /// Move probability.
    pub p_move: f64,
    /// False-positive probability.
    pub p_fp: f64,
}

/// The aggregate of one agent in one cell.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    /// The cell.
    pub cell: Cell,
    /// The agent.
    pub agent: &'static str,
    /// Episodes.
    pub episodes: usize,
    /// Success rate.
    pub success: f64,
    /// Wilson 95 % interval, low end.
    pub success_low: f64,
    /// Wilson 95 % interval, high end.
    pub success_high: f64,
    /// Mean cost.
    pub cost: f64,
    /// Mean cost over the oracle's mean cost in the same cell.
    pub cost_ratio: f64,
    /// Mean epistemic actions.
    pub epistemic: f64,
    /// Failures in which the agent acted on a spurious detection.
    pub fp_failures: usize,
    /// Decision latency p50, milliseconds (engine agents).
    pub latency_p50_ms: f64,
    /// Decision latency p99, milliseconds.
    pub latency_p99_ms: f64,
    /// Success per episode index (the learning curve).
    pub curve: Vec<bool>,
}

/// The Wilson score interval at 95 %.
#[must_use]
pub fn wilson(successes: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.96f64;
    let n = n as f64;
    let p = successes as f64 / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// Every agent's episodes on one cell: `episodes` episodes on one world,
/// the same episodes (seeds) for every agent.
///
/// # Errors
/// Store or session failures.
pub fn run_agents(
    cell: Cell,
    episodes: usize,
    seed: u64,
    dynamics: Dynamics,
) -> Result<HashMap<AgentKind, Vec<EpisodeResult>>, String> {
    let world = World::generate(WorldParams::rooms(cell.rooms, seed));
    let ttl = world.to_turtle();
    let dynamics = Dynamics {
        p_move: cell.p_move,
        p_fp: cell.p_fp,
        ..dynamics
    };
    let recorded: Vec<usize> = world.objects.iter().map(|o| o.furniture).collect();
    let mut results: HashMap<AgentKind, Vec<EpisodeResult>> = HashMap::new();
    let err = |e: crate::store::StoreError| e.to_string();
    for kind in AgentKind::ALL {
        let store = Store::in_memory().map_err(err)?;
        store.load_turtle("world.ttl", &ttl).map_err(err)?;
        let config = Config {
            dummies: kind != AgentKind::NoDummy,
            ..Config::default()
        };
        let engine = Engine::new(&store, config).map_err(|e| e.to_string())?;
        // Only the learning agent keeps what it learns.
        let learns = kind == AgentKind::Learning;
        let mut session = Session::new(engine, learns).map_err(|e| e.to_string())?;
        // Every agent meets the same episodes (same seeds); the learning
        // agent alone keeps its weights from one episode to the next.
        let list = results.entry(kind).or_default();
        for e in 0..episodes {
            let episode_seed = seed.wrapping_mul(1_000_003).wrapping_add(e as u64);
            let mut env = Env::new(&world, &recorded, dynamics, episode_seed);
            let r = match kind {
                AgentKind::Static => run_static(&mut env),
                AgentKind::Sweep => {
                    // The sweep is the success ceiling: no step budget.
                    env.dynamics.budget = usize::MAX;
                    run_sweep(&mut env)
                }
                AgentKind::Oracle => run_oracle(&mut env),
                _ => run_engine(&mut session, &mut env)?,
            };
            list.push(r);
        }
    }
    Ok(results)
}

/// Runs every agent on one cell and summarises.
///
/// # Errors
/// Store or session failures.
pub fn run_cell(
    cell: Cell,
    episodes: usize,
    seed: u64,
    dynamics: Dynamics,
) -> Result<Vec<Summary>, String> {
    let results = run_agents(cell, episodes, seed, dynamics)?;
    let oracle_cost = mean(results[&AgentKind::Oracle].iter().map(|r| r.cost));
    Ok(AgentKind::ALL
        .iter()
        .map(|kind| {
            let rs = &results[kind];
            let wins = rs.iter().filter(|r| r.end == End::Success).count();
            let (lo, hi) = wilson(wins, rs.len());
            let cost = mean(rs.iter().map(|r| r.cost));
            let mut lat: Vec<f64> = rs
                .iter()
                .flat_map(|r| r.latencies_ms.iter().copied())
                .collect();
            Summary {
                cell,
                agent: kind.name(),
                episodes: rs.len(),
                success: wins as f64 / rs.len().max(1) as f64,
                success_low: lo,
                success_high: hi,
                cost,
                cost_ratio: if oracle_cost > 0.0 {
                    cost / oracle_cost
                } else {
                    0.0
                },
                epistemic: mean(rs.iter().map(|r| r.epistemic as f64)),
                fp_failures: rs
                    .iter()
                    .filter(|r| r.end != End::Success && r.acted_on_spurious)
                    .count(),
                latency_p50_ms: percentile(&mut lat, 0.5),
                latency_p99_ms: percentile(&mut lat, 0.99),
                curve: rs.iter().map(|r| r.end == End::Success).collect(),
            }
        })
        .collect())
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { 0.0 } else { s / n as f64 }
}
