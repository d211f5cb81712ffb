//! The household simulator, its executor and its agents.

use std::path::Path;
use std::process::Command;
use wasn::workload::agents::{AgentKind, End, run_nearest_sweep, run_oracle};
use wasn::workload::env::{Dynamics, Env, EpisodeSpec, recorded};
use wasn::workload::executor::{Action, Entity, Pointless, Refusal, Verdict};
use wasn::workload::household;
use wasn::workload::tasks::{Cell, Grid, HouseholdSetup, episodes, run_agents, run_cell};
use wasn::workload::world::{World, WorldParams};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn quiet() -> Dynamics {
    Dynamics {
        p_move: 0.0,
        p_fp: 0.0,
        p_confuse: 0.0,
        miss: 0.0,
        ..Dynamics::default()
    }
}

fn small_grid(seed: u64) -> Grid {
    Grid {
        rooms: vec![6],
        p_move: vec![0.3],
        p_fp: vec![0.2],
        p_confuse: vec![0.1],
        episodes: 8,
        household: HouseholdSetup {
            rooms: 6,
            episodes: 12,
            p_move: 0.2,
        },
        homes: Vec::new(),
        seed,
    }
}

fn cell(household: bool, rooms: usize, p_move: f64, p_fp: f64) -> Cell {
    Cell {
        household,
        rooms,
        p_move,
        p_fp,
        p_confuse: Dynamics::default().p_confuse,
    }
}

#[test]
fn the_same_seed_gives_the_same_worlds_and_tables() -> TestResult {
    let a = World::generate(WorldParams::rooms(12, 9));
    assert_eq!(a, World::generate(WorldParams::rooms(12, 9)));
    assert_ne!(
        a.to_turtle(),
        World::generate(WorldParams::rooms(12, 10)).to_turtle()
    );
    let strip = |v: Vec<wasn::workload::tasks::Summary>| {
        v.into_iter()
            .map(|mut s| {
                s.latency_p50_ms = 0.0;
                s.latency_p99_ms = 0.0;
                s
            })
            .collect::<Vec<_>>()
    };
    for household in [false, true] {
        let c = cell(household, 6, 0.3, 0.2);
        let x = strip(run_cell(c, &small_grid(3), Dynamics::default())?);
        let y = strip(run_cell(c, &small_grid(3), Dynamics::default())?);
        assert_eq!(x, y);
        let z = strip(run_cell(c, &small_grid(4), Dynamics::default())?);
        assert_ne!(x, z, "another seed, another table");
    }
    Ok(())
}

#[test]
fn the_oracle_is_never_beaten_on_cost() -> TestResult {
    let c = cell(false, 8, 0.5, 0.3);
    let grid = Grid {
        episodes: 20,
        ..small_grid(4)
    };
    let (world, specs) = episodes(c, &grid, Dynamics::default());
    let results = run_agents(&world, &specs, c.dynamics(Dynamics::default()), &[])?;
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
    Ok(())
}

#[test]
fn without_noise_or_moves_the_engine_and_the_planners_find_the_target() -> TestResult {
    let c = Cell {
        p_confuse: 0.0,
        ..cell(false, 8, 0.0, 0.0)
    };
    let grid = Grid {
        episodes: 15,
        ..small_grid(2)
    };
    let (world, specs) = episodes(c, &grid, quiet());
    let results = run_agents(&world, &specs, quiet(), &[])?;
    let oracle = &results[&AgentKind::Oracle];
    for kind in [
        AgentKind::Static,
        AgentKind::NearestSweep,
        AgentKind::Greedy,
        AgentKind::NoDummy,
        AgentKind::Dummy,
        AgentKind::Learning,
        AgentKind::Oracle,
    ] {
        let rs = &results[&kind];
        let wins = rs.iter().filter(|r| r.end == End::Success).count();
        if kind.is_engine() {
            // The engine's failures and refused recommendations are what the
            // benchmark measures; in a truthful house it still finds most.
            assert!(
                wins * 5 >= rs.len() * 4,
                "{}: {wins} of {}",
                kind.name(),
                rs.len()
            );
        } else {
            assert_eq!(wins, rs.len(), "{}", kind.name());
            assert!(rs.iter().all(|r| r.infeasible + r.pointless == 0));
        }
    }
    // Straight to the recorded place: the oracle's own cost.
    for kind in [AgentKind::Static, AgentKind::NearestSweep] {
        for (s, o) in results[&kind].iter().zip(oracle) {
            assert_eq!(s.cost, o.cost, "{}", kind.name());
        }
    }
    Ok(())
}

