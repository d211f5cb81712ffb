//! The episode's named graph: header, request log, BoP membership,
//! recommendations and dummy nodes, each dummy link and inferred relation a
//! reified statement with weight and provenance. People and queries read
//! it; a restarted session replays its request log.
//!
//! Architecture invariant: the same episode state gives the same quads
//! (reifiers here are named, not blank), so only what changed is written.

use super::episode::{DummyInput, DummyStatus, Episode, Event, Journal};
use super::{Engine, EngineError};
use crate::vocab::{omrkf, wasn};
use oxigraph::model::vocab::{rdf, xsd};
use oxigraph::model::{
    GraphName, Literal, NamedNode, NamedNodeRef, NamedOrBlankNode, Quad, Term, Triple,
};
use std::collections::HashSet;

/// Writing the episode graph: each answered request, now or (with
/// `Config::answer_first`) while the robot acts.
impl Engine<'_> {
    /// Takes up an episode replayed from its log: its request log and its
    /// graph as stored, so later writes are diffs again.
    ///
    /// # Errors
    /// Storage failures.
    pub fn resumed(&self, ep: &mut Episode, events: Vec<Event>) -> Result<(), EngineError> {
        ep.journal = journal(ep, self.kb.store.graph_quads(&ep.iri)?, events);
        Ok(())
    }

    /// Logs an answered request: written now, or with
    /// `Config::answer_first` kept for [`Engine::flush`] (which the
    /// robot's read-ahead time calls) or the next write.
    pub(super) fn log_step(
        &mut self,
        ep: &mut Episode,
        request: &str,
        time: &str,
    ) -> Result<(), EngineError> {
        let event = Event {
            request: request.to_owned(),
            time: time.to_owned(),
        };
        if self.config.answer_first {
            ep.journal.pending.push(event);
            Ok(())
        } else {
            self.write_graph(ep, Some(event), Vec::new(), Vec::new())
        }
    }

    /// Writes the requests answered but not yet logged
    /// (`Config::answer_first`) with the episode's state, in one
    /// transaction; nothing when none waits.
    ///
    /// # Errors
    /// Storage failures: the requests stay waiting, and the episode is
    /// unchanged.
    pub fn flush(&mut self, ep: &mut Episode) -> Result<(), EngineError> {
        if ep.journal.pending.is_empty() {
            return Ok(());
        }
        self.write_graph(ep, None, Vec::new(), Vec::new())
    }

    /// Writes the episode graph with the waiting requests and `event`
    /// logged, together with `insert` and `remove` (the wASN changes of an
    /// outcome), in one transaction; the journal changes only when the
    /// store accepted it.
    pub(super) fn write_graph(
        &mut self,
        ep: &mut Episode,
        event: Option<Event>,
        mut insert: Vec<Quad>,
        mut remove: Vec<Quad>,
    ) -> Result<(), EngineError> {
        let mut events = ep.journal.pending.clone();
        events.extend(event);
        let Some(time) = events.last().map(|e| e.time.clone()) else {
            return Ok(());
        };
        let logged = ep.journal.events.len();
        for (i, ev) in events.iter().enumerate() {
            insert.extend(event_quads(ep, logged + i, ev));
        }
        let quads: HashSet<Quad> = rest_quads(ep, &time).into_iter().collect();
        let (graph_insert, graph_remove) = diff(&ep.journal.written, &quads);
        insert.extend(graph_insert);
        remove.extend(graph_remove);
        let (joined, left) = membership_changes(ep);
        insert.extend(joined.iter().map(|x| member_quad(ep, x.clone())));
        remove.extend(left.iter().map(|x| member_quad(ep, x.clone())));
        self.kb.store.apply(&insert, &remove)?;
        ep.journal.events.extend(events);
        ep.journal.pending.clear();
        ep.journal.written = quads;
        for x in &left {
            ep.journal.members.remove(x);
        }
        ep.journal.members.extend(joined);
        Ok(())
    }
}

fn date_time(t: &str) -> Term {
    Literal::new_typed_literal(t, xsd::DATE_TIME).into()
}

/// The quads of one episode graph, collected.
struct Graph<'e> {
    name: GraphName,
    episode: &'e NamedNode,
    quads: Vec<Quad>,
}

