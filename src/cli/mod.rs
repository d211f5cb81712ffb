//! The `wasn` command line: flags parsed into plain data by clap, then
//! handed to library calls. No logic of its own beyond formatting; not part
//! of the library.

mod transcript;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use oxigraph::io::{RdfFormat, RdfSerializer};
use oxigraph::model::Term;
use oxigraph::sparql::QueryResults;
use oxigraph::sparql::results::{QueryResultsFormat, QueryResultsSerializer};
use std::io::{BufRead, IsTerminal, Read, Write};
use std::path::PathBuf;
use wasn::store::{ExportFormat, LoadSource, Store, format_from_path};
use wasn::vocab::compact;

/// Weighted action-coupled semantic networks: a robot knowledge base in RDF
/// 1.2 that recommends the next action when the knowledge is wrong.
#[derive(Debug, Parser)]
#[command(name = "wasn", version, about, propagate_version = true)]
pub struct Cli {
    /// The store directory (RocksDB). Defaults to $XDG_DATA_HOME/wasn/default.
    #[arg(long, global = true, env = "WASN_STORE", value_name = "DIR")]
    pub store: Option<PathBuf>,
    /// Use a throw-away in-memory store instead of a directory.
    #[arg(long, global = true, conflicts_with = "store")]
    pub memory: bool,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Load RDF files in one transaction: all of them or none.
    Load {
        /// Turtle 1.2, TriG, N-Triples, N-Quads or RDF/XML files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// The syntax of every file, instead of guessing from extensions.
        #[arg(long, value_enum)]
        format: Option<InputFormat>,
        /// How the files carry weights: owl and reification forms become
        /// RDF 1.2 reifiers (see `wasn export --profile`).
        #[arg(long, value_enum, default_value_t = wasn::rdf_io::profile::Profile::Rdf12)]
        profile: wasn::rdf_io::profile::Profile,
    },
    /// Run a SPARQL 1.2 query (text, or @FILE).
    Query {
        /// The query, or @FILE to read it from a file.
        query: String,
        /// Output format of SELECT and ASK results.
        #[arg(long, value_enum, default_value_t = ResultFormat::Table)]
        format: ResultFormat,
        /// Query the union of all graphs (episode graphs included).
        #[arg(long)]
        union: bool,
    },
    /// Run a SPARQL 1.2 update (text, or @FILE) atomically.
    Update {
        /// The update, or @FILE.
        update: String,
    },
    /// Write the store; annotations and reifiers are preserved.
    Export {
        /// The syntax: turtle and ntriples write the knowledge base (default
        /// graph), trig and nquads every graph but the ontology.
        #[arg(long, value_enum, default_value_t = ExportSyntax::Turtle)]
        format: ExportSyntax,
        /// The output file (standard output when absent).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// How weights are written for other tools: rdf12 (as stored),
        /// rdf-star (Jena, RDF4J, GraphDB), owl (Protégé, OWL API),
        /// reification (RDF 1.1 tools), jsonld, jsonld-owl. Any profile
        /// but rdf12 writes the knowledge base (default graph) in its own
        /// syntax and ignores --format.
        #[arg(long, value_enum, default_value_t = wasn::rdf_io::profile::Profile::Rdf12)]
        profile: wasn::rdf_io::profile::Profile,
        /// Write Turtle the way a person authors it, weights as annotations
        /// (`ex:a omrkf:on ex:b {| wasn:weight 0.7 |} .`); holds the whole
        /// knowledge base in memory. Turtle and the rdf12 profile only.
        #[arg(long)]
        pretty: bool,
    },
    /// Whether two knowledge bases hold the same weighted graph, and what
    /// differs if not; exit 0 when the same, 1 when different.
    Diff {
        /// An RDF file (syntax from its extension) or a store directory.
        a: PathBuf,
        /// An RDF file or a store directory.
        b: PathBuf,
    },
    /// Individuals per class, edges per predicate, weight distribution.
    Stats {
        /// Print JSON instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Check the knowledge base against the ontology; non-zero exit on problems.
    Validate,
    /// Import a published semantic map (KnowRob OWL, RDF/XML or Turtle) as
    /// an OMRKF wASN, driven by a mapping file; loads it unless -o is given.
    ImportMap {
        /// The map.
        file: PathBuf,
        /// The mapping (default: the bundled ontology/knowrob-mapping.ttl).
        #[arg(long)]
        mapping: Option<PathBuf>,
        /// Write the Turtle here instead of loading it.
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Write a generated household or building KB (Turtle 1.2) of a given size.
    Generate {
        /// Rooms (about 130 quads each once loaded).
        #[arg(long, default_value_t = 10)]
        rooms: usize,
        /// Seed: the same seed gives the same world.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The output file (standard output when absent).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Measure the engine and the store (see docs/performance.md).
    Bench {
        /// What to measure.
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// A robot session: JSON-lines requests on stdin, responses on stdout.
    Session {
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// One-shot recommendation for a goal and an observation (writes nothing).
    Recommend {
        /// The goal target (a COS individual).
        #[arg(long)]
        goal: String,
        /// The goal action (default omrkf:findObject).
        #[arg(long)]
        action: Option<String>,
        /// Where the robot is.
        #[arg(long)]
        at: Option<String>,
        /// An individual the robot recognises (repeatable).
        #[arg(long = "observe")]
        observe: Vec<String>,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// Run a scripted session (JSON lines) and print the transcript.
    Replay {
        /// The script.
        file: PathBuf,
        /// Load these files first (one transaction), e.g. the example KB.
        #[arg(long)]
        load: Vec<PathBuf>,
        /// Print the raw JSON responses instead of the transcript.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        engine: EngineArgs,
    },
}

/// The measurements of `wasn bench`.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Full activation passes against the gather bound and petgraph.
    Activation {
        /// Edge counts.
        #[arg(long, value_delimiter = ',', default_value = "100000,1000000,10000000")]
        edges: Vec<usize>,
        /// Repetitions (the median is reported).
        #[arg(long, default_value_t = 9)]
        runs: usize,
        /// Also write each random graph's edge list here for benches/scipy_csr.py.
        #[arg(long)]
        edge_lists: Option<PathBuf>,
    },
    /// Improvisation cycles on on-disk stores of growing size.
    Cycle {
        /// World sizes in rooms (about 130 quads per room).
        #[arg(long, value_delimiter = ',', default_value = "80,800,8000")]
        rooms: Vec<usize>,
        /// Episodes per size.
        #[arg(long, default_value_t = 30)]
        episodes: usize,
    },
    /// Task success of six agents in the household simulator (docs/benchmarks.md).
    Tasks {
        /// A small grid that runs in under a minute.
        #[arg(long)]
        quick: bool,
        /// Seed: the same seed gives the same table (latencies aside).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Write results.csv, results.json and SVG plots here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Episodes per cell (overrides the grid's).
        #[arg(long)]
        episodes: Option<usize>,
    },
    /// `wasn load` against oxigraph's bulk loader on the same file.
    Load {
        /// World size in rooms (7700 rooms ≈ 1e6 quads).
        #[arg(long, default_value_t = 7700)]
        rooms: usize,
    },
}

/// Engine settings shared by session, recommend and replay.
#[derive(Debug, Clone, clap::Args)]
pub struct EngineArgs {
    /// A JSON file of engine settings (see docs/algorithm.md); flags override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Recommendations before giving up.
    #[arg(long)]
    pub iterations: Option<usize>,
    /// Growth steps before a dummy node (the paper: 3).
    #[arg(long)]
    pub growth: Option<usize>,
    /// Learning rate η of eq. (12).
    #[arg(long)]
    pub eta: Option<f64>,
    /// A prefix requests may use, as NAME=IRI (repeatable).
    #[arg(long = "prefix", value_name = "NAME=IRI")]
    pub prefixes: Vec<String>,
}

impl EngineArgs {
    /// The engine configuration the flags describe.
    ///
    /// # Errors
    /// A config file that does not parse.
    pub fn config(&self) -> Result<wasn::engine::Config> {
        let mut config = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read {}", path.display()))?;
                serde_json::from_str(&text)
                    .with_context(|| format!("{}: invalid engine configuration", path.display()))?
            }
            None => wasn::engine::Config::default(),
        };
        if let Some(i) = self.iterations {
            config.iteration_limit = i;
        }
        if let Some(g) = self.growth {
            config.growth_limit = g;
        }
        if let Some(e) = self.eta {
            config.learning_rate = e;
        }
        Ok(config)
    }

    fn session<'s>(&self, store: &'s Store, persist: bool) -> Result<wasn::session::Session<'s>> {
        let engine = wasn::engine::Engine::new(store, self.config()?)?;
        let mut session = wasn::session::Session::new(engine, persist)?;
        for p in &self.prefixes {
            let (name, iri) = p
                .split_once('=')
                .with_context(|| format!("--prefix {p}: expected NAME=IRI"))?;
            session.add_prefix(name, iri);
        }
        Ok(session)
    }
}

/// Input syntaxes.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum InputFormat {
    /// Turtle 1.2.
    Turtle,
    /// TriG 1.2.
    Trig,
    /// N-Triples 1.2.
    Ntriples,
    /// N-Quads 1.2.
    Nquads,
    /// RDF/XML.
    Rdfxml,
}

