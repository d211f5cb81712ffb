//! The spool: writes a remote store could not send, kept on local disk in
//! order and re-sent before any later write, so a robot that loses the
//! network does not lose what it learnt.
//!
//! One file per write (`<sequence>.ru`, the serialized update), written
//! to a temporary name and renamed, so a kill leaves a whole file or none;
//! a file is removed only once the server has answered it.

use super::RemoteError;
use std::path::{Path, PathBuf};

/// A spool directory.
#[derive(Debug, Clone)]
pub(super) struct Spool {
    dir: PathBuf,
}

fn io(path: &Path, source: std::io::Error) -> RemoteError {
    RemoteError::Results {
        url: path.display().to_string(),
        source: Box::new(source),
    }
}

impl Spool {
    pub(super) fn new(dir: PathBuf) -> Self {
        Self { dir }
    }

    pub(super) fn dir(&self) -> &Path {
        &self.dir
    }

    /// The spooled writes, oldest first.
    pub(super) fn pending(&self) -> Result<Vec<PathBuf>, RemoteError> {
        let entries = match std::fs::read_dir(&self.dir) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(io(&self.dir, e)),
        };
        let mut files = Vec::new();
        for entry in entries {
            let path = entry.map_err(|e| io(&self.dir, e))?.path();
            if path.extension().is_some_and(|x| x == "ru") {
                files.push(path);
            }
        }
        // Zero-padded sequence numbers: the name order is the write order.
        files.sort();
        Ok(files)
    }

    /// Keeps `update` after every write spooled before it.
    pub(super) fn push(&self, update: &str) -> Result<PathBuf, RemoteError> {
        std::fs::create_dir_all(&self.dir).map_err(|e| io(&self.dir, e))?;
        let next = self
            .pending()?
            .last()
            .and_then(|p| p.file_stem()?.to_str()?.parse::<u64>().ok())
            .map_or(0, |n| n + 1);
        let path = self.dir.join(format!("{next:012}.ru"));
        let staged = self.dir.join(format!("{next:012}.tmp"));
        std::fs::write(&staged, update).map_err(|e| io(&staged, e))?;
        std::fs::rename(&staged, &path).map_err(|e| io(&path, e))?;
        Ok(path)
    }
}
