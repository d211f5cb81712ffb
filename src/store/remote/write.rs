//! The store's operations on a remote backend: pattern reads, the
//! engine's writes as one update (weights as increments), loads, the
//! ontology graph, exports.

use super::{KB_GRAPH, Remote, RemoteError, algebra};
use crate::store::learn::{self, Learning};
use crate::store::queries::{Graphs, Query, StoreProfile};
use crate::store::{ONTOLOGY_GRAPH, Store, StoreError};
use crate::vocab::wasn;
use oxigraph::model::vocab::rdf;
use oxigraph::model::{
    GraphName, Literal, NamedNode, NamedOrBlankNode, Quad, Term, Triple, Variable,
};
use oxigraph::sparql::QuerySolution;
use spargebra::algebra::GraphPattern;
use spargebra::{GraphUpdateOperation, Update};
use std::collections::BTreeSet;

/// A quad pattern: `None` is any.
#[derive(Debug, Default, Clone)]
pub(in crate::store) struct Pattern<'a> {
    pub subject: Option<&'a NamedOrBlankNode>,
    pub predicate: Option<&'a NamedNode>,
    pub object: Option<&'a Term>,
    /// In the local layout (the default graph is the knowledge base).
    pub graph: Option<&'a GraphName>,
    /// At most this many.
    pub limit: Option<usize>,
}

fn quad_of(row: &QuerySolution) -> Option<Quad> {
    let subject = match row.get("s")? {
        Term::NamedNode(n) => NamedOrBlankNode::from(n.clone()),
        Term::BlankNode(b) => NamedOrBlankNode::from(b.clone()),
        _ => return None,
    };
    let Term::NamedNode(predicate) = row.get("p")? else {
        return None;
    };
    let Term::NamedNode(graph) = row.get("g")? else {
        return None;
    };
    let double = oxigraph::model::vocab::xsd::DOUBLE;
    let object = match (row.get("o")?, row.get("exact")) {
        (Term::Literal(o), Some(Term::Literal(exact))) if o.datatype() == double => {
            Literal::new_typed_literal(exact.value(), double).into()
        }
        (o, _) => o.clone(),
    };
    Some(Quad::new(
        subject,
        predicate.clone(),
        object,
        algebra::local_graph(graph.clone()),
    ))
}

/// The record, in a learning write, of the nodes whose reads it changes
/// (what other robots' engines drop, `lock.rs`): the ends of each relation
/// it weighs, and the subjects and IRI objects (a class, a relation's end,
/// a reified triple's ends) of the knowledge-base quads (local layout) it
/// writes.
pub(in crate::store) fn learning_record<'q>(
    learning: &[Learning],
    quads: impl Iterator<Item = &'q Quad>,
) -> GraphUpdateOperation {
    fn ends(t: &Triple, out: &mut BTreeSet<NamedNode>) {
        if let NamedOrBlankNode::NamedNode(s) = &t.subject {
            out.insert(s.clone());
        }
        if let Term::NamedNode(o) = &t.object {
            out.insert(o.clone());
        }
    }
    let mut out = BTreeSet::new();
    for l in learning {
        ends(&l.triple, &mut out);
    }
    for q in quads.filter(|q| q.graph_name.is_default_graph()) {
        if let NamedOrBlankNode::NamedNode(s) = &q.subject {
            out.insert(s.clone());
        }
        match &q.object {
            Term::NamedNode(o) => _ = out.insert(o.clone()),
            Term::Triple(t) => ends(t, &mut out),
            _ => {}
        }
    }
    algebra::insert_data(&super::lock::touched_quads(out))
}

/// The knowledge-base triples `insert` gives a reifier.
fn new_reifiers(insert: &[Quad]) -> impl Iterator<Item = Triple> + '_ {
    insert.iter().filter_map(|q| match &q.object {
        Term::Triple(t) if q.predicate == rdf::REIFIES && q.graph_name.is_default_graph() => {
            Some((**t).clone())
        }
        _ => None,
    })
}

