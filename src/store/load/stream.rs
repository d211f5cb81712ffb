//! A load's quads on their way from the files to the store, never all held
//! at once: each file parsed as it is read, its blank nodes renamed, every
//! quad checked by the [`Ledger`] and handed to oxigraph's bulk loader in
//! batches.
//!
//! Architecture invariant: nothing a load stages is visible before its one
//! commit, and an error drops it all. oxigraph 0.5's RocksDB bulk loader
//! (`storage/rocksdb.rs`, `RocksDbStorageBulkLoader`) encodes each batch on
//! a thread of its own into `bulk-<random>.sst` files in the store
//! directory and ingests every file in one `IngestExternalFiles` at
//! `commit`; its `Drop` cancels the threads, waits for them and deletes
//! the files they wrote. (The in-memory store's loader is one transaction,
//! rolled back when dropped.) A killed process leaves the files, which
//! [`Store::open`] removes.

use crate::store::kill;
use crate::store::ledger::{Hash128, Ledger};
use crate::store::load::{LoadReport, LoadSource, count, is_turtle_family};
use crate::store::{LoadError, Store, StoreError};
use oxigraph::io::{RdfFormat, RdfParser};
use oxigraph::model::{GraphName, NamedOrBlankNode, Quad, Term, Triple};
use std::io::{BufRead, Read};

/// Quads per batch handed to a loader thread. Each batch in flight costs
/// about 0.5 KB per quad (the quads, their encoding, the term strings),
/// and up to threads + 1 are in flight: 60 000 quads keeps a load near
/// 100 MB whatever its size, at no measured cost in throughput
/// (docs/performance.md, "Bulk load").
pub const LOAD_BATCH: usize = 60_000;

/// The bulk loader's threads: two, or one on a single core.
fn threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
}

/// Where checked quads go.
pub(in crate::store) enum Sink<'a> {
    /// Staged into the store's bulk loader, committed at the end.
    Staging {
        loader: oxigraph::store::BulkLoader<'a>,
        /// Quads staged so far.
        staged: u64,
        batch: u64,
    },
    /// Held, for the write paths that need every quad (a merge reads the
    /// stored weights of each; a remote store takes one request).
    Held(Vec<Quad>),
}

impl<'a> Sink<'a> {
    /// A staging sink into `store`'s bulk loader.
    pub(in crate::store) fn staging(store: &'a oxigraph::store::Store) -> Self {
        // A kill test wants kill points between batches of a small file.
        let batch = if kill::armed() { 4000 } else { LOAD_BATCH };
        let threads = threads();
        let loader = store
            .bulk_loader()
            .with_num_threads(threads)
            // oxigraph's batch is this × 1000 / threads quads: exactly
            // `batch` for a multiple of 1000 and one or two threads, so
            // the kill point below falls between two batches.
            .with_max_memory_size_in_megabytes((batch * threads).div_ceil(1000));
        Self::Staging {
            loader,
            staged: 0,
            batch: batch as u64,
        }
    }

    /// Takes every quad of `quads`, up to the first error.
    ///
    /// # Errors
    /// The first error of `quads`, or the loader's.
    pub(in crate::store) fn take(
        &mut self,
        quads: impl Iterator<Item = Result<Quad, StoreError>>,
    ) -> Result<(), StoreError> {
        match self {
            Self::Held(all) => {
                for q in quads {
                    all.push(q?);
                }
                Ok(())
            }
            Self::Staging {
                loader,
                staged,
                batch,
            } => {
                let batch = *batch;
                let quads = quads.inspect(|_| {
                    // The loader hands a batch to a thread as its last quad
                    // arrives: the next one finds it staged.
                    if *staged > 0 && *staged % batch == 0 {
                        kill::point(kill::Point::LoadBatch);
                    }
                    *staged += 1;
                });
                loader.load_ok_quads::<StoreError, StoreError>(quads)
            }
        }
    }

    /// Commits a staging sink; the quads of a held one.
    ///
    /// # Errors
    /// The loader's.
    pub(in crate::store) fn finish(self) -> Result<Vec<Quad>, StoreError> {
        match self {
            Self::Held(all) => Ok(all),
            Self::Staging { loader, .. } => {
                kill::point(kill::Point::LoadStaged);
                loader.commit()?;
                kill::point(kill::Point::LoadCommitted);
                Ok(Vec::new())
            }
        }
    }
}

