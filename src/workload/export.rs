//! `wasn bench tasks --export-worlds DIR`: every episode of a cell as JSON
//! for outside planners (`benches/pomdp_search.py`): what the robot knows
//! in `episode-NNN.json`, the hidden truth in `truth-NNN.json`.
//!
//! Format `wasn-episode/1`: `world` (`household` or `independent`),
//! `rooms`, `episode`, `nodes` (`id`, `room`), `edges` (`a`, `b`,
//! `cost` in hops), `furniture` (`id`, `room`, `node`), `objects` (`id`,
//! `category`, `features`, `recorded_furniture`), `target`, `start`,
//! `budget`, `perception` (the rates) and `costs`. Format `wasn-truth/1`:
//! `target`, `moved`, and every object's true `furniture` and `behind`.
//!
//! Architecture invariant: writes files only; the simulation is elsewhere.

use super::WorkloadError;
use super::env::{Dynamics, EpisodeSpec};
use super::tasks::Cell;
use super::world::World;
use serde::Serialize;
use std::path::Path;

#[derive(Serialize)]
struct NodeJson {
    id: usize,
    room: usize,
}

#[derive(Serialize)]
struct EdgeJson {
    a: usize,
    b: usize,
    cost: f64,
}

#[derive(Serialize)]
struct FurnitureJson {
    id: usize,
    room: usize,
    node: usize,
}

#[derive(Serialize)]
struct ObjectJson<'a> {
    id: usize,
    category: usize,
    features: &'a [String],
    recorded_furniture: usize,
}

#[derive(Serialize)]
struct Costs {
    goto: &'static str,
    look: f64,
    recognize: f64,
    infeasible: f64,
}

#[derive(Serialize)]
struct EpisodeJson<'a> {
    format: &'static str,
    world: &'static str,
    rooms: usize,
    episode: usize,
    nodes: Vec<NodeJson>,
    edges: Vec<EdgeJson>,
    furniture: Vec<FurnitureJson>,
    objects: Vec<ObjectJson<'a>>,
    target: usize,
    start: usize,
    budget: usize,
    perception: Dynamics,
    costs: Costs,
}

#[derive(Serialize)]
struct TruePlace {
    id: usize,
    furniture: usize,
    behind: Option<usize>,
}

#[derive(Serialize)]
struct TruthJson {
    format: &'static str,
    episode: usize,
    target: usize,
    moved: bool,
    objects: Vec<TruePlace>,
}

fn episode_json<'a>(
    world: &'a World,
    cell: &Cell,
    spec: &EpisodeSpec,
    i: usize,
    d: Dynamics,
) -> EpisodeJson<'a> {
    EpisodeJson {
        format: "wasn-episode/1",
        world: if cell.household {
            "household"
        } else {
            "independent"
        },
        rooms: world.rooms.len(),
        episode: i,
        nodes: (world.nodes.iter().enumerate())
            .map(|(id, n)| NodeJson { id, room: n.room })
            .collect(),
        edges: (world.links.iter())
            .map(|&(a, b, _)| EdgeJson { a, b, cost: 1.0 })
            .collect(),
        furniture: (world.furniture.iter().enumerate())
            .map(|(id, f)| FurnitureJson {
                id,
                room: f.room,
                node: f.node,
            })
            .collect(),
        objects: (world.objects.iter().enumerate())
            .map(|(id, o)| ObjectJson {
                id,
                category: o.category,
                features: &o.features,
                recorded_furniture: o.furniture,
            })
            .collect(),
        target: spec.target,
        start: spec.start,
        budget: d.budget,
        perception: d,
        costs: Costs {
            goto: "hops",
            look: 1.0,
            recognize: 0.5,
            infeasible: 1.0,
        },
    }
}

/// Episode `i` of a cell as `episode-NNN.json` holds it (format
/// `wasn-episode/1`): what the robot knows, not the truth.
///
/// # Errors
/// When serialising fails (it does not for these types).
pub fn episode_text(
    world: &World,
    cell: &Cell,
    spec: &EpisodeSpec,
    i: usize,
    dynamics: Dynamics,
) -> Result<String, serde_json::Error> {
    serde_json::to_string(&episode_json(world, cell, spec, i, dynamics))
}

/// Writes `episode-NNN.json` and `truth-NNN.json` for every episode into
/// `dir`.
///
/// # Errors
/// IO or serialisation failures.
pub fn write_cell(
    dir: &Path,
    cell: &Cell,
    world: &World,
    specs: &[EpisodeSpec],
    dynamics: Dynamics,
) -> Result<(), WorkloadError> {
    std::fs::create_dir_all(dir)?;
    for (i, spec) in specs.iter().enumerate() {
        let file = std::fs::File::create(dir.join(format!("episode-{i:03}.json")))?;
        serde_json::to_writer(
            std::io::BufWriter::new(file),
            &episode_json(world, cell, spec, i, dynamics),
        )?;
        let truth = TruthJson {
            format: "wasn-truth/1",
            episode: i,
            target: spec.target,
            moved: spec.target_moved(world),
            objects: (spec.truth.iter().enumerate())
                .map(|(id, p)| TruePlace {
                    id,
                    furniture: p.furniture,
                    behind: p.behind,
                })
                .collect(),
        };
        let file = std::fs::File::create(dir.join(format!("truth-{i:03}.json")))?;
        serde_json::to_writer(std::io::BufWriter::new(file), &truth)?;
    }
    Ok(())
}
