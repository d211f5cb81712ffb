//! Whether two knowledge bases hold the same weighted graph, and what
//! differs when they do not (`wasn diff`).
//!
//! The verdict is sophia's dataset isomorphism (oxigraph has none): RDF 1.2
//! aware, blank nodes (the usual reifiers) compared up to renaming. The
//! listing that follows a "different" is a description for people, keyed by
//! what does not depend on blank-node labels: a weighted edge by its triple,
//! a blank reifier by the triple it reifies (`<< s p o >>`), any other blank
//! node as `[]`. Two graphs that differ only in how such anonymous nodes
//! connect are told apart by the verdict, not by the listing.
//!
//! No writes: a store directory is opened only to read its default graph.

use super::sophia_terms;
use crate::vocab::wasn;
use oxigraph::model::vocab::rdf;
use oxigraph::model::{NamedOrBlankNode, Quad, Term, TermRef, Triple};
use std::collections::{BTreeMap, HashMap};
use std::convert::Infallible;
use std::fmt;
use std::path::Path;

/// Errors of reading and comparing knowledge bases.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DiffError {
    /// A file that cannot be read or parsed (syntax errors as
    /// `path:line:col: message`).
    #[error(transparent)]
    Load(#[from] crate::store::LoadError),
    /// An N-Quads document that sophia cannot parse.
    #[error("cannot parse the {which} N-Quads document")]
    NQuads {
        /// `first` or `second`.
        which: &'static str,
        /// sophia's error, with its position.
        #[source]
        source: sophia::turtle::parser::Error,
    },
    /// A file whose RDF syntax cannot be told from its extension.
    #[error("{path}: unknown RDF format (use a known extension: .ttl, .trig, .nt, .nq, .owl, …)")]
    UnknownFormat {
        /// The file.
        path: String,
    },
    /// A store directory that cannot be opened or read.
    #[error("{path}: cannot read the store")]
    Store {
        /// The store directory.
        path: String,
        /// The cause (a store held by another process, say).
        #[source]
        source: crate::store::StoreError,
    },
    /// A graph sophia's canonicalisation refuses (too many
    /// indistinguishable blank nodes).
    #[error("cannot compare the graphs")]
    Isomorphism(#[source] sophia::c14n::C14nError<Infallible>),
}

/// The knowledge base (default graph) of `path`: a store directory (opened
/// as `--store` opens it), or an RDF file in any syntax the loader knows,
/// told by its extension. Relative IRIs in a file resolve against the
/// file's own `file://` IRI, as `wasn load` resolves them.
///
/// # Errors
/// [`DiffError`] naming the path: unreadable, unknown extension, syntax
/// error (with line and column), or a store that cannot be opened.
pub fn read_graph(path: &Path) -> Result<Vec<Quad>, DiffError> {
    let name = path.display().to_string();
    if path.is_dir() {
        let store = |source| DiffError::Store {
            path: name.clone(),
            source,
        };
        let store_ = crate::store::Store::open(path).map_err(store)?;
        return store_.default_graph_quads(None, None, None).map_err(store);
    }
    let format = crate::store::format_from_path(path)
        .ok_or_else(|| DiffError::UnknownFormat { path: name.clone() })?;
    let mut quads = crate::store::parse_file(path, format, crate::store::ParseMode::Strict)?;
    quads.retain(|q| q.graph_name.is_default_graph());
    Ok(quads)
}

/// Whether two sets of quads are isomorphic datasets (blank nodes up to
/// renaming, inside triple terms too; duplicates ignored).
///
/// # Errors
/// [`DiffError::Isomorphism`] when sophia's canonicalisation gives up.
///
/// # Complexity
/// Canonicalisation (RDFC-1.0): about O(n log n) for graphs whose blank
/// nodes are told apart by their neighbours, as reifiers are by their
/// triple; exponential in the worst case, which sophia refuses.
pub fn isomorphic(a: &[Quad], b: &[Quad]) -> Result<bool, DiffError> {
    let da: Vec<_> = a.iter().map(sophia_terms::quad).collect();
    let db: Vec<_> = b.iter().map(sophia_terms::quad).collect();
    sophia::isomorphism::isomorphic_datasets(&da, &db).map_err(|e| {
        DiffError::Isomorphism(match e {
            sophia::api::source::StreamError::SourceError(e)
            | sophia::api::source::StreamError::SinkError(e) => e,
        })
    })
}

/// Whether two N-Quads 1.2 documents are isomorphic datasets.
///
/// # Errors
/// When either document does not parse, or the comparison gives up.
pub fn isomorphic_nquads(a: &str, b: &str) -> Result<bool, DiffError> {
    use sophia::api::prelude::*;
    type Dataset = Vec<sophia::api::quad::Spog<sophia::api::term::SimpleTerm<'static>>>;
    let parse = |text: &str, which: &'static str| -> Result<Dataset, DiffError> {
        sophia::turtle::parser::nq::parse_str(text)
            .collect_quads::<Dataset>()
            .map_err(|e| match e {
                sophia::api::source::StreamError::SourceError(source) => {
                    DiffError::NQuads { which, source }
                }
                sophia::api::source::StreamError::SinkError(never) => match never {},
            })
    };
    let (da, db) = (parse(a, "first")?, parse(b, "second")?);
    sophia::isomorphism::isomorphic_datasets(&da, &db).map_err(|e| {
        DiffError::Isomorphism(match e {
            sophia::api::source::StreamError::SourceError(e)
            | sophia::api::source::StreamError::SinkError(e) => e,
        })
    })
}

