//! Property tests of the pure parts: activation equals the naive reference,
//! WTA returns the maximum, SIM is eq. (7), weights stay in [0,1].

use proptest::prelude::*;
use wasn::algo::activation::{
    Csr, Params, Scratch, Source, spread, spread_parallel, spread_reference,
};
use wasn::algo::learning::update;
use wasn::algo::matching::sim;
use wasn::engine::winner;
use wasn::model::Weight;

fn graph() -> impl Strategy<Value = (usize, Vec<(u32, u32, f32)>)> {
    (1usize..40).prop_flat_map(|n| {
        let edge = (0..n as u32, 0..n as u32, 0.0f32..=1.0);
        (Just(n), proptest::collection::vec(edge, 0..200))
    })
}

proptest! {
    #[test]
    fn activation_equals_the_reference(
        (n, edges) in graph(),
        sources in proptest::collection::vec((0u32..40, 0.0f32..=1.0), 1..5),
        waves in 1usize..8,
        decay in 0.05f32..=1.0,
    ) {
        let sources: Vec<Source> = sources
            .into_iter()
            .map(|(node, output)| Source { node: node % n as u32, output })
            .collect();
        let params = Params { waves, decay };
        let csr = Csr::from_edges(n, &edges);
        let mut scratch = Scratch::default();
        let fast = spread(&csr, &sources, params, &mut scratch).to_vec();
        let slow = spread_reference(n, &edges, &sources, params);
        let mut scratch2 = Scratch::default();
        let parallel = spread_parallel(&csr, &sources, params, &mut scratch2).to_vec();
        prop_assert_eq!(&parallel, &fast, "the parallel pass sums rows the same way");
        for (a, b) in fast.iter().zip(&slow) {
            prop_assert!((a - b).abs() <= 1e-4 * (1.0 + b.abs()), "{a} vs {b}");
        }
        // The same winner as the reference (up to float ties).
        let candidates: Vec<u32> = (0..n as u32).collect();
        match (winner(&fast, candidates.iter().copied()), winner(&slow, candidates.iter().copied())) {
            (Some(a), Some(b)) => prop_assert!(a == b || (fast[a as usize] - slow[b as usize]).abs() <= 1e-4 * (1.0 + slow[b as usize])),
            (a, b) => prop_assert_eq!(a, b),
        }
        // Bounded: each node receives at most its in-weight sum (outputs ≤ 1).
        for (i, a) in fast.iter().enumerate() {
            let bound: f32 = csr.incoming(i as u32).map(|(_, w)| w).sum();
            prop_assert!(*a >= 0.0 && *a <= bound + 1e-4);
        }
    }

    #[test]
    fn wta_returns_the_maximum(acts in proptest::collection::vec(0.0f32..10.0, 1..50)) {
        let candidates: Vec<u32> = (0..acts.len() as u32).collect();
        match winner(&acts, candidates.iter().copied()) {
            Some(w) => {
                prop_assert!(acts.iter().all(|a| *a <= acts[w as usize]));
                // Ties go to the first candidate.
                prop_assert!(acts[..w as usize].iter().all(|a| *a < acts[w as usize]));
            }
            None => prop_assert!(acts.iter().all(|a| *a == 0.0)),
        }
    }

    #[test]
    fn sim_is_eq_7(
        input in proptest::collection::btree_set("[a-f]", 0..6),
        model in proptest::collection::btree_set("[a-f]", 0..6),
    ) {
        let input: Vec<String> = input.into_iter().collect();
        let model: Vec<String> = model.into_iter().collect();
        let ni = input.len();
        let nm = input.iter().filter(|e| model.contains(e)).count();
        let expected = if ni == 0 { 0.0 } else { 2.0 * nm as f64 / (ni + nm) as f64 };
        let s = sim(&input, &model);
        prop_assert_eq!(s, expected);
        prop_assert!((0.0..=1.0).contains(&s));
        prop_assert_eq!(s == 1.0, ni > 0 && nm == ni);
    }

    #[test]
    fn weights_stay_in_the_unit_interval(
        w0 in 0.0f64..=1.0,
        steps in proptest::collection::vec((any::<bool>(), 0.0f64..=1.0), 0..100),
        eta in 0.001f64..=1.0,
    ) {
        let mut w = Weight::new(w0).unwrap();
        for (success, a) in steps {
            let before = w.get();
            w = update(w, if success { 1.0 } else { 0.0 }, a, eta);
            prop_assert!((0.0..=1.0).contains(&w.get()));
            if success { prop_assert!(w.get() >= before * (1.0 - eta) - 1e-12); }
            else { prop_assert!(w.get() <= before + 1e-12); }
        }
    }

    #[test]
    fn annotations_round_trip_through_turtle(ws in proptest::collection::vec(0.0f64..=1.0, 1..10)) {
        let store = wasn::store::Store::in_memory().unwrap();
        let mut ttl = String::from("@prefix omrkf: <https://w3id.org/wasn/omrkf#> .\n@prefix wasn: <https://w3id.org/wasn#> .\n");
        for (i, w) in ws.iter().enumerate() {
            ttl.push_str(&format!("<http://e/a{i}> omrkf:near <http://e/b{i}> {{| wasn:weight {w:e} |}} .\n"));
        }
        store.load_turtle("gen.ttl", &ttl).unwrap();
        let mut out = Vec::new();
        store.export(wasn::store::ExportFormat::Turtle, &mut out).unwrap();
        let again = wasn::store::Store::in_memory().unwrap();
        again.load_turtle("again.ttl", std::str::from_utf8(&out).unwrap()).unwrap();
        let schema = again.relation_schema().unwrap();
        let edges: Vec<_> = again
            .all_edges(&schema)
            .unwrap()
            .into_iter()
            .filter(|e| e.subject.as_str().starts_with("http://e/"))
            .collect();
        prop_assert_eq!(edges.len(), ws.len());
        for e in edges {
            let i: usize = e.subject.as_str().trim_start_matches("http://e/a").parse().unwrap();
            prop_assert_eq!(e.weight.get(), ws[i]);
        }
    }
}
