//! Initial deliberation (Section IV.A): activation spread over the whole
//! wASN from the goal and from the initial observation; the nodes linking
//! them become subgoals, and the BoP is seeded with the goal, the inputs,
//! the subgoals and their neighbours.

use super::episode::Episode;
use super::{Engine, EngineError};
use crate::algo::activation::{self, Source};
use crate::algo::path;
use crate::vocab::omrkf;
use oxigraph::model::NamedNode;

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
    /// goal. Activation spreads over the whole wASN from the goal and from
    /// the inputs until the two wavefronts meet (the waves double up to 48);
    /// the subgoals are then the most reliable chain from the inputs to the
    /// goal (through the best meeting node when no chain avoids the robot's
    /// containers).
    fn deliberate(
        &mut self,
        goal: &NamedNode,
        inputs: &[NamedNode],
    ) -> Result<Vec<NamedNode>, EngineError> {
        let mut container_iris = Vec::new();
        for i in inputs {
            for n in self.kb.neighbours_of(i)? {
                if n.outgoing && n.predicate == omrkf::IN {
                    container_iris.push(n.other.clone());
                }
            }
        }
        let params = self.config.deliberation;
        let want = self.config.subgoals;
        let snapshot = self.kb.snapshot()?;
        let Some(&g) = snapshot.ids.get(goal) else {
            return Ok(Vec::new());
        };
        let input_ids: Vec<u32> = inputs
            .iter()
            .filter_map(|i| snapshot.ids.get(i).copied())
            .collect();
        if input_ids.is_empty() || want == 0 {
            return Ok(Vec::new());
        }
        let containers: Vec<u32> = container_iris
            .iter()
            .filter_map(|c| snapshot.ids.get(c).copied())
            .collect();
        let Some(m) = meeting(
            snapshot,
            g,
            &input_ids,
            &containers,
            params,
            &mut self.scratch,
        ) else {
            return Ok(Vec::new());
        };
        // The most reliable chain from the inputs to the goal, not through
        // what contains an input: passing "through the room the robot is
        // in" links everything in it and leads nowhere. Through the meeting
        // node only when there is no direct one.
        let csr = &snapshot.csr;
        let direct = path::most_reliable_chain(csr, &input_ids, g, &containers);
        let chain = if direct.len() > 1 {
            direct
        } else {
            let mut via = path::most_reliable_chain(csr, &input_ids, m, &containers);
            via.extend(
                path::most_reliable_chain(csr, &[m], g, &containers)
                    .into_iter()
                    .skip(1),
            );
            via
        };
        let picked: Vec<NamedNode> = chain
            .into_iter()
            .filter(|&i| i != g && !input_ids.contains(&i))
            .map(|i| snapshot.iris[i as usize].clone())
            .collect();
        let mut out = Vec::new();
        for iri in picked {
            if self.kb.info(&iri)?.class.is_cos() && !out.contains(&iri) {
                out.push(iri);
            }
        }
        Ok(out)
    }
}

/// Where the goal's and the inputs' wavefronts meet most strongly: the node
/// (not the goal, an input or a container) with the highest product of the
/// two activations, ties to the smaller IRI. The waves double, up to 48,
/// until the fronts meet.
fn meeting(
    snapshot: &super::kb_view::Snapshot,
    g: u32,
    input_ids: &[u32],
    containers: &[u32],
    mut params: activation::Params,
    scratch: &mut activation::Scratch,
) -> Option<u32> {
    let iris = &snapshot.iris;
    loop {
        let goal = [Source {
            node: g,
            output: 1.0,
        }];
        let from_goal = activation::spread(&snapshot.csr, &goal, params, scratch).to_vec();
        let sources: Vec<Source> = input_ids
            .iter()
            .map(|&node| Source { node, output: 1.0 })
            .collect();
        let from_inputs = activation::spread(&snapshot.csr, &sources, params, scratch);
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
            Some((_, m)) => return Some(m),
            None if params.waves < 48 => params.waves = (params.waves * 2).min(48),
            None => return None,
        }
    }
}
