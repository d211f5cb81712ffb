//! A mapping file read into what the import needs, the mappings bundled
//! with the binary, and the choice among them by a source map's
//! namespaces.

use super::{MapError, named, number, parse, subject};
use crate::vocab::wasn;
use oxigraph::io::RdfFormat;
use oxigraph::model::vocab::rdf;
use oxigraph::model::{NamedNode, Quad, Term};
use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};
use std::path::Path;

/// A mapping, read and checked: source classes and properties onto OMRKF,
/// classes left out on purpose, and how poses are read.
#[derive(Debug, Default, Clone)]
pub struct Mapping {
    /// The file it came from, for messages.
    pub(super) name: String,
    pub(super) classes: HashMap<NamedNode, NamedNode>,
    pub(super) ignored: HashSet<NamedNode>,
    /// Source property → (OMRKF relation, inverse?, weight).
    pub(super) properties: HashMap<NamedNode, (NamedNode, bool, f64)>,
    pub(super) pose_query: Option<spargebra::Query>,
    pub(super) viewpoint_distance: Option<f64>,
}

impl Mapping {
    /// Reads a mapping file (Turtle).
    ///
    /// # Errors
    /// [`MapError::Io`], a syntax error with its position, or an invalid
    /// mapping (see [`Mapping::from_quads`]).
    pub fn read(path: &Path) -> Result<Self, MapError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| MapError::Io {
            path: name.clone(),
            source,
        })?;
        Self::from_quads(&name, &parse(&name, &bytes, RdfFormat::Turtle)?)
    }

    /// Reads a mapping from its quads; `name` is for messages.
    ///
    /// # Errors
    /// A mapping weight outside \[0,1\], a target that is not an IRI, a
    /// pose query that does not parse or is no SELECT, or a retired pose
    /// setting ([`MapError::RetiredSetting`]).
    pub fn from_quads(name: &str, quads: &[Quad]) -> Result<Self, MapError> {
        let mut m = Self {
            name: name.to_owned(),
            ..Self::default()
        };
        let weights = weights(quads)?;
        for q in quads {
            let p = &q.predicate;
            if *p == wasn::POSE_OBJECT
                || *p == wasn::POSE_MATRIX
                || *p == wasn::POSE_X
                || *p == wasn::POSE_Y
            {
                return Err(MapError::RetiredSetting {
                    mapping: m.name.clone(),
                    setting: crate::vocab::compact(p.as_str()),
                });
            } else if *p == wasn::POSE_QUERY {
                m.pose_query = Some(pose_query(&m.name, &q.object)?);
            } else if *p == wasn::VIEWPOINT_DISTANCE {
                m.viewpoint_distance = number(&q.object);
            } else if *p == wasn::IGNORES_CLASS {
                let c = target(q, "ignored class")?;
                m.ignored.insert(c.clone());
            } else if let Some(s) = subject(q) {
                if *p == wasn::MAPS_TO_CLASS {
                    m.classes.insert(s.clone(), target(q, "class")?.clone());
                } else if *p == wasn::MAPS_TO_PROPERTY || *p == wasn::MAPS_TO_INVERSE {
                    let w = weights
                        .get(s)
                        .copied()
                        .unwrap_or(crate::model::DEFAULT_WEIGHT);
                    let t = target(q, "property")?.clone();
                    m.properties
                        .insert(s.clone(), (t, *p == wasn::MAPS_TO_INVERSE, w));
                }
            }
        }
        Ok(m)
    }

    /// The namespaces of the source classes this mapping names (mapped or
    /// ignored): what [`choose`] matches a source map against.
    fn namespaces(&self) -> BTreeSet<&str> {
        self.classes
            .keys()
            .chain(&self.ignored)
            .map(|c| namespace(c.as_str()))
            .collect()
    }

    /// Source subclasses follow their mapped (or ignored) superclass; a
    /// class the mapping names itself keeps what the mapping says.
    pub(super) fn close_subclasses(&mut self, source: &[Quad]) {
        use oxigraph::model::vocab::rdfs;
        let mut changed = true;
        while changed {
            changed = false;
            for q in source {
                if q.predicate != rdfs::SUB_CLASS_OF {
                    continue;
                }
                let (Some(sub), Some(sup)) = (subject(q), named(&q.object)) else {
                    continue;
                };
                if self.classes.contains_key(sub) || self.ignored.contains(sub) {
                    continue;
                }
                if let Some(k) = self.classes.get(sup).cloned() {
                    self.classes.insert(sub.clone(), k);
                    changed = true;
                } else if self.ignored.contains(sup) {
                    self.ignored.insert(sub.clone());
                    changed = true;
                }
            }
        }
    }
}

fn weights(quads: &[Quad]) -> Result<HashMap<NamedNode, f64>, MapError> {
    let mut weights = HashMap::new();
    for q in quads.iter().filter(|q| q.predicate == wasn::MAPPING_WEIGHT) {
        let w = number(&q.object)
            .filter(|w| (0.0..=1.0).contains(w))
            .ok_or_else(|| MapError::Weight {
                statement: q.to_string(),
            })?;
        if let Some(s) = subject(q) {
            weights.insert(s.clone(), w);
        }
    }
    Ok(weights)
}

