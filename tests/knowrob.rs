//! A published semantic map (KnowRob's IAS kitchen, RDF/XML OWL) imported
//! through the bundled mapping, objects of our own added, and a search for
//! one of them driven to the end.

use serde_json::{Value, json};
use std::path::Path;
use wasn::improv::{Config, Engine};
use wasn::session::Session;
use wasn::store::Store;

const IAS: &str = "http://ias.cs.tum.edu/kb/ias_semantic_map.owl#";
const EX: &str = "http://example.org/kitchen#";

fn fixture(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/knowrob")
        .join(name)
}

fn kitchen() -> Store {
    let out = tempfile::NamedTempFile::new().unwrap();
    let status = assert_cmd::Command::cargo_bin("wasn")
        .unwrap()
        .arg("import-map")
        .arg(fixture("ias_semantic_map.owl"))
        .arg("-o")
        .arg(out.path())
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let report: Value = serde_json::from_slice(&status.stdout).unwrap();
    assert_eq!(report["individuals"]["https://w3id.org/wasn/omrkf#Room"], 1);
    assert_eq!(
        report["individuals"]["https://w3id.org/wasn/omrkf#Furniture"],
        21
    );
    assert_eq!(report["viewpoints"], 21);
    let store = Store::in_memory().unwrap();
    store
        .load_turtle("kitchen.ttl", &std::fs::read_to_string(out.path()).unwrap())
        .unwrap();
    store
        .load_turtle(
            "objects.ttl",
            &std::fs::read_to_string(fixture("objects.ttl")).unwrap(),
        )
        .unwrap();
    store
}

#[test]
fn the_imported_map_is_a_valid_wasn() {
    let store = kitchen();
    assert!(store.validate().unwrap().is_empty());
    // Parts keep their place in their furniture, furniture in the map's room.
    let ask = |q: &str| {
        matches!(
            store.query(q, false).unwrap(),
            oxigraph::sparql::QueryResults::Boolean(true)
        )
    };
    assert!(ask(&format!(
        "ASK {{ <{IAS}door19> omrkf:in <{IAS}drawer6> {{| wasn:weight 0.9 |}} }}"
    )));
    assert!(ask(&format!(
        "ASK {{ <{IAS}drawer6> omrkf:in ?room . ?room a omrkf:Room }}"
    )));
    assert!(ask(&format!(
        "ASK {{ <{IAS}drawer6> omrkf:near <{IAS}drawer6-viewpoint> }}"
    )));
}

#[test]
fn a_recommendation_in_the_published_kitchen_leads_to_the_spoon() {
    let store = kitchen();
    let session =
        |store| Session::new(Engine::new(store, Config::default()).unwrap(), false).unwrap();
    let send = |s: &mut Session<'_>, v: Value| -> Value {
        serde_json::to_value(s.handle_line(&v.to_string())).unwrap()
    };
    // From the oven: the linked nodes run through the drawer that holds the
    // spoon, and the first step is to go along them.
    let mut s = session(&store);
    let r = send(
        &mut s,
        json!({"op":"goal","target":format!("{EX}Spoon_1"),"at":format!("{IAS}oven0-viewpoint")}),
    );
    let subgoals: Vec<String> = r["explanation"]["subgoals"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_owned())
        .collect();
    assert!(subgoals.contains(&format!("{IAS}drawer6")), "{subgoals:?}");
    assert!(
        subgoals.contains(&format!("{IAS}drawer6-viewpoint")),
        "{subgoals:?}"
    );
    assert_eq!(
        r["recommendation"]["action"],
        "https://w3id.org/wasn/omrkf#goto"
    );
    let first = r["recommendation"]["target"].as_str().unwrap();
    assert!(
        subgoals.iter().any(|g| g == first),
        "goto the next linked node, not {first}"
    );
    // In front of the drawer, without the spoon in view: look inside it
    // (`in` is coupled with lookAround), and seeing it ends the search.
    let mut s = session(&store);
    let r = send(
        &mut s,
        json!({"op":"goal","target":format!("{EX}Spoon_1"),"at":format!("{IAS}drawer6-viewpoint")}),
    );
    assert_eq!(
        r["recommendation"]["action"],
        "https://w3id.org/wasn/omrkf#lookAround"
    );
    assert_eq!(r["recommendation"]["target"], format!("{IAS}drawer6"));
    let r = send(
        &mut s,
        json!({"op":"observe","at":format!("{IAS}drawer6-viewpoint"),"objects":[format!("{EX}Spoon_1")]}),
    );
    assert_eq!(r["status"], "goal_reached");
}

#[test]
fn the_mapping_is_data_not_code() {
    // The same map with a mapping that keeps only drawers: no cupboards.
    let mapping = "@prefix knowrob: <http://ias.cs.tum.edu/kb/knowrob.owl#> .\n\
                   @prefix omrkf: <https://w3id.org/wasn/omrkf#> .\n\
                   @prefix wasn: <https://w3id.org/wasn#> .\n\
                   knowrob:Drawer wasn:mapsToClass omrkf:Furniture .\n";
    let file = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(file.path(), mapping).unwrap();
    let out = tempfile::NamedTempFile::new().unwrap();
    let run = assert_cmd::Command::cargo_bin("wasn")
        .unwrap()
        .arg("import-map")
        .arg(fixture("ias_semantic_map.owl"))
        .arg("--mapping")
        .arg(file.path())
        .arg("-o")
        .arg(out.path())
        .output()
        .unwrap();
    assert!(run.status.success());
    let report: Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(
        report["individuals"],
        json!({"https://w3id.org/wasn/omrkf#Furniture": 8})
    );
    assert_eq!(report["viewpoints"], 0, "no pose settings, no viewpoints");
}
