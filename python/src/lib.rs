//! `wasn._wasn`: the native half of the Python package. The store and the
//! sessions of the library, with errors as Python exceptions; a session's
//! response stays the protocol's own type (`Reply`), whose getters and
//! JSON the typed answers of `python/wasn/__init__.py` read, so the package
//! and the JSON protocol cannot drift apart.
//!
//! Architecture invariant: every `Store` call runs with the GIL released
//! (`Python::detach`), so Python threads query one store in parallel; a
//! session's cycle (under a millisecond) holds it, its engine being bound
//! to the thread that made it; a session holds its store through an
//! `Arc`, never a leak.

mod sim;

use oxigraph::io::RdfFormat;
use oxigraph::model::Term;
use oxigraph::sparql::QueryResults;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyList, PyTuple};
use std::path::PathBuf;
use std::sync::Arc;
use wasn::engine::{Config, Engine};
use wasn::rdf_io::profile::Profile;
use wasn::store::{ExportFormat, LoadSource, Store as Inner, StoreError};

create_exception!(wasn, WasnError, PyException, "An error of wasn.");
create_exception!(
    wasn,
    LoadError,
    WasnError,
    "A load refused; `path`, `line` and `column` say where, when known."
);
create_exception!(
    wasn,
    QueryError,
    WasnError,
    "A SPARQL query or update refused."
);
create_exception!(wasn, SessionError, WasnError, "A session request refused.");

/// A Python exception for a store error, with the CLI's message; a load
/// error carries its position.
fn store_error(py: Python<'_>, e: &StoreError) -> PyErr {
    let mut message = e.to_string();
    let mut cause = std::error::Error::source(e);
    while let Some(c) = cause {
        message.push_str(": ");
        message.push_str(&c.to_string());
        cause = c.source();
    }
    match e {
        StoreError::Load(load) => {
            let err = LoadError::new_err(message);
            let (path, line, column) = match load {
                wasn::store::LoadError::Syntax {
                    path, line, column, ..
                }
                | wasn::store::LoadError::TooDeep { path, line, column } => {
                    (Some(path.clone()), Some(*line), Some(*column))
                }
                other => (load_path(other), None, None),
            };
            let value = err.value(py);
            // Setting attributes on a fresh exception cannot fail.
            let _ = value.setattr("path", path);
            let _ = value.setattr("line", line);
            let _ = value.setattr("column", column);
            err
        }
        StoreError::Syntax { .. }
        | StoreError::Query(_)
        | StoreError::Update(_)
        | StoreError::UnionWithFrom
        | StoreError::QueryCancelled { .. }
        | StoreError::UpdateCancelled { .. }
        | StoreError::NotASelect => QueryError::new_err(message),
        _ => WasnError::new_err(message),
    }
}

/// The file a load error names.
fn load_path(e: &wasn::store::LoadError) -> Option<String> {
    use wasn::store::LoadError as L;
    match e {
        L::Syntax { path, .. }
        | L::Parse { path, .. }
        | L::Weight { path, .. }
        | L::TooDeep { path, .. }
        | L::Rule { path, .. }
        | L::UnknownFormat { path }
        | L::Io { path, .. } => Some(path.clone()),
        _ => None,
    }
}

/// An RDF syntax by name or file extension.
fn rdf_format(name: &str) -> PyResult<RdfFormat> {
    let f = match name.to_ascii_lowercase().as_str() {
        "turtle" | "ttl" => RdfFormat::Turtle,
        "trig" => RdfFormat::TriG,
        "ntriples" | "nt" => RdfFormat::NTriples,
        "nquads" | "nq" => RdfFormat::NQuads,
        "rdfxml" | "rdf" | "xml" | "owl" => RdfFormat::RdfXml,
        "jsonld" | "json-ld" => RdfFormat::JsonLd {
            profile: oxigraph::io::JsonLdProfileSet::empty(),
        },
        other => {
            return Err(WasnError::new_err(format!(
                "unknown RDF format {other:?} (turtle, trig, ntriples, nquads or rdfxml)"
            )));
        }
    };
    Ok(f)
}

/// The engine settings of a JSON text (`--config`'s), the defaults for
/// none.
fn engine_config(text: Option<&str>) -> PyResult<Config> {
    match text {
        Some(t) => serde_json::from_str(t)
            .map_err(|e| WasnError::new_err(format!("invalid engine configuration: {e}"))),
        None => Ok(Config::default()),
    }
}

