//! The index reads against `neighbours.rq`, and the batch paths against
//! reading one node at a time.

use super::*;
use std::collections::HashSet;

/// Every case the grouping tells apart: two reifiers, a blank and a
/// named one, an inferred and an authored reifier on one triple, an
/// inferred reifier without a weight, a triple without a reifier, a
/// blank subject and a literal object (no neighbours), a self loop,
/// a predicate that is no edge, and a triple stated in the ontology
/// graph too.
const KB: &str = "@prefix t: <http://example.org/t#> .\n\
    @prefix omrkf: <https://w3id.org/wasn/omrkf#> .\n\
    @prefix wasn: <https://w3id.org/wasn#> .\n\
    @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n\
    t:a a omrkf:PhysicalObject ; rdfs:label \"a\" .\n\
    t:a omrkf:on t:b {| wasn:weight 0.3 |} {| wasn:weight 0.8 |} .\n\
    t:a omrkf:near t:c ~ t:r1 {| wasn:weight 0.4 ; wasn:inferred true |} .\n\
    t:a omrkf:near t:c ~ t:r2 {| wasn:weight 0.2 |} .\n\
    t:d omrkf:near t:a ~ t:r3 {| wasn:weight 0.9 ; wasn:inferred true |} .\n\
    t:e omrkf:near t:a ~ t:r4 {| wasn:inferred true |} .\n\
    t:a omrkf:left t:f .\n\
    t:a omrkf:near t:a {| wasn:weight 0.5 |} .\n\
    _:x omrkf:on t:a .\n\
    t:b omrkf:in omrkf:Object {| wasn:weight 0.6 |} .\n";

fn store() -> Result<Store, StoreError> {
    let store = Store::in_memory()?;
    store.load_turtle("kb.ttl", KB)?;
    let fixtures = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/row/");
    for f in ["kb.ttl", "learnt.ttl", "authored.ttl"] {
        let text = std::fs::read_to_string(format!("{fixtures}{f}"))
            .map_err(|e| StoreError::UnknownIri(format!("{fixtures}{f}: {e}")))?;
        store.load_turtle(f, &text)?;
    }
    Ok(store)
}

/// `t:local`, an IRI of the test's knowledge base.
fn t(local: &str) -> NamedNode {
    NamedNode::new_unchecked(format!("http://example.org/t#{local}"))
}

/// `t:{prefix}0 … t:{prefix}{count − 1}`, each `omrkf:near t:hub`, without
/// reifiers.
fn near_the_hub(store: &Store, prefix: &str, count: usize) -> Result<Vec<NamedNode>, StoreError> {
    let near = crate::vocab::omrkf::NEAR.into_owned();
    let mut nodes = Vec::new();
    for i in 0..count {
        let n = t(&format!("{prefix}{i}"));
        let quad = oxigraph::model::Quad::new(
            n.clone(),
            near.clone(),
            t("hub"),
            oxigraph::model::GraphName::DefaultGraph,
        );
        store.ox().insert(&quad)?;
        nodes.push(n);
    }
    Ok(nodes)
}

/// Every IRI at either end of a quad of the knowledge base or the
/// ontology graph.
fn every_iri(store: &Store) -> Vec<NamedNode> {
    let mut iris: Vec<NamedNode> = store
        .ox()
        .iter()
        .filter_map(Result::ok)
        .flat_map(|q| {
            let s = match q.subject {
                NamedOrBlankNode::NamedNode(n) => Some(n),
                NamedOrBlankNode::BlankNode(_) => None,
            };
            let o = match q.object {
                Term::NamedNode(n) => Some(n),
                _ => None,
            };
            s.into_iter().chain(o)
        })
        .collect();
    iris.sort_by(|a, b| a.as_str().cmp(b.as_str()));
    iris.dedup();
    iris
}

#[test]
fn the_index_reads_give_the_querys_rows_and_neighbours() -> Result<(), StoreError> {
    let store = store()?;
    let schema = store.relation_schema()?;
    let nodes = every_iri(&store);
    assert!(nodes.len() > 100, "{}", nodes.len());
    let edge_rows = |rows: Vec<Row>| -> HashSet<Row> {
        rows.into_iter().filter(|r| schema.is_edge(&r.p)).collect()
    };
    for chunk in nodes.chunks(7) {
        let query = store.query_rows(chunk, &schema)?;
        let index = store.index_rows(store.ox(), chunk, &schema, &HashMap::new())?;
        assert_eq!(
            edge_rows(query.clone()),
            edge_rows(index.clone()),
            "{chunk:?}"
        );
        assert_eq!(group(query, &schema)?, group(index, &schema)?, "{chunk:?}");
    }
    Ok(())
}

#[test]
fn a_large_batch_read_on_several_threads_gives_the_rows_of_each_node_in_order()
-> Result<(), StoreError> {
    let store = store()?;
    let schema = store.relation_schema()?;
    let nodes = every_iri(&store);
    assert!(nodes.len() >= 2 * PARALLEL_CHUNK, "{}", nodes.len());
    let mut one_by_one = Vec::new();
    for n in &nodes {
        one_by_one.extend(store.index_rows(
            store.ox(),
            std::slice::from_ref(n),
            &schema,
            &HashMap::new(),
        )?);
    }
    assert_eq!(
        store.index_rows(store.ox(), &nodes, &schema, &HashMap::new())?,
        one_by_one
    );
    Ok(())
}

