//! The ledger's per-reifier state past its memory bound: sorted runs on
//! disk, merged at the end of the load.
//!
//! Architecture invariant: a run is the ledger's whole in-memory table at
//! the moment it filled, sorted by key, as fixed 32-byte records, in an
//! unlinked temporary file (gone with the process, however it ends). The
//! state of one reifier is then split over the runs and the table, and it
//! combines as the table does: the flags are or-ed, and two different
//! first weights are a second weight. So nothing needs reading back while
//! the load streams; [`Runs::merged`] reads each run once, in key order,
//! at the end of the load.

use super::{Entry, Key};
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, Write};
use std::path::PathBuf;

/// Bytes of one record: the key's halves, the weight, its value, its meta.
const RECORD: usize = 32;

fn encode(key: Key, e: &Entry) -> [u8; RECORD] {
    let mut r = [0; RECORD];
    r[0..8].copy_from_slice(&key.0.to_le_bytes());
    r[8..16].copy_from_slice(&key.1.to_le_bytes());
    r[16..24].copy_from_slice(&e.weight.to_le_bytes());
    r[24..28].copy_from_slice(&e.value.to_le_bytes());
    r[28..32].copy_from_slice(&e.meta.to_le_bytes());
    r
}

fn decode(r: &[u8; RECORD]) -> (Key, Entry) {
    let u64_at = |i: usize| u64::from_le_bytes(r[i..i + 8].try_into().unwrap_or_default());
    let u32_at = |i: usize| u32::from_le_bytes(r[i..i + 4].try_into().unwrap_or_default());
    let entry = Entry {
        weight: u64_at(16),
        value: f32::from_bits(u32_at(24)),
        meta: u32_at(28),
    };
    (Key(u64_at(0), u64_at(8)), entry)
}

/// The runs a load has spilled, oldest first.
#[derive(Default)]
pub(super) struct Runs {
    files: Vec<File>,
    /// Runs the system would not unlink while open: removed when dropped.
    left: Vec<PathBuf>,
}

/// One run being read in key order.
struct Cursor {
    reader: BufReader<File>,
    next: Option<(Key, Entry)>,
}

impl Cursor {
    fn advance(&mut self) -> std::io::Result<()> {
        let mut r = [0; RECORD];
        self.next = match self.reader.read_exact(&mut r) {
            Ok(()) => Some(decode(&r)),
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => None,
            Err(e) => return Err(e),
        };
        Ok(())
    }
}

/// Where runs go: the system's temporary directory (`TMPDIR`).
pub(super) fn dir() -> PathBuf {
    std::env::temp_dir()
}

impl Runs {
    pub(super) fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    #[cfg(test)]
    pub(super) fn len(&self) -> usize {
        self.files.len()
    }

    /// Writes `entries` (sorted by key) as the newest run.
    pub(super) fn write(&mut self, entries: &[(Key, Entry)]) -> std::io::Result<()> {
        static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = dir().join(format!(
            "wasn-ledger-{}-{n}-{}.run",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.subsec_nanos())
        ));
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&path)?;
        // Unlinked at once: the open file lives until it is dropped (Unix),
        // so no run outlives its load, even a killed one. Where the system
        // refuses (Windows), the file is removed when dropped instead.
        let unlinked = std::fs::remove_file(&path).is_ok();
        let mut out = BufWriter::with_capacity(1 << 16, &file);
        for (key, e) in entries {
            out.write_all(&encode(*key, e))?;
        }
        out.flush()?;
        drop(out);
        self.files.push(file);
        if !unlinked {
            self.left.push(path);
        }
        Ok(())
    }

    fn cursors(&self) -> std::io::Result<Vec<Cursor>> {
        let mut cursors = Vec::with_capacity(self.files.len());
        for f in &self.files {
            let mut f = f.try_clone()?;
            f.rewind()?;
            let mut c = Cursor {
                reader: BufReader::with_capacity(1 << 16, f),
                next: None,
            };
            c.advance()?;
            cursors.push(c);
        }
        Ok(cursors)
    }

    /// Which of `keys` (sorted, distinct) some run has reified.
    pub(super) fn reified(&self, keys: &[Key]) -> std::io::Result<Vec<Key>> {
        let mut found = Vec::new();
        for mut c in self.cursors()? {
            let mut wanted = keys.iter().peekable();
            while let (Some((key, e)), Some(w)) = (c.next, wanted.peek()) {
                match order(key).cmp(&order(**w)) {
                    std::cmp::Ordering::Less => c.advance()?,
                    std::cmp::Ordering::Greater => {
                        wanted.next();
                    }
                    std::cmp::Ordering::Equal => {
                        if e.meta & super::REIFIED != 0 {
                            found.push(key);
                        }
                        c.advance()?;
                    }
                }
            }
        }
        found.sort_by_key(|k| order(*k));
        found.dedup();
        Ok(found)
    }

    /// Calls `each` with every key's entries, oldest run first, in key
    /// order: a k-way merge holding one record per run.
    pub(super) fn merged(
        &self,
        mut each: impl FnMut(Key, &[Entry]) -> bool,
    ) -> std::io::Result<()> {
        let mut cursors = self.cursors()?;
        let mut group = Vec::with_capacity(cursors.len());
        // Few runs (the load's reifiers / the bound): a scan for the least
        // key beats a heap's bookkeeping.
        while let Some(least) = cursors
            .iter()
            .filter_map(|c| c.next)
            .map(|(k, _)| order(k))
            .min()
        {
            group.clear();
            for c in &mut cursors {
                if let Some((_, e)) = c.next.filter(|(k, _)| order(*k) == least) {
                    group.push(e);
                    c.advance()?;
                }
            }
            if !each(Key(least.0, least.1), &group) {
                break;
            }
        }
        Ok(())
    }
}

/// A key as a sortable pair.
pub(super) fn order(k: Key) -> (u64, u64) {
    (k.0, k.1)
}

impl Drop for Runs {
    fn drop(&mut self) {
        self.files.clear();
        for path in self.left.drain(..) {
            let _ = std::fs::remove_file(path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(weight: u64, meta: u32) -> Entry {
        Entry {
            weight,
            value: 0.25,
            meta,
        }
    }

    #[test]
    fn runs_merge_in_key_order_oldest_first() -> std::io::Result<()> {
        let mut runs = Runs::default();
        runs.write(&[
            (Key(1, 0), entry(7, 0)),
            (Key(3, 1), entry(0, super::super::REIFIED)),
        ])?;
        runs.write(&[(Key(2, 5), entry(9, 0)), (Key(3, 1), entry(8, 4))])?;
        let mut seen = Vec::new();
        runs.merged(|k, es| {
            seen.push((
                order(k),
                es.iter().map(|e| (e.weight, e.meta)).collect::<Vec<_>>(),
            ));
            true
        })?;
        assert_eq!(
            seen,
            vec![
                ((1, 0), vec![(7, 0)]),
                ((2, 5), vec![(9, 0)]),
                ((3, 1), vec![(0, super::super::REIFIED), (8, 4)]),
            ]
        );
        assert_eq!(runs.reified(&[Key(1, 0), Key(3, 1)])?, vec![Key(3, 1)]);
        assert!((decode(&encode(Key(1, 2), &entry(3, 4))).1.value - 0.25).abs() < f32::EPSILON);
        Ok(())
    }
}
