//! What a wASN believes about where the things of a world are, against
//! the truth: the fleet bench's "time to a correct belief after a move".
//! A robot reads its wASN's belief after each of its episodes; a shared
//! wASN is read by whichever robot ran the episode, a robot's own only by
//! that robot, so every wASN's belief is known after every episode of the
//! household's timeline.
//!
//! A belief names the node a thing is seen from, not its furniture: that
//! is where a sighting puts it (`wasn:seenAt` the robot's node), and where
//! the robot must go to find it.

use super::WorkloadError;
use super::env::EpisodeSpec;
use super::world::World;
use crate::model::Weight;
use crate::store::Store;
use crate::vocab::{omrkf, wasn};
use oxigraph::model::vocab::rdf;
use oxigraph::model::{NamedNode, NamedOrBlankNode, Term};
use std::collections::HashMap;

/// A wASN's belief after one episode of the household's timeline.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    /// The episode's place in the timeline (0, 1, …).
    pub episode: usize,
    /// Per object, the node believed (none: no node).
    pub places: Vec<Option<usize>>,
}

/// Where `store` believes each of `world`'s objects is: the node whose
/// records (`omrkf:on` furniture seen from it, `omrkf:near` it; stored or
/// learnt) and sightings (`wasn:seenAt` it) of the object weigh most
/// together, the
/// two summed as the coverage search's prior sums them
/// (docs/algorithm.md, "Coverage"), ties to the lower index. Two reads,
/// whatever the world's size.
///
/// # Errors
/// Storage failures.
pub fn believed(store: &Store, world: &World) -> Result<Vec<Option<usize>>, WorkloadError> {
    let index = |iri: fn(usize) -> String, n: usize| -> HashMap<NamedNode, usize> {
        (0..n)
            .map(|i| (NamedNode::new_unchecked(iri(i)), i))
            .collect()
    };
    let objects = index(World::object_iri, world.objects.len());
    let nodes = index(World::node_iri, world.nodes.len());
    // A record names furniture (`on`) or the node itself (`near`, what the
    // engine infers where it finds a thing), a sighting the node.
    let furniture: HashMap<NamedNode, usize> = world
        .furniture
        .iter()
        .enumerate()
        .map(|(i, f)| (NamedNode::new_unchecked(World::furniture_iri(i)), f.node))
        .collect();
    let weight_p = wasn::WEIGHT.into_owned();
    let weights: HashMap<NamedOrBlankNode, f64> = store
        .default_graph_quads(None, Some(&weight_p), None)?
        .into_iter()
        .filter_map(|q| Some((q.subject, Weight::from_term(&q.object).ok()?.get())))
        .collect();
    let reifies = rdf::REIFIES.into_owned();
    let mut score: Vec<HashMap<usize, f64>> = vec![HashMap::new(); world.objects.len()];
    for q in store.default_graph_quads(None, Some(&reifies), None)? {
        let Term::Triple(t) = &q.object else { continue };
        let places = if t.predicate == omrkf::ON {
            &furniture
        } else if t.predicate == omrkf::NEAR || t.predicate == wasn::SEEN_AT {
            &nodes
        } else {
            continue;
        };
        let (NamedOrBlankNode::NamedNode(x), Term::NamedNode(p)) = (&t.subject, &t.object) else {
            continue;
        };
        let (Some(&o), Some(&f)) = (objects.get(x), places.get(p)) else {
            continue;
        };
        // A reifier without a weight counts as fresh, as the engine reads it.
        let w = weights.get(&q.subject).copied().unwrap_or(1.0);
        *score[o].entry(f).or_insert(0.0) += w;
    }
    Ok(score
        .into_iter()
        .map(|s| {
            s.into_iter()
                .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                .map(|(f, _)| f)
        })
        .collect())
}

/// How quickly a wASN's beliefs followed the things' moves.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Tally {
    /// Moves: an object put on other furniture before an episode.
    pub moves: usize,
    /// Moves the wASN came to believe before the object moved again or
    /// the timeline ended.
    pub noticed: usize,
    /// Over the noticed moves: episodes from the move until the belief
    /// was right (1: right after the episode the move came before).
    pub episodes_to_notice: usize,
}

impl Tally {
    /// The share of moves noticed.
    #[must_use]
    pub fn noticed_share(&self) -> f64 {
        self.noticed as f64 / self.moves.max(1) as f64
    }