/// Over 300 looks at the target's recorded place: (detections, reports of
/// objects not in view, reports of the target while it is not in view).
fn perceptions(dynamics: Dynamics) -> (usize, usize, usize) {
    let world = World::generate(WorldParams::rooms(10, 1));
    let (mut detections, mut lies, mut false_target) = (0, 0, 0);
    for e in 0..300 {
        let spec = EpisodeSpec::independent(&world, dynamics, e);
        let mut env = Env::new(&world, &spec, dynamics);
        let node = env.recorded_node(env.target);
        env.execute(Action::Goto, Some(Entity::Node(node)));
        let p = env.perceive();
        detections += p.objects.len();
        lies += p.objects.iter().filter(|&&o| !env.visible(o)).count() + p.features.len();
        false_target += usize::from(p.objects.contains(&env.target) && !env.target_in_view());
    }
    (detections, lies, false_target)
}

#[test]
fn each_perception_parameter_has_an_effect() {
    let base = quiet();
    let (d0, l0, f0) = perceptions(base);
    assert_eq!((l0, f0), (0, 0));
    let (_, l1, _) = perceptions(Dynamics { p_fp: 0.5, ..base });
    assert!(l1 > 80, "spurious detections: {l1}");
    // All spurious detections near the path, none of them feature sets.
    let (_, l2, _) = perceptions(Dynamics {
        p_fp: 0.5,
        fp_known: 0.0,
        ..base
    });
    assert!(l2 > 80, "{l2}");
    let (d3, _, _) = perceptions(Dynamics { miss: 0.5, ..base });
    assert!(d3 < d0 * 3 / 4, "{d3} vs {d0}");
    // Look-alikes: objects reported that are not in view, the target among
    // them while it is elsewhere.
    let (_, l4, f4) = perceptions(Dynamics {
        p_confuse: 0.8,
        p_move: 0.5,
        ..base
    });
    assert!(l4 > 100 && f4 > 0, "{l4} {f4}");
}

#[test]
fn each_move_parameter_has_an_effect() {
    let world = World::generate(WorldParams::rooms(10, 1));
    let count = |d: Dynamics, pick: &dyn Fn(&EpisodeSpec) -> bool| {
        (0..300)
            .filter(|&e| pick(&EpisodeSpec::independent(&world, d, e)))
            .count()
    };
    let moved = |s: &EpisodeSpec| s.target_moved(&world);
    assert_eq!(count(quiet(), &moved), 0);
    let d = Dynamics {
        p_move: 0.6,
        ..quiet()
    };
    assert!(count(d, &moved) > 120);
    let hidden = |s: &EpisodeSpec| s.truth[s.target].behind.is_some();
    let same_room = |s: &EpisodeSpec| {
        world.furniture[s.truth[s.target].furniture].room
            == world.furniture[world.objects[s.target].furniture].room
    };
    let none_behind = Dynamics {
        move_behind: 0.0,
        ..d
    };
    assert_eq!(count(none_behind, &hidden), 0);
    assert!(
        count(
            Dynamics {
                move_behind: 1.0,
                ..d
            },
            &hidden
        ) > 50
    );
    let far = Dynamics {
        move_same_room: 0.0,
        ..none_behind
    };
    assert!(count(far, &same_room) < count(none_behind, &same_room));
}

#[test]
fn in_a_household_what_moved_stays_moved_along_the_habits() {
    let world = World::generate(WorldParams::rooms(12, 5));
    let habits = household::habits(&world, 5);
    let d = Dynamics {
        p_move: 0.1,
        ..Dynamics::default()
    };
    let seq = household::sequence(&world, d, 60, 5);
    assert_eq!(seq, household::sequence(&world, d, 60, 5));
    let start = recorded(&world);
    let mut changed_per_step = Vec::new();
    let mut prev = &start;
    for spec in &seq {
        for (o, p) in spec.truth.iter().enumerate() {
            assert!(
                habits[o].places.iter().any(|&(f, _)| f == p.furniture),
                "object {o} is off its habits"
            );
        }
        changed_per_step.push(
            (spec.truth.iter().zip(prev.iter()))
                .filter(|(a, b)| a.furniture != b.furniture)
                .count(),
        );
        prev = &spec.truth;
    }
    // Some move each time, most stay: the truth persists.
    let n = world.objects.len();
    let total: usize = changed_per_step.iter().sum();
    assert!(total > 0 && total < n * 60 / 5, "{total} of {}", n * 60);
    let drift = |spec: &EpisodeSpec| {
        (spec.truth.iter().zip(&start))
            .filter(|(a, b)| a.furniture != b.furniture)
            .count()
    };
    assert!(drift(&seq[59]) > drift(&seq[0]), "the drift accumulates");
    // A rate of zero keeps the house as recorded.
    let still = household::sequence(&world, Dynamics { p_move: 0.0, ..d }, 10, 5);
    assert!(still.iter().all(|s| s.truth == start));
    for h in &habits {
        let sum: f64 = h.places.iter().map(|p| p.1).sum();
        assert!((sum - 1.0).abs() < 1e-9 && (1..=3).contains(&h.places.len()));
    }
}

