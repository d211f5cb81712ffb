//! The wASN engine as an agent: each episode goes through
//! `wasn::session::Session` only, as a robot would drive it, and each
//! recommendation through the executor. A refused recommendation is
//! answered with the same percept again.

use super::WorkloadError;
use super::agents::{End, EpisodeResult, declare, finish};
use super::detector::{Detected, Perception};
use super::env::{Env, Percept};
use super::executor::{Action, Directory, Verdict};
use super::world::World;
use crate::session::{DetectionLine, HypothesisLine, Request, Response, Session, Status};
use std::time::{Duration, Instant};

/// The request reporting percept `p` (a goal when `goal`): individuals and
/// feature sets, or detections, as the episode's perception says.
fn percept_request(env: &Env<'_>, p: &Percept, goal: bool) -> Request {
    let (objects, features, detections) = if env.dynamics.perception == Perception::Detections {
        (
            Vec::new(),
            Vec::new(),
            p.detections.iter().map(line).collect(),
        )
    } else {
        let objects = p.objects.iter().map(|&o| World::object_iri(o)).collect();
        let features = p
            .features
            .iter()
            .map(|f| crate::engine::FeatureSet {
                elements: f.clone(),
            })
            .collect();
        (objects, features, Vec::new())
    };
    let at = Some(World::node_iri(env.at));
    if goal {
        Request::Goal {
            target: World::object_iri(env.target),
            action: None,
            at,
            objects,
            features,
            detections,
        }
    } else {
        Request::Observe {
            at,
            objects,
            features,
            detections,
        }
    }
}

/// A detection on the wire: the category's class IRI.
fn line(d: &Detected) -> DetectionLine {
    DetectionLine {
        hypotheses: d
            .hypotheses
            .iter()
            .map(|&(k, score)| HypothesisLine {
                class: World::category_iri(k),
                score,
            })
            .collect(),
        individual: None,
        position: None,
        features: d.features.clone(),
    }
}

/// A session driven through timed requests.
struct Timed<'a, 's> {
    session: &'a mut Session<'s>,
    latencies: Vec<f64>,
    reads: Vec<usize>,
    frames_ms: Vec<f64>,
    /// Whether the session reads ahead between requests (untimed: the
    /// robot is moving then).
    read_ahead: bool,
    /// How long the robot takes to carry out each answer before its next
    /// request; the read-ahead runs within it.
    acting: Duration,
}

impl Timed<'_, '_> {
    fn handle(&mut self, r: &Request) -> Result<Response, WorkloadError> {
        let before = self.session.engine().reads().neighbour_lists;
        let t = Instant::now();
        let resp = self.session.handle(r)?;
        self.latencies.push(t.elapsed().as_secs_f64() * 1e3);
        let after = self.session.engine().reads().neighbour_lists;
        self.reads.push(after.saturating_sub(before));
        let perceives = matches!(r, Request::Goal { .. } | Request::Observe { .. });
        if let Some(f) = self.session.engine().last_frame().filter(|_| perceives) {
            self.frames_ms.push(f.took.as_secs_f64() * 1e3);
        }
        let moving = Instant::now();
        if self.read_ahead {
            self.session.read_ahead();
        }
        if let Some(rest) = self.acting.checked_sub(moving.elapsed()) {
            std::thread::sleep(rest);
        }
        Ok(resp)
    }
}

fn tracing() -> bool {
    std::env::var_os("WASN_SIM_TRACE").is_some()
}

/// Carries out the recommendation of `resp` and returns the next request.
fn act(
    env: &mut Env<'_>,
    directory: &Directory,
    resp: &Response,
) -> Result<Request, WorkloadError> {
    let rec = resp
        .step
        .as_ref()
        .and_then(|s| s.recommendation.as_ref())
        .ok_or(WorkloadError::Protocol(
            "searching without a recommendation",
        ))?;
    let action = Action::from_iri(rec.action.as_ref());
    let target = directory.resolve(rec.target.as_str());
    let verdict = env.execute(action, target);
    if tracing() {
        let why = resp
            .step
            .as_ref()
            .map_or("", |s| s.explanation.reason.as_str());
        eprintln!(
            "  at node{} (target truly at node{}): {}({}) -> {verdict:?}  [{why}]",
            env.at,
            env.true_node(env.target),
            crate::vocab::short(rec.action.as_str()),
            crate::vocab::short(rec.target.as_str()),
        );
    }
    let p = match verdict {
        Verdict::Infeasible(_) => env.last_percept.clone(),
        _ => env.perceive(),
    };
    Ok(percept_request(env, &p, false))
}

/// An engine agent's episode through the session API.
///
/// # Errors
/// Session errors (a bug: the simulator only sends known IRIs), or a
/// searching response without a recommendation.
pub fn run_engine(
    session: &mut Session<'_>,
    directory: &Directory,
    env: &mut Env<'_>,
) -> Result<EpisodeResult, WorkloadError> {
    run_engine_with(session, directory, env, false)
}

/// [`run_engine`], the session reading ahead between requests when
/// `read_ahead` ([`Session::read_ahead`]), as a robot's driver does while
/// the robot moves.
///
/// # Errors
/// As [`run_engine`].
pub fn run_engine_with(
    session: &mut Session<'_>,
    directory: &Directory,
    env: &mut Env<'_>,
    read_ahead: bool,
) -> Result<EpisodeResult, WorkloadError> {
    run_engine_paced(session, directory, env, read_ahead, Duration::ZERO)
}

/// [`run_engine_with`], the robot taking `acting` to carry out each answer
/// (moving, looking) before it sends its next request, as a robot on a
/// shared server does: its requests are spaced, not back to back.
///
/// # Errors
/// As [`run_engine`].
pub fn run_engine_paced(
    session: &mut Session<'_>,
    directory: &Directory,
    env: &mut Env<'_>,
    read_ahead: bool,
    acting: Duration,
) -> Result<EpisodeResult, WorkloadError> {
    let mut timed = Timed {
        session,
        latencies: Vec::new(),
        reads: Vec::new(),
        frames_ms: Vec::new(),
        read_ahead,
        acting,
    };
    if tracing() {
        eprintln!(
            "episode: target object{} recorded at node{}, start node{}",
            env.target,
            env.recorded_node(env.target),
            env.at
        );
    }
    let p = env.perceive();
    let mut resp = timed.handle(&percept_request(env, &p, true))?;
    let result = loop {
        if tracing() && resp.status != Status::Searching {
            let why = resp.step.as_ref().map(|s| s.explanation.reason.as_str());
            eprintln!("  ended: {:?} ({})", resp.status, why.unwrap_or("-"));
            if std::env::var_os("WASN_SIM_TRACE_JSON").is_some() {
                eprintln!("{}", serde_json::to_string(&resp).unwrap_or_default());
            }
        }
        match resp.status {
            Status::GoalReached => break declare(env, Vec::new()),
            Status::GaveUp => break finish(env, End::GaveUp, Vec::new()),
            _ => {}
        }
        if env.exhausted() {
            break finish(env, End::Budget, Vec::new());
        }
        let next = act(env, directory, &resp)?;
        resp = timed.handle(&next)?;
    };
    let success = result.end == End::Success;
    timed.handle(&Request::Outcome { success })?;
    Ok(EpisodeResult {
        latencies_ms: timed.latencies,
        reads: timed.reads,
        frames_ms: timed.frames_ms,
        ..result
    })
}
