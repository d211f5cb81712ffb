//! Initial deliberation (Section IV.A): activation spread over the whole
//! wASN from the goal and from the initial observation; the nodes linking
//! them become subgoals, and the BoP is seeded with the goal, the inputs,
//! the subgoals and their neighbours.

use super::config::Scope;
use super::episode::Episode;
use super::snapshot::{Edge, Snapshot};
use super::{Engine, EngineError};
use crate::algo::activation::{self, Source};
use crate::algo::path;
use crate::vocab::omrkf;
use oxigraph::model::NamedNode;
use std::collections::BTreeSet;

impl Engine<'_> {
    /// Fills the BoP of a new episode: the goal, the inputs and the
    /// deliberation's subgoals, each expanded with its wASN neighbours.
    pub(super) fn seed(
        &mut self,
        ep: &mut Episode,
        inputs: &[NamedNode],
    ) -> Result<(), EngineError> {
        let subgoals = self.deliberate(&ep.goal.clone(), inputs)?;
        let goal = ep.goal.clone();
        ep.goal_id = self.add_node(ep, &goal)?.expect("the goal is a COS node");
        let mut seeds = vec![ep.goal_id];
        for i in inputs {
            if let Some(id) = self.add_node(ep, i)? {
                seeds.push(id);
            }
        }
        for s in &subgoals {
            if let Some(id) = self.add_node(ep, s)? {
                ep.subgoals.push(id);
                seeds.push(id);
            }
        }
        for id in seeds {
            self.expand(ep, id)?;
        }
        Ok(())
    }

    /// The deliberation subgoals (IV.A): the nodes linking the inputs to the
    /// goal. Activation spreads from the goal and from the inputs until the
    /// two wavefronts meet (the waves double up to 48); the subgoals are
    /// then the most reliable chain from the inputs to the goal (through
    /// the best meeting node when no chain avoids the robot's containers).
    ///
    /// By default over the bounded region this needs, read ring by ring
    /// from the store ([`Scope::Bounded`]); the same subgoals as over the
    /// whole wASN, whose snapshot is the fallback past [`REGION_BUDGET`].
    fn deliberate(
        &mut self,
        goal: &NamedNode,
        inputs: &[NamedNode],
    ) -> Result<Vec<NamedNode>, EngineError> {
        if self.config.subgoals == 0 || inputs.is_empty() {
            return Ok(Vec::new());
        }
        let mut containers = Vec::new();
        for i in inputs {
            for n in self.kb.neighbours_of(i)? {
                if n.outgoing && n.predicate == omrkf::IN {
                    containers.push(n.other.clone());
                }
            }
        }
        let ends = Ends {
            goal,
            inputs,
            containers: &containers,
        };
        let params = self.config.deliberation;
        let picked = match self.config.deliberation_scope {
            Scope::Whole => None,
            Scope::Bounded => self.bounded(&ends, params)?,
        };
        let picked = match picked {
            Some(p) => p,
            None => {
                let snapshot = self.kb.snapshot()?;
                match plan(snapshot, &ends, params, &mut self.scratch) {
                    Plan::Chain(p) => p,
                    Plan::Need(_) => unreachable!("the whole wASN is complete"),
                }
            }
        };
        let mut out = Vec::new();
        for iri in picked {
            if self.kb.info(&iri)?.class.is_cos() && !out.contains(&iri) {
                out.push(iri);
            }
        }
        Ok(out)
    }

    /// [`grow`] over the store's neighbour lists.
    fn bounded(
        &mut self,
        ends: &Ends<'_>,
        params: activation::Params,
    ) -> Result<Option<Vec<NamedNode>>, EngineError> {
        let kb = &mut self.kb;
        grow(ends, params, &mut self.scratch, |members| {
            let list: Vec<NamedNode> = members.iter().cloned().collect();
            kb.prefetch_neighbours(&list)?;
            // A relation between two members is listed at both ends: it is
            // taken from its subject's list (a self loop is listed both ways
            // in one list), any other from the member's.
            let mut edges = Vec::new();
            for m in members {
                for n in kb.fetched(m) {
                    if !n.outgoing && members.contains(&n.other) {
                        continue;
                    }
                    let (s, o) = if n.outgoing {
                        (m.clone(), n.other.clone())
                    } else {
                        (n.other.clone(), m.clone())
                    };
                    edges.push((s, n.predicate.clone(), o, n.weight.get() as f32));
                }
            }
            Ok(edges)
        })
    }
}

