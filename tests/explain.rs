//! `wasn explain` on the paper's scenario (examples/milk/) and the
//! office (examples/office/): every step's SVG parses as XML and draws every
//! BoP node of that step with its class, the winner and its action are
//! outlined, a node keeps its position from step to step, the page has no
//! external reference, DOT parses, a stored episode is explained without a
//! write, and the page works in a real browser (headless Chromium).

use assert_cmd::Command;
use oxigraph::model::NamedNode;
use quick_xml::events::Event;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use wasn::engine::{Config, Engine};
use wasn::model::NodeClass;
use wasn::session::Session;
use wasn::store::Store;

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

fn example(name: &str, file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(name)
        .join(file)
}

const EXAMPLES: [&str; 2] = ["milk", "office"];

/// An XML element: name, attributes, children, text.
#[derive(Debug, Default, Clone)]
struct El {
    name: String,
    attrs: BTreeMap<String, String>,
    children: Vec<El>,
    text: String,
}

impl El {
    fn walk<'a>(&'a self, out: &mut Vec<&'a El>) {
        out.push(self);
        for c in &self.children {
            c.walk(out);
        }
    }

    fn all(&self) -> Vec<&El> {
        let mut out = Vec::new();
        self.walk(&mut out);
        out
    }

    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.get(name).map(String::as_str)
    }

    fn classes(&self) -> Vec<&str> {
        self.attr("class").unwrap_or("").split(' ').collect()
    }

    fn text_all(&self) -> String {
        let mut t = self.text.clone();
        for c in &self.children {
            t.push_str(&c.text_all());
        }
        t
    }
}

/// Parses `text` as XML (an HTML page written as XML too); fails on any
/// syntax error or unbalanced tag.
fn parse(text: &str) -> Result<El> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut stack = vec![El::default()];
    // The document's one element, under an anonymous root.
    loop {
        match reader.read_event()? {
            Event::Start(e) => stack.push(element(&e)?),
            Event::Empty(e) => {
                let el = element(&e)?;
                stack.last_mut().ok_or("unbalanced")?.children.push(el);
            }
            Event::End(_) => {
                let done = stack.pop().ok_or("unbalanced")?;
                stack.last_mut().ok_or("unbalanced")?.children.push(done);
            }
            Event::Text(t) => {
                let s = t.unescape()?;
                stack.last_mut().ok_or("unbalanced")?.text.push_str(&s);
            }
            Event::Eof => break,
            _ => {}
        }
    }
    assert_eq!(stack.len(), 1, "unclosed elements");
    let mut root = stack.pop().ok_or("empty")?;
    assert_eq!(root.children.len(), 1, "one document element");
    Ok(root.children.remove(0))
}

fn element(e: &quick_xml::events::BytesStart<'_>) -> Result<El> {
    let mut attrs = BTreeMap::new();
    for a in e.attributes() {
        let a = a?;
        attrs.insert(
            String::from_utf8(a.key.as_ref().to_vec())?,
            a.unescape_value()?.into_owned(),
        );
    }
    Ok(El {
        name: String::from_utf8(e.name().as_ref().to_vec())?,
        attrs,
        ..El::default()
    })
}

/// `iri` with the episode's own IRI (minted anew in every session) cut:
/// `urn:wasn:episode:…/dummy/3` is `episode/dummy/3` whatever the session.
fn key(iri: &str) -> String {
    match (iri.strip_prefix("urn:wasn:episode:"), iri.find('/')) {
        (Some(_), Some(slash)) => format!("episode{}", &iri[slash..]),
        _ => iri.to_owned(),
    }
}

/// The class name a BoP node must be drawn with, from the BoP itself.
fn expected_kind(n: &wasn::bop::Node) -> &'static str {
    if n.dummy {
        return "dummy";
    }
    match n.class {
        NodeClass::Space => "place",
        NodeClass::Object
            if n.types
                .iter()
                .any(|t| t.as_str() == "https://w3id.org/wasn/omrkf#Furniture") =>
        {
            "furniture"
        }
        NodeClass::Object => "object",
        NodeClass::Context => "context",
        NodeClass::Perception => "input",
        NodeClass::Action => "action",
        NodeClass::Other => "other",
    }
}

