//! What the tests against a SPARQL server share (`tests/remote.rs`,
//! `tests/remote_reification.rs`): the server on an ephemeral 127.0.0.1
//! port with a temporary directory, killed on drop, and the readings of
//! what it holds.
// Each test crate uses part of it.
#![allow(dead_code)]

use oxigraph::model::{NamedNode, Term, Triple};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};
use wasn::store::{Endpoint, RemoteOptions, Store};

pub type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

/// The `oxigraph` binary (`wasn::workload::tools::oxigraph`).
pub fn oxigraph_bin() -> PathBuf {
    wasn::workload::tools::oxigraph()
}

/// Which SPARQL server a test runs against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `oxigraph serve` (RDF 1.2), the reference.
    Oxigraph,
    /// Debian's Virtuoso 7.2 (`virtuoso-t`), SPARQL 1.1 only.
    Virtuoso,
}

/// A running SPARQL server on 127.0.0.1 with a temporary directory of its
/// own, killed on drop.
pub struct Server {
    kind: Kind,
    child: Option<Child>,
    location: PathBuf,
    port: u16,
    /// Virtuoso's SQL port (`isql-vt`).
    sql_port: u16,
    _dir: tempfile::TempDir,
}

fn free_port() -> Result<u16> {
    Ok(TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}

impl Server {
    /// `oxigraph serve`.
    pub fn start() -> Result<Self> {
        Self::of(Kind::Oxigraph)
    }

    /// Virtuoso, its own database, ini and ports, updates granted to the
    /// SPARQL endpoint's user.
    pub fn virtuoso() -> Result<Self> {
        Self::of(Kind::Virtuoso)
    }

    pub fn of(kind: Kind) -> Result<Self> {
        let dir = tempfile::tempdir()?;
        let port = free_port()?;
        let mut sql_port = free_port()?;
        while sql_port == port {
            sql_port = free_port()?;
        }
        let mut server = Self {
            kind,
            child: None,
            location: dir.path().join("db"),
            port,
            sql_port,
            _dir: dir,
        };
        server.spawn()?;
        Ok(server)
    }

    pub fn kind(&self) -> Kind {
        self.kind
    }

    pub fn spawn(&mut self) -> Result {
        if self.kind == Kind::Virtuoso {
            return self.spawn_virtuoso();
        }
        let child = std::process::Command::new(oxigraph_bin())
            .arg("serve")
            .arg("--location")
            .arg(&self.location)
            .arg("--bind")
            .arg(format!("127.0.0.1:{}", self.port))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| {
                format!(
                    "cannot start `oxigraph serve` ({e}): run `bash scripts/setup-tests.sh`, which installs it"
                )
            })?;
        self.child = Some(child);
        let deadline = Instant::now() + Duration::from_secs(30);
        while TcpStream::connect(("127.0.0.1", self.port)).is_err() {
            if Instant::now() > deadline {
                return Err("oxigraph serve did not listen within 30 s".into());
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        Ok(())
    }

    /// SIGKILL, as a crashed or unplugged server.
    pub fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    pub fn url(&self) -> String {
        match self.kind {
            Kind::Oxigraph => format!("http://127.0.0.1:{}/", self.port),
            // Virtuoso answers queries and updates at /sparql and below.
            Kind::Virtuoso => format!("http://127.0.0.1:{}/sparql/", self.port),
        }
    }

    fn spawn_virtuoso(&mut self) -> Result {
        std::fs::create_dir_all(&self.location)?;
        let db = self.location.display().to_string();
        let ini = self.location.join("virtuoso.ini");
        std::fs::write(
            &ini,
            format!(
                "[Database]\nDatabaseFile = {db}/virtuoso.db\nErrorLogFile = {db}/virtuoso.log\n\
                 LockFile = {db}/virtuoso.lck\nTransactionFile = {db}/virtuoso.trx\n\
                 xa_persistent_file = {db}/virtuoso.pxa\nFileExtend = 200\nStriping = 0\n\
                 TempStorage = TempDatabase\n[TempDatabase]\nDatabaseFile = {db}/virtuoso-temp.db\n\
                 TransactionFile = {db}/virtuoso-temp.trx\n[Parameters]\n\
                 ServerPort = 127.0.0.1:{sql}\nDisableUnixSocket = 1\nCheckpointInterval = 60\n\
                 DirsAllowed = {db}\nNumberOfBuffers = 10000\nMaxDirtyBuffers = 6000\n\
                 [HTTPServer]\nServerPort = 127.0.0.1:{http}\nServerThreads = 10\n\
                 MaxKeepAlives = 10\nKeepAliveTimeout = 10\nEnabledDavVSP = 0\n\
                 [SPARQL]\nResultSetMaxRows = 100000\nMaxQueryExecutionTime = 60\n",
                sql = self.sql_port,
                http = self.port,
            ),
        )?;
        let child = std::process::Command::new("virtuoso-t")
            .arg("+foreground")
            .arg("+configfile")
            .arg(&ini)
            .current_dir(&self.location)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| {
                format!(
                    "cannot start Virtuoso's `virtuoso-t` ({e}): run `bash scripts/setup-tests.sh`, which installs virtuoso-opensource"
                )
            })?;
        self.child = Some(child);
        // The grant answers once the server is up.
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let grant = std::process::Command::new("isql-vt")
                .arg(self.sql_port.to_string())
                .args(["dba", "dba", "exec=GRANT SPARQL_UPDATE TO \"SPARQL\";"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status()?;
            if grant.success() && TcpStream::connect(("127.0.0.1", self.port)).is_ok() {
                return Ok(());
            }
            if Instant::now() > deadline {
                return Err("Virtuoso did not answer within 60 s".into());
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// A store on the server with [`fast`] options.
    pub fn connect(&self) -> Result<Store> {
        self.connect_with(&fast())
    }

    /// A store on the server with `options`.
    pub fn connect_with(&self, options: &RemoteOptions) -> Result<Store> {
        Ok(Store::connect(Endpoint::server(&self.url()), options)?)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.kill();
    }
}

/// Retries short enough for a test of a dead server.
pub fn fast() -> RemoteOptions {
    RemoteOptions {
        read_attempts: 2,
        backoff: Duration::from_millis(50),
        timeout: Duration::from_secs(10),
        ..RemoteOptions::default()
    }
}

pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

pub fn milk() -> PathBuf {
    root().join("examples/milk/kb.ttl")
}

pub fn stdout(c: &mut assert_cmd::Command) -> Result<String> {
    let out = c.output()?;
    assert!(
        out.status.success(),
        "{c:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(String::from_utf8(out.stdout)?)
}

/// The weight lines of an N-Quads export, blank labels dropped and the
/// episode stamps (time, episode IRI) left out: what learning changed.
pub fn weights(nquads: &str) -> Vec<String> {
    let mut lines: Vec<String> = nquads
        .lines()
        .filter(|l| l.contains("https://w3id.org/wasn#weight") && !l.contains("urn:wasn:episode"))
        .map(|l| {
            l.split_whitespace()
                .filter(|t| !t.starts_with("_:"))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    lines.sort();
    lines
}

/// Whether two [`weights`] lists hold the same weights, each within
/// 1e-12: Virtuoso writes a double with 15 significant digits
/// (`0.8200000000000001` comes back as `0.82`).
pub fn assert_same_weights(a: &[String], b: &[String]) {
    let value = |l: &String| -> f64 {
        l.split('"')
            .nth(1)
            .and_then(|v| v.parse().ok())
            .unwrap_or(f64::NAN)
    };
    assert_eq!(a.len(), b.len(), "{a:?}\nagainst {b:?}");
    let mut x: Vec<f64> = a.iter().map(value).collect();
    let mut y: Vec<f64> = b.iter().map(value).collect();
    x.sort_by(f64::total_cmp);
    y.sort_by(f64::total_cmp);
    for (v, w) in x.iter().zip(&y) {
        assert!(
            (v - w).abs() <= 1e-12,
            "{v} against {w}: {a:?}\nagainst {b:?}"
        );
    }
}

/// Whether two JSON documents are the same but for numbers within 1e-12
/// of each other (Virtuoso's 15 significant digits).
pub fn assert_same_json(a: &str, b: &str) -> Result {
    fn same(a: &serde_json::Value, b: &serde_json::Value) -> bool {
        use serde_json::Value as V;
        match (a, b) {
            (V::Number(x), V::Number(y)) => {
                let (x, y) = (
                    x.as_f64().unwrap_or(f64::NAN),
                    y.as_f64().unwrap_or(f64::NAN),
                );
                (x - y).abs() <= 1e-12
            }
            (V::Array(x), V::Array(y)) => {
                x.len() == y.len() && x.iter().zip(y).all(|(x, y)| same(x, y))
            }
            (V::Object(x), V::Object(y)) => {
                x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w)))
            }
            _ => a == b,
        }
    }
    let (x, y): (serde_json::Value, serde_json::Value) =
        (serde_json::from_str(a)?, serde_json::from_str(b)?);
    assert!(same(&x, &y), "{a}\nagainst {b}");
    Ok(())
}

pub fn iri(local: &str) -> NamedNode {
    NamedNode::new_unchecked(["http://example.org/home#", local].concat())
}

/// The weight of `triple` on `store` (its strongest reifier).
pub fn weight_of(store: &Store, triple: &Triple) -> Result<f64> {
    let reifiers = store.reifiers(triple)?;
    let weights: Vec<f64> = reifiers
        .iter()
        .filter_map(|(_, w)| match w {
            Some(Term::Literal(l)) => l.value().parse().ok(),
            _ => None,
        })
        .collect();
    assert_eq!(weights.len(), 1, "{reifiers:?}");
    Ok(weights[0])
}

/// The same eq. (12) step (t, A and η fixed) on the milk KB's
/// `Milk_1 right Cocoball_1`, taken by concurrent learners: the order of
/// the updates does not matter, only that none is lost.
pub struct Increments {
    pub kb: String,
    pub edge: Triple,
    pub change: wasn::store::Learning,
    pub episode: NamedNode,
}

impl Increments {
    pub fn milk() -> Result<Self> {
        let edge = Triple::new(
            iri("Milk_1"),
            NamedNode::new_unchecked("https://w3id.org/wasn/omrkf#right"),
            iri("Cocoball_1"),
        );
        Ok(Self {
            kb: std::fs::read_to_string(milk())?,
            change: wasn::store::Learning {
                triple: edge.clone(),
                target: 1.0,
                activation: 1.0,
                eta: 0.01,
                expected: None,
            },
            edge,
            episode: NamedNode::new_unchecked("urn:wasn:episode:test:1"),
        })
    }

    /// `n` steps on `store`, one transaction each.
    pub fn learn(
        &self,
        store: &Store,
        n: usize,
    ) -> std::result::Result<(), wasn::store::StoreError> {
        for _ in 0..n {
            store.learn(
                std::slice::from_ref(&self.change),
                "2026-01-01T00:00:00Z",
                &self.episode,
            )?;
        }
        Ok(())
    }

    /// The weight `n` steps give on an embedded store (the serial replay).
    pub fn replayed(&self, n: usize) -> Result<f64> {
        let serial = Store::in_memory()?;
        serial.load_turtle("kb.ttl", &self.kb)?;
        self.learn(&serial, n)?;
        weight_of(&serial, &self.edge)
    }

    /// Two learners of `n` steps each left `remote`: the replay of 2n steps
    /// bit for bit, not the n steps of one overwriting the other.
    pub fn assert_none_lost(&self, remote: &Store, n: usize) -> Result {
        self.assert_none_lost_within(remote, n, 0.0)
    }

    /// [`Increments::assert_none_lost`] to `tolerance`: a server that
    /// prints doubles with 15 significant digits (Virtuoso) reads the
    /// weight back 1e-16 off; one lost step moves it by 1e-3 or more.
    pub fn assert_none_lost_within(&self, remote: &Store, n: usize, tolerance: f64) -> Result {
        self.assert_none_lost_of(remote, 2, n, tolerance)
    }

    /// `learners` learners of `n` steps each left `remote`: the replay of
    /// all their steps, to `tolerance`.
    pub fn assert_none_lost_of(
        &self,
        remote: &Store,
        learners: usize,
        n: usize,
        tolerance: f64,
    ) -> Result {
        let remote = weight_of(remote, &self.edge)?;
        let replayed = self.replayed(learners * n)?;
        if tolerance == 0.0 {
            assert_eq!(
                remote.to_bits(),
                replayed.to_bits(),
                "{remote} vs {replayed}"
            );
        } else {
            assert!(
                (remote - replayed).abs() <= tolerance,
                "{remote} vs {replayed}"
            );
        }
        assert!((self.replayed((learners - 1) * n)? - remote).abs() > 1e-6);
        Ok(())
    }
}
