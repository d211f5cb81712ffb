//! One step's Board of Processing as the drawings show it: every node with
//! its class, marks and activation, every edge with its predicate and
//! weight, taken from the session's episode and response after the step.
//!
//! Architecture invariant: read-only over the episode; what the engine does
//! not expose (its last outputs, its muted nodes under the robot policy) is
//! recomputed here from public data and said to be, never guessed.

use crate::algo::activation::{self, Params, Scratch, Source};
use crate::bop::{EdgeKind, NodeId};
use crate::engine::Episode;
use crate::model::NodeClass;
use crate::session::Response;
use crate::vocab::{self, omrkf};
use oxigraph::model::{NamedNode, Triple};
use std::collections::{BTreeMap, BTreeSet};

/// How a node is drawn: its class, as the paper's figures tell them apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// A place: a Space individual (topological node or room).
    Place,
    /// Furniture (an `omrkf:Furniture` object).
    Furniture,
    /// Any other Object individual.
    Object,
    /// A Context individual.
    Context,
    /// A sensory input node (Perception).
    Input,
    /// A dummy node (eq. 5).
    Dummy,
    /// An action of the Action class (eq. 11).
    Action,
    /// None of the above.
    Other,
}

impl Kind {
    /// Every kind, in legend order.
    pub const ALL: [Self; 8] = [
        Self::Place,
        Self::Furniture,
        Self::Object,
        Self::Context,
        Self::Input,
        Self::Dummy,
        Self::Action,
        Self::Other,
    ];

    /// The name the SVG's classes and the legend use.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Place => "place",
            Self::Furniture => "furniture",
            Self::Object => "object",
            Self::Context => "context",
            Self::Input => "input",
            Self::Dummy => "dummy",
            Self::Action => "action",
            Self::Other => "other",
        }
    }
}

/// A node of the drawing.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BoardNode {
    /// Its IRI: the key that keeps its place across steps.
    pub key: String,
    /// Its label for people.
    pub label: String,
    /// Its class.
    pub kind: Kind,
    /// eq. (9)'s output after the last wave, recomputed from the step's BoP
    /// (an action: its eq. (11) activation, as the engine reported it).
    pub activation: f32,
    /// The engine's link score (eq. 10), for the nodes it reported.
    pub score: Option<f32>,
    /// The goal.
    pub goal: bool,
    /// A current subgoal.
    pub subgoal: bool,
    /// Clamped at output 1: goal, subgoals, the robot's place, this step's
    /// inputs.
    pub clamped: bool,
    /// Retracted or merged away (greyed).
    pub removed: bool,
    /// Not in the previous step's BoP.
    pub new: bool,
    /// The recommendation's target (the COS winner) or action.
    pub winner: bool,
}

/// An edge of the drawing.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BoardEdge {
    /// Subject key.
    pub from: String,
    /// Object key.
    pub to: String,
    /// The predicate's IRI.
    pub predicate: String,
    /// The predicate for people.
    pub label: String,
    /// The weight.
    pub weight: f64,
    /// Origin (stored, inferred, grounding, dummy; `hasAction` is stored).
    pub kind: EdgeKind,
    /// An end is removed.
    pub removed: bool,
    /// Not in the previous step.
    pub new: bool,
    /// eq. (12) at the outcome: (before, after).
    pub change: Option<(f64, f64)>,
}

/// One step's BoP.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Board {
    /// Nodes in key order.
    pub nodes: Vec<BoardNode>,
    /// Edges in BoP order, action links last.
    pub edges: Vec<BoardEdge>,
    /// The robot's place.
    pub location: Option<String>,
}

impl Board {
    /// The node of `key`.
    #[must_use]
    pub fn node(&self, key: &str) -> Option<&BoardNode> {
        self.nodes.iter().find(|n| n.key == key)
    }
}

/// A node's label: the local name, or `input 3` for the episode's own nodes.
#[must_use]
pub fn label(iri: &str, episode: &str) -> String {
    match iri.strip_prefix(episode).and_then(|r| r.strip_prefix('/')) {
        Some(rest) => rest.replace('/', " "),
        None => vocab::short(iri),
    }
}

