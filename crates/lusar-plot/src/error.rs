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
    /// The plotting backend failed (this should not happen with valid data).
    #[error("drawing failed: {0}")]
    Drawing(String),
    /// The bundled font could not be registered.
    #[error("the bundled font could not be loaded")]
    Font,
    /// The output file exists and overwriting was not asked for.
    #[error("{path} exists (pass overwrite to replace it)")]
    Exists {
        /// The file.
        path: PathBuf,
    },
    /// Writing the file failed.
    #[error("cannot write {path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's or the encoder's message.
        message: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, PlotError>;

/// Turns a plotters drawing error into [`PlotError::Drawing`].
pub(crate) fn drawing<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Drawing(e.to_string())
}