#[test]
fn the_executor_refuses_infeasible_actions_and_flags_pointless_ones() {
    let world = World::generate(WorldParams::rooms(10, 1));
    let spec = EpisodeSpec::independent(&world, quiet(), 7);
    let mut env = Env::new(&world, &spec, quiet());
    let at = env.at;
    let here = world.nodes[at].room;
    let far_furniture = (0..world.furniture.len())
        .find(|&f| world.furniture[f].room != here && !world.furniture[f].objects.is_empty())
        .expect("furniture with objects in another room");
    let far_object = world.furniture[far_furniture].objects[0];
    let before = (env.cost, env.at);
    let v = env.execute(Action::LookAround, Some(Entity::Furniture(far_furniture)));
    assert_eq!(v, Verdict::Infeasible(Refusal::NotInView));
    assert_eq!((env.steps, env.infeasible), (1, 1));
    assert_eq!((env.cost, env.at), (before.0 + 1.0, before.1));
    let v = env.execute(Action::Recognize, Some(Entity::Object(far_object)));
    assert_eq!(v, Verdict::Infeasible(Refusal::NotInView));
    assert_eq!(
        env.execute(Action::Goto, None),
        Verdict::Infeasible(Refusal::UnknownTarget)
    );
    assert_eq!(
        env.execute(Action::Other, Some(Entity::Node(at))),
        Verdict::Infeasible(Refusal::NotAnAction)
    );
    assert_eq!(
        env.execute(Action::Goto, Some(Entity::Node(at))),
        Verdict::Pointless(Pointless::GotoHere)
    );
    assert_eq!(
        env.execute(Action::Localize, Some(Entity::Node(at))),
        Verdict::Pointless(Pointless::Localize)
    );
    assert_eq!(
        env.execute(Action::Recognize, Some(Entity::Room(here))),
        Verdict::Pointless(Pointless::RecognizeStructure)
    );
    env.perceive();
    assert_eq!(
        env.execute(Action::LookAround, Some(Entity::Room(here))),
        Verdict::Done
    );
    assert_eq!(
        env.execute(Action::LookAround, Some(Entity::Room(here))),
        Verdict::Pointless(Pointless::Repeated)
    );
    assert_eq!((env.infeasible, env.pointless), (4, 4));
    assert_eq!(env.at, at, "nothing moved the robot");
    // goto resolves furniture to the node it is seen from.
    let v = env.execute(Action::Goto, Some(Entity::Furniture(far_furniture)));
    assert_eq!(v, Verdict::Done);
    assert_eq!(env.at, world.furniture[far_furniture].node);
}

