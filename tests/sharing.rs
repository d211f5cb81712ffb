//! What a fleet on one server shares while it runs: another robot's
//! learning reaching an engine at its next goal and within one cycle, the
//! learning writes' records of the nodes they touched, and answering
//! first. Against Oxigraph server, started as in `tests/remote.rs`.

use oxigraph::model::{NamedNode, Triple};
use wasn::store::Learning;

mod common;

use common::{Result, Server, iri, milk, weight_of};

/// The weight the BoP of `episode` holds for the edge `from p to`.
fn bop_weight(episode: &wasn::engine::Episode, from: &NamedNode, to: &NamedNode) -> Option<f64> {
    let (a, b) = (episode.bop().id(from)?, episode.bop().id(to)?);
    episode
        .bop()
        .edges_of(a)
        .find(|(e, other)| *other == b && e.from == a)
        .map(|(e, _)| e.weight.get())
}

/// Another robot's eq. (12) step on `edge` (target 0, η 0.5) in its
/// episode `episode`, and the weight the server holds after it.
fn another_robot_weakens(server: &Server, edge: &Triple, episode: &str) -> Result<f64> {
    let other = server.connect()?;
    let change = Learning {
        triple: edge.clone(),
        target: 0.0,
        activation: 1.0,
        eta: 0.5,
        expected: None,
    };
    other.learn(
        &[change],
        "2026-01-01T00:00:00Z",
        &NamedNode::new_unchecked(episode),
    )?;
    weight_of(&other, edge)
}

/// A server holding the milk KB, and its edge `Milk_1 right Cocoball_1`.
fn milk_server() -> Result<(Server, NamedNode, NamedNode, Triple)> {
    let server = Server::start()?;
    server
        .connect()?
        .load_turtle("kb.ttl", &std::fs::read_to_string(milk())?)?;
    let (milk_1, cocoball) = (iri("Milk_1"), iri("Cocoball_1"));
    let edge = Triple::new(
        milk_1.clone(),
        NamedNode::new_unchecked("https://w3id.org/wasn/omrkf#right"),
        cocoball.clone(),
    );
    Ok((server, milk_1, cocoball, edge))
}

#[test]
fn another_robots_learning_reaches_an_engine_at_its_next_goal() -> Result {
    use wasn::engine::{Config, Engine, Goal, Observation};
    let (server, milk_1, cocoball, edge) = milk_server()?;
    let mine = server.connect()?;
    let mut engine = Engine::new(&mine, Config::default())?;
    let goal = Goal {
        target: milk_1.clone(),
        action: None,
    };
    let at = Observation {
        at: Some(iri("Node_1")),
        objects: vec![iri("Waffle_1")],
        ..Observation::default()
    };
    let start = |engine: &mut Engine<'_>, n: &str| {
        engine.start(
            NamedNode::new_unchecked(["urn:wasn:episode:test:", n].concat()),
            &goal,
            &at,
            "2026-01-01T00:00:00Z",
            None,
        )
    };
    let (first, _) = start(&mut engine, "1")?;
    let before = bop_weight(&first, &milk_1, &cocoball).ok_or("the edge is in the BoP")?;
    // Another robot learns on the same server.
    let now = another_robot_weakens(&server, &edge, "urn:wasn:episode:other:1")?;
    assert!((now - before).abs() > 0.1, "{before} -> {now}");
    let (second, _) = start(&mut engine, "2")?;
    assert_eq!(bop_weight(&second, &milk_1, &cocoball), Some(now));
    Ok(())
}

