//! One layout for the whole episode: the union of every step's BoP is laid
//! out once by `layout-rs` (a Graphviz-style layered layout: ranks, edge
//! crossing reduction, Brandes–Köpf placement), and every step is drawn with
//! those positions, so a node keeps its place from step to step.
//!
//! Architecture invariant: positions depend only on the union graph (keys,
//! labels, edges in first-seen order), never on a step; a layout that
//! `layout-rs` cannot make (it asserts on graphs it does not expect) falls
//! back to a grid rather than failing the command.

use super::board::Board;
use layout::core::base::Orientation;
use layout::core::format::{ClipHandle, RenderBackend};
use layout::core::geometry::Point;
use layout::core::style::StyleAttr;
use layout::std_shapes::shapes::{Arrow, Element, ShapeKind};
use layout::topo::layout::VisualGraph;
use std::collections::BTreeMap;

/// Where a node is drawn: its centre and size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Place {
    /// Centre, x.
    pub x: f64,
    /// Centre, y.
    pub y: f64,
    /// Width.
    pub width: f64,
    /// Height.
    pub height: f64,
}

/// A (point, control point) pair of a route.
pub type Segment = ((f64, f64), (f64, f64));

/// An edge's identity across steps: (subject, predicate, object) keys.
pub type EdgeKey = (String, String, String);

/// The positions of every node of an episode and the route of every edge.
#[derive(Debug, Clone, Default)]
pub struct Layout {
    /// Node places by key.
    pub nodes: BTreeMap<String, Place>,
    /// Edge routes as `layout-rs` draws them: (point, control point)
    /// pairs, read as the SVG path `M p0 C c0, p1, c1 S p2, c2 …`.
    pub edges: BTreeMap<EdgeKey, Vec<Segment>>,
    /// The drawing's width.
    pub width: f64,
    /// The drawing's height.
    pub height: f64,
}

/// The size of a node's box for `label` (monospace estimate).
fn size_of(label: &str) -> (f64, f64) {
    (label.chars().count() as f64 * 7.5 + 28.0, 40.0)
}

/// The union of `boards`: every node once (its first label) and every edge
/// once, in first-seen order.
fn union(boards: &[&Board]) -> (Vec<(String, String)>, Vec<EdgeKey>) {
    let mut nodes: Vec<(String, String)> = Vec::new();
    let mut seen = BTreeMap::new();
    let mut edges = Vec::new();
    let mut seen_edges = std::collections::BTreeSet::new();
    for b in boards {
        for n in &b.nodes {
            if seen.insert(n.key.clone(), ()).is_none() {
                nodes.push((n.key.clone(), n.label.clone()));
            }
        }
        for e in &b.edges {
            let key = (e.from.clone(), e.predicate.clone(), e.to.clone());
            if e.from != e.to && seen_edges.insert(key.clone()) {
                edges.push(key);
            }
        }
    }
    (nodes, edges)
}

/// Records the routes `layout-rs` draws, by the edge index each arrow
/// carries in its properties.
#[derive(Default)]
struct Routes {
    paths: BTreeMap<usize, Vec<Segment>>,
}

impl RenderBackend for Routes {
    fn draw_rect(
        &mut self,
        _: Point,
        _: Point,
        _: &StyleAttr,
        _: Option<String>,
        _: Option<ClipHandle>,
    ) {
    }
    fn draw_line(&mut self, _: Point, _: Point, _: &StyleAttr, _: Option<String>) {}
    fn draw_circle(&mut self, _: Point, _: Point, _: &StyleAttr, _: Option<String>) {}
    fn draw_text(&mut self, _: Point, _: &str, _: &StyleAttr) {}
    fn draw_arrow(
        &mut self,
        path: &[(Point, Point)],
        _: bool,
        _: (bool, bool),
        _: &StyleAttr,
        properties: Option<String>,
        _: &str,
    ) {
        if let Some(i) = properties.and_then(|p| p.parse().ok()) {
            self.paths.insert(
                i,
                path.iter().map(|(p, c)| ((p.x, p.y), (c.x, c.y))).collect(),
            );
        }
    }
    fn create_clip(&mut self, _: Point, _: Point, _: usize) -> ClipHandle {
        0
    }
}

/// Lays out the union of `boards` once.
///
/// # Complexity
/// That of `layout-rs` on the union graph: fine for the BoP's tens of nodes.
#[must_use]
pub fn layout(boards: &[&Board]) -> Layout {
    let (nodes, edges) = union(boards);
    // layout-rs asserts on some inputs (an empty graph, for one); a grid is
    // better than no picture.
    let laid = if nodes.is_empty() {
        Ok(Layout::default())
    } else {
        std::panic::catch_unwind(|| layered(&nodes, &edges))
    };
    let mut out = laid.unwrap_or_else(|_| grid(&nodes));
    normalise(&mut out);
    out
}

