//! Topological viewpoints made from poses: one in front of every placed
//! top-level object, near it and in its rooms, linked to its nearest
//! neighbours so the robot has places to go.

use super::Out;
use crate::vocab::omrkf;
use oxigraph::model::NamedNode;
use oxigraph::model::vocab::rdf;
use std::collections::{BTreeMap, HashMap};

/// The viewpoint of a placed object: the source's IRI with a suffix.
fn viewpoint(x: &NamedNode) -> NamedNode {
    NamedNode::new_unchecked(format!("{}-viewpoint", x.as_str()))
}

/// A viewpoint in front of every placed object, near it and in its rooms.
pub(super) fn viewpoints(
    placed: &BTreeMap<NamedNode, (f64, f64)>,
    kept: &BTreeMap<NamedNode, NamedNode>,
    inside: &HashMap<NamedNode, Vec<NamedNode>>,
    t: &mut Out,
    report: &mut super::MapReport,
) {
    let is_room = |x: &NamedNode| kept.get(x).is_some_and(|k| *k == omrkf::ROOM);
    for x in placed.keys() {
        let vp = viewpoint(x);
        t.plain(&vp, rdf::TYPE, omrkf::TOPOLOGICAL_NODE);
        t.weighted(x, omrkf::NEAR, &vp, 0.8);
        for room in inside.get(x).into_iter().flatten().filter(|r| is_room(r)) {
            t.weighted(&vp, omrkf::IN, room, 0.9);
        }
        report.viewpoints += 1;
    }
}

/// Links between viewpoints, nearest first: each links to its two nearest
/// within `d` (a dense mesh would make every viewpoint look like the way to
/// any goal), and a spanning tree links what is left apart.
pub(super) fn link_viewpoints(
    placed: &BTreeMap<NamedNode, (f64, f64)>,
    d: f64,
    t: &mut Out,
    report: &mut super::MapReport,
) {
    let list: Vec<(&NamedNode, &(f64, f64))> = placed.iter().collect();
    let dist = |i: usize, j: usize| {
        let (a, b) = (list[i].1, list[j].1);
        ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
    };
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..list.len() {
        for j in i + 1..list.len() {
            pairs.push((dist(i, j), i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then((a.1, a.2).cmp(&(b.1, b.2))));
    let mut components = petgraph::unionfind::UnionFind::<usize>::new(list.len());
    let mut degree = vec![0usize; list.len()];
    for (dist, i, j) in pairs {
        let spanning = components.union(i, j);
        let near = dist <= d && (degree[i] < 2 || degree[j] < 2);
        if near || spanning {
            degree[i] += 1;
            degree[j] += 1;
            // Nearer viewpoints are more reliably traversable; a derived
            // link is trusted less than a mapped relation.
            let w = ((0.7 - 0.3 * (dist / d).min(1.0)) * 100.0).round() / 100.0;
            let (a, b) = (viewpoint(list[i].0), viewpoint(list[j].0));
            t.weighted(&a, omrkf::CONNECTED_TO, &b, w);
            report.links += 1;
        }
    }
}
