//! Writing a file atomically (`lusar_io`: a temporary file beside the target, synced, then moved into place; without
//! `overwrite` an existing file is never replaced, even in a race), with this crate's errors.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use crate::error::{Result, write_error};

/// Writes `target` through `write` into a temporary file, then moves it into place.
pub(crate) fn write_atomically(
    target: &Path,
    overwrite: bool,
    write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> Result<()> {
    lusar_io::write_atomic_with(target, overwrite, write).map_err(write_error)
}
