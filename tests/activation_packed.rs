//! The packed pass against the engine's: the same bits for every
//! graph and finite input, with `u16` or `u32` sources, coded or full
//! weights, one panel or several, alike.

use proptest::prelude::*;
use wasn::algo::activation::{Csr, Params, Scratch, Source, spread};
use wasn::algo::activation_packed::{PANEL, PackedCsr, spread_packed};
use wasn::workload::activation_order::{NodeOrder, slice_order, sorted_rows, then};

/// Graphs up to 200,000 nodes, so that slices with sources over 2^16
/// apart (stored as `u32`) occur; `coarse` weights (a few values) take
/// the coded path, fine ones the `f32` path.
fn graph() -> impl Strategy<Value = (usize, Vec<(u32, u32, f32)>)> {
    (
        1usize..70,
        prop_oneof![Just(1usize), Just(3000)],
        any::<bool>(),
    )
        .prop_flat_map(|(n, spread, coarse)| {
            let n = n * spread;
            let weight = (0u32..=1000).prop_map(move |w| {
                if coarse {
                    (w % 5) as f32 / 4.0
                } else {
                    w as f32 / 1000.0
                }
            });
            let edge = (0..n as u32, 0..n as u32, weight);
            (Just(n), proptest::collection::vec(edge, 0..400))
        })
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

proptest! {
    // Graphs to 210,000 nodes: fewer cases than proptest's 256 keep the
    // debug build's run near half a minute.
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn the_packed_pass_gives_the_csr_bits(
        (n, edges) in graph(),
        output in proptest::collection::vec(-2.0f32..2.0, 64),
        sigma in 0usize..100,
        panels in 1usize..8,
    ) {
        let csr = Csr::from_edges(n, &edges);
        let csr = csr.permuted(&slice_order(&csr, sigma));
        let output: Vec<f32> = (0..n).map(|i| output[i % 64]).collect();
        let sorted = sorted_rows(&csr);
        let panel = n.div_ceil(panels);
        for (g, panel) in [(&csr, PANEL), (&sorted, panel), (&sorted, usize::MAX)] {
            let packed = PackedCsr::with_panel(g, panel);
            let (mut a, mut b, mut c) = (vec![9f32; n], vec![7f32; n], vec![5f32; n]);
            g.pull(&output, &mut a);
            packed.pull(&output, &mut b);
            packed.pull_scalar(&output, &mut c);
            prop_assert_eq!(bits(&a), bits(&b), "SIMD pass");
            for streaming in [false, true] {
                packed.pull_stores(&output, &mut b, streaming);
                prop_assert_eq!(bits(&a), bits(&b), "streaming stores {}", streaming);
            }
            prop_assert_eq!(bits(&a), bits(&c), "scalar pass");
            prop_assert!(packed.slot_count() >= edges.len());
        }
    }

    #[test]
    fn a_packed_spread_gives_the_engine_s_bits(
        (n, edges) in graph(),
        sources in proptest::collection::vec((0u32..u32::MAX, 0.0f32..=1.0), 1..5),
        waves in 1usize..8,
        decay in 0.05f32..=1.0,
    ) {
        let sources: Vec<Source> = sources
            .into_iter()
            .map(|(node, output)| Source { node: node % n as u32, output })
            .collect();
        let params = Params { waves, decay };
        let csr = Csr::from_edges(n, &edges);
        let csr = sorted_rows(&csr);
        let packed = PackedCsr::with_panel(&csr, 1 + n / 3);
        let (mut s1, mut s2) = (Scratch::default(), Scratch::default());
        let a = spread(&csr, &sources, params, &mut s1).to_vec();
        let b = spread_packed(&packed, &sources, params, &mut s2).to_vec();
        prop_assert_eq!(bits(&a), bits(&b));
        prop_assert_eq!(bits(s1.output()), bits(s2.output()));
    }
}

#[test]
fn few_weights_are_coded_and_near_sources_narrow() {
    // A ring: each row's sources are its two neighbours, weights 0.5.
    let n = 1000u32;
    let edges: Vec<_> = (0..n)
        .flat_map(|v| [((v + 1) % n, v, 0.5), ((v + n - 1) % n, v, 0.5)])
        .collect();
    let packed = PackedCsr::from_csr(&Csr::from_edges(n as usize, &edges));
    assert!(packed.coded());
    assert_eq!(packed.narrow_share(), 1.0);
    // Over 256 distinct weights: stored as f32.
    let fine: Vec<_> = edges
        .iter()
        .enumerate()
        .map(|(i, &(a, b, _))| (a, b, i as f32 / 4000.0))
        .collect();
    assert!(!PackedCsr::from_csr(&Csr::from_edges(n as usize, &fine)).coded());
    // Two windows of 2^15 cover sources 0 and 69,999, not a third between.
    let two = Csr::from_edges(70_000, &[(0, 1, 1.0), (69_999, 2, 1.0)]);
    assert_eq!(PackedCsr::from_csr(&two).narrow_share(), 1.0);
    let edges = [(0, 1, 1.0), (35_000, 2, 1.0), (69_999, 3, 1.0)];
    let three = PackedCsr::from_csr(&Csr::from_edges(70_000, &edges));
    assert!(three.narrow_share() < 1.0);
    let output: Vec<f32> = (0..70_000).map(|i| i as f32).collect();
    let mut next = vec![0f32; 70_000];
    three.pull(&output, &mut next);
    assert_eq!(&next[..4], [0.0, 0.0, 35_000.0, 69_999.0]);
}

#[test]
fn sorted_rows_take_panels_and_unsorted_rows_one() {
    // Row 0's sources 9 then 1: panels of 4 would sum them out of order.
    let g = Csr::from_edges(12, &[(9, 0, 0.5), (1, 0, 0.25), (5, 1, 1.0)]);
    assert_eq!(PackedCsr::with_panel(&g, 4).panel_count(), 1);
    let sorted = sorted_rows(&g);
    let packed = PackedCsr::with_panel(&sorted, 4);
    assert_eq!(packed.panel_count(), 3);
    let output: Vec<f32> = (0..12).map(|i| i as f32).collect();
    let mut next = vec![0f32; 12];
    packed.pull(&output, &mut next);
    assert_eq!(&next[..2], [0.25 + 4.5, 5.0]);
}

#[test]
fn every_order_then_the_slice_order_is_a_permutation() {
    let edges: Vec<_> = (0..300u32).map(|v| (v, (v * 7) % 300, 1.0)).collect();
    let csr = Csr::from_edges(300, &edges);
    for o in NodeOrder::ALL {
        let first = o.order(&csr);
        let order = then(&first, &slice_order(&csr.permuted(&first), 64));
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..300).collect::<Vec<u32>>(), "{}", o.name());
        let g = sorted_rows(&csr.permuted(&order));
        assert_eq!(g.edge_count(), 300);
    }
}
