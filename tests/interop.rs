//! Export profiles: each one loads back as the same weighted graph, and an
//! independent reader (rdflib) sees the store's weights.

use std::path::Path;
use wasn::rdf_io::profile::{self as interop, Profile};
use wasn::store::{ExportFormat, LoadSource, Store};

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

const PROFILES: [Profile; 6] = [
    Profile::Rdf12,
    Profile::RdfStar,
    Profile::Owl,
    Profile::Reification,
    Profile::Jsonld,
    Profile::JsonldOwl,
];

/// The milk example after one episode, so reifiers carry provenance too.
fn learned_store() -> Result<Store> {
    let store = Store::in_memory()?;
    let kb = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/milk/kb.ttl");
    store.load_turtle("kb.ttl", &std::fs::read_to_string(kb)?)?;
    let engine = wasn::engine::Engine::new(
        &store,
        wasn::engine::Config {
            policy: wasn::engine::Policy::Paper,
            ..wasn::engine::Config::default()
        },
    )?;
    let mut session = wasn::session::Session::new(engine, true)?;
    for line in [
        r#"{"op":"goal","target":"http://example.org/home#Milk_1","at":"http://example.org/home#Node_1"}"#,
        r#"{"op":"observe","at":"http://example.org/home#Node_2","objects":["http://example.org/home#Milk_1"]}"#,
        r#"{"op":"outcome","success":true}"#,
    ] {
        assert_ne!(
            session.handle_line(line).status,
            wasn::session::Status::Error
        );
    }
    drop(session);
    Ok(store)
}

/// [`learned_store`] and an episode under the robot policy, which leaves a
/// sighting (a weighted reifier with a type and properties of its own) of
/// the coffee recognised at Node_1.
fn sighted_store() -> Result<Store> {
    let store = learned_store()?;
    let engine = wasn::engine::Engine::new(&store, wasn::engine::Config::default())?;
    let mut session = wasn::session::Session::new(engine, true)?;
    for line in [
        r#"{"op":"goal","target":"http://example.org/home#Milk_1","at":"http://example.org/home#Node_1","objects":["http://example.org/home#Coffee_1"]}"#,
        r#"{"op":"outcome","success":false}"#,
    ] {
        assert_ne!(
            session.handle_line(line).status,
            wasn::session::Status::Error
        );
    }
    drop(session);
    let sightings = store.default_graph_quads(
        None,
        Some(&wasn::vocab::wasn::SIGHTING_OF.into_owned()),
        None,
    )?;
    assert_eq!(sightings.len(), 1, "{sightings:?}");
    Ok(store)
}

fn exported(store: &Store, profile: Profile) -> Result<Vec<u8>> {
    let quads = store.default_graph_quads(None, None, None)?;
    let mut out = Vec::new();
    interop::export(&quads, profile, &mut out)?;
    Ok(out)
}

/// The store's knowledge base as N-Triples with every named reifier made
/// blank: what the RDF-star profile, which cannot name reifiers, keeps.
fn with_blank_reifiers(store: &Store) -> Result<String> {
    use oxigraph::model::{BlankNode, NamedOrBlankNode, Term, Triple};
    use std::collections::HashMap;
    let quads = store.default_graph_quads(None, None, None)?;
    let mut blank: HashMap<NamedOrBlankNode, BlankNode> = HashMap::new();
    for q in &quads {
        if q.predicate == oxigraph::model::vocab::rdf::REIFIES {
            if let NamedOrBlankNode::NamedNode(_) = &q.subject {
                blank.entry(q.subject.clone()).or_default();
            }
        }
    }
    let mut out = Vec::new();
    let mut w = oxigraph::io::RdfSerializer::from_format(oxigraph::io::RdfFormat::NTriples)
        .for_writer(&mut out);
    for q in &quads {
        let subject: NamedOrBlankNode = match blank.get(&q.subject) {
            Some(b) => b.clone().into(),
            None => q.subject.clone(),
        };
        let object = match &q.object {
            Term::NamedNode(n) => match blank.get(&n.clone().into()) {
                Some(b) => b.clone().into(),
                None => q.object.clone(),
            },
            other => other.clone(),
        };
        w.serialize_triple(&Triple::new(subject, q.predicate.clone(), object))?;
    }
    w.finish()?;
    Ok(String::from_utf8(out)?)
}

