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
    /// A JSON configuration file (picked fiducials) is not valid JSON or lacks the expected structure; the
    /// message shows serde_json's text, with its line and column.
    #[error("{path}:{line}: {source}", path = .path.display(), line = .source.line())]
    ConfigJson {
        /// The file (or the source name given for a string).
        path: PathBuf,
        /// The parser's error.
        #[source]
        source: serde_json::Error,
    },
    /// A marker face cannot be detected as a checkerboard strip (its squares are not a valid strip).
    #[error("face `{face}` cannot be detected as a strip: {source}")]
    FaceStrip {
        /// The face's name.
        face: String,
        /// The detector's refusal of the strip specification.
        #[source]
        source: lusar_vision::VisionError,
    },
    /// A marker or fiducial model (or its file) is refused (`lusar_models`).
    #[error(transparent)]
    Models(#[from] lusar_models::ModelsError),
    /// A refusal from the geometry layer (registration, triangulation, least squares).
    #[error(transparent)]
    Geometry(#[from] lusar_geometry::GeometryError),
    /// A refusal from the camera model (projection, undistortion, rig files).
    #[error(transparent)]
    Camera(#[from] lusar_camera::CameraError),
    /// A refusal from the detector (bad image, impossible strip specification).
    #[error(transparent)]
    Vision(#[from] lusar_vision::VisionError),
    /// An image does not have the size of its camera in the rig.
    #[error(
        "{view} image is {width}x{height}, but the rig's {view} camera is {expected_width}x{expected_height}"
    )]
    ImageSize {
        /// `"left"` or `"right"`.
        view: &'static str,
        /// The image's width.
        width: u32,
        /// The image's height.
        height: u32,
        /// The camera's width.
        expected_width: u32,
        /// The camera's height.
        expected_height: u32,
    },
    /// An input value is unusable (non-finite pixel, bad configuration value, unknown fiducial name, ...).
    #[error("{0}")]
    InvalidInput(String),
    /// A record file (tracked pose sequence, phantom registration) is not valid JSON, or does not have the
    /// record's structure; the cause is serde_json's message with its line and column.
    #[error("{path}: not a readable {what} file", path = .path.display())]
    Json {
        /// The file (or the source name given for a string).
        path: PathBuf,
        /// Which record (`"tracked pose sequence"`, `"phantom registration"`).
        what: &'static str,
        /// The parser's error.
        #[source]
        source: serde_json::Error,
    },
    /// A record (tracked pose sequence, phantom registration) is unsupported or inconsistent: another format or
    /// version, a matrix that is not rigid, a covariance that is not symmetric, a non-finite value, ...
    #[error(
        "{path}{frame}: {message}",
        path = .path.display(),
        frame = .frame.map(|f| format!(": frame {f}")).unwrap_or_default()
    )]
    Record {
        /// The file (or the source name given for a string).
        path: PathBuf,
        /// The 0-based frame the problem is in, for per-frame records.
        frame: Option<usize>,
        /// What is wrong (names the field).
        message: String,
        /// The geometric refusal behind it, when there is one (a matrix that is not a rotation).
        #[source]
        source: Option<lusar_geometry::GeometryError>,
    },
    /// The output file exists and overwriting was not asked for.
    #[error("{path}: exists (not overwritten)", path = .path.display())]
    Exists {
        /// The existing file.
        path: PathBuf,
    },
}

/// `Result` with [`TrackingError`].
pub type Result<T> = std::result::Result<T, TrackingError>;