fn kind_of(node: &crate::bop::Node) -> Kind {
    if node.dummy {
        return Kind::Dummy;
    }
    match node.class {
        NodeClass::Space => Kind::Place,
        NodeClass::Object if node.types.iter().any(|t| *t == omrkf::FURNITURE) => Kind::Furniture,
        NodeClass::Object => Kind::Object,
        NodeClass::Context => Kind::Context,
        NodeClass::Perception => Kind::Input,
        NodeClass::Action => Kind::Action,
        NodeClass::Other => Kind::Other,
    }
}

/// The clamped sources of the step, as the engine clamps them (the goal,
/// the subgoals, the robot's place, the inputs minted in this step).
fn sources(ep: &Episode, before: &BTreeSet<String>) -> Vec<NodeId> {
    let bop = &ep.bop;
    let mut ids: Vec<NodeId> = bop.id(&ep.goal).into_iter().collect();
    ids.extend(ep.subgoals().iter().filter_map(|s| bop.id(s)));
    ids.extend(ep.location().and_then(|l| bop.id(l)));
    // Input nodes are minted afresh each cycle: the new ones are this
    // cycle's inputs.
    ids.extend(
        bop.nodes()
            .filter(|(_, n)| n.class == NodeClass::Perception && !n.removed)
            .filter(|(_, n)| !before.contains(n.iri.as_str()))
            .map(|(id, _)| id),
    );
    ids.sort_unstable();
    ids.dedup();
    ids
}

/// eq. (9) from the clamped sources, with what contains the robot's place
/// muted (the engine's rule; under the robot policy it unmutes the goal's
/// rooms once a recorded place was searched, which this cannot see).
fn outputs(ep: &Episode, clamped: &[NodeId], params: Params) -> Vec<f32> {
    let muted = ep
        .location()
        .and_then(|l| ep.bop.id(l))
        .map(|l| ep.bop.containers(l))
        .unwrap_or_default();
    let csr = ep.bop.csr(&muted);
    let sources: Vec<Source> = clamped
        .iter()
        .map(|&node| Source { node, output: 1.0 })
        .collect();
    let mut scratch = Scratch::default();
    activation::spread(&csr, &sources, params, &mut scratch);
    scratch.output().to_vec()
}

/// The BoP of `ep` after the step that answered `response`; `before` holds
/// the previous step's node keys.
#[must_use]
pub fn snapshot(
    ep: &Episode,
    response: &Response,
    before: &BTreeSet<String>,
    params: Params,
) -> Board {
    let clamped = sources(ep, before);
    let output = outputs(ep, &clamped, params);
    let explanation = response.step.as_ref().map(|s| &s.explanation);
    let scores: BTreeMap<&str, f32> = explanation
        .map(|x| {
            x.top_activations
                .iter()
                .map(|s| (s.node.as_str(), s.activation))
                .collect()
        })
        .unwrap_or_default();
    let rec = response
        .step
        .as_ref()
        .and_then(|s| s.recommendation.as_ref());
    let winner = rec.and_then(|r| winner(ep, &r.target));
    let subgoals: BTreeSet<String> = ep.subgoals().iter().map(|s| s.as_str().into()).collect();
    let episode = ep.iri.as_str();
    let mut nodes: Vec<BoardNode> = ep
        .bop
        .nodes()
        .map(|(id, n)| BoardNode {
            key: n.iri.as_str().to_owned(),
            label: label(n.iri.as_str(), episode),
            kind: kind_of(n),
            activation: output.get(id as usize).copied().unwrap_or(0.0),
            score: scores.get(n.iri.as_str()).copied(),
            goal: n.iri == ep.goal,
            subgoal: subgoals.contains(n.iri.as_str()),
            clamped: clamped.contains(&id),
            removed: n.removed,
            new: !before.contains(n.iri.as_str()),
            winner: winner == Some(id),
        })
        .collect();
    let mut edges: Vec<BoardEdge> = ep
        .bop
        .live_edges()
        .map(|e| {
            let (from, to) = (ep.bop.node(e.from), ep.bop.node(e.to));
            edge(
                from.iri.as_str(),
                &e.predicate,
                to.iri.as_str(),
                e.weight.get(),
                e.kind,
            )
        })
        .collect();
    removed_edges(ep, &mut edges);
    if let (Some(x), Some(r), Some(w)) = (explanation, rec, winner) {
        action_nodes(ep, x, r, w, &mut nodes, &mut edges, before);
    }
    for e in &mut edges {
        e.new = !before.contains(&e.from) || !before.contains(&e.to);
    }
    nodes.sort_by(|a, b| a.key.cmp(&b.key));
    Board {
        nodes,
        edges,
        location: ep.location().map(|l| l.as_str().to_owned()),
    }
}