fn ntriples(store: &Store) -> Result<String> {
    let mut out = Vec::new();
    store.export(ExportFormat::Ntriples, &mut out)?;
    Ok(String::from_utf8(out)?)
}

#[test]
fn every_profile_round_trips_to_the_same_weighted_graph() -> Result {
    let store = sighted_store()?;
    let original = ntriples(&store)?;
    let weights = interop::weights(&store.default_graph_quads(None, None, None)?);
    assert!(weights.len() >= 22, "the example's weights are there");
    for profile in PROFILES {
        let bytes = exported(&store, profile)?;
        let fresh = Store::in_memory()?;
        fresh.load_with(
            vec![LoadSource {
                name: format!("export-{profile:?}"),
                reader: Box::new(bytes.as_slice()),
                format: interop::format(profile),
            }],
            |q| interop::import(q, profile),
        )?;
        let back = ntriples(&fresh)?;
        let expected = if profile == Profile::RdfStar {
            with_blank_reifiers(&store)?
        } else {
            original.clone()
        };
        assert!(
            wasn::rdf_io::diff::isomorphic_nquads(&expected, &back)?,
            "{profile:?} does not round-trip"
        );
        // No weight lost on the way (JSON-LD included).
        let again = interop::weights(&fresh.default_graph_quads(None, None, None)?);
        assert_eq!(weights, again, "{profile:?} lost or changed a weight");
    }
    Ok(())
}

#[test]
fn profiles_write_what_their_tools_expect() -> Result {
    let store = learned_store()?;
    let star = String::from_utf8(exported(&store, Profile::RdfStar)?)?;
    // A quoted triple as the subject of its weight, as Turtle-star has it.
    let quoted =
        "<< <http://example.org/home#Milk_1> omrkf:right <http://example.org/home#Cocoball_1> >>";
    let at = star
        .find(quoted)
        .expect("the weighted edge is a quoted triple");
    let statement = star[at..].split(".\n").next().unwrap_or_default();
    // 0.77 + 0.1·(1 − 0.77), eq. (12) after the episode.
    assert!(statement.contains("wasn:weight \"0.793\""), "{statement}");
    assert!(
        !star.contains('~') && !star.contains("{|"),
        "no RDF 1.2 syntax"
    );
    let owl = String::from_utf8(exported(&store, Profile::Owl)?)?;
    assert!(owl.contains("owl:Axiom") && owl.contains("owl:annotatedSource"));
    assert!(owl.contains("wasn:weight a owl:AnnotationProperty"));
    let reif = String::from_utf8(exported(&store, Profile::Reification)?)?;
    assert!(reif.contains("rdf:Statement") && !reif.contains("rdf:reifies"));
    for profile in [Profile::Jsonld, Profile::JsonldOwl] {
        let json: serde_json::Value = serde_json::from_slice(&exported(&store, profile)?)?;
        assert!(json.is_array(), "{profile:?} writes JSON-LD");
        assert!(
            !json.to_string().contains("reifies"),
            "no triple terms in JSON-LD"
        );
    }
    Ok(())
}

/// Runs rdflib (a reader nobody on this project wrote) on the reification
/// and owl profiles, in Turtle and in JSON-LD, and compares the weights it
/// sees with the store's.
#[test]
fn rdflib_reads_the_stores_weights() -> Result {
    let probe = std::process::Command::new(wasn::workload::tools::python())
        .args(["-c", "import rdflib"])
        .output();
    if !matches!(&probe, Ok(o) if o.status.success()) {
        panic!(
            "this test needs Python's rdflib: `pip install rdflib` (or `apt-get install python3-rdflib`); `bash scripts/setup-tests.sh` installs it"
        );
    }
    let store = learned_store()?;
    let expected = interop::weights(&store.default_graph_quads(None, None, None)?);
    let dir = tempfile::tempdir()?;
    for (profile, s, p, o) in [
        (
            Profile::Reification,
            "RDF.subject",
            "RDF.predicate",
            "RDF.object",
        ),
        (
            Profile::Owl,
            "OWL.annotatedSource",
            "OWL.annotatedProperty",
            "OWL.annotatedTarget",
        ),
        (
            Profile::Jsonld,
            "RDF.subject",
            "RDF.predicate",
            "RDF.object",
        ),
        (
            Profile::JsonldOwl,
            "OWL.annotatedSource",
            "OWL.annotatedProperty",
            "OWL.annotatedTarget",
        ),
    ] {
        let syntax = if matches!(profile, Profile::Jsonld | Profile::JsonldOwl) {
            "json-ld"
        } else {
            "turtle"
        };
        let file = dir.path().join(format!("{profile:?}.data"));
        std::fs::write(&file, exported(&store, profile)?)?;
        let script = format!(
            "import json, sys, rdflib\n\
             from rdflib.namespace import RDF, OWL\n\
             g = rdflib.Graph(); g.parse(sys.argv[1], format=sys.argv[2])\n\
             W = rdflib.URIRef('https://w3id.org/wasn#weight')\n\
             out = {{}}\n\
             for n, w in g.subject_objects(W):\n\
             \x20   t = (g.value(n, {s}), g.value(n, {p}), g.value(n, {o}))\n\
             \x20   out[' '.join(x.n3() for x in t)] = float(w)\n\
             print(json.dumps(out))\n"
        );
        let run = std::process::Command::new(wasn::workload::tools::python())
            .arg("-c")
            .arg(&script)
            .arg(&file)
            .arg(syntax)
            .output()?;
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let seen: std::collections::BTreeMap<String, f64> = serde_json::from_slice(&run.stdout)?;
        assert_eq!(seen.len(), expected.len(), "{profile:?}");
        for (triple, w) in &expected {
            assert_eq!(seen.get(triple), Some(w), "{profile:?}: {triple}");
        }
    }
    Ok(())
}

