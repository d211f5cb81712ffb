//! The individuals of a class, for grounding a detection that names a
//! class and nothing nearby (`engine/detection.rs`).

use super::super::{Query, Store, StoreError};
use oxigraph::model::{NamedNode, Term};
use std::collections::HashMap;

/// At most this many individuals are read per class; more is ambiguous.
const INDIVIDUALS_READ: usize = 64;

impl Store {
    /// The individuals asserted of each of `classes`, in IRI order and
    /// without repeats, with whether more than 64 were left unread; one
    /// query for all. The caller expands subclasses (the engine's class
    /// index), so no property path runs on a server.
    ///
    /// # Errors
    /// On storage failures.
    pub fn individuals_by_class(
        &self,
        classes: &[NamedNode],
    ) -> Result<HashMap<NamedNode, (Vec<NamedNode>, bool)>, StoreError> {
        let mut out: HashMap<NamedNode, (Vec<NamedNode>, bool)> = classes
            .iter()
            .map(|c| (c.clone(), (Vec::new(), false)))
            .collect();
        if classes.is_empty() {
            return Ok(out);
        }
        let rows = self.select_batch(Query::IndividualsOfClass, "class", classes)?;
        for row in &rows {
            if let (Some(Term::NamedNode(x)), Some(Term::NamedNode(c))) =
                (row.get("x"), row.get("class"))
            {
                if let Some((xs, _)) = out.get_mut(c) {
                    xs.push(x.clone());
                }
            }
        }
        for (xs, more) in out.values_mut() {
            xs.sort_by(|a, b| a.as_str().cmp(b.as_str()));
            xs.dedup();
            *more = xs.len() > INDIVIDUALS_READ;
            xs.truncate(INDIVIDUALS_READ);
        }
        Ok(out)
    }
}
