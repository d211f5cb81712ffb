//! SIM grounding (eq. 7): how well an input feature set matches a model's.
//!
//! Architecture invariant: pure functions, no RDF and no IO.

use std::collections::BTreeSet;

/// eq. (7): `SIM(F_i, F_m) = 2·N_m / (N_i + N_m)`, with `N_i` the number of
/// distinct input elements and `N_m` the number of them found in the model.
///
/// Since `N_m ≤ N_i`, SIM is in \[0,1\] and equals 1 exactly when every input
/// element is in the model. An empty input matches nothing (0).
///
/// # Example
/// ```
/// use wasn::algo::matching::sim;
/// let model = ["white", "carton", "liquid", "cold"];
/// assert_eq!(sim(&["white", "carton"], &model), 1.0);
/// assert!((sim(&["white", "red", "box"], &model) - 0.5).abs() < 1e-12); // 2·1/(3+1)
/// assert_eq!(sim::<&str>(&[], &model), 0.0);
/// ```
#[must_use]
pub fn sim<S: AsRef<str>>(input: &[S], model: &[S]) -> f64 {
    let input: BTreeSet<&str> = input.iter().map(AsRef::as_ref).collect();
    let model: BTreeSet<&str> = model.iter().map(AsRef::as_ref).collect();
    let ni = input.len();
    if ni == 0 {
        return 0.0;
    }
    let nm = input.intersection(&model).count();
    (2 * nm) as f64 / (ni + nm) as f64
}

/// Dice overlap `2·N_m / (N_i + |F_m|)`: breaks ties between models that
/// eq. (7) scores alike, preferring the model with fewer unmatched elements.
#[must_use]
pub fn dice<S: AsRef<str>>(input: &[S], model: &[S]) -> f64 {
    let input: BTreeSet<&str> = input.iter().map(AsRef::as_ref).collect();
    let model: BTreeSet<&str> = model.iter().map(AsRef::as_ref).collect();
    if input.is_empty() && model.is_empty() {
        return 0.0;
    }
    let nm = input.intersection(&model).count();
    (2 * nm) as f64 / (input.len() + model.len()) as f64
}

/// The best match of `input` among model feature sets of candidates:
/// `(candidate index, SIM)` with the highest SIM, then the highest Dice,
/// then the first candidate. `None` when no candidate reaches `threshold`.
#[must_use]
pub fn best_match<S: AsRef<str>>(
    input: &[S],
    candidates: &[Vec<Vec<S>>],
    threshold: f64,
) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64, f64)> = None;
    for (i, models) in candidates.iter().enumerate() {
        for model in models {
            let s = sim(input, model);
            let d = dice(input, model);
            if s >= threshold && best.is_none_or(|(_, bs, bd)| s > bs || (s == bs && d > bd)) {
                best = Some((i, s, d));
            }
        }
    }
    best.map(|(i, s, _)| (i, s))
}
