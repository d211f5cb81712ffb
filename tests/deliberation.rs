//! The bounded initial deliberation (`docs/algorithm.md`, "Bounded
//! deliberation"): the same subgoals and the same episodes as over the
//! whole wASN's snapshot, after reading a small part of the store.

use oxigraph::model::NamedNode;
use wasn::engine::{Config, Engine, Goal, Observation, Scope};
use wasn::session::Session;
use wasn::store::Store;
use wasn::workload::engine_agent::run_engine;
use wasn::workload::env::{Dynamics, Env};
use wasn::workload::executor::Directory;
use wasn::workload::tasks::{Cell, Grid, HouseholdSetup, episodes};
use wasn::workload::world::{World, WorldParams};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn config(scope: Scope) -> Config {
    Config {
        deliberation_scope: scope,
        ..Config::default()
    }
}

fn iri(s: String) -> NamedNode {
    NamedNode::new(s).expect("generated IRIs are valid")
}

/// Starts an episode for about `count` objects spread over the world,
/// each from the first node of a room `k` rooms on
/// (`k` counting the starts), and returns each start's subgoals and first
/// answer as JSON.
fn starts(
    store: &Store,
    world: &World,
    scope: Scope,
    count: usize,
) -> Result<Vec<String>, Box<dyn std::error::Error>> {
    let mut engine = Engine::new(store, config(scope))?;
    let mut out = Vec::new();
    let stride = (world.objects.len() / count).max(1);
    for (k, target) in (0..world.objects.len()).step_by(stride).enumerate() {
        let room = world.furniture[world.objects[target].furniture].room;
        let start = world.rooms[(room + k) % world.rooms.len()][0];
        let at = Observation {
            at: Some(iri(World::node_iri(start))),
            ..Observation::default()
        };
        let goal = Goal {
            target: iri(World::object_iri(target)),
            action: None,
        };
        let (episode, step) = engine.start(
            iri(format!("urn:wasn:episode:scope{k}")),
            &goal,
            &at,
            "2026-01-01T00:00:00Z",
            None,
        )?;
        let subgoals: Vec<String> = episode
            .subgoals()
            .iter()
            .map(|s| s.as_str().to_owned())
            .collect();
        out.push(serde_json::to_string(&(subgoals, &step))?);
    }
    Ok(out)
}

#[test]
fn the_bounded_region_gives_the_whole_wasns_subgoals() -> TestResult {
    for (rooms, seed) in [(8, 1), (40, 2), (120, 3)] {
        let world = World::generate(WorldParams::rooms(rooms, seed));
        let store = Store::in_memory()?;
        store.load_turtle("world.ttl", &world.to_turtle())?;
        let whole = starts(&store, &world, Scope::Whole, 30)?;
        let bounded = starts(&store, &world, Scope::Bounded, 30)?;
        assert_eq!(whole.len(), bounded.len());
        for (w, b) in whole.iter().zip(&bounded) {
            assert_eq!(w, b, "{rooms} rooms, seed {seed}");
        }
        // Not vacuous: most starts have a chain to compare.
        let chained = whole.iter().filter(|s| !s.starts_with("[[]")).count();
        assert!(chained * 2 > whole.len(), "{chained} of {}", whole.len());
    }
    Ok(())
}

/// Every weight of `world` set to `w`: every hop costs the same, so equal
/// ways abound (the extra doors close loops) and only the tie rules tell
/// the chains apart.
fn with_equal_weights(world: &World, w: &str) -> Result<String, Box<dyn std::error::Error>> {
    use oxigraph::model::{Literal, Quad, Term, vocab::xsd};
    let weight = wasn::vocab::wasn::WEIGHT;
    let quads: Vec<Quad> = world
        .to_quads()
        .into_iter()
        .map(|q| {
            if q.predicate == weight {
                let object = Term::from(Literal::new_typed_literal(w, xsd::DECIMAL));
                Quad::new(q.subject, q.predicate, object, q.graph_name)
            } else {
                q
            }
        })
        .collect();
    let mut out = Vec::new();
    wasn::rdf_io::write_turtle(&quads, &[], &mut out)?;
    Ok(String::from_utf8(out)?)
}

