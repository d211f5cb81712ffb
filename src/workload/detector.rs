//! The simulator's object detector: what the recogniser of `env.rs`
//! reports, said as a detector says it — a class (the object's category)
//! with a score, a second hypothesis, and the object's feature elements —
//! instead of the individual's IRI. A class confusion puts a confusable
//! category first; scores come from a calibrated model in which a wrong
//! class scores lower on average, but not always.
//!
//! Architecture invariant: the detector draws from its own seeded
//! generator, so the identity-level events of an episode (misses,
//! look-alikes, spurious reports) are the same in both perceptions and
//! only how they are said differs.

use super::world::World;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// How the simulated recogniser reports what it sees.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Perception {
    /// The individual's IRI (a recogniser that knows identities).
    #[default]
    Identity,
    /// Classes with scores, and feature elements (an object detector).
    Detections,
}

/// One detection: (category, score) hypotheses, best first, and feature
/// elements.
#[derive(Debug, Clone, PartialEq)]
pub struct Detected {
    /// (category, score), best first.
    pub hypotheses: Vec<(usize, f64)>,
    /// Feature elements.
    pub features: Vec<String>,
}

/// The category a category is confused with: its neighbour in pairs
/// (0 with 1, 2 with 3, …), so confusions are systematic, as a detector's
/// are.
#[must_use]
pub fn confusable(category: usize, categories: usize) -> usize {
    let other = category ^ 1;
    if other < categories { other } else { category }
}

/// About N(0, 1): the sum of three uniforms, centred and scaled.
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let s: f64 = (0..3).map(|_| rng.random::<f64>()).sum();
    (s - 1.5) * 2.0
}

fn clamp(x: f64) -> f64 {
    x.clamp(0.05, 0.99)
}

/// A right class's score: mean 0.8.
fn right(rng: &mut ChaCha8Rng) -> f64 {
    clamp(0.8 + 0.12 * normal(rng))
}

/// A wrong class's (or a hallucination's) score: mean 0.5.
fn wrong(rng: &mut ChaCha8Rng) -> f64 {
    clamp(0.5 + 0.15 * normal(rng))
}

/// The detection of object `o` in view: its category first with a right
/// score, or, with probability `p_confuse`, its confusable category first
/// with a wrong score and its own second.
pub fn of_object(world: &World, o: usize, p_confuse: f64, rng: &mut ChaCha8Rng) -> Detected {
    let categories = world.categories();
    let own = world.objects[o].category;
    let other = confusable(own, categories);
    let hypotheses = if other != own && rng.random_bool(p_confuse) {
        let top = wrong(rng);
        vec![(other, top), (own, (1.0 - top) * rng.random::<f64>())]
    } else {
        let top = right(rng);
        let mut h = vec![(own, top)];
        if other != own {
            h.push((other, (1.0 - top) * rng.random::<f64>()));
        }
        h
    };
    Detected {
        hypotheses,
        features: world.objects[o].features.clone(),
    }
}

/// A spurious detection of a thing that is not there: of a known object's
/// class and look, or of a random class with unknown features; either
/// scores as a wrong class does.
pub fn spurious(
    world: &World,
    known: Option<usize>,
    features: &[String],
    rng: &mut ChaCha8Rng,
) -> Detected {
    let (category, features) = match known {
        Some(o) => (world.objects[o].category, world.objects[o].features.clone()),
        None => (rng.random_range(0..world.categories()), features.to_vec()),
    };
    Detected {
        hypotheses: vec![(category, wrong(rng))],
        features,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::workload::world::WorldParams;
    use rand::SeedableRng;

    #[test]
    fn a_right_class_scores_higher_on_average_but_not_always() {
        let world = World::generate(WorldParams::rooms(6, 1));
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut right_scores, mut wrong_scores) = (Vec::new(), Vec::new());
        for i in 0..4000 {
            let o = i % world.objects.len();
            let d = of_object(&world, o, 0.3, &mut rng);
            let (top, score) = d.hypotheses[0];
            if top == world.objects[o].category {
                right_scores.push(score);
            } else {
                wrong_scores.push(score);
            }
            assert!(d.hypotheses.iter().all(|&(_, s)| (0.0..=1.0).contains(&s)));
            assert_eq!(d.features, world.objects[o].features);
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        assert!(!wrong_scores.is_empty() && !right_scores.is_empty());
        assert!(mean(&right_scores) > mean(&wrong_scores) + 0.2);
        let best_wrong = wrong_scores.iter().copied().fold(0.0, f64::max);
        let worst_right = right_scores.iter().copied().fold(1.0, f64::min);
        assert!(best_wrong > worst_right, "the scores overlap");
        // A confusion rate near the one asked for.
        let rate = wrong_scores.len() as f64 / 4000.0;
        assert!((0.25..0.35).contains(&rate), "{rate}");
    }
}