/// One step as an independent session saw it: every BoP node (IRI, kind),
/// the recommendation (action, target) and the node it is about (the
/// target, or the dummy standing for it).
type Seen = (
    Vec<(String, &'static str)>,
    Option<(String, String)>,
    Option<String>,
);

fn store_of(name: &str) -> Result<Store> {
    let store = Store::in_memory()?;
    let kb = std::fs::read_to_string(example(name, "kb.ttl"))?;
    store.load_turtle("kb.ttl", &kb)?;
    Ok(store)
}

/// The example's script through a session of its own, step by step.
fn seen(name: &str) -> Result<Vec<Seen>> {
    let store = store_of(name)?;
    let mut session = Session::new(Engine::new(&store, Config::default())?, false)?;
    let script = std::fs::read_to_string(example(name, "scenario.jsonl"))?;
    let mut out = Vec::new();
    for line in script.lines().map(str::trim) {
        if line.is_empty() || line.starts_with("//") {
            continue;
        }
        let r = session.handle_line(line);
        let rec = r.step.as_ref().and_then(|s| s.recommendation.as_ref());
        let rec = rec.map(|r| (r.action.as_str().to_owned(), r.target.as_str().to_owned()));
        let about = session
            .episode()
            .zip(rec.as_ref())
            .and_then(|(ep, (_, target))| {
                let t = NamedNode::new(target.as_str()).ok()?;
                match ep.bop().id(&t).filter(|&id| !ep.bop().node(id).removed) {
                    Some(_) => Some(key(target)),
                    None => ep
                        .dummies()
                        .iter()
                        .rev()
                        .find(|d| d.input == wasn::engine::DummyInput::Named(t.clone()))
                        .map(|d| key(ep.bop().node(d.node).iri.as_str())),
                }
            });
        let nodes = session.episode().map_or_else(Vec::new, |ep| {
            ep.bop()
                .nodes()
                .map(|(_, n)| (key(n.iri.as_str()), expected_kind(n)))
                .collect()
        });
        out.push((nodes, rec, about));
    }
    Ok(out)
}

/// The example explained through the library: each step's SVG, parsed.
fn drawn(name: &str) -> Result<(wasn::explain::Trace, Vec<El>)> {
    let store = store_of(name)?;
    let mut session = Session::new(Engine::new(&store, Config::default())?, false)?;
    let script = std::fs::read_to_string(example(name, "scenario.jsonl"))?;
    let trace = wasn::explain::replay_script(&mut session, name, &script);
    let dir = tempfile::tempdir()?;
    let files = wasn::explain::write(&trace, dir.path(), wasn::explain::Format::Svg)?;
    let mut svgs = Vec::new();
    for f in files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "svg"))
    {
        svgs.push(parse(&std::fs::read_to_string(f)?)?);
    }
    Ok((trace, svgs))
}

/// The drawn nodes of an SVG by key (the legend's samples have none).
fn nodes(svg: &El) -> BTreeMap<String, &El> {
    svg.all()
        .into_iter()
        .filter(|e| e.name == "g" && e.classes().contains(&"node"))
        .filter_map(|e| Some((key(e.attr("data-key")?), e)))
        .collect()
}

