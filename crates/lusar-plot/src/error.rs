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
    #[error("{path} exists (pass overwrite to replace it)")]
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

/// Another library's error (the plotting backend's, the encoder's, the file system's) kept as the cause of a
/// [`PlotError`]: shared, so the error stays `Clone`, and compared by its message, so it stays `PartialEq`.
#[derive(Debug, Clone)]
pub struct Cause(pub std::sync::Arc<dyn std::error::Error + Send + Sync + 'static>);

impl Cause {
    /// Keeps `e` as a cause.
    pub fn new(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self(std::sync::Arc::new(e))
    }

    /// The kept error as its own type, if it is a `T` (a variant's `source()` returns this wrapper; this reaches
    /// the original error).
    pub fn downcast_ref<T: std::error::Error + 'static>(&self) -> Option<&T> {
        self.0.downcast_ref::<T>()
    }
}

impl PartialEq for Cause {
    fn eq(&self, other: &Self) -> bool {
        self.0.to_string() == other.0.to_string()
    }
}

impl std::fmt::Display for Cause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for Cause {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, PlotError>;

/// Turns a plotters drawing error into [`PlotError::Drawing`].
pub(crate) fn drawing<E: std::error::Error + Send + Sync + 'static>(e: E) -> PlotError {
    PlotError::Drawing(Cause::new(e))
}
