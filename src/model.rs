//! Typed views of wASN knowledge: validated weights, knowledge classes and
//! weighted edges (eq. 1). No IO: the store converts to and from RDF.

use oxigraph::model::{Literal, NamedNode, Term, vocab::xsd};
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

impl Default for Weight {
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
}
