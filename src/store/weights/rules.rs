//! The weight rules every write goes through — loads (every profile),
//! user updates, map imports and learning: a `wasn:weight` is a number in
//! \[0,1\], it sits on a reifier (a node that reifies a triple), and a
//! reifier has one weight.
//!
//! Architecture invariant: the rules are stated once, here; each write
//! path hands in the weight quads it would leave and how to find what a
//! reifier reifies, and refuses the write on the first broken rule. A load
//! cannot hand in its weights without holding them: `src/store/weights/ledger.rs`
//! checks the same rules as the load streams, with the same
//! [`WeightRule`]s and messages (`tests/bad_input.rs` holds both to them).

use crate::model::{Weight, WeightError};
use oxigraph::model::{GraphName, NamedOrBlankNode, Quad, Term, Triple};
use std::collections::{HashMap, HashSet};

/// A weight rule a write would break.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum WeightRule {
    /// A weight that is not a number in \[0,1\].
    #[error("invalid weight on {triple}")]
    Invalid {
        /// The weighted triple (or the weight quad, when unreified).
        triple: String,
        /// The cause.
        #[source]
        source: WeightError,
    },
    /// A weight on a node that reifies nothing.
    #[error(
        "a weight on {node}, which reifies no triple (state `{node} rdf:reifies <<( s p o )>>`, or write `s p o {{| wasn:weight w |}}`)"
    )]
    Unreified {
        /// The node.
        node: String,
    },
    /// Several weights on one reifier.
    #[error("{count} weights ({values}) on one reifier of {triple}: a statement has one weight")]
    Several {
        /// The reified triple.
        triple: String,
        /// How many.
        count: usize,
        /// The values, comma-separated.
        values: String,
    },
}

/// What a reifier reifies in a graph, as the write would leave it.
pub(in crate::store) trait Reifies {
    /// The triple `reifier` reifies in `graph`, if any.
    fn reified(&self, reifier: &NamedOrBlankNode, graph: &GraphName) -> Option<Triple>;
}

impl<F: Fn(&NamedOrBlankNode, &GraphName) -> Option<Triple>> Reifies for F {
    fn reified(&self, reifier: &NamedOrBlankNode, graph: &GraphName) -> Option<Triple> {
        self(reifier, graph)
    }
}

/// Checks `weights` (quads `r wasn:weight w`, duplicates counted once),
/// and returns how many there are.
///
/// # Errors
/// The first broken rule.
pub(in crate::store) fn check<'a>(
    weights: impl IntoIterator<Item = &'a Quad>,
    reifies: &impl Reifies,
) -> Result<usize, WeightRule> {
    let mut seen: HashSet<&Quad> = HashSet::new();
    let mut per_reifier: HashMap<(&NamedOrBlankNode, &GraphName), Vec<&Term>> = HashMap::new();
    for q in weights {
        if !seen.insert(q) {
            continue;
        }
        let triple = reifies.reified(&q.subject, &q.graph_name);
        Weight::from_term(&q.object).map_err(|source| WeightRule::Invalid {
            triple: match &triple {
                Some(t) => format!("{t} (weight {})", q.object),
                None => q.to_string(),
            },
            source,
        })?;
        if triple.is_none() {
            return Err(WeightRule::Unreified {
                node: q.subject.to_string(),
            });
        }
        per_reifier
            .entry((&q.subject, &q.graph_name))
            .or_default()
            .push(&q.object);
    }
    for ((r, g), values) in &per_reifier {
        if values.len() > 1 {
            let mut values: Vec<String> = values.iter().map(|v| v.to_string()).collect();
            values.sort();
            let triple = reifies
                .reified(r, g)
                .map_or_else(String::new, |t| t.to_string());
            return Err(WeightRule::Several {
                triple,
                count: values.len(),
                values: values.join(", "),
            });
        }
    }
    Ok(seen.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vocab::wasn;
    use oxigraph::model::vocab::rdf;
    use oxigraph::model::{BlankNode, Literal, NamedNode};

    fn setup() -> (Triple, BlankNode, Vec<Quad>) {
        let n = |s: &str| NamedNode::new_unchecked(format!("http://example.org/t#{s}"));
        let t = Triple::new(n("a"), n("on"), n("b"));
        let r = BlankNode::default();
        let reifies = Quad::new(r.clone(), rdf::REIFIES, t.clone(), GraphName::DefaultGraph);
        (t, r, vec![reifies])
    }

    fn weight(r: &BlankNode, lexical: &str) -> Quad {
        let w = Literal::new_typed_literal(lexical, oxigraph::model::vocab::xsd::DECIMAL);
        Quad::new(r.clone(), wasn::WEIGHT, w, GraphName::DefaultGraph)
    }

    fn lookup(quads: &[Quad]) -> impl Fn(&NamedOrBlankNode, &GraphName) -> Option<Triple> + '_ {
        move |r, g| {
            quads.iter().find_map(|q| match &q.object {
                Term::Triple(t) if &q.subject == r && &q.graph_name == g => Some((**t).clone()),
                _ => None,
            })
        }
    }

    #[test]
    fn one_valid_weight_on_a_reifier_passes() {
        let (_, r, quads) = setup();
        let w = weight(&r, "0.5");
        assert_eq!(check([&w, &w], &lookup(&quads)).ok(), Some(1));
    }

    #[test]
    fn each_rule_names_what_breaks_it() {
        let (_, r, quads) = setup();
        let bad = weight(&r, "1.5");
        let e = check([&bad], &lookup(&quads)).unwrap_err();
        assert!(e.to_string().contains("<http://example.org/t#a>"), "{e}");
        let stray = weight(&BlankNode::new_unchecked("stray"), "0.5");
        let e = check([&stray], &lookup(&quads)).unwrap_err();
        assert!(matches!(e, WeightRule::Unreified { .. }), "{e}");
        let (a, b) = (weight(&r, "0.5"), weight(&r, "0.7"));
        let e = check([&a, &b], &lookup(&quads)).unwrap_err();
        assert!(e.to_string().contains("2 weights"), "{e}");
        assert!(e.to_string().contains("0.7"), "{e}");
    }
}