impl Store {
    /// The quads matching `pattern` on the server, in the local layout.
    pub(in crate::store) fn remote_quads(
        &self,
        remote: &Remote,
        pattern: &Pattern<'_>,
    ) -> Result<Vec<Quad>, StoreError> {
        if pattern
            .subject
            .is_some_and(|s| matches!(s, NamedOrBlankNode::BlankNode(_)))
        {
            // A blank node of ours is none of the server's.
            return Ok(Vec::new());
        }
        // A server of RDF 1.1 reification holds no `rdf:reifies`: its
        // statements are read whole and turned back into reifiers.
        let statements = remote.profile() == StoreProfile::Reification
            && pattern.predicate.is_some_and(|p| *p == rdf::REIFIES);
        let mut bindings: Vec<(&str, Term)> = Vec::new();
        if let Some(s) = pattern.subject {
            bindings.push(("s", s.clone().into()));
        }
        if let (Some(p), false) = (pattern.predicate, statements) {
            bindings.push(("p", p.clone().into()));
        }
        if let (Some(o), false) = (pattern.object, statements) {
            bindings.push(("o", o.clone()));
        }
        if let Some(g) = pattern.graph {
            let name = match g {
                GraphName::NamedNode(n) => n.clone(),
                _ => KB_GRAPH.into_owned(),
            };
            bindings.push(("g", name.into()));
        }
        let meet = remote.meet();
        let query = algebra::bind(self.queries.algebra(Query::Quads), &bindings, meet)?;
        let query = match (pattern.limit, statements) {
            (Some(length), false) => algebra::map_pattern(query, |inner| GraphPattern::Slice {
                inner: Box::new(inner),
                start: 0,
                length: Some(length),
            })?,
            _ => query,
        };
        let quads = remote.rows(&query)?.iter().filter_map(quad_of).collect();
        let mut quads = remote.incoming(quads);
        if statements {
            quads.retain(|q| {
                q.predicate == rdf::REIFIES && pattern.object.is_none_or(|o| *o == q.object)
            });
            quads.truncate(pattern.limit.unwrap_or(usize::MAX));
        }
        Ok(quads)
    }

    /// How many quads the server's named graphs hold.
    pub(in crate::store) fn remote_len(&self, remote: &Remote) -> Result<usize, StoreError> {
        let rows = remote.rows(&self.queries.algebra(Query::CountQuads))?;
        Ok(rows
            .first()
            .and_then(|r| match r.get("n") {
                Some(Term::Literal(l)) => l.value().parse().ok(),
                _ => None,
            })
            .unwrap_or(0))
    }

    /// Loads the ontology graph on the server when it is missing or of
    /// another version: one update (drop, insert).
    pub(in crate::store) fn remote_ensure_ontology(
        &self,
        remote: &Remote,
        marker: &Quad,
        quads: &[Quad],
    ) -> Result<(), StoreError> {
        let found = self.remote_quads(
            remote,
            &Pattern {
                subject: Some(&marker.subject),
                predicate: Some(&marker.predicate),
                object: Some(&marker.object),
                graph: Some(&marker.graph_name),
                limit: Some(1),
            },
        )?;
        if !found.is_empty() {
            return self.remote_check_profile(remote, quads);
        }
        let update = Update {
            base_iri: None,
            operations: vec![
                GraphUpdateOperation::Drop {
                    silent: true,
                    graph: spargebra::algebra::GraphTarget::NamedNode(ONTOLOGY_GRAPH.into_owned()),
                },
                algebra::insert_data(&remote.outgoing(quads)),
            ],
        };
        remote.write_now(&update)
    }

    /// One server, one profile: the ontology graph found must weigh its
    /// first reified triple (a class's coupling) in this store's profile.
    fn remote_check_profile(&self, remote: &Remote, ontology: &[Quad]) -> Result<(), StoreError> {
        let Some(triple) = ontology.iter().find_map(|q| match &q.object {
            Term::Triple(t) if q.predicate == rdf::REIFIES => Some((**t).clone()),
            _ => None,
        }) else {
            return Ok(());
        };
        if !self.remote_reifiers(remote, &triple)?.is_empty() {
            return Ok(());
        }
        Err(RemoteError::OtherProfile {
            url: remote.query_url().to_owned(),
            profile: match remote.profile() {
                StoreProfile::Rdf12 => "rdf12",
                StoreProfile::Reification => "reification",
            },
        }
        .into())
    }

