//! Detections: what an object detector reports — class hypotheses with
//! scores, and optionally a tracker's identity, a position and feature
//! elements — grounded to the wASN's individuals (Section IV.B, eq. 7–8)
//! by class, by SIM over the features, and by place
//! (`docs/algorithm.md`, "Detections").
//!
//! Architecture invariant: a detection's evidence for an individual is a
//! hypothesis score times the fit of its features (`fit`: eq. 7 decides
//! the candidate, each contradicting element counts against it), in
//! \[0,1\]; it weighs the sensory input node, and below
//! `Config::detection_accept` it never declares the goal on its own.
//! Grounding reads the BoP and the growth rings the paper's
//! grounding reads, and two queries per frame (individuals, then their
//! features) for the classes found nowhere near.

use super::episode::{DummyInput, DummyStatus, Episode};
use super::explanation::{Grounding, Via};
use super::{Engine, EngineError};
use crate::algo::matching;
use crate::bop::NodeId;
use crate::vocab::{omrkf, wasn};
use oxigraph::model::vocab::{rdf, xsd};
use oxigraph::model::{
    BlankNode, GraphName, Literal, NamedNode, NamedOrBlankNode, Quad, Term, Triple,
};
use std::collections::HashSet;
use std::time::{Duration, Instant};

/// Rings around the robot's place whose individuals count as recorded
/// there: its node's furniture and room (1), what rests on that furniture
/// (2).
const PLACE_RINGS: usize = 2;

/// At most this many far individuals share an ambiguous detection's
/// evidence as sightings; more say too little of each
/// (`docs/algorithm.md`, "Detections").
const SHARED_AT_MOST: usize = 4;

/// What each detected feature element a model lacks multiplies the
/// evidence by (`docs/algorithm.md`, "Detections").
const MISMATCH: f64 = 0.25;

/// What the last request's detections cost the engine: checking them,
/// grounding them, and the dummies of the weak and the unknown. A
/// detection grounded strongly goes on as a named input, as an identity
/// does, and is not counted here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameTime {
    /// Detections in the frame.
    pub detections: usize,
    /// Time spent on them.
    pub took: Duration,
}

/// One class hypothesis of a detection.
#[derive(Debug, Clone, PartialEq)]
pub struct Hypothesis {
    /// A class of the ontology or of the knowledge base.
    pub class: NamedNode,
    /// The recogniser's score, in \[0,1\].
    pub score: f64,
}

/// One detection, field by field as `vision_msgs/Detection3D` carries it
/// (README, "Protocol").
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Detection {
    /// Class hypotheses (`results[].hypothesis`).
    pub hypotheses: Vec<Hypothesis>,
    /// A tracker's identity, when it is an individual of the KB (`id`).
    pub individual: Option<NamedNode>,
    /// Where it is in the map frame (`bbox.center.position`), in metres.
    pub position: Option<[f64; 3]>,
    /// Feature elements, compared with the models by SIM (eq. 7).
    pub features: Vec<String>,
}

/// A detection that does not make sense, with the field that says so.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {problem}")]
pub struct DetectionError {
    /// The field, as `detections[i].hypotheses[j].score`.
    pub field: String,
    /// What is wrong with it.
    pub problem: String,
}

impl Detection {
    /// How the explanation names it: the hypotheses with their scores.
    #[must_use]
    pub fn describe(&self) -> String {
        let mut parts: Vec<String> = self
            .hypotheses
            .iter()
            .map(|h| format!("{} {:.2}", h.class, h.score))
            .collect();
        if let Some(x) = &self.individual {
            parts.push(format!("id {x}"));
        }
        if !self.features.is_empty() {
            parts.push(format!("[{}]", self.features.join(", ")));
        }
        format!("detection {}", parts.join(", "))
    }

