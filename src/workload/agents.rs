//! The agents that search a simulated household: a static planner, two
//! sweeps, the oracle, and (in `engine_agent.rs`) the wASN engine through
//! the session protocol. Every agent acts through the executor.

use super::detector::Perception;
use super::env::Env;
use super::executor::{Action, Entity};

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
    /// Actions taken.
    pub steps: usize,
    /// Epistemic actions taken.
    pub epistemic: usize,
    /// Actions the executor refused.
    pub infeasible: usize,
    /// Actions carried out that could not help.
    pub pointless: usize,
    /// Whether the target was not where the knowledge base recorded it.
    pub moved: bool,
    /// Whether the target was in another room than the recorded one.
    pub moved_room: bool,
    /// Whether this agent's robot had, in an earlier episode of the same
    /// home, truly seen the target where it is now (persistent homes).
    pub seen_there_before: bool,
    /// Whether the agent acted on a report that was not true.
    pub acted_on_spurious: bool,
    /// Decision latencies, milliseconds, one per request (engine agents):
    /// the goal first, then each observation, the outcome last.
    pub latencies_ms: Vec<f64>,
    /// Nodes whose neighbours each request read from the store (engine
    /// agents; what makes a cycle slow, `wasn bench cycle`).
    #[serde(skip)]
    pub reads: Vec<usize>,
    /// Milliseconds each request with detections spent checking and
    /// grounding them (engine agents; `Engine::last_frame`).
    #[serde(skip)]
    pub frames_ms: Vec<f64>,
    /// After an agent's last episode (engine agents): the quads of its
    /// knowledge base (the default graph, episode graphs aside), authored
    /// and now.
    #[serde(skip)]
    pub knowledge_quads: Option<(usize, usize)>,
}

/// The result of an episode that ended with `end`.
#[must_use]
pub fn finish(env: &Env<'_>, end: End, latencies_ms: Vec<f64>) -> EpisodeResult {
    EpisodeResult {
        end,
        cost: env.cost,
        steps: env.steps,
        epistemic: env.epistemic,
        infeasible: env.infeasible,
        pointless: env.pointless,
        moved: env.moved,
        moved_room: env.moved_room(),
        seen_there_before: false,
        acted_on_spurious: env.acted_on_spurious,
        latencies_ms,
        reads: Vec::new(),
        frames_ms: Vec::new(),
        knowledge_quads: None,
    }
}

/// The result of declaring the target found now.
#[must_use]
pub fn declare(env: &Env<'_>, latencies: Vec<f64>) -> EpisodeResult {
    let end = if env.target_in_view() {
        End::Success
    } else {
        End::WrongDeclaration
    };
    finish(env, end, latencies)
}

/// The agents compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum AgentKind {
    /// Goes to the recorded place, looks, declares or fails.
    Static,
    /// Visits every node nearest the start first, looking around everything
    /// in view, with no step budget (the success ceiling).
    ExhaustiveSweep,
    /// Visits nodes nearest the target's recorded place first, looking
    /// around every object in view once, within the budget.
    NearestSweep,
    /// A belief over nodes from the knowledge base as authored, the node
    /// of most belief per travel next, a look around each piece of
    /// furniture there, and a Bayes update after the looks.
    Greedy,
    /// The paper's policy without dummy nodes (the 2008 method).
    PaperNoDummy,
    /// The paper's policy with dummy nodes, as published.
    Paper,
    /// The paper's policy keeping what it learns (eq. 12 as published).
    PaperLearning,
    /// The robot policy (the engine's default) without dummy nodes.
    NoDummy,
    /// The robot policy with dummy nodes: the engine's default.
    Dummy,
    /// The default engine keeping what it learns over the episodes of a run.
    Learning,
    /// Knows the true location.
    Oracle,
}

