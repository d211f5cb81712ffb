//! One step's BoP as SVG: a shape and colour per node class with a legend,
//! activation as fill intensity (the value in the node's `<title>`), edge
//! width by weight and the predicate as label, the winner and the winning
//! action outlined, subgoals, clamped sources, new and retracted nodes
//! marked. Written with quick-xml's writer, so every text is escaped.
//!
//! Architecture invariant: positions come from the episode's [`Layout`]
//! only; a node absent from the layout is not drawn rather than placed ad
//! hoc (the layout is made from the same boards).

use super::TraceStep;
use super::board::{Board, BoardEdge, BoardNode, Kind};
use super::layout::{Layout, Place};
use crate::bop::EdgeKind;
use quick_xml::Writer;
use quick_xml::events::BytesText;
use std::io;

type Xml = Writer<Vec<u8>>;

/// The height of the band above the graph: caption and legend.
const HEADER: f64 = 78.0;
/// The legend's width, the least width of a drawing.
const LEGEND_WIDTH: f64 = 760.0;

/// The colour of a class.
#[must_use]
pub fn colour(kind: Kind) -> &'static str {
    match kind {
        Kind::Place => "#2b6cb0",
        Kind::Furniture => "#8b5a2b",
        Kind::Object => "#2f855a",
        Kind::Context => "#6b46c1",
        Kind::Input => "#dd6b20",
        Kind::Dummy => "#c53030",
        Kind::Action => "#319795",
        Kind::Other => "#4a5568",
    }
}