    /// The checks that need no knowledge base: something to ground, scores
    /// in \[0,1\], a finite position. `at` names the detection in errors.
    ///
    /// # Errors
    /// The first field that is wrong.
    pub fn check(&self, at: &str) -> Result<(), DetectionError> {
        let error = |field: String, problem: String| Err(DetectionError { field, problem });
        if self.hypotheses.is_empty() && self.individual.is_none() {
            return error(
                format!("{at}.hypotheses"),
                "a detection needs a class hypothesis or an individual".into(),
            );
        }
        for (j, h) in self.hypotheses.iter().enumerate() {
            if !(0.0..=1.0).contains(&h.score) {
                return error(
                    format!("{at}.hypotheses[{j}].score"),
                    format!("{} is not in [0, 1]", h.score),
                );
            }
        }
        if let Some(p) = self.position {
            if let Some(k) = p.iter().position(|c| !c.is_finite()) {
                return error(format!("{at}.position[{k}]"), "not a finite number".into());
            }
        }
        if let Some(k) = self.features.iter().position(String::is_empty) {
            return error(
                format!("{at}.features[{k}]"),
                "an empty feature element".into(),
            );
        }
        Ok(())
    }

    /// The hypothesis with the largest score.
    fn best(&self) -> Option<&Hypothesis> {
        self.hypotheses
            .iter()
            .max_by(|a, b| a.score.total_cmp(&b.score))
    }

    /// The best score among the hypotheses (1 without any: a tracker's
    /// identity alone).
    fn top_score(&self) -> f64 {
        self.best().map_or(1.0, |h| h.score)
    }
}

/// An individual a detection grounded to, with its evidence.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Matched {
    pub(super) individual: NamedNode,
    pub(super) evidence: f64,
    pub(super) label: String,
}

/// A detection that no individual of its classes explains.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Unknown {
    pub(super) class: NamedNode,
    pub(super) features: Vec<String>,
    pub(super) label: String,
}

/// What a frame's detections ground to.
#[derive(Debug, Default)]
pub(super) struct Frame {
    /// At or above the acceptance evidence: as a recogniser naming them.
    pub(super) strong: Vec<Matched>,
    /// Below it.
    pub(super) weak: Vec<Matched>,
    /// Classes with no individual to explain them: new things, or none.
    pub(super) unknown: Vec<Unknown>,
    /// Detections that several far individuals explain alike.
    pub(super) ambiguous: Vec<Grounding>,
    /// The individuals of those detections (a few at most), each with its
    /// share of the evidence: where each may be, for the map that learns
    /// (robot policy), never an input.
    pub(super) shared: Vec<(NamedNode, f64)>,
}

impl Frame {
    /// The evidence and label of a strong match for `x`.
    pub(super) fn strong_of(&self, x: &NamedNode) -> Option<(f64, &str)> {
        self.strong
            .iter()
            .find(|m| m.individual == *x)
            .map(|m| (m.evidence, m.label.as_str()))
    }
}

/// What a model's features make of a detection's: `MISMATCH` to the
/// power of the detected elements the best model (by eq. 7) lacks; `None`
/// when SIM stays below `threshold` (eq. 8). A thing without models fits
/// as 1.
fn fit(detected: &[String], models: &[Vec<String>], threshold: f64) -> Option<f64> {
    if detected.is_empty() || models.is_empty() {
        return Some(1.0);
    }
    let (sim, best) = models
        .iter()
        .map(|m| (matching::sim(detected, m), m))
        .max_by(|a, b| a.0.total_cmp(&b.0))?;
    if sim < threshold {
        return None;
    }
    let lacking = detected.iter().filter(|e| !best.contains(e)).count();
    Some(MISMATCH.powi(i32::try_from(lacking).unwrap_or(i32::MAX)))
}

/// Noisy-OR of two independent looks' evidence: what a second look adds.
pub(super) fn combined(a: f64, b: f64) -> f64 {
    1.0 - (1.0 - a) * (1.0 - b)
}

