//! The only module that talks to oxigraph: opening stores, transactional
//! loads with weight validation, the named queries of `queries/`, SPARQL
//! query and update, export, statistics and validation.
//!
//! Architecture invariant: every query the product runs is a file in
//! `queries/`, parsed here, with terms bound by `substitute_variable`; no
//! SPARQL text is ever assembled from input.

use crate::model::{DEFAULT_WEIGHT, NodeClass, Weight, WeightError, WeightedEdge};
use crate::vocab::{self, omrkf, wasn};
use oxigraph::io::{RdfFormat, RdfParseError, RdfParser, RdfSerializer};
use oxigraph::model::vocab::rdf;
use oxigraph::model::{
    GraphName, GraphNameRef, Literal, NamedNode, NamedNodeRef, NamedOrBlankNode, Quad, Term,
    Triple, Variable,
};
use oxigraph::sparql::{
    PreparedSparqlQuery, QueryEvaluationError, QueryResults, QuerySolution, SparqlEvaluator,
    SparqlSyntaxError, UpdateEvaluationError,
};
use oxigraph::store::{StorageError, Store as OxStore};
use std::collections::{BTreeMap, HashMap};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// The named graph the OMRKF ontology and the wasn vocabulary are kept in.
pub const ONTOLOGY_GRAPH: NamedNodeRef<'static> =
    NamedNodeRef::new_unchecked("https://w3id.org/wasn/omrkf");

/// The queries of `queries/`, embedded at build time.
pub mod queries {
    /// (file name, text) of every query, for the test that parses them all.
    pub const ALL: &[(&str, &str)] = &[
        ("neighbours.rq", NEIGHBOURS),
        ("relation_schema.rq", RELATION_SCHEMA),
        ("node_exists.rq", NODE_EXISTS),
        ("all_edges.rq", ALL_EDGES),
        ("edge_reifiers.rq", EDGE_REIFIERS),
        ("predicate_mean_weight.rq", PREDICATE_MEAN_WEIGHT),
        ("stats_classes.rq", STATS_CLASSES),
        ("stats_predicates.rq", STATS_PREDICATES),
        ("weights.rq", WEIGHTS),
        ("validate_has_action.rq", VALIDATE_HAS_ACTION),
        ("validate_untyped.rq", VALIDATE_UNTYPED),
        ("active_episode.rq", ACTIVE_EPISODE),
        ("episode_events.rq", EPISODE_EVENTS),
        ("action_is_epistemic.rq", ACTION_IS_EPISTEMIC),
        ("class_hierarchy.rq", CLASS_HIERARCHY),
        ("class_couplings.rq", CLASS_COUPLINGS),
        ("node_info.rq", NODE_INFO),
    ];
    macro_rules! q {
        ($($name:ident = $file:literal;)*) => {$(
            #[doc = concat!("`queries/", $file, "`")]
            pub const $name: &str = include_str!(concat!("../queries/", $file));
        )*};
    }
    q! {
        NEIGHBOURS = "neighbours.rq";
        RELATION_SCHEMA = "relation_schema.rq";
        NODE_EXISTS = "node_exists.rq";
        ALL_EDGES = "all_edges.rq";
        EDGE_REIFIERS = "edge_reifiers.rq";
        PREDICATE_MEAN_WEIGHT = "predicate_mean_weight.rq";
        STATS_CLASSES = "stats_classes.rq";
        STATS_PREDICATES = "stats_predicates.rq";
        WEIGHTS = "weights.rq";
        VALIDATE_HAS_ACTION = "validate_has_action.rq";
        VALIDATE_UNTYPED = "validate_untyped.rq";
        ACTIVE_EPISODE = "active_episode.rq";
        EPISODE_EVENTS = "episode_events.rq";
        ACTION_IS_EPISTEMIC = "action_is_epistemic.rq";
        CLASS_HIERARCHY = "class_hierarchy.rq";
        CLASS_COUPLINGS = "class_couplings.rq";
        NODE_INFO = "node_info.rq";
    }
}

/// Errors of the store boundary.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StoreError {
    /// Another process holds the store.
    #[error("the store {path} is in use by another process (close it, or pass another --store)")]
    Locked {
        /// The store directory.
        path: PathBuf,
    },
    /// The store could not be opened.
    #[error("cannot open the store {path}")]
    Open {
        /// The store directory.
        path: PathBuf,
        /// The cause.
        #[source]
        source: StorageError,
    },
    /// A storage failure.
    #[error("storage error")]
    Storage(#[from] StorageError),
    /// A SPARQL query or update that does not parse; the message starts
    /// with the position (`error at LINE:COLUMN`).
    #[error("invalid SPARQL: {}", shorten_syntax(.0))]
    Syntax(SparqlSyntaxError),
    /// A query that failed to evaluate.
    #[error("query evaluation failed")]
    Query(#[from] QueryEvaluationError),
    /// An update that failed to evaluate.
    #[error("update failed")]
    Update(#[from] UpdateEvaluationError),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A load that was refused; the store is unchanged.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// A term the knowledge base does not know.
    #[error("unknown IRI <{0}>: it appears in no triple of the knowledge base")]
    UnknownIri(String),
    /// A weight out of \[0,1\] stored in the knowledge base.
    #[error("invalid weight on {triple}: {source}")]
    Weight {
        /// The weighted triple.
        triple: String,
        /// The cause.
        #[source]
        source: WeightError,
    },
    /// A result of the wrong shape from a named query (a bug in `queries/`).
    #[error("query {0} returned an unexpected result form")]
    Shape(&'static str),
}

/// Why a load was refused. The store is left exactly as it was.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoadError {
    /// A syntax error with its position (1-based line and column).
    #[error("{path}:{line}:{column}: {message}")]
    Syntax {
        /// The file.
        path: String,
        /// Line, 1-based.
        line: u64,
        /// Column, 1-based.
        column: u64,
        /// The parser's message.
        message: String,
    },
    /// A parse failure without a position.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// A `wasn:weight` that is not a number in \[0,1\].
    #[error("{path}: invalid weight on {triple}")]
    Weight {
        /// The file.
        path: String,
        /// The weight triple.
        triple: String,
        /// The cause.
        #[source]
        source: WeightError,
    },
    /// A file whose format cannot be told from its name.
    #[error("{path}: unknown RDF format (use a known extension or --format)")]
    UnknownFormat {
        /// The file.
        path: String,
    },
    /// A file that cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// One input of a load: a name for messages, the bytes, the format.
pub struct LoadSource<'a> {
    /// The file name (or `-`), used in error messages and as base IRI.
    pub name: String,
    /// The bytes.
    pub reader: Box<dyn Read + 'a>,
    /// The syntax.
    pub format: RdfFormat,
}

/// What a load added.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct LoadReport {
    /// Quads parsed (duplicates of stored quads included).
    pub quads: usize,
    /// Quads in the store before and after.
    pub before: usize,
    /// Quads in the store after the load.
    pub after: usize,
    /// `wasn:weight` annotations.
    pub weighted_edges: usize,
    /// Individuals per class (`rdf:type` objects), as parsed.
    pub individuals_per_class: BTreeMap<String, usize>,
}

/// The wASN edge predicates and the action each is coupled with.
#[derive(Debug, Clone, Default)]
pub struct RelationSchema {
    /// Predicate → coupled action (the nearest ancestor's when not its own).
    pub predicates: HashMap<NamedNode, Option<NamedNode>>,
}

impl RelationSchema {
    /// Whether `p` is an edge predicate.
    #[must_use]
    pub fn is_edge(&self, p: &NamedNode) -> bool {
        self.predicates.contains_key(p)
    }
    /// The action `p` is coupled with.
    #[must_use]
    pub fn coupled_action(&self, p: &NamedNode) -> Option<&NamedNode> {
        self.predicates.get(p).and_then(Option::as_ref)
    }
}

/// A weighted neighbour of a node.
#[derive(Debug, Clone, PartialEq)]
pub struct Neighbour {
    /// The predicate.
    pub predicate: NamedNode,
    /// The other node.
    pub other: NamedNode,
    /// The weight (maximum over the triple's reifiers).
    pub weight: Weight,
    /// True for `node predicate other`.
    pub outgoing: bool,
}

/// An action coupled with a node.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledAction {
    /// The action.
    pub action: NamedNode,
    /// The coupling weight: the individual's own when stated, else the
    /// strongest of its classes'.
    pub weight: Weight,
    /// Whether the action is epistemic.
    pub epistemic: bool,
}

