//! The task benchmark's persistent household (`wasn bench tasks`) for
//! Python: the same worlds, episodes, executor and costs, one episode at a
//! time. `python/wasn/sim.py` puts Gymnasium's `Env` API on it.
//!
//! Architecture invariant: the episodes come from `tasks::episodes` with
//! the benchmark's own grid and dynamics, so a seed gives the Rust
//! benchmark's episodes; actions go through `Env::execute`, the
//! benchmark's executor.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::Arc;
use wasn::workload::agents;
use wasn::workload::env::{Dynamics, Env, EpisodeSpec, Percept};
use wasn::workload::executor::{Action, Directory, Entity, Verdict};
use wasn::workload::tasks::{Cell, Grid, episodes};
use wasn::workload::world::World;

type EpisodeEnv<'w> = Env<'w>;

self_cell::self_cell!(
    /// One episode's environment and the world it runs in.
    struct EnvCell {
        owner: Arc<World>,
        #[not_covariant]
        dependent: EpisodeEnv,
    }
);

/// A persistent household of `rooms` rooms: the benchmark's world for
/// that size and seed, and its sequence of `episodes` episodes.
#[pyclass(unsendable, module = "wasn._wasn")]
pub struct Household {
    cell: Cell,
    world: Arc<World>,
    specs: Vec<EpisodeSpec>,
    dynamics: Dynamics,
    directory: Directory,
    episode: usize,
    env: Option<EnvCell>,
}

/// A percept as Python reads it: (node, objects reported, feature sets).
type Seen = (usize, Vec<usize>, Vec<Vec<String>>);

fn percept(env: &Env<'_>, p: &Percept) -> Seen {
    (env.at, p.objects.clone(), p.features.clone())
}

fn entity_of(world: &World, kind: &str, index: usize) -> PyResult<Entity> {
    let (len, e) = match kind {
        "room" => (world.rooms.len(), Entity::Room(index)),
        "node" => (world.nodes.len(), Entity::Node(index)),
        "furniture" => (world.furniture.len(), Entity::Furniture(index)),
        "object" => (world.objects.len(), Entity::Object(index)),
        other => {
            return Err(PyValueError::new_err(format!(
                "unknown entity kind {other:?}"
            )));
        }
    };
    if index >= len {
        return Err(PyValueError::new_err(format!(
            "no {kind} {index} (there are {len})"
        )));
    }
    Ok(e)
}

#[pymethods]
impl Household {
    /// The benchmark's household for `seed` (`wasn bench tasks --seed`):
    /// 40 rooms is its headline household, another size one of its small
    /// homes; `episodes` of them.
    #[new]
    #[pyo3(signature = (seed = 1, rooms = 40, episodes = 200))]
    fn new(seed: u64, rooms: usize, episodes: usize) -> PyResult<Self> {
        if rooms == 0 || episodes == 0 {
            return Err(PyValueError::new_err("rooms and episodes must be positive"));
        }
        let mut grid = Grid::full(seed);
        grid.household.episodes = episodes;
        if rooms != grid.household.rooms && !grid.homes.contains(&rooms) {
            grid.homes.push(rooms);
        }
        let cell = grid
            .cells()
            .into_iter()
            .find(|c| c.household && c.rooms == rooms)
            .ok_or_else(|| PyValueError::new_err(format!("no household of {rooms} rooms")))?;
        let dynamics = cell.dynamics(Dynamics::default());
        // A world too small to hold an object has no episode to draw.
        let drawn = std::panic::catch_unwind(|| self::episodes(cell, &grid, Dynamics::default()));
        let (world, specs) = drawn.map_err(|_| {
            PyValueError::new_err(format!(
                "the household of {rooms} rooms for seed {seed} has no episodes to draw (too small)"
            ))
        })?;
        let directory = Directory::new(&world);
        Ok(Self {
            cell,
            world: Arc::new(world),
            specs,
            dynamics,
            directory,
            episode: 0,
            env: None,
        })
    }

    /// Episodes in the sequence.
    fn __len__(&self) -> usize {
        self.specs.len()
    }

    /// Sizes: (rooms, nodes, furniture, objects).
    fn sizes(&self) -> (usize, usize, usize, usize) {
        let w = &self.world;
        (
            w.rooms.len(),
            w.nodes.len(),
            w.furniture.len(),
            w.objects.len(),
        )
    }

    /// The step budget of an episode.
    fn budget(&self) -> usize {
        self.dynamics.budget
    }

    /// The IRI of an entity (`room`, `node`, `furniture`, `object`).
    fn iri(&self, kind: &str, index: usize) -> PyResult<String> {
        entity_of(&self.world, kind, index)?;
        Ok(match kind {
            "room" => World::room_iri(index),
            "node" => World::node_iri(index),
            "furniture" => World::furniture_iri(index),
            _ => World::object_iri(index),
        })
    }