impl Graph<'_> {
    fn add(&mut self, s: impl Into<NamedOrBlankNode>, p: NamedNodeRef<'_>, o: impl Into<Term>) {
        self.quads
            .push(Quad::new(s.into(), p, o.into(), self.name.clone()));
    }

    fn about(&mut self, p: NamedNodeRef<'_>, o: impl Into<Term>) {
        let e = self.episode.clone();
        self.add(e, p, o);
    }

    /// An IRI under the episode's: `<episode>/kind/n`.
    fn part(&self, kind: &str, n: usize) -> NamedNode {
        NamedNode::new_unchecked(format!("{}/{kind}/{n}", self.episode.as_str()))
    }

    /// A statement and its named reifier with weight and provenance.
    fn reified(&mut self, r: NamedNode, t: Triple, w: Literal, at: &str) {
        self.add(t.subject.clone(), t.predicate.as_ref(), t.object.clone());
        self.add(r.clone(), rdf::REIFIES, Term::Triple(Box::new(t)));
        self.add(r.clone(), wasn::WEIGHT, w);
        self.add(r.clone(), wasn::OBSERVED_AT, date_time(at));
        self.add(r.clone(), wasn::INFERRED, Literal::from(true));
        let e = self.episode.clone();
        self.add(r, wasn::EPISODE, e);
    }
}

/// The episode's working state as quads of its named graph, with `events`
/// as its request log and `time` as its last update.
#[must_use]
pub fn episode_quads(ep: &Episode, events: &[Event], time: &str) -> Vec<Quad> {
    let mut quads = state_quads(ep, time);
    for (i, ev) in events.iter().enumerate() {
        quads.extend(event_quads(ep, i, ev));
    }
    quads
}

/// The quads of the `i`-th (from 0) event of the request log.
pub(super) fn event_quads(ep: &Episode, i: usize, ev: &Event) -> Vec<Quad> {
    let mut g = Graph {
        name: GraphName::NamedNode(ep.iri.clone()),
        episode: &ep.iri,
        quads: Vec::new(),
    };
    let node = g.part("event", i + 1);
    g.about(wasn::EVENT, node.clone());
    g.add(node.clone(), wasn::SEQUENCE, Literal::from(i as i64 + 1));
    g.add(
        node.clone(),
        wasn::REQUEST,
        Literal::from(ev.request.as_str()),
    );
    g.add(node, wasn::OBSERVED_AT, date_time(&ev.time));
    g.quads
}

/// The episode graph but its request log.
pub(super) fn state_quads(ep: &Episode, time: &str) -> Vec<Quad> {
    let mut quads = rest_quads(ep, time);
    quads.extend(members(ep).into_iter().map(|x| member_quad(ep, x.clone())));
    quads
}

/// What the BoP lists as its members (`wasn:inBoP`): its live nodes but
/// the dummies, and each of their actions once (every node of a class
/// shares its couplings).
pub(super) fn members(ep: &Episode) -> HashSet<&NamedNode> {
    let mut out = HashSet::new();
    for (_, node) in ep.bop.nodes() {
        if !node.removed && !node.dummy {
            out.insert(&node.iri);
            out.extend(node.actions.iter().map(|a| &a.action));
        }
    }
    out
}

/// The quad that lists `x` as in the BoP.
pub(super) fn member_quad(ep: &Episode, x: NamedNode) -> Quad {
    Quad::new(
        ep.iri.clone(),
        wasn::IN_BOP,
        x,
        GraphName::NamedNode(ep.iri.clone()),
    )
}

/// The IRIs that joined the BoP since the journal's write, and those that
/// left it.
pub(super) fn membership_changes(ep: &Episode) -> (Vec<NamedNode>, Vec<NamedNode>) {
    let now = members(ep);
    let was = &ep.journal.members;
    let joined = now
        .iter()
        .filter(|x| !was.contains(**x))
        .map(|&x| x.clone())
        .collect();
    let left = was.iter().filter(|x| !now.contains(x)).cloned().collect();
    (joined, left)
}

/// The journal of an episode whose graph holds `stored` and whose request
/// log is `events`.
pub(super) fn journal(ep: &Episode, stored: Vec<Quad>, events: Vec<Event>) -> Journal {
    let mut written = HashSet::new();
    let mut members = HashSet::new();
    for q in stored {
        match membership(ep, &q) {
            Some(x) => _ = members.insert(x),
            None => _ = written.insert(q),
        }
    }
    for (i, ev) in events.iter().enumerate() {
        for q in event_quads(ep, i, ev) {
            written.remove(&q);
        }
    }
    Journal {
        events,
        members,
        written,
        pending: Vec::new(),
    }
}

