//! Loading RDF: parsing with positions kept in errors, weight validation,
//! and the one atomic write of a load.
//!
//! Architecture invariant: a load writes every file or nothing. Every quad
//! is parsed and its `wasn:weight` rules checked (`src/store/weights/ledger.rs`) on
//! its way into one bulk load (`src/store/load/stream.rs`), which is ingested at
//! commit only, after the last file: the first error commits nothing.
//!
//! Beside it: the streaming of a load's quads (`stream.rs`), the RDF 1.1
//! statement form of reifiers (`statement.rs`) and the merging of two
//! robots' weights (`merge.rs`).

pub(super) mod merge;
pub mod statement;
pub(super) mod stream;

use super::Backend;
use super::depth::{self, Language};
use super::ledger::Ledger;
use super::{LoadError, Store, StoreError};
use crate::vocab::wasn;
use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::vocab::rdf;
use oxigraph::model::{Quad, Term};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;
use stream::{Import, Sink};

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

/// How strictly [`parse_slice`] and [`parse_file`] read their input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParseMode {
    /// Every syntax error is an error.
    Strict,
    /// Malformed IRIs and literals are accepted as they are: published maps
    /// carry build-time placeholders in IRIs they never use (KnowRob:
    /// `file://@OWL_PATH_PREFIX@/…` imports).
    Lenient,
}

impl Store {
    /// Loads files in one transaction: every file parses and every weight is
    /// valid, or nothing is written. The quads stream into oxigraph's bulk
    /// loader as they are checked (see `src/store/load/stream.rs`): memory grows
    /// neither by the quads nor, past the ledger's bound, by the reifiers
    /// (`src/store/weights/ledger/spill.rs`), and the first error drops what was
    /// staged. The store is not compacted here: see [`Store::settle`].
    ///
    /// Blank nodes are renamed per file so two files never share one.
    ///
    /// # Errors
    /// [`LoadError`] naming the file (and line and column for syntax errors).
    pub fn load(&self, sources: Vec<LoadSource<'_>>) -> Result<LoadReport, StoreError> {
        self.load_merging(sources, Import::AsParsed, super::Merge::Add)
    }

    /// [`Store::load`], with each file's quads passed through `transform`
    /// before validation (the import of an interchange profile). Each file
    /// is held in memory while it is converted, one file at a time.
    ///
    /// # Errors
    /// As [`Store::load`].
    pub fn load_with(
        &self,
        sources: Vec<LoadSource<'_>>,
        transform: impl Fn(Vec<Quad>) -> Vec<Quad>,
    ) -> Result<LoadReport, StoreError> {
        self.load_merging(sources, Import::PerFile(&transform), super::Merge::Add)
    }

    /// [`Store::load_with`], with each loaded weight on a triple the store
    /// already weighs merged by `merge` (one transaction; see
    /// [`super::Merge`]). A merge, and a load into a remote store, hold
    /// every quad: the merge reads the stored weights of each, the remote
    /// store takes one request.
    ///
    /// # Errors
    /// As [`Store::load`].
    pub fn load_merging(
        &self,
        sources: Vec<LoadSource<'_>>,
        import: Import<'_>,
        merge: super::Merge,
    ) -> Result<LoadReport, StoreError> {
        if self.remote().is_some() && merge != super::Merge::Add {
            // A merge reads the stored weights and writes absolute ones: on
            // a shared server that would overwrite another robot's learning.
            return Err(super::RemoteError::Unsupported(
                "load --merge (it would overwrite the weights other robots learn)",
            )
            .into());
        }
        let mut report = LoadReport {
            before: self.len()?,
            ..LoadReport::default()
        };
        let add = merge == super::Merge::Add;
        let mut ledger = Ledger::new(self, add && self.holds_weights());
        let mut sink = match &self.backend {
            Backend::Embedded(ox) if add => Sink::staging(ox),
            _ => Sink::Held(Vec::new()),
        };
        self.stream_load(sources, import, &mut ledger, &mut sink, &mut report)?;
        drop(ledger);
        let held = sink.finish()?;
        if let Some(remote) = self.remote() {
            // One INSERT DATA: the server applies all of it or none.
            self.remote_load(remote, &held)?;
        } else if !add {
            let (insert, remove) = self.merged(held, merge)?;
            self.apply(&insert, &remove)?;
        }
        report.after = self.len()?;
        Ok(report)
    }