impl AgentKind {
    /// The engine configuration of an engine agent.
    #[must_use]
    pub fn config(self) -> crate::engine::Config {
        use crate::engine::{Config, Policy};
        let paper = matches!(self, Self::PaperNoDummy | Self::Paper | Self::PaperLearning);
        Config {
            policy: if paper { Policy::Paper } else { Policy::Robot },
            dummies: !matches!(self, Self::PaperNoDummy | Self::NoDummy),
            ..Config::default()
        }
    }

    /// Whether the agent keeps what it learns from one episode to the next.
    #[must_use]
    pub fn learns(self) -> bool {
        matches!(self, Self::PaperLearning | Self::Learning)
    }

    /// Every agent, in table order.
    pub const ALL: [Self; 11] = [
        Self::Static,
        Self::ExhaustiveSweep,
        Self::NearestSweep,
        Self::Greedy,
        Self::PaperNoDummy,
        Self::Paper,
        Self::PaperLearning,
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
            Self::ExhaustiveSweep => "exhaustive-sweep",
            Self::NearestSweep => "nearest-sweep",
            Self::Greedy => "greedy-belief",
            Self::PaperNoDummy => "paper-no-dummy",
            Self::Paper => "paper",
            Self::PaperLearning => "paper-learning",
            Self::NoDummy => "no-dummy",
            Self::Dummy => "dummy",
            Self::Learning => "learning",
            Self::Oracle => "oracle",
        }
    }

    /// The agent of a table name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether the agent is the engine (through the session protocol).
    #[must_use]
    pub fn is_engine(self) -> bool {
        matches!(
            self,
            Self::PaperNoDummy
                | Self::Paper
                | Self::PaperLearning
                | Self::NoDummy
                | Self::Dummy
                | Self::Learning
        )
    }
}

/// The classical planner that trusts its KB.
pub fn run_static(env: &mut Env<'_>) -> EpisodeResult {
    let recorded = env.recorded_node(env.target);
    env.execute(Action::Goto, Some(Entity::Node(recorded)));
    let p = env.perceive();
    if env.reports_target(&p) {
        declare(env, Vec::new())
    } else {
        finish(env, End::GaveUp, Vec::new())
    }
}

/// The oracle: straight to the true place, looks behind the occluder.
pub fn run_oracle(env: &mut Env<'_>) -> EpisodeResult {
    let node = env.true_node(env.target);
    if node != env.at {
        env.execute(Action::Goto, Some(Entity::Node(node)));
    }
    if let Some(o) = env.true_occluder(env.target) {
        env.execute(Action::LookAround, Some(Entity::Object(o)));
    }
    declare(env, Vec::new())
}

/// Visits `order`'s nodes in turn; at each, looks around every object
/// reported there once (every piece of furniture, with detections);
/// declares on the first report of the target ([`Env::reports_target`]).
fn sweep(env: &mut Env<'_>, order: Vec<usize>) -> EpisodeResult {
    for n in order {
        if env.exhausted() {
            return finish(env, End::Budget, Vec::new());
        }
        if n != env.at {
            env.execute(Action::Goto, Some(Entity::Node(n)));
        }
        let p = env.perceive();
        if env.reports_target(&p) {
            return declare(env, Vec::new());
        }
        if env.dynamics.perception == Perception::Detections {
            // Classes name no individual to look around: every piece of
            // furniture at the node instead, as the greedy searcher does.
            if let Some(end) = look_at_furniture(env) {
                return end;
            }
            continue;
        }
        let mut looked = Vec::new();
        let mut pending = p.objects;
        while let Some(o) = pending.pop() {
            if looked.contains(&o) {
                continue;
            }
            if env.exhausted() {
                return finish(env, End::Budget, Vec::new());
            }
            looked.push(o);
            env.execute(Action::LookAround, Some(Entity::Object(o)));
            let p = env.perceive();
            if env.reports_target(&p) {
                return declare(env, Vec::new());
            }
            pending.extend(p.objects.into_iter().filter(|x| !looked.contains(x)));
        }
    }
    finish(env, End::GaveUp, Vec::new())
}

