//! Atomic file writes: the text goes to a temporary file beside the target, is synced, then renamed over it, so a
//! reader never sees half a file and a crash leaves the old file (or none) in place.

use std::io::Write;
use std::path::Path;

use crate::error::{CameraError, Result};

/// Writes `bytes` to `path` atomically. Refuses with [`CameraError::FileExists`] when `path` exists and `overwrite` is
/// false.
pub fn write_atomic(path: &Path, bytes: &[u8], overwrite: bool) -> Result<()> {
    let err = |message: String| CameraError::Write {
        path: path.to_path_buf(),
        message,
    };
    if !overwrite && path.exists() {
        return Err(CameraError::FileExists {
            path: path.to_path_buf(),
        });
    }
    let name = path
        .file_name()
        .ok_or_else(|| err("not a file path".into()))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        // Best effort: the temporary file is ours; the error reported is the write's.
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e| err(e.to_string()))
}

/// Reads a text file, naming it in the error.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| CameraError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}
