use super::super::fixture::{self, iri};
use crate::vocab::{omrkf, wasn};
use oxigraph::model::{NamedNode, Term};

/// The places the store's sightings put `x` at, with their weights,
/// strongest first.
fn sightings(store: &crate::store::Store, x: &str) -> Vec<(String, f64)> {
    let of = wasn::SIGHTING_OF.into_owned();
    let mut places = Vec::new();
    for q in store
        .default_graph_quads(None, Some(&of), Some(&iri(x).into()))
        .expect("read")
    {
        let quads = store
            .default_graph_quads(Some(&q.subject), None, None)
            .expect("read");
        let object = |p: oxigraph::model::NamedNodeRef<'_>| {
            quads
                .iter()
                .find(|q| q.predicate == p)
                .map(|q| q.object.clone())
                .expect("a sighting's place and weight")
        };
        let Term::NamedNode(place) = object(wasn::SEEN_AT) else {
            panic!("a place");
        };
        let Term::Literal(w) = object(wasn::WEIGHT) else {
            panic!("a weight");
        };
        // What the sighting reifies is where it puts the individual.
        let reified = Term::Triple(Box::new(oxigraph::model::Triple::new(
            iri(x),
            wasn::SEEN_AT,
            place.clone(),
        )));
        assert_eq!(object(oxigraph::model::vocab::rdf::REIFIES), reified);
        let local = place.as_str().trim_start_matches(fixture::NS).to_owned();
        places.push((local, w.value().parse::<f64>().expect("a number")));
    }
    places.sort_by(|a, b| b.1.total_cmp(&a.1));
    places
}

/// The places of [`sightings`], strongest first.
fn sighted(store: &crate::store::Store, x: &str) -> Vec<String> {
    sightings(store, x).into_iter().map(|(p, _)| p).collect()
}

/// Episode `n`, for Mug_1: the robot starts at Spot_1 and stands at each
/// of `path` in turn, recognising `seen` at the last; its outcome (a
/// failure) is written.
fn walk(store: &crate::store::Store, path: &[&str], seen: &str, n: usize) {
    let mut engine = fixture::engine(store, |_| {});
    let episode = format!("urn:wasn:episode:test{n}");
    let (mut ep, _) = fixture::start_named(&mut engine, &episode, "Mug_1", "Spot_1", &[]);
    for (i, at) in path.iter().enumerate() {
        let objects: &[&str] = if i + 1 == path.len() && !seen.is_empty() {
            &[seen]
        } else {
            &[]
        };
        let here = fixture::observation(at, objects);
        engine.observe(&mut ep, &here, "t1", None).expect("valid");
    }
    let time = format!("2026-01-{n:02}T00:00:00Z");
    engine
        .outcome(&mut ep, false, &time, Some("{}"))
        .expect("written");
}