/// [`plan`] over a region that grows, one read per step, by the nodes the
/// plan says it depends on; `None` past [`REGION_BUDGET`]. `relations`
/// gives every relation of the members it is given (each once).
fn grow<E>(
    ends: &Ends<'_>,
    params: activation::Params,
    scratch: &mut activation::Scratch,
    mut relations: impl FnMut(&BTreeSet<NamedNode>) -> Result<Vec<Edge>, E>,
) -> Result<Option<Vec<NamedNode>>, E> {
    let mut members: BTreeSet<NamedNode> = ends.inputs.iter().cloned().collect();
    members.insert(ends.goal.clone());
    loop {
        let region = Snapshot::build(&relations(&members)?, Some(&members));
        match plan(&region, ends, params, scratch) {
            Plan::Chain(p) => return Ok(Some(p)),
            Plan::Need(more) => {
                if members.len() + more.len() > REGION_BUDGET {
                    return Ok(None);
                }
                members.extend(more);
            }
        }
    }
}

/// Nodes a bounded deliberation may read before it falls back to the
/// whole wASN's snapshot (which gives the same subgoals).
pub(super) const REGION_BUDGET: usize = 16384;

/// What the deliberation links: the goal, the inputs, and what contains an
/// input (not a way through).
struct Ends<'a> {
    goal: &'a NamedNode,
    inputs: &'a [NamedNode],
    containers: &'a [NamedNode],
}

/// A plan's outcome on a graph: the chain's nodes (without the goal and
/// the inputs), or the nodes whose relations it still needs.
enum Plan {
    Chain(Vec<NamedNode>),
    Need(Vec<NamedNode>),
}

/// The chain of [`Engine::deliberate`] on `graph`, or what `graph` lacks
/// for it to be the chain on the whole wASN: the spreads need every node
/// within `waves − 1` hops of either end, Dijkstra every node it settles
/// before the goal (`Reliability::settled_before_goal`).
fn plan(
    graph: &Snapshot,
    ends: &Ends<'_>,
    params: activation::Params,
    scratch: &mut activation::Scratch,
) -> Plan {
    let need = |ids: Vec<u32>| {
        Plan::Need(
            ids.into_iter()
                .map(|i| graph.iris[i as usize].clone())
                .collect(),
        )
    };
    let Some(&g) = graph.ids.get(ends.goal) else {
        return Plan::Chain(Vec::new());
    };
    let input_ids: Vec<u32> = ends
        .inputs
        .iter()
        .filter_map(|i| graph.ids.get(i).copied())
        .collect();
    if input_ids.is_empty() {
        return Plan::Chain(Vec::new());
    }
    let containers: Vec<u32> = ends
        .containers
        .iter()
        .filter_map(|c| graph.ids.get(c).copied())
        .collect();
    // The most reliable chain from the inputs to the goal, not through
    // what contains an input: passing "through the room the robot is
    // in" links everything in it and leads nowhere. Through the meeting
    // node only when there is no direct one.
    let csr = &graph.csr;
    let chain = |from: &[u32], to: u32| {
        let r = path::reliability(csr, from, to, &containers);
        let lacking: Vec<u32> = r
            .settled_before_goal()
            .into_iter()
            .filter(|&i| !graph.complete[i as usize])
            .collect();
        if lacking.is_empty() {
            Ok(r.chain(csr))
        } else {
            Err(lacking)
        }
    };
    let finish = |chain: Vec<u32>| {
        Plan::Chain(
            chain
                .into_iter()
                .filter(|&i| i != g && !input_ids.contains(&i))
                .map(|i| graph.iris[i as usize].clone())
                .collect(),
        )
    };
    // A direct chain needs only that the fronts meet, not where: a region's
    // activations are lower bounds of the whole wASN's (fewer non-negative
    // terms, monotone rules), so a meeting in the region is one in the
    // whole, and the balls around both ends need not be read.
    let direct = match direct_chain(graph, &input_ids, g, &containers) {
        Err(more) => return need(more),
        Ok(direct) => direct,
    };
    if direct.len() > 1 {
        let lower = meeting(graph, g, &input_ids, &containers, params, scratch, false);
        if matches!(lower, Ok(Some(_))) {
            return finish(direct);
        }
    }
    let m = match meeting(graph, g, &input_ids, &containers, params, scratch, true) {
        Ok(Some(m)) => m,
        Ok(None) => return Plan::Chain(Vec::new()),
        Err(more) => return need(more),
    };
    let chain = if direct.len() > 1 {
        direct
    } else {
        let (mut via, rest) = match (chain(&input_ids, m), chain(&[m], g)) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(more), _) | (_, Err(more)) => return need(more),
        };
        via.extend(rest.into_iter().skip(1));
        via
    };
    finish(chain)
}