/// The IRI `q` lists as in the BoP, if it is a membership quad.
fn membership(ep: &Episode, q: &Quad) -> Option<NamedNode> {
    match (&q.subject, &q.object) {
        (NamedOrBlankNode::NamedNode(s), Term::NamedNode(x))
            if *s == ep.iri && q.predicate == wasn::IN_BOP =>
        {
            Some(x.clone())
        }
        _ => None,
    }
}

/// The state but its request log and its BoP membership: what a write
/// diffs.
pub(super) fn rest_quads(ep: &Episode, time: &str) -> Vec<Quad> {
    let mut g = Graph {
        name: GraphName::NamedNode(ep.iri.clone()),
        episode: &ep.iri,
        quads: Vec::new(),
    };
    header(&mut g, ep, time);
    for (i, r) in ep.recommendations.iter().enumerate() {
        let rec = g.part("recommendation", i + 1);
        g.about(wasn::RECOMMENDATION, rec.clone());
        g.add(rec.clone(), wasn::SEQUENCE, Literal::from(i as i64 + 1));
        g.add(rec.clone(), wasn::ACTION, r.action.clone());
        g.add(rec, wasn::TARGET, r.target.clone());
    }
    dummies(&mut g, ep);
    for (i, inf) in ep.inferred.iter().enumerate() {
        let r = g.part("inferred", i + 1);
        g.reified(r, inf.triple.clone(), inf.weight.to_literal(), &inf.time);
    }
    g.quads
}

fn header(g: &mut Graph<'_>, ep: &Episode, time: &str) {
    g.about(rdf::TYPE, wasn::EPISODE_CLASS);
    g.about(wasn::GOAL, ep.goal.clone());
    g.about(wasn::GOAL_ACTION, ep.goal_action.clone());
    g.about(wasn::OBSERVED_AT, date_time(&ep.started));
    g.about(wasn::UPDATED_AT, date_time(time));
    let status = if ep.outcome.is_some() {
        wasn::FINISHED
    } else {
        wasn::ACTIVE
    };
    g.about(wasn::STATUS, status);
    if let Some(o) = ep.outcome {
        g.about(wasn::OUTCOME, Literal::from(o));
    }
}

/// Each dummy node (eq. 5) with its action, status, input, and its two
/// links (eq. 6) as reified statements of weight 1.
fn dummies(g: &mut Graph<'_>, ep: &Episode) {
    for d in &ep.dummies {
        let di = ep.bop.node(d.node).iri.clone();
        let input = ep.bop.node(d.input_node).iri.clone();
        g.about(wasn::DUMMY_NODE, di.clone());
        g.add(di.clone(), rdf::TYPE, wasn::DUMMY);
        g.add(di.clone(), omrkf::HAS_ACTION, d.action.clone());
        let status = match d.status {
            DummyStatus::Pending => wasn::PENDING,
            DummyStatus::Merged => wasn::MERGED,
            DummyStatus::Retracted => wasn::RETRACTED,
        };
        g.add(di.clone(), wasn::STATUS, status);
        if let Some(m) = &d.merged_with {
            g.add(di.clone(), wasn::MERGED_WITH, m.clone());
        }
        match &d.input {
            DummyInput::Features(f) => {
                for el in f {
                    g.add(input.clone(), omrkf::ELEMENT, Literal::from(el.as_str()));
                }
            }
            DummyInput::Named(x) => g.add(input.clone(), omrkf::HAS_FEATURE, x.clone()),
            DummyInput::Detected { class, features } => {
                g.add(input.clone(), wasn::DETECTED_CLASS, class.clone());
                for el in features {
                    g.add(input.clone(), omrkf::ELEMENT, Literal::from(el.as_str()));
                }
            }
        }
        let mut links = vec![(wasn::DUMMY_FOR, input)];
        if let Some(w) = d.winner {
            links.push((wasn::DUMMY_OF, ep.bop.node(w).iri.clone()));
        }
        for (p, o) in links {
            let local = p.as_str().rsplit('#').next().unwrap_or("link");
            let r = NamedNode::new_unchecked(format!("{}/reifier/{local}", di.as_str()));
            g.reified(
                r,
                Triple::new(di.clone(), p, o),
                Literal::from(1.0),
                &d.time,
            );
        }
    }
}