/// The class hierarchy and the class-level couplings, held in memory by
/// the engine so a node costs one query (`node_info.rq`), not a property
/// path per class question.
#[derive(Debug, Clone, Default)]
pub struct ClassIndex {
    /// Class → itself and all its superclasses.
    pub supers: HashMap<NamedNode, Vec<NamedNode>>,
    /// Class → (action, weight) stated on the class.
    pub couplings: HashMap<NamedNode, Vec<(NamedNode, Weight)>>,
}

impl ClassIndex {
    /// The knowledge class of an individual of `types`.
    #[must_use]
    pub fn node_class(&self, types: &[NamedNode]) -> NodeClass {
        let has = |c: NamedNodeRef<'_>| {
            types.iter().any(|t| {
                t.as_ref() == c
                    || self
                        .supers
                        .get(t)
                        .is_some_and(|s| s.iter().any(|x| x.as_ref() == c))
            })
        };
        if has(omrkf::ACTION) || has(omrkf::EPISTEMIC_ACTION) {
            NodeClass::Action
        } else if has(omrkf::SPACE) {
            NodeClass::Space
        } else if has(omrkf::OBJECT) {
            NodeClass::Object
        } else if has(omrkf::CONTEXT) {
            NodeClass::Context
        } else if has(omrkf::PERCEPTION) {
            NodeClass::Perception
        } else {
            NodeClass::Other
        }
    }

    /// The class-level couplings an individual of `types` inherits: the
    /// strongest weight per action.
    #[must_use]
    pub fn inherited(&self, types: &[NamedNode]) -> BTreeMap<String, (NamedNode, Weight)> {
        let mut out: BTreeMap<String, (NamedNode, Weight)> = BTreeMap::new();
        for t in types {
            let own = std::slice::from_ref(t);
            let supers = self.supers.get(t).map_or(own, Vec::as_slice);
            for c in supers.iter().chain(own) {
                for (a, w) in self.couplings.get(c).into_iter().flatten() {
                    let e = out.entry(a.as_str().to_owned()).or_insert((a.clone(), *w));
                    if *w > e.1 {
                        e.1 = *w;
                    }
                }
            }
        }
        out
    }
}

/// What `node_info.rq` returns for one node.
#[derive(Debug, Clone, Default)]
pub struct NodeFacts {
    /// Its `rdf:type`s.
    pub types: Vec<NamedNode>,
    /// Actions stated on it, with their weights.
    pub actions: Vec<(NamedNode, Weight)>,
    /// Its model feature sets, each sorted.
    pub features: Vec<Vec<String>>,
}

/// One problem `validate` found.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Problem {
    /// The shape of `ontology/shapes.ttl` the problem violates.
    pub shape: &'static str,
    /// What is wrong.
    pub message: String,
    /// The offending triple, in N-Triples-like form.
    pub triple: String,
}

/// Statistics of a store.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Stats {
    /// Quads in all graphs.
    pub quads: usize,
    /// (class, individuals).
    pub classes: Vec<(String, u64)>,
    /// (predicate, edges, weighted, mean weight).
    pub predicates: Vec<(String, u64, u64, Option<f64>)>,
    /// Histogram of weights in ten buckets \[0,0.1), …, \[0.9,1\].
    pub weight_histogram: [u64; 10],
    /// Weights that are not numbers in \[0,1\].
    pub invalid_weights: u64,
}

/// An export syntax.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    /// Turtle 1.2 (default graph).
    Turtle,
    /// TriG 1.2 (all graphs).
    Trig,
    /// N-Quads 1.2 (all graphs).
    Nquads,
    /// N-Triples 1.2 (default graph).
    Ntriples,
}

/// A weight change to apply, computed by `learning`.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightUpdate {
    /// The edge's triple.
    pub triple: Triple,
    /// The new weight.
    pub weight: Weight,
}

/// A wASN store: oxigraph with the ontology loaded and the named queries
/// prepared.
pub struct Store {
    inner: OxStore,
    path: Option<PathBuf>,
    prepared: HashMap<&'static str, PreparedSparqlQuery>,
    /// The same queries as algebra, for the batched forms.
    algebra: HashMap<&'static str, spargebra::Query>,
}