fn layered(nodes: &[(String, String)], edges: &[EdgeKey]) -> Layout {
    let mut vg = VisualGraph::new(Orientation::TopToBottom);
    let mut handles = BTreeMap::new();
    for (key, label) in nodes {
        let (w, h) = size_of(label);
        let element = Element::create(
            ShapeKind::new_box(label),
            StyleAttr::simple(),
            Orientation::TopToBottom,
            Point::new(w, h),
        );
        handles.insert(key.clone(), vg.add_node(element));
    }
    for (i, (from, _, to)) in edges.iter().enumerate() {
        // No text: layout-rs would give each label a rank of its own, and
        // the drawing 2.4 times the width (measured, README); the SVG puts
        // the predicate at the route's middle.
        let arrow = Arrow::simple_with_properties("", i.to_string());
        vg.add_edge(arrow, handles[from], handles[to]);
    }
    let mut routes = Routes::default();
    vg.do_it(false, false, false, &mut routes);
    let mut out = Layout::default();
    for (key, label) in nodes {
        let c = vg.pos(handles[key]).center();
        let (width, height) = size_of(label);
        out.nodes.insert(
            key.clone(),
            Place {
                x: c.x,
                y: c.y,
                width,
                height,
            },
        );
    }
    for (i, key) in edges.iter().enumerate() {
        if let Some(p) = routes.paths.remove(&i) {
            out.edges.insert(key.clone(), p);
        }
    }
    out
}

/// A plain grid, the fallback.
fn grid(nodes: &[(String, String)]) -> Layout {
    let columns = (nodes.len() as f64).sqrt().ceil().max(1.0) as usize;
    let mut out = Layout::default();
    for (i, (key, label)) in nodes.iter().enumerate() {
        let (width, height) = size_of(label);
        out.nodes.insert(
            key.clone(),
            Place {
                x: (i % columns) as f64 * 220.0 + 110.0,
                y: (i / columns) as f64 * 120.0 + 60.0,
                width,
                height,
            },
        );
    }
    out
}

/// Shifts everything to start at a margin and sets the drawing's size.
fn normalise(l: &mut Layout) {
    let margin = 20.0;
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in l.nodes.values() {
        x0 = x0.min(p.x - p.width / 2.0);
        y0 = y0.min(p.y - p.height / 2.0);
        x1 = x1.max(p.x + p.width / 2.0);
        y1 = y1.max(p.y + p.height / 2.0);
    }
    for route in l.edges.values() {
        for &((x, y), (cx, cy)) in route {
            (x0, y0) = (x0.min(x).min(cx), y0.min(y).min(cy));
            (x1, y1) = (x1.max(x).max(cx), y1.max(y).max(cy));
        }
    }
    if l.nodes.is_empty() {
        (x0, y0, x1, y1) = (0.0, 0.0, 0.0, 0.0);
    }
    let (dx, dy) = (margin - x0, margin - y0);
    for p in l.nodes.values_mut() {
        p.x += dx;
        p.y += dy;
    }
    for route in l.edges.values_mut() {
        for (p, c) in route.iter_mut() {
            *p = (p.0 + dx, p.1 + dy);
            *c = (c.0 + dx, c.1 + dy);
        }
    }
    // Room on the right for the labels of the edges furthest out.
    l.width = x1 - x0 + 2.0 * margin + 120.0;
    l.height = y1 - y0 + 2.0 * margin;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_and_normalising_keep_every_node_inside_the_drawing() {
        let nodes: Vec<(String, String)> = (0..5)
            .map(|i| (format!("urn:n{i}"), format!("node {i}")))
            .collect();
        let mut l = grid(&nodes);
        normalise(&mut l);
        assert_eq!(l.nodes.len(), 5);
        for p in l.nodes.values() {
            assert!(p.x - p.width / 2.0 >= 0.0 && p.y - p.height / 2.0 >= 0.0);
            assert!(p.x + p.width / 2.0 <= l.width && p.y + p.height / 2.0 <= l.height);
        }
        let mut at: Vec<(i64, i64)> = l.nodes.values().map(|p| (p.x as i64, p.y as i64)).collect();
        at.sort_unstable();
        at.dedup();
        assert_eq!(at.len(), 5, "two nodes share a cell");
    }
}