/// Loads the owl profile with the OWL API (Debian's libowlapi-java, as
/// Protégé does) and compares the annotated object property assertions
/// with the store's weights.
#[test]
fn the_owl_api_sees_every_weight_on_its_assertion() -> Result {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let classpath = std::process::Command::new("bash")
        .arg(root.join("scripts/owlapi-classpath.sh"))
        .output()?;
    let classpath = String::from_utf8(classpath.stdout)?.trim().to_owned();
    let javac = std::process::Command::new("javac").arg("-version").output();
    if classpath.is_empty() || !classpath.contains("owlapi") || javac.is_err() {
        panic!(
            "this test needs the OWL API and a JDK: `apt-get install -y libowlapi-java default-jdk-headless`; `bash scripts/setup-tests.sh` installs them"
        );
    }
    let dir = tempfile::tempdir()?;
    let compiled = std::process::Command::new("javac")
        .arg("-cp")
        .arg(&classpath)
        .arg("-d")
        .arg(dir.path())
        .arg(root.join("tests/java/CountWeights.java"))
        .output()?;
    assert!(
        compiled.status.success(),
        "{}",
        String::from_utf8_lossy(&compiled.stderr)
    );
    let store = learned_store()?;
    let expected = interop::weights(&store.default_graph_quads(None, None, None)?);
    let file = dir.path().join("kb.ttl");
    std::fs::write(&file, exported(&store, Profile::Owl)?)?;
    let run = std::process::Command::new("java")
        .arg("-cp")
        .arg(format!("{classpath}:{}", dir.path().display()))
        .arg("CountWeights")
        .arg(&file)
        .output()?;
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = String::from_utf8(run.stdout)?;
    let mut seen = std::collections::BTreeMap::new();
    for line in text
        .lines()
        .filter(|l| l.starts_with("ObjectPropertyAssertion"))
    {
        let mut parts = line.split('\t');
        let (_, edge, w) = (parts.next(), parts.next().unwrap(), parts.next().unwrap());
        seen.insert(edge.to_owned(), w.parse::<f64>()?);
    }
    assert!(
        text.contains(&format!("annotated {}", expected.len())),
        "{text}"
    );
    assert_eq!(
        seen, expected,
        "the OWL API sees other weights than the store"
    );
    Ok(())
}

