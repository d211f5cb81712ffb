//! The household of `tests/fixtures/row/kb.ttl` for the engine's unit
//! tests: six rooms in a row, one node each, joined by doors; a shelf near
//! each node and a mug and a tin on each shelf.

use super::{Config, Engine, Episode, Goal, Observation, Step};
use crate::store::Store;
use oxigraph::model::NamedNode;

/// The test namespace.
pub(super) const NS: &str = "http://example.org/t#";

/// `NS` + `local`.
pub(super) fn iri(local: &str) -> NamedNode {
    NamedNode::new_unchecked(format!("{NS}{local}"))
}

/// An in-memory store holding the household.
pub(super) fn store() -> Store {
    let store = Store::in_memory().expect("in-memory store");
    store
        .load_turtle(
            "row/kb.ttl",
            include_str!("../../tests/fixtures/row/kb.ttl"),
        )
        .expect("valid fixture");
    store
}

/// Starts the goal `target` (findObject) with the robot at `at` seeing
/// `objects`.
pub(super) fn start(
    engine: &mut Engine<'_>,
    target: &str,
    at: &str,
    objects: &[&str],
) -> (Episode, Step) {
    start_named(engine, "urn:wasn:episode:test", target, at, objects)
}

/// [`start`], the episode named `episode` (episodes whose outcomes are
/// written to one store need names of their own).
pub(super) fn start_named(
    engine: &mut Engine<'_>,
    episode: &str,
    target: &str,
    at: &str,
    objects: &[&str],
) -> (Episode, Step) {
    let goal = Goal {
        target: iri(target),
        action: None,
    };
    engine
        .start(
            NamedNode::new_unchecked(episode),
            &goal,
            &observation(at, objects),
            "2026-01-01T00:00:00Z",
            None,
        )
        .expect("a valid goal")
}

/// The robot at `at` seeing `objects`.
pub(super) fn observation(at: &str, objects: &[&str]) -> Observation {
    Observation {
        at: Some(iri(at)),
        objects: objects.iter().map(|o| iri(o)).collect(),
        features: Vec::new(),
        detections: Vec::new(),
    }
}

/// An engine over `store` with the default configuration but `config`.
pub(super) fn engine(store: &Store, config: impl FnOnce(&mut Config)) -> Engine<'_> {
    let mut c = Config::default();
    config(&mut c);
    Engine::new(store, c).expect("a valid configuration")
}
