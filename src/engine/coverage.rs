//! The coverage search (robot policy): what the robot does once the wASN's
//! leads are exhausted or weak. The paper gives up there (IV.B's iteration
//! threshold, or nothing left to activate); a robot's owner wants the
//! thing found while places remain. The activation stays the prior: its
//! leads are followed first, and this search only ranks what they leave.
//!
//! - A place is searched once the robot has stood there and looked behind
//!   what is seen from it (what rests there, `near` it as authored), or has
//!   spent its looks there; a container (a room, a corridor) is searched
//!   once every place in it is.
//! - The next place is the unsearched place, reachable over `connectedTo`,
//!   with the most belief per travel: belief from where the wASN records
//!   the goal (its places, weighted, and their rooms), negative evidence
//!   removing what was searched (a Bayes update with a miss rate of 0 after
//!   the looks), over 1 + hops.
//!
//! Architecture invariant: reads go through the engine's `KbView` (cached,
//! batched one ring of the place graph at a time), never a whole scan.

use super::choice::Choice;
use super::episode::Episode;
use super::{Engine, EngineError};
use crate::bop::{EdgeKind, NodeId};
use crate::model::NodeClass;
use crate::vocab::omrkf;
use oxigraph::model::NamedNode;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Places the search ranks at most, nearest first: a bound on one cycle's
/// reads in a store of millions of quads.
const HORIZON: usize = 256;

/// Belief of a place in a room where the wASN records the goal, against 1
/// for a place elsewhere: a moved thing is most often put back in its
/// room (docs/algorithm.md, "Coverage").
const ROOM_PRIOR: f64 = 4.0;

/// Belief of a place the wASN records the goal near, per unit of the
/// record's weight (its leads are followed first; this ranks one the
/// activation left weak).
const RECORD_PRIOR: f64 = 8.0;

/// Belief of a place earlier episodes saw the goal at, per unit of the
/// sighting's weight: as much as a record's (a sighting is what a record
/// is made of).
const SIGHTING_PRIOR: f64 = RECORD_PRIOR;

/// Belief of a place where things of the goal's classes are found, per
/// unit of the habit's weight: half a record's (a class says less about
/// one thing than the thing's own record).
const HABIT_PRIOR: f64 = RECORD_PRIOR / 2.0;

/// The share of a place's belief in plain view: seen on arrival, the rest
/// hidden behind what is there until a look around it (most things are put
/// where they can be seen).
const PLAIN_VIEW: f64 = 0.7;

/// Where a `goto` to a container leads.
pub(super) enum Resolved {
    /// To this place.
    To(Choice),
    /// Nowhere: every place in the container is searched.
    Searched(NodeId),
}