/// Loads `sources` through `profile`'s import (RDF 1.2 and RDF-star as
/// parsed, the statement forms converted file by file), as `wasn load
/// --profile` does.
fn load_through(
    store: &Inner,
    sources: Vec<LoadSource<'_>>,
    profile: Profile,
) -> Result<wasn::store::LoadReport, StoreError> {
    let convert = |q| wasn::rdf_io::profile::import(q, profile);
    let import = match profile {
        Profile::Rdf12 | Profile::RdfStar => wasn::store::Import::AsParsed,
        _ => wasn::store::Import::PerFile(&convert),
    };
    store.load_merging(sources, import, wasn::store::Merge::Add)
}

/// A term as the Python layer reads it: `("iri", value)`, `("bnode", id)`,
/// `("literal", value, datatype, language)` or `("triple", s, p, o)`.
fn term(py: Python<'_>, t: &Term) -> PyResult<Py<PyAny>> {
    let tuple = match t {
        Term::NamedNode(n) => PyTuple::new(py, ["iri", n.as_str()])?,
        Term::BlankNode(b) => PyTuple::new(py, ["bnode", b.as_str()])?,
        Term::Literal(l) => PyTuple::new(
            py,
            [
                "literal".into_pyobject(py)?.into_any(),
                l.value().into_pyobject(py)?.into_any(),
                l.datatype().as_str().into_pyobject(py)?.into_any(),
                l.language().into_pyobject(py)?.into_any(),
            ],
        )?,
        Term::Triple(tr) => {
            let s: Term = tr.subject.clone().into();
            let o = &tr.object;
            PyTuple::new(
                py,
                [
                    "triple".into_pyobject(py)?.into_any().unbind(),
                    term(py, &s)?,
                    term(py, &Term::NamedNode(tr.predicate.clone()))?,
                    term(py, o)?,
                ],
            )?
        }
    };
    Ok(tuple.into_any().unbind())
}

/// A query's answer, owned, so that it crosses back from the thread that
/// ran without the GIL.
enum Answer {
    Rows(Vec<String>, Vec<Vec<Option<Term>>>),
    Boolean(bool),
    Triples(Vec<[Term; 3]>),
}

fn answer(results: QueryResults<'static>) -> Result<Answer, StoreError> {
    Ok(match results {
        QueryResults::Solutions(solutions) => {
            let vars: Vec<String> = solutions
                .variables()
                .iter()
                .map(|v| v.as_str().to_owned())
                .collect();
            let mut rows = Vec::new();
            for s in solutions {
                let s = s.map_err(StoreError::from)?;
                rows.push(s.values().to_vec());
            }
            Answer::Rows(vars, rows)
        }
        QueryResults::Boolean(b) => Answer::Boolean(b),
        QueryResults::Graph(triples) => {
            let mut out = Vec::new();
            for t in triples {
                let t = t.map_err(StoreError::from)?;
                out.push([t.subject.into(), t.predicate.into(), t.object]);
            }
            Answer::Triples(out)
        }
    })
}

/// A wASN store: RocksDB on disk, or in memory.
#[pyclass(frozen, module = "wasn._wasn")]
struct Store {
    inner: Arc<Inner>,
}

#[pymethods]
impl Store {
    /// Opens (creating when missing) the store at `path`; `robot` names the
    /// robot that writes through it (`wasn:observedBy`).
    #[new]
    #[pyo3(signature = (path, robot = None))]
    fn open(py: Python<'_>, path: PathBuf, robot: Option<&str>) -> PyResult<Self> {
        let store = py
            .detach(|| Inner::open(&path))
            .map_err(|e| store_error(py, &e))?;
        Self::with_robot(py, store, robot)
    }

    /// A throw-away store in memory.
    #[staticmethod]
    #[pyo3(signature = (robot = None))]
    fn memory(py: Python<'_>, robot: Option<&str>) -> PyResult<Self> {
        let store = Inner::in_memory().map_err(|e| store_error(py, &e))?;
        Self::with_robot(py, store, robot)
    }