impl From<InputFormat> for RdfFormat {
    fn from(f: InputFormat) -> Self {
        match f {
            InputFormat::Turtle => Self::Turtle,
            InputFormat::Trig => Self::TriG,
            InputFormat::Ntriples => Self::NTriples,
            InputFormat::Nquads => Self::NQuads,
            InputFormat::Rdfxml => Self::RdfXml,
        }
    }
}

/// Export syntaxes: the flag's face of [`ExportFormat`], which the library
/// keeps free of clap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportSyntax {
    /// Turtle 1.2 (default graph).
    Turtle,
    /// TriG 1.2 (all graphs).
    Trig,
    /// N-Quads 1.2 (all graphs).
    Nquads,
    /// N-Triples 1.2 (default graph).
    Ntriples,
}

impl From<ExportSyntax> for ExportFormat {
    fn from(f: ExportSyntax) -> Self {
        match f {
            ExportSyntax::Turtle => Self::Turtle,
            ExportSyntax::Trig => Self::Trig,
            ExportSyntax::Nquads => Self::Nquads,
            ExportSyntax::Ntriples => Self::Ntriples,
        }
    }
}

/// Query result formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ResultFormat {
    /// An aligned table.
    Table,
    /// SPARQL 1.1 Query Results JSON.
    Json,
    /// SPARQL 1.1 Query Results CSV.
    Csv,
    /// SPARQL 1.1 Query Results TSV.
    Tsv,
    /// SPARQL Query Results XML.
    Xml,
}