/// The most reliable chain from the inputs to the goal when `graph` provably
/// holds it (bidirectional search: two half-balls, not the ball of radius
/// `μ` that Dijkstra from one end settles). A way through one node not
/// read yet is in the region (its two relations on the way are in the
/// lists of the read nodes beside it). A way through several passes a
/// first such node `n` and a last one `n'`, so it costs at least
/// `c_f(n) + hop + c_b(n')`: once every unread node is at least
/// `(μ − hop)/2` from both ends, such a way costs more than `μ`, and the
/// region's most reliable ways, ties included, are the whole wASN's.
/// `[g]` alone when the goal is out of reach, which the first search to
/// close proves:
/// the graph is symmetric, so a closed search that did not reach the
/// other end never will. `Err` the nodes to read: the lacking nodes of
/// the half-balls, or, before the searches meet, each search's cheapest
/// lacking nodes.
fn direct_chain(
    graph: &Snapshot,
    inputs: &[u32],
    g: u32,
    containers: &[u32],
) -> Result<Vec<u32>, Vec<u32>> {
    // Slack for the float sums of two searches; a step of the frontier,
    // about two hops of middling weight.
    const SLACK: f64 = 1e-6;
    const STEP: f64 = 0.5;
    let csr = &graph.csr;
    let forward = path::reliability_everywhere(csr, inputs, g, containers);
    let backward = path::reliability_everywhere(csr, &[g], g, containers);
    let lacking = |search: &path::Reliability, below: f64| {
        search
            .reached()
            .filter(|&(n, c)| c < below && !graph.complete[n as usize])
            .map(|(n, _)| n)
            .collect::<Vec<u32>>()
    };
    let mut more = match forward.cost(g) {
        Some(mu) => {
            let r = (mu - path::MIN_HOP_COST) / 2.0 + SLACK;
            let mut more = lacking(&forward, r);
            more.extend(lacking(&backward, r));
            if more.is_empty() {
                return Ok(forward.chain(csr));
            }
            more
        }
        None => {
            let cheapest = |search: &path::Reliability| {
                let open = search
                    .reached()
                    .filter(|&(n, _)| !graph.complete[n as usize])
                    .map(|(_, c)| c)
                    .fold(f64::INFINITY, f64::min);
                lacking(search, open + STEP)
            };
            let ahead = cheapest(&forward);
            let back = cheapest(&backward);
            if ahead.is_empty() || back.is_empty() {
                return Ok(vec![g]);
            }
            let mut more = ahead;
            more.extend(back);
            more
        }
    };
    more.sort_unstable();
    more.dedup();
    Err(more)
}