impl From<SparqlSyntaxError> for StoreError {
    fn from(e: SparqlSyntaxError) -> Self {
        Self::Syntax(e)
    }
}

/// The parser lists every token it expected; keep the position and the
/// first few.
fn shorten_syntax(e: &SparqlSyntaxError) -> String {
    let text = e.to_string();
    let one_line = text.replace('\n', " ");
    if one_line.chars().count() > 200 {
        let cut: String = one_line.chars().take(200).collect();
        format!("{cut}…")
    } else {
        one_line
    }
}

/// The prefixes every query may use without declaring them.
pub const PREFIXES: &[(&str, &str)] = &[
    ("rdf", "http://www.w3.org/1999/02/22-rdf-syntax-ns#"),
    ("rdfs", "http://www.w3.org/2000/01/rdf-schema#"),
    ("owl", "http://www.w3.org/2002/07/owl#"),
    ("xsd", "http://www.w3.org/2001/XMLSchema#"),
    ("omrkf", omrkf::NAMESPACE),
    ("wasn", wasn::NAMESPACE),
];

fn evaluator() -> SparqlEvaluator {
    let mut e = SparqlEvaluator::new();
    for (p, iri) in PREFIXES {
        e = e.with_prefix(*p, *iri).expect("static prefixes are valid");
    }
    e
}

fn is_lock_error(e: &StorageError) -> bool {
    let text = e.to_string().to_lowercase();
    text.contains("lock") || text.contains("resource temporarily unavailable")
}