/// An episode for Mug_1 in which the robot, at `at`, recognises `seen`;
/// its outcome is written.
fn glimpse(store: &crate::store::Store, at: &str, seen: &str, n: usize) {
    walk(store, &[at], seen, n);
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
    // Spot_4: eq. (12) with η = 0.6, t = 1 where it is seen and t = 0 at
    // its other sighting.
    glimpse(&store, "Spot_2", "Tin_6", 1);
    let close = |got: Vec<(String, f64)>, want: &[(&str, f64)]| {
        assert_eq!(got.len(), want.len(), "{got:?}");
        for ((p, w), (q, v)) in got.iter().zip(want) {
            assert!(p == q && (w - v).abs() < 1e-9, "{got:?} against {want:?}");
        }
    };
    close(sightings(&store, "Tin_6"), &[("Spot_2", 0.6)]);
    glimpse(&store, "Spot_4", "Tin_6", 2);
    close(
        sightings(&store, "Tin_6"),
        &[("Spot_4", 0.6), ("Spot_2", 0.24)],
    );
    // Seen where the wASN records it: no sighting there (its record
    // learns), and the others fade.
    glimpse(&store, "Spot_6", "Tin_6", 3);
    close(
        sightings(&store, "Tin_6"),
        &[("Spot_4", 0.24), ("Spot_2", 0.096)],
    );
    glimpse(&store, "Spot_2", "Tin_6", 4);
    assert_eq!(sighted(&store, "Tin_6"), ["Spot_2", "Spot_4"]);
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

#[test]
fn a_sighting_fades_with_each_search_that_does_not_show_it_and_is_forgotten() {
    let store = fixture::store();
    glimpse(&store, "Spot_3", "Tin_6", 1);
    // Spot_3 searched (the robot stood there and left) without Tin_6:
    // t = 0 with A = 0.5, a weight × 0.7 each time.
    walk(&store, &["Spot_3", "Spot_2"], "", 2);
    let w = sightings(&store, "Tin_6");
    assert_eq!(w.len(), 1, "{w:?}");
    assert!((w[0].1 - 0.42).abs() < 1e-9, "{w:?}");
    // A place passed by without a stop there is no evidence: Spot_2 is
    // searched, Spot_3 is not.
    walk(&store, &["Spot_2"], "", 3);
    assert!((sightings(&store, "Tin_6")[0].1 - 0.42).abs() < 1e-9);
    for n in 4..20 {
        walk(&store, &["Spot_3", "Spot_2"], "", n);
    }
    assert!(sightings(&store, "Tin_6").is_empty());
}

#[test]
fn an_individual_keeps_a_few_sightings_however_often_it_moves() {
    let store = fixture::store();
    let spots = ["Spot_1", "Spot_2", "Spot_3", "Spot_4", "Spot_5"];
    for n in 1..=20 {
        glimpse(&store, spots[n % spots.len()], "Tin_6", n);
        let s = sightings(&store, "Tin_6");
        assert!(s.len() <= 4, "{s:?}");
        assert_eq!(s[0].0, spots[n % spots.len()], "the last wins: {s:?}");
    }
}

/// The first goto of a search for `goal` from Spot_1 that never perceives
/// anything, and whether the coverage search chose it.
fn first_goto(store: &crate::store::Store, goal: &str) -> Option<(String, bool)> {
    let mut engine = fixture::engine(store, |_| {});
    let (mut ep, mut step) = fixture::start(&mut engine, goal, "Spot_1", &[]);
    for _ in 0..10 {
        let rec = step.recommendation.clone()?;
        if rec.action == omrkf::GOTO {
            let local = rec
                .target
                .as_str()
                .trim_start_matches(fixture::NS)
                .to_owned();
            let covering = step
                .explanation
                .reason
                .starts_with("the wASN's leads are spent");
            return Some((local, covering));
        }
        step = engine
            .observe(&mut ep, &fixture::observation("Spot_1", &[]), "t", None)
            .expect("valid");
    }
    None
}

/// Episode `n`: `goal` found at `at` (seen there twice: a sighting the
/// wASN does not predict is checked), and the success written.
fn found(store: &crate::store::Store, goal: &str, at: &str, n: usize) {
    let mut engine = fixture::engine(store, |_| {});
    let episode = format!("urn:wasn:episode:found{n}");
    let (mut ep, _) = fixture::start_named(&mut engine, &episode, goal, "Spot_1", &[]);
    let mut status = super::super::Status::Searching;
    for _ in 0..3 {
        let step = engine
            .observe(&mut ep, &fixture::observation(at, &[goal]), "t1", None)
            .expect("valid");
        status = step.status;
        if status != super::super::Status::Searching {
            break;
        }
    }
    assert_eq!(status, super::super::Status::GoalReached);
    let time = format!("2026-02-{n:02}T00:00:00Z");
    engine
        .outcome(&mut ep, true, &time, Some("{}"))
        .expect("written");
}

#[test]
fn where_things_of_a_class_are_found_leads_the_search_for_a_new_one() {
    let store = fixture::store();
    store
        .update(
            "PREFIX t: <http://example.org/t#> PREFIX omrkf: <https://w3id.org/wasn/omrkf#>
             INSERT DATA { t:Tin rdfs:subClassOf omrkf:PhysicalObject .
               t:Tin_2 a t:Tin . t:Tin_3 a t:Tin . t:Tin_9 a t:Tin , omrkf:PhysicalObject .
               t:Mug_9 a omrkf:PhysicalObject . }",
        )
        .expect("valid update");
    // A new tin, recorded nowhere: the search covers the nearest place
    // first.
    assert_eq!(first_goto(&store, "Tin_9"), Some(("Spot_2".into(), true)));
    // Tins turn up at Spot_5, twice: a habit of the class, weighted by
    // eq. (12) with η = 0.2, queryable as a reified statement.
    found(&store, "Tin_2", "Spot_5", 1);
    found(&store, "Tin_3", "Spot_5", 2);
    let rows = store
        .query(
            "SELECT ?c ?p ?w WHERE { ?h a wasn:Habit ; wasn:habitOf ?c ; wasn:foundAt ?p ;
               wasn:weight ?w ; rdf:reifies <<( ?c wasn:foundAt ?p )>> }",
            false,
        )
        .expect("a query");
    let oxigraph::sparql::QueryResults::Solutions(rows) = rows else {
        panic!("solutions");
    };
    let rows: Vec<_> = rows.map(|r| r.expect("a row")).collect();
    assert_eq!(rows.len(), 1, "{rows:?}");
    assert_eq!(rows[0].get("c"), Some(&Term::from(iri("Tin"))));
    assert_eq!(rows[0].get("p"), Some(&Term::from(iri("Spot_5"))));
    let Some(Term::Literal(w)) = rows[0].get("w") else {
        panic!("a weight");
    };
    assert!((w.value().parse::<f64>().expect("a number") - 0.36).abs() < 1e-9);
    // The new tin's search now goes where tins are found first.
    assert_eq!(first_goto(&store, "Tin_9"), Some(("Spot_5".into(), true)));
    // A new thing of no class of the KB's: the search is as before.
    assert_eq!(first_goto(&store, "Mug_9"), Some(("Spot_2".into(), true)));
}

