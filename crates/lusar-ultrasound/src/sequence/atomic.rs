//! Writing a file atomically: into a temporary file beside the target, synced, then renamed into place, so that a
//! reader never sees half a file and a crash leaves the old file (or none). Without `overwrite`, the final step is
//! a hard link, which fails if the target exists, so an existing file is never replaced even in a race.

use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, ErrorKind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Result, UltrasoundError, io_error};

static COUNTER: AtomicU64 = AtomicU64::new(0);

fn temp_path(target: &Path) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = target
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".to_string());
    target.with_file_name(format!(".{name}.tmp-{}-{n}", std::process::id()))
}

/// Writes `target` through `write` into a temporary file, then moves it into place.
pub(crate) fn write_atomically(
    target: &Path,
    overwrite: bool,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<()> {
    if !overwrite && target.exists() {
        return Err(UltrasoundError::Exists {
            path: target.to_path_buf(),
        });
    }
    let tmp = temp_path(target);
    let result = (|| {
        let file = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        Ok(())
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(io_error(target, e));
    }
    let placed = if overwrite {
        fs::rename(&tmp, target)
    } else {
        match fs::hard_link(&tmp, target) {
            Ok(()) => fs::remove_file(&tmp),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => {
                let _ = fs::remove_file(&tmp);
                return Err(UltrasoundError::Exists {
                    path: target.to_path_buf(),
                });
            }
            // File systems without hard links: the existence check above is the best we can do.
            Err(_) => fs::rename(&tmp, target),
        }
    };
    placed.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        io_error(target, e)
    })
}
