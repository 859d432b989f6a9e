//! The error type of `lusar-tracking`.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong in `lusar-tracking`.
#[derive(Debug, Error)]
pub enum TrackingError {
    /// The operating system refused a read or write.
    #[error("{path}: {source}", path = .path.display())]
    Io {
        /// The file being read or written.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A configuration file could not be parsed, or a field in it is invalid.
    #[error("{path}{line}: {message}", path = .path.display(), line = .line.map(|l| format!(":{l}")).unwrap_or_default())]
    Config {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// The 1-based line, when known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A marker or fiducial model is geometrically inconsistent.
    #[error("invalid model `{model}`: {message}")]
    InvalidModel {
        /// The model's name.
        model: String,
        /// What is wrong with it.
        message: String,
    },
    /// A refusal from the geometry layer (registration, triangulation, least squares).
    #[error(transparent)]
    Geometry(#[from] lusar_geometry::GeometryError),
    /// The output file exists and overwriting was not asked for.
    #[error("{path}: exists (not overwritten)", path = .path.display())]
    Exists {
        /// The existing file.
        path: PathBuf,
    },
}

/// `Result` with [`TrackingError`].
pub type Result<T> = std::result::Result<T, TrackingError>;