impl Engine<'_> {
    /// A `goto` to a container (a room, a corridor: something places are
    /// stored `in`) goes to its nearest place not searched yet; with none
    /// left, the container is searched and the goto is not recommended.
    pub(super) fn resolve_goto(
        &mut self,
        ep: &mut Episode,
        c: Choice,
    ) -> Result<Resolved, EngineError> {
        if c.action != omrkf::GOTO {
            return Ok(Resolved::To(c));
        }
        let parts = self.parts(&c.target)?;
        if parts.is_empty() {
            return Ok(Resolved::To(c));
        }
        let open: Vec<NamedNode> = parts
            .into_iter()
            .filter(|p| {
                ep.bop
                    .id(p)
                    .is_none_or(|id| !ep.exhausted.contains(&id) && Some(id) != ep.location)
            })
            .collect();
        let hops = match ep.location {
            Some(at) => self.place_hops(&ep.bop.node(at).iri.clone(), &open)?,
            None => HashMap::new(),
        };
        let far = usize::MAX / 2;
        let Some(best) = open.into_iter().min_by(|a, b| {
            let h = |p: &NamedNode| hops.get(p).copied().unwrap_or(far);
            h(a).cmp(&h(b)).then_with(|| a.as_str().cmp(b.as_str()))
        }) else {
            return Ok(Resolved::Searched(c.target_id));
        };
        let Some(id) = self.add_node(ep, &best)? else {
            return Ok(Resolved::Searched(c.target_id));
        };
        let reason = format!(
            "{}; {} is a container, and {best} its nearest place not searched yet",
            c.reason, c.target
        );
        Ok(Resolved::To(Choice {
            target_id: id,
            target: best,
            reason,
            ..c
        }))
    }

    /// The places stored `in` `container`.
    fn parts(&mut self, container: &NamedNode) -> Result<Vec<NamedNode>, EngineError> {
        let inside: Vec<NamedNode> = self
            .kb
            .neighbours_of(container)?
            .iter()
            .filter(|n| !n.outgoing && n.predicate == omrkf::IN)
            .map(|n| n.other.clone())
            .collect();
        self.kb.prefetch(&inside)?;
        let mut parts = Vec::new();
        for x in inside {
            if self.kb.info(&x)?.class == NodeClass::Space {
                parts.push(x);
            }
        }
        Ok(parts)
    }

    /// Hops over `connectedTo` from `from` to the places within the
    /// horizon, read one ring at a time (one batched read per ring), until
    /// every one of `targets` is reached.
    fn place_hops(
        &mut self,
        from: &NamedNode,
        targets: &[NamedNode],
    ) -> Result<HashMap<NamedNode, usize>, EngineError> {
        let mut dist = HashMap::from([(from.clone(), 0)]);
        let mut ring = vec![from.clone()];
        let mut d = 0;
        while !ring.is_empty()
            && dist.len() < HORIZON
            && !targets.iter().all(|t| dist.contains_key(t))
        {
            self.kb.prefetch_neighbours(&ring)?;
            d += 1;
            ring = self.next_ring(&ring, &mut dist, d)?;
        }
        Ok(dist)
    }

    /// The places over `connectedTo` from `ring` not in `dist` yet, put
    /// there at `d` hops (their lists read already, by the ring's batch).
    fn next_ring(
        &mut self,
        ring: &[NamedNode],
        dist: &mut HashMap<NamedNode, usize>,
        d: usize,
    ) -> Result<Vec<NamedNode>, EngineError> {
        let mut next = Vec::new();
        for p in ring {
            for n in self.kb.neighbours_of(p)? {
                if n.predicate == omrkf::CONNECTED_TO && !dist.contains_key(&n.other) {
                    dist.insert(n.other.clone(), d);
                    next.push(n.other.clone());
                }
            }
        }
        Ok(next)
    }

    /// The coverage choice: of a look behind something seen from the
    /// robot's place and a goto to another place, the one that finds the
    /// most belief per cost (a greedy step, as a Bayes searcher takes it);
    /// without `leave`, only the look. None when no belief is left within
    /// reach.
    pub(super) fn coverage_choice(
        &mut self,
        ep: &mut Episode,
        containers: &[NodeId],
        leave: bool,
    ) -> Result<Option<Choice>, EngineError> {
        self.read_sightings(ep)?;
        let Some(at) = ep.location else {
            return Ok(None);
        };
        let prior = self.goal_prior(ep)?;
        let here = ep.bop.node(at).iri.clone();
        let look = self.look_behind(ep, at, &here, &prior, containers)?;
        if !leave {
            return Ok(look.map(|(x, gain)| look_choice(ep, x, gain)));
        }
        let floor = look.map_or(0.0, |(_, gain)| gain);
        let best = self.best_place(ep, &here, &prior, floor)?;
        if let Some((x, gain)) = look {
            if best.as_ref().is_none_or(|(s, _, _)| gain >= *s) {
                return Ok(Some(look_choice(ep, x, gain)));
            }
        }
        let Some((score, h, place)) = best else {
            return Ok(None);
        };
        let Some(id) = self.add_node(ep, &place)? else {
            return Ok(None);
        };
        Ok(Some(Choice {
            winner: id,
            target_id: id,
            target: place.clone(),
            action: omrkf::GOTO.into_owned(),
            scores: Vec::new(),
            reason: format!(
                "the wASN's leads are spent: {place} finds the most belief per travel ({score:.3}, {h} hops away)"
            ),
        }))
    }

    /// Whether a sighting of the goal or a habit of its classes names a
    /// place not searched yet, other than the robot's.
    pub(super) fn named_place_left(&mut self, ep: &mut Episode) -> Result<bool, EngineError> {
        self.read_sightings(ep)?;
        let open = |p: &NamedNode| {
            ep.bop
                .id(p)
                .is_none_or(|id| !ep.exhausted.contains(&id) && Some(id) != ep.location)
        };
        Ok(ep.goal_seen_at.iter().flatten().any(|(p, _)| open(p))
            || ep.goal_habits.iter().any(|(p, _)| open(p)))
    }

    /// Whether a sighting of the goal at another place weighs more than
    /// the wASN's record of it at the robot's place.
    pub(super) fn sighted_elsewhere(&mut self, ep: &mut Episode) -> Result<bool, EngineError> {
        let Some(at) = ep.location else {
            return Ok(false);
        };
        self.read_sightings(ep)?;
        let here = super::feasibility::recorded_places(ep, ep.goal_id)
            .into_iter()
            .filter(|&(p, _)| p == at)
            .map(|(_, w)| w)
            .fold(0.0, f64::max);
        let iri = ep.bop.node(at).iri.clone();
        Ok(ep
            .goal_seen_at
            .iter()
            .flatten()
            .any(|(p, w)| *p != iri && *w > here))
    }

    /// Reads ahead what the coverage search's next cycle reads (while the
    /// robot carries out the last recommendation): the goal's sightings
    /// and its classes' habits, which a cycle consults once the record's
    /// places are searched, and the place graph around where it will
    /// stand, as far as the search's bound reaches.
    pub(super) fn coverage_read_ahead(&mut self, ep: &Episode) -> Result<(), EngineError> {
        if self.config.policy == super::Policy::Robot
            && self.config.search == super::Search::Coverage
        {
            self.kb.beliefs(&super::sightings::SIGHTING, &ep.goal)?;
            for class in &ep.goal_classes {
                self.kb.beliefs(&super::sightings::HABIT, class)?;
            }
        }
        if !ep.covering {
            return Ok(());
        }
        let next = match &ep.last {
            Some((t, a)) if *a == omrkf::GOTO => Some(*t),
            _ => ep.location,
        };
        let Some(next) = next.filter(|&n| ep.bop.node(n).class == NodeClass::Space) else {
            return Ok(());
        };
        let prior = self.goal_prior(ep)?;
        let from = ep.bop.node(next).iri.clone();
        self.best_place(ep, &from, &prior, 0.0)?;
        Ok(())
    }

    /// The place other than `here` that finds the most belief per travel,
    /// with its score and hops. Breadth-first over `connectedTo`, one
    /// batched read a ring, stopping once no place farther out can beat
    /// the best so far or `floor` (branch and bound: a place's score is at
    /// most its belief's plain-view share over 1 + hops, and only the
    /// places the goal's records, sightings, habits and rooms name have a
    /// belief above 1).
    fn best_place(
        &mut self,
        ep: &Episode,
        here: &NamedNode,
        prior: &Prior,
        floor: f64,
    ) -> Result<Option<(f64, usize, NamedNode)>, EngineError> {
        // The places with a prior above 1, still with something to find.
        let mut named: HashMap<NamedNode, f64> = HashMap::new();
        let mut candidates: Vec<NamedNode> = prior.recorded.keys().cloned().collect();
        candidates.extend(prior.seen.keys().cloned());
        candidates.extend(prior.habits.keys().cloned());
        for room in prior.rooms.keys().cloned().collect::<Vec<_>>() {
            candidates.extend(self.parts(&room)?);
        }
        for p in candidates {
            if p != *here && self.left_to_find(ep, &p, prior)?.0 > 0.0 {
                let b = self.belief(&p, prior)?;
                named.insert(p, b);
            }
        }
        let mut best: Option<(f64, usize, NamedNode)> = None;
        let mut dist: HashMap<NamedNode, usize> = HashMap::from([(here.clone(), 0)]);
        let mut ring = vec![here.clone()];
        let mut d = 0;
        while !ring.is_empty() {
            self.kb.prefetch_neighbours(&ring)?;
            for p in ring.iter().filter(|_| d > 0) {
                named.remove(p);
                let score = self.place_score(ep, p, d, prior)?;
                keep_best(&mut best, score, d, p);
            }
            let top = named.values().copied().fold(1.0, f64::max);
            let bound = top * PLAIN_VIEW / (2 + d) as f64;
            let beaten = best.as_ref().map_or(floor, |(s, _, _)| s.max(floor));
            if (beaten > 0.0 && beaten >= bound) || dist.len() >= HORIZON {
                break;
            }
            d += 1;
            ring = self.next_ring(&ring, &mut dist, d)?;
        }
        Ok(best)
    }

    /// Where earlier episodes saw the goal (its `wasn:Sighting`s) and
    /// found things of its classes (their `wasn:Habit`s), with their
    /// weights (`sightings.rs`), taken once per episode and again after
    /// another robot's learning (`KbView::beliefs` reads them only when
    /// learning changed them).
    fn read_sightings(&mut self, ep: &mut Episode) -> Result<(), EngineError> {
        if ep.goal_seen_at.is_some() {
            return Ok(());
        }
        let seen = self
            .kb
            .beliefs(&super::sightings::SIGHTING, &ep.goal)?
            .to_vec();
        let mut habits = Vec::new();
        for class in &ep.goal_classes {
            habits.extend_from_slice(self.kb.beliefs(&super::sightings::HABIT, class)?);
        }
        ep.goal_seen_at = Some(seen);
        ep.goal_habits = habits;
        Ok(())
    }

    /// What a goto to `place`, `h` hops away, finds per cost.
    fn place_score(
        &mut self,
        ep: &Episode,
        place: &NamedNode,
        h: usize,
        prior: &Prior,
    ) -> Result<f64, EngineError> {
        let (left, looks) = self.left_to_find(ep, place, prior)?;
        Ok(left / (1.0 + (h + looks) as f64))
    }

    /// Where the wASN records the goal: the rooms of its places, and each
    /// place with its best record weight.
    fn goal_prior(&mut self, ep: &Episode) -> Result<Prior, EngineError> {
        let mut prior = Prior::default();
        for (p, w) in super::feasibility::recorded_places(ep, ep.goal_id) {
            let iri = ep.bop.node(p).iri.clone();
            let best = prior.recorded.entry(iri.clone()).or_insert(0.0);
            *best = best.max(w);
            for room in self.rooms_of(&iri)? {
                prior.rooms.insert(room, 1.0);
            }
        }
        for (p, w) in ep.goal_seen_at.iter().flatten() {
            for room in self.rooms_of(p)? {
                let best = prior.rooms.entry(room).or_insert(0.0);
                *best = best.max(*w);
            }
            let best = prior.seen.entry(p.clone()).or_insert(0.0);
            *best = best.max(*w);
        }
        for (p, w) in &ep.goal_habits {
            for room in self.rooms_of(p)? {
                let best = prior.rooms.entry(room).or_insert(0.0);
                *best = best.max(*w);
            }
            let best = prior.habits.entry(p.clone()).or_insert(0.0);
            *best = best.max(*w);
        }
        Ok(prior)
    }

    /// The prior belief that the goal is at `place` (unnormalised: 1 for
    /// a place the wASN says nothing of).
    fn belief(&mut self, place: &NamedNode, prior: &Prior) -> Result<f64, EngineError> {
        let room = self
            .rooms_of(place)?
            .iter()
            .filter_map(|r| prior.rooms.get(r).copied())
            .fold(0.0, f64::max);
        let of = |m: &HashMap<NamedNode, f64>| m.get(place).copied().unwrap_or(0.0);
        Ok(1.0
            + ROOM_PRIOR * room
            + SIGHTING_PRIOR * of(&prior.seen)
            + HABIT_PRIOR * of(&prior.habits)
            + RECORD_PRIOR * of(&prior.recorded))
    }

    /// What a visit to `place` can still find, and the looks it takes
    /// beyond the arrival: before the robot has stood there, the part of
    /// its belief in plain view; after, the part hidden behind one thing
    /// seen from it that no look has covered yet (negative evidence: a
    /// Bayes update that takes out what was searched).
    fn left_to_find(
        &mut self,
        ep: &Episode,
        place: &NamedNode,
        prior: &Prior,
    ) -> Result<(f64, usize), EngineError> {
        let b = self.belief(place, prior)?;
        let Some(id) = ep.bop.id(place).filter(|&id| ep.exhausted.contains(&id)) else {
            return Ok((b * PLAIN_VIEW, 0));
        };
        let look = omrkf::LOOK_AROUND.into_owned();
        let supports = supports_at(ep, id);
        let open = supports
            .iter()
            .any(|&(x, _)| !ep.done.contains(&(x, look.clone())));
        if ep.bop.node(id).removed || !open {
            return Ok((0.0, 0));
        }
        Ok((b * (1.0 - PLAIN_VIEW) / supports.len() as f64, 1))
    }

    /// The look behind what is seen from the robot's place not looked
    /// around yet (the strongest record first), and what it can find: the
    /// place's hidden belief over the number of things it hides behind.
    fn look_behind(
        &mut self,
        ep: &Episode,
        at: NodeId,
        here: &NamedNode,
        prior: &Prior,
        containers: &[NodeId],
    ) -> Result<Option<(NodeId, f64)>, EngineError> {
        let cap = self.config.looks_per_place;
        if cap > 0 && ep.looks_here >= cap {
            return Ok(None);
        }
        let look = omrkf::LOOK_AROUND.into_owned();
        let supports = supports_at(ep, at);
        let Some(&(x, _)) = supports.iter().find(|&&(x, _)| {
            !ep.done.contains(&(x, look.clone()))
                && ep.last.as_ref() != Some(&(x, look.clone()))
                && self.blocked(ep, x, &look, containers).is_none()
        }) else {
            return Ok(None);
        };
        let b = self.belief(here, prior)?;
        Ok(Some((x, b * (1.0 - PLAIN_VIEW) / supports.len() as f64)))
    }

    /// What `place` is stored `in` (its room).
    fn rooms_of(&mut self, place: &NamedNode) -> Result<Vec<NamedNode>, EngineError> {
        Ok(self
            .kb
            .neighbours_of(place)?
            .iter()
            .filter(|n| n.outgoing && n.predicate == omrkf::IN)
            .map(|n| n.other.clone())
            .collect())
    }
}