fn target<'q>(q: &'q Quad, what: &'static str) -> Result<&'q NamedNode, MapError> {
    named(&q.object).ok_or_else(|| MapError::Target {
        what,
        statement: q.to_string(),
    })
}

/// The pose query: a literal holding a SELECT.
fn pose_query(mapping: &str, object: &Term) -> Result<spargebra::Query, MapError> {
    let bad = |message: String| MapError::PoseQuery {
        mapping: mapping.to_owned(),
        message,
    };
    let Term::Literal(text) = object else {
        return Err(bad("must be a string holding a SPARQL SELECT".to_owned()));
    };
    crate::store::parse_select(text.value()).map_err(|e| match e {
        crate::store::StoreError::NotASelect => bad("is not a SELECT".to_owned()),
        // The position is the query's own line and column.
        other => bad(format!(
            "does not parse (line:column of the query): {other}"
        )),
    })
}

/// The namespace of an IRI: up to its last `#` or `/`.
fn namespace(iri: &str) -> &str {
    iri.rfind(['#', '/']).map_or(iri, |i| &iri[..=i])
}

/// A mapping shipped inside the binary.
#[derive(Debug, Clone, Copy)]
pub struct Bundled {
    /// Its short name (`knowrob`, `soma`).
    pub name: &'static str,
    /// The file it comes from, under `ontology/`.
    pub file: &'static str,
    text: &'static str,
}

impl Bundled {
    /// The mapping, read.
    ///
    /// # Errors
    /// Only if the bundled file were broken (a test reads every one).
    pub fn mapping(&self) -> Result<Mapping, MapError> {
        let quads = parse(self.file, self.text.as_bytes(), RdfFormat::Turtle)?;
        Mapping::from_quads(self.file, &quads)
    }
}

/// The mappings bundled with the binary, in the order ties are broken.
pub const BUNDLED: &[Bundled] = &[
    Bundled {
        name: "knowrob",
        file: "ontology/knowrob-mapping.ttl",
        text: crate::vocab::KNOWROB_MAPPING_TTL,
    },
    Bundled {
        name: "soma",
        file: "ontology/soma-mapping.ttl",
        text: crate::vocab::SOMA_MAPPING_TTL,
    },
];

/// Which bundled mapping fits a source map, and why.
#[derive(Debug, Clone)]
pub struct Choice {
    /// The mapping chosen.
    pub bundled: Bundled,
    /// Typed individuals of the source in the mapping's namespaces.
    pub matched: usize,
    /// Typed individuals of the source.
    pub typed: usize,
}

/// Chooses the bundled mapping whose class namespaces type the most of
/// the source's individuals.
///
/// # Errors
/// [`MapError::NoMapping`], with the source's namespaces, when none fits.
pub fn choose(source: &[Quad]) -> Result<Choice, MapError> {
    let mut per_namespace: BTreeMap<&str, usize> = BTreeMap::new();
    let mut typed = 0;
    for q in source.iter().filter(|q| q.predicate == rdf::TYPE) {
        if let (Some(_), Some(c)) = (subject(q), named(&q.object)) {
            if !super::is_owl(c) {
                *per_namespace.entry(namespace(c.as_str())).or_default() += 1;
                typed += 1;
            }
        }
    }
    let mut best: Option<Choice> = None;
    for b in BUNDLED {
        let mapping = b.mapping()?;
        let spaces = mapping.namespaces();
        let matched = per_namespace
            .iter()
            .filter(|(ns, _)| spaces.contains(*ns))
            .map(|(_, n)| n)
            .sum();
        if matched > 0 && best.as_ref().is_none_or(|c| matched > c.matched) {
            best = Some(Choice {
                bundled: *b,
                matched,
                typed,
            });
        }
    }
    best.ok_or_else(|| {
        let mut namespaces: Vec<(String, usize)> = per_namespace
            .into_iter()
            .map(|(ns, n)| (ns.to_owned(), n))
            .collect();
        namespaces.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        MapError::NoMapping { namespaces }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bundled_mapping_reads_and_has_a_pose_query() -> Result<(), MapError> {
        for b in BUNDLED {
            let m = b.mapping()?;
            assert!(!m.classes.is_empty(), "{}", b.name);
            assert!(m.pose_query.is_some(), "{}", b.name);
            assert!(m.viewpoint_distance.is_some(), "{}", b.name);
        }
        Ok(())
    }

    #[test]
    fn a_namespace_ends_at_the_last_hash_or_slash() {
        assert_eq!(namespace("http://a.org/x#Y"), "http://a.org/x#");
        assert_eq!(namespace("http://a.org/x/Y"), "http://a.org/x/");
        assert_eq!(namespace("urn:x"), "urn:x");
    }
}