    /// The engine's write (`apply`) on the server, as one update: the
    /// weights it sets on the stand-in reifiers of [`Store::reifiers`]
    /// become increments over the weights it was served (eq. 12 computed
    /// on the server, `queries/learn.ru`), the rest `DELETE DATA` and
    /// `INSERT DATA`.
    pub(in crate::store) fn remote_apply(
        &self,
        remote: &Remote,
        insert: &[Quad],
        remove: &[Quad],
    ) -> Result<(), StoreError> {
        let mut learning: Vec<Learning> = Vec::new();
        let mut served = Vec::new();
        let (mut time, mut episode) = (None, None);
        let mut plain_insert = Vec::new();
        for q in insert {
            let Some(triple) = remote.stood_in(&q.subject) else {
                plain_insert.push(q.clone());
                continue;
            };
            match (&q.predicate, &q.object) {
                (p, Term::Literal(l)) if *p == wasn::WEIGHT => {
                    let after = crate::model::Weight::from_literal(l)
                        .map_err(|source| StoreError::Weight {
                            triple: triple.to_string(),
                            source,
                        })?
                        .get();
                    let before = self.weight_before(remote, &triple)?;
                    learning.push(Learning::increment(triple.clone(), before, after));
                    served.push((triple, after));
                }
                (p, Term::Literal(l)) if *p == wasn::UPDATED_AT => {
                    time = Some(l.value().to_owned())
                }
                (p, Term::NamedNode(n)) if *p == wasn::EPISODE => episode = Some(n.clone()),
                _ => plain_insert.push(q.clone()),
            }
        }
        let plain_remove: Vec<Quad> = remove
            .iter()
            .filter(|q| remote.stood_in(&q.subject).is_none())
            .cloned()
            .collect();
        let mut operations = Vec::new();
        if !learning.is_empty() {
            let (Some(time), Some(episode)) = (time, episode) else {
                return Err(RemoteError::Unsupported(
                    "a weight change without its time and episode",
                )
                .into());
            };
            let update = learn::update(&learning, &time, &episode, remote.profile())?;
            operations.extend(update.operations.into_iter().map(algebra::to_server_layout));
        }
        if !plain_remove.is_empty() {
            operations.push(algebra::delete_data(&remote.outgoing(&plain_remove))?);
        }
        if !plain_insert.is_empty() {
            operations.push(algebra::insert_data(&remote.outgoing(&plain_insert)));
        }
        if !learning.is_empty() {
            let written = plain_insert.iter().chain(&plain_remove);
            operations.push(learning_record(&learning, written));
        }
        if operations.is_empty() {
            return Ok(());
        }
        let order = remote.write(Update {
            base_iri: None,
            operations,
        })?;
        if !learning.is_empty() {
            remote.journal(order, learning);
        }
        remote.journal_reified(new_reifiers(&plain_insert));
        // The learner's view is what it wrote; the next read brings the
        // others' changes.
        for (triple, after) in served {
            remote.saw(triple, Some(after));
        }
        Ok(())
    }

    /// The weight the engine was served for `triple` (asked for when it
    /// was not): the start of its increment.
    fn weight_before(&self, remote: &Remote, triple: &Triple) -> Result<f64, StoreError> {
        if let Some(Some(w)) = remote.served(triple) {
            return Ok(w);
        }
        Ok(self
            .remote_reifiers(remote, triple)?
            .iter()
            .filter_map(|(_, w)| {
                w.as_ref()
                    .and_then(|w| crate::model::Weight::from_term(w).ok())
            })
            .map(crate::model::Weight::get)
            // The strongest reifier weighs the triple (`model::strongest`);
            // an unweighted one, the default.
            .reduce(f64::max)
            .unwrap_or(crate::model::DEFAULT_WEIGHT))
    }

