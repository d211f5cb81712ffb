//! What a fleet sharing one wASN needs of the store: connecting to a
//! SPARQL server, the robot a store writes for (episode names,
//! `wasn:observedBy`), the request count, and the journals the fleet
//! benchmark replays. The remote backend itself is `remote/`.

use super::remote::{self, Endpoint, RemoteOptions};
use super::{Backend, Learning, Query, Store, StoreError, queries};
use crate::model::RelationSchema;
use crate::model::{self, Weight};
use crate::vocab::wasn;
use oxigraph::model::{NamedNode, Quad, Term, Triple};
use oxigraph::sparql::QuerySolution;
use std::collections::{HashMap, HashSet};

impl Store {
    /// A store backed by a SPARQL 1.1 Protocol endpoint that speaks RDF
    /// 1.2: the knowledge base is the graph [`remote::KB_GRAPH`]
    /// there, shared by every robot that connects. Writes kept in the
    /// spool by an earlier run are re-sent first.
    ///
    /// # Errors
    /// When the server does not answer (after the read retries) or
    /// refuses the ontology graph.
    pub fn connect(endpoint: Endpoint, options: &RemoteOptions) -> Result<Self, StoreError> {
        let queries = queries::Parsed::new()?;
        let lock = queries.algebra(Query::LockHolders);
        let store = Self {
            backend: Backend::Remote(Box::new(remote::Remote::new(endpoint, options, lock))),
            queries,
            robot: None,
            query_limit: std::sync::atomic::AtomicU64::new(u64::MAX),
        };
        if let Some(remote) = store.remote() {
            remote.flush()?;
            if remote.profile() == super::StoreProfile::Reification {
                remote.probe_lateral(&store.queries.algebra(Query::ProbeLateral))?;
            }
            remote.probe_blank_nodes()?;
        }
        store.ensure_ontology()?;
        Ok(store)
    }

    /// The remote backend, if this store has one.
    pub(super) fn remote(&self) -> Option<&remote::Remote> {
        match &self.backend {
            Backend::Remote(remote) => Some(remote),
            Backend::Embedded(_) => None,
        }
    }

    /// What the server was found to do at connect (none: an embedded
    /// store).
    #[must_use]
    pub fn server_capabilities(&self) -> Option<remote::Capabilities> {
        self.remote().map(remote::Remote::capabilities)
    }

    /// Whether the knowledge base is on a SPARQL server.
    #[must_use]
    pub fn is_remote(&self) -> bool {
        self.remote().is_some()
    }

    /// Requests sent to the server so far (0 for an embedded store): the
    /// round trips a caller measures per cycle.
    #[must_use]
    pub fn round_trips(&self) -> u64 {
        self.remote().map_or(0, remote::Remote::round_trips)
    }

    /// Writes kept in the spool because the server did not answer, in
    /// this run, and where.
    #[must_use]
    pub fn spooled(&self) -> Option<(u64, std::path::PathBuf)> {
        let remote = self.remote()?;
        let dir = remote.spool_dir()?.to_path_buf();
        Some((remote.spooled(), dir))
    }

    /// The learning writes this store sent to its server, each with its
    /// place in the server's order of every robot's learning writes (none
    /// when spooled), as [`Store::learn`] would apply them: replayed in
    /// that order on an embedded store they must give the server's weights
    /// (`wasn bench fleet`). Empty for an embedded store.
    #[must_use]
    pub fn sent_learning(&self) -> Vec<(Option<u64>, Vec<Learning>)> {
        self.remote().map(remote::Remote::sent).unwrap_or_default()
    }

    /// What other robots learnt on this store's server, in one request:
    /// how many learning writes they made (the learning lock's count less
    /// this store's own), the lock's count, and, when `since` is the count
    /// an earlier call returned, the nodes the writes after it touched
    /// (`queries/learning_changes.rq`). `None` for an embedded store,
    /// which no other process writes while it is open. An engine whose
    /// count of others' writes moved drops what it read of those nodes, or
    /// everything when a write left no record (`engine/kb_view.rs`).
    ///
    /// # Errors
    /// The server's failures.
    pub fn others_learning(
        &self,
        since: Option<u64>,
    ) -> Result<Option<OthersLearning>, StoreError> {
        let Some(remote) = self.remote() else {
            return Ok(None);
        };
        let query = self.queries.algebra(Query::LearningChanges);
        let (sequence, touched) = remote.learning_changes(query, since)?;
        Ok(Some(OthersLearning {
            others: sequence.saturating_sub(remote.own_learning_writes()),
            sequence,
            touched,
        }))
    }