impl Store {
    /// Opens (creating when missing) an on-disk RocksDB store.
    ///
    /// # Errors
    /// [`StoreError::Locked`] when another process holds it.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, StoreError> {
        let path = path.as_ref().to_path_buf();
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|source| StoreError::Io {
                path: parent.display().to_string(),
                source,
            })?;
        }
        let inner = OxStore::open(&path).map_err(|source| {
            if is_lock_error(&source) {
                StoreError::Locked { path: path.clone() }
            } else {
                StoreError::Open {
                    path: path.clone(),
                    source,
                }
            }
        })?;
        Self::init(inner, Some(path))
    }

    /// A fresh in-memory store (tests, benchmarks, one-shot runs).
    ///
    /// # Errors
    /// Only on allocation failures of the backend.
    pub fn in_memory() -> Result<Self, StoreError> {
        Self::init(OxStore::new()?, None)
    }

    fn init(inner: OxStore, path: Option<PathBuf>) -> Result<Self, StoreError> {
        let mut prepared = HashMap::new();
        let mut algebra = HashMap::new();
        for (name, text) in queries::ALL {
            prepared.insert(*name, SparqlEvaluator::new().parse_query(text)?);
            algebra.insert(*name, spargebra::SparqlParser::new().parse_query(text)?);
        }
        let store = Self {
            inner,
            path,
            prepared,
            algebra,
        };
        store.ensure_ontology()?;
        Ok(store)
    }

    /// The directory of an on-disk store.
    #[must_use]
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// The underlying oxigraph store.
    #[must_use]
    pub fn oxigraph(&self) -> &OxStore {
        &self.inner
    }

    /// Loads the embedded ontology into [`ONTOLOGY_GRAPH`] when it is missing
    /// or of another version, in one transaction.
    fn ensure_ontology(&self) -> Result<(), StoreError> {
        let version = Literal::new_simple_literal(ontology_version());
        let marker = Quad::new(
            ONTOLOGY_GRAPH,
            NamedNode::new_unchecked("http://www.w3.org/2002/07/owl#versionInfo"),
            version,
            ONTOLOGY_GRAPH,
        );
        if self.inner.contains(&marker)? {
            return Ok(());
        }
        let mut quads = Vec::new();
        for (name, text) in [
            ("omrkf.ttl", vocab::OMRKF_TTL),
            ("wasn.ttl", vocab::WASN_TTL),
        ] {
            let parser = RdfParser::from_format(RdfFormat::Turtle)
                .with_default_graph(ONTOLOGY_GRAPH)
                .rename_blank_nodes();
            for quad in parser.for_slice(text) {
                quads.push(quad.map_err(|e| parse_error(name, RdfParseError::Syntax(e)))?);
            }
        }
        let mut transaction = self.inner.start_transaction()?;
        transaction.clear_graph(ONTOLOGY_GRAPH)?;
        transaction.extend(quads.iter());
        transaction.commit()?;
        Ok(())
    }

    /// Number of quads in all graphs.
    ///
    /// # Errors
    /// On storage failures.
    pub fn len(&self) -> Result<usize, StoreError> {
        Ok(self.inner.len()?)
    }

    /// Whether the store holds nothing but the ontology.
    ///
    /// # Errors
    /// On storage failures.
    pub fn is_empty(&self) -> Result<bool, StoreError> {
        Ok(self
            .inner
            .quads_for_pattern(None, None, None, Some(GraphNameRef::DefaultGraph))
            .next()
            .is_none())
    }

    /// Loads files in one transaction: every file parses and every weight is
    /// valid, or nothing is written.
    ///
    /// Blank nodes are renamed per file so two files never share one.
    ///
    /// # Errors
    /// [`LoadError`] naming the file (and line and column for syntax errors).
    pub fn load(&self, sources: Vec<LoadSource<'_>>) -> Result<LoadReport, StoreError> {
        self.load_with(sources, |q| q)
    }

    /// [`Store::load`], with each file's quads passed through `transform`
    /// before validation (the import of an interchange profile).
    ///
    /// # Errors
    /// As [`Store::load`].
    pub fn load_with(
        &self,
        sources: Vec<LoadSource<'_>>,
        transform: impl Fn(Vec<Quad>) -> Vec<Quad>,
    ) -> Result<LoadReport, StoreError> {
        let mut report = LoadReport {
            before: self.inner.len()?,
            ..LoadReport::default()
        };
        let mut quads = Vec::new();
        for source in sources {
            let base = base_iri(&source.name);
            let mut parser = RdfParser::from_format(source.format).rename_blank_nodes();
            if let Ok(with_base) = parser.clone().with_base_iri(base) {
                parser = with_base;
            }
            let parsed = parser
                .for_reader(source.reader)
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| parse_error(&source.name, e))?;
            let parsed = transform(parsed);
            // Reifier → reified triple, to name the edge a bad weight is on.
            let reified: HashMap<&NamedOrBlankNode, &Triple> = parsed
                .iter()
                .filter(|q| q.predicate == rdf::REIFIES)
                .filter_map(|q| match &q.object {
                    Term::Triple(t) => Some((&q.subject, &**t)),
                    _ => None,
                })
                .collect();
            for quad in &parsed {
                if quad.predicate == wasn::WEIGHT {
                    Weight::from_term(&quad.object).map_err(|e| LoadError::Weight {
                        path: source.name.clone(),
                        triple: match reified.get(&quad.subject) {
                            Some(t) => format!("{t} (weight {})", quad.object),
                            None => quad.to_string(),
                        },
                        source: e,
                    })?;
                    report.weighted_edges += 1;
                }
                if quad.predicate == rdf::TYPE {
                    if let Term::NamedNode(class) = &quad.object {
                        *report
                            .individuals_per_class
                            .entry(class.as_str().to_owned())
                            .or_default() += 1;
                    }
                }
            }
            drop(reified);
            quads.extend(parsed);
        }
        report.quads = quads.len();
        // The bulk loader is atomic: its files are ingested at commit only.
        let mut loader = self.inner.bulk_loader();
        loader.load_quads(quads)?;
        loader.commit()?;
        report.after = self.inner.len()?;
        Ok(report)
    }

    /// Loads one in-memory Turtle text (examples, tests).
    ///
    /// # Errors
    /// As [`Store::load`].
    pub fn load_turtle(&self, name: &str, text: &str) -> Result<LoadReport, StoreError> {
        self.load(vec![LoadSource {
            name: name.to_owned(),
            reader: Box::new(text.as_bytes()),
            format: RdfFormat::Turtle,
        }])
    }

    /// Runs a user's SPARQL query. The default graph is the knowledge base
    /// plus the ontology graph, or every graph with `union`.
    ///
    /// # Errors
    /// Syntax errors carry the position.
    pub fn query(&self, text: &str, union: bool) -> Result<QueryResults<'static>, StoreError> {
        let mut prepared = evaluator().parse_query(text)?;
        if union {
            prepared.dataset_mut().set_default_graph_as_union();
        } else {
            prepared.dataset_mut().set_default_graph(vec![
                GraphName::DefaultGraph,
                ONTOLOGY_GRAPH.into_owned().into(),
            ]);
        }
        Ok(prepared.on_store(&self.inner).execute()?)
    }

    /// Runs a SPARQL update atomically.
    ///
    /// # Errors
    /// Syntax errors carry the position; a failing update changes nothing.
    pub fn update(&self, text: &str) -> Result<(), StoreError> {
        evaluator()
            .parse_update(text)?
            .on_store(&self.inner)
            .execute()?;
        Ok(())
    }

    /// Writes the store. Turtle and N-Triples write the default graph (the
    /// knowledge base); TriG and N-Quads write every graph but the ontology
    /// graph, which every store recreates itself.
    ///
    /// # Errors
    /// On IO or storage failures.
    pub fn export(&self, format: ExportFormat, writer: impl Write) -> Result<(), StoreError> {
        let io = |source: std::io::Error| StoreError::Io {
            path: "export".to_owned(),
            source,
        };
        let serializer = |f: RdfFormat| {
            let mut s = RdfSerializer::from_format(f);
            for (prefix, iri) in [
                ("omrkf", omrkf::NAMESPACE),
                ("wasn", wasn::NAMESPACE),
                ("rdf", "http://www.w3.org/1999/02/22-rdf-syntax-ns#"),
                ("rdfs", "http://www.w3.org/2000/01/rdf-schema#"),
                ("owl", "http://www.w3.org/2002/07/owl#"),
                ("xsd", "http://www.w3.org/2001/XMLSchema#"),
            ] {
                s = s
                    .with_prefix(prefix, iri)
                    .expect("static prefixes are valid");
            }
            s
        };
        match format {
            ExportFormat::Turtle | ExportFormat::Ntriples => {
                let f = if format == ExportFormat::Turtle {
                    RdfFormat::Turtle
                } else {
                    RdfFormat::NTriples
                };
                self.inner
                    .dump_graph_to_writer(GraphNameRef::DefaultGraph, serializer(f), writer)
                    .map_err(|e| io(e.into()))?;
            }
            ExportFormat::Trig | ExportFormat::Nquads => {
                let f = if format == ExportFormat::Trig {
                    RdfFormat::TriG
                } else {
                    RdfFormat::NQuads
                };
                // The ontology graph is wasn's own: every store recreates it.
                let mut w = serializer(f).for_writer(writer);
                for quad in self.inner.iter() {
                    let quad = quad?;
                    if quad.graph_name.as_ref() != GraphNameRef::NamedNode(ONTOLOGY_GRAPH) {
                        w.serialize_quad(&quad).map_err(io)?;
                    }
                }
                w.finish().map_err(io)?;
            }
        }
        Ok(())
    }

    /// Every quad in N-Quads, sorted: a byte-comparable snapshot for tests
    /// that check a failed operation left the store as it was.
    ///
    /// # Errors
    /// On storage failures.
    pub fn canonical_dump(&self) -> Result<String, StoreError> {
        let mut lines = self
            .inner
            .iter()
            .map(|q| q.map(|q| q.to_string()))
            .collect::<Result<Vec<_>, _>>()?;
        lines.sort();
        Ok(lines.join(" .\n"))
    }

    // ------------------------------------------------------------ named queries

    fn run(
        &self,
        name: &'static str,
        bindings: &[(&str, Term)],
    ) -> Result<QueryResults<'static>, StoreError> {
        let mut prepared = self.prepared[name].clone();
        prepared.dataset_mut().set_default_graph(vec![
            GraphName::DefaultGraph,
            ONTOLOGY_GRAPH.into_owned().into(),
        ]);
        let mut bound = prepared.on_store(&self.inner);
        for (var, term) in bindings {
            bound = bound.substitute_variable(Variable::new_unchecked(*var), term.clone());
        }
        Ok(bound.execute()?)
    }

    /// Runs a named query once for many values of `variable`: the query's
    /// pattern is evaluated per value, as `VALUES ?variable { … } LATERAL
    /// { pattern }` built in oxigraph's algebra from the parsed terms.
    fn select_batch(
        &self,
        name: &'static str,
        variable: &str,
        values: &[NamedNode],
    ) -> Result<Vec<QuerySolution>, StoreError> {
        use spargebra::algebra::GraphPattern;
        let parsed = self
            .algebra
            .get(name)
            .ok_or(StoreError::Shape(name))?
            .clone();
        let spargebra::Query::Select {
            dataset,
            pattern,
            base_iri,
        } = parsed
        else {
            return Err(StoreError::Shape(name));
        };
        let values = GraphPattern::Values {
            variables: vec![Variable::new_unchecked(variable)],
            bindings: values
                .iter()
                .map(|v| vec![Some(spargebra::term::GroundTerm::NamedNode(v.clone()))])
                .collect(),
        };
        let lateral = |inner: GraphPattern| GraphPattern::Lateral {
            left: Box::new(values.clone()),
            right: Box::new(inner),
        };
        let pattern = match pattern {
            GraphPattern::Project { inner, variables } => GraphPattern::Project {
                inner: Box::new(lateral(*inner)),
                variables,
            },
            other => lateral(other),
        };
        let query = spargebra::Query::Select {
            dataset,
            pattern,
            base_iri,
        };
        let mut prepared = SparqlEvaluator::new().for_query(query);
        prepared.dataset_mut().set_default_graph(vec![
            GraphName::DefaultGraph,
            ONTOLOGY_GRAPH.into_owned().into(),
        ]);
        match prepared.on_store(&self.inner).execute()? {
            QueryResults::Solutions(s) => Ok(s.collect::<Result<Vec<_>, _>>()?),
            _ => Err(StoreError::Shape(name)),
        }
    }

    fn select(
        &self,
        name: &'static str,
        bindings: &[(&str, Term)],
    ) -> Result<Vec<QuerySolution>, StoreError> {
        match self.run(name, bindings)? {
            QueryResults::Solutions(s) => Ok(s.collect::<Result<Vec<_>, _>>()?),
            _ => Err(StoreError::Shape(name)),
        }
    }

    /// Whether `node` appears in any triple.
    ///
    /// # Errors
    /// On storage failures.
    pub fn exists(&self, node: &NamedNode) -> Result<bool, StoreError> {
        match self.run("node_exists.rq", &[("node", node.clone().into())])? {
            QueryResults::Boolean(b) => Ok(b),
            _ => Err(StoreError::Shape("node_exists.rq")),
        }
    }

    /// Whether `action` is an `omrkf:EpistemicAction`.
    ///
    /// # Errors
    /// On storage failures.
    pub fn is_epistemic(&self, action: &NamedNode) -> Result<bool, StoreError> {
        match self.run(
            "action_is_epistemic.rq",
            &[("action", action.clone().into())],
        )? {
            QueryResults::Boolean(b) => Ok(b),
            _ => Err(StoreError::Shape("action_is_epistemic.rq")),
        }
    }

    /// Fails with [`StoreError::UnknownIri`] unless `node` is known.
    ///
    /// # Errors
    /// When the IRI appears in no triple.
    pub fn require(&self, node: &NamedNode) -> Result<(), StoreError> {
        if self.exists(node)? {
            Ok(())
        } else {
            Err(StoreError::UnknownIri(node.as_str().to_owned()))
        }
    }

    /// The edge predicates and their coupled actions.
    ///
    /// # Errors
    /// On storage failures.
    pub fn relation_schema(&self) -> Result<RelationSchema, StoreError> {
        let mut parents: HashMap<NamedNode, Vec<NamedNode>> = HashMap::new();
        let mut own: HashMap<NamedNode, NamedNode> = HashMap::new();
        for s in self.select("relation_schema.rq", &[])? {
            let Some(Term::NamedNode(p)) = s.get("p") else {
                continue;
            };
            let list = parents.entry(p.clone()).or_default();
            if let Some(Term::NamedNode(parent)) = s.get("parent") {
                if !list.contains(parent) {
                    list.push(parent.clone());
                }
            }
            if let Some(Term::NamedNode(a)) = s.get("action") {
                own.insert(p.clone(), a.clone());
            }
        }
        // The nearest coupling up the super-property hierarchy (breadth
        // first, parents in IRI order so the choice is deterministic).
        let mut schema = RelationSchema::default();
        for p in parents.keys() {
            let mut queue = std::collections::VecDeque::from([p.clone()]);
            let mut seen = std::collections::HashSet::new();
            let mut found = None;
            while let Some(q) = queue.pop_front() {
                if !seen.insert(q.clone()) {
                    continue;
                }
                if let Some(a) = own.get(&q) {
                    found = Some(a.clone());
                    break;
                }
                let mut next = parents.get(&q).cloned().unwrap_or_default();
                next.sort_by(|a, b| a.as_str().cmp(b.as_str()));
                queue.extend(next);
            }
            schema.predicates.insert(p.clone(), found);
        }
        Ok(schema)
    }

    /// The weighted 1-hop neighbours of `node` through edge predicates.
    ///
    /// # Complexity
    /// Two index lookups per direction: O(degree), whatever the store size.
    ///
    /// # Errors
    /// On storage failures, or a stored weight outside \[0,1\].
    pub fn neighbours(
        &self,
        node: &NamedNode,
        schema: &RelationSchema,
    ) -> Result<Vec<Neighbour>, StoreError> {
        let rows = self.select("neighbours.rq", &[("node", node.clone().into())])?;
        Ok(neighbour_rows(node, &rows, schema)?
            .remove(node)
            .unwrap_or_default())
    }

    /// [`Store::neighbours`] of many nodes in one query.
    ///
    /// # Complexity
    /// O(Σ degree): one index lookup per node and direction, one round trip.
    ///
    /// # Errors
    /// As [`Store::neighbours`].
    pub fn neighbours_batch(
        &self,
        nodes: &[NamedNode],
        schema: &RelationSchema,
    ) -> Result<HashMap<NamedNode, Vec<Neighbour>>, StoreError> {
        if nodes.is_empty() {
            return Ok(HashMap::new());
        }
        let rows = self.select_batch("neighbours.rq", "node", nodes)?;
        let mut out = HashMap::new();
        for n in nodes {
            out.insert(n.clone(), Vec::new());
        }
        for (n, list) in neighbour_rows_all(&rows, schema)? {
            out.insert(n, list);
        }
        Ok(out)
    }

    /// Episodes still searching, newest first.
    ///
    /// # Errors
    /// On storage failures.
    pub fn active_episodes(&self) -> Result<Vec<NamedNode>, StoreError> {
        Ok(self
            .select_default_only("active_episode.rq")?
            .into_iter()
            .filter_map(|s| match s.get("episode") {
                Some(Term::NamedNode(n)) => Some(n.clone()),
                _ => None,
            })
            .collect())
    }

    /// The recorded requests of an episode: (JSON, time) in order.
    ///
    /// # Errors
    /// On storage failures.
    pub fn episode_events(&self, episode: &NamedNode) -> Result<Vec<(String, String)>, StoreError> {
        let mut prepared = self.prepared["episode_events.rq"].clone();
        prepared =
            prepared.substitute_variable(Variable::new_unchecked("episode"), episode.clone());
        let QueryResults::Solutions(rows) = prepared.on_store(&self.inner).execute()? else {
            return Err(StoreError::Shape("episode_events.rq"));
        };
        let mut out = Vec::new();
        for s in rows {
            let s = s?;
            if let (Some(Term::Literal(r)), Some(Term::Literal(t))) =
                (s.get("request"), s.get("time"))
            {
                out.push((r.value().to_owned(), t.value().to_owned()));
            }
        }
        Ok(out)
    }

    /// The class hierarchy and class-level couplings.
    ///
    /// # Errors
    /// On storage failures, or a stored weight outside \[0,1\].
    pub fn class_index(&self) -> Result<ClassIndex, StoreError> {
        let mut index = ClassIndex::default();
        for s in self.select("class_hierarchy.rq", &[])? {
            if let (Some(Term::NamedNode(t)), Some(Term::NamedNode(c))) =
                (s.get("type"), s.get("super"))
            {
                let list = index.supers.entry(t.clone()).or_default();
                if !list.contains(c) {
                    list.push(c.clone());
                }
            }
        }
        for s in self.select("class_couplings.rq", &[])? {
            let (Some(Term::NamedNode(c)), Some(Term::NamedNode(a))) =
                (s.get("class"), s.get("action"))
            else {
                continue;
            };
            let w = row_weight(&s, || format!("<{c}> omrkf:hasAction <{a}>"))?.unwrap_or_default();
            index
                .couplings
                .entry(c.clone())
                .or_default()
                .push((a.clone(), w));
        }
        Ok(index)
    }

    /// Types, own actions and features of `node` in one query.
    ///
    /// # Errors
    /// On storage failures, or a stored weight outside \[0,1\].
    pub fn node_facts(&self, node: &NamedNode) -> Result<NodeFacts, StoreError> {
        let rows = self.select("node_info.rq", &[("node", node.clone().into())])?;
        Ok(facts_rows(&rows)?.remove(node).unwrap_or_default())
    }

    /// [`Store::node_facts`] of many nodes in one query.
    ///
    /// # Errors
    /// As [`Store::node_facts`].
    pub fn node_facts_batch(
        &self,
        nodes: &[NamedNode],
    ) -> Result<HashMap<NamedNode, NodeFacts>, StoreError> {
        if nodes.is_empty() {
            return Ok(HashMap::new());
        }
        let rows = self.select_batch("node_info.rq", "node", nodes)?;
        let mut out = facts_rows(&rows)?;
        for n in nodes {
            out.entry(n.clone()).or_default();
        }
        Ok(out)
    }

    /// Every edge of the wASN with its weight, for the whole-graph snapshot.
    ///
    /// # Complexity
    /// A scan of every IRI-to-IRI triple: O(triples). Run once per store
    /// change, never per cycle.
    ///
    /// # Errors
    /// On storage failures, or a stored weight outside \[0,1\].
    pub fn all_edges(&self, schema: &RelationSchema) -> Result<Vec<WeightedEdge>, StoreError> {
        let mut by_edge: HashMap<(NamedNode, NamedNode, NamedNode), (Option<Weight>,)> =
            HashMap::new();
        let QueryResults::Solutions(solutions) = self.run("all_edges.rq", &[])? else {
            return Err(StoreError::Shape("all_edges.rq"));
        };
        for s in solutions {
            let s = s?;
            let (Some(Term::NamedNode(sub)), Some(Term::NamedNode(p)), Some(Term::NamedNode(o))) =
                (s.get("s"), s.get("p"), s.get("o"))
            else {
                continue;
            };
            if !schema.is_edge(p) {
                continue;
            }
            let w = row_weight(&s, || format!("<{sub}> <{p}> <{o}>"))?;
            let slot = by_edge
                .entry((sub.clone(), p.clone(), o.clone()))
                .or_insert((None,));
            slot.0 = match (slot.0, w) {
                (Some(a), Some(b)) => Some(if a >= b { a } else { b }),
                (a, b) => a.or(b),
            };
        }
        let mut edges: Vec<WeightedEdge> = by_edge
            .into_iter()
            .map(|((subject, predicate, object), (w,))| WeightedEdge {
                subject,
                predicate,
                object,
                weight: w.unwrap_or_default(),
                explicit: w.is_some(),
            })
            .collect();
        edges.sort_by(|a, b| {
            (a.subject.as_str(), a.predicate.as_str(), a.object.as_str()).cmp(&(
                b.subject.as_str(),
                b.predicate.as_str(),
                b.object.as_str(),
            ))
        });
        Ok(edges)
    }

    /// The reifiers of `triple` and their weights.
    ///
    /// # Errors
    /// On storage failures.
    pub fn reifiers(
        &self,
        triple: &Triple,
    ) -> Result<Vec<(NamedOrBlankNode, Option<Term>)>, StoreError> {
        let rows = self.select(
            "edge_reifiers.rq",
            &[
                ("s", triple.subject.clone().into()),
                ("p", triple.predicate.clone().into()),
                ("o", triple.object.clone()),
            ],
        )?;
        Ok(rows
            .into_iter()
            .filter_map(|s| {
                let r = match s.get("r")? {
                    Term::NamedNode(n) => NamedOrBlankNode::from(n.clone()),
                    Term::BlankNode(b) => NamedOrBlankNode::from(b.clone()),
                    _ => return None,
                };
                Some((r, s.get("w").cloned()))
            })
            .collect())
    }

    /// The mean stored weight of `predicate`, or [`DEFAULT_WEIGHT`] when no
    /// triple of it is weighted.
    ///
    /// # Errors
    /// On storage failures.
    pub fn mean_weight(&self, predicate: &NamedNode) -> Result<Weight, StoreError> {
        let rows = self.select(
            "predicate_mean_weight.rq",
            &[("p", predicate.clone().into())],
        )?;
        let mean = rows
            .first()
            .and_then(|s| s.get("mean"))
            .and_then(|t| match t {
                Term::Literal(l) => l.value().parse::<f64>().ok(),
                _ => None,
            })
            .unwrap_or(DEFAULT_WEIGHT);
        Ok(Weight::saturating(mean))
    }

    /// Applies quads to insert and remove in one transaction.
    ///
    /// # Errors
    /// On storage failures; nothing is written then.
    pub fn apply(&self, insert: &[Quad], remove: &[Quad]) -> Result<(), StoreError> {
        let mut transaction = self.inner.start_transaction()?;
        for q in remove {
            transaction.remove(q);
        }
        for q in insert {
            transaction.insert(q);
        }
        transaction.commit()?;
        Ok(())
    }

    /// The quads of one named graph.
    ///
    /// # Errors
    /// On storage failures.
    pub fn graph_quads(&self, graph: &NamedNode) -> Result<Vec<Quad>, StoreError> {
        Ok(self
            .inner
            .quads_for_pattern(None, None, None, Some(graph.as_ref().into()))
            .collect::<Result<Vec<_>, _>>()?)
    }

    /// Quads matching a pattern in the default graph.
    ///
    /// # Errors
    /// On storage failures.
    pub fn default_graph_quads(
        &self,
        subject: Option<&NamedOrBlankNode>,
        predicate: Option<&NamedNode>,
        object: Option<&Term>,
    ) -> Result<Vec<Quad>, StoreError> {
        Ok(self
            .inner
            .quads_for_pattern(
                subject.map(Into::into),
                predicate.map(Into::into),
                object.map(Into::into),
                Some(GraphNameRef::DefaultGraph),
            )
            .collect::<Result<Vec<_>, _>>()?)
    }

    // ------------------------------------------------------------ stats, validate

    /// Individuals per class, edges per predicate and the weight histogram.
    ///
    /// # Errors
    /// On storage failures.
    pub fn stats(&self) -> Result<Stats, StoreError> {
        let mut stats = Stats {
            quads: self.len()?,
            ..Stats::default()
        };
        let lit_u64 = |t: Option<&Term>| match t {
            Some(Term::Literal(l)) => l.value().parse::<u64>().unwrap_or(0),
            _ => 0,
        };
        for s in self.select_default_only("stats_classes.rq")? {
            if let Some(Term::NamedNode(c)) = s.get("class") {
                stats
                    .classes
                    .push((c.as_str().to_owned(), lit_u64(s.get("n"))));
            }
        }
        for s in self.select_default_only("stats_predicates.rq")? {
            if let Some(Term::NamedNode(p)) = s.get("p") {
                let mean = match s.get("mean") {
                    Some(Term::Literal(l)) => l.value().parse::<f64>().ok(),
                    _ => None,
                };
                stats.predicates.push((
                    p.as_str().to_owned(),
                    lit_u64(s.get("n")),
                    lit_u64(s.get("weighted")),
                    mean,
                ));
            }
        }
        for s in self.select_default_only("weights.rq")? {
            match s.get("w").map(Weight::from_term) {
                Some(Ok(w)) => {
                    let bucket = ((w.get() * 10.0) as usize).min(9);
                    stats.weight_histogram[bucket] += 1;
                }
                _ => stats.invalid_weights += 1,
            }
        }
        Ok(stats)
    }

    fn select_default_only(&self, name: &'static str) -> Result<Vec<QuerySolution>, StoreError> {
        let prepared = self.prepared[name].clone();
        match prepared.on_store(&self.inner).execute()? {
            QueryResults::Solutions(s) => Ok(s.collect::<Result<Vec<_>, _>>()?),
            _ => Err(StoreError::Shape(name)),
        }
    }

    /// Checks the knowledge base against the shapes of
    /// `ontology/shapes.ttl`, natively: weights numeric in \[0,1\] and on a
    /// reifier, `hasAction` targets are Actions, every individual in a
    /// spatial relation has a class. pyshacl on the same shapes reports the
    /// same problems (`tests/interop.rs`).
    ///
    /// # Errors
    /// On storage failures (problems are returned, not raised).
    pub fn validate(&self) -> Result<Vec<Problem>, StoreError> {
        let mut problems = Vec::new();
        for s in self.select_default_only("weights.rq")? {
            let r = s.get("r").map(ToString::to_string).unwrap_or_default();
            let w = s.get("w").map(ToString::to_string).unwrap_or_default();
            let weighed = s.get("t").map(ToString::to_string);
            if let Some(Err(e)) = s.get("w").map(Weight::from_term) {
                problems.push(Problem {
                    shape: "wasn:WeightShape",
                    message: format!("weight is not a number in [0,1]: {e}"),
                    triple: format!(
                        "{r} wasn:weight {w} (on {})",
                        weighed.clone().unwrap_or_else(|| "nothing".into())
                    ),
                });
            }
            if weighed.is_none() {
                problems.push(Problem {
                    shape: "wasn:WeightShape",
                    message: "weight on a node that reifies no triple".into(),
                    triple: format!("{r} wasn:weight {w}"),
                });
            }
        }
        for s in self.select("validate_has_action.rq", &[])? {
            problems.push(Problem {
                shape: "wasn:HasActionShape",
                message: "hasAction target is not an omrkf:Action (eq. 4)".into(),
                triple: format!(
                    "{} omrkf:hasAction {}",
                    s.get("s").map(ToString::to_string).unwrap_or_default(),
                    s.get("a").map(ToString::to_string).unwrap_or_default()
                ),
            });
        }
        for s in self.select("validate_untyped.rq", &[])? {
            problems.push(Problem {
                shape: "wasn:SpatialSubjectShape / wasn:SpatialObjectShape",
                message: format!(
                    "{} has no class (rdf:type)",
                    s.get("x").map(ToString::to_string).unwrap_or_default()
                ),
                triple: format!(
                    "{} {} {}",
                    s.get("s1").map(ToString::to_string).unwrap_or_default(),
                    s.get("p1").map(ToString::to_string).unwrap_or_default(),
                    s.get("o1").map(ToString::to_string).unwrap_or_default()
                ),
            });
        }
        Ok(problems)
    }
}

