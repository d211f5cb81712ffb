//! Inspection of a knowledge base: statistics ([`Stats`]) and validation
//! against the shapes of `ontology/shapes.ttl` ([`Problem`]).
//!
//! Architecture invariant: reads only. A problem found is returned, never
//! raised and never repaired here.

use super::queries::Graphs;
use super::{Query, Store, StoreError};
use crate::model::Weight;
use oxigraph::model::Term;
use oxigraph::sparql::QuerySolution;

/// How bad a [`Problem`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// The knowledge base breaks a rule: `validate` fails.
    Error,
    /// Allowed, but probably not meant: reported, `validate` passes.
    Warning,
}

/// One problem `validate` found.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Problem {
    /// An error or a warning.
    pub severity: Severity,
    /// The shape of `ontology/shapes.ttl` the problem violates.
    pub shape: &'static str,
    /// What is wrong.
    pub message: String,
    /// The offending triple, in N-Triples-like form.
    pub triple: String,
}

/// Statistics of a store.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Stats {
    /// Quads in all graphs.
    pub quads: usize,
    /// (class, individuals).
    pub classes: Vec<(String, u64)>,
    /// (predicate, edges, weighted, mean weight).
    pub predicates: Vec<(String, u64, u64, Option<f64>)>,
    /// Histogram of weights in ten buckets \[0,0.1), …, \[0.9,1\].
    pub weight_histogram: [u64; 10],
    /// Weights that are not numbers in \[0,1\].
    pub invalid_weights: u64,
}

impl Store {
    /// Individuals per class, edges per predicate and the weight histogram.
    ///
    /// # Errors
    /// On storage failures.
    pub fn stats(&self) -> Result<Stats, StoreError> {
        let mut stats = Stats {
            quads: self.len()?,
            ..Stats::default()
        };
        let lit_u64 = |t: Option<&Term>| match t {
            Some(Term::Literal(l)) => l.value().parse::<u64>().unwrap_or(0),
            _ => 0,
        };
        for s in self.select(Query::StatsClasses, Graphs::KnowledgeBase, &[])? {
            if let Some(Term::NamedNode(c)) = s.get("class") {
                stats
                    .classes
                    .push((c.as_str().to_owned(), lit_u64(s.get("n"))));
            }
        }
        for s in self.select(Query::StatsPredicates, Graphs::KnowledgeBase, &[])? {
            if let Some(Term::NamedNode(p)) = s.get("p") {
                let mean = match s.get("mean") {
                    Some(Term::Literal(l)) => l.value().parse::<f64>().ok(),
                    _ => None,
                };
                stats.predicates.push((
                    p.as_str().to_owned(),
                    lit_u64(s.get("n")),
                    lit_u64(s.get("weighted")),
                    mean,
                ));
            }
        }
        for s in self.select(Query::Weights, Graphs::KnowledgeBase, &[])? {
            match s.get("w").map(Weight::from_term) {
                Some(Ok(w)) => {
                    let bucket = ((w.get() * 10.0) as usize).min(9);
                    stats.weight_histogram[bucket] += 1;
                }
                _ => stats.invalid_weights += 1,
            }
        }
        Ok(stats)
    }

    /// Checks the knowledge base against the shapes of
    /// `ontology/shapes.ttl`, natively: weights numeric in \[0,1\] and on a
    /// reifier, `hasAction` targets are Actions (the range of eq. 4; its
    /// domain, eq. 3, is the ontology's), every individual in a
    /// spatial relation has a class. pyshacl on the same shapes reports the
    /// same errors (`tests/interop.rs`). A triple whose reifiers carry
    /// different weights is a [`Severity::Warning`] (the engine takes the
    /// strongest, `model::strongest`; a merge of two exports looks like
    /// this).
    ///
    /// # Errors
    /// On storage failures (problems are returned, not raised).
    pub fn validate(&self) -> Result<Vec<Problem>, StoreError> {
        let mut problems = Vec::new();
        for s in self.select(Query::Weights, Graphs::KnowledgeBase, &[])? {
            weight_problems(&s, &mut problems);
        }
        for s in self.select(Query::ValidateHasAction, Graphs::WithOntology, &[])? {
            problems.push(Problem {
                severity: Severity::Error,
                shape: "wasn:HasActionShape",
                message: "hasAction target is not an omrkf:Action (eq. 4)".into(),
                triple: format!("{} omrkf:hasAction {}", show(&s, "s"), show(&s, "a")),
            });
        }
        for s in self.select(Query::ValidateUntyped, Graphs::WithOntology, &[])? {
            problems.push(Problem {
                severity: Severity::Error,
                shape: "wasn:SpatialSubjectShape / wasn:SpatialObjectShape",
                message: format!("{} has no class (rdf:type)", show(&s, "x")),
                triple: format!("{} {} {}", show(&s, "s1"), show(&s, "p1"), show(&s, "o1")),
            });
        }
        for s in self.select(Query::ValidateWeightConflicts, Graphs::KnowledgeBase, &[])? {
            problems.push(weight_conflict(&s));
        }
        Ok(problems)
    }
}

