//! What the engine answers: the recommendation, why it was made (the
//! activations behind both winner-take-alls, the grounding of every input,
//! the dummy nodes), and the knowledge acquisition report.
//!
//! Architecture invariant: plain data, serialised as the session protocol's
//! JSON; IRIs are terms here and strings only on the wire.

use super::episode::{DummyStatus, Episode, Status};
use oxigraph::model::NamedNode;

/// Serialises IRIs as their string.
mod iri {
    use oxigraph::model::NamedNode;

    pub(super) fn one<S: serde::Serializer>(n: &NamedNode, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(n.as_str())
    }

    pub(super) fn option<S: serde::Serializer>(
        n: &Option<NamedNode>,
        s: S,
    ) -> Result<S::Ok, S::Error> {
        match n {
            Some(n) => s.serialize_some(n.as_str()),
            None => s.serialize_none(),
        }
    }
}

/// A recommendation `action(target)`.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Recommendation {
    /// The action.
    #[serde(serialize_with = "iri::one")]
    pub action: NamedNode,
    /// The target.
    #[serde(serialize_with = "iri::one")]
    pub target: NamedNode,
    /// Whether the action is epistemic.
    pub epistemic: bool,
}

/// A node and its activation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Scored {
    /// The node.
    #[serde(serialize_with = "iri::one")]
    pub node: NamedNode,
    /// Its activation.
    pub activation: f32,
}

/// How an input was grounded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Via {
    /// Found in the BoP (temporal locality).
    Bop,
    /// Found among the wASN neighbours of where the robot is (spatial
    /// locality, the first growth ring).
    Neighbours,
    /// Found in a later growth ring.
    Growth,
    /// Matched nothing: a dummy node stands for it (eq. 5).
    Dummy,
    /// A dummy's input seen again: merged.
    Confirmed,
    /// A dummy's input not seen again: retracted as a false positive.
    Retracted,
    /// Without dummy nodes: an unmatched individual taken at face value.
    Accepted,
    /// Without dummy nodes: an unmatched feature set dropped.
    Unmatched,
}

impl std::fmt::Display for Via {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Bop => "bop",
            Self::Neighbours => "neighbours",
            Self::Growth => "growth",
            Self::Dummy => "dummy",
            Self::Confirmed => "confirmed",
            Self::Retracted => "retracted",
            Self::Accepted => "accepted",
            Self::Unmatched => "unmatched",
        })
    }
}

/// How one input was grounded.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Grounding {
    /// The input: a named individual, or the feature elements joined.
    pub input: String,
    /// The matched COS node.
    #[serde(serialize_with = "iri::option")]
    pub matched: Option<NamedNode>,
    /// SIM of the match (eq. 7; 1 for a named individual).
    pub sim: f64,
    /// Where the match was found.
    pub via: Via,
    /// Growth steps used.
    pub growth: usize,
}

/// A dummy node as the explanation shows it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DummyView {
    /// The dummy's IRI.
    #[serde(serialize_with = "iri::one")]
    pub iri: NamedNode,
    /// What it stands for.
    pub input: String,
    /// The previous winner it is linked to.
    #[serde(serialize_with = "iri::option")]
    pub winner: Option<NamedNode>,
    /// Its resolution.
    pub status: DummyStatus,
}

/// Why the engine recommends what it recommends.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Explanation {
    /// One sentence.
    pub reason: String,
    /// The strongest COS link scores, best first: the product of the
    /// activation (eq. 9) spread from the goal side and from the input side.
    pub top_activations: Vec<Scored>,
    /// The winner's action activations (eq. 11), best first.
    pub action_activations: Vec<Scored>,
    /// The current subgoals.
    #[serde(serialize_with = "iris")]
    pub subgoals: Vec<NamedNode>,
    /// Live BoP nodes.
    pub bop_size: usize,
    /// This observation's grounding.
    pub grounding: Vec<Grounding>,
    /// The episode's dummy nodes.
    pub dummies: Vec<DummyView>,
    /// Robot policy: the three strongest alternatives and why they lost.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub alternatives: Vec<Alternative>,
    /// Robot policy: how many (node, action) pairs the preconditions
    /// refused in this cycle.
    #[serde(skip_serializing_if = "is_zero")]
    pub refused: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// Why an alternative lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Lost {
    /// A lower link score (eq. 10).
    LowerScore,
    /// Its preconditions do not hold.
    Infeasible(super::feasibility::Blocked),
}

/// An alternative to the recommendation, and why it lost.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Alternative {
    /// The node.
    #[serde(serialize_with = "iri::one")]
    pub node: NamedNode,
    /// The action, when one was refused.
    #[serde(
        serialize_with = "iri::option",
        skip_serializing_if = "Option::is_none"
    )]
    pub action: Option<NamedNode>,
    /// Its link score, for a lower score.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub score: Option<f32>,
    /// Why it lost.
    pub reason: Lost,
}

impl Alternative {
    pub(super) fn lower(ep: &Episode, node: crate::bop::NodeId, score: f32) -> Self {
        Self {
            node: ep.bop.node(node).iri.clone(),
            action: None,
            score: Some(score),
            reason: Lost::LowerScore,
        }
    }

    pub(super) fn blocked(
        node: NamedNode,
        action: Option<NamedNode>,
        why: super::feasibility::Blocked,
    ) -> Self {
        Self {
            node,
            action,
            score: None,
            reason: Lost::Infeasible(why),
        }
    }
}

fn iris<S: serde::Serializer>(v: &[NamedNode], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(v.iter().map(NamedNode::as_str))
}

/// The answer to a goal or an observation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Step {
    /// The episode's state.
    pub status: Status,
    /// What to do next, while searching.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recommendation: Option<Recommendation>,
    /// Why.
    pub explanation: Explanation,
}

/// A weight change of the knowledge acquisition phase.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WeightChange {
    /// `subject predicate object`.
    pub edge: String,
    /// Before.
    pub before: f64,
    /// After.
    pub after: f64,
}

/// What the knowledge acquisition phase wrote.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Acquisition {
    /// The outcome.
    pub success: bool,
    /// The weight changes (eq. 12).
    pub changes: Vec<WeightChange>,
    /// Relations inferred from merged dummies, now in the wASN.
    pub inferred: Vec<String>,
}

impl Explanation {
    /// The parts every step shares: subgoals, BoP size, grounding, dummies.
    pub(super) fn of(ep: &Episode, reason: String, grounding: Vec<Grounding>) -> Self {
        Self {
            reason,
            subgoals: ep.subgoals(),
            bop_size: ep.bop.len(),
            grounding,
            dummies: dummy_views(ep),
            ..Self::default()
        }
    }
}

/// The step of an episode that has ended (goal reached or given up): no
/// recommendation, the grounding and why.
pub(super) fn ended(
    ep: &mut Episode,
    status: Status,
    grounding: Vec<Grounding>,
    reason: String,
) -> Step {
    ep.status = status;
    Step {
        status,
        recommendation: None,
        explanation: Explanation::of(ep, reason, grounding),
    }
}

fn dummy_views(ep: &Episode) -> Vec<DummyView> {
    ep.dummies
        .iter()
        .map(|d| DummyView {
            iri: ep.bop.node(d.node).iri.clone(),
            input: d.input.describe(),
            winner: d.winner.map(|w| ep.bop.node(w).iri.clone()),
            status: d.status,
        })
        .collect()
}