/// What to insert and remove to turn `old` into `new`.
pub(super) fn diff(old: &HashSet<Quad>, new: &HashSet<Quad>) -> (Vec<Quad>, Vec<Quad>) {
    (
        new.difference(old).cloned().collect(),
        old.difference(new).cloned().collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::super::fixture;
    use super::episode_quads;
    use std::collections::HashSet;

    #[test]
    fn the_written_graph_is_the_whole_episode_graph_after_each_request() {
        let store = fixture::store();
        let mut engine = fixture::engine(&store, |_| {});
        let goal = super::super::Goal {
            target: fixture::iri("Mug_4"),
            action: None,
        };
        let iri = oxigraph::model::NamedNode::new_unchecked("urn:wasn:episode:record");
        let at = fixture::observation("Spot_1", &[]);
        let t = "2026-01-01T00:00:00Z";
        let (mut ep, _) = engine
            .start(iri.clone(), &goal, &at, t, Some("goal"))
            .expect("valid");
        let stored = |ep: &super::Episode| -> (HashSet<_>, HashSet<_>) {
            let whole = episode_quads(ep, &ep.journal.events, t)
                .into_iter()
                .collect();
            (
                store
                    .graph_quads(&iri)
                    .expect("readable")
                    .into_iter()
                    .collect(),
                whole,
            )
        };
        let (s, w) = stored(&ep);
        assert_eq!(s, w);
        for (n, place) in ["Spot_2", "Spot_3", "Spot_4"].iter().enumerate() {
            let seen = fixture::observation(place, if n == 1 { &["Tin_6"] } else { &[] });
            let request = format!("observe {n}");
            engine
                .observe(&mut ep, &seen, t, Some(&request))
                .expect("valid");
            let (s, w) = stored(&ep);
            assert_eq!(s, w, "after request {n}");
            if n == 1 {
                // As a new session does: what is written read back from
                // the store; the log must not be diffed away next time.
                let events = ep.journal.events.clone();
                engine.resumed(&mut ep, events).expect("readable");
            }
        }
        assert_eq!(ep.journal.events.len(), 4);
    }

    #[test]
    fn answering_first_writes_the_same_graph_one_answer_later() {
        let goal = super::super::Goal {
            target: fixture::iri("Mug_4"),
            action: None,
        };
        let iri = oxigraph::model::NamedNode::new_unchecked("urn:wasn:episode:first");
        let t = "2026-01-01T00:00:00Z";
        let (now, later) = (fixture::store(), fixture::store());
        let mut writing = fixture::engine(&now, |_| {});
        let mut answering = fixture::engine(&later, |c| c.answer_first = true);
        let graph = |store: &crate::store::Store| -> HashSet<_> {
            store
                .graph_quads(&iri)
                .expect("readable")
                .into_iter()
                .collect()
        };
        let at = fixture::observation("Spot_1", &[]);
        let (mut a, first) = writing
            .start(iri.clone(), &goal, &at, t, Some("goal"))
            .expect("valid");
        let (mut b, same) = answering
            .start(iri.clone(), &goal, &at, t, Some("goal"))
            .expect("valid");
        assert_eq!(format!("{first:?}"), format!("{same:?}"));
        assert!(graph(&later).is_empty(), "answered, not written");
        assert_eq!(b.unwritten(), 1);
        for (n, place) in ["Spot_2", "Spot_3"].iter().enumerate() {
            answering.flush(&mut b).expect("written");
            assert_eq!((b.unwritten(), graph(&later)), (0, graph(&now)));
            let seen = fixture::observation(place, if n == 1 { &["Tin_6"] } else { &[] });
            let request = format!("observe {n}");
            let x = writing
                .observe(&mut a, &seen, t, Some(&request))
                .expect("valid");
            let y = answering
                .observe(&mut b, &seen, t, Some(&request))
                .expect("valid");
            assert_eq!(format!("{x:?}"), format!("{y:?}"));
            assert_eq!(b.unwritten(), 1);
            assert_ne!(graph(&later), graph(&now), "one answer behind");
        }
        // The outcome is written at once, with the answer still waiting.
        writing
            .outcome(&mut a, false, t, Some("outcome"))
            .expect("valid");
        answering
            .outcome(&mut b, false, t, Some("outcome"))
            .expect("valid");
        assert_eq!((b.unwritten(), b.events().len()), (0, 4));
        assert_eq!(graph(&later), graph(&now));
    }
}