/// What two knowledge bases, A and B, hold differently. Every list is
/// sorted, so the same inputs give the same report.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct Diff {
    /// Whether A and B are isomorphic: then every list is empty.
    pub same: bool,
    /// Weighted edges only in A: (triple, weight).
    pub weights_only_in_a: Vec<(String, String)>,
    /// Weighted edges only in B: (triple, weight).
    pub weights_only_in_b: Vec<(String, String)>,
    /// Weighted edges in both with another weight: (triple, in A, in B).
    pub weights_changed: Vec<(String, String, String)>,
    /// Other triples only in A, blank nodes described (see the module).
    pub triples_only_in_a: Vec<String>,
    /// Other triples only in B.
    pub triples_only_in_b: Vec<String>,
}

/// A graph described without blank-node labels.
struct Described {
    /// Weighted edge → its weights (several reifiers: joined, sorted).
    weights: BTreeMap<String, String>,
    /// Every other triple → how many times it is described so.
    triples: BTreeMap<String, usize>,
}

/// Reifier → the triple it reifies, for describing blank reifiers.
type Reified<'a> = HashMap<&'a NamedOrBlankNode, &'a Triple>;

fn describe_term(t: TermRef<'_>, reified: &Reified<'_>, top: bool) -> String {
    match t {
        TermRef::BlankNode(b) => {
            let node = NamedOrBlankNode::from(b.into_owned());
            match reified.get(&node) {
                // Inside a triple term a reifier is `[]`: no cycles.
                Some(t) if top => format!("<< {} >>", describe_triple(t, reified)),
                _ => "[]".to_owned(),
            }
        }
        TermRef::Triple(t) => format!("<<( {} )>>", describe_triple(t, reified)),
        other => other.to_string(),
    }
}

fn describe_subject(s: &NamedOrBlankNode, reified: &Reified<'_>, top: bool) -> String {
    describe_term(TermRef::from(s.as_ref()), reified, top)
}

/// `s p o` with blank nodes described, never at more than one level.
fn describe_triple(t: &Triple, reified: &Reified<'_>) -> String {
    format!(
        "{} {} {}",
        describe_subject(&t.subject, reified, false),
        t.predicate,
        describe_term(t.object.as_ref(), reified, false)
    )
}

