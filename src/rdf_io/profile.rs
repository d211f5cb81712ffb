//! Export profiles for tools that do not read RDF 1.2 reifiers yet, and
//! their import back into reifiers.
//!
//! | profile | weights as |
//! |---|---|
//! | `rdf12` | `s p o {| wasn:weight w |}` (RDF 1.2 reifiers, as stored) |
//! | `rdf-star` | `<< s p o >> wasn:weight w` (RDF-star as Jena, RDF4J, GraphDB read it) |
//! | `owl` | `owl:Axiom` with `owl:annotatedSource/Property/Target` (OWL 2 axiom annotations) |
//! | `reification` | `rdf:Statement` with `rdf:subject/predicate/object` (RDF 1.1) |
//! | `jsonld`, `jsonld-owl` | JSON-LD of the `reification` or `owl` form: JSON-LD has no triple terms |
//!
//! Architecture invariant: export → import through any profile gives back
//! the same weighted graph (`tests/interop.rs`); no IO here beyond writers.

use crate::store::statement::Form;
use crate::vocab::wasn;
use oxigraph::io::{JsonLdProfileSet, RdfFormat, RdfSerializer};
use oxigraph::model::vocab::rdf;
use oxigraph::model::{
    BlankNode, GraphName, NamedNode, NamedNodeRef, NamedOrBlankNode, Quad, Term, Triple,
};
use std::collections::{BTreeMap, HashSet};
use std::io::Write;

const OWL: &str = "http://www.w3.org/2002/07/owl#";

fn owl(local: &str) -> NamedNode {
    NamedNode::new_unchecked(format!("{OWL}{local}"))
}

/// An interchange profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Profile {
    /// RDF 1.2 reifiers and annotations (Turtle 1.2).
    Rdf12,
    /// RDF-star quoted triples (Turtle-star).
    RdfStar,
    /// OWL 2 axiom annotations (Turtle).
    Owl,
    /// RDF 1.1 statement reification (Turtle).
    Reification,
    /// JSON-LD with reified statements.
    Jsonld,
    /// JSON-LD with OWL axiom annotations.
    JsonldOwl,
}

impl Profile {
    /// Every profile.
    pub const ALL: [Self; 6] = [
        Self::Rdf12,
        Self::RdfStar,
        Self::Owl,
        Self::Reification,
        Self::Jsonld,
        Self::JsonldOwl,
    ];

    /// The name the command line and the bindings give it.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Rdf12 => "rdf12",
            Self::RdfStar => "rdf-star",
            Self::Owl => "owl",
            Self::Reification => "reification",
            Self::Jsonld => "jsonld",
            Self::JsonldOwl => "jsonld-owl",
        }
    }
}

impl std::str::FromStr for Profile {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|p| p.name()).collect();
                format!("unknown profile {s:?} (one of {})", names.join(", "))
            })
    }
}

/// A reified statement: the triple and the annotations of its reifier.
#[derive(Debug, Clone)]
struct Annotated {
    reifier: NamedOrBlankNode,
    triple: Triple,
    annotations: Vec<(NamedNode, Term)>,
}

/// Splits default-graph quads into plain triples and reified statements.
fn split(quads: &[Quad]) -> (Vec<Triple>, Vec<Annotated>) {
    let mut reified: BTreeMap<String, Annotated> = BTreeMap::new();
    for q in quads {
        if q.predicate == rdf::REIFIES {
            if let Term::Triple(t) = &q.object {
                reified.insert(
                    q.subject.to_string(),
                    Annotated {
                        reifier: q.subject.clone(),
                        triple: (**t).clone(),
                        annotations: Vec::new(),
                    },
                );
            }
        }
    }
    let mut plain = Vec::new();
    for q in quads {
        if q.predicate == rdf::REIFIES && matches!(q.object, Term::Triple(_)) {
            continue;
        }
        match reified.get_mut(&q.subject.to_string()) {
            Some(a) => a.annotations.push((q.predicate.clone(), q.object.clone())),
            None => plain.push(Triple::new(
                q.subject.clone(),
                q.predicate.clone(),
                q.object.clone(),
            )),
        }
    }
    (plain, reified.into_values().collect())
}