    /// The reifiers of `triple` as the server holds them (their labels are
    /// the answer's).
    pub(in crate::store) fn remote_reifiers(
        &self,
        remote: &Remote,
        triple: &Triple,
    ) -> Result<Vec<(NamedOrBlankNode, Option<Term>)>, StoreError> {
        let bindings = [
            ("s", triple.subject.clone().into()),
            ("p", triple.predicate.clone().into()),
            ("o", triple.object.clone()),
        ];
        let query = self.remote_named(Query::EdgeReifiers, Graphs::WithOntology, &bindings)?;
        Ok(remote
            .rows(&query)?
            .into_iter()
            .filter_map(|s| {
                let r = match s.get("r")? {
                    Term::NamedNode(n) => NamedOrBlankNode::from(n.clone()),
                    Term::BlankNode(b) => NamedOrBlankNode::from(b.clone()),
                    _ => return None,
                };
                Some((r, s.get("w").cloned()))
            })
            .collect())
    }

    /// [`Store::reifiers`] on a remote store: one stand-in reifier for a
    /// weighted triple (the write names the triple, not the server's
    /// reifier), none for a triple stated without a weight. No request
    /// when the triple's weight was served already.
    pub(in crate::store) fn remote_stand_ins(
        &self,
        remote: &Remote,
        triple: &Triple,
    ) -> Result<Vec<(NamedOrBlankNode, Option<Term>)>, StoreError> {
        let weight = match remote.served(triple) {
            Some(w) => w,
            None => {
                let stored = self.remote_reifiers(remote, triple)?;
                let w = stored
                    .iter()
                    .filter_map(|(_, w)| {
                        w.as_ref()
                            .and_then(|w| crate::model::Weight::from_term(w).ok())
                    })
                    .map(crate::model::Weight::get)
                    .reduce(f64::max);
                if stored.is_empty() {
                    return Ok(Vec::new());
                }
                remote.saw(triple.clone(), w);
                w
            }
        };
        Ok(match weight {
            Some(w) => vec![(remote.stand_in(triple), Some(Literal::from(w).into()))],
            None => Vec::new(),
        })
    }

    /// A named query for the server: bindings as `VALUES`, the dataset
    /// named (the knowledge base is a named graph there).
    pub(in crate::store) fn remote_named(
        &self,
        q: Query,
        graphs: Graphs,
        bindings: &[(&str, Term)],
    ) -> Result<spargebra::Query, StoreError> {
        let remote = self.remote();
        let profile = remote.map_or(StoreProfile::Rdf12, Remote::profile);
        let meet = remote.map_or(algebra::Meet::Lateral, Remote::meet);
        let q = q.in_profile(profile);
        let mut query = algebra::bind(self.profile_algebra(q, profile, meet)?, bindings, meet)?;
        if !q.names_its_graphs() {
            algebra::set_dataset(&mut query, algebra::dataset(graphs == Graphs::WithOntology));
        }
        Ok(query)
    }

    /// A named query of `profile` as sent to a server that meets a
    /// `VALUES` block by `meet`: a reification query's `OPTIONAL`s go
    /// per row where the server has `LATERAL` ([`algebra::lateral_optionals`]).
    fn profile_algebra(
        &self,
        q: Query,
        profile: StoreProfile,
        meet: algebra::Meet,
    ) -> Result<spargebra::Query, StoreError> {
        let query = self.queries.algebra(q);
        if profile == StoreProfile::Rdf12 || meet == algebra::Meet::Join {
            return Ok(query);
        }
        Ok(algebra::map_pattern(query, algebra::lateral_optionals)?)
    }

    /// A batched named query for the server (see `select_batch`).
    pub(in crate::store) fn remote_batch(
        &self,
        remote: &Remote,
        q: Query,
        variable: &str,
        values: &[NamedNode],
    ) -> Result<Vec<QuerySolution>, StoreError> {
        let rows = values
            .iter()
            .map(|v| vec![Some(spargebra::term::GroundTerm::NamedNode(v.clone()))])
            .collect();
        let variables = vec![Variable::new_unchecked(variable)];
        let meet = remote.meet();
        let q = q.in_profile(remote.profile());
        let named = self.profile_algebra(q, remote.profile(), meet)?;
        let mut query =
            algebra::map_pattern(named, |p| algebra::with_values(p, variables, rows, meet))?;
        algebra::set_dataset(&mut query, algebra::dataset(true));
        remote.rows(&query)
    }