/// The look around `x` that finds `gain`.
fn look_choice(ep: &Episode, x: NodeId, gain: f64) -> Choice {
    let iri = ep.bop.node(x).iri.clone();
    Choice {
        winner: x,
        target_id: x,
        target: iri.clone(),
        action: omrkf::LOOK_AROUND.into_owned(),
        scores: Vec::new(),
        reason: format!(
            "looking behind {iri}, seen from the robot's place, finds the most belief per cost ({gain:.3})"
        ),
    }
}

/// Keeps in `best` the place of the higher score, ties to fewer hops, then
/// to the smaller IRI; a place that finds nothing is never kept.
fn keep_best(best: &mut Option<(f64, usize, NamedNode)>, score: f64, h: usize, p: &NamedNode) {
    let better = best.as_ref().is_none_or(|(s, bh, b)| {
        score
            .total_cmp(s)
            .then(bh.cmp(&h))
            .then_with(|| b.as_str().cmp(p.as_str()))
            .is_gt()
    });
    if score > 0.0 && better {
        *best = Some((score, h, p.clone()));
    }
}

/// Where the wASN records the goal (`Engine::goal_prior`).
#[derive(Default)]
struct Prior {
    /// The rooms of the goal's places: 1 for a record's, a sighting's or a
    /// habit's weight for theirs.
    rooms: BTreeMap<NamedNode, f64>,
    recorded: HashMap<NamedNode, f64>,
    /// Where earlier episodes saw the goal, with the sightings' weights.
    seen: HashMap<NamedNode, f64>,
    /// Where things of the goal's classes were found, with the habits'
    /// weights.
    habits: HashMap<NamedNode, f64>,
}