#[test]
fn every_step_draws_every_bop_node_with_its_class() -> Result {
    for name in EXAMPLES {
        let truth = seen(name)?;
        let (trace, svgs) = drawn(name)?;
        assert_eq!(svgs.len(), truth.len(), "{name}: one SVG per request");
        assert_eq!(trace.steps.len(), truth.len());
        let mut last: Vec<(String, &str)> = Vec::new();
        for (i, ((bop, _, _), svg)) in truth.iter().zip(&svgs).enumerate() {
            assert_eq!(svg.name, "svg", "{name} step {}", i + 1);
            // After the outcome the session has no episode: the last BoP is drawn.
            let expected = if bop.is_empty() { &last } else { bop };
            let drawn = nodes(svg);
            assert!(!expected.is_empty(), "{name} step {}: an empty BoP", i + 1);
            for (iri, kind) in expected {
                let g = drawn
                    .get(iri)
                    .unwrap_or_else(|| panic!("{name} step {}: {iri} not drawn", i + 1));
                assert!(
                    g.classes().contains(kind),
                    "{name}: {iri} is not drawn as {kind}"
                );
                // The activation is in the tooltip.
                let title = g.children.iter().find(|c| c.name == "title");
                let tip = title.map(El::text_all).unwrap_or_default();
                assert!(
                    tip.contains("activation"),
                    "{name}: {iri} has no activation: {tip}"
                );
            }
            if !bop.is_empty() {
                last.clone_from(bop);
            }
        }
        // The paper's scenario and the office both make a dummy node.
        assert!(
            svgs.iter()
                .any(|s| nodes(s).values().any(|g| g.classes().contains(&"dummy"))),
            "{name}: no dummy drawn"
        );
    }
    Ok(())
}

#[test]
fn the_winner_and_its_action_are_outlined() -> Result {
    for name in EXAMPLES {
        let truth = seen(name)?;
        let (_, svgs) = drawn(name)?;
        let mut outlined = 0;
        for (i, ((_, rec, about), svg)) in truth.iter().zip(&svgs).enumerate() {
            let drawn = nodes(svg);
            let winners: Vec<&String> = drawn
                .iter()
                .filter(|(_, g)| g.classes().contains(&"winner"))
                .map(|(k, _)| k)
                .collect();
            match rec.as_ref().zip(about.as_ref()) {
                Some(((action, _), about)) => {
                    let mut expected = vec![action, about];
                    expected.sort();
                    assert_eq!(winners, expected, "{name} step {}", i + 1);
                    let halo = drawn[about]
                        .children
                        .iter()
                        .any(|c| c.classes() == ["halo"]);
                    assert!(halo, "{name} step {}: the winner has no outline", i + 1);
                    outlined += 1;
                }
                None => assert!(winners.is_empty(), "{name} step {}: {winners:?}", i + 1),
            }
        }
        assert!(outlined >= 3, "{name}: {outlined} recommendations");
    }
    Ok(())
}

/// Where a node's label is drawn: its position.
fn positions(svg: &El) -> BTreeMap<String, (String, String)> {
    nodes(svg)
        .into_iter()
        .filter_map(|(k, g)| {
            let t = g.children.iter().find(|c| c.name == "text")?;
            Some((k, (t.attr("x")?.to_owned(), t.attr("y")?.to_owned())))
        })
        .collect()
}

#[test]
fn a_node_keeps_its_position_from_step_to_step() -> Result {
    for name in EXAMPLES {
        let (_, svgs) = drawn(name)?;
        let mut compared = 0;
        for pair in svgs.windows(2) {
            let (a, b) = (positions(&pair[0]), positions(&pair[1]));
            for (key, at) in &a {
                if let Some(then) = b.get(key) {
                    assert_eq!(at, then, "{name}: {key} moved");
                    compared += 1;
                }
            }
        }
        assert!(compared > 20, "{name}: only {compared} nodes in two steps");
        // Distinct nodes do not sit on one another.
        let last = positions(svgs.last().ok_or("no step")?);
        let mut at: Vec<&(String, String)> = last.values().collect();
        at.sort();
        at.dedup();
        assert_eq!(at.len(), last.len(), "{name}: two nodes at one place");
    }
    Ok(())
}

fn wasn() -> Command {
    let mut c = Command::cargo_bin("wasn").expect("binary built");
    c.env_remove("WASN_STORE");
    c
}

/// `wasn explain --replay` on an example into a fresh directory.
fn explain_example(name: &str, format: &str) -> Result<tempfile::TempDir> {
    let dir = tempfile::tempdir()?;
    wasn()
        .args(["--memory", "explain", "--replay"])
        .arg(example(name, "scenario.jsonl"))
        .arg("--load")
        .arg(example(name, "kb.ttl"))
        .arg("--out")
        .arg(dir.path())
        .args(["--format", format])
        .assert()
        .success();
    Ok(dir)
}