#[test]
fn another_robots_learning_of_an_individuals_own_action_reaches_the_next_goal() -> Result {
    use wasn::engine::{Config, Engine, Goal, Observation};
    let (server, milk_1, _, _) = milk_server()?;
    // Milk_1 states a coupling of its own, a relation eq. (12) weighs.
    let recognize = NamedNode::new_unchecked("https://w3id.org/wasn/omrkf#recognizeObject");
    server.connect()?.load_turtle(
        "own.ttl",
        "@prefix omrkf: <https://w3id.org/wasn/omrkf#> . @prefix wasn: <https://w3id.org/wasn#> .\n\
         <http://example.org/home#Milk_1> omrkf:hasAction omrkf:recognizeObject {| wasn:weight 0.5 |} .",
    )?;
    let coupling = Triple::new(
        milk_1.clone(),
        NamedNode::new_unchecked("https://w3id.org/wasn/omrkf#hasAction"),
        recognize.clone(),
    );
    let mine = server.connect()?;
    let mut engine = Engine::new(&mine, Config::default())?;
    let goal = Goal {
        target: milk_1.clone(),
        action: None,
    };
    let at = Observation {
        at: Some(iri("Node_1")),
        ..Observation::default()
    };
    let weight = |ep: &wasn::engine::Episode| -> Option<f64> {
        let node = ep.bop().node(ep.bop().id(&milk_1)?);
        node.actions
            .iter()
            .find(|a| a.action == recognize)
            .map(|a| a.weight.get())
    };
    let name = |n: &str| NamedNode::new_unchecked(["urn:wasn:episode:own:", n].concat());
    let (first, _) = engine.start(name("1"), &goal, &at, "2026-01-01T00:00:00Z", None)?;
    assert_eq!(weight(&first), Some(0.5));
    let now = another_robot_weakens(&server, &coupling, "urn:wasn:episode:other:own")?;
    assert!((now - 0.5).abs() > 0.1, "0.5 -> {now}");
    let (second, _) = engine.start(name("2"), &goal, &at, "2026-01-01T00:00:01Z", None)?;
    assert_eq!(weight(&second), Some(now));
    Ok(())
}

#[test]
fn another_robots_learning_reaches_a_running_episode_within_one_cycle() -> Result {
    use wasn::engine::{Config, Engine, Goal, Observation};
    let (server, milk_1, cocoball, edge) = milk_server()?;
    let at = Observation {
        at: Some(iri("Node_1")),
        objects: vec![iri("Waffle_1")],
        ..Observation::default()
    };
    let goal = Goal {
        target: milk_1.clone(),
        action: None,
    };
    // Per cycle, and (the setting off) only at the next goal.
    for every_cycle in [true, false] {
        let mine = server.connect()?;
        let config = Config {
            share_every_cycle: every_cycle,
            ..Config::default()
        };
        let mut engine = Engine::new(&mine, config)?;
        let name = format!("urn:wasn:episode:cycle:{every_cycle}");
        let (mut ep, _) = engine.start(
            NamedNode::new_unchecked(name),
            &goal,
            &at,
            "2026-01-01T00:00:00Z",
            None,
        )?;
        let before = bop_weight(&ep, &milk_1, &cocoball).ok_or("the edge is in the BoP")?;
        let read = engine.reads().neighbour_lists;
        let now = another_robot_weakens(&server, &edge, "urn:wasn:episode:other:2")?;
        assert!((now - before).abs() > 0.01, "{before} -> {now}");
        let asked = mine.round_trips();
        engine.observe(&mut ep, &at, "2026-01-01T00:00:01Z", None)?;
        let shared = mine.round_trips() - asked;
        let seen = bop_weight(&ep, &milk_1, &cocoball);
        if every_cycle {
            assert_eq!(seen, Some(now));
            // Only the two touched nodes' relations were dropped, and
            // read again: the rest of what the engine read stays.
            assert!(engine.reads().neighbour_lists >= read);
        } else {
            assert_eq!(seen, Some(before));
        }
        // The same cycle again, nobody else learning since.
        let asked = mine.round_trips();
        engine.observe(&mut ep, &at, "2026-01-01T00:00:02Z", None)?;
        let quiet = mine.round_trips() - asked;
        if every_cycle {
            // To ask, to read the BoP's relations and the goal's sightings
            // again; what learning cannot change (the nodes' facts) is not
            // read again, then or in the next cycle.
            assert!(shared <= 3, "{shared} requests");
            assert_eq!(quiet, 1, "only the question");
        } else {
            assert_eq!((shared, quiet), (0, 0));
        }
    }
    Ok(())
}

