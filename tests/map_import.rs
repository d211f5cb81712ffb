//! `wasn import-map` beyond the KnowRob 1 map: KnowRob 2's IAI
//! kitchen in SOMA and DUL, the bundled mapping chosen by the map's
//! namespaces, partial imports refused, and a map in an ontology of this
//! test's own read through its own pose query.

use assert_cmd::Command;
use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::vocab::{rdf, rdfs};
use oxigraph::model::{NamedNode, NamedOrBlankNode, Quad, Term};
use serde_json::{Value, json};
use std::collections::{BTreeSet, HashMap, HashSet};
use std::path::{Path, PathBuf};
use wasn::engine::{Config, Engine};
use wasn::session::{Session, Status};
use wasn::store::Store;
use wasn::vocab::{omrkf, wasn as w};

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

const IAI: &str = "http://knowrob.org/kb/v1/IAI-Kitchen.owl#";
const EX: &str = "http://example.org/iai#";

fn fixture(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(path)
}

fn iai(local: &str) -> NamedNode {
    NamedNode::new_unchecked(format!("{IAI}{local}"))
}

fn wasn() -> Command {
    let mut c = Command::cargo_bin("wasn").expect("binary built");
    c.env_remove("WASN_STORE");
    c
}

/// An import through the binary into a Turtle file: its exit status,
/// report, stderr and quads.
struct Import {
    ok: bool,
    code: Option<i32>,
    report: Value,
    stderr: String,
    quads: Vec<Quad>,
}

fn import(map: &Path, extra: &[&str]) -> Result<Import> {
    let out = tempfile::NamedTempFile::new()?;
    std::fs::remove_file(out.path())?;
    let run = wasn()
        .arg("import-map")
        .arg(map)
        .args(extra)
        .arg("-o")
        .arg(out.path())
        .output()?;
    let stderr = String::from_utf8(run.stderr)?;
    let report = serde_json::from_slice(&run.stdout).unwrap_or(Value::Null);
    let quads = match std::fs::read(out.path()) {
        Ok(bytes) => RdfParser::from_format(RdfFormat::Turtle)
            .for_slice(&bytes)
            .collect::<std::result::Result<Vec<_>, _>>()?,
        Err(_) => Vec::new(),
    };
    Ok(Import {
        ok: run.status.success(),
        code: run.status.code(),
        report,
        stderr,
        quads,
    })
}

/// The quads as `(s, p) → objects` and the weight of each reified triple.
struct Graph {
    objects: HashMap<(NamedNode, NamedNode), HashSet<Term>>,
    weights: HashMap<(NamedNode, NamedNode, NamedNode), f64>,
}

impl Graph {
    fn new(quads: &[Quad]) -> Self {
        let mut objects: HashMap<(NamedNode, NamedNode), HashSet<Term>> = HashMap::new();
        let mut reified = HashMap::new();
        let mut weight_of = HashMap::new();
        for q in quads {
            if q.predicate == rdf::REIFIES {
                reified.insert(q.subject.clone(), q.object.clone());
            } else if q.predicate == w::WEIGHT {
                if let Term::Literal(l) = &q.object {
                    weight_of.insert(q.subject.clone(), l.value().parse::<f64>().unwrap());
                }
            } else if let NamedOrBlankNode::NamedNode(s) = &q.subject {
                objects
                    .entry((s.clone(), q.predicate.clone()))
                    .or_default()
                    .insert(q.object.clone());
            }
        }
        let mut weights = HashMap::new();
        for (reifier, triple) in reified {
            let (Term::Triple(t), Some(w)) = (triple, weight_of.get(&reifier)) else {
                continue;
            };
            if let (NamedOrBlankNode::NamedNode(s), Term::NamedNode(o)) = (&t.subject, &t.object) {
                weights.insert((s.clone(), t.predicate.clone(), o.clone()), *w);
            }
        }
        Self { objects, weights }
    }