/// The warning of one `validate_weight_conflicts.rq` row: the triple and
/// its weights, sorted.
fn weight_conflict(row: &QuerySolution) -> Problem {
    let listed = match row.get("weights") {
        Some(Term::Literal(l)) => l.value().to_owned(),
        _ => String::new(),
    };
    let mut weights: Vec<&str> = listed.split('|').collect();
    weights.sort_by(|a, b| {
        let n = |x: &str| x.parse::<f64>().unwrap_or(f64::NAN);
        n(a).total_cmp(&n(b))
    });
    let n = match row.get("n") {
        Some(Term::Literal(l)) => l.value().to_owned(),
        _ => "several".into(),
    };
    Problem {
        severity: Severity::Warning,
        shape: "wasn:WeightShape",
        message: format!(
            "{n} reifiers weigh one triple differently ({}); the engine uses the strongest",
            weights.join(", ")
        ),
        triple: reified_of(row).unwrap_or_default(),
    }
}

/// The triple a weight row names: `?t`, or on a server of RDF 1.1
/// reification (`queries/reification/`) `?ts ?tp ?to`.
fn reified_of(row: &QuerySolution) -> Option<String> {
    if let Some(t) = row.get("t") {
        return Some(t.to_string());
    }
    let [s, p, o] = ["ts", "tp", "to"].map(|c| row.get(c));
    Some([s?, p?, o?].map(ToString::to_string).join(" "))
}

/// A column of a row as N-Triples-like text, empty when unbound.
fn show(row: &QuerySolution, column: &str) -> String {
    row.get(column).map(ToString::to_string).unwrap_or_default()
}

/// The problems of one `weights.rq` row: a weight that is not a number in
/// \[0,1\], a weight on a node that reifies nothing.
fn weight_problems(row: &QuerySolution, problems: &mut Vec<Problem>) {
    let (r, w) = (show(row, "r"), show(row, "w"));
    let weighed = reified_of(row);
    if let Some(Err(e)) = row.get("w").map(Weight::from_term) {
        problems.push(Problem {
            severity: Severity::Error,
            shape: "wasn:WeightShape",
            message: format!("weight is not a number in [0,1]: {e}"),
            triple: format!(
                "{r} wasn:weight {w} (on {})",
                weighed.as_deref().unwrap_or("nothing")
            ),
        });
    }
    if weighed.is_none() {
        problems.push(Problem {
            severity: Severity::Error,
            shape: "wasn:WeightShape",
            message: "weight on a node that reifies no triple".into(),
            triple: format!("{r} wasn:weight {w}"),
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reifiers_weighing_one_triple_differently_are_a_warning() -> Result<(), StoreError> {
        let store = Store::in_memory()?;
        store.load_turtle(
            "merged.ttl",
            "@prefix t: <http://example.org/t#> . @prefix omrkf: <https://w3id.org/wasn/omrkf#> .
             @prefix wasn: <https://w3id.org/wasn#> .
             t:a a omrkf:Room . t:b a omrkf:Room .
             t:a omrkf:on t:b ~ t:r1 {| wasn:weight 0.8 |} ~ t:r2 {| wasn:weight 0.3 |} .
             t:b omrkf:on t:a ~ t:r3 {| wasn:weight 0.5 |} ~ t:r4 {| wasn:weight 0.50 |} .",
        )?;
        let problems = store.validate()?;
        assert_eq!(
            problems.len(),
            1,
            "equal weights are no conflict: {problems:?}"
        );
        let p = &problems[0];
        assert_eq!(p.severity, Severity::Warning);
        assert!(
            p.message.contains("2 reifiers") && p.message.contains("(0.3, 0.8)"),
            "{p:?}"
        );
        assert!(
            p.triple.contains(
                "<http://example.org/t#a> <https://w3id.org/wasn/omrkf#on> <http://example.org/t#b>"
            ),
            "{p:?}"
        );
        Ok(())
    }

    #[test]
    fn validation_and_statistics_see_a_weight_a_load_would_refuse()
    -> Result<(), Box<dyn std::error::Error>> {
        let store = Store::in_memory()?;
        // A store written before the weight rules, or by another tool:
        // validate must still see what every write path now refuses.
        let update = "PREFIX t: <http://example.org/t#>
             PREFIX omrkf: <https://w3id.org/wasn/omrkf#> PREFIX wasn: <https://w3id.org/wasn#>
             INSERT DATA { t:a omrkf:on t:b ~ t:r . t:r wasn:weight 1.5 . t:q wasn:weight 0.5 .
                           t:a a omrkf:Room . t:b a omrkf:Room }";
        assert!(store.update(update).is_err(), "the rules refuse it");
        store.ox().update(update)?;
        let problems = store.validate()?;
        assert_eq!(problems.len(), 2, "{problems:?}");
        let out_of_range = problems
            .iter()
            .find(|p| p.message.starts_with("weight is not a number in [0,1]"))
            .ok_or("no problem for the weight 1.5")?;
        assert!(
            out_of_range.triple.contains("<http://example.org/t#a>"),
            "the weighed triple is named: {out_of_range:?}"
        );
        assert!(
            problems
                .iter()
                .any(|p| p.message == "weight on a node that reifies no triple"
                    && p.triple.starts_with("<http://example.org/t#q>")),
            "{problems:?}"
        );
        let stats = store.stats()?;
        assert_eq!(stats.invalid_weights, 1);
        assert_eq!(stats.weight_histogram[5], 1);
        assert_eq!(
            stats.classes,
            [("https://w3id.org/wasn/omrkf#Room".to_owned(), 2)]
        );
        Ok(())
    }
}
