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
    /// A camera of a rig refuses its parameters; `field` is the camera's path in the apparatus (`rigs[0].left`).
    #[error("apparatus: {field}: {source}")]
    InvalidCamera {
        /// The camera's path in the apparatus (as in the TOML file).
        field: String,
        /// The camera model's refusal.
        #[source]
        source: lusar_camera::CameraError,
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
    /// A JSON record (a part's `truth.json`) is not valid JSON or lacks the record's structure; the message shows
    /// serde_json's text, with its line and column.
    #[error("{path}:{line}: {source}", path = .path.display(), line = .source.line())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        #[source]
        source: serde_json::Error,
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
    /// Serialising a value (the apparatus, a truth or summary record) to JSON failed.
    #[error("encoding {what}: {source}")]
    Serialize {
        /// What was being encoded.
        what: String,
        /// The serialiser's error.
        #[source]
        source: serde_json::Error,
    },
    /// A transform's rows (in a truth record) are not a rigid transform.
    #[error("encoding transform: {source}")]
    Transform {
        /// The geometry layer's refusal.
        #[source]
        source: lusar_geometry::GeometryError,
    },
    /// Encoding a PNG image failed.
    #[error("encoding PNG: {source}")]
    Png {
        /// The encoder's error.
        #[source]
        source: image::ImageError,
    },
    /// Encoding an image or a JSON file failed for a reason no other library gave (a pixel buffer of the wrong
    /// size, a worker that stopped).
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