/// Whether an attribute would make the browser fetch something.
fn external(name: &str, value: &str) -> bool {
    let v = value.trim().to_ascii_lowercase();
    matches!(name, "src" | "href" | "xlink:href" | "action" | "srcset")
        && !v.starts_with('#')
        && !v.starts_with("data:")
}

#[test]
fn the_page_is_self_contained_and_has_every_step() -> Result {
    for name in EXAMPLES {
        let truth = seen(name)?;
        let dir = explain_example(name, "svg")?;
        let html = std::fs::read_to_string(dir.path().join("index.html"))?;
        let page = parse(html.trim_start_matches("<!DOCTYPE html>"))?;
        let all = page.all();
        for e in &all {
            for (k, v) in &e.attrs {
                assert!(!external(k, v), "{name}: <{} {k}={v:?}> fetches", e.name);
            }
            assert!(
                e.name != "link" && e.name != "iframe",
                "{name}: a <{}>",
                e.name
            );
        }
        let scripts: Vec<&&El> = all.iter().filter(|e| e.name == "script").collect();
        assert_eq!(scripts.len(), 1, "{name}: one inline script");
        assert!(scripts[0].attr("src").is_none() && !scripts[0].text.trim().is_empty());
        let lower = html.to_ascii_lowercase();
        assert!(!lower.contains("url(http") && !lower.contains("@import"));
        let sections: Vec<&&El> = all
            .iter()
            .filter(|e| e.name == "section" && e.classes().contains(&"step"))
            .collect();
        assert_eq!(sections.len(), truth.len(), "{name}: one section per step");
        for (i, (s, (_, rec, _))) in sections.iter().zip(&truth).enumerate() {
            assert_eq!(s.attr("data-step"), Some((i + 1).to_string().as_str()));
            assert!(
                s.all().iter().any(|e| e.name == "svg"),
                "{name}: step {} has no SVG",
                i + 1
            );
            if let Some((action, target)) = rec {
                let text = s.text_all();
                let short = |iri: &str| wasn::vocab::short(iri);
                let said = format!("{}({})", short(action), short(target));
                assert!(
                    text.contains(&said),
                    "{name} step {}: {said} not in the page",
                    i + 1
                );
            }
        }
        // The outcome's eq. (12) changes are drawn as before → after bars.
        let last = sections.last().ok_or("no step")?;
        let bars = last
            .all()
            .into_iter()
            .filter(|e| e.classes().contains(&"after"))
            .count();
        assert!(bars > 0, "{name}: no eq. (12) bars at the outcome");
        // Every change is on an edge of the BoP, and the drawing marks it.
        let changed = last
            .all()
            .into_iter()
            .filter(|e| e.name == "g" && e.classes().contains(&"changed"))
            .count();
        assert_eq!(changed, bars, "{name}: changed edges drawn");
        // The path sketch dots every step that reported a place.
        let visits = all
            .iter()
            .filter(|e| e.classes().contains(&"visit"))
            .count();
        assert!(visits >= truth.len() - 1, "{name}: {visits} visits");
    }
    Ok(())
}

#[test]
fn dot_parses_and_names_every_node() -> Result {
    for name in EXAMPLES {
        let truth = seen(name)?;
        let dir = explain_example(name, "dot")?;
        let mut last = Vec::new();
        for (i, (bop, _, _)) in truth.iter().enumerate() {
            let path = dir.path().join(format!("step-{:03}.dot", i + 1));
            let text = std::fs::read_to_string(&path)?;
            let mut parser = layout::gv::DotParser::new(&text);
            let graph = parser.process();
            assert!(graph.is_ok(), "{}: {:?}", path.display(), graph.err());
            let expected = if bop.is_empty() { &last } else { bop };
            for (iri, kind) in expected {
                let ids: Vec<String> = text
                    .lines()
                    .filter_map(|l| {
                        l.trim()
                            .strip_prefix('"')?
                            .split_once("\" [label=")
                            .map(|(k, _)| key(k))
                    })
                    .collect();
                assert!(ids.contains(iri), "{}: {iri} missing", path.display());
                assert!(text.contains(&format!("class=\"{kind}\"")));
            }
            if !bop.is_empty() {
                last.clone_from(bop);
            }
        }
        assert!(!dir.path().join("index.html").exists());
    }
    Ok(())
}