    fn class(&self, x: &NamedNode) -> Option<NamedNode> {
        let types = self.objects.get(&(x.clone(), rdf::TYPE.into_owned()))?;
        types.iter().find_map(|t| match t {
            Term::NamedNode(n) => Some(n.clone()),
            _ => None,
        })
    }

    fn weight(
        &self,
        s: &NamedNode,
        p: oxigraph::model::NamedNodeRef<'_>,
        o: &NamedNode,
    ) -> Option<f64> {
        self.weights
            .get(&(s.clone(), p.into_owned(), o.clone()))
            .copied()
    }

    /// What `x` is directly `omrkf:in`.
    fn outer(&self, x: &NamedNode) -> Vec<NamedNode> {
        self.weights
            .keys()
            .filter(|(s, p, _)| s == x && *p == omrkf::IN)
            .map(|(_, _, o)| o.clone())
            .collect()
    }
}

/// The named individuals of `class` in the source map, read from the map
/// itself (not from the import).
fn source_individuals(map: &Path, class: &str) -> Result<Vec<NamedNode>> {
    let quads = wasn::rdf_io::import_map::read_source(map)?;
    Ok(quads
        .iter()
        .filter(|q| q.predicate == rdf::TYPE)
        .filter(|q| matches!(&q.object, Term::NamedNode(c) if c.as_str() == class))
        .filter_map(|q| match &q.subject {
            NamedOrBlankNode::NamedNode(s) => Some(s.clone()),
            NamedOrBlankNode::BlankNode(_) => None,
        })
        .collect())
}

const SOMA: &str = "http://www.ease-crc.org/ont/SOMA.owl#";
/// OMRKF's class of parts (the library has no constant for it).
const OBJECT_PART: oxigraph::model::NamedNodeRef<'static> =
    oxigraph::model::NamedNodeRef::new_unchecked("https://w3id.org/wasn/omrkf#ObjectPart");

#[test]
fn the_iai_kitchen_becomes_furniture_and_parts_with_viewpoints() -> Result {
    let map = fixture("knowrob/iai_room_v1.owl");
    let got = import(&map, &[])?;
    assert!(got.ok, "{}", got.stderr);
    let g = Graph::new(&got.quads);
    for (class, omrkf_class) in [
        ("Drawer", omrkf::FURNITURE),
        ("Cupboard", omrkf::FURNITURE),
        ("Countertop", omrkf::FURNITURE),
        ("Dishwasher", omrkf::FURNITURE),
        ("Refrigerator", omrkf::FURNITURE),
        ("Stove", omrkf::FURNITURE),
        ("Door", OBJECT_PART),
        ("DesignedHandle", OBJECT_PART),
    ] {
        let individuals = source_individuals(&map, &format!("{SOMA}{class}"))?;
        assert!(!individuals.is_empty(), "the map has {class}s");
        for x in individuals {
            assert_eq!(g.class(&x), Some(omrkf_class.into_owned()), "{x} ({class})");
        }
    }
    assert_eq!(got.report["skipped"], 0, "{}", got.report);
    assert_eq!(got.report["unmapped_classes"], json!({}));
    // Every piece of furniture can be reached: it has a viewpoint, or is
    // (through its wholes) in something that has one.
    let viewpoint = |x: &NamedNode| {
        g.objects
            .get(&(x.clone(), omrkf::NEAR.into_owned()))
            .into_iter()
            .flatten()
            .any(|v| matches!(v, Term::NamedNode(v) if g.class(v) == Some(omrkf::TOPOLOGICAL_NODE.into_owned())))
    };
    let mut viewpoints = 0;
    for x in g.objects.keys().map(|(s, _)| s).collect::<BTreeSet<_>>() {
        if g.class(x) != Some(omrkf::FURNITURE.into_owned()) {
            continue;
        }
        let mut at = vec![x.clone()];
        while !at.iter().any(viewpoint) {
            at = at.iter().flat_map(|y| g.outer(y)).collect();
            assert!(!at.is_empty(), "{x} is in nothing with a viewpoint");
        }
        viewpoints += usize::from(viewpoint(x));
    }
    assert_eq!(Some(viewpoints as u64), got.report["viewpoints"].as_u64());
    // The sink block, placed by its localization chain, has its own.
    assert!(viewpoint(&iai("kitchen_sink_block")));
    Ok(())
}