    /// The knowledge-base triples this store's writes gave a new reifier
    /// on its server (inferred relations, first weights): their weights
    /// also depend on writes outside the learning order.
    #[must_use]
    pub fn sent_reifications(&self) -> Vec<Triple> {
        self.remote()
            .map(remote::Remote::reified)
            .unwrap_or_default()
    }

    /// Names the robot writing through this store: its episodes are named
    /// after it and the relations it infers carry `wasn:observedBy`.
    ///
    /// # Errors
    /// [`StoreError::RobotId`] unless `id` is letters, digits, `.`, `_`
    /// and `-` (it goes into IRIs).
    pub fn with_robot(mut self, id: &str) -> Result<Self, StoreError> {
        let ok = !id.is_empty()
            && id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
        if !ok {
            return Err(StoreError::RobotId(id.to_owned()));
        }
        self.robot = Some(NamedNode::new_unchecked(["urn:wasn:robot:", id].concat()));
        Ok(self)
    }

    /// The robot writing through this store, as `urn:wasn:robot:ID`.
    #[must_use]
    pub fn robot(&self) -> Option<&NamedNode> {
        self.robot.as_ref()
    }

    /// `r wasn:observedBy robot` for each inferred relation's reifier
    /// `r` among `insert`, when the store names its robot.
    pub(super) fn observed_by(&self, insert: &[Quad]) -> Vec<Quad> {
        let Some(robot) = &self.robot else {
            return Vec::new();
        };
        insert
            .iter()
            .filter(|q| q.predicate == wasn::INFERRED)
            .map(|q| {
                Quad::new(
                    q.subject.clone(),
                    wasn::OBSERVED_BY,
                    robot.clone(),
                    q.graph_name.clone(),
                )
            })
            .collect()
    }

    /// What the IRIs of this robot's episodes start with, when the store
    /// names its robot: `urn:wasn:episode:ID:` (see
    /// `session::clock::episode_iri`).
    #[must_use]
    pub fn robot_episode_prefix(&self) -> Option<String> {
        let id = self.robot()?.as_str().strip_prefix("urn:wasn:robot:")?;
        Some(["urn:wasn:episode:", id, ":"].concat())
    }

    /// On a remote store, remembers the strongest weight each row of
    /// `neighbours.rq` served, so the engine's learning can be sent as an
    /// increment over it (see `remote::write`).
    pub(super) fn remember_weights(&self, rows: &[QuerySolution], schema: &RelationSchema) {
        let Some(remote) = self.remote() else {
            return;
        };
        let mut by_edge: HashMap<Triple, Option<Weight>> = HashMap::new();
        for row in rows {
            let (Some(Term::NamedNode(n)), Some(Term::NamedNode(p)), Some(Term::NamedNode(o))) =
                (row.get("node"), row.get("p"), row.get("other"))
            else {
                continue;
            };
            if !schema.is_edge(p) {
                continue;
            }
            let outgoing = super::read::is_true(row.get("out"));
            let triple = if outgoing {
                Triple::new(n.clone(), p.clone(), o.clone())
            } else {
                Triple::new(o.clone(), p.clone(), n.clone())
            };
            let w = row.get("w").and_then(|w| Weight::from_term(w).ok());
            let slot = by_edge.entry(triple).or_insert(None);
            *slot = model::strongest(*slot, w);
        }
        for (triple, w) in by_edge {
            remote.saw(triple, w.map(Weight::get));
        }
    }
}

/// What other robots learnt on a server ([`Store::others_learning`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OthersLearning {
    /// Other robots' learning writes so far.
    pub others: u64,
    /// Every robot's learning writes so far (the learning lock's count).
    pub sequence: u64,
    /// The nodes whose relations, weights or classes the writes after the
    /// count asked about changed, when each of them left its record;
    /// `None` when one did not (a write past the kept records, or one of a
    /// person's `DELETE/INSERT … WHERE`), or nothing was asked.
    pub touched: Option<HashSet<NamedNode>>,
}
