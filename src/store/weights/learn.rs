//! eq. (12) computed by the store from the weight it holds at that moment:
//! `queries/learn.ru` with the changes of one outcome as a `VALUES` block
//! built in the algebra from terms, one update for all of them. On a
//! remote store this is what makes learning lost-update free: the server
//! reads and writes each weight inside one write transaction, so two
//! robots that learn at once both count. The embedded store runs the same
//! update (the serial replay the fleet tests compare with).
//!
//! Architecture invariant: the update rule's arithmetic is the template's;
//! no weight is computed here.

use crate::store::queries::StoreProfile;
use crate::store::{Backend, Store, StoreError};
use oxigraph::model::vocab::xsd;
use oxigraph::model::{Literal, NamedNode, Triple, Variable};
use spargebra::term::GroundTerm;
use spargebra::{GraphUpdateOperation, Update};

/// The update template (eq. 12 on the stored weight) for a store of
/// `profile`: over reifiers, or over RDF 1.1 statements
/// (`queries/reification/learn.ru`).
pub(in crate::store) const fn template(profile: StoreProfile) -> &'static str {
    match profile {
        StoreProfile::Rdf12 => include_str!("../../../queries/learn.ru"),
        StoreProfile::Reification => include_str!("../../../queries/reification/learn.ru"),
    }
}

/// One edge's change under eq. (12): `w ← clamp(w + η (t − w·A))`.
#[derive(Debug, Clone, PartialEq)]
pub struct Learning {
    /// The weighted triple (every reifier of it learns).
    pub triple: Triple,
    /// t: 1 on success, 0 on failure.
    pub target: f64,
    /// A_j, the activation the edge is credited with.
    pub activation: f64,
    /// η, the learning rate.
    pub eta: f64,
    /// The learner's own `(before, after)`: when the stored weight is
    /// still `before` it becomes `after` exactly, so an uncontended write
    /// is bit-for-bit the embedded store's.
    pub expected: Option<(f64, f64)>,
}

impl Learning {
    /// An absolute change `before → after` sent as the increment it is
    /// (eq. 12 with A = 0, η = 1, t = after − before), so the stored
    /// weight moves by what the learner computed, whatever another robot
    /// wrote meanwhile.
    #[must_use]
    pub fn increment(triple: Triple, before: f64, after: f64) -> Self {
        Self {
            triple,
            target: after - before,
            activation: 0.0,
            eta: 1.0,
            expected: Some((before, after)),
        }
    }
}

/// The update of `changes`, stamped with `time` and `episode`, for a
/// store of `profile`.
///
/// # Errors
/// A blank node in a triple (a server cannot be told which one).
pub(in crate::store) fn update(
    changes: &[Learning],
    time: &str,
    episode: &NamedNode,
    profile: StoreProfile,
) -> Result<Update, StoreError> {
    let mut parsed = spargebra::SparqlParser::new()
        .parse_update(template(profile))
        .map_err(|syntax| StoreError::Syntax { syntax, hint: None })?;
    let variables = [
        "s", "p", "o", "t", "a", "eta", "before", "after", "time", "episode",
    ]
    .map(Variable::new_unchecked)
    .to_vec();
    let time = GroundTerm::Literal(Literal::new_typed_literal(time, xsd::DATE_TIME));
    let mut rows = Vec::with_capacity(changes.len());
    for c in changes {
        let term = |t: &oxigraph::model::Term| crate::store::remote::ground(t).map(Some);
        rows.push(vec![
            term(&c.triple.subject.clone().into())?,
            Some(GroundTerm::NamedNode(c.triple.predicate.clone())),
            term(&c.triple.object)?,
            Some(GroundTerm::Literal(Literal::from(c.target))),
            Some(GroundTerm::Literal(Literal::from(c.activation))),
            Some(GroundTerm::Literal(Literal::from(c.eta))),
            c.expected
                .map(|(b, _)| GroundTerm::Literal(Literal::from(b))),
            c.expected
                .map(|(_, a)| GroundTerm::Literal(Literal::from(a))),
            Some(time.clone()),
            Some(GroundTerm::NamedNode(episode.clone())),
        ]);
    }
    for op in &mut parsed.operations {
        if let GraphUpdateOperation::DeleteInsert { pattern, .. } = op {
            let inner = std::mem::replace(
                pattern.as_mut(),
                spargebra::algebra::GraphPattern::Bgp {
                    patterns: Vec::new(),
                },
            );
            let (variables, rows) = (variables.clone(), rows.clone());
            **pattern = match profile {
                StoreProfile::Rdf12 => crate::store::remote::with_values(
                    inner,
                    variables,
                    rows,
                    crate::store::remote::Meet::Lateral,
                ),
                // Plain SPARQL 1.1: the block first in the group, so that
                // the template's BINDs see it.
                StoreProfile::Reification => {
                    crate::store::remote::with_values_first(inner, variables, rows)
                }
            };
        }
    }
    Ok(parsed)
}

impl Store {
    /// Applies eq. (12) to every reifier of each triple of `changes`, from
    /// the weight stored when the update runs, in one update (one
    /// transaction, one round trip on a remote store). A triple without a
    /// weighted reifier is left alone.
    ///
    /// # Errors
    /// A blank node in a triple; storage or endpoint failures (nothing is
    /// written then; a remote write that got no answer is spooled, see
    /// [`Store::connect`]).
    pub fn learn(
        &self,
        changes: &[Learning],
        time: &str,
        episode: &NamedNode,
    ) -> Result<(), StoreError> {
        if changes.is_empty() {
            return Ok(());
        }
        let profile = self.remote().map_or(StoreProfile::Rdf12, |r| r.profile());
        let update = update(changes, time, episode, profile)?;
        let ox = match &self.backend {
            Backend::Remote(remote) => {
                let mut operations: Vec<_> = update
                    .operations
                    .into_iter()
                    .map(crate::store::remote::to_server_layout)
                    .collect();
                operations.push(crate::store::remote::learning_record(
                    changes,
                    std::iter::empty(),
                ));
                return remote
                    .write(Update {
                        base_iri: None,
                        operations,
                    })
                    .map(drop);
            }
            Backend::Embedded(ox) => ox,
        };
        let mut transaction = ox.start_transaction()?;
        oxigraph::sparql::SparqlEvaluator::new()
            .for_update(update)
            .on_transaction(&mut transaction)
            .execute()?;
        crate::store::check_all_in(&transaction)?;
        transaction.commit()?;
        Ok(())
    }
}