    /// Loads a file in one transaction; `format` by name, else the
    /// profile's or the extension's; `profile` how the file carries
    /// weights. Returns the quads parsed and the store's size before and
    /// after.
    #[pyo3(signature = (path, format = None, profile = "rdf12"))]
    fn load_file(
        &self,
        py: Python<'_>,
        path: PathBuf,
        format: Option<&str>,
        profile: &str,
    ) -> PyResult<(usize, usize, usize)> {
        let profile: Profile = profile.parse().map_err(WasnError::new_err)?;
        let name = path.display().to_string();
        let format = match format {
            Some(f) => rdf_format(f)?,
            None if profile != Profile::Rdf12 => wasn::rdf_io::profile::format(profile),
            None => wasn::store::format_from_path(&path).ok_or_else(|| {
                store_error(
                    py,
                    &StoreError::Load(wasn::store::LoadError::UnknownFormat { path: name.clone() }),
                )
            })?,
        };
        let store = &self.inner;
        let report = py
            .detach(|| {
                let file = std::fs::File::open(&path).map_err(|source| {
                    StoreError::Load(wasn::store::LoadError::Io {
                        path: name.clone(),
                        source,
                    })
                })?;
                let source = LoadSource {
                    name,
                    reader: Box::new(std::io::BufReader::new(file)),
                    format,
                };
                load_through(store, vec![source], profile)
            })
            .map_err(|e| store_error(py, &e))?;
        Ok((report.quads, report.before, report.after))
    }

    /// Loads RDF text in one transaction; `format` by name, else the
    /// profile's syntax; `name` stands for the file in error messages.
    #[pyo3(signature = (text, format = None, name = "<text>", profile = "rdf12"))]
    fn load_text(
        &self,
        py: Python<'_>,
        text: &str,
        format: Option<&str>,
        name: &str,
        profile: &str,
    ) -> PyResult<(usize, usize, usize)> {
        let profile: Profile = profile.parse().map_err(WasnError::new_err)?;
        let format = match format {
            Some(f) => rdf_format(f)?,
            None => wasn::rdf_io::profile::format(profile),
        };
        let store = &self.inner;
        let report = py
            .detach(|| {
                let source = LoadSource {
                    name: name.to_owned(),
                    reader: Box::new(text.as_bytes()),
                    format,
                };
                load_through(store, vec![source], profile)
            })
            .map_err(|e| store_error(py, &e))?;
        Ok((report.quads, report.before, report.after))
    }

    /// Runs a SPARQL 1.2 query: `("rows", variables, rows)`,
    /// `("boolean", b)` or `("triples", triples)`, with terms as
    /// [`term`] gives them.
    #[pyo3(signature = (sparql, union = false))]
    fn query(&self, py: Python<'_>, sparql: &str, union: bool) -> PyResult<Py<PyAny>> {
        let store = &self.inner;
        let a = py
            .detach(|| store.query(sparql, union).and_then(answer))
            .map_err(|e| store_error(py, &e))?;
        let out = match a {
            Answer::Boolean(b) => PyTuple::new(
                py,
                [
                    "boolean".into_pyobject(py)?.into_any(),
                    b.into_pyobject(py)?.to_owned().into_any(),
                ],
            )?,
            Answer::Rows(vars, rows) => {
                let list = PyList::empty(py);
                for row in rows {
                    let values: Vec<Py<PyAny>> = row
                        .iter()
                        .map(|v| match v {
                            Some(t) => term(py, t),
                            None => Ok(py.None()),
                        })
                        .collect::<PyResult<_>>()?;
                    list.append(PyTuple::new(py, values)?)?;
                }
                PyTuple::new(
                    py,
                    [
                        "rows".into_pyobject(py)?.into_any(),
                        PyTuple::new(py, vars)?.into_any(),
                        list.into_any(),
                    ],
                )?
            }
            Answer::Triples(triples) => {
                let list = PyList::empty(py);
                for [s, p, o] in &triples {
                    list.append(PyTuple::new(
                        py,
                        [term(py, s)?, term(py, p)?, term(py, o)?],
                    )?)?;
                }
                PyTuple::new(
                    py,
                    ["triples".into_pyobject(py)?.into_any(), list.into_any()],
                )?
            }
        };
        Ok(out.into_any().unbind())
    }

    /// Runs a SPARQL 1.2 update atomically.
    fn update(&self, py: Python<'_>, sparql: &str) -> PyResult<()> {
        let store = &self.inner;
        py.detach(|| store.update(sparql))
            .map_err(|e| store_error(py, &e))
    }

