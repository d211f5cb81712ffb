use super::super::fixture::{self, iri};
use crate::vocab::{omrkf, wasn};
use oxigraph::model::{NamedNode, Term};

/// The places the store's sightings put `x` at.
fn sightings(store: &crate::store::Store, x: &str) -> Vec<Term> {
    let of = wasn::SIGHTING_OF.into_owned();
    let at = wasn::SEEN_AT.into_owned();
    let mut places = Vec::new();
    for q in store
        .default_graph_quads(None, Some(&of), Some(&iri(x).into()))
        .expect("read")
    {
        for p in store
            .default_graph_quads(Some(&q.subject), Some(&at), None)
            .expect("read")
        {
            places.push(p.object);
        }
    }
    places
}

/// An episode for Mug_1 in which the robot, at `at`, recognises `seen`;
/// its outcome is written.
fn glimpse(store: &crate::store::Store, at: &str, seen: &str, n: usize) {
    let mut engine = fixture::engine(store, |_| {});
    let (mut ep, _) = fixture::start(&mut engine, "Mug_1", "Spot_1", &[]);
    let here = fixture::observation(at, &[seen]);
    engine.observe(&mut ep, &here, "t1", None).expect("valid");
    let time = format!("2026-01-0{n}T00:00:00Z");
    engine
        .outcome(&mut ep, false, &time, Some("{}"))
        .expect("written");
}

/// The gotos of a search for `Tin_6` that never perceives anything,
/// each with whether the coverage search chose it.
fn gotos(store: &crate::store::Store) -> Vec<(String, bool)> {
    let mut engine = fixture::engine(store, |_| {});
    let (mut ep, mut step) = fixture::start(&mut engine, "Tin_6", "Spot_1", &[]);
    let mut at = "Spot_1".to_owned();
    let mut out = Vec::new();
    for _ in 0..40 {
        let Some(rec) = step.recommendation.clone() else {
            break;
        };
        if rec.action == omrkf::GOTO {
            let k = rec.target.as_str().rsplit('_').next().expect("numbered");
            at = format!("Spot_{k}");
            let covering = step
                .explanation
                .reason
                .starts_with("the wASN's leads are spent");
            out.push((at.clone(), covering));
        }
        let seen = fixture::observation(&at, &[]);
        step = engine.observe(&mut ep, &seen, "t", None).expect("valid");
    }
    out
}

/// Checks the bounded place search against the exhaustive one for the
/// goals `goals`, the robot at each of `spots`, with the searched
/// places drawn from `masks` (bit k: the k-th spot searched).
fn bounded_equals_exhaustive(
    store: &crate::store::Store,
    goals: &[NamedNode],
    spots: &[NamedNode],
    masks: impl Iterator<Item = u64> + Clone,
) {
    let mut engine = super::super::Engine::new(store, super::super::Config::default())
        .expect("a valid configuration");
    for goal in goals {
        for at in spots {
            let g = super::super::Goal {
                target: goal.clone(),
                action: None,
            };
            let seen = super::super::Observation {
                at: Some(at.clone()),
                ..Default::default()
            };
            let (mut ep, _) = engine
                .start(
                    NamedNode::new_unchecked("urn:wasn:episode:t"),
                    &g,
                    &seen,
                    "2026-01-01T00:00:00Z",
                    None,
                )
                .expect("a valid goal");
            for mask in masks.clone() {
                ep.exhausted.clear();
                for (k, s) in spots.iter().enumerate() {
                    if mask & (1 << (k % 64)) != 0 && s != at {
                        let id = engine.add_node(&mut ep, s).expect("read").expect("a node");
                        ep.exhausted.insert(id);
                    }
                }
                let prior = engine.goal_prior(&ep).expect("read");
                let here = at.clone();
                let bounded = engine.best_place(&ep, &here, &prior, 0.0).expect("read");
                let hops = engine.place_hops(&here, spots).expect("read");
                let mut all = None;
                for (p, &h) in hops.iter().filter(|(_, h)| **h > 0) {
                    let score = engine.place_score(&ep, p, h, &prior).expect("read");
                    super::keep_best(&mut all, score, h, p);
                }
                assert_eq!(bounded, all, "{goal} from {at}, searched {mask:b}");
            }
        }
    }
}

