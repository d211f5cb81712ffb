//! The agents that search a simulated household: a static planner, the
//! exhaustive sweep, the wASN engine (through the session protocol only)
//! and the oracle.

use super::WorkloadError;
use super::env::{Env, Percept};
use super::world::World;
use crate::session::{Request, Response, Session, Status};
use std::time::Instant;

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
    /// Engine decision latencies, milliseconds, one per request: the goal
    /// first, then each observation, the outcome last.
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
    iri.strip_prefix(super::world::NAMESPACE)?
        .strip_prefix(prefix)?
        .parse()
        .ok()
}

/// An engine agent's episode through the session API.
///
/// # Errors
/// Session errors (a bug: the simulator only sends known IRIs), or a
/// searching response without a recommendation.
pub fn run_engine(
    session: &mut Session<'_>,
    env: &mut Env<'_>,
) -> Result<EpisodeResult, WorkloadError> {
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
    let mut timed = |session: &mut Session<'_>, r: &Request| -> Result<Response, WorkloadError> {
        let t = Instant::now();
        let resp = session.handle(r)?;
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
            .ok_or(WorkloadError::Protocol(
                "searching without a recommendation",
            ))?;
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
