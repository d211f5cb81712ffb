//! The episode page: one self-contained HTML file (no network, no script
//! file: the SVGs, the style and a small script are inline) with a step
//! slider and the arrow keys; per step the BoP, the request and the
//! recommendation, the reason, the top activations, the grounding, the
//! dummies and, after the outcome, the eq. (12) changes as before → after
//! bars; and a sketch of the robot's path over the place graph.
//!
//! Architecture invariant: every text is written through quick-xml's
//! writer (escaped); only the SVGs this module's siblings wrote, the style
//! and the script, all constants or escaped, go in raw.

use super::board::{Board, BoardEdge, BoardNode, Kind, label};
use super::layout;
use super::svg;
use super::{ExplainError, Trace, TraceStep};
use crate::vocab::short;
use quick_xml::Writer;
use quick_xml::events::{BytesText, Event};
use std::io;

type Xml = Writer<Vec<u8>>;

const STYLE: &str = "
body { font-family: sans-serif; margin: 1em 2em; color: #1a202c; }
.controls { position: sticky; top: 0; background: #fff; padding: 0.5em 0; border-bottom: 1px solid #cbd5e0; }
.controls input[type=range] { width: 50%; vertical-align: middle; }
.step[hidden] { display: none; }
.columns { display: flex; gap: 2em; align-items: flex-start; flex-wrap: wrap; }
.panel { min-width: 22em; max-width: 34em; }
.drawing { overflow: auto; max-height: 85vh; border: 1px solid #e2e8f0; }
.bop { display: block; }
.fit .drawing { max-height: none; }
.fit .drawing svg.bop { width: 100%; height: auto; }
.sketch svg { max-height: 240px; width: auto; }
.sketch h3 { margin: 0.3em 0; }
pre { background: #f7fafc; padding: 0.5em; white-space: pre-wrap; word-break: break-all; }
.bar { background: #edf2f7; height: 0.7em; width: 16em; position: relative; margin: 2px 0 6px; }
.bar span { position: absolute; left: 0; top: 0; bottom: 0; }
.bar .value { background: #3182ce; }
.bar .before { background: #a0aec0; height: 50%; }
.bar .after { background: #d69e2e; top: 50%; }
.recommendation { font-size: 1.2em; font-weight: bold; }
.note { color: #975a16; }
.path .visit { fill: #2b6cb0; }
.path .visit.current { fill: #d69e2e; r: 9; }
.path .place ellipse { fill: #ebf8ff; stroke: #2b6cb0; }
.path .link { stroke: #a0aec0; }
.path .walk { fill: none; stroke: #2b6cb0; stroke-width: 2; stroke-dasharray: 6 3; }
";

/// The slider, the arrow keys and `#step=N` in the address choose the step
/// shown. No `<` in it: it goes into the page as is.
const SCRIPT: &str = "
(function () {
  var steps = document.querySelectorAll('section.step');
  var slider = document.getElementById('slider');
  var shown = document.getElementById('shown');
  function show(k) {
    k = Math.max(1, Math.min(steps.length, k));
    steps.forEach(function (s) { s.hidden = Number(s.dataset.step) !== k; });
    document.querySelectorAll('.visit').forEach(function (v) {
      v.classList.toggle('current', Number(v.dataset.step) === k);
    });
    slider.value = k;
    shown.textContent = 'step ' + k + ' of ' + steps.length;
    document.body.dataset.step = k;
  }
  document.getElementById('fit').addEventListener('change', function (e) {
    document.body.classList.toggle('fit', e.target.checked);
  });
  slider.addEventListener('input', function () { show(Number(slider.value)); });
  document.getElementById('prev').addEventListener('click', function () { show(Number(slider.value) - 1); });
  document.getElementById('next').addEventListener('click', function () { show(Number(slider.value) + 1); });
  document.addEventListener('keydown', function (e) {
    if (e.key === 'ArrowLeft') { show(Number(slider.value) - 1); e.preventDefault(); }
    if (e.key === 'ArrowRight') { show(Number(slider.value) + 1); e.preventDefault(); }
  });
  var m = /step=([0-9]+)/.exec(location.hash);
  show(m ? Number(m[1]) : 1);
})();
";

/// The page for `trace`, with `svgs[i]` the drawing of step `i`.
///
/// # Errors
/// Never in practice (the writer writes into memory).
pub fn page(trace: &Trace, svgs: &[String]) -> Result<String, ExplainError> {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 1);
    document(&mut w, trace, svgs).map_err(|source| ExplainError::Write {
        path: "index.html".into(),
        source,
    })?;
    Ok(String::from_utf8(w.into_inner()).unwrap_or_default())
}

fn raw(w: &mut Xml, text: &str) -> io::Result<()> {
    w.write_event(Event::Text(BytesText::from_escaped(text)))
}

fn el(w: &mut Xml, name: &str, class: Option<&str>, text: &str) -> io::Result<()> {
    let mut e = w.create_element(name);
    if let Some(c) = class {
        e = e.with_attribute(("class", c));
    }
    e.write_text_content(BytesText::new(text))?;
    Ok(())
}

fn document(w: &mut Xml, trace: &Trace, svgs: &[String]) -> io::Result<()> {
    w.write_event(Event::DocType(BytesText::from_escaped("html")))?;
    w.create_element("html")
        .with_attribute(("lang", "en"))
        .write_inner_content(|w| {
            w.create_element("head").write_inner_content(|w| {
                w.create_element("meta")
                    .with_attribute(("charset", "utf-8"))
                    .write_empty()?;
                el(w, "title", None, &format!("wasn explain: {}", trace.title))?;
                w.create_element("style")
                    .write_inner_content(|w| raw(w, STYLE))?;
                Ok(())
            })?;
            w.create_element("body")
                .write_inner_content(|w| body(w, trace, svgs))?;
            Ok(())
        })?;
    Ok(())
}

fn body(w: &mut Xml, trace: &Trace, svgs: &[String]) -> io::Result<()> {
    el(w, "h1", None, &format!("Episode {}", trace.title))?;
    for note in &trace.notes {
        el(w, "p", Some("note"), note)?;
    }
    let count = trace.steps.len().max(1).to_string();
    w.create_element("div")
        .with_attribute(("class", "sketch"))
        .write_inner_content(|w| {
            el(
                w,
                "h3",
                None,
                "The robot's path over the place graph (gold: this step)",
            )?;
            path_sketch(w, trace)
        })?;
    controls(w, &count)?;
    for (i, step) in trace.steps.iter().enumerate() {
        section(w, i, step, svgs.get(i).map_or("", String::as_str))?;
    }
    w.create_element("script")
        .write_inner_content(|w| raw(w, SCRIPT))?;
    Ok(())
}

fn controls(w: &mut Xml, count: &str) -> io::Result<()> {
    w.create_element("div")
        .with_attribute(("class", "controls"))
        .write_inner_content(|w| {
            w.create_element("button")
                .with_attributes([("id", "prev"), ("type", "button")])
                .write_text_content(BytesText::new("◀ previous"))?;
            w.create_element("input")
                .with_attributes([
                    ("id", "slider"),
                    ("type", "range"),
                    ("min", "1"),
                    ("max", count),
                    ("value", "1"),
                    ("aria-label", "step"),
                ])
                .write_empty()?;
            w.create_element("button")
                .with_attributes([("id", "next"), ("type", "button")])
                .write_text_content(BytesText::new("next ▶"))?;
            w.create_element("output")
                .with_attribute(("id", "shown"))
                .write_text_content(BytesText::new(&format!("step 1 of {count}")))?;
            el(w, "span", Some("badge"), "  (← → keys)  ")?;
            w.create_element("label").write_inner_content(|w| {
                w.create_element("input")
                    .with_attributes([("id", "fit"), ("type", "checkbox")])
                    .write_empty()?;
                raw(w, " fit the drawing to the window")
            })?;
            Ok(())
        })?;
    Ok(())
}

fn section(w: &mut Xml, i: usize, step: &TraceStep, svg: &str) -> io::Result<()> {
    let number = (i + 1).to_string();
    let mut e = w.create_element("section").with_attributes([
        ("class", "step"),
        ("id", format!("step-{number}").as_str()),
        ("data-step", number.as_str()),
    ]);
    if i > 0 {
        e = e.with_attribute(("hidden", "hidden"));
    }
    e.write_inner_content(|w| {
        el(w, "h2", None, &svg::caption(i, step))?;
        w.create_element("div")
            .with_attribute(("class", "drawing"))
            .write_inner_content(|w| raw(w, svg))?;
        w.create_element("div")
            .with_attribute(("class", "columns"))
            .write_inner_content(|w| panel(w, step))?;
        Ok(())
    })?;
    Ok(())
}

/// A value as a bar of `scale` full width.
fn bar(w: &mut Xml, value: f64, scale: f64) -> io::Result<()> {
    let pct = if scale > 0.0 {
        (value / scale * 100.0).clamp(0.0, 100.0)
    } else {
        0.0
    };
    w.create_element("div")
        .with_attribute(("class", "bar"))
        .write_inner_content(|w| {
            w.create_element("span")
                .with_attributes([
                    ("class", "value"),
                    ("style", format!("width:{pct:.1}%").as_str()),
                ])
                .write_text_content(BytesText::new(""))?;
            Ok(())
        })?;
    Ok(())
}

/// The step's text in two columns: what was asked and answered, and why.
fn panel(w: &mut Xml, step: &TraceStep) -> io::Result<()> {
    w.create_element("div")
        .with_attribute(("class", "panel"))
        .write_inner_content(|w| asked(w, step))?;
    let r = &step.response;
    w.create_element("div")
        .with_attribute(("class", "panel"))
        .write_inner_content(|w| {
            if let Some(s) = &r.step {
                explanation(w, &s.explanation, r.episode.as_deref().unwrap_or(""))?;
            }
            if let Some(a) = &r.acquisition {
                acquisition(w, a)?;
            }
            Ok(())
        })?;
    Ok(())
}

fn asked(w: &mut Xml, step: &TraceStep) -> io::Result<()> {
    if let Some(n) = &step.narration {
        el(w, "p", Some("narration"), n)?;
    }
    el(w, "h3", None, "Request")?;
    el(w, "pre", Some("request"), &step.request)?;
    el(w, "p", Some("place"), &step.place)?;
    let r = &step.response;
    el(w, "h3", None, "Answer")?;
    let answer = match r.step.as_ref().and_then(|s| s.recommendation.as_ref()) {
        Some(rec) => format!(
            "{}: {}({}){}",
            r.status,
            short(rec.action.as_str()),
            short(rec.target.as_str()),
            if rec.epistemic { " [epistemic]" } else { "" }
        ),
        None => r.status.to_string(),
    };
    el(w, "p", Some("recommendation"), &answer)?;
    for text in [&r.notice, &r.error].into_iter().flatten() {
        el(w, "p", Some("note"), text)?;
    }
    if let Some(reason) = r.step.as_ref().map(|s| &s.explanation.reason) {
        el(w, "h3", None, "Why")?;
        el(w, "p", Some("reason"), reason)?;
    }
    Ok(())
}

fn scores(w: &mut Xml, title: &str, list: &[crate::engine::Scored]) -> io::Result<()> {
    if list.is_empty() {
        return Ok(());
    }
    el(w, "h3", None, title)?;
    let top = list
        .iter()
        .map(|s| f64::from(s.activation))
        .fold(0.0, f64::max);
    for s in list {
        let line = format!("{} {:.3}", short(s.node.as_str()), s.activation);
        el(w, "div", Some("score"), &line)?;
        bar(w, f64::from(s.activation), top)?;
    }
    Ok(())
}

/// The explanation; `episode` is cut from the episode's own nodes' IRIs.
fn explanation(w: &mut Xml, x: &crate::engine::Explanation, episode: &str) -> io::Result<()> {
    scores(
        w,
        "Top activations (link score, eq. 10)",
        &x.top_activations,
    )?;
    scores(w, "The winner's actions (eq. 11)", &x.action_activations)?;
    if !x.grounding.is_empty() {
        el(w, "h3", None, "Grounding")?;
        for g in &x.grounding {
            let matched = g
                .matched
                .as_ref()
                .map_or_else(|| "nothing".to_owned(), |m| short(m.as_str()));
            let line = format!(
                "{} → {matched} via {} (SIM {:.2}, growth {})",
                short(&g.input),
                g.via,
                g.sim,
                g.growth
            );
            el(w, "div", Some("grounding"), &line)?;
        }
    }
    if !x.dummies.is_empty() {
        el(w, "h3", None, "Dummy nodes")?;
        for d in &x.dummies {
            let winner = d
                .winner
                .as_ref()
                .map_or("none".into(), |w| short(w.as_str()));
            let line = format!(
                "{} for {} (linked to {winner}): {}",
                label(d.iri.as_str(), episode),
                short(&d.input),
                d.status
            );
            el(w, "div", Some("dummy"), &line)?;
        }
    }
    let subgoals: Vec<String> = x.subgoals.iter().map(|s| short(s.as_str())).collect();
    let line = format!(
        "BoP: {} nodes; subgoals: {}",
        x.bop_size,
        subgoals.join(", ")
    );
    el(w, "p", None, &line)
}

fn acquisition(w: &mut Xml, a: &crate::engine::Acquisition) -> io::Result<()> {
    let outcome = if a.success { "success" } else { "failure" };
    el(
        w,
        "h3",
        None,
        &format!("Outcome: {outcome}; eq. (12) weight changes"),
    )?;
    for c in &a.changes {
        let line = format!("{}: {:.3} → {:.3}", shorten(&c.edge), c.before, c.after);
        el(w, "div", Some("change"), &line)?;
        w.create_element("div")
            .with_attribute(("class", "bar"))
            .write_inner_content(|w| {
                for (class, v) in [("before", c.before), ("after", c.after)] {
                    let style = format!("width:{:.1}%", v.clamp(0.0, 1.0) * 100.0);
                    w.create_element("span")
                        .with_attributes([("class", class), ("style", style.as_str())])
                        .write_text_content(BytesText::new(""))?;
                }
                Ok(())
            })?;
    }
    for i in &a.inferred {
        el(
            w,
            "div",
            Some("inferred"),
            &format!("inferred {}", shorten(i)),
        )?;
    }
    Ok(())
}

/// `<s> <p> <o>` with each IRI shortened.
fn shorten(triple: &str) -> String {
    triple
        .split(' ')
        .map(|t| short(t.trim_start_matches('<').trim_end_matches('>')))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The places of the episode and the links between them, as a board of
/// their own, laid out once.
fn place_board(trace: &Trace) -> Board {
    let mut b = Board::default();
    for step in &trace.steps {
        for n in step.board.nodes.iter().filter(|n| n.kind == Kind::Place) {
            if b.node(&n.key).is_none() {
                b.nodes.push(BoardNode {
                    new: false,
                    ..n.clone()
                });
            }
        }
    }
    for step in &trace.steps {
        for e in &step.board.edges {
            let both = b.node(&e.from).is_some() && b.node(&e.to).is_some();
            let known = b
                .edges
                .iter()
                .any(|k| k.from == e.from && k.to == e.to && k.predicate == e.predicate);
            if both && !known {
                b.edges.push(BoardEdge {
                    change: None,
                    ..e.clone()
                });
            }
        }
    }
    b
}

fn path_sketch(w: &mut Xml, trace: &Trace) -> io::Result<()> {
    let places = place_board(trace);
    let laid = layout::layout(&[&places]);
    let visits: Vec<(usize, (f64, f64))> = trace
        .steps
        .iter()
        .enumerate()
        .filter_map(|(i, s)| {
            let p = laid.nodes.get(s.board.location.as_ref()?)?;
            Some((i + 1, (p.x, p.y)))
        })
        .collect();
    let (width, height) = (laid.width.max(200.0), laid.height.max(80.0));
    w.create_element("svg")
        .with_attributes([
            ("xmlns", "http://www.w3.org/2000/svg"),
            ("class", "path"),
            ("width", format!("{width:.0}").as_str()),
            ("height", format!("{height:.0}").as_str()),
            ("viewBox", format!("0 0 {width:.0} {height:.0}").as_str()),
        ])
        .write_inner_content(|w| {
            for e in &places.edges {
                let (Some(a), Some(b)) = (laid.nodes.get(&e.from), laid.nodes.get(&e.to)) else {
                    continue;
                };
                w.create_element("line")
                    .with_attributes([
                        ("class", "link"),
                        ("x1", format!("{:.1}", a.x).as_str()),
                        ("y1", format!("{:.1}", a.y).as_str()),
                        ("x2", format!("{:.1}", b.x).as_str()),
                        ("y2", format!("{:.1}", b.y).as_str()),
                    ])
                    .write_empty()?;
            }
            for n in &places.nodes {
                let Some(p) = laid.nodes.get(&n.key) else {
                    continue;
                };
                w.create_element("g")
                    .with_attribute(("class", "place"))
                    .write_inner_content(|w| {
                        w.create_element("ellipse")
                            .with_attributes([
                                ("cx", format!("{:.1}", p.x).as_str()),
                                ("cy", format!("{:.1}", p.y).as_str()),
                                ("rx", format!("{:.1}", p.width / 2.0).as_str()),
                                ("ry", format!("{:.1}", p.height / 2.0).as_str()),
                            ])
                            .write_empty()?;
                        w.create_element("text")
                            .with_attributes([
                                ("x", format!("{:.1}", p.x).as_str()),
                                ("y", format!("{:.1}", p.y + 4.0).as_str()),
                                ("text-anchor", "middle"),
                            ])
                            .write_text_content(BytesText::new(&n.label))?;
                        Ok(())
                    })?;
            }
            walk(w, &visits)
        })?;
    Ok(())
}

/// The robot's walk: a line through the places it reported, one dot per
/// step (the script marks the current one).
fn walk(w: &mut Xml, visits: &[(usize, (f64, f64))]) -> io::Result<()> {
    if visits.len() > 1 {
        let points: Vec<String> = visits
            .iter()
            .map(|(_, (x, y))| format!("{x:.1},{y:.1}"))
            .collect();
        w.create_element("polyline")
            .with_attributes([("class", "walk"), ("points", points.join(" ").as_str())])
            .write_empty()?;
    }
    for (k, (i, (x, y))) in visits.iter().enumerate() {
        // Steps at one place fan out a little, so each dot shows.
        let offset = visits[..k].iter().filter(|(_, p)| p == &(*x, *y)).count() as f64 * 9.0;
        w.create_element("circle")
            .with_attributes([
                ("class", "visit"),
                ("data-step", i.to_string().as_str()),
                ("cx", format!("{:.1}", x - 20.0 + offset).as_str()),
                ("cy", format!("{:.1}", y + 22.0).as_str()),
                ("r", "5"),
            ])
            .write_inner_content(|w| el(w, "title", None, &format!("step {i}")))?;
    }
    Ok(())
}