    /// Mean episodes to a correct belief, over the noticed moves.
    #[must_use]
    pub fn mean_episodes(&self) -> f64 {
        self.episodes_to_notice as f64 / self.noticed.max(1) as f64
    }

    /// Both tallies together.
    #[must_use]
    pub fn plus(self, other: Self) -> Self {
        Self {
            moves: self.moves + other.moves,
            noticed: self.noticed + other.noticed,
            episodes_to_notice: self.episodes_to_notice + other.episodes_to_notice,
        }
    }
}

/// The node each object is seen from in each episode of `timeline`.
#[must_use]
pub fn true_nodes(world: &World, timeline: &[EpisodeSpec]) -> Vec<Vec<usize>> {
    timeline
        .iter()
        .map(|e| {
            e.truth
                .iter()
                .map(|p| world.furniture[p.furniture].node)
                .collect()
        })
        .collect()
}

/// How one wASN's beliefs (`samples`, any order) followed the moves of
/// the things, `truth[i][o]` the node object `o` is seen from in episode
/// `i`, starting from `recorded` (the node per object as authored): its
/// belief after episode `j` is that of its latest sample at or before
/// `j`, the recorded nodes before the first.
#[must_use]
pub fn tally(recorded: &[usize], truth: &[Vec<usize>], samples: &[Sample]) -> Tally {
    let mut samples: Vec<&Sample> = samples.iter().collect();
    samples.sort_by_key(|s| s.episode);
    let initial: Vec<Option<usize>> = recorded.iter().map(|&n| Some(n)).collect();
    // The belief after each episode.
    let mut after: Vec<&[Option<usize>]> = Vec::with_capacity(truth.len());
    let mut next = samples.iter().peekable();
    let mut current: &[Option<usize>] = &initial;
    for j in 0..truth.len() {
        while let Some(s) = next.next_if(|s| s.episode <= j) {
            current = &s.places;
        }
        after.push(current);
    }
    let mut out = Tally::default();
    for (o, &first) in recorded.iter().enumerate() {
        let at = |i: usize| truth[i].get(o).copied();
        let mut i = 0;
        while i < truth.len() {
            let before = if i == 0 { Some(first) } else { at(i - 1) };
            let now = at(i);
            let end = (i + 1..truth.len())
                .find(|&j| at(j) != now)
                .unwrap_or(truth.len());
            if now != before {
                out.moves += 1;
                if let Some(j) = (i..end).find(|&j| after[j].get(o).copied().flatten() == now) {
                    out.noticed += 1;
                    out.episodes_to_notice += j - i + 1;
                }
            }
            i = end;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(episode: usize, places: &[usize]) -> Sample {
        Sample {
            episode,
            places: places.iter().map(|&f| Some(f)).collect(),
        }
    }

    #[test]
    fn a_move_counts_as_noticed_from_the_first_belief_that_names_its_place() {
        let recorded = [0, 5];
        // Object 0 moves to 1 before episode 1 and to 2 before episode 4;
        // object 1 never moves.
        let timeline: Vec<_> = [0, 1, 1, 1, 2, 2].iter().map(|&f| vec![f, 5]).collect();
        // The wASN learns the first move after episode 2 and never the
        // second.
        let samples = [sample(2, &[1, 5]), sample(0, &[0, 5])];
        let t = tally(&recorded, &timeline, &samples);
        assert_eq!(t.moves, 2);
        assert_eq!(t.noticed, 1);
        assert_eq!(t.episodes_to_notice, 2, "moved before 1, right after 2");
        // A wASN that never learns notices nothing; one sampled right
        // after each move notices both at once.
        assert_eq!(tally(&recorded, &timeline, &[]).noticed, 0);
        let quick = [sample(1, &[1, 5]), sample(4, &[2, 5])];
        let t = tally(&recorded, &timeline, &quick);
        assert_eq!((t.noticed, t.episodes_to_notice), (2, 2));
    }

    #[test]
    fn a_belief_that_comes_after_the_thing_moved_on_does_not_count() {
        let recorded = [0];
        let timeline: Vec<_> = [1, 2].iter().map(|&f| vec![f]).collect();
        // Right about place 1 only once the object is at 2.
        let t = tally(&recorded, &timeline, &[sample(1, &[1])]);
        assert_eq!((t.moves, t.noticed), (2, 0));
    }
}
