//! Every IRI constant in `src/vocab.rs` is declared in `ontology/`, every
//! term there has a label and a comment, and every query file parses and is
//! embedded.

use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::{NamedNode, NamedOrBlankNode, Term, vocab::rdf, vocab::rdfs};
use std::collections::{BTreeSet, HashMap};
use wasn::vocab::{omrkf, wasn as w};

fn subjects(text: &str) -> HashMap<NamedNode, BTreeSet<NamedNode>> {
    let mut out: HashMap<NamedNode, BTreeSet<NamedNode>> = HashMap::new();
    for quad in RdfParser::from_format(RdfFormat::Turtle).for_slice(text) {
        let quad = quad.expect("the ontology parses");
        if let NamedOrBlankNode::NamedNode(s) = quad.subject {
            out.entry(s).or_default().insert(quad.predicate);
        }
    }
    out
}

#[test]
fn every_constant_is_declared_with_a_type_label_and_comment() {
    for (text, consts) in [
        (wasn::vocab::OMRKF_TTL, omrkf::ALL),
        (wasn::vocab::WASN_TTL, w::ALL),
    ] {
        let declared = subjects(text);
        for c in consts {
            let props = declared
                .get(&c.into_owned())
                .unwrap_or_else(|| panic!("{c} is not declared in the ontology"));
            for needed in [rdf::TYPE, rdfs::LABEL, rdfs::COMMENT] {
                assert!(props.contains(&needed.into_owned()), "{c} lacks {needed}");
            }
        }
    }
}

#[test]
fn every_declared_term_has_a_label_and_a_comment() {
    for text in [wasn::vocab::OMRKF_TTL, wasn::vocab::WASN_TTL] {
        for quad in RdfParser::from_format(RdfFormat::Turtle).for_slice(text) {
            let quad = quad.unwrap();
            if quad.predicate != rdf::TYPE {
                continue;
            }
            let Term::NamedNode(class) = &quad.object else {
                continue;
            };
            let declaring = class.as_str().starts_with("http://www.w3.org/2002/07/owl#");
            if let (true, NamedOrBlankNode::NamedNode(s)) = (declaring, &quad.subject) {
                let props = &subjects(text)[s];
                assert!(
                    props.contains(&rdfs::LABEL.into_owned()),
                    "{s} has no label"
                );
                assert!(
                    props.contains(&rdfs::COMMENT.into_owned()),
                    "{s} has no comment"
                );
            }
        }
    }
}

#[test]
fn every_query_file_parses_and_is_embedded() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("queries");
    let embedded: BTreeSet<&str> = wasn::store::Query::ALL.iter().map(|q| q.file()).collect();
    let mut on_disk = BTreeSet::new();
    // A store profile's counterparts live in a folder of their own
    // (`queries/reification/`), named by their path below `queries/`.
    let mut paths: Vec<std::path::PathBuf> = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            paths.extend(std::fs::read_dir(&path).unwrap().map(|e| e.unwrap().path()));
        } else {
            paths.push(path);
        }
    }
    for path in paths {
        let name = path
            .strip_prefix(&dir)
            .unwrap()
            .to_str()
            .unwrap()
            .to_owned();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with('#'),
            "{name} needs a header comment (inputs, outputs)"
        );
        assert!(
            text.contains("Inputs:") && text.contains("Output"),
            "{name}: the header says its inputs and outputs"
        );
        // An update template (`.ru`) is parsed as an update; it is
        // embedded by the module that fills it (`src/store/weights/learn.rs`).
        if name.ends_with(".ru") {
            let _ = oxigraph::sparql::SparqlEvaluator::new()
                .parse_update(&text)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            continue;
        }
        let _ = oxigraph::sparql::SparqlEvaluator::new()
            .parse_query(&text)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        on_disk.insert(name);
    }
    let on_disk: BTreeSet<&str> = on_disk.iter().map(String::as_str).collect();
    assert_eq!(on_disk, embedded, "queries/ and store::Query::ALL differ");
}
