//! Knowledge acquisition (Section IV.C): eq. (12) weight updates computed as
//! data. The store applies them in one transaction.
//!
//! Architecture invariant: pure; every weight produced is in \[0,1\].

use crate::model::Weight;

/// eq. (12): `w ← w + η(t − w·A_j)`, clamped into \[0,1\].
///
/// `target` is 1 on success and 0 on failure; `activation` is `A_j`, the
/// output of the edge's input-side node, in \[0,1\].
///
/// # Example
/// ```
/// use wasn::algo::learning::update;
/// use wasn::model::Weight;
/// let w = Weight::new(0.77).unwrap();
/// // success with the input fully active: 0.77 + 0.1·(1 − 0.77) = 0.793
/// assert!((update(w, 1.0, 1.0, 0.1).get() - 0.793).abs() < 1e-12);
/// // failure: 0.77 + 0.1·(0 − 0.77) = 0.693
/// assert!((update(w, 0.0, 1.0, 0.1).get() - 0.693).abs() < 1e-12);
/// ```
#[must_use]
pub fn update(weight: Weight, target: f64, activation: f64, eta: f64) -> Weight {
    let w = weight.get();
    Weight::saturating(w + eta * (target - w * activation))
}
