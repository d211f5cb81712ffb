//! The improvisation engine driven through the session API on the two
//! example environments: recommendations, dummy nodes, learning, write-back,
//! bad input and restarts.

use oxigraph::model::NamedNode;
use serde_json::{Value, json};
use std::path::Path;
use wasn::engine::{Config, Engine, Policy, Travel};
use wasn::engine::{DummyStatus, Via};
use wasn::session::{Response, Session, Status};
use wasn::store::Store;

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

const HOME: &str = "http://example.org/home#";
const OFFICE: &str = "http://example.org/office#";

fn example(name: &str) -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("examples")
            .join(name),
    )
    .expect("example exists")
}

fn store_with(kb: &str) -> Result<Store> {
    let store = Store::in_memory()?;
    store.load_turtle(kb, &example(kb))?;
    Ok(store)
}

/// The paper's method: these scenarios pin the published behaviour.
fn paper() -> Config {
    Config {
        policy: Policy::Paper,
        ..Config::default()
    }
}

fn session(store: &Store) -> Result<Session<'_>> {
    session_with(store, paper())
}

fn session_with(store: &Store, config: Config) -> Result<Session<'_>> {
    let mut tick = 0u32;
    let s = Session::new(Engine::new(store, config)?, true)?.with_clock(move || {
        tick += 1;
        format!("2026-01-01T00:00:{:02}Z", tick % 60)
    });
    Ok(s)
}

fn send(s: &mut Session<'_>, line: &Value) -> Response {
    s.handle_line(&line.to_string())
}

/// The recommendation as (action, target) local names, ("-", "-") for none.
fn rec(r: &Response) -> (String, String) {
    match r.step.as_ref().and_then(|s| s.recommendation.as_ref()) {
        Some(x) => (
            wasn::vocab::short(x.action.as_str())
                .trim_start_matches("omrkf:")
                .to_owned(),
            wasn::vocab::short(x.target.as_str()),
        ),
        None => ("-".into(), "-".into()),
    }
}

/// The explanation of a step (a failure when the response has none).
fn explanation(r: &Response) -> &wasn::engine::Explanation {
    &r.step.as_ref().expect("a step").explanation
}

/// The error message of a response ("" for none).
fn error(r: &Response) -> &str {
    r.error.as_deref().unwrap_or_default()
}

fn h(local: &str) -> String {
    format!("{HOME}{local}")
}

fn weight(store: &Store, s: &str, p: &str, o: &str) -> Result<f64> {
    let q = format!(
        "SELECT ?w WHERE {{ <{s}> <https://w3id.org/wasn/omrkf#{p}> <{o}> {{| wasn:weight ?w |}} }}"
    );
    // The test builds its own query text; the product never does.
    let oxigraph::sparql::QueryResults::Solutions(mut rows) = store.query(&q, false)? else {
        return Err("not a select".into());
    };
    let row = rows.next().ok_or("no weight")??;
    match row.get("w") {
        Some(oxigraph::model::Term::Literal(l)) => Ok(l.value().parse()?),
        _ => Err("weight is not a literal".into()),
    }
}

fn ask(store: &Store, q: &str) -> Result<bool> {
    match store.query(q, true)? {
        oxigraph::sparql::QueryResults::Boolean(b) => Ok(b),
        _ => Err("not an ask".into()),
    }
}

/// One line per response, for the data-driven scenario checks: the status,
/// the recommendation, how each input was grounded, and the dummy nodes
/// (what they stand for, their state, the winner they are linked to).
fn summary(r: &Response) -> String {
    let short = |n: &NamedNode| wasn::vocab::short(n.as_str());
    let mut line = r.status.to_string();
    let Some(step) = &r.step else {
        if let Some(a) = &r.acquisition {
            line.push_str(&format!(
                " | {} weight(s) changed, {} relation(s) inferred",
                a.changes.len(),
                a.inferred.len()
            ));
        }
        return line;
    };
    if let Some(rec) = &step.recommendation {
        line.push_str(&format!(" {}({})", short(&rec.action), short(&rec.target)));
    }
    let x = &step.explanation;
    let inputs: Vec<String> = x
        .grounding
        .iter()
        .map(|g| match &g.matched {
            Some(m) => format!("{} via {}", short(m), g.via),
            None => format!("{} via {}", wasn::vocab::short(&g.input), g.via),
        })
        .collect();
    if !inputs.is_empty() {
        line.push_str(&format!(" | inputs: {}", inputs.join(", ")));
    }
    let dummies: Vec<String> = x
        .dummies
        .iter()
        .map(|d| {
            let winner = d.winner.as_ref().map_or("-".into(), short);
            format!(
                "{} {} (winner {winner})",
                wasn::vocab::short(&d.input),
                d.status
            )
        })
        .collect();
    if !dummies.is_empty() {
        line.push_str(&format!(" | dummies: {}", dummies.join(", ")));
    }
    if !x.subgoals.is_empty() {
        let goals: Vec<String> = x.subgoals.iter().map(short).collect();
        line.push_str(&format!(" | subgoals: {}", goals.join(", ")));
    }
    line
}

