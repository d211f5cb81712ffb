//! A published semantic map (KnowRob's IAS kitchen, RDF/XML OWL) imported
//! through the bundled mapping, objects of our own added, and a search for
//! one of them driven to the end.

use serde_json::{Value, json};
use std::path::Path;
use wasn::engine::{Config, Engine};
use wasn::session::{Session, Status};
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
    // The map's own namespace as a prefix: whole queries, nothing pasted.
    for q in [
        concat!(
            "PREFIX ias: <http://ias.cs.tum.edu/kb/ias_semantic_map.owl#> ",
            "ASK { ias:door19 omrkf:in ias:drawer6 {| wasn:weight 0.9 |} }"
        ),
        concat!(
            "PREFIX ias: <http://ias.cs.tum.edu/kb/ias_semantic_map.owl#> ",
            "ASK { ias:drawer6 omrkf:in ?room . ?room a omrkf:Room }"
        ),
        concat!(
            "PREFIX ias: <http://ias.cs.tum.edu/kb/ias_semantic_map.owl#> ",
            "ASK { ias:drawer6 omrkf:near ias:drawer6-viewpoint }"
        ),
    ] {
        assert!(ask(q), "{q}");
    }
}

#[test]
fn following_the_recommendations_finds_our_objects_in_the_kitchen() {
    let store = kitchen();
    // (object, the furniture it is in): the robot starts at the oven,
    // follows every goto, and sees the object only in front of its
    // furniture after an epistemic action there.
    for (object, furniture) in [
        ("Spoon_1", "drawer6"),
        ("Cup_1", "drawer3"),
        ("Pan_1", "cupboard2"),
    ] {
        let mut s = Session::new(Engine::new(&store, Config::default()).unwrap(), false).unwrap();
        let mut send = |v: Value| s.handle_line(&v.to_string());
        let target = format!("{EX}{object}");
        let viewpoint = format!("{IAS}{furniture}-viewpoint");
        let mut at = format!("{IAS}oven0-viewpoint");
        let mut r = send(json!({"op":"goal","target":target,"at":at}));
        let subgoals: Vec<String> = r
            .step
            .as_ref()
            .map(|s| {
                s.explanation
                    .subgoals
                    .iter()
                    .map(|g| g.as_str().to_owned())
                    .collect()
            })
            .unwrap_or_default();
        assert!(
            subgoals.contains(&format!("{IAS}{furniture}")),
            "{object}: {subgoals:?}"
        );
        let mut steps = Vec::new();
        for _ in 0..12 {
            if r.status != Status::Searching {
                break;
            }
            let rec = r
                .step
                .as_ref()
                .and_then(|s| s.recommendation.clone())
                .expect("searching");
            let action = rec.action.as_str().to_owned();
            let aim = rec.target.as_str().to_owned();
            steps.push(format!("{action} {aim}"));
            let mut objects = Vec::new();
            if action.ends_with("#goto") {
                assert!(aim.ends_with("-viewpoint"), "goto a place: {aim}");
                at = aim;
            } else if at == viewpoint {
                // Look at the furniture it is in, then (the robot policy)
                // verify the sighting with a second look at the object.
                assert!(
                    aim == format!("{IAS}{furniture}") || aim == target,
                    "look at the furniture it is in, or check the object: {aim}"
                );
                objects.push(target.clone());
            }
            r = send(json!({"op":"observe","at":at,"objects":objects}));
        }
        assert_eq!(r.status, Status::GoalReached, "{object}: {steps:#?}");
        assert_eq!(at, viewpoint, "{object}");
    }
}

#[test]
fn the_mapping_is_data_not_code() {
    // The same map with a mapping that keeps only drawers: no cupboards
    // (a partial import, written because it is asked for).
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
        .arg("--allow-partial")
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

#[test]
fn a_bad_mapping_is_an_error_and_loads_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("s");
    let mapping = dir.path().join("bad.ttl");
    std::fs::write(
        &mapping,
        "@prefix knowrob: <http://ias.cs.tum.edu/kb/knowrob.owl#> .\n\
         @prefix omrkf: <https://w3id.org/wasn/omrkf#> .\n\
         @prefix wasn: <https://w3id.org/wasn#> .\n\
         knowrob:Drawer wasn:mapsToClass omrkf:Furniture .\n\
         knowrob:describedInMap wasn:mapsToProperty omrkf:in ; wasn:mappingWeight 1.7 .\n",
    )
    .unwrap();
    let run = assert_cmd::Command::cargo_bin("wasn")
        .unwrap()
        .arg("--store")
        .arg(&store)
        .arg("import-map")
        .arg(fixture("ias_semantic_map.owl"))
        .arg("--mapping")
        .arg(&mapping)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    let stderr = String::from_utf8(run.stderr).unwrap();
    assert!(stderr.contains("mapping weight not in [0,1]"), "{stderr}");
    let out = assert_cmd::Command::cargo_bin("wasn")
        .unwrap()
        .arg("--store")
        .arg(&store)
        .args(["export", "--format", "nquads"])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(out.stdout.is_empty(), "nothing of the map was loaded");
}

#[test]
fn a_mapping_that_does_not_parse_names_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let mapping = dir.path().join("broken.ttl");
    std::fs::write(
        &mapping,
        "@prefix knowrob: <http://ias.cs.tum.edu/kb/knowrob.owl#> .\n\
         @prefix wasn: <https://w3id.org/wasn#> .\n\
         knowrob:Drawer wasn:mapsToClass .\n",
    )
    .unwrap();
    let run = assert_cmd::Command::cargo_bin("wasn")
        .unwrap()
        .arg("--memory")
        .arg("import-map")
        .arg(fixture("ias_semantic_map.owl"))
        .arg("--mapping")
        .arg(&mapping)
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    let stderr = String::from_utf8(run.stderr).unwrap();
    let position = format!("{}:3:", mapping.display());
    let at = stderr.find(&position).unwrap_or_else(|| panic!("{stderr}"));
    let column: String = stderr[at + position.len()..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    assert!(!column.is_empty(), "a column follows the line: {stderr}");
}
