//! Typed views of wASN knowledge: validated weights, knowledge classes,
//! weighted edges (eq. 1), the relation schema, the class index and the
//! rules that read them (the strongest of several reifiers, inherited
//! couplings).
//!
//! Architecture invariant: no IO and no SPARQL. The store fills these types
//! from its named queries; everything here is plain computation on them.

use crate::vocab::omrkf;
use oxigraph::model::{
    Literal, NamedNode, NamedNodeRef, NamedOrBlankNode, Quad, Term, Triple, vocab::xsd,
};
use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};
use std::fmt;

/// The weight of an edge stated without a `wasn:weight` annotation.
///
/// 0.5 says "related, strength unknown": it neither dominates nor vanishes in
/// eq. (9), and eq. (12) can move it either way.
pub const DEFAULT_WEIGHT: f64 = 0.5;

/// A weight in \[0,1\], never NaN (eq. 1).
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct Weight(f64);

/// A weight that is not a number in \[0,1\].
#[derive(Debug, Clone, thiserror::Error)]
#[error("weight {value} is not a number in [0,1]")]
pub struct WeightError {
    /// The offending lexical form or value.
    pub value: String,
}

impl Weight {
    /// Zero.
    pub const ZERO: Self = Self(0.0);
    /// One.
    pub const ONE: Self = Self(1.0);

    /// Validates `value`.
    ///
    /// # Errors
    /// When `value` is NaN or outside \[0,1\].
    pub fn new(value: f64) -> Result<Self, WeightError> {
        if (0.0..=1.0).contains(&value) {
            Ok(Self(value))
        } else {
            Err(WeightError {
                value: value.to_string(),
            })
        }
    }

    /// Clamps `value` into \[0,1\]; NaN becomes 0. For the results of eq. (12).
    #[must_use]
    pub fn saturating(value: f64) -> Self {
        if value.is_nan() {
            Self(0.0)
        } else {
            Self(value.clamp(0.0, 1.0))
        }
    }

    /// The value.
    #[must_use]
    pub fn get(self) -> f64 {
        self.0
    }

    /// Reads a weight from an RDF literal of a numeric XSD datatype.
    ///
    /// # Errors
    /// When the literal is not numeric or not in \[0,1\].
    pub fn from_literal(literal: &Literal) -> Result<Self, WeightError> {
        let numeric = [xsd::DOUBLE, xsd::DECIMAL, xsd::FLOAT, xsd::INTEGER];
        let err = || WeightError {
            value: literal.to_string(),
        };
        if !numeric.contains(&literal.datatype()) {
            return Err(err());
        }
        // Decimals are exact: parsed as f64, 1.00000000000000000001 would
        // round to 1 and pass.
        let exact = literal.datatype() == xsd::DECIMAL || literal.datatype() == xsd::INTEGER;
        let integer = literal.datatype() == xsd::INTEGER;
        if exact && !exact_in_unit_interval(literal.value(), integer) {
            return Err(err());
        }
        let value: f64 = literal.value().trim().parse().map_err(|_| err())?;
        Self::new(value).map_err(|_| err())
    }

    /// Reads a weight from any term.
    ///
    /// # Errors
    /// When the term is not a numeric literal in \[0,1\].
    pub fn from_term(term: &Term) -> Result<Self, WeightError> {
        match term {
            Term::Literal(l) => Self::from_literal(l),
            other => Err(WeightError {
                value: other.to_string(),
            }),
        }
    }

    /// The weight as an `xsd:double` literal.
    #[must_use]
    pub fn to_literal(self) -> Literal {
        Literal::from(self.0)
    }
}

