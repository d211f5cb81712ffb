//! oxigraph terms as sophia terms, for the two things sophia does that
//! oxigraph does not: isomorphism (RDF 1.2 aware, blank nodes up to
//! renaming) and pretty Turtle with annotation blocks.
//!
//! The conversion is term to term; oxigraph has validated every IRI,
//! blank-node label and language tag already, so sophia's unchecked
//! constructors are safe here. No IO beyond the writer handed in.

use oxigraph::model::{GraphNameRef, NamedOrBlankNodeRef, Quad, TermRef};
use sophia::api::MownStr;
use sophia::api::prefix::{Prefix, PrefixMapPair};
use sophia::api::quad::Spog;
use sophia::api::serializer::TripleSerializer;
use sophia::api::term::{BaseDirection, BnodeId, IriRef, LanguageTag, SimpleTerm};
use sophia::iri::Iri;
use sophia::turtle::serializer::turtle::{TurtleConfig, TurtleSerializer};
use std::io::Write;

fn iri(value: &str) -> SimpleTerm<'_> {
    SimpleTerm::Iri(IriRef::new_unchecked(MownStr::from(value)))
}

fn subject(s: NamedOrBlankNodeRef<'_>) -> SimpleTerm<'_> {
    match s {
        NamedOrBlankNodeRef::NamedNode(n) => iri(n.as_str()),
        NamedOrBlankNodeRef::BlankNode(b) => {
            SimpleTerm::BlankNode(BnodeId::new_unchecked(MownStr::from(b.as_str())))
        }
    }
}

/// One oxigraph term as a sophia term borrowing its strings.
pub(crate) fn term(t: TermRef<'_>) -> SimpleTerm<'_> {
    match t {
        TermRef::NamedNode(n) => iri(n.as_str()),
        TermRef::BlankNode(b) => subject(b.into()),
        TermRef::Literal(l) => match l.language() {
            Some(tag) => SimpleTerm::LiteralLanguage(
                MownStr::from(l.value()),
                LanguageTag::new_unchecked(MownStr::from(tag)),
                l.direction().map(|d| match d {
                    oxigraph::model::BaseDirection::Ltr => BaseDirection::Ltr,
                    oxigraph::model::BaseDirection::Rtl => BaseDirection::Rtl,
                }),
            ),
            None => SimpleTerm::LiteralDatatype(
                MownStr::from(l.value()),
                IriRef::new_unchecked(MownStr::from(l.datatype().as_str())),
            ),
        },
        TermRef::Triple(t) => SimpleTerm::Triple(Box::new([
            subject(t.subject.as_ref()),
            iri(t.predicate.as_str()),
            term(t.object.as_ref()),
        ])),
    }
}

/// One oxigraph quad as a sophia quad (`None` is the default graph).
pub(crate) fn quad(q: &Quad) -> Spog<SimpleTerm<'_>> {
    let graph = match q.graph_name.as_ref() {
        GraphNameRef::DefaultGraph => None,
        GraphNameRef::NamedNode(n) => Some(iri(n.as_str())),
        GraphNameRef::BlankNode(b) => Some(subject(b.into())),
    };
    (
        [
            subject(q.subject.as_ref()),
            iri(q.predicate.as_str()),
            term(q.object.as_ref()),
        ],
        graph,
    )
}

/// The project's prefixes for sophia's serializer.
fn prefixes() -> Vec<PrefixMapPair> {
    crate::vocab::PREFIXES
        .iter()
        .map(|(p, ns)| {
            (
                Prefix::new_unchecked(Box::from(*p)),
                Iri::new_unchecked(Box::from(*ns)),
            )
        })
        .collect()
}

/// See [`super::write_pretty_turtle`].
pub(crate) fn write_pretty_turtle(quads: &[Quad], mut w: impl Write) -> std::io::Result<()> {
    let triples: Vec<[SimpleTerm<'_>; 3]> = quads.iter().map(|q| quad(q).0).collect();
    let config = TurtleConfig::new()
        .with_pretty(true)
        .with_own_prefix_map(prefixes());
    TurtleSerializer::new_with_config(&mut w, config)
        .serialize_graph(&triples)
        .map_err(|e| match e {
            sophia::api::source::StreamError::SourceError(never) => match never {},
            sophia::api::source::StreamError::SinkError(io) => io,
        })?;
    w.flush()
}
