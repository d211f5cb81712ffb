//! The errors of the store boundary: [`StoreError`] for every store call,
//! [`LoadError`] for a refused load.
//!
//! Causes are kept as `#[source]`, never flattened into strings, and parse
//! errors keep their position (`path:line:col: message`). This module does
//! no IO.

use super::Query;
use crate::model::WeightError;
use oxigraph::io::RdfParseError;
use oxigraph::sparql::{QueryEvaluationError, SparqlSyntaxError, UpdateEvaluationError};
use oxigraph::store::StorageError;
use std::path::PathBuf;

/// Errors of the store boundary.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StoreError {
    /// Another process holds the store.
    #[error(
        "the store {path} is in use by another process (close it, or pass another --store; if `wasn serve` holds it, give query and export --server URL)"
    )]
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
    /// with the position (`error at LINE:COLUMN`) and ends with the likely
    /// fix when one is cheap to tell.
    #[error("invalid SPARQL: {}{}", shorten_syntax(.syntax), hint.as_ref().map(|h| format!("; {h}")).unwrap_or_default())]
    Syntax {
        /// The parser's error.
        syntax: SparqlSyntaxError,
        /// The likely fix ("this is an update; use `wasn update`").
        hint: Option<String>,
    },
    /// An on-disk store asked of a build without the `rocksdb` feature.
    #[error("{path}: this build has no on-disk store (the rocksdb feature is off)", path = path.display())]
    NoDiskStore {
        /// The store asked for.
        path: std::path::PathBuf,
    },
    /// A query stopped by its [`Deadline`](super::Deadline).
    #[error("query cancelled after {seconds} s")]
    QueryCancelled {
        /// The limit, in seconds.
        seconds: f64,
    },
    /// An update stopped by its [`Deadline`](super::Deadline) and rolled
    /// back.
    #[error("update cancelled after {seconds} s, the store is unchanged")]
    UpdateCancelled {
        /// The limit, in seconds.
        seconds: f64,
    },
    /// A query that failed to evaluate.
    #[error("query evaluation failed")]
    Query(#[from] QueryEvaluationError),
    /// An update that failed to evaluate.
    #[error("update failed")]
    Update(#[from] UpdateEvaluationError),
    /// `--union` together with a query that has `FROM` or `FROM NAMED`.
    #[error(
        "the query names its dataset with FROM / FROM NAMED, which --union would override: drop --union, or drop FROM to query every graph"
    )]
    UnionWithFrom,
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
    /// A query or update nested deeper than
    /// [`MAX_DEPTH`](super::depth::MAX_DEPTH) (groups, expressions, triple
    /// terms): refused before the parser could overflow its stack.
    #[error("invalid SPARQL: {0}")]
    TooDeep(#[from] super::depth::TooDeep),
    /// A query or update whose plan is deeper than
    /// [`MAX_PLAN_DEPTH`](super::plan::MAX_PLAN_DEPTH): a long chain of
    /// operators, path steps, unions or patterns.
    #[error(
        "invalid SPARQL: the query is {depth} levels deep once parsed (a chain of that many operators, path steps, unions or patterns); the limit is {limit}: split it, or write long alternatives with IN or VALUES"
    )]
    PlanTooDeep {
        /// The plan's depth.
        depth: usize,
        /// The limit.
        limit: usize,
    },
    /// A SPARQL text longer than
    /// [`MAX_SPARQL_BYTES`](super::plan::MAX_SPARQL_BYTES).
    #[error(
        "invalid SPARQL: the text is {length} bytes, the limit is {limit} (load bulk data with `wasn load`)"
    )]
    SparqlTooLong {
        /// The text's length.
        length: usize,
        /// The limit.
        limit: usize,
    },
    /// A write that would break a weight rule; the store is unchanged.
    #[error("refused, the store is unchanged: {0}")]
    Rule(#[from] super::rules::WeightRule),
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
    /// An IRI that names no recorded episode.
    #[error("no episode <{0}> in the store (`wasn episodes list` lists them)")]
    UnknownEpisode(String),
    /// A time that is not an `xsd:dateTime` with a time zone (nor an
    /// `xsd:date`).
    #[error(
        "{0:?} is not an xsd:dateTime with a time zone (2026-12-01T00:00:00Z) nor an xsd:date (2026-12-01)"
    )]
    NotADateTime(String),
    /// An episode that is not active, where only an active one will do.
    #[error("episode <{episode}> is not active (it is {status})")]
    EpisodeNotActive {
        /// The episode.
        episode: String,
        /// Its status, as stored.
        status: String,
    },
    /// A result of the wrong shape from a named query (a bug in `queries/`).
    #[error("query {0} returned an unexpected result form")]
    Shape(Query),
    /// A query that had to be a SELECT (a mapping's pose query) and is not.
    #[error("the query is not a SELECT")]
    NotASelect,
    /// A remote SPARQL endpoint that is down, slow or refusing.
    #[error(transparent)]
    Remote(#[from] super::remote::RemoteError),
    /// A robot id that cannot name episodes.
    #[error("invalid robot id {0:?}: use letters, digits, '.', '_' and '-'")]
    RobotId(String),
}