/// Whether an `xsd:decimal` (or, with `integer`, `xsd:integer`) lexical
/// form is well formed and its exact value in \[0,1\].
fn exact_in_unit_interval(lexical: &str, integer: bool) -> bool {
    let s = lexical.trim();
    let (negative, body) = match s.as_bytes().first() {
        Some(b'-') => (true, &s[1..]),
        Some(b'+') => (false, &s[1..]),
        _ => (false, s),
    };
    let (whole, fraction) = match body.split_once('.') {
        Some(_) if integer => return false,
        Some(parts) => parts,
        None => (body, ""),
    };
    let digits = |t: &str| t.bytes().all(|b| b.is_ascii_digit());
    if (whole.is_empty() && fraction.is_empty()) || !digits(whole) || !digits(fraction) {
        return false;
    }
    let whole = whole.trim_start_matches('0');
    let no_fraction = fraction.bytes().all(|b| b == b'0');
    if negative {
        return whole.is_empty() && no_fraction;
    }
    whole.is_empty() || (whole == "1" && no_fraction)
}

impl Default for Weight {
    /// The weight of a triple stated without one: an RDF tuple (eq. 2) is
    /// a wASN tuple (eq. 1) of strength unknown.
    fn default() -> Self {
        Self(DEFAULT_WEIGHT)
    }
}

impl fmt::Display for Weight {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

/// The knowledge class of a node (Section III.A).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum NodeClass {
    /// Perception (input nodes and features).
    Perception,
    /// Context.
    Context,
    /// Object.
    Object,
    /// Space.
    Space,
    /// Action.
    Action,
    /// A node of none of the classes above (for example an untyped IRI).
    Other,
}

impl NodeClass {
    /// Whether the class is one of Context, Object, Space (eq. 10's domain).
    #[must_use]
    pub fn is_cos(self) -> bool {
        matches!(self, Self::Context | Self::Object | Self::Space)
    }
}

/// A weighted edge `predicate(subject, object, weight)` (eq. 1).
#[derive(Debug, Clone, PartialEq)]
pub struct WeightedEdge {
    /// Subject.
    pub subject: NamedNode,
    /// Predicate.
    pub predicate: NamedNode,
    /// Object.
    pub object: NamedNode,
    /// Weight; [`DEFAULT_WEIGHT`] when the triple carries none.
    pub weight: Weight,
    /// Whether the triple carries an explicit weight.
    pub explicit: bool,
}

/// The stronger of two optional weights: a triple stated with several
/// reifiers weighs as its strongest one; a stated weight beats none.
#[must_use]
pub fn strongest(a: Option<Weight>, b: Option<Weight>) -> Option<Weight> {
    match (a, b) {
        (Some(a), Some(b)) => Some(if a >= b { a } else { b }),
        (a, b) => a.or(b),
    }
}

/// Action IRI → (action, weight): couplings keyed by IRI text so they come
/// out in a deterministic order.
pub type Couplings = BTreeMap<String, (NamedNode, Weight)>;

/// Adds `action` with `weight` to `couplings`, keeping the strongest weight
/// when the action is there already.
pub fn insert_strongest(couplings: &mut Couplings, action: &NamedNode, weight: Weight) {
    let entry = couplings
        .entry(action.as_str().to_owned())
        .or_insert((action.clone(), weight));
    if weight > entry.1 {
        entry.1 = weight;
    }
}

/// Reifier → the triple it reifies (`r rdf:reifies <<( s p o )>>`), over
/// a list of quads.
#[must_use]
pub fn reified(quads: &[Quad]) -> std::collections::HashMap<&NamedOrBlankNode, &Triple> {
    quads
        .iter()
        .filter(|q| q.predicate == oxigraph::model::vocab::rdf::REIFIES)
        .filter_map(|q| match &q.object {
            Term::Triple(t) => Some((&q.subject, &**t)),
            _ => None,
        })
        .collect()
}

/// What an action needs before a robot can carry it out: its
/// preconditions (`wasn:precondition`) and the classes it is not for
/// (`wasn:notForClass`), as the ontology or the user's KB states them.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ActionRules {
    /// The preconditions (`wasn:TargetInView`, …).
    pub needs: Vec<NamedNode>,
    /// Classes whose individuals the action is not recommended on.
    pub not_for: Vec<NamedNode>,
}