#[test]
fn once_the_records_places_are_searched_a_sighting_leads_before_weaker_leads() {
    let store = fixture::store();
    glimpse(&store, "Spot_2", "Tin_6", 1);
    // Its shelf's place first (the wASN's record), and straight after it
    // the place the robot last saw it at: the activation's leads around
    // the record no longer come first.
    let after = gotos(&store);
    let places: Vec<&str> = after.iter().map(|g| g.0.as_str()).collect();
    assert_eq!(
        places.get(..2),
        Some(&["Spot_6", "Spot_2"][..]),
        "{after:?}"
    );
    assert!(after[1].1, "chosen by the coverage search: {after:?}");
}

/// The status after the robot, at `at` in a search for `goal`, first
/// perceives it there.
fn reported_at(
    store: &crate::store::Store,
    goal: &str,
    at: &str,
) -> (super::super::Status, Option<String>) {
    let mut engine = fixture::engine(store, |_| {});
    let (mut ep, _) = fixture::start(&mut engine, goal, "Spot_1", &[]);
    let step = engine
        .observe(&mut ep, &fixture::observation(at, &[goal]), "t1", None)
        .expect("valid");
    let action = step.recommendation.map(|r| {
        r.action
            .as_str()
            .trim_start_matches(omrkf::NAMESPACE)
            .to_owned()
    });
    (step.status, action)
}

#[test]
fn a_report_where_the_record_puts_the_goal_is_checked_once_the_robot_saw_it_elsewhere_since() {
    let store = fixture::store();
    // Where the wASN records it, a report of the goal is what the
    // knowledge predicts: declared at once.
    assert_eq!(
        reported_at(&store, "Tin_6", "Spot_6"),
        (super::super::Status::GoalReached, None)
    );
    // The robot has since seen it at Spot_2, twice (a sighting stronger
    // than the record's weight): a report at Spot_6 may be a recogniser's
    // guess from the record, and is checked first.
    glimpse(&store, "Spot_2", "Tin_6", 1);
    glimpse(&store, "Spot_2", "Tin_6", 2);
    assert_eq!(
        reported_at(&store, "Tin_6", "Spot_6"),
        (
            super::super::Status::Searching,
            Some("recognizeObject".to_owned())
        )
    );
}