/// Everything of a store a command could write: its quads, episodes included.
fn dump(store: &Path) -> Result<(String, String)> {
    let export = wasn()
        .arg("--store")
        .arg(store)
        .args(["export", "--format", "nquads"])
        .output()?;
    let episodes = wasn()
        .arg("--store")
        .arg(store)
        .args(["episodes", "list", "--json"])
        .output()?;
    assert!(export.status.success() && episodes.status.success());
    Ok((
        String::from_utf8(export.stdout)?,
        String::from_utf8(episodes.stdout)?,
    ))
}

#[test]
fn a_stored_episode_is_explained_without_writing_to_the_store() -> Result {
    let tmp = tempfile::tempdir()?;
    let store = tmp.path().join("store");
    // The script stops before its outcome: a running episode.
    let script = std::fs::read_to_string(example("milk", "scenario.jsonl"))?;
    let running: Vec<&str> = script
        .lines()
        .filter(|l| !l.contains("\"outcome\""))
        .collect();
    let file = tmp.path().join("running.jsonl");
    std::fs::write(&file, running.join("\n"))?;
    wasn()
        .arg("--store")
        .arg(&store)
        .arg("replay")
        .arg(&file)
        .arg("--load")
        .arg(example("milk", "kb.ttl"))
        .assert()
        .success();
    let listed: serde_json::Value = serde_json::from_str(&dump(&store)?.1)?;
    let episode = listed[0]["iri"].as_str().ok_or("no episode")?.to_owned();
    assert_eq!(listed[0]["status"], "active");
    let before = dump(&store)?;
    let out = tmp.path().join("out");
    wasn()
        .arg("--store")
        .arg(&store)
        .args(["explain", "--episode", &episode, "--out"])
        .arg(&out)
        .assert()
        .success();
    assert_eq!(dump(&store)?, before, "explain wrote to the store");
    let requests = running.iter().filter(|l| l.starts_with('{')).count();
    let svgs = std::fs::read_dir(&out)?
        .filter(|f| {
            f.as_ref()
                .is_ok_and(|f| f.path().extension().is_some_and(|e| e == "svg"))
        })
        .count();
    assert_eq!(svgs, requests);
    // The replay starts from the recorded log: the page names the episode.
    let html = std::fs::read_to_string(out.join("index.html"))?;
    assert!(html.contains(&episode));
    // The store's episode is resumable still: a session picks it up.
    assert_eq!(
        serde_json::from_str::<serde_json::Value>(&dump(&store)?.1)?[0]["status"],
        "active"
    );
    Ok(())
}

#[test]
fn an_unknown_episode_is_refused_by_name() -> Result {
    let tmp = tempfile::tempdir()?;
    let store = tmp.path().join("store");
    wasn()
        .arg("--store")
        .arg(&store)
        .arg("load")
        .arg(example("milk", "kb.ttl"))
        .assert()
        .success();
    let out = wasn()
        .arg("--store")
        .arg(&store)
        .args(["explain", "--episode", "urn:wasn:episode:none", "--out"])
        .arg(tmp.path().join("out"))
        .output()?;
    assert!(!out.status.success());
    let err = String::from_utf8(out.stderr)?;
    assert!(err.contains("urn:wasn:episode:none"), "{err}");
    assert!(!tmp.path().join("out").join("index.html").exists());
    Ok(())
}