    /// The knowledge base as text: `format` turtle, trig, nquads or
    /// ntriples; `profile` how weights are written (`rdf12`, `rdf-star`,
    /// `owl`, `reification`, `jsonld`, `jsonld-owl`).
    #[pyo3(signature = (format = "turtle", profile = "rdf12"))]
    fn export(&self, py: Python<'_>, format: &str, profile: &str) -> PyResult<String> {
        let format: ExportFormat = format
            .parse()
            .map_err(|e: wasn::store::UnknownExportFormat| WasnError::new_err(e.to_string()))?;
        let profile: Profile = profile.parse().map_err(WasnError::new_err)?;
        let store = &self.inner;
        let bytes = py
            .detach(|| -> Result<Vec<u8>, Result<StoreError, std::io::Error>> {
                let mut out = Vec::new();
                if profile == Profile::Rdf12 {
                    store.export(format, &mut out).map_err(Ok)?;
                } else {
                    let quads = store.default_graph_quads(None, None, None).map_err(Ok)?;
                    wasn::rdf_io::profile::export(&quads, profile, &mut out).map_err(Err)?;
                }
                Ok(out)
            })
            .map_err(|e| match e {
                Ok(e) => store_error(py, &e),
                Err(e) => WasnError::new_err(e.to_string()),
            })?;
        String::from_utf8(bytes).map_err(|e| WasnError::new_err(e.to_string()))
    }

    /// `wasn stats --json`, as JSON text.
    fn stats_json(&self, py: Python<'_>) -> PyResult<String> {
        let store = &self.inner;
        let stats = py
            .detach(|| store.stats())
            .map_err(|e| store_error(py, &e))?;
        serde_json::to_string(&stats).map_err(|e| WasnError::new_err(e.to_string()))
    }

    /// The problems `wasn validate` reports, as JSON text.
    fn validate_json(&self, py: Python<'_>) -> PyResult<String> {
        let store = &self.inner;
        let problems = py
            .detach(|| store.validate())
            .map_err(|e| store_error(py, &e))?;
        serde_json::to_string(&problems).map_err(|e| WasnError::new_err(e.to_string()))
    }

    /// The pictures of the stored episode `episode` (`wasn explain`): its
    /// request log replayed in a session that writes nothing, under the
    /// engine settings `config` (JSON): each step's SVG, the page, and
    /// what the replay noticed.
    #[pyo3(signature = (episode, config = None))]
    fn explain(
        &self,
        py: Python<'_>,
        episode: &str,
        config: Option<&str>,
    ) -> PyResult<(Vec<String>, String, Vec<String>)> {
        let config = engine_config(config)?;
        let iri = oxigraph::model::NamedNode::new(episode)
            .map_err(|e| WasnError::new_err(format!("invalid episode IRI {episode:?}: {e}")))?;
        let store = &self.inner;
        py.detach(|| {
            let trace = wasn::explain::replay_episode(store, config, &iri)?;
            let (svgs, html) = wasn::explain::render(&trace)?;
            Ok::<_, wasn::explain::ExplainError>((svgs, html, trace.notes))
        })
        .map_err(|e| match e {
            wasn::explain::ExplainError::Store(s) => store_error(py, &s),
            other => WasnError::new_err(other.to_string()),
        })
    }

    /// Quads in all graphs.
    fn __len__(&self, py: Python<'_>) -> PyResult<usize> {
        let store = &self.inner;
        py.detach(|| store.len()).map_err(|e| store_error(py, &e))
    }

    /// A session on this store: `config` the engine's settings as JSON
    /// (`docs/algorithm.md`, "Settings"), `prefixes` the names requests
    /// may use; `persist` writes episodes and learning.
    #[pyo3(signature = (config = None, prefixes = None, persist = true))]
    fn session(
        &self,
        py: Python<'_>,
        config: Option<&str>,
        prefixes: Option<Vec<(String, String)>>,
        persist: bool,
    ) -> PyResult<Session> {
        let config = engine_config(config)?;
        let owner = Arc::clone(&self.inner);
        let cell = py
            .detach(|| {
                SessionCell::try_new(owner, |store| -> Result<_, String> {
                    let engine = Engine::new(store, config).map_err(|e| e.to_string())?;
                    let mut session =
                        wasn::session::Session::new(engine, persist).map_err(|e| e.to_string())?;
                    for (name, iri) in prefixes.iter().flatten() {
                        session.add_prefix(name, iri);
                    }
                    Ok(session)
                })
            })
            .map_err(SessionError::new_err)?;
        Ok(Session { cell })
    }
}