/// The statement form of the `owl` or `reification` profile: the store's
/// own mapping (`store::statement`), so that an export and a server of
/// `--store-profile reification` agree.
fn form(owl_form: bool) -> Form {
    if owl_form {
        Form {
            class: owl("Axiom"),
            subject: owl("annotatedSource"),
            predicate: owl("annotatedProperty"),
            object: owl("annotatedTarget"),
        }
    } else {
        Form::reification()
    }
}

/// The quads of the `owl` or `reification` form.
fn statement_form(plain: &[Triple], reified: &[Annotated], owl_form: bool) -> Vec<Triple> {
    let mut out: Vec<Triple> = plain.to_vec();
    let mut declared = HashSet::new();
    for a in reified {
        let node: NamedOrBlankNode = match &a.reifier {
            NamedOrBlankNode::NamedNode(n) => n.clone().into(),
            NamedOrBlankNode::BlankNode(_) => BlankNode::default().into(),
        };
        out.extend(form(owl_form).describe(&node, &a.triple));
        for (ap, av) in &a.annotations {
            out.push(Triple::new(node.clone(), ap.clone(), av.clone()));
            if owl_form && declared.insert(ap.clone()) {
                declared.insert(ap.clone());
            }
        }
    }
    if owl_form {
        // OWL tools read `s p o` as an object property assertion (and show
        // the weight on it) only when `p` is declared one.
        let mut kinds: BTreeMap<String, (NamedNode, bool)> = BTreeMap::new();
        for t in plain {
            let ns = t.predicate.as_str();
            if [
                "http://www.w3.org/1999/02/22-rdf-syntax-ns#",
                "http://www.w3.org/2000/01/rdf-schema#",
                OWL,
            ]
            .iter()
            .any(|w3c| ns.starts_with(w3c))
            {
                continue;
            }
            let entry = kinds
                .entry(ns.to_owned())
                .or_insert((t.predicate.clone(), true));
            entry.1 &= !matches!(t.object, Term::Literal(_));
        }
        for (_, (p, object)) in kinds {
            let kind = if object {
                "ObjectProperty"
            } else {
                "DatatypeProperty"
            };
            out.push(Triple::new(p, rdf::TYPE, owl(kind)));
        }
        // OWL tools show a weight on its axiom only when the property is an
        // annotation property.
        let mut props: Vec<NamedNode> = declared.into_iter().collect();
        props.sort_by(|a, b| a.as_str().cmp(b.as_str()));
        for p in props {
            out.push(Triple::new(p, rdf::TYPE, owl("AnnotationProperty")));
        }
    }
    out
}

/// The `rdf-star` form's quoted statements: one blank reifier per reified
/// statement, with its annotations and nothing else. Given only these, the
/// reified triples are not asserted, and sophia's pretty serializer writes
/// each reifier as the RDF-star subject `<< s p o >> wasn:weight w` (an
/// asserted triple would become an annotation block, a named or referenced
/// reifier `<< s p o ~ r >>`, neither of which Jena 4 reads).
fn quoted_statements(reified: &[Annotated]) -> Vec<Quad> {
    let mut out = Vec::new();
    for a in reified.iter().filter(|a| !a.annotations.is_empty()) {
        let node = BlankNode::default();
        out.push(Quad::new(
            node.clone(),
            rdf::REIFIES,
            a.triple.clone(),
            GraphName::DefaultGraph,
        ));
        for (p, o) in &a.annotations {
            out.push(Quad::new(
                node.clone(),
                p.clone(),
                o.clone(),
                GraphName::DefaultGraph,
            ));
        }
    }
    out
}