#[test]
fn the_iai_part_structure_is_kept() -> Result {
    let g = Graph::new(&import(&fixture("knowrob/iai_room_v1.owl"), &[])?.quads);
    let part_of = |part: &str, whole: &str| g.weight(&iai(part), omrkf::IN, &iai(whole));
    // Handles in their drawers, drawers in their block, a door in its
    // appliance and its handle in the door: SOMA:hasPhysicalComponent,
    // trusted like structure.
    for (part, whole) in [
        ("drawer_sinkblock_upper_handle", "drawer_sinkblock_upper"),
        ("drawer_oven_left_handle", "drawer_oven_left"),
        ("drawer_sinkblock_upper", "kitchen_sink_block"),
        ("drawer_island_right_lower", "kitchen_island"),
        (
            "drawer_sinkblock_dishwasher_door",
            "drawer_sinkblock_dishwasher",
        ),
        (
            "drawer_sinkblock_dishwasher_handle",
            "drawer_sinkblock_dishwasher_door",
        ),
    ] {
        assert_eq!(part_of(part, whole), Some(0.9), "{part} in {whole}");
    }
    // A hinge: knowrob:hingedTo, as near.
    assert_eq!(
        g.weight(
            &iai("drawer_sinkblock_dishwasher"),
            omrkf::NEAR,
            &iai("drawer_sinkblock_dishwasher_door")
        ),
        Some(0.8)
    );
    // Every drawer with a handle in the map keeps it.
    let quads = wasn::rdf_io::import_map::read_source(&fixture("knowrob/iai_room_v1.owl"))?;
    let component = NamedNode::new(format!("{SOMA}hasPhysicalComponent"))?;
    let handles: BTreeSet<NamedNode> = source_individuals(
        &fixture("knowrob/iai_room_v1.owl"),
        &format!("{SOMA}DesignedHandle"),
    )?
    .into_iter()
    .collect();
    let mut checked = 0;
    for q in quads.iter().filter(|q| q.predicate == component) {
        let (NamedOrBlankNode::NamedNode(whole), Term::NamedNode(part)) = (&q.subject, &q.object)
        else {
            continue;
        };
        if handles.contains(part) {
            assert_eq!(g.weight(part, omrkf::IN, whole), Some(0.9), "{part}");
            checked += 1;
        }
    }
    assert!(checked >= 10, "{checked} handles");
    Ok(())
}

/// The IAI kitchen and this test's objects, loaded into a fresh store.
fn iai_store() -> Result<Store> {
    let got = import(&fixture("knowrob/iai_room_v1.owl"), &[])?;
    assert!(got.ok, "{}", got.stderr);
    let store = Store::in_memory()?;
    let mut ttl = Vec::new();
    wasn::rdf_io::write_turtle(&got.quads, &[], &mut ttl)?;
    store.load_turtle("iai.ttl", std::str::from_utf8(&ttl)?)?;
    store.load_turtle(
        "iai_objects.ttl",
        &std::fs::read_to_string(fixture("knowrob/iai_objects.ttl"))?,
    )?;
    Ok(store)
}

