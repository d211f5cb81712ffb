//! The store's batched queries give what the one-node queries give.

use oxigraph::model::NamedNode;
use wasn::store::Store;

#[test]
fn batched_lookups_equal_single_ones() {
    let store = Store::in_memory().unwrap();
    let kb = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/office/kb.ttl");
    store
        .load_turtle("kb.ttl", &std::fs::read_to_string(kb).unwrap())
        .unwrap();
    let schema = store.relation_schema().unwrap();
    let nodes: Vec<NamedNode> = [
        "Entrance",
        "DoorA",
        "DoorB",
        "DeskB",
        "Monitor_3",
        "Stapler_7",
        "OfficeB",
        "Nowhere",
    ]
    .iter()
    .map(|l| NamedNode::new(format!("http://example.org/office#{l}")).unwrap())
    .collect();
    let neighbours = store.neighbours_batch(&nodes, &schema).unwrap();
    let facts = store.node_facts_batch(&nodes).unwrap();
    assert_eq!(neighbours.len(), nodes.len());
    for n in &nodes {
        assert_eq!(neighbours[n], store.neighbours(n, &schema).unwrap(), "{n}");
        let one = store.node_facts(n).unwrap();
        assert_eq!(facts[n].types, one.types, "{n}");
        assert_eq!(facts[n].actions, one.actions, "{n}");
        assert_eq!(facts[n].features, one.features, "{n}");
    }
    // Real content, not two empty answers.
    let stapler = &nodes[5];
    assert!(neighbours[stapler].len() >= 3);
    assert_eq!(facts[stapler].features.len(), 1);
    assert!(neighbours[&nodes[7]].is_empty());
}