    /// Compacts an on-disk store after a bulk load (oxigraph's
    /// `Store::optimize`: RocksDB merges every level of every index). The
    /// bulk loader ingests its files without merging them, and until the
    /// background compaction has, the first reads are slow: the first goal
    /// right after a 1e7-quad load took 8.9 s against 90 ms on a settled
    /// store (docs/performance.md, "Bulk load"). A no-op in memory and on a
    /// remote store.
    ///
    /// # Errors
    /// The storage's.
    pub fn settle(&self) -> Result<(), StoreError> {
        #[cfg(feature = "rocksdb")]
        if let Backend::Embedded(ox) = &self.backend {
            ox.optimize()?;
        }
        Ok(())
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

    /// Whether any weight is stored: when none is, a load's weights need
    /// no look-up in the store.
    fn holds_weights(&self) -> bool {
        match &self.backend {
            Backend::Remote(_) => true,
            Backend::Embedded(ox) => ox
                .quads_for_pattern(None, Some(wasn::WEIGHT), None, None)
                .next()
                .is_some(),
        }
    }
}

/// Counts one quad into `report`: its weight, its typed individual.
pub(super) fn count(quad: &Quad, report: &mut LoadReport) {
    report.quads += 1;
    if quad.predicate == wasn::WEIGHT {
        report.weighted_edges += 1;
    }
    if quad.predicate == rdf::TYPE {
        if let Term::NamedNode(class) = &quad.object {
            // Looked up before it is copied: a load has few classes.
            let classes = &mut report.individuals_per_class;
            match classes.get_mut(class.as_str()) {
                Some(n) => *n += 1,
                None => {
                    classes.insert(class.as_str().to_owned(), 1);
                }
            }
        }
    }
}

pub(super) fn is_turtle_family(format: RdfFormat) -> bool {
    matches!(
        format,
        RdfFormat::Turtle
            | RdfFormat::TriG
            | RdfFormat::NTriples
            | RdfFormat::NQuads
            | RdfFormat::N3
    )
}

pub(super) fn base_iri(name: &str) -> String {
    let path = Path::new(name);
    let absolute = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    format!("file://{}", absolute.display())
}

/// Parses `bytes` (named `name` in errors, and its base IRI) without
/// loading them: for inputs that are converted or compared before they
/// reach a store, such as published maps.
/// Blank node labels are kept as written.
///
/// # Errors
/// [`LoadError::Syntax`] as `name:line:col: message`, or
/// [`LoadError::Parse`] when the parser gives no position.
pub fn parse_slice(
    name: &str,
    bytes: &[u8],
    format: RdfFormat,
    mode: ParseMode,
) -> Result<Vec<Quad>, LoadError> {
    if is_turtle_family(format) {
        if let Err(at) = depth::check(bytes, Language::Turtle) {
            return Err(LoadError::TooDeep {
                path: name.to_owned(),
                line: at.line,
                column: at.column,
            });
        }
    }
    let mut parser = RdfParser::from_format(format);
    if let Ok(with_base) = parser.clone().with_base_iri(base_iri(name)) {
        parser = with_base;
    }
    if mode == ParseMode::Lenient {
        parser = parser.lenient();
    }
    parser
        .for_slice(bytes)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| LoadError::from_parse(name, e.into()))
}

/// [`parse_slice`] of the file at `path`.
///
/// # Errors
/// As [`parse_slice`], and [`LoadError::Io`] when the file cannot be read.
pub fn parse_file(path: &Path, format: RdfFormat, mode: ParseMode) -> Result<Vec<Quad>, LoadError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
        path: name.clone(),
        source,
    })?;
    parse_slice(&name, &bytes, format, mode)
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

#[cfg(test)]
mod tests {
    use super::*;

    const PREFIXES: &str = "@prefix t: <http://example.org/t#> .\n\
                            @prefix wasn: <https://w3id.org/wasn#> .\n";