#[test]
fn text_from_a_robot_is_escaped_in_the_svg_and_the_page() -> Result {
    let tmp = tempfile::tempdir()?;
    let nasty = "<b>&\"x'</script>";
    let goal = serde_json::json!({"op": "goal", "target": "http://example.org/home#Milk_1",
        "at": "http://example.org/home#Node_1", "features": [{"elements": [nasty]}]});
    let file = tmp.path().join("nasty.jsonl");
    std::fs::write(&file, format!("{goal}\n"))?;
    let out = tmp.path().join("out");
    wasn()
        .args(["--memory", "explain", "--replay"])
        .arg(&file)
        .arg("--load")
        .arg(example("milk", "kb.ttl"))
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let html = std::fs::read_to_string(out.join("index.html"))?;
    let page = parse(html.trim_start_matches("<!DOCTYPE html>"))?;
    assert!(
        page.text_all().contains(nasty),
        "the text is not shown as sent"
    );
    assert!(!html.contains(nasty), "the text is not escaped");
    parse(&std::fs::read_to_string(out.join("step-001.svg"))?)?;
    Ok(())
}

/// Headless Chromium from Debian's `chromium` (`scripts/setup-tests.sh` installs it).
fn chromium() -> PathBuf {
    for name in ["chromium", "chromium-browser"] {
        let found = std::process::Command::new("which").arg(name).output();
        if let Ok(o) = found
            .as_ref()
            .map_err(|_| ())
            .and_then(|o| if o.status.success() { Ok(o) } else { Err(()) })
        {
            return PathBuf::from(String::from_utf8_lossy(&o.stdout).trim());
        }
    }
    panic!("this test needs Chromium: `bash scripts/setup-tests.sh` installs it");
}

fn headless(args: &[&str], url: &str) -> Result<std::process::Output> {
    let profile = tempfile::tempdir()?;
    Ok(std::process::Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(args)
        .arg(url)
        .output()?)
}

#[test]
fn the_page_works_in_headless_chromium() -> Result {
    let dir = explain_example("milk", "svg")?;
    let index = dir.path().join("index.html");
    let url = |hash: &str| format!("file://{}{hash}", index.display());
    let steps = seen("milk")?;
    let last = steps.len();
    for k in [1, 4, last] {
        let out = headless(&["--dump-dom"], &url(&format!("#step={k}")))?;
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let dom = String::from_utf8(out.stdout)?;
        // The script ran: it marks the body and shows step k alone.
        assert!(
            dom.contains(&format!("<body data-step=\"{k}\"")),
            "step {k} not chosen"
        );
        let shown = format!("step {k} of {last}");
        assert!(dom.contains(&shown), "{shown} not in the DOM");
        let visible: Vec<&str> = dom
            .split("<section")
            .skip(1)
            .filter(|s| !s.split('>').next().unwrap_or("").contains("hidden"))
            .collect();
        assert_eq!(
            visible.len(),
            1,
            "step {k}: {} sections shown",
            visible.len()
        );
        assert!(visible[0].contains(&format!("data-step=\"{k}\"")));
        if let Some((action, target)) = &steps[k - 1].1 {
            let said = format!(
                "{}({})",
                wasn::vocab::short(action),
                wasn::vocab::short(target)
            );
            assert!(visible[0].contains(&said), "step {k}: {said} not shown");
        }
    }
    // Screenshots at the first and last step: the page rendered (larger
    // than a blank page's, measured in the same run, and not the same).
    let blank = dir.path().join("blank.html");
    std::fs::write(&blank, "<!DOCTYPE html><html><body></body></html>")?;
    let mut sizes = Vec::new();
    for (page, name) in [
        (format!("file://{}", blank.display()), "blank.png"),
        (url("#step=1"), "first.png"),
        (url(&format!("#step={last}")), "last.png"),
    ] {
        let png = dir.path().join(name);
        let shot = format!("--screenshot={}", png.display());
        let out = headless(
            &[&shot, "--window-size=1400,1000", "--hide-scrollbars"],
            &page,
        )?;
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        sizes.push(std::fs::read(&png)?);
    }
    assert!(sizes[1].len() > 2 * sizes[0].len(), "step 1 looks blank");
    assert!(
        sizes[2].len() > 2 * sizes[0].len(),
        "the last step looks blank"
    );
    assert_ne!(sizes[1], sizes[2], "the slider changed nothing");
    Ok(())
}

