//! The incomplete-knowledge household simulator: the true state of a
//! generated world (objects moved, hidden behind others), a recogniser that
//! misses, confuses look-alikes and reports objects recorded nearby, and
//! what each action costs. The executor that decides whether an action can
//! be carried out is `executor.rs`.
//!
//! Architecture invariant: driven by seeded generators only, so the same
//! seed gives the same episode.

use super::executor::{Action, Entity};
use super::world::World;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// What the agents cannot see directly: how the world drifts and how
/// perception fails. Defaults are house-like, see `docs/benchmarks.md`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Dynamics {
    /// Independent episodes: probability that each object was moved since
    /// the knowledge base recorded it. Persistent households: probability
    /// that people move each object between two episodes.
    pub p_move: f64,
    /// Of moves: hidden behind a neighbour at the destination.
    pub move_behind: f64,
    /// Of moves in independent episodes: to other furniture in the same
    /// room (the rest: another room).
    pub move_same_room: f64,
    /// Probability per perception of one spurious detection.
    pub p_fp: f64,
    /// Of spurious detections: an object recorded near the robot's path
    /// (the rest: unknown features).
    pub fp_known: f64,
    /// Probability that a detected object is reported as a look-alike (an
    /// object of its category), the target first when it is one.
    pub p_confuse: f64,
    /// Probability that an object in view is not detected.
    pub miss: f64,
    /// Step budget per episode.
    pub budget: usize,
    /// How the recogniser says what it sees (`detector.rs`).
    pub perception: super::detector::Perception,
}

impl Default for Dynamics {
    fn default() -> Self {
        Self {
            p_move: 0.3,
            move_behind: 0.3,
            move_same_room: 0.6,
            p_fp: 0.2,
            fp_known: 0.7,
            p_confuse: 0.1,
            miss: 0.1,
            budget: 30,
            perception: super::detector::Perception::Identity,
        }
    }
}

/// Where an object truly is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Place {
    /// The furniture it is on.
    pub furniture: usize,
    /// Hidden behind this object (visible after lookAround on it).
    pub behind: Option<usize>,
}

/// The places every object has in the knowledge base as authored.
#[must_use]
pub fn recorded(world: &World) -> Vec<Place> {
    world
        .objects
        .iter()
        .map(|o| Place {
            furniture: o.furniture,
            behind: None,
        })
        .collect()
}

/// One episode before any agent runs: the truth, the target, the start.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeSpec {
    /// Every object's true place.
    pub truth: Vec<Place>,
    /// The target object.
    pub target: usize,
    /// The robot's start node.
    pub start: usize,
    /// The seed of the episode's perception.
    pub seed: u64,
}

impl EpisodeSpec {
    /// An independent episode: every object moved from its recorded place
    /// with probability `p_move`, a random target, a start one to three
    /// rooms before the target's recorded room.
    #[must_use]
    pub fn independent(world: &World, dynamics: Dynamics, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let target = rng.random_range(0..world.objects.len());
        let mut drift = super::drift::Drift::new(world);
        for o in 0..world.objects.len() {
            if rng.random_bool(dynamics.p_move) {
                let here = drift.truth()[o].furniture;
                let to = drift.moved_furniture(here, dynamics, &mut rng);
                drift.place(o, to, dynamics.move_behind, &mut rng);
            }
        }
        let start = start_node(world, target, &mut rng);
        Self {
            truth: drift.truth().to_vec(),
            target,
            start,
            seed: rng.random(),
        }
    }

    /// Whether the target is not where the knowledge base recorded it
    /// (other furniture, or hidden).
    #[must_use]
    pub fn target_moved(&self, world: &World) -> bool {
        let p = self.truth[self.target];
        p.furniture != world.objects[self.target].furniture || p.behind.is_some()
    }
}

/// A start node one to three rooms before the target's recorded room.
pub(super) fn start_node(world: &World, target: usize, rng: &mut ChaCha8Rng) -> usize {
    let room = world.furniture[world.objects[target].furniture].room;
    world.rooms[room.saturating_sub(rng.random_range(1..=3))][0]
}

/// What the robot perceived.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Percept {
    /// Recognised objects (true detections, look-alikes, spurious ones).
    pub objects: Vec<usize>,
    /// Spurious unknown feature sets.
    pub features: Vec<Vec<String>>,
    /// The same, as an object detector says it (with
    /// [`super::detector::Perception::Detections`]; empty otherwise).
    pub detections: Vec<super::detector::Detected>,
}