impl Engine<'_> {
    /// What the last goal or observation's detections cost; `None` when
    /// it had none.
    #[must_use]
    pub fn last_frame(&self) -> Option<FrameTime> {
        (self.frame_time.detections > 0).then_some(self.frame_time)
    }

    /// Runs `f`, adding its time to the frame's ([`Self::last_frame`]):
    /// the frame's checks, its grounding, and what its weak and unknown
    /// detections leave (`Engine::cycle`).
    pub(super) fn timed<T>(&mut self, f: impl FnOnce(&mut Self) -> T) -> T {
        let start = Instant::now();
        let out = f(self);
        self.frame_time.took += start.elapsed();
        out
    }

    /// The checks that need the knowledge base: every class is a class of
    /// a context, object or space, every individual a COS individual.
    /// Starts the frame's clock.
    pub(super) fn check_detections(&mut self, detections: &[Detection]) -> Result<(), EngineError> {
        self.frame_time = FrameTime {
            detections: detections.len(),
            took: Duration::ZERO,
        };
        self.timed(|e| e.check_each(detections))
    }

    fn check_each(&mut self, detections: &[Detection]) -> Result<(), EngineError> {
        for (i, d) in detections.iter().enumerate() {
            let at = format!("detections[{i}]");
            d.check(&at).map_err(EngineError::Detection)?;
            for (j, h) in d.hypotheses.iter().enumerate() {
                if !self.kb.is_cos_class(&h.class) {
                    return Err(EngineError::Detection(DetectionError {
                        field: format!("{at}.hypotheses[{j}].class"),
                        problem: format!(
                            "<{}> is not a class under omrkf:Context, omrkf:Object or omrkf:Space",
                            h.class
                        ),
                    }));
                }
            }
            if let Some(x) = &d.individual {
                if self.kb.exists(x)? && !self.kb.info(x)?.class.is_cos() {
                    return Err(EngineError::Detection(DetectionError {
                        field: format!("{at}.individual"),
                        problem: format!("<{x}> is not a context, object or space individual"),
                    }));
                }
            }
        }
        Ok(())
    }

    /// Grounds a frame of detections, one individual per detection at
    /// most and each individual once: a tracker's known identity first,
    /// then the individuals recorded at the robot's place, then the BoP's
    /// (the goal and its chain), then the knowledge base at large. Within
    /// a tier the larger evidence wins; detections go in order of their
    /// best score.
    pub(super) fn ground_detections(
        &mut self,
        ep: &mut Episode,
        detections: &[Detection],
    ) -> Result<Frame, EngineError> {
        let mut frame = Frame::default();
        if detections.is_empty() {
            return Ok(frame);
        }
        let mut order: Vec<usize> = (0..detections.len()).collect();
        order.sort_by(|&a, &b| {
            detections[b]
                .top_score()
                .total_cmp(&detections[a].top_score())
        });
        let mut taken: HashSet<NodeId> = HashSet::new();
        let mut found: Vec<Option<(NodeId, f64)>> = vec![None; detections.len()];
        // A tracker's identity, when the KB knows it or an earlier frame of
        // the episode grounded that track, and a hypothesis (if any) agrees
        // with its classes.
        let mut tracks: Vec<Option<&NamedNode>> = vec![None; detections.len()];
        for &i in &order {
            let d = &detections[i];
            let Some(x) = &d.individual else { continue };
            let id = match self.add_node(ep, x)? {
                Some(id) => Some(id),
                None => {
                    tracks[i] = Some(x);
                    match ep.tracks.get(x).cloned() {
                        Some(known) => self.add_node(ep, &known)?,
                        None => None,
                    }
                }
            };
            if let Some(id) = id {
                if let Some(e) = self.evidence(ep, d, id) {
                    taken.insert(id);
                    found[i] = Some((id, e));
                }
            }
        }
        // The robot's place (rings around it, as the paper's grounding
        // grows) and the BoP (what the episode is about) are searched
        // together: evidence first, then the place, so that a thing whose
        // features fit better wins over a look-alike recorded here.
        let rings = PLACE_RINGS.min(self.config.growth_limit);
        let mut near: HashSet<NodeId> = HashSet::new();
        let mut visited: HashSet<NamedNode> = HashSet::new();
        let mut frontier: Vec<NamedNode> = super::growth::anchors(ep)
            .iter()
            .map(|&id| ep.bop.node(id).iri.clone())
            .collect();
        visited.extend(frontier.iter().cloned());
        for _ in 0..rings {
            if frontier.is_empty() {
                break;
            }
            frontier = self.grow_ring(ep, &frontier, &mut visited)?;
            near.extend(frontier.iter().filter_map(|f| ep.bop.id(f)));
        }
        self.assign(ep, detections, &order, &near, &mut taken, &mut found);
        let far: Vec<&Detection> = order
            .iter()
            .filter(|&&i| found[i].is_none())
            .map(|&i| &detections[i])
            .collect();
        self.prefetch_far(&far)?;
        for &i in &order {
            let d = &detections[i];
            let label = d.describe();
            let strong = frame.strong.len();
            if let Some((id, evidence)) = found[i] {
                let m = Matched {
                    individual: ep.bop.node(id).iri.clone(),
                    evidence,
                    label,
                };
                if evidence >= self.config.detection_accept {
                    frame.strong.push(m);
                } else {
                    frame.weak.push(m);
                }
            } else {
                self.ground_far(d, label, &mut frame)?;
            }
            // A track grounded strongly keeps its individual for the
            // episode's later frames.
            if let (Some(t), Some(m)) = (tracks[i], frame.strong.get(strong)) {
                ep.tracks.insert(t.clone(), m.individual.clone());
            }
        }
        Ok(frame)
    }

    /// Reads what [`Self::ground_far`] needs for the detections nothing
    /// near explains, in one query for their classes' individuals and one
    /// for those individuals' features: a frame costs two round trips, not
    /// two per detection.
    fn prefetch_far(&mut self, far: &[&Detection]) -> Result<(), EngineError> {
        let classes: Vec<Vec<NamedNode>> = far
            .iter()
            .filter_map(|d| d.best())
            .map(|h| self.kb.subclasses(&h.class))
            .collect();
        self.kb.prefetch_individuals(&classes.concat())?;
        let mut candidates = Vec::new();
        for (d, classes) in far.iter().filter(|d| d.best().is_some()).zip(&classes) {
            let (xs, more) = self.kb.individuals_of(classes)?;
            if !d.features.is_empty() && !more {
                candidates.extend(xs);
            }
        }
        self.kb.prefetch_facts(&candidates)
    }

    /// A detection nothing near explains: the one individual of its best
    /// class the KB has (seen where the wASN does not expect it: the
    /// paper's dummy for a far input), a new thing when it has none, and
    /// ambiguous when it has several that SIM does not tell apart.
    fn ground_far(
        &mut self,
        d: &Detection,
        label: String,
        frame: &mut Frame,
    ) -> Result<(), EngineError> {
        let Some(best) = d.best() else {
            // A tracker's identity the KB does not know, and no class.
            frame
                .ambiguous
                .push(Grounding::unmatched(label, Via::Unmatched, 0));
            return Ok(());
        };
        let classes = self.kb.subclasses(&best.class);
        let (mut individuals, more) = self.kb.individuals_of(&classes)?;
        let mut factor = 1.0;
        if !d.features.is_empty() && !more {
            // The individuals that fit best, as near candidates are ranked:
            // a look-alike whose model lacks a detected element drops out.
            let threshold = self.config.match_threshold;
            let mut fits = Vec::with_capacity(individuals.len());
            for x in individuals {
                if let Some(f) = fit(&d.features, &self.kb.info(&x)?.features, threshold) {
                    fits.push((x, f));
                }
            }
            let top = fits.iter().map(|f| f.1).fold(0.0, f64::max);
            factor = top;
            individuals = fits
                .into_iter()
                .filter(|f| f.1 >= top)
                .map(|f| f.0)
                .collect();
        }
        let taken_far = |x: &NamedNode| {
            frame
                .strong
                .iter()
                .chain(&frame.weak)
                .any(|m| m.individual == *x)
        };
        individuals.retain(|x| !taken_far(x));
        match individuals.as_slice() {
            [] if !more => frame.unknown.push(Unknown {
                class: best.class.clone(),
                features: d.features.clone(),
                label,
            }),
            [x] if !more => {
                let m = Matched {
                    individual: x.clone(),
                    evidence: best.score * factor,
                    label,
                };
                if m.evidence >= self.config.detection_accept {
                    frame.strong.push(m);
                } else {
                    frame.weak.push(m);
                }
            }
            xs => {
                if !more && xs.len() <= SHARED_AT_MOST {
                    let share = best.score * factor / xs.len() as f64;
                    frame.shared.extend(xs.iter().map(|x| (x.clone(), share)));
                }
                frame.ambiguous.push(Grounding::unmatched(
                    label,
                    Via::Unmatched,
                    self.config.growth_limit,
                ));
            }
        }
        Ok(())
    }

    /// Greedy assignment over every (detection, BoP node) pair: the
    /// largest evidence first, then a node recorded at the robot's place
    /// (`near`), then the detection's order and the node's IRI; each
    /// detection and each node at most once.
    fn assign(
        &self,
        ep: &Episode,
        detections: &[Detection],
        order: &[usize],
        near: &HashSet<NodeId>,
        taken: &mut HashSet<NodeId>,
        found: &mut [Option<(NodeId, f64)>],
    ) {
        let ids = ep.bop.live_by_iri();
        let mut pairs: Vec<(f64, bool, usize, usize, NodeId)> = Vec::new();
        for (rank, &i) in order.iter().enumerate() {
            if found[i].is_some() {
                continue;
            }
            for (k, &id) in ids.iter().enumerate() {
                if taken.contains(&id) {
                    continue;
                }
                if let Some(e) = self.evidence(ep, &detections[i], id) {
                    pairs.push((e, near.contains(&id), rank, k, id));
                }
            }
        }
        pairs.sort_by(|a, b| {
            b.0.total_cmp(&a.0)
                .then(b.1.cmp(&a.1))
                .then(a.2.cmp(&b.2))
                .then(a.3.cmp(&b.3))
        });
        for (e, _, rank, _, id) in pairs {
            let i = order[rank];
            if found[i].is_none() && !taken.contains(&id) {
                taken.insert(id);
                found[i] = Some((id, e));
            }
        }
    }

    /// A detection's evidence for a BoP node: the best score of a
    /// hypothesis the node is an individual of, times the [`fit`] of the
    /// detection's features with the node's models.
    /// `None`: not a candidate (another class, a dummy, SIM below the
    /// match threshold). Without hypotheses a tracker's identity weighs 1.
    fn evidence(&self, ep: &Episode, d: &Detection, id: NodeId) -> Option<f64> {
        let n = ep.bop.node(id);
        if n.removed || n.dummy || !n.class.is_cos() || Some(id) == ep.location {
            return None;
        }
        // A hypothesis the detector rates below acceptance is an
        // alternative only when none reaches it.
        let accept = self.config.detection_accept;
        let floor = if d.top_score() >= accept { accept } else { 0.0 };
        let score = if d.hypotheses.is_empty() {
            1.0
        } else {
            d.hypotheses
                .iter()
                .filter(|h| h.score >= floor && self.kb.is_a(&n.types, &h.class))
                .map(|h| h.score)
                .fold(None, |m: Option<f64>, s| Some(m.map_or(s, |m| m.max(s))))?
        };
        // eq. (7) decides whether the node is a candidate; each detected
        // element its best model lacks then counts against it, as a
        // detector's attribute that contradicts the model would.
        fit(&d.features, &n.features, self.config.match_threshold).map(|f| score * f)
    }

    /// A detection of a class with no individual: a dummy of that class
    /// (eq. 5–6), merged into a new individual once seen again.
    pub(super) fn detect_unknown(
        &mut self,
        ep: &mut Episode,
        u: &Unknown,
        time: &str,
        new_dummies: &mut Vec<NodeId>,
    ) -> Result<Grounding, EngineError> {
        let limit = self.config.growth_limit;
        if !self.config.dummies {
            return Ok(Grounding::unmatched(u.label.clone(), Via::Unmatched, limit));
        }
        let class = self.kb.class_of(&u.class);
        let input = DummyInput::Detected {
            class: u.class.clone(),
            features: u.features.clone(),
        };
        self.make_dummy(ep, input, class, time, new_dummies)?;
        Ok(Grounding::unmatched(u.label.clone(), Via::Dummy, limit))
    }
}

