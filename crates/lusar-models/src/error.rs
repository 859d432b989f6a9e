//! The error type of `lusar-models`.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong in `lusar-models`: a file that cannot be read or written, a file that does not parse,
/// or a model that is geometrically inconsistent.
///
/// A variant that wraps a cause keeps it as its [`std::error::Error::source`] and does not repeat it in its own
/// message: print the chain (`anyhow`'s `{:#}`, or [`message_chain`]) for the whole one-line message, e.g.
/// `probe.toml: invalid model `x`: faces `a` (ids 0..21) and `b` (ids 10..34) share ids`.
#[derive(Debug, Error)]
pub enum ModelsError {
    /// The operating system refused a read or write.
    #[error("{path}", path = .path.display())]
    Io {
        /// The file being read or written.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A model file could not be parsed, or a field in it is invalid.
    #[error("{path}{line}: {message}", path = .path.display(), line = .line.map(|l| format!(":{l}")).unwrap_or_default())]
    Config {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// The 1-based line, when known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A model file parsed but the model it describes is inconsistent ([`ModelsError::InvalidModel`] with the
    /// file it came from).
    #[error("{path}", path = .path.display())]
    InvalidFile {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// What is wrong with the model.
        #[source]
        source: Box<ModelsError>,
    },
    /// A marker or fiducial model is geometrically inconsistent.
    #[error("invalid model `{model}`: {message}")]
    InvalidModel {
        /// The model's name.
        model: String,
        /// What is wrong with it.
        message: String,
    },
    /// A `probe_from_face` matrix is not a rigid transform.
    #[error("{path}: face `{face}`: probe_from_face", path = .path.display())]
    FacePose {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// The face's name.
        face: String,
        /// The geometry layer's refusal.
        #[source]
        source: lusar_geometry::GeometryError,
    },
    /// The output file exists and overwriting was not asked for.
    #[error("{path}: exists (not overwritten)", path = .path.display())]
    Exists {
        /// The existing file.
        path: PathBuf,
    },
}

/// `Result` with [`ModelsError`].
pub type Result<T> = std::result::Result<T, ModelsError>;

/// An error and its causes on one line, joined by `": "` (as `anyhow` prints `{:#}`).
pub fn message_chain(error: &dyn std::error::Error) -> String {
    let mut out = error.to_string();
    let mut cause = error.source();
    while let Some(c) = cause {
        out.push_str(": ");
        out.push_str(&c.to_string());
        cause = c.source();
    }
    out
}
