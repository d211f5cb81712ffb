//! One improvisation cycle (grounding, growth, activation, WTA; no
//! write-back) on generated worlds of growing size in memory, against the
//! smallest world as the baseline; and the first goal of a fresh engine,
//! bounded deliberation against the whole-wASN snapshot (the baseline).
//! `wasn bench cycle` measures the same on RocksDB with the write-back and
//! reports p50/p99.

use criterion::{BatchSize, BenchmarkId, Criterion, criterion_group, criterion_main};
use wasn::engine::{Config, Engine, Goal, Observation, Scope};
use wasn::store::Store;
use wasn::workload::world::{World, WorldParams};

fn cycle(c: &mut Criterion) {
    let mut group = c.benchmark_group("cycle");
    group.sample_size(30);
    for rooms in [80usize, 800, 8000] {
        let world = World::generate(WorldParams::rooms(rooms, 5));
        let store = Store::in_memory().unwrap();
        store.load_turtle("world.ttl", &world.to_turtle()).unwrap();
        let quads = store.len().unwrap();
        let mut engine = Engine::new(&store, Config::default()).unwrap();
        let target = world.objects.len() / 2;
        let room = world.furniture[world.objects[target].furniture].room;
        let start = world.rooms[room.saturating_sub(2)][0];
        let iri = |s: String| oxigraph::model::NamedNode::new(s).unwrap();
        let at = Observation {
            at: Some(iri(World::node_iri(start))),
            ..Observation::default()
        };
        let (episode, _) = engine
            .start(
                iri("urn:wasn:episode:bench".into()),
                &Goal {
                    target: iri(World::object_iri(target)),
                    action: None,
                },
                &at,
                "2026-01-01T00:00:00Z",
                None,
            )
            .unwrap();
        let next = world.rooms[room][0];
        let obs = Observation {
            at: Some(iri(World::node_iri(next))),
            ..Observation::default()
        };
        group.bench_function(BenchmarkId::new("observe", quads), |b| {
            b.iter_batched(
                || episode.clone(),
                |mut ep| {
                    engine
                        .observe(&mut ep, &obs, "2026-01-01T00:00:01Z", None)
                        .unwrap()
                },
                BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

fn first_goal(c: &mut Criterion) {
    let mut group = c.benchmark_group("first_goal");
    group.sample_size(10);
    for rooms in [80usize, 800, 8000] {
        let world = World::generate(WorldParams::rooms(rooms, 5));
        let store = Store::in_memory().unwrap();
        store.load_turtle("world.ttl", &world.to_turtle()).unwrap();
        let quads = store.len().unwrap();
        let target = world.objects.len() / 2;
        let room = world.furniture[world.objects[target].furniture].room;
        let iri = |s: String| oxigraph::model::NamedNode::new(s).unwrap();
        let at = Observation {
            at: Some(iri(World::node_iri(world.rooms[room.saturating_sub(2)][0]))),
            ..Observation::default()
        };
        let goal = Goal {
            target: iri(World::object_iri(target)),
            action: None,
        };
        for (name, scope) in [("bounded", Scope::Bounded), ("whole", Scope::Whole)] {
            let config = Config {
                deliberation_scope: scope,
                ..Config::default()
            };
            group.bench_function(BenchmarkId::new(name, quads), |b| {
                b.iter_batched(
                    || Engine::new(&store, config).unwrap(),
                    |mut engine| {
                        engine
                            .start(
                                iri("urn:wasn:episode:first".into()),
                                &goal,
                                &at,
                                "2026-01-01T00:00:00Z",
                                None,
                            )
                            .unwrap()
                    },
                    BatchSize::LargeInput,
                )
            });
        }
    }
    group.finish();
}

criterion_group!(benches, cycle, first_goal);
criterion_main!(benches);
