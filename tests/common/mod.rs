//! What the tests against Oxigraph server share (`tests/remote.rs`,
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

/// A running `oxigraph serve`, killed on drop.
pub struct Server {
    child: Option<Child>,
    location: PathBuf,
    port: u16,
    _dir: tempfile::TempDir,
}

impl Server {
    pub fn start() -> Result<Self> {
        let dir = tempfile::tempdir()?;
        let port = TcpListener::bind("127.0.0.1:0")?.local_addr()?.port();
        let mut server = Self {
            child: None,
            location: dir.path().join("db"),
            port,
            _dir: dir,
        };
        server.spawn()?;
        Ok(server)
    }

    pub fn spawn(&mut self) -> Result {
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
        format!("http://127.0.0.1:{}/", self.port)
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
        let remote = weight_of(remote, &self.edge)?;
        let replayed = self.replayed(2 * n)?;
        assert_eq!(
            remote.to_bits(),
            replayed.to_bits(),
            "{remote} vs {replayed}"
        );
        assert_ne!(self.replayed(n)?, remote);
        Ok(())
    }
}
