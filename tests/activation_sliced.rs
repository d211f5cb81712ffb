//! The sliced pass against the engine's: the same bits for every
//! graph, sorting window and input, so a caller may switch to it without a
//! recommendation changing; the reorderings measured as what they are.

use proptest::prelude::*;
use wasn::algo::activation::{Csr, Params, Scratch, Source, spread};
use wasn::algo::activation_sliced::{SlicedCsr, spread_sliced};
use wasn::workload::activation_order::{NodeOrder, sorted_rows};

fn graph() -> impl Strategy<Value = (usize, Vec<(u32, u32, f32)>)> {
    (1usize..70).prop_flat_map(|n| {
        let edge = (0..n as u32, 0..n as u32, 0.0f32..=1.0);
        (Just(n), proptest::collection::vec(edge, 0..400))
    })
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

proptest! {
    #[test]
    fn the_sliced_pass_gives_the_csr_bits(
        (n, edges) in graph(),
        sigma in 0usize..100,
        output in proptest::collection::vec(-2.0f32..2.0, 70),
    ) {
        let csr = Csr::from_edges(n, &edges);
        let sliced = SlicedCsr::from_csr(&csr, sigma);
        let output = &output[..n];
        let (mut a, mut b, mut c) = (vec![9f32; n], vec![7f32; n], vec![5f32; n]);
        csr.pull(output, &mut a);
        sliced.pull(output, &mut b);
        sliced.pull_scalar(output, &mut c);
        prop_assert_eq!(bits(&a), bits(&b), "SIMD pass");
        prop_assert_eq!(bits(&a), bits(&c), "scalar pass");
        prop_assert!(sliced.slot_count() >= edges.len());
    }

    #[test]
    fn a_sliced_spread_gives_the_engine_s_bits(
        (n, edges) in graph(),
        sigma in 0usize..100,
        sources in proptest::collection::vec((0u32..70, 0.0f32..=1.0), 1..5),
        waves in 1usize..8,
        decay in 0.05f32..=1.0,
    ) {
        let sources: Vec<Source> = sources
            .into_iter()
            .map(|(node, output)| Source { node: node % n as u32, output })
            .collect();
        let params = Params { waves, decay };
        let csr = Csr::from_edges(n, &edges);
        let sliced = SlicedCsr::from_csr(&csr, sigma);
        let (mut s1, mut s2) = (Scratch::default(), Scratch::default());
        let a = spread(&csr, &sources, params, &mut s1).to_vec();
        let b = spread_sliced(&sliced, &sources, params, &mut s2).to_vec();
        prop_assert_eq!(bits(&a), bits(&b));
        prop_assert_eq!(bits(s1.output()), bits(s2.output()));
    }

    #[test]
    fn a_reordered_pass_is_the_same_graph(
        (n, edges) in graph(),
        output in proptest::collection::vec(0.0f32..1.0, 70),
    ) {
        // Renaming nodes and sorting rows change the order of each sum, so
        // the results agree to rounding, not to the bit.
        let csr = Csr::from_edges(n, &edges);
        let output = &output[..n];
        let mut want = vec![0f32; n];
        csr.pull(output, &mut want);
        for o in NodeOrder::ALL {
            let order = o.order(&csr);
            let g = sorted_rows(&csr.permuted(&order));
            let renamed: Vec<f32> = order.iter().map(|&old| output[old as usize]).collect();
            let mut got = vec![0f32; n];
            g.pull(&renamed, &mut got);
            for (new, &old) in order.iter().enumerate() {
                let (x, y) = (got[new], want[old as usize]);
                prop_assert!((x - y).abs() <= 1e-5 * (1.0 + y.abs()), "{}: {x} vs {y}", o.name());
            }
        }
    }
}
