//! `wasn import-map`: turns a published semantic map (KnowRob, SOMA, any
//! OWL individuals with poses) into a wASN in OMRKF, driven by a mapping
//! file: classes (`wasn:mapsToClass`, following the source's own
//! `rdfs:subClassOf`; `wasn:ignoresClass` for what is left out on
//! purpose), relations (`wasn:mapsToProperty`, `wasn:mapsToInverse`,
//! weighted by `wasn:mappingWeight`), and poses, read by the mapping's own
//! SPARQL SELECT (`wasn:poseQuery`), from which topological viewpoints are
//! made so the robot has places to go.
//!
//! Architecture invariant: [`import_map`] is pure — quads in, quads out
//! (the caller writes or loads them); nothing here names a class, a
//! property or a pose form of any particular source ontology (those live in
//! the mapping files). [`read_source`] and [`Mapping::read`] are the only
//! IO, and keep a syntax error's line and column; the pose query runs on
//! the source alone, in a throwaway store ([`crate::store::select_over`]).

mod mapping;
mod pose;
mod viewpoint;
mod xml;

pub use mapping::{BUNDLED, Bundled, Choice, Mapping, choose};
pub use xml::normalise_xml_entities;

use crate::store::ParseMode;
use crate::vocab::{omrkf, wasn};
use oxigraph::io::RdfFormat;
use oxigraph::model::vocab::{rdf, rdfs};
use oxigraph::model::{
    BlankNode, GraphName, NamedNode, NamedNodeRef, NamedOrBlankNode, Quad, Term, Triple,
};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

/// What an import made.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct MapReport {
    /// Individuals kept, per OMRKF class.
    pub individuals: BTreeMap<String, usize>,
    /// Relations written.
    pub relations: usize,
    /// Viewpoints made.
    pub viewpoints: usize,
    /// Viewpoint links made.
    pub links: usize,
    /// Source individuals left out: of no mapped class and no ignored one.
    pub skipped: usize,
    /// Source individuals of a class the mapping ignores on purpose.
    pub ignored: usize,
    /// Skipped individuals per class they are typed with (one typed with
    /// two unmapped classes counts for both): what to add to the mapping.
    pub unmapped_classes: BTreeMap<String, usize>,
    /// Kept individuals the pose query placed.
    pub placed: usize,
}

impl MapReport {
    /// Whether the import mapped nothing, or skipped more than half of the
    /// source's individuals (ignored ones aside): a mapping that does not
    /// fit the map, which `wasn import-map` refuses unless told otherwise.
    #[must_use]
    pub fn is_partial(&self) -> bool {
        let kept: usize = self.individuals.values().sum();
        kept == 0 || self.skipped > kept
    }
}

/// A map or a mapping that cannot be read or used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MapError {
    /// A syntax error in the map or the mapping, as `path:line:col:
    /// message` where the parser gives a position.
    #[error(transparent)]
    Parse(#[from] crate::store::LoadError),
    /// A file that cannot be read.
    #[error("cannot read {path}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A map whose syntax cannot be told from its extension.
    #[error("{path}: unknown RDF format (use a known extension)")]
    UnknownFormat {
        /// The file.
        path: String,
    },
    /// A `wasn:mappingWeight` that is not a number in \[0,1\].
    #[error("invalid mapping: mapping weight not in [0,1]: {statement}")]
    Weight {
        /// The offending statement, in N-Triples.
        statement: String,
    },
    /// A `wasn:poseQuery` that is not a string, does not parse, is no
    /// SELECT, lacks `?object ?x ?y`, or fails to run.
    #[error("invalid mapping {mapping}: pose query {message}")]
    PoseQuery {
        /// The mapping file.
        mapping: String,
        /// What is wrong, with the parser's position inside the query.
        message: String,
    },
    /// A pose setting of the fixed matrix path the pose query replaced.
    #[error(
        "invalid mapping {mapping}: {setting} is retired; read poses with a wasn:poseQuery SELECT (README, \"Importing a semantic map\")"
    )]
    RetiredSetting {
        /// The mapping file.
        mapping: String,
        /// The setting, as `wasn:poseMatrix`.
        setting: String,
    },
    /// No bundled mapping knows the source's namespaces.
    #[error(
        "no bundled mapping fits this map; its classes come from {}: write a mapping file (README, \"Importing a semantic map\") and pass --mapping",
        namespaces.iter().take(5).map(|(ns, n)| format!("<{ns}> ({n})")).collect::<Vec<_>>().join(", ")
    )]
    NoMapping {
        /// The source's class namespaces and how many individuals each
        /// types, most first.
        namespaces: Vec<(String, usize)>,
    },
    /// A `wasn:mapsToClass`, `wasn:mapsToProperty` or `wasn:mapsToInverse`
    /// whose target is not an IRI.
    #[error("invalid mapping: {what} target is not an IRI: {statement}")]
    Target {
        /// `class`, `property` or `ignored class`.
        what: &'static str,
        /// The offending statement, in N-Triples.
        statement: String,
    },
}