/// `ontology/shapes.ttl` under pyshacl (a SHACL engine nobody on this
/// project wrote) agrees with `wasn validate` on a good and a bad KB.
#[test]
fn pyshacl_agrees_with_validate_on_the_shapes() -> Result {
    let probe = std::process::Command::new(wasn::workload::tools::python())
        .args(["-c", "import pyshacl"])
        .output();
    if !matches!(&probe, Ok(o) if o.status.success()) {
        panic!(
            "this test needs pyshacl: `pip install pyshacl`; `bash scripts/setup-tests.sh` installs it"
        );
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir()?;
    let script = "import sys, pyshacl, rdflib\n\
                  data = rdflib.Graph(); data.parse(sys.argv[1], format='turtle')\n\
                  ont = rdflib.Graph(); ont.parse(sys.argv[2], format='turtle')\n\
                  shapes = rdflib.Graph(); shapes.parse(sys.argv[3], format='turtle')\n\
                  ok, report, _ = pyshacl.validate(data, shacl_graph=shapes, ont_graph=ont, inference='none')\n\
                  n = len(set(report.subjects(rdflib.RDF.type, rdflib.URIRef('http://www.w3.org/ns/shacl#ValidationResult'))))\n\
                  print(ok, n)\n";
    // (Out-of-range weights no write path admits any more; validate's
    // weight shape is pinned by a unit test on a store written raw.)
    for (kb, expected) in [
        (root.join("examples/milk/kb.ttl"), 0usize),
        (root.join("tests/fixtures/errors/invalid_kb.ttl"), 2),
    ] {
        let store = Store::in_memory()?;
        store.load_turtle("kb.ttl", &std::fs::read_to_string(&kb)?)?;
        let problems = store.validate()?;
        assert_eq!(problems.len(), expected, "{problems:?}");
        // rdflib reads RDF 1.1: both graphs go in the reification profile.
        let data = dir.path().join("data.ttl");
        std::fs::write(&data, exported(&store, Profile::Reification)?)?;
        let ontology_quads =
            interop::default_graph(store.graph_quads(&wasn::store::ONTOLOGY_GRAPH.into_owned())?);
        let mut ontology = Vec::new();
        interop::export(&ontology_quads, Profile::Reification, &mut ontology)?;
        let ont = dir.path().join("ontology.ttl");
        std::fs::write(&ont, ontology)?;
        let run = std::process::Command::new(wasn::workload::tools::python())
            .arg("-c")
            .arg(script)
            .arg(&data)
            .arg(&ont)
            .arg(root.join("ontology/shapes.ttl"))
            .output()?;
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let out = String::from_utf8(run.stdout)?;
        let conforms = if expected == 0 { "True" } else { "False" };
        assert_eq!(
            out.trim(),
            format!("{conforms} {expected}"),
            "{}",
            kb.display()
        );
    }
    Ok(())
}

/// Apache Jena's `riot` (Debian's libapache-jena-java) reads the rdf-star
/// profile and sees the store's weights on the quoted triples.
#[test]
fn jena_riot_reads_the_rdf_star_weights() -> Result {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir()?;
    let classpath = std::process::Command::new("bash")
        .arg(root.join("scripts/jena-classpath.sh"))
        .arg(dir.path().join("jena"))
        .output()?;
    let classpath = String::from_utf8(classpath.stdout)?.trim().to_owned();
    if !classpath.contains("jena-arq") {
        panic!(
            "this test needs Apache Jena: `apt-get install -y libapache-jena-java default-jdk-headless`; `bash scripts/setup-tests.sh` installs it"
        );
    }
    let store = learned_store()?;
    let expected = interop::weights(&store.default_graph_quads(None, None, None)?);
    let file = dir.path().join("kb.ttl");
    std::fs::write(&file, exported(&store, Profile::RdfStar)?)?;
    let run = std::process::Command::new("java")
        .arg("-cp")
        .arg(&classpath)
        .arg("riotcmd.riot")
        .arg("--syntax=turtle")
        .arg("--output=nt")
        .arg(&file)
        .output()?;
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let weight = "> <https://w3id.org/wasn#weight> \"";
    let mut seen = std::collections::BTreeMap::new();
    for line in String::from_utf8(run.stdout)?.lines() {
        let Some(rest) = line.strip_prefix("<< ") else {
            continue;
        };
        let Some((triple, tail)) = rest.split_once(" >") else {
            continue;
        };
        if let Some(value) = tail.strip_prefix(weight) {
            let v: f64 = value.split('"').next().unwrap_or("").parse()?;
            seen.insert(triple.to_owned(), v);
        }
    }
    assert_eq!(seen, expected, "riot sees other weights than the store");
    Ok(())
}

fn wasn_cli() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("wasn").expect("the binary is built")
}

fn milk_kb() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/milk/kb.ttl")
}