/// The default store directory.
#[must_use]
pub fn default_store_dir() -> PathBuf {
    dirs::data_dir()
        .unwrap_or_else(|| PathBuf::from("."))
        .join("wasn")
        .join("default")
}

/// Opens the store the flags name.
///
/// # Errors
/// When the store cannot be opened (held by another process, say).
pub fn open_store(cli: &Cli) -> Result<Store> {
    if cli.memory {
        return Ok(Store::in_memory()?);
    }
    let dir = cli.store.clone().unwrap_or_else(default_store_dir);
    Ok(Store::open(&dir)?)
}

/// Reads `text`, or the file it names after `@`.
///
/// # Errors
/// When the file cannot be read.
pub fn text_or_file(text: &str) -> Result<String> {
    match text.strip_prefix('@') {
        Some(path) => std::fs::read_to_string(path).with_context(|| format!("cannot read {path}")),
        None => Ok(text.to_owned()),
    }
}

/// Runs one command.
///
/// # Errors
/// Whatever the command fails with; the caller prints the chain.
pub fn run(cli: Cli, out: &mut dyn Write) -> Result<bool> {
    if let Command::Generate {
        rooms,
        seed,
        output,
    } = &cli.command
    {
        let world = wasn::workload::world::World::generate(
            wasn::workload::world::WorldParams::rooms(*rooms, *seed),
        );
        let text = world.to_turtle();
        match output {
            Some(path) => std::fs::write(path, text)
                .with_context(|| format!("cannot write {}", path.display()))?,
            None => out.write_all(text.as_bytes())?,
        }
        return Ok(true);
    }
    if let Command::Bench { what } = &cli.command {
        return bench(what, out);
    }
    if let Command::Diff { a, b } = &cli.command {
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
                "different:
  A = {}
  B = {}",
                a.display(),
                b.display()
            )?;
            write!(out, "{d}")?;
        }
        return Ok(d.same);
    }
    if let Command::ImportMap {
        file,
        mapping,
        output: Some(path),
    } = &cli.command
    {
        let (quads, report) = import_map(file, mapping.as_deref())?;
        let mut ttl = Vec::new();
        wasn::rdf_io::write_turtle(&quads, &[], &mut ttl)?;
        std::fs::write(path, ttl).with_context(|| format!("cannot write {}", path.display()))?;
        writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
        return Ok(true);
    }
    let store = open_store(&cli)?;
    match cli.command {
        Command::Load {
            files,
            format,
            profile,
        } => load(&store, &files, format, profile, out),
        Command::Query {
            query,
            format,
            union,
        } => {
            let text = text_or_file(&query)?;
            let results = store.query(&text, union)?;
            write_results(results, format, out)?;
            Ok(true)
        }
        Command::Update { update } => {
            let text = text_or_file(&update)?;
            let before = store.len()?;
            store.update(&text)?;
            let after = store.len()?;
            writeln!(out, "update applied: {before} → {after} quads")?;
            Ok(true)
        }
        Command::Export {
            format,
            output,
            profile,
            pretty,
        } => {
            if pretty
                && (ExportFormat::from(format) != ExportFormat::Turtle
                    || profile != wasn::rdf_io::profile::Profile::Rdf12)
            {
                anyhow::bail!(
                    "--pretty writes Turtle: use it with --format turtle and --profile rdf12"
                );
            }
            let write = |w: &mut dyn Write| -> Result<()> {
                if pretty {
                    let quads = store.default_graph_quads(None, None, None)?;
                    wasn::rdf_io::write_pretty_turtle(&quads, w)?;
                } else if profile == wasn::rdf_io::profile::Profile::Rdf12 {
                    store.export(format.into(), w)?;
                } else {
                    let quads = store.default_graph_quads(None, None, None)?;
                    wasn::rdf_io::profile::export(&quads, profile, w)?;
                }
                Ok(())
            };
            match output {
                Some(path) => {
                    let file = std::fs::File::create(&path)
                        .with_context(|| format!("cannot create {}", path.display()))?;
                    let mut w = std::io::BufWriter::new(file);
                    write(&mut w)?;
                    w.flush()?;
                }
                None => write(&mut *out)?,
            }
            Ok(true)
        }
        Command::Stats { json } => {
            let stats = store.stats()?;
            if json {
                serde_json::to_writer_pretty(&mut *out, &stats)?;
                writeln!(out)?;
            } else {
                print_stats(&stats, out)?;
            }
            Ok(true)
        }
        Command::Validate => {
            let problems = store.validate()?;
            for p in &problems {
                writeln!(
                    out,
                    "problem: {} [{}]\n  in: {}",
                    p.message, p.shape, p.triple
                )?;
            }
            writeln!(out, "{} problem(s)", problems.len())?;
            Ok(problems.is_empty())
        }
        Command::Generate { .. } | Command::Bench { .. } | Command::Diff { .. } => {
            unreachable!("handled before opening a store")
        }
        Command::ImportMap { file, mapping, .. } => {
            let (quads, report) = import_map(&file, mapping.as_deref())?;
            // Fresh reifiers: the store may hold the labels of an earlier import.
            store.apply(&wasn::rdf_io::fresh_blank_nodes(quads), &[])?;
            writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
            Ok(true)
        }
        Command::Session { engine } => {
            let mut session = engine.session(&store, true)?;
            if let Some(ep) = session.episode() {
                eprintln!("resumed episode {}", ep.iri);
            }
            let stdin = std::io::stdin();
            let mut line = String::new();
            loop {
                line.clear();
                if stdin.lock().read_line(&mut line)? == 0 {
                    break;
                }
                if line.trim().is_empty() {
                    continue;
                }
                let response = session.handle_line(line.trim());
                serde_json::to_writer(&mut *out, &response)?;
                writeln!(out)?;
                out.flush()?;
            }
            Ok(true)
        }
        Command::Recommend {
            goal,
            action,
            at,
            observe,
            engine,
        } => {
            let mut session = engine.session(&store, false)?;
            let response = session.handle(&wasn::session::Request::Goal {
                target: goal,
                action,
                at,
                objects: observe,
                features: Vec::new(),
            })?;
            transcript::write_response(out, None, &response)?;
            Ok(response.status != wasn::session::Status::Error)
        }
        Command::Replay {
            file,
            load: files,
            json,
            engine,
        } => {
            if !files.is_empty() {
                load(
                    &store,
                    &files,
                    None,
                    wasn::rdf_io::profile::Profile::Rdf12,
                    out,
                )?;
            }
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("cannot read {}", file.display()))?;
            let mut session = engine.session(&store, true)?;
            let mut ok = true;
            for (n, line) in text.lines().enumerate() {
                let line = line.trim();
                if line.is_empty() {
                    continue;
                }
                // `//` lines narrate the script; the transcript shows them.
                if let Some(comment) = line.strip_prefix("//") {
                    if !json {
                        writeln!(out, "\n# {}", comment.trim())?;
                    }
                    continue;
                }
                let response = session.handle_line(line);
                ok &= response.status != wasn::session::Status::Error;
                if json {
                    serde_json::to_writer(&mut *out, &response)?;
                    writeln!(out)?;
                } else {
                    transcript::write_response(
                        out,
                        Some((&format!("{}:{}", file.display(), n + 1), line)),
                        &response,
                    )?;
                }
            }
            Ok(ok)
        }
    }
}

