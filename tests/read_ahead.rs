//! Reading ahead between requests (`Session::read_ahead`, docs/algorithm.md
//! "Reading ahead"): the same episodes, and cycles that find in the cache
//! what they would have read from the store.

use wasn::engine::{Config, Engine};
use wasn::session::Session;
use wasn::store::Store;
use wasn::workload::engine_agent::run_engine_with;
use wasn::workload::env::{Dynamics, Env, EpisodeSpec};
use wasn::workload::executor::Directory;
use wasn::workload::world::{World, WorldParams};

type TestResult = Result<(), Box<dyn std::error::Error>>;

#[test]
fn reading_ahead_changes_no_episode_and_moves_reads_out_of_the_cycles() -> TestResult {
    let world = World::generate(WorldParams::rooms(30, 11));
    let dynamics = Dynamics::default();
    let directory = Directory::new(&world);
    let mut runs = Vec::new();
    for read_ahead in [false, true] {
        let store = Store::in_memory()?;
        store.load_turtle("world.ttl", &world.to_turtle())?;
        let mut session = Session::new(Engine::new(&store, Config::default())?, true)?;
        let (mut results, mut cycle_reads) = (Vec::new(), 0);
        for e in 0..15u64 {
            let spec = EpisodeSpec::independent(&world, dynamics, 77 + e);
            let mut env = Env::new(&world, &spec, dynamics);
            let mut r = run_engine_with(&mut session, &directory, &mut env, read_ahead)?;
            // Observations only: the goal and the outcome apart.
            let n = r.reads.len().saturating_sub(1);
            cycle_reads += r.reads.get(1..n).unwrap_or(&[]).iter().sum::<usize>();
            r.latencies_ms.clear();
            r.reads.clear();
            results.push(serde_json::to_string(&r)?);
        }
        runs.push((results, cycle_reads));
    }
    let (plain, ahead) = (&runs[0], &runs[1]);
    assert_eq!(plain.0, ahead.0, "the same episodes");
    assert!(
        plain.1 > 0,
        "cycles read from the store without reading ahead"
    );
    assert!(
        ahead.1 * 2 < plain.1,
        "reading ahead left {} of {} reads in the cycles",
        ahead.1,
        plain.1
    );
    Ok(())
}
