//! Poses read by the mapping's own SELECT (`wasn:poseQuery`), run on the
//! parsed source map: whatever the ontology's pose form (a 4×4 matrix, a
//! localization chain ending in a "x y z" string), the query turns it into
//! rows of `?object ?x ?y`.

use super::{MapError, number};
use crate::vocab::omrkf;
use oxigraph::model::{NamedNode, Quad, Term};
use std::collections::{BTreeMap, HashMap};

/// Where an object is, in the map's frame (metres), and the name the
/// query gave it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Pose {
    pub x: f64,
    pub y: f64,
    pub name: Option<Term>,
}

/// Variables a pose query must project.
const REQUIRED: [&str; 3] = ["object", "x", "y"];
/// Optional variables that, when bound, must be numbers (viewpoints are
/// planar, so they are checked but do not move a viewpoint).
const NUMERIC: [&str; 2] = ["z", "yaw"];

/// Runs the pose query on the source: one pose per object, the first
/// usable row of an object winning (a query orders its rows to choose).
/// A row is usable when `?object` is an IRI and `?x`, `?y` (and `?z`,
/// `?yaw` when bound) are numbers.
///
/// # Errors
/// [`MapError::PoseQuery`] when the query lacks a required variable or
/// fails to evaluate.
pub(super) fn read(
    mapping: &str,
    query: &spargebra::Query,
    source: &[Quad],
) -> Result<BTreeMap<NamedNode, Pose>, MapError> {
    let bad = |message: String| MapError::PoseQuery {
        mapping: mapping.to_owned(),
        message,
    };
    let selection =
        crate::store::select_over(source, query).map_err(|e| bad(format!("failed: {e}")))?;
    let projected: Vec<&str> = selection.variables.iter().map(|v| v.as_str()).collect();
    let missing: Vec<&str> = REQUIRED
        .into_iter()
        .filter(|v| !projected.contains(v))
        .collect();
    if !missing.is_empty() {
        return Err(bad(format!(
            "must return ?object ?x ?y; it lacks ?{}",
            missing.join(" ?")
        )));
    }
    let mut poses = BTreeMap::new();
    for row in &selection.rows {
        let Some(Term::NamedNode(object)) = row.get("object") else {
            continue;
        };
        let (Some(x), Some(y)) = (row.get("x").and_then(number), row.get("y").and_then(number))
        else {
            continue;
        };
        let numeric = NUMERIC
            .iter()
            .all(|v| row.get(*v).is_none_or(|t| number(t).is_some()));
        if !numeric || poses.contains_key(object) {
            continue;
        }
        let name = row
            .get("name")
            .or_else(|| row.get("label"))
            .filter(|t| matches!(t, Term::Literal(_)))
            .cloned();
        poses.insert(object.clone(), Pose { x, y, name });
    }
    Ok(poses)
}

/// Every placed top-level object (not a room, not inside anything but
/// rooms) with its position: the objects that get a viewpoint.
pub(super) fn top_level(
    poses: &BTreeMap<NamedNode, Pose>,
    kept: &BTreeMap<NamedNode, NamedNode>,
    inside: &HashMap<NamedNode, Vec<NamedNode>>,
) -> BTreeMap<NamedNode, (f64, f64)> {
    let is_room = |x: &NamedNode| kept.get(x).is_some_and(|k| *k == omrkf::ROOM);
    poses
        .iter()
        .filter(|(object, _)| kept.get(*object).is_some_and(|k| *k != omrkf::ROOM))
        .filter(|(object, _)| {
            inside
                .get(*object)
                .is_none_or(|outer| outer.iter().all(is_room))
        })
        .map(|(object, p)| (object.clone(), (p.x, p.y)))
        .collect()
}
