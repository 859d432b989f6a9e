//! The error type of `lusar-camera`: one enum for the whole crate.
//!
//! The variants used on the projection hot path ([`CameraError::BehindCamera`],
//! [`CameraError::OutsideValidRegion`], [`CameraError::NonFiniteInput`]) carry only numbers, so returning them does not
//! allocate. File errors name the file and the key (and the line where the parser knows it).

use std::path::PathBuf;

use thiserror::Error;

/// Everything that can go wrong in `lusar-camera`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CameraError {
    /// A camera parameter is invalid (non-finite, or a focal length that is not positive).
    #[error("invalid camera parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// The parameter's name (`"fx"`, `"k1"`, ...).
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What is required of it.
        reason: &'static str,
    },
    /// The image size is zero in at least one dimension.
    #[error("invalid image size {width}x{height}: both must be positive")]
    InvalidImageSize {
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
    },
    /// A point to project lies on or behind the camera plane (`z <= 0`).
    #[error("point ({x}, {y}, {z}) is on or behind the camera plane (z <= 0)")]
    BehindCamera {
        /// x coordinate (mm, camera frame).
        x: f64,
        /// y coordinate (mm, camera frame).
        y: f64,
        /// z coordinate (mm, camera frame).
        z: f64,
    },
    /// A point projects beyond the radius where the radial distortion folds back (see
    /// [`crate::CameraModel::radial_limit_sq`]); the model does not describe a real image there.
    #[error(
        "normalised radius² {r2} is beyond the distortion model's valid region (r² < {limit_r2})"
    )]
    OutsideValidRegion {
        /// The point's squared normalised radius `(x/z)² + (y/z)²`.
        r2: f64,
        /// The squared radius where `d(r·radial(r²))/dr` first reaches zero.
        limit_r2: f64,
    },
    /// A NaN or infinite value in an input (point, pixel, matrix).
    #[error("non-finite value in {what}")]
    NonFiniteInput {
        /// Which input held it.
        what: &'static str,
    },
    /// The iterative undistortion did not reach its tolerance: the pixel lies outside the region where the distortion
    /// is invertible, or the model is too strong there.
    #[error(
        "undistortion of pixel ({}, {}) did not converge after {iterations} iterations (residual {residual_px:.3e} px)",
        pixel[0],
        pixel[1]
    )]
    UndistortNotConverged {
        /// The distorted pixel `[u, v]`.
        pixel: [f64; 2],
        /// Newton iterations performed.
        iterations: usize,
        /// Remaining re-distortion error in pixels at the best iterate.
        residual_px: f64,
    },
    /// A matrix argument is singular, non-finite or not of the required form.
    #[error("invalid matrix {what}: {reason}")]
    InvalidMatrix {
        /// Which matrix.
        what: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The stereo configuration is degenerate (zero baseline, ...).
    #[error("degenerate stereo rig: {0}")]
    DegenerateRig(String),
    /// Calibration: fewer views than the method needs (given, or left after dropping outlier views).
    #[error("calibration needs at least {needed} views, got {got}")]
    TooFewViews {
        /// Views needed.
        needed: usize,
        /// Views available.
        got: usize,
    },
    /// Calibration: a view has too few points to fit its board-to-image homography.
    #[error("view {view}: {got} points, at least {needed} are needed for a homography")]
    TooFewPoints {
        /// The view's name.
        view: String,
        /// Points needed.
        needed: usize,
        /// Points given (or left after dropping outlier corners).
        got: usize,
    },
    /// Calibration: a NaN or infinite coordinate in a view's points.
    #[error("view {view}: non-finite {what} at point {index}")]
    NonFinitePoint {
        /// The view's name.
        view: String,
        /// `"board point"` or `"image point"`.
        what: &'static str,
        /// 0-based index of the point in the view.
        index: usize,
    },
    /// Calibration: inconsistent input (lengths that differ, a board that is not planar, left and right views that do
    /// not pair up, an invalid option); the message names the view.
    #[error("calibration input: {0}")]
    CalibrationInput(String),
    /// Calibration: the data do not determine the parameters (e.g. every view nearly parallel to the image plane
    /// leaves the focal length unknown); the message names the parameter and the measured figure.
    #[error("calibration is ill-conditioned: {0}")]
    IllConditioned(String),
    /// Calibration: the least-squares solver or its covariance failed.
    #[error("calibration solver: {0}")]
    CalibrationSolver(String),
    /// Calibration: a step of the solver (named by `context`) refused or failed, for the geometric reason kept as
    /// its source.
    #[error("calibration solver: {context}: {source}")]
    Solver {
        /// Which step (`"mono refinement"`, `"covariance"`, `"outlier statistics"`, ...).
        context: String,
        /// The geometry crate's error.
        #[source]
        source: lusar_geometry::GeometryError,
    },
    /// A file could not be read.
    #[error("cannot read {}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: Cause,
    },
    /// A file is not valid YAML (or not the expected structure); the parser's error, kept as the source, holds the
    /// line and column.
    #[error("{path}: YAML error: {source}")]
    Yaml {
        /// The file (or the source name given for a string).
        path: PathBuf,
        /// The YAML parser's error.
        #[source]
        source: Cause,
    },
    /// A required key is missing from a calibration file.
    #[error("{path}: missing key {key}")]
    MissingKey {
        /// The file.
        path: PathBuf,
        /// The key (or the list of accepted alternatives).
        key: String,
    },
    /// A key is present but its value is unusable.
    #[error("{path}:{line}: bad value for key {key}: {reason}")]
    BadKey {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// 1-based line of the value (for an `!!opencv-matrix`, the line where its mapping starts, just after the
        /// key; 0 if unknown).
        line: u64,
        /// What is wrong.
        reason: String,
    },
    /// A key's value was read but the model built from it refused it (a camera matrix with a zero focal length, a
    /// matrix that is not a rotation, a rig with no baseline); the refusal is kept as the source.
    #[error("{path}:{line}: bad value for key {key}: {source}")]
    RefusedKey {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// 1-based line of the value (as for [`CameraError::BadKey`]; 0 if unknown).
        line: u64,
        /// Why the value was refused (a [`CameraError`] or a `lusar_geometry::GeometryError`).
        #[source]
        source: Cause,
    },
    // --- Calibration files and reports (crate::formats, crate::report) ---
    /// A file is not valid JSON (or not the expected structure); `line` and `column` are serde_json's (1-based).
    #[error("{path}:{line}:{column}: JSON error: {source}")]
    Json {
        /// The file (or the source name given for a string).
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The JSON parser's error.
        #[source]
        source: Cause,
    },
    /// A record of a file (a CSV or text line, a JSON view or point) is unusable.
    #[error("{path}:{line}: {what}: {reason}")]
    BadRecord {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 when the format gives none, as for a JSON value; `what` then says where).
        line: u64,
        /// Which record (`"view img03 point 12"`, `"column u"`, ...).
        what: String,
        /// What is wrong.
        reason: String,
    },
    /// A record of a file was read but the model built from it refused it (a camera matrix, a calibration's
    /// consistency, a board); the refusal is kept as the source.
    #[error("{path}:{line}: {what}: {source}")]
    RefusedRecord {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 when the format gives none, as for a JSON value; `what` then says where).
        line: u64,
        /// Which record (`"rig"`, `"left.camera_matrix"`, `"board"`, ...).
        what: String,
        /// Why it was refused (a [`CameraError`], a board's error, ...).
        #[source]
        source: Cause,
    },
    /// An output path's extension names no calibration format.
    #[error(
        "{}: the extension says the format: .json (lusar) or .yml/.yaml (OpenCV FileStorage)",
        .path.display()
    )]
    UnknownFormat {
        /// The path.
        path: PathBuf,
    },
    /// An output file exists and overwriting was not asked for.
    #[error("{path} exists (not overwritten)")]
    FileExists {
        /// The file.
        path: PathBuf,
    },
    /// A file could not be written (or a chart not drawn into it).
    #[error("cannot write {}: {source}", .path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The operating system's, encoder's or plotter's error.
        #[source]
        source: Cause,
    },
}

/// Another library's error kept as the cause of a [`CameraError`] (`lusar_io::Cause`: shared, compared by message).
pub use lusar_io::Cause;

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, CameraError>;