#[test]
fn a_goto_back_to_a_searched_node_is_pointless_through_any_alias() {
    let world = World::generate(WorldParams::rooms(10, 1));
    let spec = EpisodeSpec::independent(&world, quiet(), 7);
    // A node with furniture, and another node to leave it for.
    let home = (0..world.nodes.len())
        .find(|&n| world.furniture.iter().filter(|f| f.node == n).count() >= 2)
        .expect("a node with two pieces of furniture");
    let away = (0..world.nodes.len())
        .find(|&n| n != home)
        .expect("two nodes");
    let seen: Vec<usize> = (0..world.furniture.len())
        .filter(|&f| world.furniture[f].node == home)
        .collect();
    let room = world.nodes[home].room;
    let visit = |looks: usize| {
        let mut env = Env::new(&world, &spec, quiet());
        env.execute(Action::Goto, Some(Entity::Node(home)));
        for &f in &seen[..looks] {
            env.perceive();
            assert_eq!(
                env.execute(Action::LookAround, Some(Entity::Furniture(f))),
                Verdict::Done
            );
        }
        env.execute(Action::Goto, Some(Entity::Node(away)));
        env
    };
    // Stood at and every piece of furniture looked around: searched.
    for back in [Entity::Node(home), Entity::Furniture(seen[0])] {
        let mut env = visit(seen.len());
        assert!(env.searched(home));
        assert_eq!(
            env.execute(Action::Goto, Some(back)),
            Verdict::Pointless(Pointless::Revisit)
        );
    }
    // Through its room, when the room's nearest node is that one.
    let mut env = visit(seen.len());
    if env.node_of(Entity::Room(room)) == home {
        assert_eq!(
            env.execute(Action::Goto, Some(Entity::Room(room))),
            Verdict::Pointless(Pointless::Revisit)
        );
    }
    // A piece of furniture left unlooked: going back can still help.
    let mut env = visit(seen.len() - 1);
    assert!(!env.searched(home));
    assert_eq!(
        env.execute(Action::Goto, Some(Entity::Node(home))),
        Verdict::Done
    );
}

#[test]
fn the_nearest_sweep_starts_at_the_recorded_place_and_the_oracle_looks_behind() {
    let world = World::generate(WorldParams::rooms(10, 3));
    let d = Dynamics {
        p_move: 0.7,
        move_behind: 1.0,
        ..quiet()
    };
    let mut hidden = 0;
    for e in 0..40 {
        let spec = EpisodeSpec::independent(&world, d, e);
        hidden += usize::from(spec.truth[spec.target].behind.is_some());
        assert_eq!(
            run_oracle(&mut Env::new(&world, &spec, d)).end,
            End::Success
        );
        let r = run_nearest_sweep(&mut Env::new(&world, &spec, d));
        assert_ne!(r.end, End::WrongDeclaration, "episode {e}");
    }
    assert!(hidden > 5, "{hidden}");
}

fn python() -> std::path::PathBuf {
    let python = wasn::workload::tools::python();
    let ok = Command::new(&python)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        ok,
        "python3 is missing: run `bash scripts/setup-tests.sh` to test the exported worlds"
    );
    python
}

fn check(dir: &Path) -> std::process::Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/pomdp_search.py");
    Command::new(python())
        .arg(script)
        .arg("--check")
        .arg(dir)
        .output()
        .expect("python3 runs")
}

#[test]
fn exported_worlds_load_in_the_python_reader() -> TestResult {
    let tmp = tempfile::tempdir()?;
    let grid = small_grid(6);
    for c in grid.cells() {
        let (world, specs) = episodes(c, &grid, Dynamics::default());
        let dir = tmp.path().join(c.label());
        wasn::workload::export::write_cell(
            &dir,
            &c,
            &world,
            &specs,
            c.dynamics(Dynamics::default()),
        )?;
        let out = check(&dir);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{text}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            text.contains(&format!("ok: {} episodes", specs.len())),
            "{text}"
        );
    }
    // The reader rejects what breaks the format.
    let dir = tmp.path().join(grid.cells()[0].label());
    let truth = dir.join("truth-000.json");
    let text = std::fs::read_to_string(&truth)?.replace("\"target\":", "\"tar\":");
    std::fs::write(&truth, text)?;
    let out = check(&dir);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing 'target'"));
    Ok(())
}

#[test]
fn generated_knowledge_bases_pass_validate() -> TestResult {
    for rooms in [1, 5, 30] {
        let store = wasn::store::Store::in_memory()?;
        let world = World::generate(WorldParams::rooms(rooms, rooms as u64));
        store.load_turtle("world.ttl", &world.to_turtle())?;
        let problems = store.validate()?;
        assert!(problems.is_empty(), "{problems:?}");
    }
    Ok(())
}

#[test]
fn a_wide_frame_adds_detections_and_leaves_the_identity_events_as_they_were() {
    use wasn::workload::detector::Perception;
    let world = World::generate(WorldParams::rooms(10, 3));
    let dynamics = Dynamics {
        perception: Perception::Detections,
        ..Dynamics::default()
    };
    for e in 0..40 {
        let spec = EpisodeSpec::independent(&world, dynamics, e);
        let mut plain = Env::new(&world, &spec, dynamics);
        let mut wide = Env::new(&world, &spec, dynamics).with_frame(20);
        let (p, w) = (plain.perceive(), wide.perceive());
        assert_eq!(p.objects, w.objects, "the same things are recognised");
        assert_eq!(p.features, w.features);
        assert_eq!(w.detections.len(), p.detections.len().max(20));
        assert_eq!(w.detections[..p.detections.len()], p.detections[..]);
        assert!(w.detections.iter().all(|d| !d.hypotheses.is_empty()));
    }
}