fn describe(quads: &[Quad]) -> Described {
    let reified: Reified<'_> = crate::model::reified(quads);
    let mut weights: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut weighted_reifiers = std::collections::HashSet::new();
    for q in quads.iter().filter(|q| q.predicate == wasn::WEIGHT) {
        if let Some(t) = reified.get(&q.subject) {
            let value = match &q.object {
                Term::Literal(l) => l.value().to_owned(),
                other => other.to_string(),
            };
            weights
                .entry(describe_triple(t, &reified))
                .or_default()
                .push(value);
            weighted_reifiers.insert(&q.subject);
        }
    }
    let mut triples: BTreeMap<String, usize> = BTreeMap::new();
    for q in quads {
        // A weighted reifier's `rdf:reifies` and `wasn:weight` are the
        // weighted edge itself; its other annotations are listed.
        let structural = weighted_reifiers.contains(&q.subject)
            && (q.predicate == wasn::WEIGHT
                || (q.predicate == rdf::REIFIES && matches!(q.object, Term::Triple(_))));
        if !structural {
            let text = format!(
                "{} {} {}",
                describe_subject(&q.subject, &reified, true),
                q.predicate,
                describe_term(q.object.as_ref(), &reified, true)
            );
            *triples.entry(text).or_default() += 1;
        }
    }
    Described {
        weights: weights
            .into_iter()
            .map(|(k, mut v)| {
                v.sort();
                (k, v.join(", "))
            })
            .collect(),
        triples,
    }
}

/// Compares the knowledge bases `a` and `b`.
///
/// # Errors
/// [`DiffError::Isomorphism`] when sophia's canonicalisation gives up.
///
/// # Example
/// ```
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// use oxigraph::model::{GraphName, NamedNode, Quad};
/// let q = |o: &str| -> Result<Quad, Box<dyn std::error::Error>> {
///     Ok(Quad::new(
///         NamedNode::new("http://example.org/a")?,
///         NamedNode::new("http://example.org/p")?,
///         NamedNode::new(o)?,
///         GraphName::DefaultGraph,
///     ))
/// };
/// let d = wasn::rdf_io::diff::diff(&[q("http://example.org/b")?], &[q("http://example.org/c")?])?;
/// assert!(!d.same);
/// assert_eq!(d.triples_only_in_a, ["<http://example.org/a> <http://example.org/p> <http://example.org/b>"]);
/// # Ok(()) }
/// ```
pub fn diff(a: &[Quad], b: &[Quad]) -> Result<Diff, DiffError> {
    if isomorphic(a, b)? {
        return Ok(Diff {
            same: true,
            ..Diff::default()
        });
    }
    let (da, db) = (describe(a), describe(b));
    let mut d = Diff::default();
    for (edge, wa) in &da.weights {
        match db.weights.get(edge) {
            None => d.weights_only_in_a.push((edge.clone(), wa.clone())),
            Some(wb) if wb != wa => d
                .weights_changed
                .push((edge.clone(), wa.clone(), wb.clone())),
            Some(_) => {}
        }
    }
    for (edge, wb) in &db.weights {
        if !da.weights.contains_key(edge) {
            d.weights_only_in_b.push((edge.clone(), wb.clone()));
        }
    }
    let only = |x: &Described, y: &Described| -> Vec<String> {
        let mut out = Vec::new();
        for (t, n) in &x.triples {
            let m = y.triples.get(t).copied().unwrap_or(0);
            out.extend(std::iter::repeat_n(t.clone(), n.saturating_sub(m)));
        }
        out
    };
    d.triples_only_in_a = only(&da, &db);
    d.triples_only_in_b = only(&db, &da);
    Ok(d)
}

