//! The executor: the contract between a recommender and the robot. It
//! resolves a recommendation's target by the world's structure (is it a
//! room, a node, furniture or an object; which node furniture and objects
//! are at), checks the action's preconditions, and carries it out or
//! refuses it.
//!
//! The contract (also in `docs/benchmarks.md` and the README):
//! - `goto(x)`: x a node, a room (its nearest node), furniture (the node it
//!   is seen from) or an object (the node of its recorded place); always
//!   feasible when x resolves.
//! - `lookAround(x)`, `recognizeObject(x)`: x, or the place x is on, in
//!   view of the robot's node (an object truly or by record at the node, or
//!   reported at the node since the robot arrived — it can point its camera
//!   at a detection again, even a false one; furniture seen from it, the room the node
//!   is in, the node itself). `recognizeObject` of a recommender's name for
//!   an unidentified detection (a dummy node) re-checks that detection when
//!   the last percept had one.
//! - `localize`: for a robot whose place is unknown; feasible, but the
//!   simulated robot always knows its place, so it is pointless here.
//! - An infeasible action (target unknown to the world, out of view, or not
//!   an action of the robot) costs one step and 1 and changes nothing; the
//!   agent reports the same percept again.
//! - Pointless but carried out: `localize` with the place known, `goto` the
//!   current node, a `goto` back to a node the robot has searched in this
//!   episode — stood at and looked around every piece of furniture seen
//!   from it, or around the node or its room — through any alias (the
//!   room, furniture, an object),
//!   `recognizeObject` of furniture, a room or a node, and an action
//!   repeated with no new percept since.
//!
//! Architecture invariant: no special names; only the world's typed lists.

use super::env::Env;
use super::world::World;
use crate::vocab::omrkf;
use oxigraph::model::NamedNodeRef;
use std::collections::HashMap;

/// What a target IRI is in the world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Entity {
    /// A room.
    Room(usize),
    /// A topological node.
    Node(usize),
    /// Furniture.
    Furniture(usize),
    /// A physical object.
    Object(usize),
}

/// The robot's actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Action {
    /// `omrkf:goto`.
    Goto,
    /// `omrkf:lookAround`.
    LookAround,
    /// `omrkf:recognizeObject`.
    Recognize,
    /// `omrkf:localize`.
    Localize,
    /// Anything else (no robot skill).
    Other,
}

impl Action {
    /// The action an IRI names.
    #[must_use]
    pub fn from_iri(iri: NamedNodeRef<'_>) -> Self {
        if iri == omrkf::GOTO {
            Self::Goto
        } else if iri == omrkf::LOOK_AROUND {
            Self::LookAround
        } else if iri == omrkf::RECOGNIZE_OBJECT {
            Self::Recognize
        } else if iri == omrkf::LOCALIZE {
            Self::Localize
        } else {
            Self::Other
        }
    }
}

/// Every individual of a world by IRI, with its kind.
#[derive(Debug, Clone)]
pub struct Directory {
    by_iri: HashMap<String, Entity>,
}

impl Directory {
    /// The directory of `world`.
    #[must_use]
    pub fn new(world: &World) -> Self {
        let mut by_iri = HashMap::new();
        for r in 0..world.rooms.len() {
            by_iri.insert(World::room_iri(r), Entity::Room(r));
        }
        for n in 0..world.nodes.len() {
            by_iri.insert(World::node_iri(n), Entity::Node(n));
        }
        for f in 0..world.furniture.len() {
            by_iri.insert(World::furniture_iri(f), Entity::Furniture(f));
        }
        for o in 0..world.objects.len() {
            by_iri.insert(World::object_iri(o), Entity::Object(o));
        }
        Self { by_iri }
    }

    /// What `iri` is, if it is an individual of the world.
    #[must_use]
    pub fn resolve(&self, iri: &str) -> Option<Entity> {
        self.by_iri.get(iri).copied()
    }
}

/// Why an action was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// The target is no individual of the world (e.g. a dummy node).
    UnknownTarget,
    /// The target, or the place it is on, is not in view.
    NotInView,
    /// Not an action the robot has.
    NotAnAction,
}

/// Why a carried-out action could not help.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pointless {
    /// `localize` while the place is known.
    Localize,
    /// `goto` the current node.
    GotoHere,
    /// `goto` a node the robot has already searched in this episode.
    Revisit,
    /// `recognizeObject` of furniture, a room or a node.
    RecognizeStructure,
    /// The same action again with no new percept since.
    Repeated,
}

/// The executor's verdict on one action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Carried out.
    Done,
    /// Carried out, but it could not help.
    Pointless(Pointless),
    /// Refused: one step spent, nothing changed.
    Infeasible(Refusal),
}

