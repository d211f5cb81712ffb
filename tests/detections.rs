//! Detections as a recogniser gives them: classes with scores, grounded by
//! the engine to the wASN's individuals (docs/algorithm.md, "Detections").

use serde_json::{Value, json};
use std::path::PathBuf;
use wasn::engine::{Config, Engine, Policy};
use wasn::session::{Response, Session, Status};
use wasn::store::Store;

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

const HOME: &str = "http://example.org/home#";

fn h(local: &str) -> String {
    format!("{HOME}{local}")
}

fn example(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("examples/milk")
        .join(file)
}

/// The paper's home with the detector's classes, and `extra` Turtle.
fn store(extra: &str) -> Result<Store> {
    let store = Store::in_memory()?;
    for f in ["kb.ttl", "classes.ttl"] {
        store.load_turtle(f, &std::fs::read_to_string(example(f))?)?;
    }
    if !extra.is_empty() {
        let prefixes = "@prefix ex: <http://example.org/home#> .\n\
            @prefix omrkf: <https://w3id.org/wasn/omrkf#> .\n\
            @prefix wasn: <https://w3id.org/wasn#> .\n\
            @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n";
        store.load_turtle("extra.ttl", &format!("{prefixes}{extra}"))?;
    }
    Ok(store)
}

fn session(store: &Store, policy: Policy) -> Result<Session<'_>> {
    let config = Config {
        policy,
        ..Config::default()
    };
    let mut tick = 0u32;
    Ok(
        Session::new(Engine::new(store, config)?, true)?.with_clock(move || {
            tick += 1;
            format!("2026-01-01T00:00:{:02}Z", tick % 60)
        }),
    )
}

fn send(s: &mut Session<'_>, line: &Value) -> Response {
    s.handle_line(&line.to_string())
}

fn script(s: &mut Session<'_>, file: &str) -> Result<Vec<Response>> {
    Ok(std::fs::read_to_string(example(file))?
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.trim_start().starts_with("//"))
        .map(|l| s.handle_line(l))
        .collect())
}

/// (status, action, target) of a response, local names.
fn said(r: &Response) -> (Status, String, String) {
    let rec = r.step.as_ref().and_then(|s| s.recommendation.as_ref());
    let local = |x: &str| x.rsplit('#').next().unwrap_or(x).to_owned();
    (
        r.status,
        rec.map_or("-".into(), |x| local(x.action.as_str())),
        rec.map_or("-".into(), |x| local(x.target.as_str())),
    )
}

fn detection(class: &str, score: f64) -> Value {
    json!({ "hypotheses": [{ "class": h(class), "score": score }] })
}

fn observe(at: &str, detections: Vec<Value>) -> Value {
    json!({ "op": "observe", "at": h(at), "detections": detections })
}

fn goal(target: &str, at: &str) -> Value {
    json!({ "op": "goal", "target": h(target), "at": h(at) })
}

#[test]
fn the_papers_scenario_as_detections_gives_the_papers_recommendations() -> Result {
    for policy in [Policy::Paper, Policy::Robot] {
        let named = Store::in_memory()?;
        named.load_turtle("kb.ttl", &std::fs::read_to_string(example("kb.ttl"))?)?;
        let by_name: Vec<_> = script(&mut session(&named, policy)?, "scenario.jsonl")?
            .iter()
            .map(said)
            .collect();
        let detected = store("")?;
        let by_class: Vec<_> = script(&mut session(&detected, policy)?, "detections.jsonl")?
            .iter()
            .map(said)
            .collect();
        assert_eq!(by_name, by_class, "{policy:?}");
        // The paper's steps: the false coffee is checked, the cereal box
        // looked around, the milk found.
        let actions: Vec<(String, String)> = by_class
            .iter()
            .map(|(_, a, t)| (a.clone(), t.clone()))
            .collect();
        assert!(actions.contains(&("recognizeObject".into(), "Coffee_1".into())));
        assert!(actions.contains(&("lookAround".into(), "Cocoball_1".into())));
        assert_eq!(by_class[4].0, Status::GoalReached, "{policy:?}");
    }
    Ok(())
}

