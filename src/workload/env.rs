//! The incomplete-knowledge household simulator: the true state of a
//! generated world drifts away from the robot's knowledge base (objects
//! moved, hidden behind others), perception misses and lies, and actions
//! cost what they would cost a robot.
//!
//! Architecture invariant: driven by a seeded generator only, so the same
//! seed gives the same episode.

use super::world::World;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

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
    /// How the world drifts and perception fails in this episode.
    pub dynamics: Dynamics,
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