#[test]
fn the_imported_iai_kitchen_validates_and_answers_a_goal() -> Result {
    let dir = tempfile::tempdir()?;
    let store = dir.path().join("s");
    let run = |args: &[&str]| -> Result<std::process::Output> {
        Ok(wasn().arg("--store").arg(&store).args(args).output()?)
    };
    let map = fixture("knowrob/iai_room_v1.owl");
    let objects = fixture("knowrob/iai_objects.ttl");
    assert!(
        run(&["import-map", map.to_str().unwrap()])?
            .status
            .success()
    );
    assert!(run(&["load", objects.to_str().unwrap()])?.status.success());
    let validate = run(&["validate"])?;
    assert!(
        validate.status.success(),
        "{}",
        String::from_utf8_lossy(&validate.stdout)
    );
    let goal = format!("{EX}Tray_1");
    let at = format!("{IAI}pancake_table-viewpoint");
    let answer = run(&["recommend", "--goal", &goal, "--at", &at])?;
    assert!(
        answer.status.success(),
        "{}",
        String::from_utf8_lossy(&answer.stderr)
    );
    let text = String::from_utf8(answer.stdout)?;
    assert!(text.contains("searching"), "{text}");
    assert!(
        text.contains("drawer_oven_lower"),
        "its drawer is a subgoal: {text}"
    );
    Ok(())
}

#[test]
fn following_the_recommendations_finds_our_objects_in_the_iai_kitchen() -> Result {
    let store = iai_store()?;
    // (object, the drawer it is in, the viewpoint it is seen from): the
    // robot starts at the pancake table, follows every goto, and sees the
    // object only from the viewpoint of its drawer's outermost whole.
    for (object, drawer, seen_from) in [
        ("Tray_1", "drawer_oven_lower", "drawer_oven_lower"),
        ("Whisk_1", "drawer_sinkblock_upper", "kitchen_sink_block"),
        ("Sieve_1", "drawer_island_middle_upper", "kitchen_island"),
    ] {
        let mut s = Session::new(Engine::new(&store, Config::default())?, false)?;
        let mut send = |v: Value| s.handle_line(&v.to_string());
        let target = format!("{EX}{object}");
        let viewpoint = format!("{IAI}{seen_from}-viewpoint");
        let mut at = format!("{IAI}pancake_table-viewpoint");
        let mut r = send(json!({"op":"goal","target":target,"at":at}));
        let subgoals: Vec<String> = r
            .step
            .iter()
            .flat_map(|s| s.explanation.subgoals.iter().map(|g| g.as_str().to_owned()))
            .collect();
        assert!(
            subgoals.contains(&format!("{IAI}{drawer}")),
            "{object}: {subgoals:?}"
        );
        let mut steps = Vec::new();
        for _ in 0..16 {
            if r.status != Status::Searching {
                break;
            }
            let rec = r
                .step
                .as_ref()
                .and_then(|s| s.recommendation.clone())
                .ok_or("searching without a recommendation")?;
            let action = rec.action.as_str().to_owned();
            let aim = rec.target.as_str().to_owned();
            steps.push(format!("{action} {aim}"));
            let mut objects = Vec::new();
            if action.ends_with("#goto") {
                assert!(aim.ends_with("-viewpoint"), "goto a place: {aim}");
                at = aim;
            } else if at == viewpoint {
                // Look at the whole the drawer is in (or the drawer), then
                // (the robot policy) check the sighting on the object.
                let looked_at = [seen_from, drawer].map(|l| format!("{IAI}{l}"));
                assert!(
                    looked_at.contains(&aim) || aim == target,
                    "{object}: look at its furniture or the object: {aim}"
                );
                objects.push(target.clone());
            }
            r = send(json!({"op":"observe","at":at,"objects":objects}));
        }
        assert_eq!(r.status, Status::GoalReached, "{object}: {steps:#?}");
        assert_eq!(at, viewpoint, "{object}");
    }
    Ok(())
}