/// The individuals that confirmed detections created (a merged dummy of
/// a class no individual explained): `x rdf:type class` with a reifier of
/// its provenance (inferred, when, by which episode), and the detection's
/// features as the new individual's model.
pub(super) fn created_quads(ep: &Episode, insert: &mut Vec<Quad>) {
    let g = GraphName::DefaultGraph;
    for d in &ep.dummies {
        let DummyInput::Detected { class, features } = &d.input else {
            continue;
        };
        let x = ep.bop.node(d.node).iri.clone();
        if d.status != DummyStatus::Merged || d.merged_with.as_ref() != Some(&x) {
            continue;
        }
        let typed = Triple::new(x.clone(), rdf::TYPE, class.clone());
        insert.push(Quad::new(x.clone(), rdf::TYPE, class.clone(), g.clone()));
        let r: NamedOrBlankNode = BlankNode::default().into();
        let reified = Term::Triple(Box::new(typed));
        insert.push(Quad::new(r.clone(), rdf::REIFIES, reified, g.clone()));
        insert.push(Quad::new(
            r.clone(),
            wasn::INFERRED,
            Literal::from(true),
            g.clone(),
        ));
        let when = Literal::new_typed_literal(&d.time, xsd::DATE_TIME);
        insert.push(Quad::new(r.clone(), wasn::OBSERVED_AT, when, g.clone()));
        insert.push(Quad::new(r, wasn::EPISODE, ep.iri.clone(), g.clone()));
        if !features.is_empty() {
            let model = NamedNode::new_unchecked(format!("{}/model", x.as_str()));
            insert.push(Quad::new(
                x.clone(),
                omrkf::HAS_FEATURE,
                model.clone(),
                g.clone(),
            ));
            insert.push(Quad::new(
                model.clone(),
                rdf::TYPE,
                omrkf::FEATURE,
                g.clone(),
            ));
            for e in features {
                let element = Literal::from(e.as_str());
                insert.push(Quad::new(model.clone(), omrkf::ELEMENT, element, g.clone()));
            }
        }
    }
}

