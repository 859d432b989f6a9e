//! PNG output: encoding with `image` and an atomic write (temporary file in the same directory, then rename).

use std::io::Write;
use std::path::Path;

use image::RgbImage;

use crate::error::{PlotError, Result};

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
            message: e.to_string(),
        })?;
    Ok(bytes)
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, flushed and synced, then renamed over the target.
/// Refuses with [`PlotError::Exists`] when `path` exists and `overwrite` is false.
pub fn write_atomic(path: &Path, bytes: &[u8], overwrite: bool) -> Result<()> {
    let io = |e: std::io::Error| PlotError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    if !overwrite && path.exists() {
        return Err(PlotError::Exists {
            path: path.to_path_buf(),
        });
    }
    let name = path.file_name().ok_or_else(|| PlotError::Io {
        path: path.to_path_buf(),
        message: "not a file path".into(),
    })?;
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
        // Best effort: the temporary file is ours; the error returned is the write's.
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// Writes `image` to `path` as PNG, atomically; see [`write_atomic`].
pub fn write_png(path: impl AsRef<Path>, image: &RgbImage, overwrite: bool) -> Result<()> {
    write_atomic(path.as_ref(), &encode_png(image)?, overwrite)
}