/// A weight change to apply, computed by `learning`.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightUpdate {
    /// The edge's triple.
    pub triple: Triple,
    /// The new weight.
    pub weight: Weight,
}

/// A weighted neighbour of a node.
#[derive(Debug, Clone, PartialEq)]
pub struct Neighbour {
    /// The predicate.
    pub predicate: NamedNode,
    /// The other node.
    pub other: NamedNode,
    /// The weight (maximum over the triple's reifiers).
    pub weight: Weight,
    /// True for `node predicate other`.
    pub outgoing: bool,
    /// True when every reifier of the triple says the engine inferred it
    /// (`wasn:inferred`): a lead from an earlier episode, not authored.
    pub inferred: bool,
}

/// An action coupled with a node.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledAction {
    /// The action.
    pub action: NamedNode,
    /// The coupling weight: the individual's own when stated, else the
    /// strongest of its classes'.
    pub weight: Weight,
    /// Whether the action is epistemic.
    pub epistemic: bool,
}

/// The wASN edge predicates and the action each is coupled with.
#[derive(Debug, Clone, Default)]
pub struct RelationSchema {
    /// Predicate → coupled action (the nearest ancestor's when not its own).
    pub predicates: HashMap<NamedNode, Option<NamedNode>>,
}

impl RelationSchema {
    /// The schema of the edge predicates `parents` lists (predicate → its
    /// direct super-properties), each coupled with its own action in `own`
    /// or else with the nearest ancestor's: breadth first, parents in IRI
    /// order so the choice is deterministic.
    ///
    /// # Complexity
    /// O(P · A) for P predicates with A ancestors each.
    #[must_use]
    pub fn from_hierarchy(
        parents: &HashMap<NamedNode, Vec<NamedNode>>,
        own: &HashMap<NamedNode, NamedNode>,
    ) -> Self {
        let mut schema = Self::default();
        for p in parents.keys() {
            let mut queue = VecDeque::from([p.clone()]);
            let mut seen = HashSet::new();
            let mut found = None;
            while let Some(q) = queue.pop_front() {
                if !seen.insert(q.clone()) {
                    continue;
                }
                if let Some(a) = own.get(&q) {
                    found = Some(a.clone());
                    break;
                }
                let mut next = parents.get(&q).cloned().unwrap_or_default();
                next.sort_by(|a, b| a.as_str().cmp(b.as_str()));
                queue.extend(next);
            }
            schema.predicates.insert(p.clone(), found);
        }
        schema
    }

    /// Whether `p` is an edge predicate.
    #[must_use]
    pub fn is_edge(&self, p: &NamedNode) -> bool {
        self.predicates.contains_key(p)
    }

    /// The action `p` is coupled with.
    #[must_use]
    pub fn coupled_action(&self, p: &NamedNode) -> Option<&NamedNode> {
        self.predicates.get(p).and_then(Option::as_ref)
    }
}

/// The class hierarchy and the class-level couplings, held in memory by
/// the engine so a node costs one query (`node_info.rq`), not a property
/// path per class question.
#[derive(Debug, Clone, Default)]
pub struct ClassIndex {
    /// Class → itself and all its superclasses.
    pub supers: HashMap<NamedNode, Vec<NamedNode>>,
    /// Class → (action, weight) stated on the class.
    pub couplings: HashMap<NamedNode, Vec<(NamedNode, Weight)>>,
}

impl ClassIndex {
    /// Whether an individual of `types` is a `class` (through
    /// `rdfs:subClassOf*`).
    #[must_use]
    pub fn is_a(&self, types: &[NamedNode], class: NamedNodeRef<'_>) -> bool {
        types.iter().any(|t| {
            t.as_ref() == class
                || self
                    .supers
                    .get(t)
                    .is_some_and(|s| s.iter().any(|x| x.as_ref() == class))
        })
    }

