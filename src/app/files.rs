//! Writing the runners' output files: always through a `.partial` file renamed into place, so a
//! file that exists is complete.

use crate::trj::{self, TrjError};
use std::path::{Path, PathBuf};

/// An output file that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Writing or renaming failed.
    #[error("cannot write {path} (through {partial}): {source}", path = .path.display(), partial = .partial.display())]
    Write {
        /// The file asked for.
        path: PathBuf,
        /// The `.partial` file written first.
        partial: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A directory could not be made.
    #[error("cannot create {path}: {source}", path = .path.display())]
    Directory {
        /// The directory.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A `.trj` file could not be written.
    #[error(transparent)]
    Trj(#[from] TrjError),
    /// The MCAP recording could not be written.
    #[error(transparent)]
    Recording(#[from] crate::report::mcap::RecordError),
}

/// Writes `bytes` to `path` through a `.partial` file, so a file that exists is complete.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let partial = trj::partial_path(path);
    let fail = |source| OutputError::Write {
        path: path.to_path_buf(),
        partial: partial.clone(),
        source,
    };
    std::fs::write(&partial, bytes).map_err(fail)?;
    std::fs::rename(&partial, path).map_err(fail)
}