/// Checks the summaries of `responses` against `expected`, printing both
/// in full on a mismatch.
fn check(responses: &[Response], expected: &[&str]) {
    let actual: Vec<String> = responses.iter().map(summary).collect();
    assert_eq!(actual, expected, "\nactual:\n{}\n", actual.join("\n"));
}

/// Runs a scenario file through a session and returns the typed responses.
fn run_script(store: &Store, file: &str) -> Result<Vec<Response>> {
    run_script_with(store, file, paper())
}

fn run_script_with(store: &Store, file: &str, config: Config) -> Result<Vec<Response>> {
    let mut s = session_with(store, config)?;
    Ok(example(file)
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.trim_start().starts_with("//"))
        .map(|l| s.handle_line(l))
        .collect())
}

#[test]
fn milk_scenario_follows_the_paper() -> Result {
    let store = store_with("milk/kb.ttl")?;
    let before = weight(&store, &h("Milk_1"), "right", &h("Cocoball_1"))?;
    let r = run_script(&store, "milk/scenario.jsonl")?;
    // Section V: at Node_1 with the goal Milk_1, goto(Node_2); a spurious
    // Coffee_1 on the way gets a dummy linked to the previous winner (eq. 6)
    // and recognizeObject (V.A); not seen again, it is retracted and the
    // robot goes on to the subgoal; at Node_2 without the milk in view,
    // lookAround(Cocoball_1) (V.B); the milk seen, the goal is reached.
    check(
        &r,
        &[
            "searching omrkf:goto(Node_2) | inputs: Waffle_1 via bop | subgoals: Node_2",
            "searching omrkf:recognizeObject(Coffee_1) | inputs: Coffee_1 via dummy | dummies: Coffee_1 pending (winner Node_2) | subgoals: Node_2",
            "searching omrkf:goto(Node_2) | inputs: Coffee_1 via retracted | dummies: Coffee_1 retracted (winner Node_2) | subgoals: Node_2",
            "searching omrkf:lookAround(Cocoball_1) | inputs: Cocoball_1 via bop | dummies: Coffee_1 retracted (winner Node_2) | subgoals: Cocoball_1",
            "goal_reached | inputs: Milk_1 via bop, Cocoball_1 via bop | dummies: Coffee_1 retracted (winner Node_2)",
            "finished | 13 weight(s) changed, 0 relation(s) inferred",
        ],
    );
    let rec = |i: usize| r[i].step.as_ref().and_then(|s| s.recommendation.clone());
    assert_eq!(rec(0).map(|x| x.epistemic), Some(false));
    assert_eq!(rec(1).map(|x| x.epistemic), Some(true));
    // Success raises the weights of edges linked to inputs by eq. (12).
    let after = weight(&store, &h("Milk_1"), "right", &h("Cocoball_1"))?;
    let eta = Config::default().learning_rate;
    assert!(
        (after - (before + eta * (1.0 - before * 1.0))).abs() < 1e-9,
        "{after}"
    );
    assert!(after > before);
    // An edge far from every input is untouched.
    assert_eq!(weight(&store, &h("Coffee_1"), "on", &h("Counter_1"))?, 0.8);
    Ok(())
}