impl fmt::Display for Diff {
    /// The readable report: one section per non-empty list.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.same {
            return writeln!(f, "same weighted graph");
        }
        let mut section = |title: &str, lines: Vec<String>| -> fmt::Result {
            if !lines.is_empty() {
                writeln!(f, "{title} ({}):", lines.len())?;
                for l in lines {
                    writeln!(f, "  {l}")?;
                }
            }
            Ok(())
        };
        let pairs = |v: &[(String, String)]| v.iter().map(|(t, w)| format!("{t}: {w}")).collect();
        section("weighted edges only in A", pairs(&self.weights_only_in_a))?;
        section("weighted edges only in B", pairs(&self.weights_only_in_b))?;
        section(
            "weights changed",
            self.weights_changed
                .iter()
                .map(|(t, a, b)| format!("{t}: {a} → {b}"))
                .collect(),
        )?;
        section("triples only in A", self.triples_only_in_a.clone())?;
        section("triples only in B", self.triples_only_in_b.clone())?;
        let listed = self.weights_only_in_a.len()
            + self.weights_only_in_b.len()
            + self.weights_changed.len()
            + self.triples_only_in_a.len()
            + self.triples_only_in_b.len();
        if listed == 0 {
            writeln!(
                f,
                "the graphs differ only in how anonymous (blank) nodes connect"
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The prefixes, then `body`, parsed.
    fn turtle(body: &str) -> Vec<Quad> {
        use std::io::Read;
        oxigraph::io::RdfParser::from_format(oxigraph::io::RdfFormat::Turtle)
            .for_reader(PREFIXES.as_bytes().chain(body.as_bytes()))
            .collect::<Result<_, _>>()
            .unwrap()
    }

    const PREFIXES: &str = "@prefix ex: <http://example.org/> . @prefix wasn: <https://w3id.org/wasn#> .\n\
         @prefix rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#> .\n";

    /// One case: A, B, and the report expected (`""` when the same).
    fn check(a: &str, b: &str, expected: &str) {
        let d = diff(&turtle(a), &turtle(b)).unwrap();
        let expected = if expected.is_empty() {
            "same weighted graph\n".to_owned()
        } else {
            expected.to_owned()
        };
        assert_eq!(d.to_string(), expected);
    }

    #[test]
    fn the_same_graph_with_other_labels_is_the_same() {
        check(
            "ex:a ex:on ex:b {| wasn:weight 0.5 |} . _:x ex:p ex:a .",
            "ex:a ex:on ex:b . _:r rdf:reifies <<( ex:a ex:on ex:b )>> ; wasn:weight 0.5 . _:y ex:p ex:a .",
            "",
        );
    }

    #[test]
    fn a_changed_weight_is_listed_with_both_values() {
        check(
            "ex:a ex:on ex:b {| wasn:weight 0.5 |} .",
            "ex:a ex:on ex:b {| wasn:weight 0.7 |} .",
            "weights changed (1):\n  <http://example.org/a> <http://example.org/on> <http://example.org/b>: 0.5 → 0.7\n",
        );
    }

    #[test]
    fn edges_and_triples_on_one_side_are_listed() {
        check(
            "ex:a ex:on ex:b {| wasn:weight 0.5 ; ex:by ex:me |} . ex:a a ex:Cup .",
            "ex:a ex:on ex:b . ex:c ex:in ex:d {| wasn:weight 0.9 |} .",
            "weighted edges only in A (1):\n  <http://example.org/a> <http://example.org/on> <http://example.org/b>: 0.5\n\
             weighted edges only in B (1):\n  <http://example.org/c> <http://example.org/in> <http://example.org/d>: 0.9\n\
             triples only in A (2):\n  \
             << <http://example.org/a> <http://example.org/on> <http://example.org/b> >> <http://example.org/by> <http://example.org/me>\n  \
             <http://example.org/a> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <http://example.org/Cup>\n\
             triples only in B (1):\n  \
             <http://example.org/c> <http://example.org/in> <http://example.org/d>\n",
        );
    }

    #[test]
    fn blank_structure_alone_is_still_a_difference() {
        check(
            "_:x ex:p _:y . _:y ex:p _:x .",
            "_:x ex:p _:x . _:y ex:p _:y .",
            "the graphs differ only in how anonymous (blank) nodes connect\n",
        );
    }

    #[test]
    fn nquads_parse_errors_keep_their_cause() {
        let e = isomorphic_nquads("<a> <b> .", "").unwrap_err();
        assert!(matches!(e, DiffError::NQuads { which: "first", .. }), "{e}");
        assert!(std::error::Error::source(&e).is_some());
    }
}
