//! The individuals of a class, for grounding a detection that names a
//! class and nothing nearby (`engine/detection.rs`).

use super::super::{Query, Store, StoreError};
use oxigraph::model::{NamedNode, Term};

/// At most this many individuals are read per class; more is ambiguous.
const INDIVIDUALS_READ: usize = 64;

impl Store {
    /// The individuals asserted of any of `classes`, in IRI order and
    /// without repeats, with whether more than 64 of one
    /// class were left unread. The caller expands subclasses (the
    /// engine's class index), so no property path runs on a server.
    ///
    /// # Errors
    /// On storage failures.
    pub fn individuals_of(
        &self,
        classes: &[NamedNode],
    ) -> Result<(Vec<NamedNode>, bool), StoreError> {
        if classes.is_empty() {
            return Ok((Vec::new(), false));
        }
        let rows = self.select_batch(Query::IndividualsOfClass, "class", classes)?;
        let mut per_class: std::collections::HashMap<NamedNode, usize> =
            std::collections::HashMap::new();
        let mut out = Vec::new();
        for row in &rows {
            if let (Some(Term::NamedNode(x)), Some(Term::NamedNode(c))) =
                (row.get("x"), row.get("class"))
            {
                *per_class.entry(c.clone()).or_default() += 1;
                out.push(x.clone());
            }
        }
        out.sort_by(|a, b| a.as_str().cmp(b.as_str()));
        out.dedup();
        let more = per_class.values().any(|&n| n > INDIVIDUALS_READ);
        Ok((out, more))
    }
}
