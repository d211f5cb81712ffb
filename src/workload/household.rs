//! Persistent households: one world and a sequence of episodes in which the
//! truth evolves and what moved stays moved. Each object has habits, one to
//! three places it tends to be put (its recorded place among them) with
//! probabilities drawn per object; between two episodes people move each
//! object with probability `p_move`, to a place drawn from its habits.
//!
//! Architecture invariant: the whole sequence is drawn from the seed before
//! any agent runs, so every agent meets the same episodes.

use super::env::{Dynamics, EpisodeSpec, start_node};
use super::world::World;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Where one object tends to be put.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Habits {
    /// (furniture, probability), probabilities summing to 1; the first is
    /// the recorded place.
    pub places: Vec<(usize, f64)>,
}

impl Habits {
    fn draw(&self, rng: &mut ChaCha8Rng) -> usize {
        let mut r: f64 = rng.random();
        for &(f, p) in &self.places {
            if r < p {
                return f;
            }
            r -= p;
        }
        self.places[self.places.len() - 1].0
    }
}

/// Of an object's other habitual places: the share in its recorded room.
const SAME_ROOM: f64 = 0.6;

/// Every object's habits: the recorded place and up to two more, with
/// weights drawn in [0.2, 1) and normalised, so the recorded place is not
/// always the likeliest.
#[must_use]
pub fn habits(world: &World, seed: u64) -> Vec<Habits> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6861_6269_7473);
    world
        .objects
        .iter()
        .map(|o| {
            let home = o.furniture;
            let room = world.furniture[home].room;
            let mut places = vec![home];
            for _ in 1..rng.random_range(1..=3) {
                let same = rng.random_bool(SAME_ROOM);
                let candidates: Vec<usize> = (0..world.furniture.len())
                    .filter(|&f| !places.contains(&f) && (world.furniture[f].room == room) == same)
                    .collect();
                if !candidates.is_empty() {
                    places.push(candidates[rng.random_range(0..candidates.len())]);
                }
            }
            let weights: Vec<f64> = places.iter().map(|_| rng.random_range(0.2..1.0)).collect();
            let total: f64 = weights.iter().sum();
            Habits {
                places: places
                    .into_iter()
                    .zip(weights)
                    .map(|(f, w)| (f, w / total))
                    .collect(),
            }
        })
        .collect()
}

/// The episodes of one household: the truth starts as recorded, and before
/// each episode every object is moved with probability `dynamics.p_move` to
/// a place drawn from its habits (possibly put back where it was, and then
/// perhaps hidden behind a neighbour).
#[must_use]
pub fn sequence(world: &World, dynamics: Dynamics, episodes: usize, seed: u64) -> Vec<EpisodeSpec> {
    let habits = habits(world, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut drift = super::drift::Drift::new(world);
    (0..episodes)
        .map(|_| {
            for (o, h) in habits.iter().enumerate() {
                if rng.random_bool(dynamics.p_move) {
                    let to = h.draw(&mut rng);
                    drift.place(o, to, dynamics.move_behind, &mut rng);
                }
            }
            let target = rng.random_range(0..world.objects.len());
            let start = start_node(world, target, &mut rng);
            EpisodeSpec {
                truth: drift.truth().to_vec(),
                target,
                start,
                seed: rng.random(),
            }
        })
        .collect()
}
