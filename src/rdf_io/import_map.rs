//! `wasn import-map`: turns a published semantic map (KnowRob, SOMA, any
//! OWL individuals with poses) into a wASN in OMRKF, driven by a mapping
//! file: classes (`wasn:mapsToClass`, following the source's own
//! `rdfs:subClassOf`), relations (`wasn:mapsToProperty`,
//! `wasn:mapsToInverse`, weighted by `wasn:mappingWeight`), and poses, from
//! which topological viewpoints are made so the robot has places to go.
//!
//! Architecture invariant: [`import_map`] is pure — quads in, quads out
//! (the caller writes or loads them); nothing here names a class of any
//! particular source ontology. [`read_source`] and [`read_mapping_file`]
//! are the only IO, and keep a syntax error's line and column.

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
    /// Source individuals left out (no mapped class).
    pub skipped: usize,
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
    /// A `wasn:mapsToClass`, `wasn:mapsToProperty` or `wasn:mapsToInverse`
    /// whose target is not an IRI.
    #[error("invalid mapping: {what} target is not an IRI: {statement}")]
    Target {
        /// `class` or `property`.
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

/// Reads a mapping file (Turtle), or the bundled
/// `ontology/knowrob-mapping.ttl` when `path` is `None`.
///
/// # Errors
/// [`MapError::Io`], or a syntax error with its position.
pub fn read_mapping_file(path: Option<&Path>) -> Result<Vec<Quad>, MapError> {
    match path {
        Some(p) => {
            let name = p.display().to_string();
            let bytes = std::fs::read(p).map_err(|source| MapError::Io {
                path: name.clone(),
                source,
            })?;
            parse(&name, &bytes, RdfFormat::Turtle)
        }
        None => parse(
            "knowrob-mapping.ttl",
            crate::vocab::KNOWROB_MAPPING_TTL.as_bytes(),
            RdfFormat::Turtle,
        ),
    }
}

#[derive(Debug, Default)]
struct Mapping {
    classes: HashMap<NamedNode, NamedNode>,
    properties: HashMap<NamedNode, (NamedNode, bool, f64)>,
    pose_object: Option<NamedNode>,
    pose_matrix: Option<NamedNode>,
    pose_x: Option<NamedNode>,
    pose_y: Option<NamedNode>,
    viewpoint_distance: Option<f64>,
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

fn read_mapping(quads: &[Quad]) -> Result<Mapping, MapError> {
    let mut m = Mapping::default();
    let mut weights: HashMap<NamedNode, f64> = HashMap::new();
    for q in quads {
        if q.predicate == wasn::MAPPING_WEIGHT {
            let w = number(&q.object)
                .filter(|w| (0.0..=1.0).contains(w))
                .ok_or_else(|| MapError::Weight {
                    statement: q.to_string(),
                })?;
            if let Some(s) = subject(q) {
                weights.insert(s.clone(), w);
            }
        }
    }
    for q in quads {
        let (Some(s), p) = (subject(q), &q.predicate) else {
            // Settings live on a blank wasn:Mapping node.
            let p = &q.predicate;
            if *p == wasn::POSE_OBJECT {
                m.pose_object = named(&q.object).cloned();
            } else if *p == wasn::POSE_MATRIX {
                m.pose_matrix = named(&q.object).cloned();
            } else if *p == wasn::POSE_X {
                m.pose_x = named(&q.object).cloned();
            } else if *p == wasn::POSE_Y {
                m.pose_y = named(&q.object).cloned();
            } else if *p == wasn::VIEWPOINT_DISTANCE {
                m.viewpoint_distance = number(&q.object);
            }
            continue;
        };
        let target = named(&q.object);
        if *p == wasn::MAPS_TO_CLASS {
            let t = target.ok_or_else(|| MapError::Target {
                what: "class",
                statement: q.to_string(),
            })?;
            m.classes.insert(s.clone(), t.clone());
        } else if *p == wasn::MAPS_TO_PROPERTY || *p == wasn::MAPS_TO_INVERSE {
            let t = target.ok_or_else(|| MapError::Target {
                what: "property",
                statement: q.to_string(),
            })?;
            let w = weights
                .get(s)
                .copied()
                .unwrap_or(crate::model::DEFAULT_WEIGHT);
            m.properties
                .insert(s.clone(), (t.clone(), *p == wasn::MAPS_TO_INVERSE, w));
        }
    }
    Ok(m)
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
/// A mapping weight outside \[0,1\] or a mapping target that is not an IRI.
pub fn import_map(source: &[Quad], mapping: &[Quad]) -> Result<(Vec<Quad>, MapReport), MapError> {
    let mut m = read_mapping(mapping)?;
    close_subclasses(&mut m, source);
    let (kept, skipped) = keep_individuals(&m, source);
    let mut report = MapReport {
        skipped,
        ..MapReport::default()
    };
    for k in kept.values() {
        *report.individuals.entry(k.as_str().to_owned()).or_default() += 1;
    }
    let mut t = Out::default();
    for (x, k) in &kept {
        t.plain(x, rdf::TYPE, k.clone());
    }
    let inside = relations(&m, source, &kept, &mut t, &mut report);
    if let Some(pose) = Pose::of(&m) {
        let placed = pose.placed(source, &kept, &inside);
        viewpoints(&placed, &kept, &inside, &mut t, &mut report);
        link_viewpoints(&placed, pose.distance, &mut t, &mut report);
    }
    Ok((t.quads, report))
}

/// Source subclasses follow their mapped superclass.
fn close_subclasses(m: &mut Mapping, source: &[Quad]) {
    let mut changed = true;
    while changed {
        changed = false;
        for q in source {
            if q.predicate != rdfs::SUB_CLASS_OF {
                continue;
            }
            if let (Some(sub), Some(sup)) = (subject(q), named(&q.object)) {
                if !m.classes.contains_key(sub) {
                    if let Some(k) = m.classes.get(sup).cloned() {
                        m.classes.insert(sub.clone(), k);
                        changed = true;
                    }
                }
            }
        }
    }
}

/// The individuals of a mapped class, with their OMRKF class, and how many
/// typed individuals were left out.
fn keep_individuals(m: &Mapping, source: &[Quad]) -> (BTreeMap<NamedNode, NamedNode>, usize) {
    let mut kept: BTreeMap<NamedNode, NamedNode> = BTreeMap::new();
    let mut typed: BTreeSet<NamedNode> = BTreeSet::new();
    for q in source {
        if q.predicate != rdf::TYPE {
            continue;
        }
        let (Some(x), Some(c)) = (subject(q), named(&q.object)) else {
            continue;
        };
        if c.as_str().starts_with("http://www.w3.org/2002/07/owl#") {
            continue;
        }
        typed.insert(x.clone());
        if let Some(k) = m.classes.get(c) {
            kept.entry(x.clone()).or_insert_with(|| k.clone());
        }
    }
    let skipped = typed.iter().filter(|x| !kept.contains_key(*x)).count();
    (kept, skipped)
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

/// How the mapping reads poses: an event relates an object to a matrix
/// whose translation the x and y properties give.
struct Pose<'m> {
    object: &'m NamedNode,
    matrix: &'m NamedNode,
    x: &'m NamedNode,
    y: &'m NamedNode,
    distance: f64,
}

impl<'m> Pose<'m> {
    fn of(m: &'m Mapping) -> Option<Self> {
        Some(Self {
            object: m.pose_object.as_ref()?,
            matrix: m.pose_matrix.as_ref()?,
            x: m.pose_x.as_ref()?,
            y: m.pose_y.as_ref()?,
            distance: m.viewpoint_distance?,
        })
    }

    /// Every placed top-level object (not a room, not inside anything but
    /// rooms) with its position.
    fn placed(
        &self,
        source: &[Quad],
        kept: &BTreeMap<NamedNode, NamedNode>,
        inside: &HashMap<NamedNode, Vec<NamedNode>>,
    ) -> BTreeMap<NamedNode, (f64, f64)> {
        let mut object_of: HashMap<&NamedOrBlankNode, &NamedNode> = HashMap::new();
        let mut matrix_of: HashMap<&NamedOrBlankNode, &NamedNode> = HashMap::new();
        let mut xs: HashMap<&NamedNode, f64> = HashMap::new();
        let mut ys: HashMap<&NamedNode, f64> = HashMap::new();
        for q in source {
            if q.predicate == *self.object {
                if let Some(o) = named(&q.object) {
                    object_of.insert(&q.subject, o);
                }
            } else if q.predicate == *self.matrix {
                if let Some(o) = named(&q.object) {
                    matrix_of.insert(&q.subject, o);
                }
            } else if let (true, Some(s)) = (q.predicate == *self.x, subject(q)) {
                if let Some(v) = number(&q.object) {
                    xs.insert(s, v);
                }
            } else if let (true, Some(s)) = (q.predicate == *self.y, subject(q)) {
                if let Some(v) = number(&q.object) {
                    ys.insert(s, v);
                }
            }
        }
        let is_room = |x: &NamedNode| kept.get(x).is_some_and(|k| *k == omrkf::ROOM);
        let mut placed = BTreeMap::new();
        for (event, object) in &object_of {
            let Some(matrix) = matrix_of.get(event) else {
                continue;
            };
            let (Some(x), Some(y)) = (xs.get(matrix), ys.get(matrix)) else {
                continue;
            };
            let top_level = inside
                .get(*object)
                .is_none_or(|outer| outer.iter().all(&is_room));
            if kept.get(*object).is_some_and(|k| *k != omrkf::ROOM) && top_level {
                placed.insert((*object).clone(), (*x, *y));
            }
        }
        placed
    }
}

/// The viewpoint of a placed object: the source's IRI with a suffix.
fn viewpoint(x: &NamedNode) -> NamedNode {
    NamedNode::new_unchecked(format!("{}-viewpoint", x.as_str()))
}

/// A viewpoint in front of every placed object, near it and in its rooms.
fn viewpoints(
    placed: &BTreeMap<NamedNode, (f64, f64)>,
    kept: &BTreeMap<NamedNode, NamedNode>,
    inside: &HashMap<NamedNode, Vec<NamedNode>>,
    t: &mut Out,
    report: &mut MapReport,
) {
    let is_room = |x: &NamedNode| kept.get(x).is_some_and(|k| *k == omrkf::ROOM);
    for x in placed.keys() {
        let vp = viewpoint(x);
        t.plain(&vp, rdf::TYPE, omrkf::TOPOLOGICAL_NODE);
        t.weighted(x, omrkf::NEAR, &vp, 0.8);
        for room in inside.get(x).into_iter().flatten().filter(|r| is_room(r)) {
            t.weighted(&vp, omrkf::IN, room, 0.9);
        }
        report.viewpoints += 1;
    }
}

/// Links between viewpoints, nearest first: each links to its two nearest
/// within `d` (a dense mesh would make every viewpoint look like the way to
/// any goal), and a spanning tree links what is left apart.
fn link_viewpoints(
    placed: &BTreeMap<NamedNode, (f64, f64)>,
    d: f64,
    t: &mut Out,
    report: &mut MapReport,
) {
    let list: Vec<(&NamedNode, &(f64, f64))> = placed.iter().collect();
    let dist = |i: usize, j: usize| {
        let (a, b) = (list[i].1, list[j].1);
        ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
    };
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..list.len() {
        for j in i + 1..list.len() {
            pairs.push((dist(i, j), i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then((a.1, a.2).cmp(&(b.1, b.2))));
    let mut components = petgraph::unionfind::UnionFind::<usize>::new(list.len());
    let mut degree = vec![0usize; list.len()];
    for (dist, i, j) in pairs {
        let spanning = components.union(i, j);
        let near = dist <= d && (degree[i] < 2 || degree[j] < 2);
        if near || spanning {
            degree[i] += 1;
            degree[j] += 1;
            // Nearer viewpoints are more reliably traversable; a derived
            // link is trusted less than a mapped relation.
            let w = ((0.7 - 0.3 * (dist / d).min(1.0)) * 100.0).round() / 100.0;
            let (a, b) = (viewpoint(list[i].0), viewpoint(list[j].0));
            t.weighted(&a, omrkf::CONNECTED_TO, &b, w);
            report.links += 1;
        }
    }
}

/// Rewrites `<!ENTITY name 'value'>` declarations of an XML document's
/// internal subset with double quotes. Both are valid XML, but oxigraph's
/// RDF/XML parser accepts only the second; Protégé-era OWL files (KnowRob's
/// among them) use the first. Values containing `"` are left alone.
#[must_use]
pub fn normalise_xml_entities(text: &str) -> std::borrow::Cow<'_, str> {
    let Some(start) = text.find("<!DOCTYPE") else {
        return text.into();
    };
    let end = text[start..].find("]>").map_or(text.len(), |e| start + e);
    let subset = &text[start..end];
    if !subset.contains("<!ENTITY") || !subset.contains('\'') {
        return text.into();
    }
    let mut out = String::with_capacity(text.len());
    out.push_str(&text[..start]);
    let mut rest = subset;
    while let Some(i) = rest.find("<!ENTITY") {
        out.push_str(&rest[..i]);
        let decl_end = rest[i..].find('>').map_or(rest.len(), |e| i + e + 1);
        let decl = &rest[i..decl_end];
        match (decl.find('\''), decl.rfind('\'')) {
            (Some(a), Some(b)) if a < b && !decl[a + 1..b].contains('"') => {
                out.push_str(&decl[..a]);
                out.push('"');
                out.push_str(&decl[a + 1..b]);
                out.push('"');
                out.push_str(&decl[b + 1..]);
            }
            _ => out.push_str(decl),
        }
        rest = &rest[decl_end..];
    }
    out.push_str(rest);
    out.push_str(&text[end..]);
    out.into()
}
