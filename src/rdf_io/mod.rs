//! RDF in and out of the knowledge base: the interchange profiles other
//! tools read ([`profile`]), the import of published semantic maps
//! ([`import_map`]), the comparison of two knowledge bases ([`diff`]), and
//! the Turtle writers they share.
//!
//! Architecture invariant: RDF is built as oxigraph terms and written by a
//! serializer (oxigraph's, or sophia's where it writes a form oxigraph does
//! not); nothing here pastes RDF together as text. This layer does not open
//! stores itself except where a command names one ([`diff::read_graph`]).

pub mod diff;
pub mod import_map;
pub mod profile;
mod sophia_terms;

use oxigraph::io::{RdfFormat, RdfSerializer};
use oxigraph::model::vocab::xsd;
use oxigraph::model::{BlankNode, Literal, NamedOrBlankNode, Quad, Term, Triple};
use std::collections::HashMap;
use std::io::Write;

/// A serializer of `format` that declares the project's prefixes
/// ([`crate::vocab::PREFIXES`]), so Turtle and TriG stay readable.
pub fn serializer(format: RdfFormat) -> RdfSerializer {
    let mut s = RdfSerializer::from_format(format);
    for (p, iri) in crate::vocab::PREFIXES {
        s = s.with_prefix(*p, *iri).expect("static prefixes are valid");
    }
    s
}

/// Writes the triples of `quads` (graph names dropped: callers hand in a
/// default graph) as Turtle 1.2 through oxigraph's streaming serializer, in
/// the order given: the same quads give the same bytes. Reifiers come out
/// as `_:r rdf:reifies <<( s p o )>>`. `prefixes` are declared besides the
/// project's own (a generator's namespace, say).
///
/// # Errors
/// On IO errors, or a prefix that is not a valid prefix name or IRI.
pub fn write_turtle(
    quads: &[Quad],
    prefixes: &[(&str, &str)],
    w: impl Write,
) -> std::io::Result<()> {
    let mut s = serializer(RdfFormat::Turtle);
    for (p, iri) in prefixes {
        s = s
            .with_prefix(*p, *iri)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
    }
    let mut s = s.for_writer(w);
    for q in quads {
        s.serialize_triple(
            Triple::new(q.subject.clone(), q.predicate.clone(), q.object.clone()).as_ref(),
        )?;
    }
    s.finish()?;
    Ok(())
}

/// Writes the triples of `quads` (graph names dropped) as Turtle 1.2 the way a
/// person authors it: subjects grouped, and every reifier of an asserted
/// triple as an annotation, `ex:a omrkf:on ex:b {| wasn:weight 0.7 |} .`.
/// Through sophia's pretty serializer, which holds the whole graph in
/// memory and sorts it, so the output does not depend on the input order.
///
/// # Errors
/// On IO errors.
pub fn write_pretty_turtle(quads: &[Quad], w: impl Write) -> std::io::Result<()> {
    sophia_terms::write_pretty_turtle(quads, w)
}

/// A number as the `xsd:decimal` a person writes in Turtle (`0.7`): the
/// shortest lexical form that reads back as the same `f64`, never in
/// exponent notation (which Turtle would read as an `xsd:double`). A NaN or
/// an infinity has no decimal form and becomes an `xsd:double` instead.
#[must_use]
pub fn decimal(value: f64) -> Literal {
    if !value.is_finite() {
        return Literal::from(value);
    }
    // `Display` of f64 never uses an exponent and is the shortest form
    // that round-trips; a decimal needs its point.
    let mut lexical = value.to_string();
    if !lexical.contains('.') {
        lexical.push_str(".0");
    }
    Literal::new_typed_literal(lexical, xsd::DECIMAL)
}

