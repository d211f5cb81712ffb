//! The improvisation engine driven through the session API on the two
//! example environments: recommendations, dummy nodes, learning, write-back,
//! bad input and restarts.

use serde_json::{Value, json};
use std::path::Path;
use wasn::engine::{Config, Engine};
use wasn::session::Session;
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

fn session(store: &Store) -> Result<Session<'_>> {
    let mut tick = 0u32;
    let s = Session::new(Engine::new(store, Config::default())?, true)?.with_clock(move || {
        tick += 1;
        format!("2026-01-01T00:00:{:02}Z", tick % 60)
    });
    Ok(s)
}

fn send(s: &mut Session<'_>, line: &Value) -> Value {
    serde_json::to_value(s.handle_line(&line.to_string())).unwrap()
}

fn rec(v: &Value) -> (String, String) {
    let r = &v["recommendation"];
    (
        r["action"]
            .as_str()
            .unwrap_or("-")
            .rsplit('#')
            .next()
            .unwrap()
            .to_owned(),
        r["target"]
            .as_str()
            .unwrap_or("-")
            .rsplit(['#', '/'])
            .next()
            .unwrap()
            .to_owned(),
    )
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

/// Runs the scenario file and returns the responses.
fn replay(store: &Store, file: &str) -> Result<Vec<Value>> {
    let mut s = session(store)?;
    Ok(example(file)
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.trim_start().starts_with("//"))
        .map(|l| serde_json::to_value(s.handle_line(l)).unwrap())
        .collect())
}

#[test]
fn milk_scenario_follows_the_paper() -> Result {
    let store = store_with("milk/kb.ttl")?;
    let before = weight(&store, &h("Milk_1"), "right", &h("Cocoball_1"))?;
    let r = replay(&store, "milk/scenario.jsonl")?;
    // At Node_1 with the goal Milk_1: goto(Node_2) (Section V).
    assert_eq!(r[0]["status"], "searching");
    assert_eq!(rec(&r[0]), ("goto".into(), "Node_2".into()));
    assert_eq!(r[0]["recommendation"]["epistemic"], false);
    // A spurious Coffee_1 on the way: a dummy and recognizeObject (V.A).
    assert_eq!(rec(&r[1]), ("recognizeObject".into(), "Coffee_1".into()));
    assert_eq!(r[1]["recommendation"]["epistemic"], true);
    assert_eq!(r[1]["explanation"]["dummies"][0]["status"], "pending");
    assert_eq!(
        r[1]["explanation"]["dummies"][0]["winner"],
        h("Node_2"),
        "the dummy is linked to the previous winner (eq. 6)"
    );
    // Not seen again: a false positive, retracted; back to the subgoal.
    assert_eq!(r[2]["explanation"]["dummies"][0]["status"], "retracted");
    assert_eq!(rec(&r[2]), ("goto".into(), "Node_2".into()));
    // At Node_2 without the milk in view: lookAround(Cocoball_1) (V.B).
    assert_eq!(rec(&r[3]), ("lookAround".into(), "Cocoball_1".into()));
    // Milk_1 seen: goal reached.
    assert_eq!(r[4]["status"], "goal_reached");
    assert!(r[4].get("recommendation").is_none());
    // Success raises the weights of edges linked to inputs by eq. (12).
    assert_eq!(r[5]["status"], "finished");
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
    assert_eq!(r["explanation"]["dummies"][0]["status"], "merged");
    assert_eq!(r["explanation"]["grounding"][0]["via"], "confirmed");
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
    assert_eq!(done["acquisition"]["inferred"].as_array().unwrap().len(), 1);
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
    let change = r["acquisition"]["changes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| {
            c["edge"].as_str().unwrap().contains("connectedTo")
                && c["edge"].as_str().unwrap().contains("Node_1")
        })
        .expect("the edge took part");
    let after = change["after"].as_f64().unwrap();
    assert!(after < before);
    // w ← w + η(0 − w·A_j) with A_j in [0,1]: w(1 − η) ≤ after < w.
    let eta = Config::default().learning_rate;
    assert!(after >= before * (1.0 - eta) - 1e-9);
    assert!((weight(&store, &h("Node_1"), "connectedTo", &h("Node_2"))? - after).abs() < 1e-9);
    // Every edge the episode used went down, none up.
    for c in r["acquisition"]["changes"].as_array().unwrap() {
        assert!(c["after"].as_f64() <= c["before"].as_f64(), "{c}");
    }
    Ok(())
}

