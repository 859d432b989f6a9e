//! Atomic file writes (`lusar_io`: a temporary file beside the target, synced, then moved into place, so a reader
//! never sees half a file and a crash leaves the old file, or none), with this crate's errors.

use std::path::Path;

use crate::error::{CameraError, Result};

/// Writes `bytes` to `path` atomically (`lusar_io::write_atomic`). Refuses with [`CameraError::FileExists`] when
/// `path` exists and `overwrite` is false.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8], overwrite: bool) -> Result<()> {
    lusar_io::write_atomic(path, bytes, overwrite).map_err(|e| match e {
        lusar_io::WriteError::Exists { path } => CameraError::FileExists { path },
        // The system's error alone as the cause: `WriteError`'s own text names the path again.
        lusar_io::WriteError::Io { path, source } => CameraError::Write {
            path,
            source: crate::error::Cause::new(source),
        },
        e => CameraError::Write {
            path: e.path().to_path_buf(),
            source: crate::error::Cause::new(e),
        },
    })
}

/// Reads a text file, naming it in the error.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| CameraError::Io {
        path: path.to_path_buf(),
        source: crate::error::Cause::new(e),
    })
}