    /// The knowledge class of an individual of `types`.
    #[must_use]
    pub fn node_class(&self, types: &[NamedNode]) -> NodeClass {
        let has = |c: NamedNodeRef<'_>| {
            types.iter().any(|t| {
                t.as_ref() == c
                    || self
                        .supers
                        .get(t)
                        .is_some_and(|s| s.iter().any(|x| x.as_ref() == c))
            })
        };
        if has(omrkf::ACTION) || has(omrkf::EPISTEMIC_ACTION) {
            NodeClass::Action
        } else if has(omrkf::SPACE) {
            NodeClass::Space
        } else if has(omrkf::OBJECT) {
            NodeClass::Object
        } else if has(omrkf::CONTEXT) {
            NodeClass::Context
        } else if has(omrkf::PERCEPTION) {
            NodeClass::Perception
        } else {
            NodeClass::Other
        }
    }

    /// The class-level couplings an individual of `types` inherits: the
    /// strongest weight per action.
    #[must_use]
    pub fn inherited(&self, types: &[NamedNode]) -> Couplings {
        let mut out = Couplings::new();
        for t in types {
            let own = std::slice::from_ref(t);
            let supers = self.supers.get(t).map_or(own, Vec::as_slice);
            for c in supers.iter().chain(own) {
                for (a, w) in self.couplings.get(c).into_iter().flatten() {
                    insert_strongest(&mut out, a, *w);
                }
            }
        }
        out
    }

    /// The couplings of an individual of `types` that states `own`
    /// couplings: the inherited ones, each overridden by the individual's
    /// own (the strongest of them) where it states the action itself.
    #[must_use]
    pub fn effective_couplings(
        &self,
        types: &[NamedNode],
        own: &[(NamedNode, Weight)],
    ) -> Couplings {
        let mut merged = self.inherited(types);
        let mut stated = Couplings::new();
        for (a, w) in own {
            insert_strongest(&mut stated, a, *w);
        }
        merged.extend(stated);
        merged
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weight_bounds() {
        assert!(Weight::new(0.0).is_ok());
        assert!(Weight::new(1.0).is_ok());
        assert!(Weight::new(1.01).is_err());
        assert!(Weight::new(-0.1).is_err());
        assert!(Weight::new(f64::NAN).is_err());
        assert_eq!(Weight::saturating(f64::NAN).get(), 0.0);
        assert_eq!(Weight::saturating(2.0).get(), 1.0);
    }

    #[test]
    fn decimal_weights_are_compared_exactly() {
        let decimal = |v: &str| Weight::from_literal(&Literal::new_typed_literal(v, xsd::DECIMAL));
        let integer = |v: &str| Weight::from_literal(&Literal::new_typed_literal(v, xsd::INTEGER));
        for ok in ["0", "1", "1.000", "0.5", ".5", "+0.25", "-0.0", "001"] {
            assert!(decimal(ok).is_ok(), "{ok}");
        }
        for bad in [
            "1.00000000000000000001",
            "-0.00000000000000000001",
            "1e0",
            "2",
            "0.5.5",
            ".",
            "-",
        ] {
            assert!(decimal(bad).is_err(), "{bad}");
        }
        assert!(integer("1").is_ok() && integer("0").is_ok());
        assert!(integer("1.0").is_err() && integer("2").is_err());
    }

    #[test]
    fn weight_literals() {
        assert_eq!(
            Weight::from_literal(&Literal::from(0.25)).unwrap().get(),
            0.25
        );
        let dec = Literal::new_typed_literal("0.77", xsd::DECIMAL);
        assert_eq!(Weight::from_literal(&dec).unwrap().get(), 0.77);
        assert!(Weight::from_literal(&Literal::from("0.5")).is_err());
        let nan = Literal::new_typed_literal("NaN", xsd::DOUBLE);
        assert!(Weight::from_literal(&nan).is_err());
        let big = Literal::new_typed_literal("2", xsd::INTEGER);
        assert!(Weight::from_literal(&big).is_err());
    }

    fn iri(local: &str) -> NamedNode {
        NamedNode::new_unchecked(format!("http://example.org/t#{local}"))
    }

    fn w(value: f64) -> Weight {
        Weight::new(value).expect("a test weight in [0,1]")
    }

    #[test]
    fn strongest_takes_the_maximum_and_prefers_a_stated_weight() {
        assert_eq!(strongest(Some(w(0.2)), Some(w(0.7))), Some(w(0.7)));
        assert_eq!(strongest(Some(w(0.7)), Some(w(0.2))), Some(w(0.7)));
        assert_eq!(strongest(None, Some(w(0.1))), Some(w(0.1)));
        assert_eq!(strongest(Some(w(0.1)), None), Some(w(0.1)));
        assert_eq!(strongest(None, None), None);
    }

    fn kitchen_index() -> ClassIndex {
        let cup = iri("Cup");
        let mut index = ClassIndex::default();
        index.supers.insert(
            cup.clone(),
            vec![cup.clone(), iri("Container"), omrkf::OBJECT.into_owned()],
        );
        index
            .couplings
            .insert(iri("Container"), vec![(iri("grasp"), w(0.4))]);
        index
            .couplings
            .insert(cup, vec![(iri("grasp"), w(0.6)), (iri("look"), w(0.3))]);
        index
    }

    #[test]
    fn node_class_follows_subclasses() {
        let index = kitchen_index();
        assert_eq!(index.node_class(&[iri("Cup")]), NodeClass::Object);
        assert_eq!(
            index.node_class(&[omrkf::SPACE.into_owned()]),
            NodeClass::Space
        );
        assert_eq!(index.node_class(&[iri("Unknown")]), NodeClass::Other);
        assert_eq!(index.node_class(&[]), NodeClass::Other);
    }

    #[test]
    fn inherited_couplings_keep_the_strongest_class_weight() {
        let inherited = kitchen_index().inherited(&[iri("Cup")]);
        let weights: Vec<(&str, f64)> = inherited
            .values()
            .map(|(a, w)| (a.as_str(), w.get()))
            .collect();
        assert_eq!(
            weights,
            [
                ("http://example.org/t#grasp", 0.6),
                ("http://example.org/t#look", 0.3)
            ]
        );
    }

    #[test]
    fn an_individuals_own_coupling_overrides_its_classes() {
        let own = [(iri("grasp"), w(0.1)), (iri("grasp"), w(0.2))];
        let merged = kitchen_index().effective_couplings(&[iri("Cup")], &own);
        assert_eq!(merged["http://example.org/t#grasp"].1, w(0.2));
        assert_eq!(merged["http://example.org/t#look"].1, w(0.3));
    }

    #[test]
    fn relation_schema_takes_the_nearest_ancestors_action() {
        let parents = HashMap::from([
            (iri("leftOf"), vec![iri("spatial")]),
            (iri("spatial"), vec![]),
            (iri("near"), vec![iri("zeta"), iri("alpha")]),
            (iri("alpha"), vec![]),
            (iri("zeta"), vec![]),
        ]);
        let own = HashMap::from([
            (iri("spatial"), iri("goto")),
            (iri("alpha"), iri("look")),
            (iri("zeta"), iri("grasp")),
        ]);
        let schema = RelationSchema::from_hierarchy(&parents, &own);
        assert!(schema.is_edge(&iri("leftOf")));
        assert!(!schema.is_edge(&iri("goto")));
        assert_eq!(schema.coupled_action(&iri("leftOf")), Some(&iri("goto")));
        // Two parents at one distance: the first in IRI order wins.
        assert_eq!(schema.coupled_action(&iri("near")), Some(&iri("look")));
    }
}
