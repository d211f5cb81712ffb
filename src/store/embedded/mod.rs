//! The embedded backend: oxigraph in this process, in memory or on
//! RocksDB. Its write paths are oxigraph transactions that check the weight
//! rules on what they would leave before they commit; the kill points of
//! the crash test (`kill.rs`) sit between staging and committing.
//!
//! Architecture invariant: only this module and the store's dispatch in
//! `store/mod.rs` hold an oxigraph `Store` of the knowledge base; a store
//! connected to a server has none (`remote/` is its peer).

pub(in crate::store) mod kill;

use super::{StoreError, reified_in, rules};
use crate::vocab::wasn;
use oxigraph::model::vocab::rdf;
use oxigraph::model::{GraphName, NamedOrBlankNode, Quad};
#[cfg(feature = "rocksdb")]
use oxigraph::store::StorageError;
use oxigraph::store::{Store as OxStore, Transaction};
#[cfg(feature = "rocksdb")]
use std::path::Path;

/// Opens (creating when missing) an on-disk RocksDB store, and removes
/// the files a killed process left in it.
///
/// # Errors
/// [`StoreError::Locked`] when another process holds it.
#[cfg(feature = "rocksdb")]
pub(super) fn open(path: &Path) -> Result<OxStore, StoreError> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|source| StoreError::Io {
            path: parent.display().to_string(),
            source,
        })?;
    }
    let inner = OxStore::open(path).map_err(|source| {
        if is_lock_error(&source) {
            StoreError::Locked {
                path: path.to_path_buf(),
            }
        } else {
            StoreError::Open {
                path: path.to_path_buf(),
                source,
            }
        }
    })?;
    remove_files_a_kill_left(path)?;
    Ok(inner)
}

#[cfg(feature = "rocksdb")]
fn is_lock_error(e: &StorageError) -> bool {
    let text = e.to_string().to_lowercase();
    text.contains("lock") || text.contains("resource temporarily unavailable")
}

/// Applies quads to insert and remove in one transaction, checked by the
/// weight rules on the reifiers it touches.
///
/// # Errors
/// On storage failures or a weight the rules refuse; nothing is written
/// then.
pub(super) fn apply(ox: &OxStore, insert: &[Quad], remove: &[Quad]) -> Result<(), StoreError> {
    let mut transaction = ox.start_transaction()?;
    for q in remove {
        transaction.remove(q);
    }
    for q in insert {
        transaction.insert(q);
    }
    // The reifiers whose weights or statements the change touches.
    let touched: Vec<(NamedOrBlankNode, GraphName)> = insert
        .iter()
        .chain(remove)
        .filter(|q| q.predicate == wasn::WEIGHT || q.predicate == rdf::REIFIES)
        .map(|q| (q.subject.clone(), q.graph_name.clone()))
        .collect();
    check_in(&transaction, &touched)?;
    kill::point(kill::Point::WriteStaged);
    transaction.commit()?;
    kill::point(kill::Point::WriteCommitted);
    Ok(())
}

/// The weight rules on the reifiers `touched`, as the transaction would
/// leave them: what a write has not touched was checked when it was written.
fn check_in(
    t: &Transaction<'_>,
    touched: &[(NamedOrBlankNode, GraphName)],
) -> Result<(), StoreError> {
    let mut weights = Vec::new();
    for (r, g) in touched {
        for q in t.quads_for_pattern(Some(r.as_ref()), Some(wasn::WEIGHT), None, Some(g.as_ref())) {
            weights.push(q?);
        }
    }
    let lookup = |r: &NamedOrBlankNode, g: &GraphName| {
        reified_in(t.quads_for_pattern(
            Some(r.as_ref()),
            Some(rdf::REIFIES),
            None,
            Some(g.as_ref()),
        ))
    };
    rules::check(&weights, &lookup)?;
    Ok(())
}

/// The weight rules on every weight the transaction would leave: for a
/// user's update, whose changes are not known in advance.
///
/// # Complexity
/// O(weights) index lookups.
pub(in crate::store) fn check_all_in(t: &Transaction<'_>) -> Result<(), StoreError> {
    let mut touched = Vec::new();
    for q in t.quads_for_pattern(None, Some(wasn::WEIGHT), None, None) {
        let q = q?;
        touched.push((q.subject, q.graph_name));
    }
    touched.sort_unstable_by_key(|a| (a.0.to_string(), a.1.to_string()));
    touched.dedup();
    check_in(t, &touched)
}

/// Removes the `bulk-<random>.sst` files a killed bulk load left in the
/// store directory. oxigraph's bulk loader writes them there
/// (`rocksdb_wrapper.rs`, `new_sst_file`) and removes them itself after
/// ingesting them or on an error (`rocksdb.rs`, `FileBulkLoader`), but a
/// kill skips both, so they stayed forever (5 killed loads left 75 MB).
/// Safe once the store is open: the open holds RocksDB's lock, so no other
/// process is staging files, and RocksDB ingests a file by copying it under
/// its own numbered name (`move_files` is off), so no `bulk-*` name is ever
/// part of the database.
///
/// Also the `OPTIONS-<n>.dbtmp` a kill during RocksDB's own open leaves
/// (`tests/crash.rs` found one; RocksDB does not remove it at the next
/// open). RocksDB writes options files only while opening and creating
/// column families, which oxigraph does only at open, so once the open has
/// returned none is in flight.
#[cfg(feature = "rocksdb")]
fn remove_files_a_kill_left(path: &Path) -> Result<(), StoreError> {
    let io = |source: std::io::Error| StoreError::Io {
        path: path.display().to_string(),
        source,
    };
    for entry in std::fs::read_dir(path).map_err(io)? {
        let entry = entry.map_err(io)?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let staged = name.starts_with("bulk-") && name.ends_with(".sst");
        let options = name.starts_with("OPTIONS-") && name.ends_with(".dbtmp");
        if staged || options {
            std::fs::remove_file(entry.path()).map_err(io)?;
        }
    }
    Ok(())
}

#[cfg(all(test, feature = "rocksdb"))]
mod tests {
    use super::super::Store;
    use super::*;

    #[test]
    fn open_removes_the_files_a_killed_bulk_load_staged() -> Result<(), StoreError> {
        let dir = tempfile::tempdir().map_err(|source| StoreError::Io {
            path: "tempdir".into(),
            source,
        })?;
        let path = dir.path().join("store");
        drop(Store::open(&path)?);
        let io = |source| StoreError::Io {
            path: "fixture".into(),
            source,
        };
        std::fs::write(path.join("bulk-1234.sst"), b"staged").map_err(io)?;
        std::fs::write(path.join("OPTIONS-000099.dbtmp"), b"half").map_err(io)?;
        std::fs::write(path.join("bulk-notes.txt"), b"kept").map_err(io)?;
        drop(Store::open(&path)?);
        assert!(!path.join("bulk-1234.sst").exists());
        assert!(!path.join("OPTIONS-000099.dbtmp").exists());
        assert!(path.join("bulk-notes.txt").exists(), "only bulk-*.sst goes");
        Ok(())
    }
}