#[test]
fn the_bundled_mapping_is_chosen_by_the_maps_namespaces() -> Result {
    for (map, chosen) in [
        ("knowrob/iai_room_v1.owl", "soma"),
        ("knowrob/ias_semantic_map.owl", "knowrob"),
    ] {
        let got = import(&fixture(map), &[])?;
        assert!(got.ok, "{map}: {}", got.stderr);
        assert!(
            got.stderr.contains(&format!("bundled {chosen} mapping")),
            "{map}: {}",
            got.stderr
        );
    }
    // A map in namespaces no bundled mapping knows: an error naming them.
    let got = import(&fixture("map/home.ttl"), &[])?;
    assert_eq!(got.code, Some(2));
    assert!(
        got.stderr.contains("no bundled mapping fits"),
        "{}",
        got.stderr
    );
    assert!(
        got.stderr.contains("<http://example.org/home-onto#>"),
        "{}",
        got.stderr
    );
    assert!(got.quads.is_empty(), "nothing written");
    Ok(())
}

#[test]
fn an_import_that_maps_nothing_lists_what_it_skipped_and_writes_nothing() -> Result {
    let dir = tempfile::tempdir()?;
    let store = dir.path().join("s");
    // The KnowRob 1 mapping on the KnowRob 2 map: no class in common.
    let run = wasn()
        .arg("--store")
        .arg(&store)
        .arg("import-map")
        .arg(fixture("knowrob/iai_room_v1.owl"))
        .arg("--mapping")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("ontology/knowrob-mapping.ttl"))
        .output()?;
    assert_eq!(run.status.code(), Some(1));
    let stderr = String::from_utf8(run.stderr)?;
    let report: Value = serde_json::from_slice(&run.stdout)?;
    assert_eq!(report["individuals"], json!({}));
    let handles = source_individuals(
        &fixture("knowrob/iai_room_v1.owl"),
        &format!("{SOMA}DesignedHandle"),
    )?
    .len();
    let class = format!("{SOMA}DesignedHandle");
    assert_eq!(report["unmapped_classes"][&class], handles);
    assert!(
        stderr.contains(&format!("{handles:>5}  <{class}>")),
        "grouped by class with counts: {stderr}"
    );
    assert!(stderr.contains("nothing written"), "{stderr}");
    let export = wasn()
        .arg("--store")
        .arg(&store)
        .args(["export", "--format", "nquads"])
        .output()?;
    assert!(export.status.success());
    assert!(export.stdout.is_empty(), "the store is unchanged");
    Ok(())
}

#[test]
fn a_partial_import_is_refused_unless_allowed() -> Result {
    let dir = tempfile::tempdir()?;
    let mapping = dir.path().join("drawers.ttl");
    std::fs::copy(fixture("map/drawers-only.ttl"), &mapping)?;
    let map = fixture("knowrob/iai_room_v1.owl");
    let refused = import(&map, &["--mapping", mapping.to_str().unwrap()])?;
    assert_eq!(refused.code, Some(1), "{}", refused.stderr);
    assert!(refused.quads.is_empty(), "nothing written");
    let drawers = source_individuals(&map, &format!("{SOMA}Drawer"))?.len();
    assert_eq!(
        refused.report["individuals"],
        json!({"https://w3id.org/wasn/omrkf#Furniture": drawers})
    );
    let skipped = refused.report["skipped"].as_u64().unwrap_or(0) as usize;
    assert!(skipped > drawers, "{}", refused.report);
    let allowed = import(
        &map,
        &["--mapping", mapping.to_str().unwrap(), "--allow-partial"],
    )?;
    assert!(allowed.ok, "{}", allowed.stderr);
    assert!(
        allowed.stderr.contains("--allow-partial"),
        "{}",
        allowed.stderr
    );
    let g = Graph::new(&allowed.quads);
    assert_eq!(
        g.class(&iai("drawer_sinkblock_upper")),
        Some(omrkf::FURNITURE.into_owned())
    );
    Ok(())
}