const STYLE: &str = "
text { font-family: sans-serif; font-size: 12px; fill: #1a202c; }
.caption { font-size: 14px; font-weight: bold; }
.badge { font-size: 10px; fill: #4a5568; }
.edge path { fill: none; stroke: #718096; }
.edge text { font-size: 10px; fill: #4a5568; }
.edge.grounding path { stroke: #dd6b20; stroke-dasharray: 6 3; }
.edge.dummy path { stroke: #c53030; stroke-dasharray: 2 3; }
.edge.inferred path { stroke: #6b46c1; }
.edge.learnt path { stroke: #6b46c1; stroke-dasharray: 2 3; }
.edge.changed path { stroke: #d69e2e; }
.edge.changed text { fill: #975a16; font-weight: bold; }
.edge.new path { stroke-opacity: 1; }
.removed { opacity: 0.35; }
.removed .shape { fill: #a0aec0 !important; stroke: #718096 !important; }
.node .shape { stroke-width: 2; }
.node.dummy .shape { stroke-dasharray: 5 3; }
.node.new .shape { stroke-width: 3; }
.node.winner .halo { fill: none; stroke: #d69e2e; stroke-width: 5; }
.node.subgoal .shape { stroke-dasharray: 8 2; }
";

fn n(x: f64) -> String {
    format!("{x:.1}")
}

/// The caption of step `i` (0-based): its number, request and answer.
#[must_use]
pub fn caption(i: usize, step: &TraceStep) -> String {
    let r = &step.response;
    let op = serde_json::from_str::<serde_json::Value>(&step.request)
        .ok()
        .and_then(|v| v.get("op").and_then(|o| o.as_str()).map(str::to_owned))
        .unwrap_or_else(|| "request".into());
    let answer = match r.step.as_ref().and_then(|s| s.recommendation.as_ref()) {
        Some(rec) => format!(
            "{}({})",
            crate::vocab::short(rec.action.as_str()),
            crate::vocab::short(rec.target.as_str())
        ),
        None => r.status.to_string(),
    };
    format!("step {}: {op} → {answer}", i + 1)
}

/// The SVG of `board` with the positions of `layout`.
#[must_use]
pub fn draw(board: &Board, layout: &Layout, caption: &str) -> String {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 1);
    // Writing into a Vec cannot fail.
    let _ = document(&mut w, board, layout, caption);
    String::from_utf8(w.into_inner()).unwrap_or_default()
}

fn document(w: &mut Xml, board: &Board, layout: &Layout, caption: &str) -> io::Result<()> {
    let width = layout.width.max(LEGEND_WIDTH);
    let height = layout.height + HEADER;
    w.create_element("svg")
        .with_attributes([
            ("xmlns", "http://www.w3.org/2000/svg"),
            ("class", "bop"),
            ("width", &n(width)),
            ("height", &n(height)),
            ("viewBox", &format!("0 0 {} {}", n(width), n(height))),
        ])
        .write_inner_content(|w| {
            w.create_element("title")
                .write_text_content(BytesText::new(caption))?;
            w.create_element("style")
                .write_text_content(BytesText::new(STYLE))?;
            defs(w)?;
            w.create_element("text")
                .with_attributes([("class", "caption"), ("x", "10"), ("y", "20")])
                .write_text_content(BytesText::new(caption))?;
            legend(w)?;
            w.create_element("g")
                .with_attribute(("transform", format!("translate(0,{HEADER})").as_str()))
                .write_inner_content(|w| {
                    for e in &board.edges {
                        edge(w, board, layout, e)?;
                    }
                    for node_ in &board.nodes {
                        if let Some(p) = layout.nodes.get(&node_.key) {
                            node(w, node_, p)?;
                        }
                    }
                    Ok(())
                })?;
            Ok(())
        })?;
    Ok(())
}

fn defs(w: &mut Xml) -> io::Result<()> {
    w.create_element("defs").write_inner_content(|w| {
        w.create_element("marker")
            .with_attributes([
                ("id", "arrow"),
                ("markerWidth", "10"),
                ("markerHeight", "7"),
                ("refX", "10"),
                ("refY", "3.5"),
                ("orient", "auto-start-reverse"),
                ("markerUnits", "userSpaceOnUse"),
            ])
            .write_inner_content(|w| {
                w.create_element("polygon")
                    .with_attributes([("points", "0 0, 10 3.5, 0 7"), ("fill", "#718096")])
                    .write_empty()?;
                Ok(())
            })?;
        Ok(())
    })?;
    Ok(())
}

/// A sample of every class, and what the marks mean.
fn legend(w: &mut Xml) -> io::Result<()> {
    w.create_element("g")
        .with_attributes([("class", "legend"), ("transform", "translate(10,34)")])
        .write_inner_content(|w| {
            for (i, kind) in Kind::ALL.iter().enumerate() {
                let p = Place {
                    x: i as f64 * 92.0 + 40.0,
                    y: 10.0,
                    width: 76.0,
                    height: 18.0,
                };
                w.create_element("g")
                    .with_attribute(("class", format!("node {}", kind.name()).as_str()))
                    .write_inner_content(|w| {
                        shape(w, *kind, &p, 0.5)?;
                        text(w, p.x, p.y + 4.0, "middle", kind.name(), None)
                    })?;
            }
            let marks = "gold outline: winner and its action · dashed outline: subgoal · \
                         thick outline: new this step · grey: retracted · fill: activation (eq. 9)";
            text(w, 0.0, 38.0, "start", marks, Some("badge"))
        })?;
    Ok(())
}

fn text(w: &mut Xml, x: f64, y: f64, anchor: &str, t: &str, class: Option<&str>) -> io::Result<()> {
    let mut e = w.create_element("text").with_attributes([
        ("x", n(x).as_str()),
        ("y", n(y).as_str()),
        ("text-anchor", anchor),
    ]);
    if let Some(c) = class {
        e = e.with_attribute(("class", c));
    }
    e.write_text_content(BytesText::new(t))?;
    Ok(())
}

/// The shape of `kind` filling `p`, its fill intensity `intensity` ∈ [0,1].
fn shape(w: &mut Xml, kind: Kind, p: &Place, intensity: f32) -> io::Result<()> {
    let c = colour(kind);
    let opacity = format!("{:.2}", 0.08 + 0.85 * intensity.clamp(0.0, 1.0));
    let (x0, y0, x1, y1) = (
        p.x - p.width / 2.0,
        p.y - p.height / 2.0,
        p.x + p.width / 2.0,
        p.y + p.height / 2.0,
    );
    let common = [
        ("class", "shape"),
        ("fill", c),
        ("fill-opacity", opacity.as_str()),
        ("stroke", c),
    ];
    let polygon = |points: &[(f64, f64)]| {
        points
            .iter()
            .map(|(x, y)| format!("{},{}", n(*x), n(*y)))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let cut = p.height / 2.0;
    let element = match kind {
        Kind::Place => w.create_element("ellipse").with_attributes([
            ("cx", n(p.x).as_str()),
            ("cy", n(p.y).as_str()),
            ("rx", n(p.width / 2.0).as_str()),
            ("ry", n(p.height / 2.0).as_str()),
        ]),
        Kind::Input => w.create_element("polygon").with_attribute((
            "points",
            polygon(&[(p.x, y0), (x1, p.y), (p.x, y1), (x0, p.y)]).as_str(),
        )),
        Kind::Action | Kind::Context => w.create_element("polygon").with_attribute((
            "points",
            polygon(&[
                (x0 + cut, y0),
                (x1 - cut, y0),
                (x1, p.y),
                (x1 - cut, y1),
                (x0 + cut, y1),
                (x0, p.y),
            ])
            .as_str(),
        )),
        _ => {
            let rounded = if kind == Kind::Object { "10" } else { "2" };
            w.create_element("rect").with_attributes([
                ("x", n(x0).as_str()),
                ("y", n(y0).as_str()),
                ("width", n(p.width).as_str()),
                ("height", n(p.height).as_str()),
                ("rx", rounded),
            ])
        }
    };
    element.with_attributes(common).write_empty()?;
    Ok(())
}

fn classes(node: &BoardNode) -> String {
    let mut c = vec!["node", node.kind.name()];
    for (on, name) in [
        (node.winner, "winner"),
        (node.goal, "goal"),
        (node.subgoal, "subgoal"),
        (node.clamped, "clamped"),
        (node.removed, "removed"),
        (node.new, "new"),
    ] {
        if on {
            c.push(name);
        }
    }
    c.join(" ")
}

fn tooltip(node: &BoardNode) -> String {
    let mut t = format!(
        "{}\n<{}>\nclass: {}",
        node.label,
        node.key,
        node.kind.name()
    );
    if node.kind == Kind::Action {
        t.push_str(&format!(
            "\naction activation (eq. 11): {:.3}",
            node.activation
        ));
    } else {
        t.push_str(&format!(
            "\nactivation (eq. 9 output, recomputed): {:.3}",
            node.activation
        ));
    }
    if let Some(s) = node.score {
        t.push_str(&format!("\nlink score (eq. 10): {s:.3}"));
    }
    for (on, mark) in [
        (node.goal, "the goal"),
        (node.winner, "the winner"),
        (node.subgoal, "a subgoal"),
        (node.clamped, "clamped at output 1"),
        (node.removed, "retracted"),
        (node.new, "new in this step"),
    ] {
        if on {
            t.push('\n');
            t.push_str(mark);
        }
    }
    t
}

fn node(w: &mut Xml, node: &BoardNode, p: &Place) -> io::Result<()> {
    w.create_element("g")
        .with_attributes([("class", classes(node).as_str()), ("data-key", &node.key)])
        .write_inner_content(|w| {
            w.create_element("title")
                .write_text_content(BytesText::new(&tooltip(node)))?;
            if node.winner {
                w.create_element("rect")
                    .with_attributes([
                        ("class", "halo"),
                        ("x", n(p.x - p.width / 2.0 - 6.0).as_str()),
                        ("y", n(p.y - p.height / 2.0 - 6.0).as_str()),
                        ("width", n(p.width + 12.0).as_str()),
                        ("height", n(p.height + 12.0).as_str()),
                        ("rx", "8"),
                    ])
                    .write_empty()?;
            }
            shape(w, node.kind, p, node.activation)?;
            text(w, p.x, p.y + 4.0, "middle", &node.label, None)?;
            let badges: Vec<&str> = [
                (node.goal, "goal"),
                (node.subgoal, "subgoal"),
                (node.clamped, "clamped"),
                (node.new, "new"),
            ]
            .iter()
            .filter(|(on, _)| *on)
            .map(|(_, b)| *b)
            .collect();
            if !badges.is_empty() {
                let y = p.y - p.height / 2.0 - 3.0;
                text(w, p.x, y, "middle", &badges.join(" · "), Some("badge"))?;
            }
            Ok(())
        })?;
    Ok(())
}

/// The SVG path of an edge: its route, or a straight line.
fn route(layout: &Layout, e: &BoardEdge, from: &Place, to: &Place) -> (String, (f64, f64), bool) {
    let key = (e.from.clone(), e.predicate.clone(), e.to.clone());
    match layout.edges.get(&key).filter(|r| r.len() >= 2) {
        Some(r) => {
            let mut d = format!(
                "M {} {} C {} {}, {} {}, {} {}",
                n(r[0].0.0),
                n(r[0].0.1),
                n(r[0].1.0),
                n(r[0].1.1),
                n(r[1].0.0),
                n(r[1].0.1),
                n(r[1].1.0),
                n(r[1].1.1)
            );
            for (p, c) in &r[2..] {
                d.push_str(&format!(" S {} {}, {} {}", n(p.0), n(p.1), n(c.0), n(c.1)));
            }
            // layout-rs turns edges that close a cycle around: the head goes
            // where the object is.
            let start = r[0].0;
            let dist = |p: &Place| (p.x - start.0).hypot(p.y - start.1);
            let reversed = dist(to) < dist(from);
            // The label halfway along: between the two middle points.
            let mut ends = vec![r[0].0];
            ends.extend(r[1..].iter().map(|(_, end)| *end));
            let (a, b) = (ends[(ends.len() - 1) / 2], ends[ends.len() / 2]);
            let mid = if ends.len() % 2 == 0 {
                ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0)
            } else {
                a
            };
            (d, mid, reversed)
        }
        None => {
            let d = format!("M {} {} L {} {}", n(from.x), n(from.y), n(to.x), n(to.y));
            (d, ((from.x + to.x) / 2.0, (from.y + to.y) / 2.0), false)
        }
    }
}

fn edge(w: &mut Xml, board: &Board, layout: &Layout, e: &BoardEdge) -> io::Result<()> {
    let (Some(from), Some(to)) = (layout.nodes.get(&e.from), layout.nodes.get(&e.to)) else {
        return Ok(());
    };
    let removed = e.removed
        || [&e.from, &e.to]
            .iter()
            .any(|k| board.node(k).is_some_and(|n| n.removed));
    let kind = match e.kind {
        EdgeKind::Stored => "stored",
        EdgeKind::Inferred => "inferred",
        EdgeKind::Learnt => "learnt",
        EdgeKind::Grounding => "grounding",
        EdgeKind::Dummy => "dummy",
    };
    let mut class = format!("edge {kind}");
    for (on, name) in [
        (removed, " removed"),
        (e.new, " new"),
        (e.change.is_some(), " changed"),
    ] {
        if on {
            class.push_str(name);
        }
    }
    let (d, mid, reversed) = route(layout, e, from, to);
    let label = match e.change {
        Some((before, after)) => format!("{} {before:.2}→{after:.2}", e.label),
        None => format!("{} {:.2}", e.label, e.weight),
    };
    let title = format!(
        "<{}> <{}> <{}>\nweight {:.3}",
        e.from, e.predicate, e.to, e.weight
    );
    let marker = if reversed {
        "marker-start"
    } else {
        "marker-end"
    };
    let width = format!("{:.1}", 0.8 + 4.0 * e.weight);
    w.create_element("g")
        .with_attribute(("class", class.as_str()))
        .write_inner_content(|w| {
            w.create_element("title")
                .write_text_content(BytesText::new(&title))?;
            w.create_element("path")
                .with_attributes([
                    ("d", d.as_str()),
                    ("stroke-width", width.as_str()),
                    (marker, "url(#arrow)"),
                ])
                .write_empty()?;
            text(w, mid.0 + 4.0, mid.1, "start", &label, None)
        })?;
    Ok(())
}
