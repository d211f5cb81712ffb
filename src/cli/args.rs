//! The command line's flags, parsed by clap into plain data; the library's
//! types stay free of clap (the mirror enums here map onto them).

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use oxigraph::io::RdfFormat;
use std::path::PathBuf;
use wasn::rdf_io::profile::Profile;
use wasn::store::{ExportFormat, Store};

mod values;
pub use values::{ExplainFormat, MergeArg, ResultFormat};
use values::{agent_name, perception_name};

/// Weighted action-coupled semantic networks: a robot knowledge base in RDF
/// 1.2 that recommends the next action when the knowledge is wrong.
#[derive(Debug, Parser)]
#[command(name = "wasn", version, about, propagate_version = true)]
pub struct Cli {
    /// The store directory (RocksDB), or a SPARQL server's URL
    /// (`http://HOST:PORT/`, its `query` and `update` endpoints). Defaults to
    /// $XDG_DATA_HOME/wasn/default.
    #[arg(long, global = true, env = "WASN_STORE", value_name = "DIR|URL")]
    pub store: Option<PathBuf>,
    /// Use a throw-away in-memory store instead of a directory.
    #[arg(long, global = true, conflicts_with = "store")]
    pub memory: bool,
    /// A fleet sharing one wASN: the remote store's flags.
    #[command(flatten)]
    pub remote: super::fleet_args::RemoteArgs,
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
        #[arg(long, value_enum, default_value_t = ProfileArg::Rdf12)]
        profile: ProfileArg,
        /// A weight on a triple the store already weighs (a KB merged from
        /// two robots' exports): add a second reifier (default), or keep
        /// the max, the mean, or the loaded weight on the stored reifier.
        #[arg(long, value_enum, default_value_t = MergeArg::Add)]
        merge: MergeArg,
        // The compaction after the load.
        /// Skip the compaction after the load (`Store::optimize`): the load
        /// ends sooner, and the first queries after it are slower until
        /// RocksDB has merged the loaded files in the background.
        #[arg(long)]
        no_settle: bool,
    },
    /// Run a SPARQL 1.2 query (text, or @FILE).
    Query {
        /// The query, or @FILE to read it from a file.
        query: String,
        /// Output format of SELECT and ASK results.
        #[arg(long, value_enum, default_value_t = ResultFormat::Table)]
        format: ResultFormat,
        /// Query the union of all graphs (episode graphs included); refused
        /// with a query that names its own dataset (FROM, FROM NAMED).
        #[arg(long)]
        union: bool,
        /// Cancel the query after this many seconds (exit 2).
        #[arg(long, value_name = "SECONDS", value_parser = clap::value_parser!(u64).range(1..))]
        timeout: Option<u64>,
        /// Ask the `wasn serve` at this URL instead of opening the store
        /// (the server's --timeout applies).
        #[arg(long, value_name = "URL", conflicts_with = "timeout")]
        server: Option<String>,
    },
    /// Run a SPARQL 1.2 update (text, or @FILE) atomically.
    Update {
        /// The update, or @FILE.
        update: String,
        /// Cancel the update after this many seconds and roll it back
        /// (exit 2).
        #[arg(long, value_name = "SECONDS", value_parser = clap::value_parser!(u64).range(1..))]
        timeout: Option<u64>,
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
        #[arg(long, value_enum, default_value_t = ProfileArg::Rdf12)]
        profile: ProfileArg,
        /// Write Turtle the way a person authors it, weights as annotations
        /// (`ex:a omrkf:on ex:b {| wasn:weight 0.7 |} .`); holds the whole
        /// knowledge base in memory. Turtle and the rdf12 profile only.
        #[arg(long)]
        pretty: bool,
        /// Export from the `wasn serve` at this URL instead of opening the
        /// store (rdf12 syntaxes only).
        #[arg(long, value_name = "URL", conflicts_with_all = ["profile", "pretty"])]
        server: Option<String>,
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
    /// Import a published semantic map (KnowRob 1 or 2 / SOMA OWL, RDF/XML
    /// or Turtle, or any ontology a mapping file describes) as an OMRKF
    /// wASN; loads it unless -o is given. An import that maps nothing or
    /// skips more than half of the map's individuals writes nothing and
    /// exits 1, listing what it skipped.
    ImportMap {
        /// The map.
        file: PathBuf,
        /// The mapping (default: the bundled one whose namespaces the map
        /// uses, ontology/knowrob-mapping.ttl or ontology/soma-mapping.ttl).
        #[arg(long)]
        mapping: Option<PathBuf>,
        /// Write the Turtle here instead of loading it.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Write (or load) a partial import anyway.
        #[arg(long)]
        allow_partial: bool,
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
    /// The recorded episodes: list them, show one, prune ended ones, abandon an active one.
    Episodes {
        /// What to do.
        #[command(subcommand)]
        what: EpisodesCommand,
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
    // --- `wasn explain` ---
    /// Draw an episode's Board of Processing at every step: step-NNN.svg and
    /// one self-contained index.html (or step-NNN.dot). Writes nothing to
    /// the store: a stored episode is replayed from its request log.
    Explain {
        /// A recorded episode (finished or running) of the store.
        #[arg(long, value_name = "IRI", required_unless_present = "replay")]
        episode: Option<String>,
        /// A script of request lines, as for `wasn replay`.
        #[arg(long, value_name = "FILE", conflicts_with = "episode")]
        replay: Option<PathBuf>,
        /// Load these files into a throw-away in-memory store first (with
        /// --replay); without them the script runs on the store's KB.
        #[arg(long, requires = "replay")]
        load: Vec<PathBuf>,
        /// Where to write the files.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// SVG and the page, or DOT for one's own tools.
        #[arg(long, value_enum, default_value_t = ExplainFormat::Svg)]
        format: ExplainFormat,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// Serve robots (sessions) and SPARQL clients over HTTP: one process
    /// owns the store.
    Serve(ServeArgs),
}

/// The subcommands of `wasn episodes`.
#[derive(Debug, Subcommand)]
pub enum EpisodesCommand {
    /// Every episode, newest first: status, goal, started and updated time.
    List {
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// One episode: its header, its requests and its recommendations.
    Show {
        /// The episode IRI.
        iri: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Remove the graphs of ended episodes, in one transaction: those
    /// matching every criterion given. The knowledge base keeps what they
    /// taught (its weights and sightings name them as provenance).
    #[command(group(clap::ArgGroup::new("which").required(true).multiple(true).args(["before", "keep"])))]
    Prune {
        /// Episodes started before this xsd:dateTime (or xsd:date).
        #[arg(long)]
        before: Option<String>,
        /// Keep the newest this many ended episodes.
        #[arg(long)]
        keep: Option<usize>,
        /// List what would be removed, and remove nothing.
        #[arg(long)]
        dry_run: bool,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// End an active episode without an outcome, so no session resumes it.
    Abandon {
        /// The episode IRI.
        iri: String,
        /// Why (recorded as wasn:reason).
        #[arg(long, default_value = "abandoned by hand")]
        reason: String,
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
        /// Also write each graph's edge lists here (given and best order,
        /// the binary form benches/scipy_csr.py reads).
        #[arg(long)]
        edge_lists: Option<PathBuf>,
        /// Run benches/scipy_csr.py (python3 with numpy and scipy) on the
        /// edge lists just written, in the same run, and print its times.
        #[arg(long)]
        peer_scipy: bool,
        /// The sliced pass's sorting window, in rows.
        #[arg(long, default_value_t = 256)]
        sigma: usize,
        /// The graphs: random, world.
        #[arg(long, value_delimiter = ',', default_value = "random,world")]
        graphs: Vec<String>,
    },
    /// The deliberation's chain as the engine computes it, against its two
    /// petgraph parts (copy into petgraph's CSR, Dijkstra).
    Chain {
        /// Edge counts.
        #[arg(long, value_delimiter = ',', default_value = "100000,1000000")]
        edges: Vec<usize>,
        /// Repetitions (the median is reported).
        #[arg(long, default_value_t = 5)]
        runs: usize,
    },
    /// Improvisation cycles on on-disk stores of growing size.
    Cycle {
        /// World sizes in rooms (about 130 quads per room).
        #[arg(long, value_delimiter = ',', default_value = "80,800,8000")]
        rooms: Vec<usize>,
        /// Episodes per size.
        #[arg(long, default_value_t = 30)]
        episodes: usize,
        /// Also run the baselines (the first goal over a snapshot of the
        /// whole wASN, the cycles without reading ahead) on a second store,
        /// for stores of at most this many quads.
        #[arg(long, default_value_t = 2_000_000)]
        baselines_up_to: usize,
        /// Leave each store as `wasn load --no-settle` does (no compaction
        /// after the load).
        #[arg(long)]
        no_settle: bool,
        /// How the simulated recogniser reports: `identity` or
        /// `detections` (classes with scores; the classes are loaded too).
        #[arg(long, default_value = "identity", value_parser = perception_name)]
        perception: wasn::workload::detector::Perception,
        /// With detections: fill each frame to this many, with the other
        /// things in the robot's room and then hallucinations (0: frames as
        /// the robot sees them).
        #[arg(long, default_value_t = 0)]
        frame: usize,
    },
    /// Task success of seven agents in the household simulator: independent
    /// episodes and a persistent household (docs/benchmarks.md).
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
        /// Episodes per independent cell (overrides the grid's).
        #[arg(long)]
        episodes: Option<usize>,
        /// Episodes of the persistent household (default 200).
        #[arg(long)]
        household_episodes: Option<usize>,
        /// Write every episode of every cell here as JSON, with the hidden
        /// truth in a separate file per episode (for benches/pomdp_search.py).
        #[arg(long, value_name = "DIR")]
        export_worlds: Option<PathBuf>,
        /// Add the summary rows of an outside agent (benches/pomdp_search.py
        /// --summary) to the table, the files and the plots.
        #[arg(long, value_name = "CSV")]
        peer: Vec<PathBuf>,
        /// Only these agents (table names, comma-separated); the oracle,
        /// the cost reference, always runs.
        #[arg(long, value_delimiter = ',', value_parser = agent_name)]
        agents: Vec<wasn::workload::agents::AgentKind>,
        /// Only the persistent household, not the independent cells.
        #[arg(long)]
        household_only: bool,
        /// How the simulated recogniser reports to the engine agents:
        /// `identity` (individuals' IRIs) or `detections` (classes with
        /// scores, and features).
        #[arg(long, default_value = "identity", value_parser = perception_name)]
        perception: wasn::workload::detector::Perception,
        // --- `wasn explain` ---
        /// Instead of the table: draw episode N (0-based) of the default
        /// engine agent step by step, as `wasn explain` does.
        #[arg(long, value_name = "N")]
        trace_episode: Option<usize>,
        /// The cell of the traced episode, by its label (default: the
        /// grid's first cell).
        #[arg(long, value_name = "LABEL", requires = "trace_episode")]
        trace_cell: Option<String>,
        /// Where the traced episode's page goes (default: trace-episode-N).
        #[arg(long, value_name = "DIR", requires = "trace_episode")]
        trace_out: Option<PathBuf>,
    },
    /// `wasn load` against oxigraph's bulk loader on the same file, each
    /// in its own process: time, peak RSS, throughput ratio.
    Load {
        /// World sizes in rooms (7700 rooms ≈ 1e6 quads, 80000 ≈ 1e7).
        #[arg(long, value_delimiter = ',', default_value = "7700")]
        rooms: Vec<usize>,
        /// Runs of each load (the median is reported).
        #[arg(long, default_value_t = 1)]
        runs: usize,
    },
    /// One baseline of `bench load` (started by it).
    #[command(hide = true)]
    LoadAlone {
        /// `oxigraph` (its bulk loader) or `parse` (the parser alone).
        #[arg(long)]
        what: String,
        /// The Turtle file.
        #[arg(long)]
        file: PathBuf,
        /// The fresh store directory.
        #[arg(long)]
        into: PathBuf,
    },
    /// Robots over loopback against `wasn serve`, and in-process on the
    /// same store: per-cycle p50/p99, cycles/s, errors.
    Serve {
        /// Client counts.
        #[arg(long, value_delimiter = ',', default_value = "1,4,16")]
        clients: Vec<usize>,
        /// Seconds per client count and mode.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// World size in rooms.
        #[arg(long, default_value_t = 80)]
        rooms: usize,
        /// Observations per episode.
        #[arg(long, default_value_t = 8)]
        steps: usize,
    },
    /// Robots as separate processes sharing one wASN on a SPARQL server,
    /// against one robot on the embedded store (docs/performance.md).
    Fleet(super::fleet_args::FleetArgs),
    /// One robot of `bench fleet` (started by it).
    #[command(hide = true)]
    FleetRobot(super::fleet_args::FleetRobotArgs),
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
    /// The recommendation policy: robot (default: feasible actions only,
    /// verified sightings) or paper (the published method).
    #[arg(long, value_enum)]
    pub policy: Option<PolicyArg>,
    /// A prefix requests may use, as NAME=IRI (repeatable).
    #[arg(long = "prefix", value_name = "NAME=IRI")]
    pub prefixes: Vec<String>,
    /// Seconds each of the engine's own queries may take before the request
    /// fails with "query cancelled" (no request hangs the robot); 0
    /// sets no limit.
    #[arg(long, value_name = "SECONDS", default_value_t = 30)]
    pub query_timeout: u64,
    /// Answer first: the request's write into the episode graph and the
    /// check for other robots' learning wait until the answer is out,
    /// while the robot acts. A crash in between loses that request from
    /// the log (docs/algorithm.md, "Answer first").
    #[arg(long)]
    pub answer_first: bool,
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
        if self.answer_first {
            config.answer_first = true;
        }
        if let Some(p) = self.policy {
            config.policy = match p {
                PolicyArg::Robot => wasn::engine::Policy::Robot,
                PolicyArg::Paper => wasn::engine::Policy::Paper,
            };
        }
        Ok(config)
    }

    pub(crate) fn session<'s>(
        &self,
        store: &'s Store,
        persist: bool,
    ) -> Result<wasn::session::Session<'s>> {
        let limit =
            (self.query_timeout > 0).then(|| std::time::Duration::from_secs(self.query_timeout));
        store.set_query_limit(limit);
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

/// Weight profiles: the flag's face of [`Profile`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ProfileArg {
    /// RDF 1.2 reifiers and annotations (Turtle 1.2).
    Rdf12,
    /// RDF-star quoted triples (Turtle-star).
    RdfStar,
    /// OWL 2 axiom annotations (Turtle).
    Owl,
    /// RDF 1.1 statement reification (Turtle).
    Reification,
    /// JSON-LD with reified statements.
    Jsonld,
    /// JSON-LD with OWL axiom annotations.
    JsonldOwl,
}

impl From<ProfileArg> for Profile {
    fn from(p: ProfileArg) -> Self {
        match p {
            ProfileArg::Rdf12 => Self::Rdf12,
            ProfileArg::RdfStar => Self::RdfStar,
            ProfileArg::Owl => Self::Owl,
            ProfileArg::Reification => Self::Reification,
            ProfileArg::Jsonld => Self::Jsonld,
            ProfileArg::JsonldOwl => Self::JsonldOwl,
        }
    }
}

/// Recommendation policies: the flag's face of `wasn::engine::Policy`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PolicyArg {
    /// What a robot can carry out (the default).
    Robot,
    /// The paper's method as published.
    Paper,
}

/// The flags of `wasn serve`.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// The address to listen on (loopback unless told otherwise).
    #[arg(long, default_value = "127.0.0.1:7878")]
    pub bind: std::net::SocketAddr,
    /// A file holding the bearer token writes need (mode 600). Without
    /// one, SPARQL update and POST /store are refused.
    #[arg(long, value_name = "FILE")]
    pub token_file: Option<PathBuf>,
    /// Refuse every write: sessions, updates and loads.
    #[arg(long)]
    pub read_only: bool,
    /// Seconds a query or update may run before it is cancelled.
    #[arg(long, default_value_t = 30)]
    pub timeout: u64,
    /// The largest body POST /store takes, in MiB.
    #[arg(long, default_value_t = 64)]
    pub load_limit: usize,
    /// The most results one query may return, in MiB.
    #[arg(long, default_value_t = 256)]
    pub result_limit: usize,
    /// Active sessions one client address may hold.
    #[arg(long, default_value_t = 32)]
    pub sessions_per_client: usize,
    /// Seconds a client has to send a request's headers (an idle
    /// keep-alive connection is closed after as long).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..))]
    pub header_timeout: u64,
    #[command(flatten)]
    pub engine: EngineArgs,
}