/// `wasn diff`: the same graph in Turtle, in N-Quads (other blank-node
/// labels) and in a store is the same; a changed weight is listed with
/// both values and exits 1.
#[test]
fn diff_tells_the_same_graph_from_a_changed_weight() -> Result {
    let dir = tempfile::tempdir()?;
    let store = dir.path().join("store");
    let nquads = dir.path().join("kb.nq");
    wasn_cli()
        .arg("--store")
        .arg(&store)
        .arg("load")
        .arg(milk_kb())
        .assert()
        .success();
    let exported = wasn_cli()
        .arg("--store")
        .arg(&store)
        .args(["export", "--format", "nquads"])
        .output()?;
    assert!(exported.status.success());
    std::fs::write(&nquads, &exported.stdout)?;
    let ttl = std::fs::read_to_string(milk_kb())?;
    assert!(ttl.contains("{|"), "the Turtle has anonymous reifiers");
    for (a, b) in [(milk_kb(), nquads.clone()), (milk_kb(), store.clone())] {
        let run = wasn_cli().arg("diff").arg(&a).arg(&b).output()?;
        let stdout = String::from_utf8(run.stdout)?;
        assert_eq!(run.status.code(), Some(0), "{stdout}");
        assert!(stdout.starts_with("same: "), "{stdout}");
    }
    wasn_cli()
        .arg("--store")
        .arg(&store)
        .arg("update")
        .arg(
            "DELETE { ?r wasn:weight ?w } INSERT { ?r wasn:weight 0.5 } WHERE { \
             ?r rdf:reifies <<( <http://example.org/home#Milk_1> omrkf:right <http://example.org/home#Cocoball_1> )>> ; \
             wasn:weight ?w }",
        )
        .assert()
        .success();
    let run = wasn_cli().arg("diff").arg(milk_kb()).arg(&store).output()?;
    let stdout = String::from_utf8(run.stdout)?;
    assert_eq!(run.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains(
            "weights changed (1):\n  <http://example.org/home#Milk_1> <https://w3id.org/wasn/omrkf#right> <http://example.org/home#Cocoball_1>: 0.77 → 0.5\n"
        ),
        "{stdout}"
    );
    assert!(
        !stdout.contains("triples only"),
        "nothing else differs: {stdout}"
    );
    // A file that does not parse is an error (exit 2), with its position.
    let broken = dir.path().join("broken.ttl");
    std::fs::write(
        &broken,
        "@prefix ex: <http://example.org/> .\nex:a ex:b .\n",
    )?;
    let run = wasn_cli().arg("diff").arg(&broken).arg(&nquads).output()?;
    assert_eq!(run.status.code(), Some(2));
    let stderr = String::from_utf8(run.stderr)?;
    assert!(stderr.contains("broken.ttl:2:"), "{stderr}");
    Ok(())
}

/// `wasn export --pretty` writes annotation blocks, and parses back as the
/// same graph as the plain export.
#[test]
fn pretty_turtle_is_the_same_graph_with_annotations() -> Result {
    let store = learned_store()?;
    let plain = ntriples(&store)?;
    let mut pretty = Vec::new();
    wasn::rdf_io::write_pretty_turtle(&store.default_graph_quads(None, None, None)?, &mut pretty)?;
    let text = String::from_utf8(pretty.clone())?;
    assert!(text.contains("{|"), "{text}");
    let back: Vec<oxigraph::model::Quad> =
        oxigraph::io::RdfParser::from_format(oxigraph::io::RdfFormat::Turtle)
            .for_slice(&pretty)
            .collect::<std::result::Result<_, _>>()?;
    let back: String = back.iter().map(|q| format!("{q} .\n")).collect();
    assert!(wasn::rdf_io::diff::isomorphic_nquads(&plain, &back)?);
    // The same through the command line.
    let dir = tempfile::tempdir()?;
    let dir_store = dir.path().join("store");
    wasn_cli()
        .arg("--store")
        .arg(&dir_store)
        .arg("load")
        .arg(milk_kb())
        .assert()
        .success();
    let out = dir.path().join("pretty.ttl");
    wasn_cli()
        .arg("--store")
        .arg(&dir_store)
        .args(["export", "--format", "turtle", "--pretty", "-o"])
        .arg(&out)
        .assert()
        .success();
    let text = std::fs::read_to_string(&out)?;
    assert!(
        text.contains("{|") && text.contains("wasn:weight 0.77 |}"),
        "{text}"
    );
    let run = wasn_cli().arg("diff").arg(milk_kb()).arg(&out).output()?;
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&run.stdout)
    );
    // --pretty is Turtle only.
    wasn_cli()
        .arg("--store")
        .arg(&dir_store)
        .args(["export", "--format", "nquads", "--pretty"])
        .assert()
        .code(2);
    Ok(())
}