fn bench(what: &BenchCommand, out: &mut dyn Write) -> Result<bool> {
    use wasn::workload::bench;
    let table = |header: &[&str]| {
        let mut t = comfy_table::Table::new();
        t.load_preset(comfy_table::presets::UTF8_BORDERS_ONLY);
        t.set_header(header.iter().copied());
        t
    };
    match what {
        BenchCommand::Activation {
            edges,
            runs,
            edge_lists,
        } => {
            let mut t = table(&[
                "graph",
                "edges",
                "gather ms",
                "CSR ms",
                "CSR/gather",
                "CSR ×2 threads",
                "shuffled ids",
                "BFS-reordered",
                "petgraph ms",
                "petgraph/CSR",
                "10 waves+WTA ms",
                "peak RSS MiB",
            ]);
            for &e in edges {
                for graph in ["random", "world"] {
                    let r = bench::activation_row(graph, e, *runs);
                    t.add_row([
                        graph.to_owned(),
                        r.edges.to_string(),
                        format!("{:.2}", r.gather_ms),
                        format!("{:.2}", r.csr_ms),
                        format!("{:.2}", r.csr_ms / r.gather_ms),
                        format!("{:.2}", r.csr_parallel_ms),
                        format!("{:.2}", r.csr_shuffled_ms),
                        format!("{:.2}", r.csr_reordered_ms),
                        format!("{:.2}", r.petgraph_ms),
                        format!("{:.2}", r.petgraph_ms / r.csr_ms),
                        format!("{:.2}", r.waves10_wta_ms),
                        // The process peak so far: the largest graph's figure.
                        bench::peak_rss_mib().map_or_else(|| "-".into(), |m| format!("{m:.0}")),
                    ]);
                    eprintln!("{graph} {e}: done");
                }
                if let Some(dir) = edge_lists {
                    std::fs::create_dir_all(dir)?;
                    let (n, list) = bench::random_graph(e, 7);
                    bench::write_edge_list(&dir.join(format!("random-{e}.txt")), n, &list)?;
                    let (n, list) = bench::world_graph(e, 7);
                    bench::write_edge_list(&dir.join(format!("world-{e}.txt")), n, &list)?;
                }
            }
            writeln!(out, "{t}")?;
        }
        BenchCommand::Cycle { rooms, episodes } => {
            let mut t = table(&[
                "quads",
                "cycles",
                "p50 ms",
                "p99 ms",
                "p50 / p50(smallest)",
                "goal p50 ms",
                "first goal (snapshot) ms",
                "peak RSS MiB",
            ]);
            let mut base = None;
            for &r in rooms {
                let dir = tempfile_dir()?;
                let row =
                    bench::cycle_row(&dir, r, *episodes, 5).map_err(|e| anyhow::anyhow!("{e}"))?;
                let _ = std::fs::remove_dir_all(&dir);
                let b = *base.get_or_insert(row.p50_ms);
                t.add_row([
                    row.quads.to_string(),
                    row.cycles.to_string(),
                    format!("{:.3}", row.p50_ms),
                    format!("{:.3}", row.p99_ms),
                    format!("{:.2}", row.p50_ms / b),
                    format!("{:.2}", row.goal_p50_ms),
                    format!("{:.0}", row.snapshot_ms),
                    bench::peak_rss_mib().map_or_else(|| "-".into(), |m| format!("{m:.0}")),
                ]);
                eprintln!("{r} rooms: done");
            }
            writeln!(out, "{t}")?;
        }
        BenchCommand::Tasks {
            quick,
            seed,
            out: dir,
            episodes,
        } => {
            let mut grid = if *quick {
                wasn::workload::tasks::Grid::quick(*seed)
            } else {
                wasn::workload::tasks::Grid::full(*seed)
            };
            if let Some(e) = episodes {
                grid.episodes = *e;
            }
            let cells = grid.cells().len() as u64;
            let bar = if std::io::stderr().is_terminal() {
                indicatif::ProgressBar::new(cells)
            } else {
                indicatif::ProgressBar::hidden()
            };
            let rows = wasn::workload::tasks::run(
                &grid,
                wasn::workload::env::Dynamics::default(),
                |cell, i| {
                    bar.set_position(i as u64);
                    bar.set_message(format!(
                        "rooms {} p_move {} p_fp {}",
                        cell.rooms, cell.p_move, cell.p_fp
                    ));
                },
            )?;
            bar.finish_and_clear();
            writeln!(out, "{}", tasks_table(&rows))?;
            if let Some(dir) = dir {
                wasn::workload::report::write(dir, &grid, &rows)?;
                writeln!(out, "wrote {}", dir.display())?;
            }
        }
        BenchCommand::Load { rooms } => {
            let dir = tempfile_dir()?;
            let row = bench::load_row(&dir, *rooms)?;
            let _ = std::fs::remove_dir_all(&dir);
            let mut t = table(&[
                "quads",
                "wasn load s",
                "oxigraph bulk s",
                "throughput ratio",
                "peak RSS MiB",
            ]);
            t.add_row([
                row.quads.to_string(),
                format!("{:.2}", row.wasn_s),
                format!("{:.2}", row.oxigraph_s),
                format!("{:.2}", row.ratio),
                bench::peak_rss_mib().map_or_else(|| "-".into(), |m| format!("{m:.0}")),
            ]);
            writeln!(out, "{t}")?;
        }
    }
    Ok(true)
}

