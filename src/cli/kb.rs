//! The knowledge-base commands: load, query, update, export, stats,
//! validate, import-map, diff and generate.

use super::args::{InputFormat, ResultFormat};
use super::table::table;
use anyhow::{Context, Result};
use oxigraph::io::RdfFormat;
use oxigraph::model::Term;
use oxigraph::sparql::QueryResults;
use oxigraph::sparql::results::{QueryResultsFormat, QueryResultsSerializer};
use std::io::{IsTerminal, Read, Write};
use std::path::{Path, PathBuf};
use wasn::rdf_io::profile::Profile;
use wasn::store::{Deadline, ExportFormat, LoadSource, Severity, Store, format_from_path};
use wasn::vocab::compact;

/// `wasn query`: a SPARQL query, its results written as they come,
/// cancelled after `timeout` seconds.
pub fn query(
    store: &Store,
    text: &str,
    union: bool,
    timeout: Option<u64>,
    format: ResultFormat,
    out: &mut dyn Write,
) -> Result<bool> {
    let deadline = deadline(timeout)?;
    let written = store
        .query_within(text, union, deadline.as_ref())
        .map_err(anyhow::Error::from)
        .and_then(|results| write_results(results, format, out));
    match (written, &deadline) {
        // The rows are lazy: past the deadline, the next one fails.
        (Err(_), Some(d)) if d.expired() => Err(d.cancelled().into()),
        (written, _) => written.map(|()| true),
    }
}

fn deadline(timeout: Option<u64>) -> Result<Option<Deadline>> {
    Ok(timeout
        .map(|s| Deadline::start(std::time::Duration::from_secs(s)))
        .transpose()?)
}

/// `wasn update`: one atomic SPARQL Update, rolled back after `timeout`
/// seconds.
pub fn update(
    store: &Store,
    text: &str,
    timeout: Option<u64>,
    out: &mut dyn Write,
) -> Result<bool> {
    let deadline = deadline(timeout)?;
    let before = store.len()?;
    store.update_within(text, deadline.as_ref())?;
    let after = store.len()?;
    writeln!(out, "update applied: {before} → {after} quads")?;
    Ok(true)
}

/// `wasn export`: the knowledge base in a syntax and a weight profile.
pub fn export(
    store: &Store,
    format: ExportFormat,
    profile: Profile,
    pretty: bool,
    output: Option<&Path>,
    out: &mut dyn Write,
) -> Result<bool> {
    if pretty && (format != ExportFormat::Turtle || profile != Profile::Rdf12) {
        anyhow::bail!("--pretty writes Turtle: use it with --format turtle and --profile rdf12");
    }
    let write = |w: &mut dyn Write| -> Result<()> {
        if pretty {
            let quads = store.default_graph_quads(None, None, None)?;
            wasn::rdf_io::write_pretty_turtle(&quads, w)?;
        } else if profile == Profile::Rdf12 {
            store.export(format, w)?;
        } else {
            let quads = store.default_graph_quads(None, None, None)?;
            wasn::rdf_io::profile::export(&quads, profile, w)?;
        }
        Ok(())
    };
    match output {
        Some(path) => {
            let file = std::fs::File::create(path)
                .with_context(|| format!("cannot create {}", path.display()))?;
            let mut w = std::io::BufWriter::new(file);
            write(&mut w)?;
            w.flush()?;
        }
        None => write(&mut *out)?,
    }
    Ok(true)
}

/// `wasn stats`.
pub fn stats(store: &Store, json: bool, out: &mut dyn Write) -> Result<bool> {
    let stats = store.stats()?;
    if json {
        serde_json::to_writer_pretty(&mut *out, &stats)?;
        writeln!(out)?;
    } else {
        print_stats(&stats, out)?;
        if let Some(c) = store.server_capabilities() {
            let yes = |b: bool| if b { "yes" } else { "no" };
            writeln!(
                out,
                "server: LATERAL {}; blank nodes in INSERT DATA {}",
                yes(c.lateral),
                if c.blank_nodes_in_data {
                    "yes"
                } else {
                    "no (sent as skolem IRIs)"
                }
            )?;
        }
    }
    Ok(true)
}