#[test]
fn answering_first_a_quiet_cycle_asks_nothing_and_another_robots_learning_still_reaches_it()
-> Result {
    use wasn::engine::{Config, Engine, Goal, Observation};
    let (server, milk_1, cocoball, edge) = milk_server()?;
    let at = Observation {
        at: Some(iri("Node_1")),
        objects: vec![iri("Waffle_1")],
        ..Observation::default()
    };
    let goal = Goal {
        target: milk_1.clone(),
        action: None,
    };
    let mine = server.connect()?;
    let config = Config {
        answer_first: true,
        ..Config::default()
    };
    let mut engine = Engine::new(&mine, config)?;
    let name = NamedNode::new_unchecked("urn:wasn:episode:first:1");
    let (mut ep, _) = engine.start(name.clone(), &goal, &at, "2026-01-01T00:00:00Z", Some("g"))?;
    let events = |store: &wasn::store::Store| -> Result<usize> {
        let quads = store.graph_quads(&name)?;
        Ok(quads
            .iter()
            .filter(|q| q.predicate.as_str() == "https://w3id.org/wasn#event")
            .count())
    };
    assert_eq!((ep.unwritten(), events(&mine)?), (1, 0));
    let before = bop_weight(&ep, &milk_1, &cocoball).ok_or("the edge is in the BoP")?;
    let now = another_robot_weakens(&server, &edge, "urn:wasn:episode:other:3")?;
    assert!((now - before).abs() > 0.01, "{before} -> {now}");
    // The cycle after the learning, then a quiet one.
    for t in ["2026-01-01T00:00:01Z", "2026-01-01T00:00:02Z"] {
        // While the robot acts: the answer's write, the check, the re-read.
        engine.flush(&mut ep)?;
        assert_eq!(ep.unwritten(), 0);
        engine.read_ahead(&ep)?;
        let asked = mine.round_trips();
        engine.observe(&mut ep, &at, t, Some("o"))?;
        assert_eq!(mine.round_trips() - asked, 0, "the cycle at {t} asked");
        assert_eq!(bop_weight(&ep, &milk_1, &cocoball), Some(now));
    }
    engine.flush(&mut ep)?;
    assert_eq!(events(&mine)?, 3);
    Ok(())
}

#[test]
fn a_learning_write_records_the_nodes_it_touched_and_the_server_keeps_the_newest() -> Result {
    let (server, milk_1, cocoball, edge) = milk_server()?;
    let (mine, other) = (server.connect()?, server.connect()?);
    let first = mine.others_learning(None)?.ok_or("a remote store")?;
    assert_eq!((first.others, first.touched), (0, None));
    let learn = |n: usize| -> Result<()> {
        for i in 0..n {
            let change = Learning {
                triple: edge.clone(),
                target: 1.0,
                activation: 1.0,
                eta: 0.01,
                expected: None,
            };
            let episode = NamedNode::new_unchecked(format!("urn:wasn:episode:other:{i}"));
            other.learn(&[change], "2026-01-01T00:00:00Z", &episode)?;
        }
        Ok(())
    };
    learn(1)?;
    let now = mine
        .others_learning(Some(first.sequence))?
        .ok_or("remote")?;
    assert_eq!((now.others, now.sequence), (1, first.sequence + 1));
    let touched = now.touched.ok_or("the write left its record")?;
    assert_eq!(touched, [milk_1.clone(), cocoball].into_iter().collect());
    // A person's DELETE/INSERT … WHERE takes its turn in the lock but
    // names no nodes: whoever asks since before it must drop everything.
    other.update(
        "PREFIX wasn: <https://w3id.org/wasn#>
         DELETE { ?r wasn:weight ?w } INSERT { ?r wasn:weight 0.5e0 }
         WHERE { ?r wasn:weight ?w FILTER(?w < 0) }",
    )?;
    let after = mine.others_learning(Some(now.sequence))?.ok_or("remote")?;
    assert_eq!(after.sequence, now.sequence + 1);
    assert_eq!(after.touched, None);
    // Past the records kept, nothing is known, and no more are kept.
    learn(129)?;
    let late = mine
        .others_learning(Some(after.sequence))?
        .ok_or("remote")?;
    assert_eq!(late.touched, None);
    // The newest 128 records: a check 128 writes back knows them all, one
    // 129 back misses the pruned one.
    let kept = mine
        .others_learning(Some(late.sequence - 128))?
        .ok_or("remote")?;
    assert_eq!(kept.touched.map(|t| t.len()), Some(2));
    let pruned = mine
        .others_learning(Some(late.sequence - 129))?
        .ok_or("remote")?;
    assert_eq!(pruned.touched, None);
    Ok(())
}