impl Engine<'_> {
    /// What a frame leaves once the pending dummies took theirs: a weak
    /// detection of the goal asks for a check first (a dummy for the goal,
    /// eq. 5–6, carrying the detection's evidence), other weak ones are
    /// inputs of their evidence, a class no individual explains gets a
    /// dummy, and an ambiguous detection is an unmatched input.
    pub(super) fn ground_rest(
        &mut self,
        ep: &mut Episode,
        frame: Frame,
        grounding: &mut Vec<Grounding>,
        time: &str,
        new_dummies: &mut Vec<NodeId>,
    ) -> Result<(), EngineError> {
        for m in frame.weak {
            if m.individual == ep.goal && self.config.dummies {
                let goal = DummyInput::Named(ep.goal.clone());
                let pending = ep
                    .dummies
                    .iter()
                    .any(|d| d.status == DummyStatus::Pending && d.input == goal);
                if !pending {
                    let class = self.kb.info(&ep.goal.clone())?.class;
                    self.make_dummy(ep, goal, class, time, new_dummies)?;
                    if let Some(d) = ep.dummies.last_mut() {
                        d.evidence = m.evidence;
                    }
                }
                grounding.push(Grounding::unmatched(m.label, Via::Dummy, 0));
                continue;
            }
            let g = self.ground_named(ep, &m.individual, m.evidence, m.label, time, new_dummies)?;
            grounding.push(g);
        }
        for u in &frame.unknown {
            grounding.push(self.detect_unknown(ep, u, time, new_dummies)?);
        }
        grounding.extend(frame.ambiguous);
        Ok(())
    }
}