/// `wasn validate`: false when there are errors (warnings are reported and
/// pass).
pub fn validate(store: &Store, out: &mut dyn Write) -> Result<bool> {
    let problems = store.validate()?;
    let mut errors = 0;
    for p in &problems {
        let kind = match p.severity {
            Severity::Error => {
                errors += 1;
                "problem"
            }
            Severity::Warning => "warning",
        };
        writeln!(
            out,
            "{kind}: {} [{}]\n  in: {}",
            p.message, p.shape, p.triple
        )?;
    }
    let warnings = problems.len() - errors;
    writeln!(out, "{errors} problem(s), {warnings} warning(s)")?;
    Ok(errors == 0)
}

/// `wasn generate`: a seeded household or building as Turtle.
pub fn generate(
    rooms: usize,
    seed: u64,
    output: Option<&Path>,
    out: &mut dyn Write,
) -> Result<bool> {
    use wasn::workload::world::{World, WorldParams};
    let text = World::generate(WorldParams::rooms(rooms, seed)).to_turtle();
    match output {
        Some(path) => {
            std::fs::write(path, text)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        None => out.write_all(text.as_bytes())?,
    }
    Ok(true)
}

/// `wasn diff`: true when both hold the same weighted graph.
pub fn diff(a: &Path, b: &Path, out: &mut dyn Write) -> Result<bool> {
    use wasn::rdf_io::diff;
    let d = diff::diff(&diff::read_graph(a)?, &diff::read_graph(b)?)?;
    if d.same {
        writeln!(
            out,
            "same: {} and {} hold the same weighted graph",
            a.display(),
            b.display()
        )?;
    } else {
        writeln!(
            out,
            "different:\n  A = {}\n  B = {}",
            a.display(),
            b.display()
        )?;
        write!(out, "{d}")?;
    }
    Ok(d.same)
}

/// `wasn import-map`: into `output` as Turtle, or into the store. Without
/// `--mapping` the bundled mapping fitting the map's namespaces is used,
/// and named on stderr. A partial import (it maps nothing, or skips more
/// than half of the map's individuals) lists what it skipped by class on
/// stderr, and unless `allow_partial` writes nothing and returns false.
pub fn import_map(
    store: Option<&Store>,
    file: &Path,
    mapping: Option<&Path>,
    output: Option<&Path>,
    allow_partial: bool,
    out: &mut dyn Write,
) -> Result<bool> {
    use wasn::rdf_io::import_map::{Mapping, choose, import_map, read_source};
    let source = read_source(file)?;
    let mapping_path = mapping;
    let mapping = match mapping {
        Some(path) => Mapping::read(path)?,
        None => {
            let c = choose(&source)?;
            eprintln!(
                "import-map: using the bundled {} mapping ({}): {} of the map's {} typed individuals are in its namespaces (--mapping to use another)",
                c.bundled.name, c.bundled.file, c.matched, c.typed
            );
            c.bundled.mapping()?
        }
    };
    let (quads, report) = import_map(&source, &mapping)?;
    let partial = report.is_partial();
    if partial {
        eprint!("{}", skipped_listing(file, &report, allow_partial));
        if let (Some(_), Ok(c)) = (mapping_path, choose(&source)) {
            eprintln!(
                "import-map: without --mapping, the bundled {} mapping ({}) would be used",
                c.bundled.name, c.bundled.file
            );
        }
    }
    if !partial || allow_partial {
        match (output, store) {
            (Some(path), _) => {
                let mut ttl = Vec::new();
                wasn::rdf_io::write_turtle(&quads, &[], &mut ttl)?;
                std::fs::write(path, ttl)
                    .with_context(|| format!("cannot write {}", path.display()))?;
            }
            // Fresh reifiers: the store may hold the labels of an earlier import.
            (None, Some(store)) => store.insert(&wasn::rdf_io::fresh_blank_nodes(quads))?,
            (None, None) => anyhow::bail!("import-map needs a store or -o"),
        }
    }
    writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
    Ok(!partial || allow_partial)
}

/// What a partial import left out, by class, most first, and what to do.
fn skipped_listing(
    file: &Path,
    report: &wasn::rdf_io::import_map::MapReport,
    allow_partial: bool,
) -> String {
    let kept: usize = report.individuals.values().sum();
    let mut text = format!(
        "import-map: {}: mapped {kept} individuals and skipped {} ({} more ignored on purpose); skipped by class:\n",
        file.display(),
        report.skipped,
        report.ignored
    );
    let mut classes: Vec<(&String, &usize)> = report.unmapped_classes.iter().collect();
    classes.sort_by(|a, b| b.1.cmp(a.1).then_with(|| a.0.cmp(b.0)));
    for (class, n) in classes {
        text.push_str(&format!("  {n:>5}  <{class}>\n"));
    }
    text.push_str(if allow_partial {
        "import-map: written anyway (--allow-partial)\n"
    } else {
        "import-map: nothing written: map these classes in a mapping file (wasn:mapsToClass, or wasn:ignoresClass for what is no place or object) and pass --mapping, or pass --allow-partial\n"
    });
    text
}

/// `wasn load`: every file in one transaction, or none.
pub fn load(
    store: &Store,
    files: &[PathBuf],
    format: Option<InputFormat>,
    profile: Profile,
    out: &mut dyn Write,
) -> Result<bool> {
    load_merging(store, files, format, profile, wasn::store::Merge::Add, out)
}

/// `wasn load --merge`: as [`load`], weights on already weighed triples
/// merged.
pub fn load_merging(
    store: &Store,
    files: &[PathBuf],
    format: Option<InputFormat>,
    profile: Profile,
    merge: wasn::store::Merge,
    out: &mut dyn Write,
) -> Result<bool> {
    let show_progress = std::io::stderr().is_terminal();
    let mut sources = Vec::new();
    for path in files {
        let name = path.display().to_string();
        let format = match format {
            Some(f) => f.into(),
            // A profile names its own syntax (the owl profile is Turtle,
            // whatever the extension).
            None if profile != Profile::Rdf12 => wasn::rdf_io::profile::format(profile),
            None => format_from_path(path)
                .ok_or_else(|| wasn::store::LoadError::UnknownFormat { path: name.clone() })?,
        };
        let file = std::fs::File::open(path).map_err(|source| wasn::store::LoadError::Io {
            path: name.clone(),
            source,
        })?;
        let len = file.metadata().map(|m| m.len()).unwrap_or(0);
        // A progress bar only where someone watches and the wait is long.
        let reader: Box<dyn Read> = if show_progress && len > 8 << 20 {
            let bar = indicatif::ProgressBar::new(len).with_style(
                indicatif::ProgressStyle::with_template(
                    "{msg} [{bar:40}] {bytes}/{total_bytes} ({eta})",
                )
                .expect("static template")
                .progress_chars("=> "),
            );
            bar.set_message(name.clone());
            Box::new(bar.wrap_read(std::io::BufReader::new(file)))
        } else {
            Box::new(std::io::BufReader::new(file))
        };
        sources.push(LoadSource {
            name,
            reader,
            format,
        });
    }
    // RDF 1.2 and RDF-star parse as they are and stream; the other
    // profiles convert each whole file.
    let convert = |q| wasn::rdf_io::profile::import(q, profile);
    let import = match profile {
        Profile::Rdf12 | Profile::RdfStar => wasn::store::Import::AsParsed,
        _ => wasn::store::Import::PerFile(&convert),
    };
    let report = store.load_merging(sources, import, merge)?;
    writeln!(
        out,
        "loaded {} file(s): {} triples parsed, {} new quads, {} weighted edges",
        files.len(),
        report.quads,
        report.after - report.before,
        report.weighted_edges
    )?;
    if !report.individuals_per_class.is_empty() {
        let mut table = table(&["class", "individuals"]);
        for (class, n) in &report.individuals_per_class {
            table.add_row([compact(class), n.to_string()]);
        }
        writeln!(out, "{table}")?;
    }
    Ok(true)
}

fn print_stats(stats: &wasn::store::Stats, out: &mut dyn Write) -> Result<()> {
    writeln!(out, "{} quads in the store", stats.quads)?;
    let mut classes = table(&["class", "individuals"]);
    for (c, n) in &stats.classes {
        classes.add_row([compact(c), n.to_string()]);
    }
    writeln!(out, "{classes}")?;
    let mut preds = table(&["predicate", "edges", "weighted", "mean weight"]);
    for (p, n, w, mean) in &stats.predicates {
        preds.add_row([
            compact(p),
            n.to_string(),
            w.to_string(),
            mean.map_or_else(|| "-".into(), |m| format!("{m:.3}")),
        ]);
    }
    writeln!(out, "{preds}")?;
    let mut hist = table(&["weight", "edges"]);
    for (i, n) in stats.weight_histogram.iter().enumerate() {
        let hi = if i == 9 { "1.0]" } else { "" };
        let label = if hi.is_empty() {
            format!("[{:.1}, {:.1})", i as f64 / 10.0, (i + 1) as f64 / 10.0)
        } else {
            format!("[{:.1}, {hi}", i as f64 / 10.0)
        };
        hist.add_row([label, n.to_string()]);
    }
    writeln!(out, "{hist}")?;
    if stats.invalid_weights > 0 {
        writeln!(
            out,
            "{} weight(s) are not numbers in [0,1]: run `wasn validate`",
            stats.invalid_weights
        )?;
    }
    Ok(())
}

fn term_cell(t: Option<&Term>) -> String {
    match t {
        None => String::new(),
        Some(Term::NamedNode(n)) => compact(n.as_str()),
        Some(Term::Literal(l)) if l.language().is_none() => {
            let dt = l.datatype().as_str();
            if dt.ends_with("#string")
                || dt.ends_with("#double")
                || dt.ends_with("#integer")
                || dt.ends_with("#decimal")
                || dt.ends_with("#boolean")
            {
                l.value().to_owned()
            } else {
                l.to_string()
            }
        }
        Some(other) => other.to_string(),
    }
}

/// Writes query results in the chosen format.
///
/// # Errors
/// On IO or evaluation errors while streaming.
pub fn write_results(
    results: QueryResults<'_>,
    format: ResultFormat,
    out: &mut dyn Write,
) -> Result<()> {
    match results {
        QueryResults::Graph(triples) => {
            let mut s = wasn::rdf_io::serializer(RdfFormat::Turtle).for_writer(&mut *out);
            for t in triples {
                s.serialize_triple(&t?)?;
            }
            s.finish()?;
        }
        QueryResults::Boolean(b) => {
            let f = match format {
                ResultFormat::Table => {
                    writeln!(out, "{b}")?;
                    return Ok(());
                }
                ResultFormat::Json => QueryResultsFormat::Json,
                ResultFormat::Csv => QueryResultsFormat::Csv,
                ResultFormat::Tsv => QueryResultsFormat::Tsv,
                ResultFormat::Xml => QueryResultsFormat::Xml,
            };
            QueryResultsSerializer::from_format(f).serialize_boolean_to_writer(&mut *out, b)?;
        }
        QueryResults::Solutions(solutions) => {
            let variables = solutions.variables().to_vec();
            let f = match format {
                ResultFormat::Table => {
                    let header: Vec<&str> = variables.iter().map(|v| v.as_str()).collect();
                    let mut table = table(&header);
                    let mut n = 0usize;
                    for s in solutions {
                        let s = s?;
                        table.add_row(variables.iter().map(|v| term_cell(s.get(v))));
                        n += 1;
                    }
                    writeln!(out, "{table}")?;
                    writeln!(out, "{n} row(s)")?;
                    return Ok(());
                }
                ResultFormat::Json => QueryResultsFormat::Json,
                ResultFormat::Csv => QueryResultsFormat::Csv,
                ResultFormat::Tsv => QueryResultsFormat::Tsv,
                ResultFormat::Xml => QueryResultsFormat::Xml,
            };
            let mut w = QueryResultsSerializer::from_format(f)
                .serialize_solutions_to_writer(&mut *out, variables)?;
            for s in solutions {
                w.serialize(&s?)?;
            }
            w.finish()?;
        }
    }
    Ok(())
}