#[test]
fn labels_of_the_episode_own_nodes_are_short() {
    let ep = "urn:wasn:episode:1-2-3";
    assert_eq!(
        wasn::explain::board::label("urn:wasn:episode:1-2-3/dummy/4", ep),
        "dummy 4"
    );
    let iri = NamedNode::new_unchecked("https://w3id.org/wasn/omrkf#goto");
    assert_eq!(wasn::explain::board::label(iri.as_str(), ep), "omrkf:goto");
}

/// `wasn bench tasks --trace-episode`: the simulated episode, replayed from
/// its log, is the episode the benchmark ran (the same recommendations, one
/// step per request), and its page is written.
#[test]
fn a_simulated_episode_is_traced_as_the_benchmark_ran_it() -> Result {
    use wasn::workload::tasks::Grid;
    let grid = Grid::quick(1);
    let cell = grid.cells()[1].label();
    let dynamics = wasn::workload::env::Dynamics::default();
    for n in [0, 1, 2] {
        let (c, result, trace) =
            wasn::workload::trace::trace_episode(&grid, dynamics, Some(&cell), n)?;
        assert_eq!(c.label(), cell);
        // One latency per request: goal, observations, outcome.
        assert_eq!(trace.steps.len(), result.latencies_ms.len(), "episode {n}");
        assert!(
            !trace.notes.iter().any(|t| t.contains("differs")),
            "episode {n}: {:?}",
            trace.notes
        );
        assert!(trace.steps.iter().all(|s| !s.board.nodes.is_empty()));
    }
    let unknown = wasn::workload::trace::trace_episode(&grid, dynamics, Some("no-such-cell"), 0);
    assert!(unknown.is_err_and(|e| e.to_string().contains(&cell)));
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("trace");
    wasn()
        .args([
            "bench",
            "tasks",
            "--quick",
            "--trace-episode",
            "2",
            "--trace-cell",
            &cell,
        ])
        .arg("--trace-out")
        .arg(&out)
        .assert()
        .success();
    let html = std::fs::read_to_string(out.join("index.html"))?;
    parse(html.trim_start_matches("<!DOCTYPE html>"))?;
    assert!(html.contains(&cell));
    Ok(())
}

#[test]
fn a_refused_request_is_named_by_line_and_drawn() -> Result {
    let tmp = tempfile::tempdir()?;
    let file = tmp.path().join("bad.jsonl");
    let goal = r#"{"op":"goal","target":"http://example.org/home#Milk_1","at":"http://example.org/home#Node_1"}"#;
    std::fs::write(
        &file,
        format!("{goal}\n// a comment\n{{\"op\":\"observe\",\"at\":\"nowhere\"}}\n"),
    )?;
    let out = tmp.path().join("out");
    let run = wasn()
        .args(["--memory", "explain", "--replay"])
        .arg(&file)
        .arg("--load")
        .arg(example("milk", "kb.ttl"))
        .arg("--out")
        .arg(&out)
        .output()?;
    assert!(!run.status.success());
    let err = String::from_utf8(run.stderr)?;
    assert!(err.contains("bad.jsonl:3: "), "{err}");
    assert!(!err.contains("bad.jsonl:1:"), "{err}");
    // The page shows both steps; the refused one keeps the last BoP.
    let html = std::fs::read_to_string(out.join("index.html"))?;
    assert!(html.contains("invalid IRI"));
    let (one, two) = (
        parse(&std::fs::read_to_string(out.join("step-001.svg"))?)?,
        parse(&std::fs::read_to_string(out.join("step-002.svg"))?)?,
    );
    assert_eq!(
        nodes(&one).keys().collect::<Vec<_>>(),
        nodes(&two).keys().collect::<Vec<_>>()
    );
    Ok(())
}