/// Writes default-graph `quads` in `profile`.
///
/// # Errors
/// On IO errors.
pub fn export(quads: &[Quad], profile: Profile, mut w: impl Write) -> std::io::Result<()> {
    let (plain, reified) = split(quads);
    match profile {
        Profile::Rdf12 => super::write_turtle(quads, &[], w)?,
        Profile::RdfStar => {
            // Two serializers, one document: the asserted triples through
            // oxigraph, then the quoted statements through sophia (Turtle
            // allows prefix declarations anywhere).
            let plain: Vec<Quad> = plain
                .into_iter()
                .map(|t| t.in_graph(GraphName::DefaultGraph))
                .collect();
            super::write_turtle(&plain, &[], &mut w)?;
            super::write_pretty_turtle(&quoted_statements(&reified), &mut w)?;
        }
        Profile::Owl | Profile::Reification => {
            let mut s = super::serializer(RdfFormat::Turtle).for_writer(w);
            for t in statement_form(&plain, &reified, profile == Profile::Owl) {
                s.serialize_triple(t.as_ref())?;
            }
            s.finish()?;
        }
        Profile::Jsonld | Profile::JsonldOwl => {
            let mut s = RdfSerializer::from_format(RdfFormat::JsonLd {
                profile: JsonLdProfileSet::empty(),
            })
            .for_writer(w);
            for t in statement_form(&plain, &reified, profile == Profile::JsonldOwl) {
                s.serialize_triple(t.as_ref())?;
            }
            s.finish()?;
        }
    }
    Ok(())
}

/// The RDF syntax a profile's files are in.
#[must_use]
pub fn format(profile: Profile) -> RdfFormat {
    match profile {
        Profile::Jsonld | Profile::JsonldOwl => RdfFormat::JsonLd {
            profile: JsonLdProfileSet::empty(),
        },
        _ => RdfFormat::Turtle,
    }
}

/// Turns the `owl` and `reification` forms back into RDF 1.2 reifiers:
/// every node with a source, a property and a target becomes a reifier of
/// that triple, keeping its other statements as annotations. The
/// property declarations of the omrkf and wasn vocabularies, which the
/// store holds in its ontology graph, and of RDF's built-ins, which the
/// export declares for OWL, are dropped. `rdf12` and `rdf-star` parse
/// as RDF 1.2 already and pass unchanged.
#[must_use]
pub fn import(quads: Vec<Quad>, profile: Profile) -> Vec<Quad> {
    let owl_form = match profile {
        Profile::Rdf12 | Profile::RdfStar => return quads,
        Profile::Owl | Profile::JsonldOwl => true,
        Profile::Reification | Profile::Jsonld => false,
    };
    let annotation_property = owl("AnnotationProperty");
    let mut out = Vec::with_capacity(quads.len());
    for q in crate::store::statement::to_reifiers(quads, &form(owl_form)) {
        // Declarations of the project's own vocabulary (the store's
        // ontology graph holds them already) and of RDF's built-ins (a
        // sighting's `rdf:type`, an annotation in OWL's form).
        let declaration = [
            annotation_property.clone(),
            owl("ObjectProperty"),
            owl("DatatypeProperty"),
        ];
        let wasn_declaration = q.predicate == rdf::TYPE
            && declaration
                .iter()
                .any(|d| q.object == Term::from(d.clone()))
            && matches!(&q.subject, NamedOrBlankNode::NamedNode(n)
                if n.as_str().starts_with(wasn::NAMESPACE)
                    || n.as_str().starts_with(crate::vocab::omrkf::NAMESPACE)
                    || n.as_str().starts_with("http://www.w3.org/1999/02/22-rdf-syntax-ns#"));
        if !wasn_declaration {
            out.push(q);
        }
    }
    out
}

/// The `wasn:weight` of every reified triple in `quads`, keyed by the
/// triple's N-Triples form: what independent readers are compared with.
#[must_use]
pub fn weights(quads: &[Quad]) -> BTreeMap<String, f64> {
    let (_, reified) = split(quads);
    let weight: NamedNodeRef<'_> = wasn::WEIGHT;
    reified
        .into_iter()
        .filter_map(|a| {
            let w = a.annotations.iter().find(|(p, _)| p.as_ref() == weight)?;
            let v = match &w.1 {
                Term::Literal(l) => l.value().parse().ok()?,
                _ => return None,
            };
            Some((a.triple.to_string(), v))
        })
        .collect()
}

