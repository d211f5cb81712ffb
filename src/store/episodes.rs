//! The recorded episodes as people see them: a summary per episode, one
//! episode's requests and recommendations, and abandoning an active one.
//! The engine writes episode graphs (`src/engine/record.rs`); this module
//! reads them, and writes only the end of an episode nobody will resume.
//!
//! Architecture invariant: abandoning is one transaction that checks, in
//! that transaction, that the episode is still active; it touches no weight.

use super::queries::Graphs;
use super::{Backend, Query, Store, StoreError};
use crate::vocab::wasn;
use oxigraph::model::vocab::xsd;
use oxigraph::model::{GraphName, Literal, NamedNode, Quad, Term};
use oxigraph::sparql::QuerySolution;

/// The state of a recorded episode.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EpisodeStatus {
    /// Still searching: a session resumes it.
    Active,
    /// Its outcome was recorded.
    Finished,
    /// Ended without an outcome; the summary's `reason` says why.
    Abandoned,
    /// A status this version does not know (the IRI as stored).
    Other(String),
}

impl EpisodeStatus {
    fn from_iri(iri: &NamedNode) -> Self {
        match iri.as_ref() {
            i if i == wasn::ACTIVE => Self::Active,
            i if i == wasn::FINISHED => Self::Finished,
            i if i == wasn::ABANDONED => Self::Abandoned,
            _ => Self::Other(iri.as_str().to_owned()),
        }
    }
}

impl std::fmt::Display for EpisodeStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Active => f.write_str("active"),
            Self::Finished => f.write_str("finished"),
            Self::Abandoned => f.write_str("abandoned"),
            Self::Other(iri) => write!(f, "<{iri}>"),
        }
    }
}

/// One recorded episode, from its graph's header.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodeSummary {
    /// The episode (and its named graph).
    pub iri: String,
    /// Its state.
    pub status: EpisodeStatus,
    /// The goal target.
    pub goal: String,
    /// The goal action.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_action: Option<String>,
    /// When it started (`xsd:dateTime`).
    pub started: String,
    /// When its graph was last written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub updated: Option<String>,
    /// The outcome, once recorded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outcome: Option<bool>,
    /// Why it was abandoned.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// One episode in full: its summary, its request log, its recommendations.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodeDetail {
    /// The header.
    #[serde(flatten)]
    pub summary: EpisodeSummary,
    /// The requests, in order: (JSON, time).
    pub events: Vec<(String, String)>,
    /// The recommendations, in order: (action, target).
    pub recommendations: Vec<(String, String)>,
}

fn text(row: &QuerySolution, var: &str) -> Option<String> {
    match row.get(var) {
        Some(Term::NamedNode(n)) => Some(n.as_str().to_owned()),
        Some(Term::Literal(l)) => Some(l.value().to_owned()),
        _ => None,
    }
}

fn summary(row: &QuerySolution) -> Option<EpisodeSummary> {
    let Some(Term::NamedNode(status)) = row.get("status") else {
        return None;
    };
    Some(EpisodeSummary {
        iri: text(row, "episode")?,
        status: EpisodeStatus::from_iri(status),
        goal: text(row, "goal")?,
        goal_action: text(row, "action"),
        started: text(row, "started")?,
        updated: text(row, "updated"),
        outcome: text(row, "outcome").map(|o| o == "true" || o == "1"),
        reason: text(row, "reason"),
    })
}

/// Which ended episodes `wasn episodes prune` removes: those matching every
/// criterion given. Only finished and abandoned episodes are pruned.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Prune {
    /// Started before this `xsd:dateTime` (or `xsd:date`, its midnight UTC).
    pub before: Option<String>,
    /// All but the newest this many ended episodes.
    pub keep: Option<usize>,
}

