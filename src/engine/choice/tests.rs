use super::super::fixture::{self, iri};
use super::super::{Status, Travel};
use crate::vocab::omrkf;

#[test]
fn direct_travel_goes_where_the_goal_is_recorded() {
    let store = fixture::store();
    let mut engine = fixture::engine(&store, |_| {});
    let (_, step) = fixture::start(&mut engine, "Mug_4", "Spot_1", &[]);
    let rec = step.recommendation.expect("searching");
    assert_eq!(
        (rec.action, rec.target),
        (omrkf::GOTO.into_owned(), iri("Spot_4"))
    );
    // Subgoal by subgoal, the first goto stops on the way.
    let mut engine = fixture::engine(&store, |c| c.travel = Travel::Subgoal);
    let (_, step) = fixture::start(&mut engine, "Mug_4", "Spot_1", &[]);
    let rec = step.recommendation.expect("searching");
    assert_eq!(rec.action, omrkf::GOTO);
    assert_ne!(rec.target, iri("Spot_4"));
}

#[test]
fn another_inputs_check_waits_while_a_look_is_in_view() {
    let store = fixture::store();
    let mut engine = fixture::engine(&store, |_| {});
    let (mut ep, _) = fixture::start(&mut engine, "Mug_1", "Spot_2", &[]);
    // At the goal's place, a tin kept five rooms away is reported: a
    // dummy.
    let seen = fixture::observation("Spot_1", &["Tin_6"]);
    let step = engine.observe(&mut ep, &seen, "t1", None).expect("valid");
    assert_eq!(step.status, Status::Searching);
    let dummy = ep.dummies.last().expect("a dummy").node;
    let next = |action: oxigraph::model::NamedNodeRef<'_>| super::Choice {
        winner: ep.goal_id,
        target_id: ep.goal_id,
        target: iri("Shelf_1"),
        action: action.into_owned(),
        scores: Vec::new(),
        reason: String::new(),
    };
    // It waits for a look where the robot stands, not for a goto away;
    // while the coverage search runs, for a goto too.
    assert!(super::check_later(&ep, dummy, &next(omrkf::LOOK_AROUND)));
    assert!(!super::check_later(&ep, dummy, &next(omrkf::GOTO)));
    let mut covering = ep.clone();
    covering.covering = true;
    assert!(super::check_later(&covering, dummy, &next(omrkf::GOTO)));
    // Here, where the goal is recorded, what it could hide behind is
    // looked around first; the dummy waits, pending.
    let rec = step.recommendation.expect("a look");
    assert_eq!(rec.action, omrkf::LOOK_AROUND.into_owned());
    assert!(
        [iri("Tin_1"), iri("Shelf_1")].contains(&rec.target),
        "{rec:?}"
    );
    assert_eq!(
        ep.dummies.last().map(|d| d.status),
        Some(super::super::DummyStatus::Pending)
    );
    // A sighting of the goal away from its place is checked at once.
    let far = fixture::observation("Spot_3", &["Mug_1"]);
    let (mut ep, _) = fixture::start(&mut engine, "Mug_1", "Spot_1", &[]);
    let step = engine.observe(&mut ep, &far, "t1", None).expect("valid");
    let goal_dummy = ep.dummies.last().expect("a dummy").node;
    assert!(!super::check_later(
        &ep,
        goal_dummy,
        &next(omrkf::LOOK_AROUND)
    ));
    assert_eq!(step.recommendation.map(|r| r.target), Some(iri("Mug_1")));
}

/// Follows the recommendations for `Mug_3`, moved out of the household:
/// the robot never perceives anything. The recommendations until the
/// episode ends, and why it ended.
fn search_for_a_mug_that_is_gone(
    config: impl FnOnce(&mut super::super::Config),
) -> (Vec<(String, String)>, String) {
    let store = fixture::store();
    let mut engine = fixture::engine(&store, config);
    let (mut ep, mut step) = fixture::start(&mut engine, "Mug_3", "Spot_1", &[]);
    let mut at = "Spot_1".to_owned();
    let mut done = Vec::new();
    for _ in 0..60 {
        let Some(rec) = step.recommendation.clone() else {
            return (done, step.explanation.reason);
        };
        let short = |i: &oxigraph::model::NamedNode| {
            i.as_str()
                .rsplit(['#', '/'])
                .next()
                .unwrap_or("")
                .to_owned()
        };
        done.push((short(&rec.action), short(&rec.target)));
        if rec.action == omrkf::GOTO {
            // Everything of the row fixture ends in its room's number.
            let k = rec.target.as_str().rsplit('_').next().expect("numbered");
            at = format!("Spot_{k}");
        }
        let seen = fixture::observation(&at, &[]);
        step = engine.observe(&mut ep, &seen, "t", None).expect("valid");
    }
    panic!("the search never ended");
}

