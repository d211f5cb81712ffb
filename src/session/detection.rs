//! A detection on the wire (`docs/protocol.schema.json`): IRIs as text,
//! the position as a `geometry_msgs/Point`. The engine's
//! [`crate::engine::Detection`] is the same with its IRIs parsed.

use crate::engine::{Detection, Hypothesis};

/// A detection as a request carries it (`vision_msgs/Detection3D`, field
/// by field in the README).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[cfg_attr(feature = "serve", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct DetectionLine {
    /// Class hypotheses with scores in \[0,1\].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub hypotheses: Vec<HypothesisLine>,
    /// A tracker's identity, as an IRI.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub individual: Option<String>,
    /// Where it is in the map frame, in metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<Point>,
    /// Feature elements, compared with the models by SIM (eq. 7).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub features: Vec<String>,
}

/// One class hypothesis (`vision_msgs/ObjectHypothesis`).
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[cfg_attr(feature = "serve", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct HypothesisLine {
    /// The class, an IRI or a prefixed name (`class_id`).
    pub class: String,
    /// The score (`score`).
    pub score: f64,
}

/// A point in the map frame (`geometry_msgs/Point`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[cfg_attr(feature = "serve", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Point {
    /// Metres.
    pub x: f64,
    /// Metres.
    pub y: f64,
    /// Metres.
    pub z: f64,
}

impl DetectionLine {
    /// The detection with its IRIs parsed by `iri`, which is told the
    /// field it parses.
    pub(super) fn parse<E>(
        &self,
        at: &str,
        mut iri: impl FnMut(&str, String) -> Result<oxigraph::model::NamedNode, E>,
    ) -> Result<Detection, E> {
        let mut hypotheses = Vec::with_capacity(self.hypotheses.len());
        for (j, h) in self.hypotheses.iter().enumerate() {
            hypotheses.push(Hypothesis {
                class: iri(&h.class, format!("{at}.hypotheses[{j}].class"))?,
                score: h.score,
            });
        }
        Ok(Detection {
            hypotheses,
            individual: self
                .individual
                .as_ref()
                .map(|x| iri(x, format!("{at}.individual")))
                .transpose()?,
            position: self.position.map(|p| [p.x, p.y, p.z]),
            features: self.features.clone(),
        })
    }

    /// The wire form of a parsed detection, with full IRIs (the log).
    pub(super) fn of(d: &Detection) -> Self {
        Self {
            hypotheses: d
                .hypotheses
                .iter()
                .map(|h| HypothesisLine {
                    class: h.class.as_str().to_owned(),
                    score: h.score,
                })
                .collect(),
            individual: d.individual.as_ref().map(|x| x.as_str().to_owned()),
            position: d.position.map(|[x, y, z]| Point { x, y, z }),
            features: d.features.clone(),
        }
    }
}