impl From<SparqlSyntaxError> for StoreError {
    fn from(e: SparqlSyntaxError) -> Self {
        Self::Syntax {
            syntax: e,
            hint: None,
        }
    }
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
    /// Terms, lists or annotations nested deeper than
    /// [`MAX_DEPTH`](super::depth::MAX_DEPTH): refused before a parser or a
    /// later reader could overflow its stack.
    #[error(
        "{path}:{line}:{column}: nested deeper than {} levels (triple terms, lists, annotations or blank node property lists)",
        super::depth::MAX_DEPTH
    )]
    TooDeep {
        /// The file.
        path: String,
        /// Line, 1-based.
        line: u64,
        /// Column, 1-based.
        column: u64,
    },
    /// A weight on a node that reifies nothing, or several on one reifier.
    #[error("{path}: {rule}")]
    Rule {
        /// The file.
        path: String,
        /// The rule broken.
        #[source]
        rule: super::rules::WeightRule,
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

impl LoadError {
    /// A weight rule broken in the file `path`.
    pub(crate) fn rule(path: &str, rule: super::rules::WeightRule) -> Self {
        match rule {
            super::rules::WeightRule::Invalid { triple, source } => Self::Weight {
                path: path.to_owned(),
                triple,
                source,
            },
            rule => Self::Rule {
                path: path.to_owned(),
                rule,
            },
        }
    }

    /// The error of a parser reading `path`, with its 1-based position when
    /// the parser gives one.
    pub(crate) fn from_parse(path: &str, e: RdfParseError) -> Self {
        match e {
            RdfParseError::Syntax(e) => match e.location() {
                Some(range) => Self::Syntax {
                    path: path.to_owned(),
                    line: range.start.line + 1,
                    column: range.start.column + 1,
                    message: syntax_message(&e.to_string()),
                },
                None => Self::Parse {
                    path: path.to_owned(),
                    message: e.to_string(),
                },
            },
            RdfParseError::Io(source) => match super::depth::too_deep(&source) {
                Some(at) => Self::TooDeep {
                    path: path.to_owned(),
                    line: at.line,
                    column: at.column,
                },
                None => Self::Io {
                    path: path.to_owned(),
                    source,
                },
            },
        }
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

/// Drops the parser's own "at line … column …" prefix: the error prints
/// `path:line:col:` itself.
fn syntax_message(text: &str) -> String {
    match text.split_once(": ") {
        Some((head, rest)) if head.contains("line") => rest.to_owned(),
        _ => text.to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_syntax_error_prints_path_line_and_column_once() {
        let e = oxigraph::io::RdfParser::from_format(oxigraph::io::RdfFormat::Turtle)
            .for_slice(b"<http://a> <http://b> <http://c> .\n<http://a> <http://b> .\n")
            .find_map(Result::err)
            .map(|e| LoadError::from_parse("kb.ttl", e.into()));
        let Some(e @ LoadError::Syntax { line: 2, .. }) = e else {
            panic!("expected a syntax error on line 2, got {e:?}");
        };
        let text = e.to_string();
        assert!(text.starts_with("kb.ttl:2:"), "{text}");
        assert!(
            !text.contains("line"),
            "the parser's own prefix is dropped: {text}"
        );
    }

    #[test]
    fn a_long_sparql_error_is_one_shortened_line() {
        let e = oxigraph::sparql::SparqlEvaluator::new()
            .parse_query("SELECT * WHERE { ?s ?p }")
            .err();
        let Some(e) = e else {
            panic!("the query must not parse");
        };
        let text = StoreError::from(e).to_string();
        assert!(text.starts_with("invalid SPARQL: error at 1:"), "{text}");
        assert!(!text.contains('\n'));
        assert!(text.chars().count() <= "invalid SPARQL: ".len() + 201);
    }
}