impl Env<'_> {
    /// Checks and carries out `action(target)` (`target` `None`: the IRI
    /// resolved to nothing in the world).
    pub fn execute(&mut self, action: Action, target: Option<Entity>) -> Verdict {
        self.steps += 1;
        let verdict = self.check(action, target);
        let repeated = self.last_action == Some((action, target)) && !self.fresh;
        self.last_action = Some((action, target));
        // A percept is new only until the next action.
        self.fresh = false;
        if let Verdict::Infeasible(_) = verdict {
            self.infeasible += 1;
            self.cost += 1.0;
            return verdict;
        }
        if let Some(Entity::Object(o)) = target {
            if action != Action::Recognize && self.lies.contains(&o) && !self.visible(o) {
                self.acted_on_spurious = true;
            }
        }
        let verdict = match verdict {
            Verdict::Done if repeated => Verdict::Pointless(Pointless::Repeated),
            v => v,
        };
        if let Verdict::Pointless(_) = verdict {
            self.pointless += 1;
        }
        if let Some(target) = target {
            self.carry_out(action, target);
        } else {
            // Only `localize` takes no target.
            self.epistemic += 1;
            self.cost += 0.5;
        }
        verdict
    }

    /// Whether the last percept held a detection with a hypothesis of
    /// object `o`'s class (detections only).
    fn detected_as(&self, o: usize) -> bool {
        let category = self.world.objects[o].category;
        self.last_percept
            .detections
            .iter()
            .any(|d| d.hypotheses.iter().any(|&(k, _)| k == category))
    }

    fn check(&self, action: Action, target: Option<Entity>) -> Verdict {
        match (action, target) {
            (Action::Other, _) => Verdict::Infeasible(Refusal::NotAnAction),
            (Action::Localize, _) => Verdict::Pointless(Pointless::Localize),
            // A recommender's name for the unidentified thing just
            // reported (a dummy node): re-checking that detection.
            (Action::Recognize, None)
                if !self.last_percept.features.is_empty()
                    || !self.last_percept.detections.is_empty() =>
            {
                Verdict::Done
            }
            (_, None) => Verdict::Infeasible(Refusal::UnknownTarget),
            (Action::Goto, Some(t)) => {
                let node = self.node_of(t);
                if node == self.at {
                    Verdict::Pointless(Pointless::GotoHere)
                } else if self.searched(node) {
                    Verdict::Pointless(Pointless::Revisit)
                } else {
                    Verdict::Done
                }
            }
            // A detector names classes: the robot's name for a thing just
            // detected as that individual's class is carried out on what
            // was detected, even when the recommender grounded it wrongly.
            (_, Some(Entity::Object(o)))
                if !self.in_view(Entity::Object(o)) && self.detected_as(o) =>
            {
                Verdict::Done
            }
            (_, Some(t)) if !self.in_view(t) => Verdict::Infeasible(Refusal::NotInView),
            (Action::Recognize, Some(Entity::Object(_))) | (Action::LookAround, _) => Verdict::Done,
            (Action::Recognize, Some(_)) => Verdict::Pointless(Pointless::RecognizeStructure),
        }
    }

    /// The node `goto(t)` drives to.
    #[must_use]
    pub fn node_of(&self, t: Entity) -> usize {
        match t {
            Entity::Node(n) => n,
            Entity::Room(r) => {
                let d = self.distances(self.at);
                self.world.rooms[r]
                    .iter()
                    .copied()
                    .min_by_key(|&n| (d[n], n))
                    .unwrap_or(self.at)
            }
            Entity::Furniture(f) => self.world.furniture[f].node,
            Entity::Object(o) => self.recorded_node(o),
        }
    }

    /// Whether `t`, or the place it is on, is in view of the robot's node.
    #[must_use]
    pub fn in_view(&self, t: Entity) -> bool {
        match t {
            Entity::Node(n) => n == self.at,
            Entity::Room(r) => self.world.nodes[self.at].room == r,
            Entity::Furniture(f) => self.world.furniture[f].node == self.at,
            // What the robot just perceived is in view to it, rightly or
            // not: it can point its camera at a detection, even a false one.
            Entity::Object(o) => {
                self.true_node(o) == self.at
                    || self.recorded_node(o) == self.at
                    || self.seen_here.contains(&o)
            }
        }
    }

    fn carry_out(&mut self, action: Action, target: Entity) {
        match action {
            Action::Goto => {
                let node = self.node_of(target);
                self.move_to(node);
            }
            Action::LookAround => {
                self.epistemic += 1;
                self.cost += 1.0;
                match target {
                    Entity::Furniture(f) if !self.looked.contains(&f) => self.looked.push(f),
                    Entity::Room(_) | Entity::Node(_) if !self.looked_nodes.contains(&self.at) => {
                        self.looked_nodes.push(self.at);
                    }
                    _ => {}
                }
                let around: Vec<usize> = match target {
                    // Around the object, or around where it should be.
                    Entity::Object(o) if self.visible(o) => vec![o],
                    Entity::Object(o) => self.on(self.world.objects[o].furniture),
                    Entity::Furniture(f) => self.on(f),
                    Entity::Room(_) | Entity::Node(_) => self.objects_here(),
                };
                self.reveal_behind(&around);
            }
            Action::Recognize | Action::Localize | Action::Other => {
                self.epistemic += 1;
                self.cost += 0.5;
            }
        }
    }

    fn on(&self, f: usize) -> Vec<usize> {
        (0..self.truth.len())
            .filter(|&o| self.truth[o].furniture == f)
            .collect()
    }
}