/// The default graph of quads, for callers holding a graph name.
#[must_use]
pub fn default_graph(quads: Vec<Quad>) -> Vec<Quad> {
    quads
        .into_iter()
        .map(|q| Quad::new(q.subject, q.predicate, q.object, GraphName::DefaultGraph))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vocab::omrkf;
    use oxigraph::model::Literal;
    use oxigraph::model::vocab::xsd;

    fn parse(bytes: &[u8]) -> Vec<Quad> {
        oxigraph::io::RdfParser::from_format(RdfFormat::Turtle)
            .for_slice(bytes)
            .collect::<Result<_, _>>()
            .expect("the export parses")
    }

    fn dataset(quads: &[Quad]) -> String {
        quads.iter().map(|q| format!("{q} .\n")).collect()
    }

    /// The rdf-star writer on terms that need escaping: every one reads
    /// back as the same term, and the weight sits on a quoted triple.
    /// Quads whose literals need escaping, each reified with a weight and
    /// a language-tagged note, and one edge with a named reifier.
    fn tricky_quads(tricky: &[&str]) -> Vec<Quad> {
        let a = NamedNode::new_unchecked("http://example.org/t#a");
        let b = NamedNode::new_unchecked("http://example.org/t#caf\u{e9}");
        let g = || GraphName::DefaultGraph;
        let mut quads = Vec::new();
        for (i, text) in tricky.iter().enumerate() {
            let reifier = BlankNode::new_unchecked(format!("r{i}"));
            let o = Literal::new_simple_literal(*text);
            let t = Triple::new(a.clone(), omrkf::ELEMENT, o.clone());
            let weight = Literal::new_typed_literal("0.5", xsd::DECIMAL);
            let note = Literal::new_language_tagged_literal_unchecked(*text, "fr");
            quads.push(Quad::new(a.clone(), omrkf::ELEMENT, o, g()));
            quads.push(Quad::new(reifier.clone(), rdf::REIFIES, t, g()));
            quads.push(Quad::new(reifier.clone(), wasn::WEIGHT, weight, g()));
            quads.push(Quad::new(reifier, rdf::VALUE, note, g()));
        }
        let edge = Triple::new(a.clone(), omrkf::ON, b.clone());
        let reifier = NamedNode::new_unchecked("http://example.org/t#named-reifier");
        quads.push(Quad::new(a, omrkf::ON, b, g()));
        quads.push(Quad::new(reifier.clone(), rdf::REIFIES, edge, g()));
        quads.push(Quad::new(
            reifier,
            wasn::WEIGHT,
            crate::rdf_io::decimal(0.7),
            g(),
        ));
        quads
    }

    #[test]
    fn rdf_star_escapes_what_it_writes() {
        let tricky = [
            "say \"hi\"",
            "back\\slash",
            "two\nlines\r\tand tab",
            "unicode \u{2192} \u{1F95B}",
            "'single' and \"\"\"triple\"\"\"",
        ];
        let quads = tricky_quads(&tricky);
        let mut out = Vec::new();
        export(&quads, Profile::RdfStar, &mut out).unwrap();
        let text = String::from_utf8(out.clone()).unwrap();
        assert!(
            !text.contains("~") && !text.contains("{|"),
            "plain RDF-star:\n{text}"
        );
        assert_eq!(text.matches("<< ").count(), tricky.len() + 1, "{text}");
        // A named reifier becomes a quoted triple: RDF-star has no names
        // for its statements.
        let named = NamedNode::new_unchecked("http://example.org/t#named-reifier");
        let expected: Vec<Quad> = quads
            .iter()
            .map(|q| match &q.subject {
                NamedOrBlankNode::NamedNode(n) if *n == named => Quad::new(
                    BlankNode::new_unchecked("named"),
                    q.predicate.clone(),
                    q.object.clone(),
                    GraphName::DefaultGraph,
                ),
                _ => q.clone(),
            })
            .collect();
        assert!(
            crate::rdf_io::diff::isomorphic_nquads(&dataset(&expected), &dataset(&parse(&out)))
                .unwrap(),
            "{text}"
        );
    }
}