#[cfg(test)]
mod write_paths {
    use crate::store::{Store, StoreError};

    const KB: &str = "@prefix t: <http://example.org/t#> . @prefix wasn: <https://w3id.org/wasn#> .\n\
                      @prefix omrkf: <https://w3id.org/wasn/omrkf#> .\n\
                      t:a omrkf:on t:b ~ t:r {| wasn:weight 0.4 |} .\n";

    fn store() -> Result<Store, StoreError> {
        let store = Store::in_memory()?;
        store.load_turtle("kb.ttl", KB)?;
        Ok(store)
    }

    #[test]
    fn an_update_that_breaks_a_rule_is_refused_and_changes_nothing() -> Result<(), StoreError> {
        let store = store()?;
        let clean = store.canonical_dump()?;
        // One weight rewritten in place, to each value a rule refuses.
        for (w, update) in [
            (
                "1.7",
                "DELETE { <http://example.org/t#r> wasn:weight ?w } INSERT { <http://example.org/t#r> wasn:weight 1.7 } WHERE { <http://example.org/t#r> wasn:weight ?w }",
            ),
            (
                "-0.1",
                "DELETE { <http://example.org/t#r> wasn:weight ?w } INSERT { <http://example.org/t#r> wasn:weight -0.1 } WHERE { <http://example.org/t#r> wasn:weight ?w }",
            ),
            (
                "abc",
                "DELETE { <http://example.org/t#r> wasn:weight ?w } INSERT { <http://example.org/t#r> wasn:weight \"abc\" } WHERE { <http://example.org/t#r> wasn:weight ?w }",
            ),
            (
                "NaN",
                "DELETE { <http://example.org/t#r> wasn:weight ?w } INSERT { <http://example.org/t#r> wasn:weight \"NaN\"^^xsd:double } WHERE { <http://example.org/t#r> wasn:weight ?w }",
            ),
        ] {
            let needle = "invalid weight";
            let e = store.update(update).unwrap_err();
            assert!(e.to_string().contains(needle), "{w}: {e}");
            assert!(
                e.to_string().contains("<http://example.org/t#a>"),
                "{w}: {e}"
            );
            assert_eq!(clean, store.canonical_dump()?, "{w} changed the store");
        }
        let second = "PREFIX t: <http://example.org/t#> INSERT DATA { t:r wasn:weight 0.9 }";
        let e = store.update(second).unwrap_err();
        assert!(e.to_string().contains("2 weights"), "{e}");
        let stray = "PREFIX t: <http://example.org/t#> INSERT DATA { t:q wasn:weight 0.9 }";
        let e = store.update(stray).unwrap_err();
        assert!(e.to_string().contains("reifies no triple"), "{e}");
        assert_eq!(clean, store.canonical_dump()?);
        // A valid change goes through.
        store.update(
            "DELETE { <http://example.org/t#r> wasn:weight ?w } INSERT { <http://example.org/t#r> wasn:weight 0.6 } WHERE { <http://example.org/t#r> wasn:weight ?w }",
        )?;
        assert_ne!(clean, store.canonical_dump()?);
        Ok(())
    }

    #[test]
    fn a_load_refuses_stray_and_second_weights_naming_the_file() -> Result<(), StoreError> {
        let store = store()?;
        let clean = store.canonical_dump()?;
        for (text, needle) in [
            (
                "@prefix t: <http://example.org/t#> . t:q <https://w3id.org/wasn#weight> 0.5 .",
                "reifies no triple",
            ),
            (
                "@prefix t: <http://example.org/t#> . t:r <https://w3id.org/wasn#weight> 0.9 .",
                "2 weights",
            ),
        ] {
            let e = store.load_turtle("more.ttl", text).unwrap_err();
            assert!(e.to_string().starts_with("more.ttl: "), "{e}");
            assert!(e.to_string().contains(needle), "{e}");
            assert_eq!(clean, store.canonical_dump()?);
        }
        // The same weight again is no second weight.
        store.load_turtle("again.ttl", KB)?;
        assert_eq!(clean, store.canonical_dump()?);
        Ok(())
    }
}