/// `quads` with every blank node replaced by a fresh one (the same label
/// gets the same new node, inside triple terms too): what a parser's
/// `rename_blank_nodes` does for text, for quads built with readable labels
/// (`_:r0`) before they join a store that may hold those labels already.
#[must_use]
pub fn fresh_blank_nodes(quads: Vec<Quad>) -> Vec<Quad> {
    let mut renamed: HashMap<BlankNode, BlankNode> = HashMap::new();
    let mut fresh = |b: BlankNode| renamed.entry(b).or_default().clone();
    fn subject(
        s: NamedOrBlankNode,
        fresh: &mut impl FnMut(BlankNode) -> BlankNode,
    ) -> NamedOrBlankNode {
        match s {
            NamedOrBlankNode::BlankNode(b) => fresh(b).into(),
            named => named,
        }
    }
    fn term(t: Term, fresh: &mut impl FnMut(BlankNode) -> BlankNode) -> Term {
        match t {
            Term::BlankNode(b) => fresh(b).into(),
            Term::Triple(t) => {
                let t = *t;
                Triple::new(
                    subject(t.subject, fresh),
                    t.predicate,
                    term(t.object, fresh),
                )
                .into()
            }
            other => other,
        }
    }
    quads
        .into_iter()
        .map(|q| {
            let graph_name = match q.graph_name {
                oxigraph::model::GraphName::BlankNode(b) => fresh(b).into(),
                g => g,
            };
            Quad::new(
                subject(q.subject, &mut fresh),
                q.predicate,
                term(q.object, &mut fresh),
                graph_name,
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vocab::{omrkf, wasn};
    use oxigraph::model::vocab::rdf;
    use oxigraph::model::{GraphName, NamedNode};

    /// `ex:a omrkf:on ex:b {| wasn:weight w |}` as quads, reifier `_:r0`.
    fn weighted(w: f64) -> Vec<Quad> {
        let a = NamedNode::new_unchecked("http://example.org/t#a");
        let b = NamedNode::new_unchecked("http://example.org/t#b");
        let r = BlankNode::new_unchecked("r0");
        let t = Triple::new(a.clone(), omrkf::ON, b.clone());
        vec![
            Quad::new(a, omrkf::ON, b, GraphName::DefaultGraph),
            Quad::new(r.clone(), rdf::REIFIES, t, GraphName::DefaultGraph),
            Quad::new(r, wasn::WEIGHT, decimal(w), GraphName::DefaultGraph),
        ]
    }

    fn parse(text: &[u8]) -> Vec<Quad> {
        oxigraph::io::RdfParser::from_format(RdfFormat::Turtle)
            .for_slice(text)
            .collect::<Result<_, _>>()
            .unwrap()
    }

    #[test]
    fn decimals_are_written_as_people_write_them() {
        for (value, lexical) in [(0.7, "0.7"), (0.793, "0.793"), (1.0, "1.0"), (0.0, "0.0")] {
            let l = decimal(value);
            assert_eq!((l.value(), l.datatype()), (lexical, xsd::DECIMAL));
        }
        assert_eq!(decimal(1e-7).value(), "0.0000001", "no exponent");
        assert_eq!(decimal(f64::NAN).datatype(), xsd::DOUBLE);
    }

    #[test]
    fn turtle_is_prefixed_and_reads_back() {
        let quads = weighted(0.7);
        let mut out = Vec::new();
        write_turtle(&quads, &[], &mut out).unwrap();
        let text = String::from_utf8(out.clone()).unwrap();
        assert!(
            text.contains("omrkf:on") && text.contains("wasn:weight 0.7"),
            "{text}"
        );
        assert_eq!(parse(&out).len(), 3);
    }

    #[test]
    fn pretty_turtle_writes_annotations() {
        let mut out = Vec::new();
        write_pretty_turtle(&weighted(0.7), &mut out).unwrap();
        let text = String::from_utf8(out.clone()).unwrap();
        assert!(
            text.contains("{|") && text.contains("wasn:weight 0.7"),
            "{text}"
        );
        let back = parse(&out);
        assert_eq!(back.len(), 3);
        assert!(back.iter().any(|q| q.predicate == rdf::REIFIES));
    }

    #[test]
    fn fresh_blank_nodes_keep_the_structure() {
        let before = weighted(0.5);
        let after = fresh_blank_nodes(before.clone());
        assert_ne!(before, after, "the reifier was renamed");
        assert_eq!(after[1].subject, after[2].subject, "consistently");
        assert_eq!(before[0], after[0], "IRIs untouched");
    }
}
