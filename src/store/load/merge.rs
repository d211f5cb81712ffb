//! Merging weights at load (`wasn load --merge`): a KB merged from two
//! robots' exports states each learned weight twice, on two reifiers of one
//! triple. Without a merge both stay (the strongest is read, `validate`
//! warns); with one, the store's reifier takes the merged weight and the
//! loaded reifier's other annotations, and the loaded reifier goes.
//!
//! Architecture invariant: a merge is one transaction through
//! [`Store::apply`], so the weight rules hold and a refused merge writes
//! nothing.

use crate::model::Weight;
use crate::store::{Store, StoreError};
use crate::vocab::wasn;
use oxigraph::model::vocab::rdf;
use oxigraph::model::{GraphName, NamedOrBlankNode, Quad, Term};
use std::collections::HashMap;

/// How a loaded weight meets the store's weight of the same triple.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Merge {
    /// Add the loaded reifier beside the stored one (no merge).
    #[default]
    Add,
    /// Keep the larger weight.
    Max,
    /// Keep the mean of the two.
    Mean,
    /// Keep the loaded weight.
    Replace,
}

impl Merge {
    fn weight(self, stored: Weight, loaded: Weight) -> Weight {
        match self {
            Self::Add | Self::Replace => loaded,
            Self::Max => stronger(stored, loaded),
            Self::Mean => Weight::saturating((stored.get() + loaded.get()) / 2.0),
        }
    }
}

fn stronger(a: Weight, b: Weight) -> Weight {
    if b > a { b } else { a }
}

impl Store {
    /// The quads to insert and remove to load `quads` with weights merged
    /// by `merge` into the weights the store already holds (default graph).
    pub(in crate::store) fn merged(
        &self,
        quads: Vec<Quad>,
        merge: Merge,
    ) -> Result<(Vec<Quad>, Vec<Quad>), StoreError> {
        let reified = crate::model::reified(&quads);
        // Loaded reifier → the stored reifiers of its triple and their weight.
        let mut into: HashMap<NamedOrBlankNode, (Vec<NamedOrBlankNode>, Weight)> = HashMap::new();
        for q in quads.iter().filter(|q| q.predicate == wasn::WEIGHT) {
            let (Some(t), true) = (reified.get(&q.subject), q.graph_name.is_default_graph()) else {
                continue;
            };
            let stored: Vec<(NamedOrBlankNode, Weight)> = self
                .reifiers(t)?
                .into_iter()
                .filter(|(r, _)| *r != q.subject)
                .filter_map(|(r, w)| Some((r, Weight::from_term(&w?).ok()?)))
                .collect();
            let Some(strongest) = stored.iter().map(|(_, w)| *w).reduce(stronger) else {
                continue;
            };
            let loaded = Weight::from_term(&q.object).map_err(|source| StoreError::Weight {
                triple: t.to_string(),
                source,
            })?;
            let w = merge.weight(strongest, loaded);
            into.insert(
                q.subject.clone(),
                (stored.into_iter().map(|(r, _)| r).collect(), w),
            );
        }
        let (mut insert, mut remove) = (Vec::new(), Vec::new());
        let g = GraphName::DefaultGraph;
        for (stored, w) in into.values() {
            for r in stored {
                remove.extend(self.stored_weights(r, &g));
                insert.push(Quad::new(
                    r.clone(),
                    wasn::WEIGHT,
                    w.to_literal(),
                    g.clone(),
                ));
            }
        }
        for q in quads {
            let Some((stored, _)) = into.get(&q.subject) else {
                insert.push(q);
                continue;
            };
            // The loaded reifier's weight and statement are merged away; its
            // other annotations move to the store's reifier.
            if q.predicate == wasn::WEIGHT || q.predicate == rdf::REIFIES {
                continue;
            }
            let object: Term = q.object;
            insert.push(Quad::new(
                stored[0].clone(),
                q.predicate,
                object,
                q.graph_name,
            ));
        }
        Ok((insert, remove))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KB: &str = "@prefix t: <http://example.org/t#> . @prefix wasn: <https://w3id.org/wasn#> .\n\
                      t:a <https://w3id.org/wasn/omrkf#on> t:b {| wasn:weight 0.4 |} .\n";
    const OTHER: &str = "@prefix t: <http://example.org/t#> . @prefix wasn: <https://w3id.org/wasn#> .\n\
                         t:a <https://w3id.org/wasn/omrkf#on> t:b {| wasn:weight 0.8 ; wasn:episode t:e |} .\n";

    fn weights(store: &Store) -> Result<Vec<f64>, StoreError> {
        let t = oxigraph::model::Triple::new(
            oxigraph::model::NamedNode::new_unchecked("http://example.org/t#a"),
            oxigraph::model::NamedNode::new_unchecked("https://w3id.org/wasn/omrkf#on"),
            oxigraph::model::NamedNode::new_unchecked("http://example.org/t#b"),
        );
        let mut w: Vec<f64> = store
            .reifiers(&t)?
            .into_iter()
            .filter_map(|(_, w)| Weight::from_term(&w?).ok().map(Weight::get))
            .collect();
        w.sort_by(f64::total_cmp);
        Ok(w)
    }

    #[test]
    fn each_merge_keeps_one_weight_and_add_keeps_both() -> Result<(), StoreError> {
        for (merge, expected) in [
            (Merge::Max, vec![0.8]),
            (Merge::Mean, vec![0.6000000000000001]),
            (Merge::Replace, vec![0.8]),
            (Merge::Add, vec![0.4, 0.8]),
        ] {
            let store = Store::in_memory()?;
            store.load_turtle("kb.ttl", KB)?;
            store.load_merging(
                vec![crate::store::LoadSource {
                    name: "other.ttl".into(),
                    reader: Box::new(OTHER.as_bytes()),
                    format: oxigraph::io::RdfFormat::Turtle,
                }],
                crate::store::Import::AsParsed,
                merge,
            )?;
            let got = weights(&store)?;
            assert_eq!(got.len(), expected.len(), "{merge:?}: {got:?}");
            for (g, e) in got.iter().zip(&expected) {
                assert!((g - e).abs() < 1e-9, "{merge:?}: {got:?}");
            }
        }
        Ok(())
    }
}