/// Parses `bytes` leniently: published maps carry build-time placeholders
/// in IRIs they do not use (KnowRob: `file://@OWL_PATH_PREFIX@/…` imports);
/// only mapped individuals and relations reach the output.
fn parse(path: &str, bytes: &[u8], format: RdfFormat) -> Result<Vec<Quad>, MapError> {
    Ok(crate::store::parse_slice(
        path,
        bytes,
        format,
        ParseMode::Lenient,
    )?)
}

/// Reads a published map, in the syntax its extension names (`.owl` and
/// `.xml` are RDF/XML, whose Protégé-era entity declarations are
/// normalised first, see [`normalise_xml_entities`]).
///
/// # Errors
/// [`MapError::Io`], [`MapError::UnknownFormat`], or a syntax error with
/// its position.
pub fn read_source(path: &Path) -> Result<Vec<Quad>, MapError> {
    let name = path.display().to_string();
    let format = crate::store::format_from_path(path)
        .ok_or_else(|| MapError::UnknownFormat { path: name.clone() })?;
    let bytes = std::fs::read(path).map_err(|source| MapError::Io {
        path: name.clone(),
        source,
    })?;
    if format == RdfFormat::RdfXml {
        let text = String::from_utf8_lossy(&bytes);
        parse(&name, normalise_xml_entities(&text).as_bytes(), format)
    } else {
        parse(&name, &bytes, format)
    }
}

fn named(t: &Term) -> Option<&NamedNode> {
    match t {
        Term::NamedNode(n) => Some(n),
        _ => None,
    }
}

fn subject(q: &Quad) -> Option<&NamedNode> {
    match &q.subject {
        NamedOrBlankNode::NamedNode(n) => Some(n),
        NamedOrBlankNode::BlankNode(_) => None,
    }
}

fn number(t: &Term) -> Option<f64> {
    match t {
        Term::Literal(l) => l.value().trim().parse().ok(),
        _ => None,
    }
}

/// OWL's own classes (`owl:NamedIndividual`, …) say nothing of what an
/// individual is.
fn is_owl(class: &NamedNode) -> bool {
    class.as_str().starts_with("http://www.w3.org/2002/07/owl#")
}

/// The output of an import: default-graph quads, weighted edges as a
/// triple plus a reifier `_:m0`, `_:m1`, … (in output order, so the same
/// inputs give the same quads) carrying `wasn:weight`.
#[derive(Default)]
struct Out {
    quads: Vec<Quad>,
    reifiers: usize,
}

impl Out {
    fn plain(&mut self, s: &NamedNode, p: NamedNodeRef<'_>, o: impl Into<Term>) {
        self.quads
            .push(Quad::new(s.clone(), p, o, GraphName::DefaultGraph));
    }

    /// `s p o {| wasn:weight w |}`.
    fn weighted(&mut self, s: &NamedNode, p: NamedNodeRef<'_>, o: &NamedNode, w: f64) {
        self.plain(s, p, o.clone());
        let reifier = BlankNode::new_unchecked(format!("m{}", self.reifiers));
        self.reifiers += 1;
        let t = Triple::new(s.clone(), p, o.clone());
        self.quads.push(Quad::new(
            reifier.clone(),
            rdf::REIFIES,
            t,
            GraphName::DefaultGraph,
        ));
        self.quads.push(Quad::new(
            reifier,
            wasn::WEIGHT,
            super::decimal(w),
            GraphName::DefaultGraph,
        ));
    }
}