/// The optional `?w` of a row as a weight; `triple` names the weighted
/// triple in the error.
fn row_weight(
    row: &QuerySolution,
    triple: impl FnOnce() -> String,
) -> Result<Option<Weight>, StoreError> {
    row.get("w")
        .map(Weight::from_term)
        .transpose()
        .map_err(|e| StoreError::Weight {
            triple: triple(),
            source: e,
        })
}

/// Groups `node_info.rq` rows by ?node.
fn facts_rows(rows: &[QuerySolution]) -> Result<HashMap<NamedNode, NodeFacts>, StoreError> {
    let mut out: HashMap<NamedNode, NodeFacts> = HashMap::new();
    let mut sets: HashMap<NamedNode, BTreeMap<String, Vec<String>>> = HashMap::new();
    for s in rows {
        let Some(Term::NamedNode(node)) = s.get("node") else {
            continue;
        };
        let kind = match s.get("kind") {
            Some(Term::Literal(l)) => l.value().to_owned(),
            _ => continue,
        };
        let facts = out.entry(node.clone()).or_default();
        match (kind.as_str(), s.get("a")) {
            ("type", Some(Term::NamedNode(t))) if !facts.types.contains(t) => {
                facts.types.push(t.clone());
            }
            ("action", Some(Term::NamedNode(a))) => {
                let w = row_weight(s, || format!("<{node}> omrkf:hasAction <{a}>"))?
                    .unwrap_or_default();
                facts.actions.push((a.clone(), w));
            }
            ("feature", Some(f)) => {
                if let Some(Term::Literal(e)) = s.get("b") {
                    sets.entry(node.clone())
                        .or_default()
                        .entry(f.to_string())
                        .or_default()
                        .push(e.value().to_owned());
                }
            }
            _ => {}
        }
    }
    for (node, by_feature) in sets {
        out.entry(node).or_default().features = by_feature
            .into_values()
            .map(|mut v| {
                v.sort();
                v.dedup();
                v
            })
            .collect();
    }
    for facts in out.values_mut() {
        facts.types.sort_by(|a, b| a.as_str().cmp(b.as_str()));
    }
    Ok(out)
}