#[test]
fn the_bounded_region_gives_the_whole_wasns_subgoals_when_ways_tie() -> TestResult {
    for (rooms, seed, w) in [(60, 5, "1.0"), (200, 6, "0.9")] {
        let world = World::generate(WorldParams {
            extra_door: 0.6,
            ..WorldParams::rooms(rooms, seed)
        });
        let store = Store::in_memory()?;
        store.load_turtle("world.ttl", &with_equal_weights(&world, w)?)?;
        let whole = starts(&store, &world, Scope::Whole, 24)?;
        let bounded = starts(&store, &world, Scope::Bounded, 24)?;
        assert_eq!(whole, bounded, "{rooms} rooms, weights {w}");
        let chained = whole.iter().filter(|s| !s.starts_with("[[]")).count();
        assert!(chained * 2 > whole.len(), "{chained} of {}", whole.len());
    }
    Ok(())
}

#[test]
fn a_bounded_start_reads_a_small_part_of_a_large_wasn() -> TestResult {
    let world = World::generate(WorldParams::rooms(400, 4));
    let store = Store::in_memory()?;
    store.load_turtle("world.ttl", &world.to_turtle())?;
    let nodes = world.objects.len() + world.furniture.len() + world.rooms.len();
    let mut bounded = Engine::new(&store, config(Scope::Bounded))?;
    let target = world.objects.len() / 2;
    let room = world.furniture[world.objects[target].furniture].room;
    let at = Observation {
        at: Some(iri(World::node_iri(world.rooms[room.saturating_sub(1)][0]))),
        ..Observation::default()
    };
    let goal = Goal {
        target: iri(World::object_iri(target)),
        action: None,
    };
    let (episode, _) = bounded.start(
        iri("urn:wasn:episode:b".into()),
        &goal,
        &at,
        "2026-01-01T00:00:00Z",
        None,
    )?;
    assert!(!episode.subgoals().is_empty(), "a chain was found");
    let reads = bounded.reads();
    assert_eq!(reads.snapshot_nodes, None, "no whole-wASN snapshot");
    assert!(
        reads.neighbour_lists * 20 < nodes,
        "{} of {nodes} nodes read",
        reads.neighbour_lists
    );
    let mut whole = Engine::new(&store, config(Scope::Whole))?;
    whole.start(
        iri("urn:wasn:episode:w".into()),
        &goal,
        &at,
        "2026-01-01T00:00:00Z",
        None,
    )?;
    assert!(whole.reads().snapshot_nodes.unwrap_or(0) > nodes / 2);
    Ok(())
}

/// Runs the episodes of a cell with one scope and returns each result
/// without its latencies.
fn run(
    cell: Cell,
    grid: &Grid,
    scope: Scope,
    learns: bool,
) -> Result<Vec<String>, Box<dyn std::error::Error>> {
    let dynamics = Dynamics::default();
    let (world, specs) = episodes(cell, grid, dynamics);
    let store = Store::in_memory()?;
    store.load_turtle("world.ttl", &world.to_turtle())?;
    let mut session = Session::new(Engine::new(&store, config(scope))?, learns)?;
    let directory = Directory::new(&world);
    let mut out = Vec::new();
    for spec in &specs {
        let mut env = Env::new(&world, spec, cell.dynamics(dynamics));
        let mut r = run_engine(&mut session, &directory, &mut env)?;
        r.latencies_ms.clear();
        out.push(serde_json::to_string(&r)?);
    }
    Ok(out)
}

#[test]
fn episodes_and_learning_are_the_same_under_both_scopes() -> TestResult {
    let grid = Grid {
        rooms: vec![8],
        p_move: vec![0.3],
        p_fp: vec![0.2],
        p_confuse: vec![0.1],
        episodes: 12,
        household: HouseholdSetup {
            rooms: 10,
            episodes: 30,
            p_move: 0.2,
        },
        homes: Vec::new(),
        seed: 7,
    };
    let independent = Cell {
        household: false,
        rooms: 8,
        p_move: 0.3,
        p_fp: 0.2,
        p_confuse: 0.1,
    };
    let household = Cell {
        household: true,
        rooms: 10,
        p_move: 0.2,
        p_fp: 0.2,
        p_confuse: 0.1,
    };
    for (cell, learns) in [(independent, false), (household, true)] {
        let whole = run(cell, &grid, Scope::Whole, learns)?;
        let bounded = run(cell, &grid, Scope::Bounded, learns)?;
        assert_eq!(whole, bounded);
        assert!(!whole.is_empty());
    }
    Ok(())
}
