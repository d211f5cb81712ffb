//! The flags of a fleet sharing one wASN: the remote store's
//! (global), and `wasn bench fleet`'s.

use std::path::PathBuf;
use wasn::store::{Post, StoreProfile};

/// Where the remote store is and how it behaves (with `--store URL`).
#[derive(Debug, clap::Args)]
pub struct RemoteArgs {
    /// A SPARQL 1.1 query endpoint holding the knowledge base (with
    /// --sparql-update), instead of --store.
    #[arg(long, global = true, env = "WASN_SPARQL_QUERY", value_name = "URL", requires = "sparql_update", conflicts_with_all = ["store", "memory"])]
    pub sparql_query: Option<String>,
    /// The SPARQL 1.1 update endpoint that goes with --sparql-query.
    #[arg(
        long,
        global = true,
        env = "WASN_SPARQL_UPDATE",
        value_name = "URL",
        requires = "sparql_query"
    )]
    pub sparql_update: Option<String>,
    /// This robot's id: its episodes are named after it and the relations
    /// it infers carry wasn:observedBy (letters, digits, '.', '_', '-').
    #[arg(long, global = true, env = "WASN_ROBOT", value_name = "ID")]
    pub robot: Option<String>,
    /// Where writes a remote store could not send are kept and re-sent from
    /// at the next start. Defaults to $XDG_DATA_HOME/wasn/spool/ROBOT.
    #[arg(long, global = true, env = "WASN_SPOOL", value_name = "DIR")]
    pub spool: Option<PathBuf>,
    /// The longest one request to a remote store may take, in seconds.
    #[arg(
        long,
        global = true,
        env = "WASN_REMOTE_TIMEOUT",
        default_value_t = 30.0,
        value_name = "SECONDS"
    )]
    pub remote_timeout: f64,
    /// How the server holds the weights: rdf12 (RDF 1.2 reifiers, the
    /// default) or reification (rdf:Statement with rdf:subject/predicate/
    /// object, plain SPARQL 1.1, for servers without triple terms). One
    /// server, one profile.
    #[arg(
        long,
        global = true,
        env = "WASN_STORE_PROFILE",
        value_enum,
        value_delimiter = ',',
        default_value = "rdf12",
        value_name = "PROFILE"
    )]
    pub store_profile: Vec<StoreProfileArg>,
    /// How queries and updates go to the server: form (URL-encoded
    /// `query=`/`update=` bodies, which every SPARQL server accepts; the
    /// default) or direct (`application/sparql-query` and
    /// `application/sparql-update` bodies).
    #[arg(
        long,
        global = true,
        env = "WASN_SPARQL_POST",
        value_enum,
        default_value = "form",
        value_name = "HOW"
    )]
    pub sparql_post: PostArg,
}

/// The flag's face of [`Post`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PostArg {
    /// URL-encoded forms.
    Form,
    /// The operation as the body.
    Direct,
}

impl From<PostArg> for Post {
    fn from(p: PostArg) -> Self {
        match p {
            PostArg::Form => Self::Form,
            PostArg::Direct => Self::Direct,
        }
    }
}

/// The flag's face of [`StoreProfile`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
pub enum StoreProfileArg {
    /// RDF 1.2 reifiers and triple terms.
    Rdf12,
    /// RDF 1.1 reification, plain SPARQL 1.1.
    Reification,
}

impl From<StoreProfileArg> for StoreProfile {
    fn from(p: StoreProfileArg) -> Self {
        match p {
            StoreProfileArg::Rdf12 => Self::Rdf12,
            StoreProfileArg::Reification => Self::Reification,
        }
    }
}

impl StoreProfileArg {
    /// The flag's name for it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rdf12 => "rdf12",
            Self::Reification => "reification",
        }
    }
}

impl RemoteArgs {
    /// The one store profile of a command (bench fleet runs each of a list).
    ///
    /// # Errors
    /// More than one given.
    pub fn profile(&self) -> anyhow::Result<StoreProfile> {
        match self.store_profile.as_slice() {
            [] => Ok(StoreProfile::Rdf12),
            [one] => Ok((*one).into()),
            _ => anyhow::bail!("--store-profile takes one profile here (bench fleet takes a list)"),
        }
    }
}

/// `wasn bench fleet`.
#[derive(Debug, Clone, clap::Args)]
pub struct FleetArgs {
    /// Fleet sizes to run, one after the other.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4")]
    pub robots: Vec<usize>,
    /// The server (`http://HOST:PORT/`); without it `oxigraph serve`
    /// is started on a free 127.0.0.1 port with a temporary directory.
    #[arg(long, value_name = "URL")]
    pub server: Option<String>,
    /// How long each robot runs, seconds.
    #[arg(long, default_value_t = 20.0)]
    pub seconds: f64,
    /// World size in rooms.
    #[arg(long, default_value_t = 8)]
    pub rooms: usize,
    /// Seed of the world and the episodes.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The probability that people move each object before an episode
    /// (the headline household of `wasn bench tasks` has 0.1).
    #[arg(long, default_value_t = 0.3, value_parser = probability)]
    pub p_move: f64,
    /// Milliseconds each robot takes to carry out an answer (moving,
    /// looking) before its next request; 0 sends them back to back, which
    /// measures the server saturated rather than a robot's wait.
    #[arg(long, default_value_t = 0.0, value_parser = milliseconds)]
    pub act_ms: f64,
    /// Each robot answers first: the step's write into the episode graph
    /// and the sharing check wait for the time it acts (see `wasn session
    /// --answer-first`).
    #[arg(long)]
    pub answer_first: bool,
    /// For the benefit of sharing: rounds of robot processes (a robot
    /// sees the others' learning from its next process on); 0 skips it.
    #[arg(long, default_value_t = 4)]
    pub rounds: usize,
    /// Episodes per robot and round.
    #[arg(long, default_value_t = 10)]
    pub round_episodes: usize,
    /// The store profiles to run side by side (the global flag's list).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "rdf12",
        value_name = "PROFILE"
    )]
    pub store_profile: Vec<StoreProfileArg>,
}

/// One robot of `wasn bench fleet`.
#[derive(Debug, Clone, clap::Args)]
pub struct FleetRobotArgs {
    /// The server.
    #[arg(long)]
    pub server: String,
    /// The robot's number.
    #[arg(long)]
    pub index: u64,
    /// The run's settings, as JSON.
    #[arg(long)]
    pub params: String,
    /// Where its spool is.
    #[arg(long)]
    pub spool: PathBuf,
    /// Learn alone: on an embedded store in this directory, not the server.
    #[arg(long)]
    pub alone: Option<PathBuf>,
    /// Where its run is written, as JSON.
    #[arg(long)]
    pub out: PathBuf,
    /// How the server holds the weights.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "rdf12")]
    pub store_profile: Vec<StoreProfileArg>,
}

/// A probability, in [0, 1].
fn probability(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(p) if (0.0..=1.0).contains(&p) => Ok(p),
        _ => Err(format!("{s:?} is no probability (a number from 0 to 1)")),
    }
}

/// A finite, non-negative number of milliseconds (at most a day).
fn milliseconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(ms) if (0.0..=86_400_000.0).contains(&ms) => Ok(ms),
        _ => Err(format!("{s:?} is no time in milliseconds (0 to 86400000)")),
    }
}