/// What is seen from `at` as authored (stored `near` it) and rests on
/// nothing else seen from there: what the things at a place can hide
/// behind, a look around each covering what rests on it. Strongest record
/// first, ties by IRI.
fn supports_at(ep: &Episode, at: NodeId) -> Vec<(NodeId, f64)> {
    let mut seen: Vec<(NodeId, f64)> = ep
        .bop
        .edges_of(at)
        .filter_map(|(e, x)| {
            let n = ep.bop.node(x);
            (e.to == at
                && e.predicate == omrkf::NEAR
                && e.kind == EdgeKind::Stored
                && n.class == NodeClass::Object
                && !n.dummy
                && !n.removed)
                .then(|| (x, e.weight.get()))
        })
        .collect();
    let ids: BTreeSet<NodeId> = seen.iter().map(|(x, _)| *x).collect();
    seen.retain(|&(x, _)| {
        !ep.bop.edges_of(x).any(|(e, y)| {
            e.from == x
                && (e.predicate == omrkf::ON || e.predicate == omrkf::IN)
                && ids.contains(&y)
        })
    });
    seen.sort_by(|a, b| {
        b.1.total_cmp(&a.1).then_with(|| {
            ep.bop
                .node(a.0)
                .iri
                .as_str()
                .cmp(ep.bop.node(b.0).iri.as_str())
        })
    });
    seen.dedup_by_key(|(x, _)| *x);
    seen
}

#[cfg(test)]
mod tests;