/// Looks around each piece of furniture at the robot's node; the episode's
/// end when the target is reported or the budget is spent.
fn look_at_furniture(env: &mut Env<'_>) -> Option<EpisodeResult> {
    let world = env.world();
    let here: Vec<usize> = (0..world.furniture.len())
        .filter(|&f| world.furniture[f].node == env.at)
        .collect();
    for f in here {
        if env.exhausted() {
            return Some(finish(env, End::Budget, Vec::new()));
        }
        env.execute(Action::LookAround, Some(Entity::Furniture(f)));
        let p = env.perceive();
        if env.reports_target(&p) {
            return Some(declare(env, Vec::new()));
        }
    }
    None
}

/// The exhaustive sweep: every node, nearest the start first; no budget.
pub fn run_exhaustive_sweep(env: &mut Env<'_>) -> EpisodeResult {
    env.dynamics.budget = usize::MAX;
    let d = env.distances(env.at);
    let mut order: Vec<usize> = (0..env.world().nodes.len()).collect();
    order.sort_by_key(|&n| (d[n], n));
    sweep(env, order)
}

/// The nearest-first looking sweep: from the target's recorded place
/// outward by path distance, within the budget.
pub fn run_nearest_sweep(env: &mut Env<'_>) -> EpisodeResult {
    let d = env.distances(env.recorded_node(env.target));
    let mut order: Vec<usize> = (0..env.world().nodes.len()).collect();
    order.sort_by_key(|&n| (d[n], n));
    sweep(env, order)
}

/// The greedy searcher's prior: the recorded node, the rest of its room,
/// everything else (each spread evenly).
const GREEDY_PRIOR: (f64, f64, f64) = (0.5, 0.3, 0.2);

/// What is left of a node's belief once it was searched without the
/// target: the recogniser's miss rate.
const GREEDY_MISS: f64 = 0.1;

/// The greedy belief searcher: goes to the node of most belief per travel
/// (belief over 1 + hops), looks around each piece of furniture seen from
/// it, updates the node's belief by Bayes (times the miss rate; the others
/// keep their odds) and declares on the first detection of the target.
pub fn run_greedy(env: &mut Env<'_>) -> EpisodeResult {
    let world = env.world();
    let n = world.nodes.len();
    let recorded = env.recorded_node(env.target);
    let room = world.nodes[recorded].room;
    let in_room = world.rooms[room].len().saturating_sub(1).max(1);
    let rest = n.saturating_sub(world.rooms[room].len()).max(1);
    let (p_node, p_room, p_rest) = GREEDY_PRIOR;
    let mut belief: Vec<f64> = (0..n)
        .map(|x| {
            if x == recorded {
                p_node
            } else if world.nodes[x].room == room {
                p_room / in_room as f64
            } else {
                p_rest / rest as f64
            }
        })
        .collect();
    let mut p = env.perceive();
    loop {
        if env.reports_target(&p) {
            return declare(env, Vec::new());
        }
        if env.exhausted() {
            return finish(env, End::Budget, Vec::new());
        }
        let d = env.distances(env.at);
        let score = |x: usize| belief[x] / (1.0 + d[x] as f64);
        let Some(next) = (0..n).filter(|&x| d[x] != usize::MAX).max_by(|&a, &b| {
            score(a)
                .total_cmp(&score(b))
                .then(d[b].cmp(&d[a]))
                .then(b.cmp(&a))
        }) else {
            return finish(env, End::GaveUp, Vec::new());
        };
        if next != env.at {
            env.execute(Action::Goto, Some(Entity::Node(next)));
            p = env.perceive();
            if env.reports_target(&p) {
                continue;
            }
        }
        if let Some(end) = look_at_furniture(env) {
            return end;
        }
        belief[next] *= GREEDY_MISS;
    }
}