/// One episode's environment: the truth, the robot, the cost so far.
pub struct Env<'w> {
    pub(super) world: &'w World,
    pub(super) truth: Vec<Place>,
    /// How the world drifts and perception fails in this episode.
    pub dynamics: Dynamics,
    rng: ChaCha8Rng,
    /// The detector's own draws (`detector.rs`).
    detector: ChaCha8Rng,
    /// The robot's node.
    pub at: usize,
    /// The target object.
    pub target: usize,
    /// Whether the target is not where the knowledge base recorded it.
    pub moved: bool,
    /// Cost so far (path length for goto, 1 per look, 0.5 per recognition,
    /// 1 per refused action).
    pub cost: f64,
    /// Actions so far.
    pub steps: usize,
    /// Epistemic actions so far.
    pub epistemic: usize,
    /// Recommendations the executor refused (preconditions not met).
    pub infeasible: usize,
    /// Recommendations carried out that could not help.
    pub pointless: usize,
    /// Objects revealed by lookAround at the current node.
    pub(super) revealed: Vec<usize>,
    /// Objects reported this episode while not truly in view.
    pub lies: Vec<usize>,
    /// Whether the agent acted on a report that was not true.
    pub acted_on_spurious: bool,
    /// Nodes the robot has been at this episode.
    pub(super) path: Vec<usize>,
    /// Furniture looked around this episode.
    pub(super) looked: Vec<usize>,
    /// Nodes at which the robot looked around the room or the node itself.
    pub(super) looked_nodes: Vec<usize>,
    /// (object, furniture) of every true report this episode: what the
    /// robot's senses told it of where things are, for the benchmark's
    /// count of targets it had seen at their present place before.
    pub sighted: Vec<(usize, usize)>,
    /// The last percept, which a refused action leaves standing.
    pub last_percept: Percept,
    /// What was reported at the robot's node since it arrived: where its
    /// camera can point again.
    pub seen_here: Vec<usize>,
    /// Whether the last percept differs from the one before.
    pub(super) fresh: bool,
    /// The last action and its target, for "repeated with no new percept".
    pub(super) last_action: Option<(Action, Option<Entity>)>,
    adjacency: Vec<Vec<usize>>,
    /// Detections per frame a wide-view detector fills ([`Env::with_frame`]).
    frame: usize,
}

impl<'w> Env<'w> {
    /// The environment of one episode.
    #[must_use]
    pub fn new(world: &'w World, spec: &EpisodeSpec, dynamics: Dynamics) -> Self {
        let mut adjacency = vec![Vec::new(); world.nodes.len()];
        for &(a, b, _) in &world.links {
            adjacency[a].push(b);
            adjacency[b].push(a);
        }
        Self {
            world,
            truth: spec.truth.clone(),
            dynamics,
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            detector: ChaCha8Rng::seed_from_u64(spec.seed ^ 0x6465_7465_6374),
            at: spec.start,
            target: spec.target,
            moved: spec.target_moved(world),
            cost: 0.0,
            steps: 0,
            epistemic: 0,
            infeasible: 0,
            pointless: 0,
            revealed: Vec::new(),
            lies: Vec::new(),
            acted_on_spurious: false,
            path: vec![spec.start],
            looked: Vec::new(),
            looked_nodes: Vec::new(),
            sighted: Vec::new(),
            last_percept: Percept::default(),
            seen_here: Vec::new(),
            fresh: true,
            last_action: None,
            adjacency,
            frame: 0,
        }
    }

    /// The same environment with a wide-view detector: with
    /// [`super::detector::Perception::Detections`], each frame of fewer
    /// than `n` detections is filled with the other things truly in the
    /// robot's room (hidden ones aside), then with hallucinations of known
    /// things' looks, as a detector reporting a cluttered scene does. The
    /// fill draws only from the detector's generator.
    #[must_use]
    pub fn with_frame(mut self, n: usize) -> Self {
        self.frame = n;
        self
    }