#[test]
fn a_weak_detection_of_the_goal_is_checked_before_the_goal_is_declared() -> Result {
    for policy in [Policy::Paper, Policy::Robot] {
        let store = store("")?;
        let mut s = session(&store, policy)?;
        send(&mut s, &goal("Milk_1", "Node_2"));
        // Below the acceptance evidence (0.5): a check of the milk.
        let r = send(&mut s, &observe("Node_2", vec![detection("Milk", 0.3)]));
        assert_eq!(
            said(&r),
            (Status::Searching, "recognizeObject".into(), "Milk_1".into()),
            "{policy:?}"
        );
        // A second weak look adds up (1 − 0.7 · 0.65 ≥ 0.5): found.
        let r = send(&mut s, &observe("Node_2", vec![detection("Milk", 0.35)]));
        assert_eq!(r.status, Status::GoalReached, "{policy:?}");
    }
    // One weak look and then nothing: not found.
    let store = store("")?;
    let mut s = session(&store, Policy::Paper)?;
    send(&mut s, &goal("Milk_1", "Node_2"));
    send(&mut s, &observe("Node_2", vec![detection("Milk", 0.3)]));
    let r = send(&mut s, &observe("Node_2", vec![]));
    assert_eq!(r.status, Status::Searching);
    // A confident detection where the milk is recorded: found at once.
    let mut s = session(&store, Policy::Robot)?;
    send(&mut s, &goal("Milk_1", "Node_2"));
    let r = send(&mut s, &observe("Node_2", vec![detection("Milk", 0.9)]));
    assert_eq!(r.status, Status::GoalReached);
    Ok(())
}

/// A second milk carton, red, recorded on the kitchen counter.
const SECOND_MILK: &str = "ex:Milk_2 a omrkf:PhysicalObject, ex:Milk ;
    omrkf:on ex:Counter_1 {| wasn:weight 0.8 |} ;
    omrkf:near ex:Node_4 {| wasn:weight 0.7 |} ;
    omrkf:hasFeature ex:RedMilkModel .
ex:RedMilkModel a omrkf:Feature ; omrkf:element \"carton\", \"red\", \"red-cap\", \"cow-logo\" .";