/// The node a recommendation is about: its target, or, for a check of an
/// individual the BoP holds only as a dummy (eq. 5), that dummy.
#[must_use]
pub fn winner(ep: &Episode, target: &NamedNode) -> Option<NodeId> {
    if let Some(id) = ep.bop.id(target).filter(|&id| !ep.bop.node(id).removed) {
        return Some(id);
    }
    ep.dummies
        .iter()
        .rev()
        .find(|d| d.input == crate::engine::DummyInput::Named(target.clone()))
        .map(|d| d.node)
}

fn edge(from: &str, predicate: &NamedNode, to: &str, weight: f64, kind: EdgeKind) -> BoardEdge {
    BoardEdge {
        from: from.to_owned(),
        to: to.to_owned(),
        predicate: predicate.as_str().to_owned(),
        label: vocab::short(predicate.as_str()),
        weight,
        kind,
        removed: false,
        new: false,
        change: None,
    }
}

/// The edges of removed nodes: the BoP lists only live edges, so a
/// retracted dummy's links are taken from its record (eq. 6).
fn removed_edges(ep: &Episode, edges: &mut Vec<BoardEdge>) {
    for d in &ep.dummies {
        let dummy = ep.bop.node(d.node);
        if !dummy.removed && !ep.bop.node(d.input_node).removed {
            continue;
        }
        let mut links = vec![(vocab::wasn::DUMMY_FOR, d.input_node)];
        links.extend(d.winner.map(|w| (vocab::wasn::DUMMY_OF, w)));
        for (p, other) in links {
            let mut e = edge(
                dummy.iri.as_str(),
                &p.into_owned(),
                ep.bop.node(other).iri.as_str(),
                1.0,
                EdgeKind::Dummy,
            );
            e.removed = true;
            edges.push(e);
        }
    }
}

/// The winner's actions (eq. 11) as action nodes linked by `hasAction`,
/// the recommended one marked.
fn action_nodes(
    ep: &Episode,
    x: &crate::engine::Explanation,
    rec: &crate::engine::Recommendation,
    winner: NodeId,
    nodes: &mut Vec<BoardNode>,
    edges: &mut Vec<BoardEdge>,
    before: &BTreeSet<String>,
) {
    let target = ep.bop.node(winner);
    let mut actions: Vec<(NamedNode, f32)> = x
        .action_activations
        .iter()
        .map(|s| (s.node.clone(), s.activation))
        .collect();
    if !actions.iter().any(|(a, _)| *a == rec.action) {
        actions.push((rec.action.clone(), 0.0));
    }
    for (action, activation) in actions {
        let key = action.as_str().to_owned();
        if !nodes.iter().any(|n| n.key == key) {
            nodes.push(BoardNode {
                key: key.clone(),
                label: vocab::short(&key),
                kind: Kind::Action,
                activation,
                score: None,
                goal: false,
                subgoal: false,
                clamped: false,
                removed: false,
                new: !before.contains(&key),
                winner: action == rec.action,
            });
        }
        let weight = target
            .actions
            .iter()
            .find(|a| a.action == action)
            .map_or(1.0, |a| a.weight.get());
        let has = omrkf::HAS_ACTION.into_owned();
        edges.push(edge(
            target.iri.as_str(),
            &has,
            &key,
            weight,
            EdgeKind::Stored,
        ));
    }
}

/// The last board again for a step that has no BoP of its own (an outcome,
/// a refused request): the edges eq. (12) changed marked, as the engine
/// names them (`<s> <p> <o>`).
pub fn mark_changes(board: &mut Board, changes: &[crate::engine::WeightChange]) {
    for e in &mut board.edges {
        let (Ok(s), Ok(p), Ok(o)) = (
            NamedNode::new(&e.from),
            NamedNode::new(&e.predicate),
            NamedNode::new(&e.to),
        ) else {
            continue;
        };
        let name = Triple::new(s, p, o).to_string();
        if let Some(c) = changes.iter().find(|c| c.edge == name) {
            e.change = Some((c.before, c.after));
        }
    }
    // A step without a recommendation outlines nothing and adds nothing.
    for n in &mut board.nodes {
        n.new = false;
        n.winner = false;
    }
    for e in &mut board.edges {
        e.new = false;
    }
}