#[test]
fn lists_read_beside_those_already_read_are_the_lists_read_alone() -> Result<(), StoreError> {
    let store = store()?;
    let schema = store.relation_schema()?;
    let nodes = every_iri(&store);
    let alone = store.neighbours_batch(&nodes, &schema)?;
    let a = NamedNode::new_unchecked("http://example.org/t#a");
    // `t:a` (two reifiers, an inferred and an authored one, a reifier
    // without a weight, no reifier, a self loop) beside all the others;
    // then every other node beside the rest, in one batch.
    let others: Vec<NamedNode> = nodes.iter().filter(|n| **n != a).cloned().collect();
    let (even, odd): (Vec<_>, Vec<_>) = nodes
        .iter()
        .cloned()
        .enumerate()
        .partition(|(i, _)| i % 2 == 0);
    let even: Vec<NamedNode> = even.into_iter().map(|(_, n)| n).collect();
    let odd: Vec<NamedNode> = odd.into_iter().map(|(_, n)| n).collect();
    for (first, rest) in [(others, vec![a.clone()]), (even, odd)] {
        let known = store.neighbours_batch(&first, &schema)?;
        let beside = store.neighbours_beside(&rest, &schema, &known)?;
        let mut shared = 0;
        for n in &rest {
            assert_eq!(beside[n], alone[n], "{n}");
            shared += alone[n]
                .iter()
                .filter(|x| known.contains_key(&x.other))
                .count();
        }
        assert!(shared >= 5, "{shared} relations to lists read before");
    }
    Ok(())
}

/// A batch that reads the inferred reifiers at once, and one past the
/// cap that looks each up, give the rows of reading one node at a time.
#[test]
fn inferred_reifiers_read_at_once_or_one_by_one_give_the_same_rows() -> Result<(), StoreError> {
    use oxigraph::model::{BlankNode, GraphName, Literal, Quad};
    let store = store()?;
    let schema = store.relation_schema()?;
    let near = crate::vocab::omrkf::NEAR.into_owned();
    let g = GraphName::DefaultGraph;
    let marked = 3 * PARALLEL_CHUNK;
    let mut nodes = near_the_hub(&store, "n", marked)?;
    for (i, n) in nodes.iter().enumerate() {
        let r = BlankNode::default();
        let triple = Triple::new(n.clone(), near.clone(), t("hub"));
        for q in [
            Quad::new(
                r.clone(),
                rdf::REIFIES,
                Term::Triple(Box::new(triple)),
                g.clone(),
            ),
            Quad::new(r.clone(), wasn::WEIGHT, Literal::from(0.5), g.clone()),
            Quad::new(r, wasn::INFERRED, Literal::from(i % 2 == 0), g.clone()),
        ] {
            store.ox().insert(&q)?;
        }
    }
    // Nodes with no reifier make a batch larger than the marked ones.
    nodes.extend(near_the_hub(&store, "m", 2 * marked)?);
    let none = HashMap::new();
    let mut prescan = Reader::new(store.ox(), None, &none, None);
    assert!(
        prescan.inferred_reifiers(nodes.len())?.is_some(),
        "read at once"
    );
    assert!(
        prescan.inferred_reifiers(2 * PARALLEL_CHUNK)?.is_none(),
        "past the cap"
    );
    for batch in [&nodes[..], &nodes[..2 * PARALLEL_CHUNK]] {
        let mut one_by_one = Vec::new();
        for n in batch {
            one_by_one.extend(store.index_rows(
                store.ox(),
                std::slice::from_ref(n),
                &schema,
                &none,
            )?);
        }
        assert_eq!(
            store.index_rows(store.ox(), batch, &schema, &none)?,
            one_by_one
        );
        let grouped = group(one_by_one, &schema)?;
        let inferred = grouped.values().flatten().filter(|x| x.inferred).count();
        let marked_in = batch.iter().filter(|n| n.as_str().contains("#n")).count();
        assert_eq!(
            inferred,
            marked_in / 2,
            "every other marked relation is inferred"
        );
    }
    Ok(())
}

#[test]
fn an_edge_is_inferred_only_when_every_weighted_reifier_says_so() -> Result<(), StoreError> {
    let store = store()?;
    let schema = store.relation_schema()?;
    let list = store.neighbours(&t("a"), &schema)?;
    let find = |other: &str, outgoing: bool| {
        list.iter()
            .find(|n| n.other == t(other) && n.outgoing == outgoing)
            .cloned()
    };
    let c = find("c", true).expect("a near c");
    assert_eq!((c.weight.get(), c.inferred), (0.4, false));
    let d = find("d", false).expect("d near a");
    assert_eq!((d.weight.get(), d.inferred), (0.9, true));
    // A reifier without a weight is no annotation row: the edge is a
    // record at the default weight.
    let e = find("e", false).expect("e near a");
    assert!(!e.inferred);
    assert_eq!(find("b", true).map(|n| n.weight.get()), Some(0.8));
    assert!(find("f", true).is_some() && find("a", true).is_some());
    assert!(find("a", false).is_some(), "a self loop is both ways");
    assert_eq!(list.len(), 7, "{list:?}");
    Ok(())
}

#[test]
fn a_read_past_the_query_limit_is_cancelled() -> Result<(), StoreError> {
    let store = store()?;
    let schema = store.relation_schema()?;
    let hub = t("hub");
    near_the_hub(&store, "n", 2 * CLOCK_EVERY)?;
    assert_eq!(store.neighbours(&hub, &schema)?.len(), 2 * CLOCK_EVERY);
    store.set_query_limit(Some(std::time::Duration::ZERO));
    assert!(matches!(
        store.neighbours(&hub, &schema),
        Err(StoreError::QueryCancelled { .. })
    ));
    Ok(())
}
