//! The household simulator and its agents.

use wasn::workload::agents::{AgentKind, End};
use wasn::workload::env::{Dynamics, Env};
use wasn::workload::tasks::{Cell, run_agents, run_cell};
use wasn::workload::world::{World, WorldParams};

fn quiet() -> Dynamics {
    Dynamics {
        p_move: 0.0,
        p_fp: 0.0,
        miss: 0.0,
        ..Dynamics::default()
    }
}

#[test]
fn the_same_seed_gives_the_same_worlds_and_results() {
    let a = World::generate(WorldParams::rooms(12, 9));
    let b = World::generate(WorldParams::rooms(12, 9));
    assert_eq!(a, b);
    assert_eq!(a.to_turtle(), b.to_turtle());
    assert_ne!(
        a.to_turtle(),
        World::generate(WorldParams::rooms(12, 10)).to_turtle()
    );
    let cell = Cell {
        rooms: 6,
        p_move: 0.3,
        p_fp: 0.2,
    };
    let strip = |v: Vec<wasn::workload::tasks::Summary>| {
        v.into_iter()
            .map(|mut s| {
                s.latency_p50_ms = 0.0;
                s.latency_p99_ms = 0.0;
                s
            })
            .collect::<Vec<_>>()
    };
    let x = strip(run_cell(cell, 8, 3, Dynamics::default()).unwrap());
    let y = strip(run_cell(cell, 8, 3, Dynamics::default()).unwrap());
    assert_eq!(x, y);
}

#[test]
fn the_oracle_is_never_beaten_on_cost() {
    let cell = Cell {
        rooms: 8,
        p_move: 0.5,
        p_fp: 0.3,
    };
    let results = run_agents(cell, 25, 4, Dynamics::default()).unwrap();
    let oracle = &results[&AgentKind::Oracle];
    for kind in AgentKind::ALL {
        for (i, r) in results[&kind].iter().enumerate() {
            if r.end == End::Success {
                assert!(
                    r.cost >= oracle[i].cost - 1e-9,
                    "{} beat the oracle in episode {i}: {} < {}",
                    kind.name(),
                    r.cost,
                    oracle[i].cost
                );
            }
        }
    }
}

#[test]
fn without_noise_or_moves_every_agent_but_the_sweep_matches_the_oracle() {
    let cell = Cell {
        rooms: 8,
        p_move: 0.0,
        p_fp: 0.0,
    };
    let results = run_agents(cell, 20, 2, quiet()).unwrap();
    let oracle = &results[&AgentKind::Oracle];
    assert!(oracle.iter().all(|r| r.end == End::Success));
    for kind in [
        AgentKind::Static,
        AgentKind::NoDummy,
        AgentKind::Dummy,
        AgentKind::Learning,
    ] {
        for (i, r) in results[&kind].iter().enumerate() {
            assert_eq!(r.end, End::Success, "{} failed episode {i}", kind.name());
        }
    }
    // The static planner goes straight there: the oracle's own cost.
    for (s, o) in results[&AgentKind::Static].iter().zip(oracle) {
        assert_eq!(s.cost, o.cost);
    }
}

fn perceptions(dynamics: Dynamics, seed: u64) -> (usize, usize) {
    let world = World::generate(WorldParams::rooms(10, 1));
    let recorded: Vec<usize> = world.objects.iter().map(|o| o.furniture).collect();
    let (mut detections, mut spurious) = (0, 0);
    for e in 0..200 {
        let mut env = Env::new(&world, &recorded, dynamics, seed + e);
        // Look where the target is recorded.
        let node = world.furniture[world.objects[env.target].furniture].node;
        env.goto(node);
        let p = env.perceive();
        detections += p.objects.len();
        spurious += usize::from(p.spurious);
    }
    (detections, spurious)
}

#[test]
fn each_perception_parameter_has_an_effect() {
    let base = quiet();
    let (d0, s0) = perceptions(base, 1);
    assert_eq!(s0, 0);
    // More false positives: more spurious detections.
    let (_, s1) = perceptions(Dynamics { p_fp: 0.5, ..base }, 1);
    assert!(s1 > 60, "{s1}");
    // A miss rate: fewer detections.
    let (d2, _) = perceptions(Dynamics { miss: 0.5, ..base }, 1);
    assert!(d2 < d0 * 3 / 4, "{d2} vs {d0}");
    // Moves: the target is less often where the KB says.
    let world = World::generate(WorldParams::rooms(10, 1));
    let recorded: Vec<usize> = world.objects.iter().map(|o| o.furniture).collect();
    let in_place = |p_move: f64| {
        (0..200)
            .filter(|&e| {
                let mut env = Env::new(&world, &recorded, Dynamics { p_move, ..base }, e);
                let node = world.furniture[world.objects[env.target].furniture].node;
                env.goto(node);
                env.target_in_view()
            })
            .count()
    };
    assert_eq!(in_place(0.0), 200);
    assert!(in_place(0.6) < 120);
}

#[test]
fn generated_knowledge_bases_pass_validate() {
    for rooms in [1, 5, 30] {
        let store = wasn::store::Store::in_memory().unwrap();
        let world = World::generate(WorldParams::rooms(rooms, rooms as u64));
        store.load_turtle("world.ttl", &world.to_turtle()).unwrap();
        let problems = store.validate().unwrap();
        assert!(problems.is_empty(), "{problems:?}");
    }
}