    /// The entity an IRI names: (kind, index), or none.
    fn resolve(&self, iri: &str) -> Option<(&'static str, usize)> {
        self.directory.resolve(iri).map(|e| match e {
            Entity::Room(i) => ("room", i),
            Entity::Node(i) => ("node", i),
            Entity::Furniture(i) => ("furniture", i),
            Entity::Object(i) => ("object", i),
        })
    }

    /// The knowledge base of the world, as authored (Turtle 1.2).
    fn turtle(&self) -> String {
        self.world.to_turtle()
    }

    /// Starts episode `episode`: (target, start node, recorded node of the
    /// target, the first percept as (node, objects, feature sets)).
    fn start(&mut self, episode: usize) -> PyResult<(usize, usize, usize, Seen)> {
        let spec = self.specs.get(episode).ok_or_else(|| {
            PyValueError::new_err(format!(
                "no episode {episode} (there are {})",
                self.specs.len()
            ))
        })?;
        let dynamics = self.dynamics;
        let mut cell = EnvCell::new(Arc::clone(&self.world), |w| Env::new(w, spec, dynamics));
        let out = cell.with_dependent_mut(|_, env| {
            let p = env.perceive();
            (
                env.target,
                env.at,
                env.recorded_node(env.target),
                percept(env, &p),
            )
        });
        self.episode = episode;
        self.env = Some(cell);
        Ok(out)
    }

    /// Carries out `action` (`goto`, `lookAround`, `recognizeObject`,
    /// `localize`) on an entity, as the benchmark's executor does: the
    /// verdict (`Done`, `Pointless(…)`, `Infeasible(…)`) and the next
    /// percept (the last one again after a refusal).
    #[pyo3(signature = (action, kind = None, index = 0))]
    fn act(&mut self, action: &str, kind: Option<&str>, index: usize) -> PyResult<(String, Seen)> {
        let action = match action {
            "goto" => Action::Goto,
            "lookAround" => Action::LookAround,
            "recognizeObject" => Action::Recognize,
            "localize" => Action::Localize,
            other => return Err(PyValueError::new_err(format!("unknown action {other:?}"))),
        };
        let target = match kind {
            Some(k) => Some(entity_of(&self.world, k, index)?),
            None => None,
        };
        let cell = self.env_mut()?;
        Ok(cell.with_dependent_mut(|_, env| {
            let verdict = env.execute(action, target);
            let p = match verdict {
                Verdict::Infeasible(_) => env.last_percept.clone(),
                _ => env.perceive(),
            };
            (format!("{verdict:?}"), percept(env, &p))
        }))
    }

    /// Whether the target is truly in view (a declaration now succeeds).
    fn target_in_view(&mut self) -> PyResult<bool> {
        Ok(self
            .env_mut()?
            .with_dependent(|_, env| env.target_in_view()))
    }

    /// The episode so far: (cost, steps, epistemic, infeasible, pointless,
    /// budget spent).
    fn counters(&mut self) -> PyResult<(f64, usize, usize, usize, usize, bool)> {
        Ok(self.env_mut()?.with_dependent(|_, env| {
            (
                env.cost,
                env.steps,
                env.epistemic,
                env.infeasible,
                env.pointless,
                env.exhausted(),
            )
        }))
    }

    /// The hidden truth of episode `episode`: each object's (furniture,
    /// the object it is hidden behind).
    fn truth(&self, episode: usize) -> PyResult<Vec<(usize, Option<usize>)>> {
        let spec = self
            .specs
            .get(episode)
            .ok_or_else(|| PyValueError::new_err(format!("no episode {episode}")))?;
        Ok(spec.truth.iter().map(|p| (p.furniture, p.behind)).collect())
    }

    /// What the robot knows of episode `episode`, as `wasn bench tasks
    /// --export-worlds` writes it (`wasn-episode/1` JSON).
    fn episode_json(&self, episode: usize) -> PyResult<String> {
        let spec = self
            .specs
            .get(episode)
            .ok_or_else(|| PyValueError::new_err(format!("no episode {episode}")))?;
        wasn::workload::export::episode_text(&self.world, &self.cell, spec, episode, self.dynamics)
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Whether the target of episode `episode` is not where the knowledge
    /// base records it.
    fn moved(&self, episode: usize) -> PyResult<bool> {
        let spec = self
            .specs
            .get(episode)
            .ok_or_else(|| PyValueError::new_err(format!("no episode {episode}")))?;
        Ok(spec.target_moved(&self.world))
    }

    /// The oracle's cost on episode `episode` (the benchmark's cost
    /// reference).
    fn oracle_cost(&self, episode: usize) -> PyResult<f64> {
        let spec = self
            .specs
            .get(episode)
            .ok_or_else(|| PyValueError::new_err(format!("no episode {episode}")))?;
        let mut env = Env::new(&self.world, spec, self.dynamics);
        Ok(agents::run_oracle(&mut env).cost)
    }
}

impl Household {
    fn env_mut(&mut self) -> PyResult<&mut EnvCell> {
        self.env
            .as_mut()
            .ok_or_else(|| PyValueError::new_err("no episode started: call reset() first"))
    }
}
