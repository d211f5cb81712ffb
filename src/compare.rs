//! Dataset comparison up to blank-node renaming, by sophia's RDF 1.2-aware
//! isomorphism (oxigraph has none). Used to check that an export loads back
//! as the same weighted graph, reifiers included.

use sophia::api::prelude::*;
use sophia::inmem::dataset::LightDataset;

/// Errors of [`isomorphic_nquads`].
#[derive(Debug, thiserror::Error)]
#[error("cannot compare datasets: {0}")]
pub struct CompareError(String);

/// Whether two N-Quads 1.2 documents are isomorphic datasets.
///
/// # Errors
/// When either document does not parse.
pub fn isomorphic_nquads(a: &str, b: &str) -> Result<bool, CompareError> {
    let parse = |text: &str| {
        sophia::turtle::parser::nq::parse_str(text)
            .collect_quads::<LightDataset>()
            .map_err(|e| CompareError(e.to_string()))
    };
    let (da, db) = (parse(a)?, parse(b)?);
    sophia::isomorphism::isomorphic_datasets(&da, &db).map_err(|e| CompareError(e.to_string()))
}