fn grounded(r: &Response) -> Vec<(Option<String>, String)> {
    r.step
        .as_ref()
        .map(|s| {
            s.explanation
                .grounding
                .iter()
                .map(|g| {
                    let via = serde_json::to_value(g.via).map(|v| v.to_string());
                    (
                        g.matched.as_ref().map(|m| m.as_str().to_owned()),
                        via.unwrap_or_default(),
                    )
                })
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn a_detection_is_the_individual_recorded_where_the_robot_is_unless_its_features_say_otherwise()
-> Result {
    let store = store(SECOND_MILK)?;
    let mut s = session(&store, Policy::Robot)?;
    send(&mut s, &goal("Milk_1", "Node_4"));
    // A milk carton at the counter: the one recorded there, not the goal.
    let r = send(&mut s, &observe("Node_4", vec![detection("Milk", 0.9)]));
    assert_eq!(r.status, Status::Searching);
    assert_eq!(grounded(&r)[0].0.as_deref(), Some(h("Milk_2").as_str()));
    // A white one with a blue cap: its features are the goal's model, so it
    // is the goal, moved here, and checked before it is declared.
    let mut s = session(&store, Policy::Robot)?;
    send(&mut s, &goal("Milk_1", "Node_4"));
    let white = json!({
        "hypotheses": [{ "class": h("Milk"), "score": 0.9 }],
        "features": ["carton", "white", "blue-cap"],
    });
    let r = send(&mut s, &observe("Node_4", vec![white.clone()]));
    assert_eq!(
        said(&r),
        (Status::Searching, "recognizeObject".into(), "Milk_1".into())
    );
    let r = send(&mut s, &observe("Node_4", vec![white]));
    assert_eq!(r.status, Status::GoalReached);
    Ok(())
}

#[test]
fn a_class_no_individual_explains_becomes_a_new_individual_once_confirmed() -> Result {
    let juice = "ex:Juice a rdfs:Class ; rdfs:subClassOf omrkf:PhysicalObject .";
    let store = store(juice)?;
    let count = |store: &Store| -> Result<usize> {
        let q = "SELECT ?x WHERE { ?x a <http://example.org/home#Juice> . \
                 ?r <http://www.w3.org/1999/02/22-rdf-syntax-ns#reifies> \
                 <<( ?x a <http://example.org/home#Juice> )>> ; \
                 <https://w3id.org/wasn#inferred> true ; <https://w3id.org/wasn#episode> ?e }";
        let oxigraph::sparql::QueryResults::Solutions(rows) = store.query(q, false)? else {
            return Err("not a select".into());
        };
        Ok(rows.count())
    };
    // Seen once, not again: a false positive, and nothing is written.
    let mut s = session(&store, Policy::Robot)?;
    send(&mut s, &goal("Milk_1", "Node_1"));
    let r = send(&mut s, &observe("Node_1", vec![detection("Juice", 0.8)]));
    assert_eq!(
        r.step.as_ref().map(|s| s.explanation.dummies.len()),
        Some(1)
    );
    assert_eq!(said(&r).1, "recognizeObject");
    send(&mut s, &observe("Node_1", vec![]));
    send(&mut s, &json!({ "op": "outcome", "success": false }));
    assert_eq!(count(&store)?, 0);
    // Seen again: a new juice, typed, with its provenance.
    let mut s = session(&store, Policy::Robot)?;
    send(&mut s, &goal("Milk_1", "Node_1"));
    send(&mut s, &observe("Node_1", vec![detection("Juice", 0.8)]));
    let r = send(&mut s, &observe("Node_1", vec![detection("Juice", 0.7)]));
    assert!(
        grounded(&r)
            .iter()
            .any(|(_, via)| via.contains("confirmed")),
        "{:?}",
        grounded(&r)
    );
    let r = send(&mut s, &json!({ "op": "outcome", "success": false }));
    assert_eq!(r.status, Status::Finished, "{:?}", r.error);
    assert_eq!(count(&store)?, 1);
    Ok(())
}

#[test]
fn a_bad_detection_is_refused_naming_its_field_and_changes_nothing() -> Result {
    let store = store("")?;
    let mut s = session(&store, Policy::Robot)?;
    send(&mut s, &goal("Milk_1", "Node_1"));
    let before = store.canonical_dump()?;
    let cases = [
        (detection("Milk", 1.5), "detections[0].hypotheses[0].score"),
        (
            detection("Nothing", 0.5),
            "detections[0].hypotheses[0].class",
        ),
        (
            json!({ "hypotheses": [{ "class": "https://w3id.org/wasn/omrkf#goto", "score": 0.5 }] }),
            "detections[0].hypotheses[0].class",
        ),
        (
            json!({ "hypotheses": [{ "class": "no iri", "score": 0.5 }] }),
            "detections[0].hypotheses[0].class",
        ),
        (json!({ "features": ["white"] }), "detections[0].hypotheses"),
        (
            json!({ "individual": "https://w3id.org/wasn/omrkf#goto" }),
            "detections[0].individual",
        ),
        (
            json!({ "hypotheses": [{ "class": h("Milk"), "score": 0.5 }], "features": [""] }),
            "detections[0].features[0]",
        ),
    ];
    for (d, field) in cases {
        let r = send(&mut s, &observe("Node_1", vec![d.clone()]));
        assert_eq!(r.status, Status::Error, "{d}");
        let e = r.error.unwrap_or_default();
        assert!(e.contains(field), "{d}: {e}");
    }
    let r = send(
        &mut s,
        &observe("Node_1", vec![json!({ "hypotheses": [], "colour": "red" })]),
    );
    assert_eq!(r.status, Status::Error);
    assert_eq!(store.canonical_dump()?, before);
    // The session goes on.
    let r = send(&mut s, &observe("Node_1", vec![detection("Waffle", 0.9)]));
    assert_eq!(r.status, Status::Searching, "{:?}", r.error);
    Ok(())
}

#[test]
fn the_engine_says_what_the_last_frame_of_detections_cost() -> Result {
    let store = store("")?;
    let mut s = session(&store, Policy::Robot)?;
    send(&mut s, &goal("Milk_1", "Node_2"));
    assert_eq!(s.engine().last_frame(), None, "a goal without detections");
    let frame = vec![detection("Milk", 0.9), detection("Coffee", 0.4)];
    let r = send(&mut s, &observe("Node_2", frame));
    assert!(r.error.is_none(), "{:?}", r.error);
    let f = s.engine().last_frame().ok_or("no frame")?;
    assert_eq!(f.detections, 2);
    assert!(f.took > std::time::Duration::ZERO);
    Ok(())
}

const MORE_COFFEE: &str = "ex:Coffee_2 a omrkf:PhysicalObject, ex:Coffee ;
    omrkf:on ex:Counter_1 {| wasn:weight 0.8 |} ;
    omrkf:hasFeature ex:BlackCoffeeModel .
ex:BlackCoffeeModel a omrkf:Feature ; omrkf:element \"jar\", \"black\", \"lid\", \"bean-logo\" .
ex:Coffee_3 a omrkf:PhysicalObject, ex:Coffee ;
    omrkf:on ex:Counter_1 {| wasn:weight 0.8 |} ;
    omrkf:hasFeature ex:CoffeeModel .";

fn coffee(features: &[&str]) -> Value {
    json!({ "hypotheses": [{ "class": h("Coffee"), "score": 0.9 }], "features": features })
}

#[test]
fn a_far_detection_is_the_individual_whose_model_fits_best_and_look_alikes_share_its_sighting()
-> Result {
    // One far coffee jar fits a black one: Coffee_2, not the brown ones
    // whose models lack "black".
    let store = store(MORE_COFFEE)?;
    let mut s = session(&store, Policy::Robot)?;
    send(&mut s, &goal("Waffle_1", "Node_1"));
    let r = send(
        &mut s,
        &observe(
            "Node_1",
            vec![coffee(&["jar", "black", "lid", "bean-logo"])],
        ),
    );
    // Seen where the wASN does not expect it: the paper's dummy for a far
    // input asks to check it.
    let inputs = |r: &Response| -> Vec<String> {
        r.step.as_ref().map_or(Vec::new(), |s| {
            s.explanation
                .dummies
                .iter()
                .map(|d| d.input.clone())
                .collect()
        })
    };
    assert_eq!(inputs(&r), vec![h("Coffee_2")], "{r:?}");
    send(&mut s, &json!({ "op": "outcome", "success": false }));
    // A brown one fits Coffee_1 and Coffee_3 alike: no input, but a
    // sighting of each at the robot's place, weaker than a named one's.
    let mut s = session(&store, Policy::Robot)?;
    send(&mut s, &goal("Waffle_1", "Node_1"));
    let r = send(
        &mut s,
        &observe(
            "Node_1",
            vec![coffee(&["jar", "brown", "lid", "bean-logo"])],
        ),
    );
    assert_eq!(grounded(&r)[0].0, None);
    assert!(inputs(&r).is_empty(), "{r:?}");
    send(&mut s, &json!({ "op": "outcome", "success": false }));
    let of = oxigraph::model::NamedNode::new(wasn::vocab::wasn::SIGHTING_OF.as_str())?;
    let weight = oxigraph::model::NamedNode::new(wasn::vocab::wasn::WEIGHT.as_str())?;
    let sighting_weight = |x: &str| -> Result<Option<f64>> {
        let x = oxigraph::model::NamedNode::new(h(x))?;
        for q in store.default_graph_quads(None, Some(&of), Some(&x.into()))? {
            for w in store.default_graph_quads(Some(&q.subject), Some(&weight), None)? {
                if let oxigraph::model::Term::Literal(l) = w.object {
                    return Ok(Some(l.value().parse()?));
                }
            }
        }
        Ok(None)
    };
    let (c1, c2, c3) = (
        sighting_weight("Coffee_1")?,
        sighting_weight("Coffee_2")?,
        sighting_weight("Coffee_3")?,
    );
    let (c1, c2, c3) = (
        c1.ok_or("Coffee_1")?,
        c2.ok_or("Coffee_2")?,
        c3.ok_or("Coffee_3")?,
    );
    assert_eq!(c1, c3, "the look-alikes share the evidence alike");
    assert!(c1 < c2, "{c1} against the named sighting's {c2}");
    Ok(())
}

#[test]
fn a_track_keeps_the_individual_it_was_grounded_to_in_later_frames() -> Result {
    let track = |id: &str, features: &[&str]| {
        json!({
            "hypotheses": [{ "class": h("Milk"), "score": 0.9 }],
            "individual": format!("urn:track:{id}"),
            "features": features,
        })
    };
    let white = ["carton", "white", "blue-cap"];
    for (second, reached) in [("7", true), ("8", false)] {
        let store = store(SECOND_MILK)?;
        let mut s = session(&store, Policy::Robot)?;
        send(&mut s, &goal("Milk_1", "Node_4"));
        // The white carton is the goal, moved here: checked first.
        let r = send(&mut s, &observe("Node_4", vec![track("7", &white)]));
        assert_eq!(
            said(&r),
            (Status::Searching, "recognizeObject".into(), "Milk_1".into())
        );
        // The check sees a milk carton without its colour. Track 7 is the
        // goal still; a new track is the carton recorded here.
        let r = send(&mut s, &observe("Node_4", vec![track(second, &[])]));
        assert_eq!(
            r.status == Status::GoalReached,
            reached,
            "track {second}: {r:?}"
        );
    }
    Ok(())
}

#[cfg(all(feature = "workload", feature = "rocksdb"))]
#[test]
fn the_cycle_bench_times_the_grounding_of_every_frame_of_detections() -> Result {
    use wasn::workload::bench_cycle::{CycleSpec, cycle_row};
    use wasn::workload::detector::Perception;
    let dir = tempfile::tempdir()?;
    let spec = CycleSpec {
        episodes: 3,
        seed: 5,
        baselines_up_to: 0,
        settle: false,
        perception: Perception::Detections,
        frame: 8,
    };
    let row = cycle_row(&dir.path().join("d"), 6, &spec)?;
    let (frames, p50, p99) = row.frames;
    // Every goal and observation carried a frame of eight.
    assert!(
        frames > row.cycles,
        "{frames} frames, {} cycles",
        row.cycles
    );
    assert!(p50 > 0.0 && p99 >= p50, "{p50} {p99}");
    let identity = cycle_row(
        &dir.path().join("i"),
        6,
        &CycleSpec {
            perception: Perception::Identity,
            ..spec
        },
    )?;
    assert_eq!(identity.frames.0, 0, "identities are no detections");
    Ok(())
}