#[test]
fn the_bounded_place_search_chooses_as_the_exhaustive_one() {
    let store = fixture::store();
    let spots: Vec<NamedNode> = (1..=6).map(|k| iri(&format!("Spot_{k}"))).collect();
    let goals = [iri("Mug_3"), iri("Tin_1"), iri("Mug_6")];
    // Every subset of the row's spots searched.
    bounded_equals_exhaustive(&store, &goals, &spots, 0..64);
}

/// The individuals of `class` in `store`, in IRI order.
fn all_of(store: &crate::store::Store, class: oxigraph::model::NamedNodeRef<'_>) -> Vec<NamedNode> {
    let mut out: Vec<NamedNode> = store
        .default_graph_quads(
            None,
            Some(&oxigraph::model::vocab::rdf::TYPE.into_owned()),
            Some(&class.into_owned().into()),
        )
        .expect("read")
        .into_iter()
        .filter_map(|q| match q.subject {
            oxigraph::model::NamedOrBlankNode::NamedNode(n) => Some(n),
            oxigraph::model::NamedOrBlankNode::BlankNode(_) => None,
        })
        .collect();
    out.sort_by(|a, b| a.as_str().cmp(b.as_str()));
    out
}

/// The same in generated homes (`wasn generate --rooms 8 --seed 2`
/// and `3`: rooms of one to three nodes, second doors), a node
/// searched with probability one half.
#[test]
fn the_bounded_place_search_chooses_as_the_exhaustive_one_in_generated_homes() {
    let homes = [
        include_str!("../../../tests/fixtures/homes/home8-seed2.ttl"),
        include_str!("../../../tests/fixtures/homes/home8-seed3.ttl"),
    ];
    for (seed, ttl) in (1u64..).zip(homes) {
        let store = crate::store::Store::in_memory().expect("in memory");
        store.load_turtle("home.ttl", ttl).expect("valid");
        let spots = all_of(&store, omrkf::TOPOLOGICAL_NODE);
        let objects = all_of(&store, omrkf::PHYSICAL_OBJECT);
        let goals = [0, objects.len() / 2, objects.len() - 1].map(|i| objects[i].clone());
        // A fixed sequence of masks (an LCG), the same every run.
        let masks = (0..12u64).scan(seed, |x, _| {
            *x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            Some(*x >> 11)
        });
        bounded_equals_exhaustive(&store, &goals, &spots, masks);
    }
}

#[test]
fn the_last_sighting_wins_and_leads_the_search_once_the_records_fail() {
    let store = fixture::store();
    let before = gotos(&store);
    // Tin_6 is kept on the last shelf; it is seen at Spot_2, later at
    // Spot_4: one sighting, the last.
    glimpse(&store, "Spot_2", "Tin_6", 1);
    assert_eq!(sightings(&store, "Tin_6"), [Term::from(iri("Spot_2"))]);
    glimpse(&store, "Spot_4", "Tin_6", 2);
    assert_eq!(sightings(&store, "Tin_6"), [Term::from(iri("Spot_4"))]);
    // Seen where the wASN records it, the sighting is dropped.
    glimpse(&store, "Spot_6", "Tin_6", 3);
    assert!(sightings(&store, "Tin_6").is_empty());
    glimpse(&store, "Spot_2", "Tin_6", 4);
    // Searched for: its shelf first; once the leads are spent, the
    // sighting's place before the nearer places.
    let after = gotos(&store);
    assert_eq!(
        after.first().map(|g| g.0.as_str()),
        Some("Spot_6"),
        "{after:?}"
    );
    let first_covered = |v: &[(String, bool)]| v.iter().find(|g| g.1).map(|g| g.0.clone());
    assert_eq!(
        first_covered(&after).as_deref(),
        Some("Spot_2"),
        "{after:?}"
    );
    assert_ne!(
        first_covered(&before).as_deref(),
        Some("Spot_2"),
        "{before:?}"
    );
}