fn neighbour_rows(
    node: &NamedNode,
    rows: &[QuerySolution],
    schema: &RelationSchema,
) -> Result<HashMap<NamedNode, Vec<Neighbour>>, StoreError> {
    let mut all = neighbour_rows_all(rows, schema)?;
    all.entry(node.clone()).or_default();
    Ok(all)
}

/// Groups `neighbours.rq` rows by ?node: one entry per (predicate, other,
/// direction), with the strongest weight over the triple's reifiers.
fn neighbour_rows_all(
    rows: &[QuerySolution],
    schema: &RelationSchema,
) -> Result<HashMap<NamedNode, Vec<Neighbour>>, StoreError> {
    let mut by_edge: HashMap<(NamedNode, NamedNode, NamedNode, bool), Option<Weight>> =
        HashMap::new();
    for s in rows {
        let (Some(Term::NamedNode(node)), Some(Term::NamedNode(p)), Some(Term::NamedNode(other))) =
            (s.get("node"), s.get("p"), s.get("other"))
        else {
            continue;
        };
        if !schema.is_edge(p) {
            continue;
        }
        let outgoing = matches!(s.get("out"), Some(Term::Literal(l)) if l.value() == "true");
        let weight = row_weight(s, || format!("<{node}> <{p}> <{other}>"))?;
        let slot = by_edge
            .entry((node.clone(), p.clone(), other.clone(), outgoing))
            .or_insert(None);
        *slot = match (*slot, weight) {
            (Some(a), Some(b)) => Some(if a >= b { a } else { b }),
            (a, b) => a.or(b),
        };
    }
    let mut out: HashMap<NamedNode, Vec<Neighbour>> = HashMap::new();
    for ((node, predicate, other, outgoing), w) in by_edge {
        out.entry(node).or_default().push(Neighbour {
            predicate,
            other,
            weight: w.unwrap_or_default(),
            outgoing,
        });
    }
    for list in out.values_mut() {
        list.sort_by(|a, b| {
            (a.other.as_str(), a.predicate.as_str(), a.outgoing).cmp(&(
                b.other.as_str(),
                b.predicate.as_str(),
                b.outgoing,
            ))
        });
    }
    Ok(out)
}