    /// Fills `p`'s detections to the frame's size; `shown` were detected
    /// already.
    fn fill_frame(&mut self, p: &mut Percept, shown: &[usize]) {
        let room = self.world.nodes[self.at].room;
        let p_confuse = self.dynamics.p_confuse;
        let in_room = (0..self.truth.len()).filter(|&o| {
            let place = self.truth[o];
            self.world.nodes[self.world.furniture[place.furniture].node].room == room
                && place.behind.is_none()
                && !shown.contains(&o)
        });
        let in_room: Vec<usize> = in_room.collect();
        for o in in_room {
            if p.detections.len() >= self.frame {
                return;
            }
            let d = super::detector::of_object(self.world, o, p_confuse, &mut self.detector);
            p.detections.push(d);
        }
        while p.detections.len() < self.frame && !self.truth.is_empty() {
            let x = self.detector.random_range(0..self.truth.len());
            let d = super::detector::spurious(self.world, Some(x), &[], &mut self.detector);
            p.detections.push(d);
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

    /// Whether percept `p` reports the target, as an agent outside the
    /// engine reads it: its identity, or, with detections, a detection
    /// whose best class is the target's with a score at the engine's
    /// default acceptance (a look-alike of the target's class passes).
    #[must_use]
    pub fn reports_target(&self, p: &Percept) -> bool {
        if self.dynamics.perception == super::detector::Perception::Identity {
            return p.objects.contains(&self.target);
        }
        let accept = crate::engine::Config::default().detection_accept;
        let category = self.world.objects[self.target].category;
        p.detections.iter().any(|d| {
            d.hypotheses
                .iter()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .is_some_and(|&(k, score)| k == category && score >= accept)
        })
    }

    /// Whether the target is truly in view now.
    #[must_use]
    pub fn target_in_view(&self) -> bool {
        self.visible(self.target)
    }

    /// Whether object `o` is truly in view now.
    #[must_use]
    pub fn visible(&self, o: usize) -> bool {
        let p = self.truth[o];
        self.world.furniture[p.furniture].node == self.at
            && (p.behind.is_none() || self.revealed.contains(&o))
    }

    /// The true node of an object (the oracle's knowledge).
    #[must_use]
    pub fn true_node(&self, o: usize) -> usize {
        self.world.furniture[self.truth[o].furniture].node
    }

    /// Whether the target is truly in another room than recorded.
    #[must_use]
    pub fn moved_room(&self) -> bool {
        let room = |f: usize| self.world.furniture[f].room;
        room(self.truth[self.target].furniture) != room(self.world.objects[self.target].furniture)
    }

    /// The object `o` is truly hidden behind.
    #[must_use]
    pub fn true_occluder(&self, o: usize) -> Option<usize> {
        self.truth[o].behind
    }

    /// The node the knowledge base as authored puts object `o` at.
    #[must_use]
    pub fn recorded_node(&self, o: usize) -> usize {
        self.world.furniture[self.world.objects[o].furniture].node
    }

    /// Hops from `a` to every node.
    #[must_use]
    pub fn distances(&self, a: usize) -> Vec<usize> {
        let mut seen = vec![usize::MAX; self.adjacency.len()];
        seen[a] = 0;
        let mut q = VecDeque::from([a]);
        while let Some(v) = q.pop_front() {
            for &u in &self.adjacency[v] {
                if seen[u] == usize::MAX {
                    seen[u] = seen[v] + 1;
                    q.push_back(u);
                }
            }
        }
        seen
    }

    /// Hops between two nodes (the node count when unconnected).
    #[must_use]
    pub fn distance(&self, a: usize, b: usize) -> usize {
        match self.distances(a)[b] {
            usize::MAX => self.adjacency.len(),
            d => d,
        }
    }

    /// Whether node `n` is searched: the robot has been there and looked
    /// around every piece of furniture seen from it (or around the node or
    /// its room, which covers them all).
    #[must_use]
    pub fn searched(&self, n: usize) -> bool {
        self.path.contains(&n)
            && (self.looked_nodes.contains(&n)
                || self
                    .world
                    .furniture
                    .iter()
                    .enumerate()
                    .all(|(f, x)| x.node != n || self.looked.contains(&f)))
    }

    /// Moves the robot; cost is the path length.
    pub(super) fn move_to(&mut self, node: usize) {
        self.cost += self.distance(self.at, node) as f64;
        if node != self.at {
            self.revealed.clear();
            self.seen_here.clear();
            self.path.push(node);
        }
        self.at = node;
    }

    /// Reveals what is hidden behind each of `occluders` that is in view.
    pub(super) fn reveal_behind(&mut self, occluders: &[usize]) {
        let seen: Vec<usize> = occluders
            .iter()
            .copied()
            .filter(|&o| self.visible(o))
            .collect();
        for o in seen {
            for x in 0..self.truth.len() {
                if self.truth[x].behind == Some(o) && !self.revealed.contains(&x) {
                    self.revealed.push(x);
                }
            }
        }
    }

    /// The objects truly at the robot's node (hidden or not).
    pub(super) fn objects_here(&self) -> Vec<usize> {
        (0..self.truth.len())
            .filter(|&o| self.true_node(o) == self.at)
            .collect()
    }

    /// What the recogniser reports at the robot's node; also kept as the
    /// last percept.
    pub fn perceive(&mut self) -> Percept {
        let mut p = Percept::default();
        let mut in_view = Vec::new();
        let target_category = self.world.objects[self.target].category;
        for o in 0..self.truth.len() {
            if !self.visible(o) || self.rng.random_bool(self.dynamics.miss) {
                continue;
            }
            let mut seen = o;
            if self.rng.random_bool(self.dynamics.p_confuse) {
                let category = self.world.objects[o].category;
                seen = if category == target_category && o != self.target {
                    self.target
                } else {
                    let alike: Vec<usize> = (0..self.truth.len())
                        .filter(|&x| x != o && self.world.objects[x].category == category)
                        .collect();
                    if alike.is_empty() {
                        o
                    } else {
                        alike[self.rng.random_range(0..alike.len())]
                    }
                };
            }
            if seen == o && !self.sighted.contains(&(o, self.truth[o].furniture)) {
                self.sighted.push((o, self.truth[o].furniture));
            }
            if !p.objects.contains(&seen) {
                p.objects.push(seen);
                in_view.push(o);
            }
        }
        if self.rng.random_bool(self.dynamics.p_fp) {
            self.spurious(&mut p);
        }
        if self.dynamics.perception == super::detector::Perception::Detections {
            // What was truly in view, by class; the rest is spurious.
            let p_confuse = self.dynamics.p_confuse;
            for &o in &in_view {
                let d = super::detector::of_object(self.world, o, p_confuse, &mut self.detector);
                p.detections.push(d);
            }
            for &x in &p.objects[in_view.len()..] {
                let d = super::detector::spurious(self.world, Some(x), &[], &mut self.detector);
                p.detections.push(d);
            }
            for f in &p.features {
                let d = super::detector::spurious(self.world, None, f, &mut self.detector);
                p.detections.push(d);
            }
            if p.detections.len() < self.frame {
                self.fill_frame(&mut p, &in_view);
            }
        }
        for &o in &p.objects {
            if !self.visible(o) && !self.lies.contains(&o) {
                self.lies.push(o);
            }
        }
        self.fresh = p != self.last_percept;
        self.seen_here.extend(p.objects.iter().copied());
        self.last_percept = p.clone();
        p
    }

    /// One spurious detection: an object recorded at a node of the path or
    /// next to the robot's node, or a feature set matching nothing.
    fn spurious(&mut self, p: &mut Percept) {
        if self.rng.random_bool(self.dynamics.fp_known) {
            let mut near = self.path.clone();
            near.extend(self.adjacency[self.at].iter().copied());
            let candidates: Vec<usize> = (0..self.truth.len())
                .filter(|&o| near.contains(&self.recorded_node(o)) && !self.visible(o))
                .filter(|o| !p.objects.contains(o))
                .collect();
            if !candidates.is_empty() {
                p.objects
                    .push(candidates[self.rng.random_range(0..candidates.len())]);
            }
        } else {
            let n = self.rng.random_range(2..=4);
            let f = (0..n)
                .map(|_| format!("f{}", self.rng.random_range(0..100)))
                .collect();
            p.features.push(f);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::workload::world::WorldParams;

    #[test]
    fn what_is_sighted_is_where_a_thing_truly_was_in_view() {
        let world = World::generate(WorldParams::rooms(8, 3));
        let dynamics = Dynamics {
            p_move: 0.5,
            ..Dynamics::default()
        };
        let mut reported = 0;
        for seed in 0..20 {
            let spec = EpisodeSpec::independent(&world, dynamics, seed);
            let mut env = Env::new(&world, &spec, dynamics);
            for node in 0..world.nodes.len() {
                env.at = node;
                let before = env.sighted.len();
                let p = env.perceive();
                for &(o, f) in &env.sighted[before..] {
                    assert_eq!(
                        spec.truth[o].furniture, f,
                        "object {o} sighted off its place"
                    );
                    assert!(
                        env.visible(o) && p.objects.contains(&o),
                        "object {o} not in view"
                    );
                }
                reported += env.sighted.len() - before;
            }
        }
        assert!(reported > 100, "{reported} sightings");
    }
}