fn import_map(
    file: &std::path::Path,
    mapping: Option<&std::path::Path>,
) -> Result<(
    Vec<oxigraph::model::Quad>,
    wasn::rdf_io::import_map::MapReport,
)> {
    use wasn::rdf_io::import_map::{import_map, read_mapping_file, read_source};
    let source = read_source(file)?;
    let mapping = read_mapping_file(mapping)?;
    Ok(import_map(&source, &mapping)?)
}

fn tempfile_dir() -> Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!(
        "wasn-bench-{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    ));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

fn load(
    store: &Store,
    files: &[PathBuf],
    format: Option<InputFormat>,
    profile: wasn::rdf_io::profile::Profile,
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
            None if profile != wasn::rdf_io::profile::Profile::Rdf12 => {
                wasn::rdf_io::profile::format(profile)
            }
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
    let report = store.load_with(sources, |q| wasn::rdf_io::profile::import(q, profile))?;
    writeln!(
        out,
        "loaded {} file(s): {} triples parsed, {} new quads, {} weighted edges",
        files.len(),
        report.quads,
        report.after - report.before,
        report.weighted_edges
    )?;
    if !report.individuals_per_class.is_empty() {
        let mut table = comfy_table::Table::new();
        table.load_preset(comfy_table::presets::UTF8_BORDERS_ONLY);
        table.set_header(["class", "individuals"]);
        for (class, n) in &report.individuals_per_class {
            table.add_row([compact(class), n.to_string()]);
        }
        writeln!(out, "{table}")?;
    }
    Ok(true)
}

fn print_stats(stats: &wasn::store::Stats, out: &mut dyn Write) -> Result<()> {
    writeln!(out, "{} quads in the store", stats.quads)?;
    let mut classes = comfy_table::Table::new();
    classes.load_preset(comfy_table::presets::UTF8_BORDERS_ONLY);
    classes.set_header(["class", "individuals"]);
    for (c, n) in &stats.classes {
        classes.add_row([compact(c), n.to_string()]);
    }
    writeln!(out, "{classes}")?;
    let mut preds = comfy_table::Table::new();
    preds.load_preset(comfy_table::presets::UTF8_BORDERS_ONLY);
    preds.set_header(["predicate", "edges", "weighted", "mean weight"]);
    for (p, n, w, mean) in &stats.predicates {
        preds.add_row([
            compact(p),
            n.to_string(),
            w.to_string(),
            mean.map_or_else(|| "-".into(), |m| format!("{m:.3}")),
        ]);
    }
    writeln!(out, "{preds}")?;
    let mut hist = comfy_table::Table::new();
    hist.load_preset(comfy_table::presets::UTF8_BORDERS_ONLY);
    hist.set_header(["weight", "edges"]);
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
            let mut s = RdfSerializer::from_format(RdfFormat::Turtle)
                .with_prefix("omrkf", wasn::vocab::omrkf::NAMESPACE)?
                .with_prefix("wasn", wasn::vocab::wasn::NAMESPACE)?
                .for_writer(&mut *out);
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
                    let mut table = comfy_table::Table::new();
                    table.load_preset(comfy_table::presets::UTF8_BORDERS_ONLY);
                    table.set_header(variables.iter().map(|v| v.as_str().to_owned()));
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

/// The table of `wasn bench tasks`.
fn tasks_table(rows: &[wasn::workload::tasks::Summary]) -> comfy_table::Table {
    let mut t = comfy_table::Table::new();
    t.load_preset(comfy_table::presets::UTF8_BORDERS_ONLY);
    t.set_header([
        "rooms",
        "p_move",
        "p_fp",
        "agent",
        "success",
        "95% CI",
        "cost",
        "cost/oracle",
        "epistemic",
        "FP failures",
        "p50 ms",
        "p99 ms",
    ]);
    for r in rows {
        t.add_row([
            r.cell.rooms.to_string(),
            format!("{:.1}", r.cell.p_move),
            format!("{:.1}", r.cell.p_fp),
            r.agent.to_owned(),
            format!("{:.2}", r.success),
            format!("[{:.2}, {:.2}]", r.success_low, r.success_high),
            format!("{:.1}", r.cost),
            format!("{:.2}", r.cost_ratio),
            format!("{:.1}", r.epistemic),
            r.fp_failures.to_string(),
            format!("{:.2}", r.latency_p50_ms),
            format!("{:.2}", r.latency_p99_ms),
        ]);
    }
    t
}
