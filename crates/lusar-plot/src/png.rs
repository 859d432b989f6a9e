//! PNG output: encoding with `image` and an atomic write (temporary file in the same directory, then rename).

use std::path::Path;

use image::RgbImage;

use crate::error::{Cause, PlotError, Result};

/// Encodes `image` as PNG bytes.
pub fn encode_png(image: &RgbImage) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| PlotError::Io {
            path: "<memory>".into(),
            source: Cause::new(e),
        })?;
    Ok(bytes)
}

/// Writes `bytes` to `path` atomically (`lusar_io::write_atomic`: a temporary file beside it, synced, then moved
/// into place). Refuses with [`PlotError::Exists`] when `path` exists and `overwrite` is false.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8], overwrite: bool) -> Result<()> {
    lusar_io::write_atomic(path, bytes, overwrite).map_err(|e| match e {
        lusar_io::WriteError::Exists { path } => PlotError::Exists { path },
        // The system's error alone as the cause: `WriteError`'s own text names the path again.
        lusar_io::WriteError::Io { path, source } => PlotError::Io {
            path,
            source: Cause::new(source),
        },
        e => PlotError::Io {
            path: e.path().to_path_buf(),
            source: Cause::new(e),
        },
    })
}

/// Writes `image` to `path` as PNG, atomically (`lusar_io::write_atomic`: a temporary file beside it, synced, then
/// moved into place). Refuses with [`PlotError::Exists`] when `path` exists and `overwrite` is false.
pub fn write_png(path: impl AsRef<Path>, image: &RgbImage, overwrite: bool) -> Result<()> {
    write_atomic(path.as_ref(), &encode_png(image)?, overwrite)
}