#[test]
fn with_detections_the_planners_find_the_target_by_its_class() -> TestResult {
    use wasn::workload::detector::Perception;
    let c = Cell {
        p_confuse: 0.0,
        ..cell(false, 8, 0.0, 0.0)
    };
    let grid = Grid {
        episodes: 15,
        ..small_grid(2)
    };
    let detections = Dynamics {
        perception: Perception::Detections,
        ..quiet()
    };
    let (world, specs) = episodes(c, &grid, detections);
    let only = [
        AgentKind::Static,
        AgentKind::NearestSweep,
        AgentKind::Greedy,
    ];
    let results = run_agents(&world, &specs, detections, &only)?;
    for kind in only {
        let rs = &results[&kind];
        let wins = rs.iter().filter(|r| r.end == End::Success).count();
        // A right class scores below acceptance now and then.
        assert!(
            wins + 1 >= rs.len(),
            "{}: {wins} of {}",
            kind.name(),
            rs.len()
        );
        assert!(rs.iter().all(|r| r.infeasible == 0), "{}", kind.name());
    }
    Ok(())
}

#[test]
fn a_wasn_believes_its_records_then_what_its_robot_saw_after_things_moved() -> TestResult {
    use wasn::workload::{beliefs, fleet};
    let episodes = 30;
    let params = fleet::FleetParams {
        rooms: 6,
        seed: 3,
        robots: 1,
        seconds: 1e9,
        max_episodes: episodes,
        skip: 0,
        share_every_cycle: true,
        sample_beliefs: true,
        p_move: 0.3,
        act_ms: 0.0,
        answer_first: false,
    };
    let world = fleet::world(&params);
    let store = wasn::store::Store::in_memory()?;
    store.load_turtle("world.ttl", &world.to_turtle())?;
    let as_recorded: Vec<_> = recorded(&world)
        .iter()
        .map(|p| Some(world.furniture[p.furniture].node))
        .collect();
    assert_eq!(beliefs::believed(&store, &world)?, as_recorded);
    let run = fleet::run_robot(&store, &params, 0)?;
    assert_eq!(run.beliefs.len(), episodes, "one sample an episode");
    let learnt = fleet::belief_tally(&params, std::slice::from_ref(&run.beliefs), episodes);
    // A wASN that never changes notices only the moves back to the record.
    let frozen = fleet::belief_tally(&params, &[Vec::new()], episodes);
    assert_eq!(learnt.moves, frozen.moves);
    assert!(learnt.moves > 0);
    assert!(
        learnt.noticed > frozen.noticed,
        "{learnt:?} against {frozen:?}"
    );
    Ok(())
}

#[test]
fn a_robot_that_takes_time_to_act_makes_the_same_episodes_as_one_that_does_not() -> TestResult {
    use wasn::workload::fleet;
    let params = fleet::FleetParams {
        rooms: 6,
        seed: 2,
        robots: 1,
        seconds: 1e9,
        max_episodes: 4,
        skip: 0,
        share_every_cycle: true,
        sample_beliefs: false,
        p_move: 0.3,
        act_ms: 0.0,
        answer_first: false,
    };
    let run = |act_ms: f64| -> Result<fleet::RobotRun, Box<dyn std::error::Error>> {
        let store = wasn::store::Store::in_memory()?;
        store.load_turtle("world.ttl", &fleet::world(&params).to_turtle())?;
        let params = fleet::FleetParams { act_ms, ..params };
        Ok(fleet::run_robot(&store, &params, 0)?)
    };
    let (flat, paced) = (run(0.0)?, run(10.0)?);
    assert_eq!(flat.episodes, 4);
    assert_eq!(
        (flat.successes, flat.steps, flat.cost.to_bits()),
        (paced.successes, paced.steps, paced.cost.to_bits())
    );
    assert_eq!(flat.latencies_ms.len(), paced.latencies_ms.len());
    // The robot acts between its requests, outside the time it measures
    // them by.
    let asking: f64 = paced.latencies_ms.iter().sum::<f64>() / 1e3;
    assert!(paced.seconds - asking >= paced.latencies_ms.len() as f64 * 10e-3);
    Ok(())
}