/// Maps `source` (the published map) with `mapping` to OMRKF quads (default
/// graph). Reifiers are blank nodes with readable labels: pass the quads
/// through [`super::fresh_blank_nodes`] before adding them to a store that
/// may hold those labels already.
///
/// # Errors
/// A pose query that lacks `?object ?x ?y` or fails to run.
pub fn import_map(source: &[Quad], mapping: &Mapping) -> Result<(Vec<Quad>, MapReport), MapError> {
    let mut m = mapping.clone();
    m.close_subclasses(source);
    let (kept, mut report) = keep_individuals(&m, source);
    let mut t = Out::default();
    for (x, k) in &kept {
        t.plain(x, rdf::TYPE, k.clone());
    }
    let inside = relations(&m, source, &kept, &mut t, &mut report);
    let Some(query) = &m.pose_query else {
        return Ok((t.quads, report));
    };
    let poses = pose::read(&m.name, query, source)?;
    report.placed = poses.keys().filter(|x| kept.contains_key(*x)).count();
    // A name from the pose query, for objects the source gives no label.
    let labelled: BTreeSet<&NamedNode> = source
        .iter()
        .filter(|q| q.predicate == rdfs::LABEL)
        .filter_map(subject)
        .collect();
    for (x, p) in &poses {
        if let (true, false, Some(name)) = (kept.contains_key(x), labelled.contains(x), &p.name) {
            t.plain(x, rdfs::LABEL, name.clone());
        }
    }
    if let Some(d) = m.viewpoint_distance {
        let placed = pose::top_level(&poses, &kept, &inside);
        viewpoint::viewpoints(&placed, &kept, &inside, &mut t, &mut report);
        viewpoint::link_viewpoints(&placed, d, &mut t, &mut report);
    }
    Ok((t.quads, report))
}

/// The individuals of a mapped class, with their OMRKF class, and the
/// counts of what was left out.
fn keep_individuals(m: &Mapping, source: &[Quad]) -> (BTreeMap<NamedNode, NamedNode>, MapReport) {
    let mut kept: BTreeMap<NamedNode, NamedNode> = BTreeMap::new();
    let mut types: BTreeMap<&NamedNode, Vec<&NamedNode>> = BTreeMap::new();
    for q in source.iter().filter(|q| q.predicate == rdf::TYPE) {
        let (Some(x), Some(c)) = (subject(q), named(&q.object)) else {
            continue;
        };
        if is_owl(c) {
            continue;
        }
        types.entry(x).or_default().push(c);
        if let Some(k) = m.classes.get(c) {
            kept.entry(x.clone()).or_insert_with(|| k.clone());
        }
    }
    let mut report = MapReport::default();
    for k in kept.values() {
        *report.individuals.entry(k.as_str().to_owned()).or_default() += 1;
    }
    for (x, classes) in &types {
        if kept.contains_key(*x) {
            continue;
        }
        if classes.iter().any(|c| m.ignored.contains(*c)) {
            report.ignored += 1;
            continue;
        }
        report.skipped += 1;
        for c in classes.iter().collect::<BTreeSet<_>>() {
            *report
                .unmapped_classes
                .entry(c.as_str().to_owned())
                .or_default() += 1;
        }
    }
    (kept, report)
}

/// The mapped relations between kept individuals (and their labels);
/// returns the `in` targets of each, for finding parts and rooms.
fn relations(
    m: &Mapping,
    source: &[Quad],
    kept: &BTreeMap<NamedNode, NamedNode>,
    t: &mut Out,
    report: &mut MapReport,
) -> HashMap<NamedNode, Vec<NamedNode>> {
    let mut inside: HashMap<NamedNode, Vec<NamedNode>> = HashMap::new();
    let mut written = BTreeSet::new();
    for q in source {
        let Some((target, inverse, w)) = m.properties.get(&q.predicate) else {
            if q.predicate == rdfs::LABEL {
                if let Some(x) = subject(q).filter(|x| kept.contains_key(*x)) {
                    t.plain(x, rdfs::LABEL, q.object.clone());
                }
            }
            continue;
        };
        let (Some(a), Some(b)) = (subject(q), named(&q.object)) else {
            continue;
        };
        if !kept.contains_key(a) || !kept.contains_key(b) {
            continue;
        }
        let (s, o) = if *inverse { (b, a) } else { (a, b) };
        if written.insert((s.clone(), target.clone(), o.clone())) {
            t.weighted(s, target.as_ref(), o, *w);
            report.relations += 1;
            if *target == omrkf::IN {
                inside.entry(s.clone()).or_default().push(o.clone());
            }
        }
    }
    inside
}