/// The ontology version the store must hold (owl:versionInfo of omrkf.ttl).
fn ontology_version() -> &'static str {
    vocab::OMRKF_TTL
        .split("owl:versionInfo \"")
        .nth(1)
        .and_then(|rest| rest.split('"').next())
        .unwrap_or("0")
}

fn base_iri(name: &str) -> String {
    let path = Path::new(name);
    let absolute = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    format!("file://{}", absolute.display())
}

fn parse_error(path: &str, e: RdfParseError) -> LoadError {
    match e {
        RdfParseError::Syntax(e) => match e.location() {
            Some(range) => LoadError::Syntax {
                path: path.to_owned(),
                line: range.start.line + 1,
                column: range.start.column + 1,
                message: syntax_message(&e.to_string()),
            },
            None => LoadError::Parse {
                path: path.to_owned(),
                message: e.to_string(),
            },
        },
        RdfParseError::Io(source) => LoadError::Io {
            path: path.to_owned(),
            source,
        },
    }
}

/// Drops the parser's own "at line … column …" prefix: the error prints
/// `path:line:col:` itself.
fn syntax_message(text: &str) -> String {
    match text.split_once(": ") {
        Some((head, rest)) if head.contains("line") => rest.to_owned(),
        _ => text.to_owned(),
    }
}

/// The RDF format of a file, from its extension.
#[must_use]
pub fn format_from_path(path: &Path) -> Option<RdfFormat> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "owl" | "xml" => Some(RdfFormat::RdfXml),
        other => RdfFormat::from_extension(other),
    }
}