#[test]
fn the_search_gives_up_when_its_best_lead_is_weak() {
    let leads = |below: f64| {
        move |c: &mut super::super::Config| {
            c.search = super::super::Search::Leads;
            c.give_up_below = below;
        }
    };
    let (all_the_way, _) = search_for_a_mug_that_is_gone(leads(0.0));
    let (weak, reason) = search_for_a_mug_that_is_gone(leads(0.3));
    assert!(
        weak.len() < all_the_way.len(),
        "{weak:?} vs {all_the_way:?}"
    );
    assert!(reason.contains("strongest lead"), "{reason}");
}

#[test]
fn the_search_covers_every_place_and_returns_to_none_it_searched() {
    let (done, reason) = search_for_a_mug_that_is_gone(|_| {});
    // A spot is searched once the robot stood there and looked around
    // its shelf: no goto leads back to one.
    let mut looked: Vec<String> = Vec::new();
    let mut visited = vec!["1".to_owned()];
    for (action, target) in &done {
        let k = target.rsplit('_').next().unwrap_or("").to_owned();
        match action.as_str() {
            "goto" => {
                assert!(!looked.contains(&k), "back to searched Spot_{k}: {done:?}");
                visited.push(k);
            }
            "lookAround" if target.starts_with("Shelf") => looked.push(k),
            _ => {}
        }
    }
    looked.sort();
    visited.sort();
    visited.dedup();
    assert_eq!(
        looked,
        ["1", "2", "3", "4", "5", "6"],
        "every shelf: {done:?}"
    );
    assert_eq!(visited.len(), 6, "every spot: {done:?}");
    assert!(reason.contains("every place"), "{reason}");
}

#[test]
fn a_goto_to_a_room_goes_to_a_place_in_it_not_searched_yet() {
    let store = fixture::store();
    let mut engine = fixture::engine(&store, |_| {});
    let (mut ep, _) = fixture::start(&mut engine, "Mug_3", "Spot_1", &[]);
    let zone = engine
        .add_node(&mut ep, &iri("Zone_2"))
        .expect("read")
        .expect("a node");
    let goto = |ep: &super::Episode| super::Choice {
        winner: zone,
        target_id: zone,
        target: ep.bop.node(zone).iri.clone(),
        action: omrkf::GOTO.into_owned(),
        scores: Vec::new(),
        reason: String::new(),
    };
    let c = goto(&ep);
    let to = engine.resolve_goto(&mut ep, c).expect("read");
    assert!(
        matches!(&to, super::super::coverage::Resolved::To(c) if c.target == iri("Spot_2")),
        "the zone's place"
    );
    let spot = ep.bop.id(&iri("Spot_2")).expect("in the BoP");
    ep.exhausted.insert(spot);
    let c = goto(&ep);
    let to = engine.resolve_goto(&mut ep, c).expect("read");
    assert!(
        matches!(to, super::super::coverage::Resolved::Searched(z) if z == zone),
        "every place of the zone is searched"
    );
}

#[test]
fn a_place_counts_as_searched_after_its_looks() {
    // The robot stands where Mug_3 is recorded and never sees it.
    let two_actions = |cap: usize| {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |c| c.looks_per_place = cap);
        let (mut ep, first) = fixture::start(&mut engine, "Mug_3", "Spot_3", &[]);
        let first = first.recommendation.expect("searching");
        let here = fixture::observation("Spot_3", &[]);
        let second = engine.observe(&mut ep, &here, "t", None).expect("valid");
        (first, second.recommendation.expect("searching"))
    };
    let look = omrkf::LOOK_AROUND.into_owned();
    let (first, second) = two_actions(1);
    assert_eq!(
        (first.action, second.action),
        (look.clone(), omrkf::GOTO.into_owned())
    );
    // Without a limit the robot stays for what the first look did not
    // cover: a look around the shelf covers the mug and the tin on it.
    let (first, second) = two_actions(0);
    assert_eq!(first.action, look);
    if first.target == iri("Shelf_3") {
        assert_ne!(second.action, look, "{second:?}");
    } else {
        assert_eq!((second.action, second.target), (look, iri("Shelf_3")));
    }
}

#[test]
fn an_individual_seen_twice_where_it_is_not_recorded_is_inferred_there() {
    let store = fixture::store();
    let mut engine = fixture::engine(&store, |_| {});
    let (mut ep, _) = fixture::start(&mut engine, "Mug_2", "Spot_1", &["Tin_1"]);
    let moved = fixture::observation("Spot_1", &["Tin_1", "Mug_3"]);
    engine.observe(&mut ep, &moved, "t1", None).expect("valid");
    let near = |ep: &super::Episode| {
        ep.inferred
            .iter()
            .filter(|i| i.triple.predicate == omrkf::NEAR)
            .map(|i| i.triple.subject.to_string())
            .collect::<Vec<_>>()
    };
    assert!(near(&ep).is_empty(), "one report may be false");
    engine.observe(&mut ep, &moved, "t2", None).expect("valid");
    // Seen twice away from its shelf: moved here. The tin, where it is
    // recorded, teaches nothing.
    assert_eq!(near(&ep), vec![iri("Mug_3").to_string()]);
}