/// How a load treats each file's quads before they are checked.
#[derive(Clone, Copy)]
pub enum Import<'f> {
    /// As parsed: streamed, never held.
    AsParsed,
    /// Through a conversion of the whole file (an interchange profile's
    /// import): each file is held while it is converted, one at a time.
    PerFile(&'f dyn Fn(Vec<Quad>) -> Vec<Quad>),
}

impl Store {
    /// Streams every file of `sources` through the ledger into `sink`:
    /// the first error stops the load (and the caller drops the sink).
    pub(in crate::store) fn stream_load(
        &self,
        sources: Vec<LoadSource<'_>>,
        import: Import<'_>,
        ledger: &mut Ledger<'_>,
        sink: &mut Sink<'_>,
        report: &mut LoadReport,
    ) -> Result<(), StoreError> {
        let mut names = Vec::with_capacity(sources.len());
        for (file, source) in sources.into_iter().enumerate() {
            let name = source.name.clone();
            let parsed = parse(source);
            let quads: Box<dyn Iterator<Item = Result<Quad, LoadError>>> = match import {
                Import::AsParsed => Box::new(parsed),
                Import::PerFile(convert) => {
                    let all = parsed.collect::<Result<Vec<_>, _>>()?;
                    Box::new(convert(all).into_iter().map(Ok))
                }
            };
            let checked = quads.map(|q| {
                let q = q?;
                ledger
                    .see(&q, file)
                    .map_err(|rule| LoadError::rule(&name, rule))?;
                count(&q, report);
                Ok(q)
            });
            sink.take(checked)?;
            ledger.end_file(&name)?;
            names.push(name);
        }
        ledger.end_load(&names)?;
        Ok(())
    }
}

/// One source's quads as they parse, its blank nodes renamed (see
/// [`Hash128::rename`]) and its name as base IRI.
fn parse(source: LoadSource<'_>) -> impl Iterator<Item = Result<Quad, LoadError>> + '_ {
    let LoadSource {
        name,
        reader,
        format,
    } = source;
    let mut parser = RdfParser::from_format(format);
    if let Ok(with_base) = parser
        .clone()
        .with_base_iri(crate::store::load::base_iri(&name))
    {
        parser = with_base;
    }
    let renamer = Hash128::new();
    parser
        .for_reader(guarded(reader, format))
        .map(move |q| match q {
            Ok(q) => Ok(rename(q, &renamer)),
            Err(e) => Err(LoadError::from_parse(&name, e)),
        })
}

/// Turtle-family text scanned for nesting as it streams (RDF/XML and
/// JSON-LD nest elements and objects, not terms), a byte order mark
/// skipped.
fn guarded<'a>(reader: Box<dyn Read + 'a>, format: RdfFormat) -> Box<dyn Read + 'a> {
    if !is_turtle_family(format) {
        return reader;
    }
    // A UTF-8 byte order mark (Windows editors write one) is no Turtle:
    // oxttl reads it as a subject. Skipped.
    let mut reader = std::io::BufReader::new(reader);
    if reader
        .fill_buf()
        .is_ok_and(|head| head.starts_with(b"\xEF\xBB\xBF"))
    {
        reader.consume(3);
    }
    Box::new(crate::store::depth::Guarded::new(reader))
}

fn rename(q: Quad, renamer: &Hash128) -> Quad {
    let subject = rename_subject(q.subject, renamer);
    let object = rename_term(q.object, renamer);
    let graph_name = match q.graph_name {
        GraphName::BlankNode(b) => GraphName::BlankNode(renamer.rename(&b)),
        other => other,
    };
    Quad::new(subject, q.predicate, object, graph_name)
}

fn rename_subject(s: NamedOrBlankNode, renamer: &Hash128) -> NamedOrBlankNode {
    match s {
        NamedOrBlankNode::BlankNode(b) => renamer.rename(&b).into(),
        named => named,
    }
}

fn rename_term(t: Term, renamer: &Hash128) -> Term {
    match t {
        Term::BlankNode(b) => renamer.rename(&b).into(),
        Term::Triple(t) => {
            let t = *t;
            Triple::new(
                rename_subject(t.subject, renamer),
                t.predicate,
                rename_term(t.object, renamer),
            )
            .into()
        }
        other => other,
    }
}