#[test]
fn both_scenarios_keep_the_papers_recommendations_under_the_robot_policy() -> Result {
    for (kb, script, goal) in [
        ("milk/kb.ttl", "milk/scenario.jsonl", h("Milk_1")),
        (
            "office/kb.ttl",
            "office/scenario.jsonl",
            "http://example.org/office#Stapler_7".to_owned(),
        ),
    ] {
        let paper_run = run_script(&store_with(kb)?, script)?;
        let recs = |r: &[Response]| -> Vec<(String, String)> {
            r.iter().map(rec).filter(|x| x.0 != "-").collect()
        };
        // Going subgoal by subgoal, the paper's recommendations: the goal is
        // found where the wASN places it, so its sighting needs no second
        // look.
        let by_subgoal = Config {
            travel: Travel::Subgoal,
            ..Config::default()
        };
        let subgoal_run = run_script_with(&store_with(kb)?, script, by_subgoal)?;
        assert_eq!(recs(&subgoal_run), recs(&paper_run), "{script}");
        // Direct travel (the default) differs at most in the first goto,
        // which goes to where the goal is recorded, past the first subgoal.
        let store = store_with(kb)?;
        let robot_run = run_script_with(&store, script, Config::default())?;
        assert_eq!(recs(&robot_run)[1..], recs(&paper_run)[1..], "{script}");
        assert_eq!(recs(&robot_run)[0].0, "goto", "{script}");
        // The goal's links to where it was found learn (eq. 12, robot), and
        // so do the links of what was seen where the wASN records it; every
        // object seen where recorded, all pointed right.
        let done = robot_run
            .last()
            .and_then(|r| r.acquisition.clone())
            .ok_or("no outcome")?;
        assert!(
            done.changes.iter().all(|c| c.after >= c.before),
            "{script}: {:?}",
            done.changes
        );
        assert!(
            done.changes.iter().any(|c| c.edge.contains(goal.as_str())),
            "{script}: the goal learnt nothing: {:?}",
            done.changes
        );
    }
    Ok(())
}

#[test]
fn a_confirmed_dummy_merges_and_infers_a_relation() -> Result {
    let store = store_with("milk/kb.ttl")?;
    let mut s = session(&store)?;
    send(
        &mut s,
        &json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1"),"objects":[h("Waffle_1")]}),
    );
    let r = send(
        &mut s,
        &json!({"op":"observe","at":h("Node_1"),"objects":[h("Coffee_1")]}),
    );
    assert_eq!(rec(&r), ("recognizeObject".into(), "Coffee_1".into()));
    // Seen again: the coffee was really moved here.
    let r = send(
        &mut s,
        &json!({"op":"observe","at":h("Node_1"),"objects":[h("Coffee_1")]}),
    );
    assert_eq!(explanation(&r).dummies[0].status, DummyStatus::Merged);
    assert_eq!(explanation(&r).grounding[0].via, Via::Confirmed);
    // The inferred relation waits in the episode graph, not yet in the wASN.
    let inferred = format!(
        "ASK {{ GRAPH ?g {{ <{}> omrkf:near <{}> {{| wasn:inferred true |}} }} }}",
        h("Coffee_1"),
        h("Node_1")
    );
    assert!(ask(&store, &inferred)?);
    let in_kb = format!(
        "ASK {{ <{}> omrkf:near <{}> {{| wasn:inferred true ; wasn:weight ?w ; wasn:observedAt ?t ; wasn:episode ?e |}} }}",
        h("Coffee_1"),
        h("Node_1")
    );
    let in_wasn = |store: &Store| {
        matches!(
            store.query(&in_kb, false),
            Ok(oxigraph::sparql::QueryResults::Boolean(true))
        )
    };
    assert!(
        !in_wasn(&store),
        "the wASN changes only at the outcome (Section V.A)"
    );
    assert_eq!(rec(&r), ("goto".into(), "Node_2".into()));
    // The outcome writes it to the wASN with the wASN's weight for `near`.
    let mean_near = store.mean_weight(&oxigraph::model::NamedNode::new(
        "https://w3id.org/wasn/omrkf#near",
    )?)?;
    send(
        &mut s,
        &json!({"op":"observe","at":h("Node_2"),"objects":[h("Milk_1")]}),
    );
    let done = send(&mut s, &json!({"op":"outcome","success":true}));
    assert_eq!(done.acquisition.ok_or("an acquisition")?.inferred.len(), 1);
    let w = weight(&store, &h("Coffee_1"), "near", &h("Node_1"))?;
    assert!((w - mean_near.get()).abs() < 1e-9);
    assert!(in_wasn(&store));
    Ok(())
}

