//! How people move things, at any world size: the true places of the
//! objects with an index of what is on each piece of furniture and what is
//! hidden behind each object, so that a move costs what is on its
//! destination, not a scan of every object (a 1e6-quad world has 5e4
//! objects; scans made each independent episode's set-up quadratic).
//!
//! Invariant: the same draws in the same order as the scans they replace
//! (the ids in increasing order), so a seed gives the same episodes.

use super::env::{Dynamics, Place, recorded};
use super::world::World;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeSet;

/// The objects' true places, indexed.
#[derive(Debug, Clone)]
pub(super) struct Drift<'w> {
    world: &'w World,
    truth: Vec<Place>,
    /// The objects on each piece of furniture.
    on: Vec<BTreeSet<usize>>,
    /// The objects hidden behind each object.
    hidden_behind: Vec<Vec<usize>>,
    /// The furniture of each room, in increasing id.
    by_room: Vec<Vec<usize>>,
}

impl<'w> Drift<'w> {
    /// Every object where the knowledge base records it.
    pub(super) fn new(world: &'w World) -> Self {
        let truth = recorded(world);
        let mut on = vec![BTreeSet::new(); world.furniture.len()];
        for (o, p) in truth.iter().enumerate() {
            on[p.furniture].insert(o);
        }
        let mut by_room = vec![Vec::new(); world.rooms.len()];
        for (f, furniture) in world.furniture.iter().enumerate() {
            by_room[furniture.room].push(f);
        }
        Self {
            world,
            hidden_behind: vec![Vec::new(); truth.len()],
            truth,
            on,
            by_room,
        }
    }

    /// The true places.
    pub(super) fn truth(&self) -> &[Place] {
        &self.truth
    }

    /// Puts object `o` on furniture `to`, hidden behind a visible neighbour
    /// there with probability `behind`; whatever was hidden behind `o`
    /// comes into view (its occluder left).
    pub(super) fn place(&mut self, o: usize, to: usize, behind: f64, rng: &mut ChaCha8Rng) {
        for p in std::mem::take(&mut self.hidden_behind[o]) {
            self.truth[p].behind = None;
        }
        let neighbours: Vec<usize> = self.on[to]
            .iter()
            .copied()
            .filter(|&x| x != o && self.truth[x].behind.is_none())
            .collect();
        let hidden = !neighbours.is_empty() && rng.random_bool(behind);
        let occluder = hidden.then(|| neighbours[rng.random_range(0..neighbours.len())]);
        let old = self.truth[o];
        self.on[old.furniture].remove(&o);
        self.on[to].insert(o);
        if let Some(q) = old.behind {
            self.hidden_behind[q].retain(|&x| x != o);
        }
        if let Some(q) = occluder {
            self.hidden_behind[q].push(o);
        }
        self.truth[o] = Place {
            furniture: to,
            behind: occluder,
        };
    }

    /// Where a moved object goes from furniture `here`: other furniture of
    /// the same room with probability `move_same_room`, else furniture of
    /// another room, uniformly.
    pub(super) fn moved_furniture(&self, here: usize, d: Dynamics, rng: &mut ChaCha8Rng) -> usize {
        let room = &self.by_room[self.world.furniture[here].room];
        let same = rng.random_bool(d.move_same_room);
        if same {
            let others: Vec<usize> = room.iter().copied().filter(|&f| f != here).collect();
            if others.is_empty() {
                return here;
            }
            return others[rng.random_range(0..others.len())];
        }
        let count = self.world.furniture.len() - room.len();
        if count == 0 {
            return here;
        }
        // The k-th piece of furniture outside the room, in id order.
        let mut k = rng.random_range(0..count);
        for &r in room {
            if r <= k {
                k += 1;
            } else {
                break;
            }
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::super::env::EpisodeSpec;
    use super::super::world::WorldParams;
    use super::*;
    use rand::SeedableRng;

    /// The scan [`Drift::place`] replaced, kept as the reference.
    fn place(truth: &mut [Place], o: usize, to: usize, behind: f64, rng: &mut ChaCha8Rng) {
        for p in truth.iter_mut() {
            if p.behind == Some(o) {
                p.behind = None;
            }
        }
        let neighbours: Vec<usize> = (0..truth.len())
            .filter(|&x| x != o && truth[x].furniture == to && truth[x].behind.is_none())
            .collect();
        let hidden = !neighbours.is_empty() && rng.random_bool(behind);
        truth[o] = Place {
            furniture: to,
            behind: hidden.then(|| neighbours[rng.random_range(0..neighbours.len())]),
        };
    }

    /// The scans the index replaced, kept as the reference.
    fn scanned(world: &World, d: Dynamics, seed: u64) -> Vec<Place> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let _target = rng.random_range(0..world.objects.len());
        let mut truth = recorded(world);
        for o in 0..world.objects.len() {
            if rng.random_bool(d.p_move) {
                let here = truth[o].furniture;
                let room = world.furniture[here].room;
                let same = rng.random_bool(d.move_same_room);
                let candidates: Vec<usize> = (0..world.furniture.len())
                    .filter(|&f| f != here && (world.furniture[f].room == room) == same)
                    .collect();
                let to = if candidates.is_empty() {
                    here
                } else {
                    candidates[rng.random_range(0..candidates.len())]
                };
                place(&mut truth, o, to, d.move_behind, &mut rng);
            }
        }
        truth
    }

    #[test]
    fn the_index_moves_things_as_the_scans_did() {
        let d = Dynamics {
            p_move: 0.6,
            move_behind: 0.5,
            ..Dynamics::default()
        };
        for (rooms, seed) in [(3, 1), (8, 2), (40, 3)] {
            let world = World::generate(WorldParams::rooms(rooms, seed));
            for s in 0..20 {
                let spec = EpisodeSpec::independent(&world, d, s);
                assert_eq!(spec.truth, scanned(&world, d, s), "{rooms} rooms, seed {s}");
            }
        }
    }
}