#[test]
fn office_scenario_handles_a_false_positive_and_a_moved_object() -> Result {
    let store = store_with("office/kb.ttl")?;
    let r = replay(&store, "office/scenario.jsonl")?;
    let o = |l: &str| format!("{OFFICE}{l}");
    // Toward the stapler's recorded office, through the first door.
    assert_eq!(rec(&r[0]).0, "goto");
    assert_eq!(r[0]["explanation"]["subgoals"][0], o("DoorA"));
    // Toner_5 belongs to the print room, four hops away: a dummy.
    assert_eq!(rec(&r[1]), ("recognizeObject".into(), "Toner_5".into()));
    assert_eq!(r[1]["explanation"]["grounding"][0]["via"], "bop");
    assert_eq!(r[1]["explanation"]["grounding"][1]["via"], "dummy");
    assert_eq!(r[2]["explanation"]["dummies"][0]["status"], "retracted");
    assert_eq!(rec(&r[2]), ("goto".into(), "DoorB".into()));
    // The monitor, grounded by features (SIM = 1), is left of the stapler:
    // look around it.
    assert_eq!(
        r[3]["explanation"]["grounding"][0]["matched"],
        o("Monitor_3")
    );
    assert_eq!(rec(&r[3]), ("lookAround".into(), "Monitor_3".into()));
    assert_eq!(r[4]["status"], "goal_reached");
    assert_eq!(r[5]["status"], "finished");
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
    assert!(
        r["recommendation"]["target"]
            .as_str()
            .unwrap()
            .contains("/dummy/"),
        "{target}"
    );
    // Seen again: a new object, kept as a confirmed node.
    let r = send(
        &mut s,
        &json!({"op":"observe","at":o("Entrance"),"features":[{"elements":["green","leaf","pot"]}]}),
    );
    assert_eq!(r["explanation"]["dummies"][0]["status"], "merged");
    assert_eq!(r["status"], "searching");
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
        let r: Value = serde_json::to_value(s.handle_line(&line))?;
        assert_eq!(r["status"], "error", "{line}");
        assert!(
            r["error"].as_str().unwrap().contains(needle),
            "{line}: {}",
            r["error"]
        );
        assert_eq!(clean, dump(&store), "{line} wrote something");
    }
    // A good goal, then bad observations: errors, episode and store intact.
    let first = send(
        &mut s,
        &json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1")}),
    );
    assert_eq!(first["status"], "searching");
    let with_episode = dump(&store);
    let r = send(&mut s, &json!({"op":"observe","at":h("Nowhere")}));
    assert!(r["error"].as_str().unwrap().contains("unknown IRI"));
    let r = send(&mut s, &json!({"op":"goal","target":h("Milk_1")}));
    assert!(r["error"].as_str().unwrap().contains("episode is active"));
    assert_eq!(with_episode, dump(&store));
    // The session goes on as if nothing happened.
    let again = send(
        &mut s,
        &json!({"op":"observe","at":h("Node_1"),"objects":[]}),
    );
    assert_eq!(rec(&again), rec(&first));
    // An outcome twice.
    assert_eq!(
        send(&mut s, &json!({"op":"outcome","success":true}))["status"],
        "finished"
    );
    let finished = dump(&store);
    let r = send(&mut s, &json!({"op":"outcome","success":true}));
    assert_eq!(r["status"], "error");
    assert_eq!(finished, dump(&store));
    Ok(())
}

#[test]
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
        let episode = s.episode().unwrap().iri.clone();
        drop(s);
        drop(store);
        episode
    };
    // A new process: the store reopens and the episode resumes.
    let store = Store::open(&path)?;
    let mut s = session(&store)?;
    assert_eq!(s.episode().map(|e| e.iri.clone()), Some(expected_next));
    assert_eq!(
        s.episode().unwrap().dummies.len(),
        1,
        "the pending dummy is back"
    );
    let r = send(
        &mut s,
        &json!({"op":"observe","at":h("Node_1"),"objects":[]}),
    );
    assert_eq!(r["explanation"]["dummies"][0]["status"], "retracted");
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
    let ep = s.episode().unwrap().iri.clone();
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
    let mut s = Session::new(Engine::new(&store, Config::default())?, false)?;
    let r = serde_json::to_value(s.handle(&wasn::session::Request::Goal {
        target: h("Milk_1"),
        action: None,
        at: Some(h("Node_1")),
        objects: vec![],
        features: vec![],
    })?)?;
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
    let mut send = |v: Value| serde_json::to_value(s.handle_line(&v.to_string())).unwrap();
    assert_eq!(
        send(json!({"op":"goal","target":h("Milk_1"),"at":h("Node_1")}))["status"],
        "searching"
    );
    assert_eq!(
        send(json!({"op":"observe","at":h("Node_2"),"objects":[]}))["status"],
        "searching"
    );
    let r = send(json!({"op":"observe","at":h("Node_2"),"objects":[]}));
    assert_eq!(r["status"], "gave_up");
    let r = send(json!({"op":"observe","at":h("Node_2"),"objects":[]}));
    assert!(r["error"].as_str().unwrap().contains("send its outcome"));
    Ok(())
}