/// `time` as an `xsd:dateTime` literal, a date standing for its midnight
/// UTC.
fn date_time(time: &str) -> Result<Literal, StoreError> {
    use std::str::FromStr;
    let t = time.trim();
    if let Ok(d) = oxsdatatypes::DateTime::from_str(t) {
        // Without a zone, a comparison with the stored UTC times is
        // indeterminate (XSD: ±14 h), and would prune nothing near it.
        if d.timezone().is_none() {
            return Err(StoreError::NotADateTime(time.to_owned()));
        }
        return Ok(Literal::new_typed_literal(t, xsd::DATE_TIME));
    }
    match oxsdatatypes::Date::from_str(t) {
        Ok(_) if t.len() == 10 => Ok(Literal::new_typed_literal(
            format!("{t}T00:00:00Z"),
            xsd::DATE_TIME,
        )),
        _ => Err(StoreError::NotADateTime(time.to_owned())),
    }
}

impl Store {
    /// The ended episodes `prune` selects, oldest first.
    ///
    /// # Errors
    /// [`StoreError::NotADateTime`] for a bad `before`; storage failures.
    pub fn prunable_episodes(&self, prune: &Prune) -> Result<Vec<EpisodeSummary>, StoreError> {
        let mut ended: Vec<EpisodeSummary> = self
            .episodes()?
            .into_iter()
            .filter(|e| matches!(e.status, EpisodeStatus::Finished | EpisodeStatus::Abandoned))
            .collect();
        if let Some(keep) = prune.keep {
            // Newest first: the first `keep` stay.
            ended.drain(..keep.min(ended.len()));
        }
        if let Some(before) = &prune.before {
            let bound = [("before", Term::from(date_time(before)?))];
            let old: std::collections::HashSet<String> = self
                .select(Query::PrunableEpisodes, Graphs::KnowledgeBase, &bound)?
                .iter()
                .filter_map(|row| text(row, "episode"))
                .collect();
            ended.retain(|e| old.contains(&e.iri));
        }
        ended.reverse();
        Ok(ended)
    }

    /// Removes the graphs of the ended episodes `prune` selects, in one
    /// transaction, and returns them with the number of quads removed. The
    /// knowledge base keeps what they taught: weights, inferred
    /// statements and sightings name them as provenance (`wasn:episode`).
    ///
    /// # Errors
    /// As [`Store::prunable_episodes`]; nothing is removed then.
    pub fn prune_episodes(
        &self,
        prune: &Prune,
    ) -> Result<(Vec<EpisodeSummary>, usize), StoreError> {
        let episodes = self.prunable_episodes(prune)?;
        let mut remove = Vec::new();
        for e in &episodes {
            remove.extend(self.graph_quads(&NamedNode::new_unchecked(e.iri.clone()))?);
        }
        self.apply(&[], &remove)?;
        Ok((episodes, remove.len()))
    }

    /// Every recorded episode, newest first.
    ///
    /// # Errors
    /// On storage failures.
    pub fn episodes(&self) -> Result<Vec<EpisodeSummary>, StoreError> {
        let rows = self.select(Query::Episodes, Graphs::KnowledgeBase, &[])?;
        Ok(rows.iter().filter_map(summary).collect())
    }

    /// The summary of `episode`.
    ///
    /// # Errors
    /// [`StoreError::UnknownEpisode`] when no episode has that IRI; storage
    /// failures.
    pub fn episode(&self, episode: &NamedNode) -> Result<EpisodeSummary, StoreError> {
        let bound = [("episode", Term::from(episode.clone()))];
        self.select(Query::Episodes, Graphs::KnowledgeBase, &bound)?
            .iter()
            .find_map(summary)
            .ok_or_else(|| StoreError::UnknownEpisode(episode.as_str().to_owned()))
    }

    /// `episode` in full: summary, requests, recommendations.
    ///
    /// # Errors
    /// As [`Store::episode`].
    pub fn episode_detail(&self, episode: &NamedNode) -> Result<EpisodeDetail, StoreError> {
        let summary = self.episode(episode)?;
        let bound = [("episode", Term::from(episode.clone()))];
        let recommendations = self
            .select(Query::EpisodeRecommendations, Graphs::KnowledgeBase, &bound)?
            .iter()
            .filter_map(|row| Some((text(row, "action")?, text(row, "target")?)))
            .collect();
        Ok(EpisodeDetail {
            summary,
            events: self.episode_events(episode)?,
            recommendations,
        })
    }