#[test]
fn a_map_in_an_ontology_of_our_own_imports_through_its_own_pose_query() -> Result {
    let got = import(
        &fixture("map/home.ttl"),
        &[
            "--mapping",
            fixture("map/home-mapping.ttl").to_str().unwrap(),
        ],
    )?;
    assert!(got.ok, "{}", got.stderr);
    assert!(!got.stderr.contains("bundled"), "{}", got.stderr);
    let g = Graph::new(&got.quads);
    let home = |l: &str| NamedNode::new_unchecked(format!("http://example.org/home-map#{l}"));
    assert_eq!(g.class(&home("hall")), Some(omrkf::ROOM.into_owned()));
    assert_eq!(g.class(&home("bench")), Some(omrkf::FURNITURE.into_owned()));
    // A subclass the map declares follows its mapped superclass.
    assert_eq!(
        g.class(&home("tallCabinet")),
        Some(omrkf::FURNITURE.into_owned())
    );
    assert_eq!(g.class(&home("knob")), Some(OBJECT_PART.into_owned()));
    assert_eq!(
        g.weight(&home("knob"), omrkf::IN, &home("tallCabinet")),
        Some(0.85)
    );
    // Both top-level pieces have a viewpoint in the hall; the part has none.
    for x in ["bench", "tallCabinet"] {
        let vp = NamedNode::new_unchecked(format!("{}-viewpoint", home(x).as_str()));
        assert_eq!(g.weight(&home(x), omrkf::NEAR, &vp), Some(0.8), "{x}");
        assert_eq!(g.weight(&vp, omrkf::IN, &home("hall")), Some(0.9), "{x}");
    }
    assert_eq!(got.report["viewpoints"], 2);
    assert_eq!(got.report["links"], 1);
    // The marker's class is a subclass of an ignored one: left out, and
    // not counted as skipped.
    assert_eq!(g.class(&home("marker1")), None);
    assert_eq!(
        (
            got.report["ignored"].as_u64(),
            got.report["skipped"].as_u64()
        ),
        (Some(1), Some(0))
    );
    // The query's ?label names what the map labels no other way.
    let label = |x: &str| g.objects.get(&(home(x), rdfs::LABEL.into_owned())).cloned();
    assert_eq!(
        label("bench"),
        Some(HashSet::from([Term::from(
            oxigraph::model::Literal::new_simple_literal("hall bench")
        )]))
    );
    Ok(())
}

#[test]
fn a_bad_pose_query_or_a_retired_pose_setting_is_an_error() -> Result {
    for (case, expected) in [
        ("no-y", "it lacks ?y"),
        ("ask", "is not a SELECT"),
        // Positioned in the query, with the fix the user's queries get.
        (
            "syntax",
            "does not parse (line:column of the query): invalid SPARQL: error at 2:",
        ),
        ("syntax", "prefix `hm:` is not declared"),
        (
            "retired",
            "wasn:poseMatrix is retired; read poses with a wasn:poseQuery",
        ),
    ] {
        let mapping = fixture(&format!("map/bad-{case}.ttl"));
        let got = import(
            &fixture("map/home.ttl"),
            &["--mapping", mapping.to_str().unwrap()],
        )?;
        assert_eq!(got.code, Some(2), "{case}");
        assert!(got.stderr.contains(expected), "{case}: {}", got.stderr);
        assert!(
            got.stderr.contains(&mapping.display().to_string()),
            "{case} names the mapping: {}",
            got.stderr
        );
        assert!(got.quads.is_empty(), "{case}: nothing written");
    }
    Ok(())
}

#[test]
fn the_ias_import_is_the_same_as_before_the_pose_query() -> Result {
    // tests/fixtures/knowrob/ias_import.ttl was written by `wasn import-map`
    // before poses were read by a query (commit 27c2913).
    let got = import(&fixture("knowrob/ias_semantic_map.owl"), &[])?;
    assert!(got.ok, "{}", got.stderr);
    // Poses, matrices, time points and walls are ignored by the mapping:
    // nothing is skipped unawares.
    assert_eq!(got.report["skipped"], 0, "{}", got.report);
    let before = wasn::rdf_io::diff::read_graph(&fixture("knowrob/ias_import.ttl"))?;
    assert!(wasn::rdf_io::diff::isomorphic(&got.quads, &before)?);
    Ok(())
}