/// Where the goal's and the inputs' wavefronts meet most strongly: the node
/// (not the goal, an input or a container) with the highest product of the
/// two activations, ties to the smaller IRI. The waves double, up to 48,
/// until the fronts meet. When `exact`, `Err` lists the nodes within
/// `waves − 1` hops of either end whose relations `graph` lacks: eq. (9)
/// there reads them. Otherwise the answer is a lower bound: a meeting on
/// part of the wASN is one on the whole, the node perhaps another.
fn meeting(
    graph: &Snapshot,
    g: u32,
    input_ids: &[u32],
    containers: &[u32],
    mut params: activation::Params,
    scratch: &mut activation::Scratch,
    exact: bool,
) -> Result<Option<u32>, Vec<u32>> {
    let iris = &graph.iris;
    loop {
        if exact {
            let mut lacking = graph.incomplete_within(&[g], params.waves - 1);
            lacking.extend(graph.incomplete_within(input_ids, params.waves - 1));
            if !lacking.is_empty() {
                lacking.sort_unstable();
                lacking.dedup();
                return Err(lacking);
            }
        }
        let goal = [Source {
            node: g,
            output: 1.0,
        }];
        let from_goal = graph.spread(&goal, params, scratch).to_vec();
        let sources: Vec<Source> = input_ids
            .iter()
            .map(|&node| Source { node, output: 1.0 })
            .collect();
        let from_inputs = graph.spread(&sources, params, scratch);
        let best = from_goal
            .iter()
            .zip(from_inputs)
            .enumerate()
            .filter(|(i, _)| {
                let i = *i as u32;
                i != g && !input_ids.contains(&i) && !containers.contains(&i)
            })
            .map(|(i, (a, b))| (a * b, i as u32))
            .filter(|(s, _)| *s > 0.0)
            .max_by(|a, b| {
                a.0.total_cmp(&b.0)
                    .then_with(|| iris[b.1 as usize].as_str().cmp(iris[a.1 as usize].as_str()))
            });
        match best {
            Some((_, m)) => return Ok(Some(m)),
            None if params.waves < 48 => params.waves = (params.waves * 2).min(48),
            None => return Ok(None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::Config;
    use proptest::prelude::*;

    fn node(i: usize) -> NamedNode {
        NamedNode::new_unchecked(format!("http://example.org/n{i:03}"))
    }

    /// [`grow`] over a graph held in memory; every step must ask for
    /// nodes not read yet.
    fn bounded(edges: &[Edge], ends: &Ends<'_>) -> Option<Vec<NamedNode>> {
        let params = Config::default().deliberation;
        let mut scratch = activation::Scratch::default();
        let mut read = 0;
        let grown = grow(ends, params, &mut scratch, |members| {
            assert!(members.len() > read, "a step that reads nothing new");
            read = members.len();
            Ok::<_, ()>(
                edges
                    .iter()
                    .filter(|e| members.contains(&e.0) || members.contains(&e.2))
                    .cloned()
                    .collect(),
            )
        });
        grown.expect("an in-memory graph reads without errors")
    }

    proptest! {
        /// Weights from three values make equal ways common: the region's
        /// chain is the whole graph's, ties included, whatever the graph.
        #[test]
        fn a_region_gives_the_whole_graphs_chain(
            n in 4usize..40,
            links in prop::collection::vec((0usize..40, 0usize..40, 0usize..3), 0..120),
            goal in 1usize..40,
            contained in any::<bool>(),
        ) {
            let weights = [1.0f32, 0.9, 0.5];
            let near = crate::vocab::omrkf::NEAR.into_owned();
            let mut edges: Vec<Edge> = links
                .iter()
                .filter(|(a, b, _)| a % n != b % n)
                .map(|&(a, b, w)| (node(a % n), near.clone(), node(b % n), weights[w]))
                .collect();
            // A chain through every node, so most goals are in reach.
            edges.extend((1..n).map(|i| (node(i - 1), near.clone(), node(i), 0.9)));
            edges.sort_unstable_by(|a, b| (a.0.as_str(), a.2.as_str()).cmp(&(b.0.as_str(), b.2.as_str())));
            edges.dedup_by(|a, b| a.0 == b.0 && a.2 == b.2);
            let goal = node(goal % n);
            let inputs = [node(0)];
            let containers = if contained { vec![node(1)] } else { Vec::new() };
            let ends = Ends { goal: &goal, inputs: &inputs, containers: &containers };
            let whole = Snapshot::build(&edges, None);
            let params = Config::default().deliberation;
            let mut scratch = activation::Scratch::default();
            let Plan::Chain(expected) = plan(&whole, &ends, params, &mut scratch) else {
                panic!("the whole graph is complete");
            };
            prop_assert_eq!(bounded(&edges, &ends), Some(expected));
        }
    }
}
