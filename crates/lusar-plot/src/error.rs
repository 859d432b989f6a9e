//! The error type of `lusar-plot`: one enum for the whole crate.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong while drawing or writing a chart.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlotError {
    /// The data cannot be drawn (empty, non-finite, inconsistent sizes); `what` names the series or field.
    #[error("cannot plot {what}: {reason}")]
    InvalidData {
        /// Which input (series name, field).
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The chart size is too small to hold axes and labels.
    #[error("chart size {width}x{height} is too small (minimum {min}x{min})")]
    TooSmall {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
        /// The smallest accepted side.
        min: u32,
    },
    /// The plotting backend failed (this should not happen with valid data); the backend's error is the source.
    #[error("drawing failed: {0}")]
    Drawing(#[source] Cause),
    /// The drawn pixel buffer does not hold `width × height` RGB pixels (an internal error).
    #[error("drawing failed: buffer size does not match the chart size {width}x{height}")]
    BufferSize {
        /// Chart width in pixels.
        width: u32,
        /// Chart height in pixels.
        height: u32,
    },
    /// The bundled font could not be registered.
    #[error("the bundled font could not be loaded")]
    Font,
    /// The output file exists and overwriting was not asked for.
    #[error("{path} exists (not overwritten)")]
    Exists {
        /// The file.
        path: PathBuf,
    },
    /// Writing the file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's (through `lusar_io`) or the PNG encoder's error.
        #[source]
        source: Cause,
    },
}

/// Another library's error kept as the cause of a [`PlotError`] (`lusar_io::Cause`: shared, compared by message).
pub use lusar_io::Cause;

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, PlotError>;

/// Turns a plotters drawing error into [`PlotError::Drawing`].
pub(crate) fn drawing<E: std::error::Error + Send + Sync + 'static>(e: E) -> PlotError {
    PlotError::Drawing(Cause::new(e))
}