    /// A file of the prefixes, then `body`.
    fn source(name: &str, body: &'static str) -> LoadSource<'static> {
        LoadSource {
            name: name.to_owned(),
            reader: Box::new(PREFIXES.as_bytes().chain(body.as_bytes())),
            format: RdfFormat::Turtle,
        }
    }

    #[test]
    fn a_byte_order_mark_is_skipped() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        let with_mark = LoadSource {
            name: "bom.ttl".to_owned(),
            reader: Box::new(
                b"\xEF\xBB\xBF"
                    .chain(PREFIXES.as_bytes())
                    .chain(&b"t:a t:p t:b .\n"[..]),
            ),
            format: RdfFormat::Turtle,
        };
        assert_eq!(store.load(vec![with_mark])?.quads, 1);
        Ok(())
    }

    #[test]
    fn a_load_with_one_bad_weight_writes_nothing() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        let before = store.canonical_dump()?;
        let result = store.load(vec![
            source("good.ttl", "t:a t:on t:b {| wasn:weight 0.4 |} .\n"),
            source("bad.ttl", "t:c t:on t:d {| wasn:weight 1.5 |} .\n"),
        ]);
        let Err(StoreError::Load(LoadError::Weight { path, .. })) = result else {
            panic!("expected a weight error, got {result:?}");
        };
        assert_eq!(path, "bad.ttl");
        assert_eq!(
            store.canonical_dump()?,
            before,
            "the good file is not written"
        );
        Ok(())
    }

    #[test]
    fn weights_outside_the_unit_interval_are_refused_naming_the_triple() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        for (weight, body) in [
            ("1.5", "t:a t:on t:b {| wasn:weight 1.5 |} .\n"),
            ("-0.1", "t:a t:on t:b {| wasn:weight -0.1 |} .\n"),
            (
                "NaN",
                "t:a t:on t:b {| wasn:weight \"NaN\"^^<http://www.w3.org/2001/XMLSchema#double> |} .\n",
            ),
            ("high", "t:a t:on t:b {| wasn:weight \"high\" |} .\n"),
        ] {
            let result = store.load(vec![source("kb.ttl", body)]);
            let Err(StoreError::Load(e @ LoadError::Weight { .. })) = result else {
                panic!("{weight} must be refused, got {result:?}");
            };
            let text = e.to_string();
            assert!(
                text.contains(
                    "<http://example.org/t#a> <http://example.org/t#on> <http://example.org/t#b>"
                ),
                "{weight}: the reified triple is named in {text}"
            );
            assert!(text.starts_with("kb.ttl: invalid weight on"), "{text}");
        }
        assert!(store.is_empty()?);
        Ok(())
    }

    #[test]
    fn a_good_load_reports_what_it_added() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        let report = store.load(vec![source(
            "kb.ttl",
            "t:a a t:Cup ; t:on t:b {| wasn:weight 0.4 |} .\n",
        )])?;
        assert_eq!(report.weighted_edges, 1);
        assert_eq!(report.individuals_per_class["http://example.org/t#Cup"], 1);
        assert_eq!(report.after - report.before, report.quads);
        Ok(())
    }

    #[test]
    fn a_syntax_error_keeps_its_position() {
        let result = parse_slice(
            "map.ttl",
            b"<http://a> <http://b> <http://c> .\n<http://a> <http://b> .\n",
            RdfFormat::Turtle,
            ParseMode::Strict,
        );
        let Err(e @ LoadError::Syntax { line: 2, .. }) = result else {
            panic!("expected a syntax error on line 2, got {result:?}");
        };
        assert!(e.to_string().starts_with("map.ttl:2:"), "{e}");
    }

    #[test]
    fn lenient_parsing_accepts_placeholder_iris() -> Result<(), LoadError> {
        let text = b"<file://@OWL_PATH_PREFIX@/x.owl> <http://b> <http://c> .\n";
        assert!(parse_slice("m.ttl", text, RdfFormat::Turtle, ParseMode::Strict).is_err());
        let quads = parse_slice("m.ttl", text, RdfFormat::Turtle, ParseMode::Lenient)?;
        assert_eq!(quads.len(), 1);
        Ok(())
    }

    #[test]
    fn formats_come_from_extensions() {
        assert_eq!(
            format_from_path(Path::new("a.owl")),
            Some(RdfFormat::RdfXml)
        );
        assert_eq!(
            format_from_path(Path::new("a.TTL")),
            Some(RdfFormat::Turtle)
        );
        assert_eq!(format_from_path(Path::new("a.trig")), Some(RdfFormat::TriG));
        assert_eq!(format_from_path(Path::new("a")), None);
    }
}