#[test]
fn failure_lowers_the_weights_by_eq_12() -> Result {
    let store = store_with("milk/kb.ttl")?;
    let before = weight(&store, &h("Node_1"), "connectedTo", &h("Node_2"))?;
    let mut s = session(&store)?;
    send(
        &mut s,
        &json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1")}),
    );
    let r = send(&mut s, &json!({"op":"outcome","success":false}));
    let changes = r.acquisition.ok_or("an acquisition")?.changes;
    let change = changes
        .iter()
        .find(|c| c.edge.contains("connectedTo") && c.edge.contains("Node_1"))
        .expect("the edge took part");
    let after = change.after;
    assert!(after < before);
    // w ← w + η(0 − w·A_j) with A_j in [0,1]: w(1 − η) ≤ after < w.
    let eta = Config::default().learning_rate;
    assert!(after >= before * (1.0 - eta) - 1e-9);
    assert!((weight(&store, &h("Node_1"), "connectedTo", &h("Node_2"))? - after).abs() < 1e-9);
    // Every edge the episode used went down, none up.
    for c in &changes {
        assert!(c.after <= c.before, "{c:?}");
    }
    Ok(())
}

#[test]
fn office_scenario_handles_a_false_positive_and_a_moved_object() -> Result {
    let store = store_with("office/kb.ttl")?;
    let r = run_script(&store, "office/scenario.jsonl")?;
    // Toward the stapler's recorded office through the first door; Toner_5
    // belongs to the print room, four hops away: a dummy, then retracted;
    // the monitor, grounded by its features, is left of the stapler: look
    // around it; the stapler behind it is found.
    check(
        &r,
        &[
            "searching omrkf:goto(DoorA) | subgoals: DoorA, DoorB",
            "searching omrkf:recognizeObject(Toner_5) | inputs: Lamp_2 via bop, Toner_5 via dummy | dummies: Toner_5 pending (winner DoorA) | subgoals: DoorB",
            "searching omrkf:goto(DoorB) | inputs: Toner_5 via retracted | dummies: Toner_5 retracted (winner DoorA) | subgoals: DoorB",
            "searching omrkf:lookAround(Monitor_3) | inputs: Monitor_3 via bop | dummies: Toner_5 retracted (winner DoorA) | subgoals: Monitor_3",
            "goal_reached | inputs: Stapler_7 via bop | dummies: Toner_5 retracted (winner DoorA)",
            "finished | 15 weight(s) changed, 0 relation(s) inferred",
        ],
    );
    let monitor = &r[3].step.as_ref().ok_or("a step")?.explanation.grounding[0];
    assert_eq!(
        monitor.sim, 1.0,
        "every reported feature is in the model (eq. 7)"
    );
    Ok(())
}

#[test]
fn unknown_features_get_a_dummy_of_their_own() -> Result {
    let store = store_with("office/kb.ttl")?;
    let mut s = session(&store)?;
    let o = |l: &str| format!("{OFFICE}{l}");
    send(
        &mut s,
        &json!({"op":"goal","target":o("Stapler_7"),"at":o("Entrance")}),
    );
    let r = send(
        &mut s,
        &json!({"op":"observe","at":o("Entrance"),"features":[{"elements":["green","leaf","pot"]}]}),
    );
    let (action, target) = rec(&r);
    assert_eq!(action, "recognizeObject");
    // The target is the dummy standing for the anonymous feature set.
    let dummy = &explanation(&r).dummies[0];
    assert!(dummy.iri.as_str().contains("/dummy/"), "{}", dummy.iri);
    assert_eq!(target, wasn::vocab::short(dummy.iri.as_str()));
    // Seen again: a new object, kept as a confirmed node.
    let r = send(
        &mut s,
        &json!({"op":"observe","at":o("Entrance"),"features":[{"elements":["green","leaf","pot"]}]}),
    );
    assert_eq!(explanation(&r).dummies[0].status, DummyStatus::Merged);
    assert_eq!(r.status, Status::Searching);
    Ok(())
}