impl Store {
    fn with_robot(py: Python<'_>, store: Inner, robot: Option<&str>) -> PyResult<Self> {
        let store = match robot {
            Some(id) => store.with_robot(id).map_err(|e| store_error(py, &e))?,
            None => store,
        };
        Ok(Self {
            inner: Arc::new(store),
        })
    }
}

type InnerSession<'s> = wasn::session::Session<'s>;

self_cell::self_cell!(
    /// A session and the store it borrows.
    struct SessionCell {
        owner: Arc<Inner>,
        #[not_covariant]
        dependent: InnerSession,
    }
);

/// A session: requests and responses of the JSON protocol
/// (`docs/protocol.schema.json`), one at a time.
#[pyclass(unsendable, module = "wasn._wasn")]
struct Session {
    cell: SessionCell,
}

#[pymethods]
impl Session {
    /// Handles one request line and returns the response as JSON text; a
    /// refused request is a response with status `error`, as on the wire.
    fn handle(&mut self, request: &str) -> PyResult<String> {
        self.reply(request).json()
    }

    /// Handles one request line; the response stays in Rust until asked
    /// for: its hot fields are read directly, its JSON written on demand.
    fn reply(&mut self, request: &str) -> Reply {
        let response = self.cell.with_dependent_mut(|_, s| s.handle_line(request));
        Reply { response }
    }

    /// [`Session::reply`], with the seconds the Rust session took (the
    /// binding's overhead is the rest of a call's time).
    fn reply_timed(&mut self, request: &str) -> (Reply, f64) {
        let start = std::time::Instant::now();
        let response = self.cell.with_dependent_mut(|_, s| s.handle_line(request));
        (Reply { response }, start.elapsed().as_secs_f64())
    }

    /// Reads what the next cycle will need (bounded; changes no answer):
    /// call it while the robot carries out a recommendation.
    fn read_ahead(&mut self) -> usize {
        self.cell.with_dependent_mut(|_, s| s.read_ahead())
    }

    /// The IRI of the session's episode, if one is going (a resumed one
    /// included).
    fn episode(&self) -> Option<String> {
        self.cell
            .with_dependent(|_, s| s.episode().map(|e| e.iri().as_str().to_owned()))
    }

    /// The notice of the session's start (an episode resumed or
    /// abandoned), if any.
    fn notice(&self) -> Option<String> {
        self.cell
            .with_dependent(|_, s| s.notice().map(str::to_owned))
    }
}

/// A session's response, held as the protocol's own type: `json()` is
/// what `wasn session` writes, and the getters read the same fields.
#[pyclass(frozen, module = "wasn._wasn")]
struct Reply {
    response: wasn::session::Response,
}

#[pymethods]
impl Reply {
    /// `status`, as the protocol spells it.
    #[getter]
    fn status(&self) -> String {
        self.response.status.to_string()
    }

    /// `episode`.
    #[getter]
    fn episode(&self) -> Option<String> {
        self.response.episode.clone()
    }

    /// `error`, for a refused request.
    #[getter]
    fn error(&self) -> Option<String> {
        self.response.error.clone()
    }

    /// `recommendation`: (action, target, epistemic).
    #[getter]
    fn recommendation(&self) -> Option<(String, String, bool)> {
        let r = self.response.step.as_ref()?.recommendation.as_ref()?;
        Some((
            r.action.as_str().to_owned(),
            r.target.as_str().to_owned(),
            r.epistemic,
        ))
    }

    /// The response as the JSON protocol writes it.
    fn json(&self) -> PyResult<String> {
        serde_json::to_string(&self.response).map_err(|e| WasnError::new_err(e.to_string()))
    }
}

/// The module.
#[pymodule]
fn _wasn(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<Store>()?;
    m.add_class::<Session>()?;
    m.add_class::<Reply>()?;
    m.add_class::<sim::Household>()?;
    m.add("WasnError", py.get_type::<WasnError>())?;
    m.add("LoadError", py.get_type::<LoadError>())?;
    m.add("QueryError", py.get_type::<QueryError>())?;
    m.add("SessionError", py.get_type::<SessionError>())?;
    Ok(())
}
