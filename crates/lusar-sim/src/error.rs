//! The error type of `lusar-sim`.

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong in `lusar-sim`.
#[derive(Debug, Error)]
pub enum SimError {
    /// An apparatus parameter is out of its range; `field` is its path in the apparatus (`rigs[0].focus_mm`).
    #[error("apparatus: {field}: {message}")]
    InvalidParameter {
        /// The parameter's path in the apparatus (as in the TOML file).
        field: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// The apparatus file could not be read or parsed.
    #[error("{path}{line}: {message}", path = .path.display(), line = .line.map(|l| format!(":{l}")).unwrap_or_default())]
    Config {
        /// The file.
        path: PathBuf,
        /// The 1-based line, when known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A pose sampler could not find poses that satisfy its constraints (e.g. the probe outside every view).
    #[error("{what}: {message}")]
    Sampling {
        /// Which sampler (`narrow-100 board views`).
        what: String,
        /// Why.
        message: String,
    },
    /// The operating system refused a read or write.
    #[error("{path}: {source}", path = .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The output exists and overwriting was not asked for.
    #[error("{path}: exists (not overwritten; use --force)", path = .path.display())]
    Exists {
        /// The existing file.
        path: PathBuf,
    },
    /// A camera model refused the parameters or a pixel.
    #[error(transparent)]
    Camera(#[from] lusar_camera::CameraError),
    /// A marker or fiducial model is inconsistent, or its file could not be written.
    #[error(transparent)]
    Models(#[from] lusar_models::ModelsError),
    /// The ultrasound layer refused something (phantom, sequence writing).
    #[error(transparent)]
    Ultrasound(#[from] lusar_ultrasound::UltrasoundError),
    /// Encoding an image or a JSON file failed.
    #[error("encoding {what}: {message}")]
    Encode {
        /// What was being encoded.
        what: String,
        /// The encoder's message.
        message: String,
    },
}

/// `Result` with [`SimError`].
pub type Result<T> = std::result::Result<T, SimError>;

/// An [`SimError::InvalidParameter`].
pub(crate) fn invalid(field: impl Into<String>, message: impl Into<String>) -> SimError {
    SimError::InvalidParameter {
        field: field.into(),
        message: message.into(),
    }
}