#[test]
fn bad_requests_are_errors_and_write_nothing() -> Result {
    let store = store_with("milk/kb.ttl")?;
    let mut s = session(&store)?;
    let dump = |store: &Store| store.canonical_dump().unwrap();
    let clean = dump(&store);
    for (line, needle) in [
        (
            r#"{"op":"observe","objects":[]}"#.to_owned(),
            "no active episode",
        ),
        (
            r#"{"op":"outcome","success":true}"#.to_owned(),
            "no active episode",
        ),
        ("{not json".to_owned(), "malformed request"),
        (r#"{"op":"fly"}"#.to_owned(), "malformed request"),
        (
            json!({"op":"goal","target":h("Unicorn_1"),"at":h("Node_1")}).to_string(),
            "unknown IRI",
        ),
        (
            json!({"op":"goal","target":"not an iri","at":h("Node_1")}).to_string(),
            "invalid IRI",
        ),
        (
            json!({"op":"goal","target":"https://w3id.org/wasn/omrkf#goto"}).to_string(),
            "not a context, object or space",
        ),
    ] {
        let r = s.handle_line(&line);
        assert_eq!(r.status, Status::Error, "{line}");
        assert!(error(&r).contains(needle), "{line}: {}", error(&r));
        assert_eq!(clean, dump(&store), "{line} wrote something");
    }
    // A good goal, then bad observations: errors, episode and store intact.
    let first = send(
        &mut s,
        &json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1")}),
    );
    assert_eq!(first.status, Status::Searching);
    let with_episode = dump(&store);
    let r = send(&mut s, &json!({"op":"observe","at":h("Nowhere")}));
    assert!(error(&r).contains("unknown IRI"), "{}", error(&r));
    let r = send(&mut s, &json!({"op":"goal","target":h("Milk_1")}));
    assert!(error(&r).contains("episode is active"), "{}", error(&r));
    assert_eq!(with_episode, dump(&store));
    // The session goes on as if nothing happened.
    let again = send(
        &mut s,
        &json!({"op":"observe","at":h("Node_1"),"objects":[]}),
    );
    assert_eq!(rec(&again), rec(&first));
    // An outcome twice.
    assert_eq!(
        send(&mut s, &json!({"op":"outcome","success":true})).status,
        Status::Finished
    );
    let finished = dump(&store);
    let r = send(&mut s, &json!({"op":"outcome","success":true}));
    assert_eq!(r.status, Status::Error);
    assert_eq!(finished, dump(&store));
    Ok(())
}

#[test]
#[cfg(feature = "rocksdb")]
fn a_session_survives_a_restart() -> Result {
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("store");
    let lines = [
        json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1"),"objects":[h("Waffle_1")]}),
        json!({"op":"observe","at":h("Node_1"),"objects":[h("Coffee_1")]}),
    ];
    let expected_next = {
        let store = Store::open(&path)?;
        store.load_turtle("kb.ttl", &example("milk/kb.ttl"))?;
        let mut s = session(&store)?;
        for l in &lines {
            send(&mut s, l);
        }
        let episode = s.episode().unwrap().iri().clone();
        drop(s);
        drop(store);
        episode
    };
    // A new process: the store reopens and the episode resumes.
    let store = Store::open(&path)?;
    let mut s = session(&store)?;
    assert_eq!(s.episode().map(|e| e.iri().clone()), Some(expected_next));
    assert_eq!(
        s.episode().unwrap().dummies().len(),
        1,
        "the pending dummy is back"
    );
    let r = send(
        &mut s,
        &json!({"op":"observe","at":h("Node_1"),"objects":[]}),
    );
    assert_eq!(explanation(&r).dummies[0].status, DummyStatus::Retracted);
    assert_eq!(rec(&r), ("goto".into(), "Node_2".into()));
    Ok(())
}

#[test]
fn the_episode_graph_holds_the_working_state() -> Result {
    let store = store_with("milk/kb.ttl")?;
    let mut s = session(&store)?;
    send(
        &mut s,
        &json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1")}),
    );
    send(
        &mut s,
        &json!({"op":"observe","at":h("Node_1"),"objects":[h("Coffee_1")]}),
    );
    let ep = s.episode().unwrap().iri().clone();
    let q = |body: &str| format!("ASK {{ GRAPH <{}> {{ {body} }} }}", ep.as_str());
    assert!(ask(
        &store,
        &q(&format!(
            "<{}> a wasn:Episode ; wasn:status wasn:Active ; wasn:goal <{}>",
            ep.as_str(),
            h("Milk_1")
        ))
    )?);
    assert!(ask(
        &store,
        &q(&format!(
            "<{}> wasn:inBoP <{}>, <{}>, omrkf:goto",
            ep.as_str(),
            h("Node_2"),
            h("Node_1")
        ))
    )?);
    assert!(ask(
        &store,
        &q("?d a wasn:Dummy ; wasn:status wasn:Pending ; omrkf:hasAction omrkf:recognizeObject")
    )?);
    // Dummy links are reified statements with weight and provenance.
    assert!(ask(
        &store,
        &q(
            "?d wasn:dummyOf ?w {| wasn:weight ?x ; wasn:observedAt ?t ; wasn:episode ?e ; wasn:inferred true |}"
        )
    )?);
    assert!(ask(
        &store,
        &q("?r wasn:action omrkf:recognizeObject ; wasn:sequence 2")
    )?);
    Ok(())
}

#[test]
fn one_shot_recommendation_writes_nothing() -> Result {
    let store = store_with("milk/kb.ttl")?;
    let clean = store.canonical_dump()?;
    let mut s = Session::new(Engine::new(&store, paper())?, false)?;
    let r = s.handle(&wasn::session::Request::Goal {
        target: h("Milk_1"),
        action: None,
        at: Some(h("Node_1")),
        objects: vec![],
        features: vec![],
        detections: vec![],
    })?;
    assert_eq!(rec(&r), ("goto".into(), "Node_2".into()));
    assert_eq!(clean, store.canonical_dump()?);
    Ok(())
}

#[test]
fn the_engine_gives_up_at_the_iteration_threshold() -> Result {
    let store = store_with("milk/kb.ttl")?;
    let config = Config {
        iteration_limit: 2,
        ..Config::default()
    };
    let mut s = Session::new(Engine::new(&store, config)?, false)?;
    let mut send = |v: Value| s.handle_line(&v.to_string());
    assert_eq!(
        send(json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1")})).status,
        Status::Searching
    );
    assert_eq!(
        send(json!({"op":"observe","at":h("Node_2"),"objects":[]})).status,
        Status::Searching
    );
    let r = send(json!({"op":"observe","at":h("Node_2"),"objects":[]}));
    assert_eq!(r.status, Status::GaveUp);
    let r = send(json!({"op":"observe","at":h("Node_2"),"objects":[]}));
    assert!(error(&r).contains("send its outcome"), "{}", error(&r));
    Ok(())
}

#[test]
fn a_sighting_where_a_look_alike_is_kept_is_checked_unless_both_are_seen() -> Result {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/lookalike/kb.ttl");
    // One session per case on its own store: nothing carries over.
    let fresh = || -> Result<Store> {
        let store = Store::in_memory()?;
        store.load_turtle("lookalike/kb.ttl", &std::fs::read_to_string(&path)?)?;
        Ok(store)
    };
    let l = |x: &str| format!("http://example.org/lookalike#{x}");
    let start = |s: &mut Session<'_>| {
        send(s, &json!({"op":"goal","target":l("CupRed"),"at":l("Door")}));
    };
    // The red cup reported where both cups are kept, the blue one not seen:
    // it may be the blue one; a second look first.
    let store = fresh()?;
    let mut s = session_with(&store, Config::default())?;
    start(&mut s);
    let r = send(
        &mut s,
        &json!({"op":"observe","at":l("Corner"),"objects":[l("CupRed")]}),
    );
    assert_eq!(r.status, Status::Searching);
    let (action, target) = rec(&r);
    assert_eq!(action, "recognizeObject");
    assert!(target.ends_with("CupRed"), "{target}");
    // Both seen side by side: the recogniser told them apart.
    let store = fresh()?;
    let mut s = session_with(&store, Config::default())?;
    start(&mut s);
    let r = send(
        &mut s,
        &json!({"op":"observe","at":l("Corner"),"objects":[l("CupRed"), l("CupBlue")]}),
    );
    assert_eq!(r.status, Status::GoalReached);
    // The plate looks like neither: a sighting of it where it is kept is
    // declared at once.
    let store = fresh()?;
    let mut s = session_with(&store, Config::default())?;
    send(
        &mut s,
        &json!({"op":"goal","target":l("Plate"),"at":l("Door")}),
    );
    let r = send(
        &mut s,
        &json!({"op":"observe","at":l("Corner"),"objects":[l("Plate")]}),
    );
    assert_eq!(r.status, Status::GoalReached);
    Ok(())
}