    /// Marks the active `episode` abandoned, with `reason` and `time`
    /// (`xsd:dateTime`), in one transaction: no session resumes it after.
    ///
    /// # Errors
    /// [`StoreError::UnknownEpisode`], [`StoreError::EpisodeNotActive`]
    /// (nothing is written then); storage failures.
    pub fn abandon_episode(
        &self,
        episode: &NamedNode,
        reason: &str,
        time: &str,
    ) -> Result<(), StoreError> {
        let graph = GraphName::NamedNode(episode.clone());
        let ox = match &self.backend {
            Backend::Remote(remote) => return self.remote_abandon(remote, episode, reason, time),
            Backend::Embedded(ox) => ox,
        };
        let mut t = ox.start_transaction()?;
        let header = |p| Quad::new(episode.clone(), p, Term::from(wasn::ACTIVE), graph.clone());
        if !t.contains(&header(wasn::STATUS))? {
            // Not active: say what it is instead, if it is an episode at all.
            drop(t);
            let found = self.episode(episode)?;
            return Err(StoreError::EpisodeNotActive {
                episode: found.iri,
                status: found.status.to_string(),
            });
        }
        let mut old = Vec::new();
        for p in [wasn::STATUS, wasn::UPDATED_AT, wasn::REASON] {
            let quads = t.quads_for_pattern(
                Some(episode.as_ref().into()),
                Some(p),
                None,
                Some(graph.as_ref()),
            );
            for q in quads {
                old.push(q?);
            }
        }
        for q in &old {
            t.remove(q);
        }
        let about = |p, o: Term| Quad::new(episode.clone(), p, o, graph.clone());
        t.insert(&about(wasn::STATUS, wasn::ABANDONED.into()));
        t.insert(&about(wasn::REASON, Literal::from(reason).into()));
        t.insert(&about(
            wasn::UPDATED_AT,
            Literal::new_typed_literal(time, xsd::DATE_TIME).into(),
        ));
        super::kill::point(super::kill::Point::WriteStaged);
        t.commit()?;
        super::kill::point(super::kill::Point::WriteCommitted);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode_graph(store: &Store, iri: &NamedNode) -> Result<(), StoreError> {
        let g = GraphName::NamedNode(iri.clone());
        let goal = NamedNode::new_unchecked("http://example.org/t#goal");
        let at = Literal::new_typed_literal("2026-01-01T00:00:00Z", xsd::DATE_TIME);
        let q = |p, o: Term| Quad::new(iri.clone(), p, o, g.clone());
        store.apply(
            &[
                q(
                    oxigraph::model::vocab::rdf::TYPE,
                    wasn::EPISODE_CLASS.into(),
                ),
                q(wasn::STATUS, wasn::ACTIVE.into()),
                q(wasn::GOAL, goal.into()),
                q(wasn::OBSERVED_AT, at.clone().into()),
                q(wasn::UPDATED_AT, at.into()),
            ],
            &[],
        )
    }

    #[test]
    fn an_abandoned_episode_is_no_longer_active_and_says_why() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        let iri = NamedNode::new_unchecked("urn:wasn:episode:1");
        episode_graph(&store, &iri)?;
        assert_eq!(store.active_episodes()?, std::slice::from_ref(&iri));
        assert_eq!(store.episodes()?[0].status, EpisodeStatus::Active);
        store.abandon_episode(&iri, "the log is damaged", "2026-01-02T00:00:00Z")?;
        assert!(store.active_episodes()?.is_empty());
        let e = store.episode(&iri)?;
        assert_eq!(e.status, EpisodeStatus::Abandoned);
        assert_eq!(e.reason.as_deref(), Some("the log is damaged"));
        assert_eq!(e.updated.as_deref(), Some("2026-01-02T00:00:00Z"));
        let again = store.abandon_episode(&iri, "twice", "2026-01-03T00:00:00Z");
        assert!(
            matches!(again, Err(StoreError::EpisodeNotActive { ref status, .. }) if status == "abandoned")
        );
        let unknown = store.abandon_episode(&NamedNode::new_unchecked("urn:x"), "-", "-");
        assert!(matches!(unknown, Err(StoreError::UnknownEpisode(_))));
        Ok(())
    }
}