    /// [`Store::abandon_episode`] on the server: the episode's status,
    /// reason and time replaced in one update, sent now.
    pub(in crate::store) fn remote_abandon(
        &self,
        remote: &Remote,
        episode: &NamedNode,
        reason: &str,
        time: &str,
    ) -> Result<(), StoreError> {
        let graph = GraphName::NamedNode(episode.clone());
        let subject = NamedOrBlankNode::from(episode.clone());
        let mut old = Vec::new();
        for p in [wasn::STATUS, wasn::UPDATED_AT, wasn::REASON] {
            old.extend(self.remote_quads(
                remote,
                &Pattern {
                    subject: Some(&subject),
                    predicate: Some(&p.into_owned()),
                    graph: Some(&graph),
                    ..Pattern::default()
                },
            )?);
        }
        let active = Term::from(wasn::ACTIVE);
        if !old
            .iter()
            .any(|q| q.predicate == wasn::STATUS && q.object == active)
        {
            let found = self.episode(episode)?;
            return Err(StoreError::EpisodeNotActive {
                episode: found.iri,
                status: found.status.to_string(),
            });
        }
        let about = |p: oxigraph::model::NamedNodeRef<'_>, o: Term| {
            Quad::new(episode.clone(), p, o, graph.clone())
        };
        let new = [
            about(wasn::STATUS, wasn::ABANDONED.into()),
            about(wasn::REASON, Literal::from(reason).into()),
            about(
                wasn::UPDATED_AT,
                Literal::new_typed_literal(time, oxigraph::model::vocab::xsd::DATE_TIME).into(),
            ),
        ];
        remote.write_now(&Update {
            base_iri: None,
            operations: vec![algebra::delete_data(&old)?, algebra::insert_data(&new)],
        })
    }

    /// Writes `quads` (checked by the caller) in one update, not spooled:
    /// a load either happens now or fails.
    pub(in crate::store) fn remote_load(
        &self,
        remote: &Remote,
        quads: &[Quad],
    ) -> Result<(), StoreError> {
        remote.write_now(&Update {
            base_iri: None,
            operations: vec![algebra::insert_data(&remote.outgoing(quads))],
        })
    }
}

impl Store {
    /// Drops every graph this store keeps on its server (the knowledge
    /// base, the ontology, the episodes, the locks) and none of the
    /// server's own: a fresh start for a benchmark or a test. `DROP ALL`
    /// would take a server's system graphs with them (Virtuoso keeps its
    /// schemas as graphs).
    ///
    /// # Errors
    /// An embedded store; the server's failures.
    pub fn drop_server_graphs(&self) -> Result<(), StoreError> {
        let Some(remote) = self.remote() else {
            return Err(RemoteError::Unsupported(
                "dropping a server's graphs on an embedded store",
            )
            .into());
        };
        let mut graphs = self.remote_graphs(remote)?;
        graphs.push(super::LOCKS_GRAPH.into_owned());
        let operations = graphs
            .into_iter()
            .map(|g| GraphUpdateOperation::Drop {
                silent: true,
                graph: spargebra::algebra::GraphTarget::NamedNode(g),
            })
            .collect();
        remote.write_now(&Update {
            base_iri: None,
            operations,
        })
    }
}

impl Remote {
    /// Sends `update` after the spooled writes, without spooling it: for
    /// what a person waits on (loads, updates), which fails loudly.
    ///
    /// # Errors
    /// The endpoint's failure, or a spooled write that still fails.
    pub(in crate::store) fn write_now(&self, update: &Update) -> Result<(), StoreError> {
        self.flush()?;
        self.send_update(update).map(drop)
    }
}
