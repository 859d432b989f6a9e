//! The error type of `lusar-ultrasound`: one enum for the whole crate.
//!
//! Every variant that comes from a file names the file, and where it applies the header line (1-based) and the frame
//! (0-based, as in PLUS's `Seq_FrameNNNN_` prefix), so that `to_string()` is a complete one-line message.

use std::fmt;
use std::path::{Path, PathBuf};

use lusar_geometry::GeometryError;
use thiserror::Error;

/// Where in a file something was found: the file, and the line when it is known (1-based).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file (or a label such as `<memory>` for data that did not come from a file).
    pub path: PathBuf,
    /// The 1-based line, when the problem is on one line of a text header or XML document.
    pub line: Option<usize>,
}

impl Location {
    /// A location naming only the file.
    pub fn file(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
            line: None,
        }
    }

    /// A location naming a line of the file.
    pub fn line(path: &Path, line: usize) -> Self {
        Self {
            path: path.to_path_buf(),
            line: Some(line),
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{line}", self.path.display()),
            None => write!(f, "{}", self.path.display()),
        }
    }
}

/// Everything that can go wrong in `lusar-ultrasound`.
#[derive(Debug, Error)]
pub enum UltrasoundError {
    /// The operating system refused a read or write.
    #[error("{path}: {source}", path = .path.display())]
    Io {
        /// The file being read or written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A header line (MetaImage, NRRD) that cannot be parsed, or whose value is invalid.
    #[error("{at}: {message}")]
    Header {
        /// File and line.
        at: Location,
        /// What is wrong with the line.
        message: String,
    },
    /// The header ended (or the file ended) before a field the format requires.
    #[error("{at}: missing header field `{field}`")]
    MissingField {
        /// The file.
        at: Location,
        /// The field that is required.
        field: String,
    },
    /// A valid file that uses a feature this crate does not read (3-D frames, float pixels, bzip2, ...).
    #[error("{at}: unsupported: {what}")]
    Unsupported {
        /// File (and line, when one line says it).
        at: Location,
        /// What is not supported.
        what: String,
    },
    /// The header declares more pixel data than the reader accepts.
    #[error(
        "{at}: the header declares {bytes} bytes of pixel data, more than the limit of {limit} bytes"
    )]
    TooLarge {
        /// The file.
        at: Location,
        /// Declared size (saturating at `u64::MAX` when the dimensions overflow).
        bytes: u64,
        /// The limit in force ([`crate::sequence::MAX_PIXEL_DATA_BYTES`] unless the caller set another).
        limit: u64,
    },
    /// The file ends before the data its header announces.
    #[error("{at}: truncated: {what} needs {expected} bytes, the file has {available}")]
    Truncated {
        /// The file.
        at: Location,
        /// What was being read.
        what: String,
        /// Bytes needed.
        expected: u64,
        /// Bytes present.
        available: u64,
    },
    /// The pixel data does not have the size the header's dimensions give.
    #[error(
        "{at}: pixel data disagrees with the header (DimSize/sizes give {expected} bytes): {found}"
    )]
    DataSizeMismatch {
        /// The file.
        at: Location,
        /// Bytes the dimensions and pixel type give.
        expected: u64,
        /// What was found instead.
        found: String,
    },
    /// A zlib or gzip stream that cannot be decompressed.
    #[error("{at}: corrupt compressed pixel data: {stream} stream: {source}")]
    Corrupt {
        /// The file.
        at: Location,
        /// The stream's encoding (`"zlib"`, `"gzip"`).
        stream: &'static str,
        /// The decoder's complaint.
        #[source]
        source: std::io::Error,
    },
    /// Compressing the pixel data of a sequence being written failed.
    #[error("{stream} compression of the pixel data failed: {source}")]
    Compression {
        /// The stream's encoding (`"zlib"`, `"gzip"`).
        stream: &'static str,
        /// The encoder's error.
        #[source]
        source: std::io::Error,
    },
    /// A per-frame field (`Seq_FrameNNNN_<Name>`) that cannot be parsed or is inconsistent with the header.
    #[error("{at}: frame {frame}: field `{field}`: {message}")]
    FrameField {
        /// File and line.
        at: Location,
        /// 0-based frame index.
        frame: usize,
        /// The field name without the `Seq_FrameNNNN_` prefix.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A frame lacks a field that the other frames have (or that the caller asked for).
    #[error("{at}: frame {frame}: missing field `{field}`{}", witness_text(*.witness))]
    MissingFrameField {
        /// The file.
        at: Location,
        /// 0-based frame index.
        frame: usize,
        /// The missing field name, without the `Seq_FrameNNNN_` prefix.
        field: String,
        /// A frame that has the field, when the check was for consistency between frames.
        witness: Option<usize>,
    },
    /// A frame's transform cannot be used as a rigid transform (status not OK, or missing); a matrix that is not
    /// rigid is [`UltrasoundError::TransformNotRigid`].
    #[error("{at}: frame {frame}: transform `{name}`: {message}")]
    Transform {
        /// The file the sequence came from.
        at: Location,
        /// 0-based frame index.
        frame: usize,
        /// The PLUS transform name (`ProbeToTracker`).
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A frame's transform whose matrix is not a rigid transform.
    #[error("{at}: frame {frame}: transform `{name}`: not a rigid transform: {source}")]
    TransformNotRigid {
        /// The file the sequence came from.
        at: Location,
        /// 0-based frame index.
        frame: usize,
        /// The PLUS transform name (`ProbeToTracker`).
        name: String,
        /// Why the matrix is refused.
        #[source]
        source: GeometryError,
    },
    /// The target of a write exists and the caller did not ask to overwrite it.
    #[error("{path}: exists; refusing to overwrite (set `overwrite: true` to replace it)", path = .path.display())]
    Exists {
        /// The file that exists.
        path: PathBuf,
    },
    /// A sequence built in memory that cannot be written or extended (bad field names, frame size, ...).
    #[error("invalid sequence: {0}")]
    InvalidSequence(String),
    /// An XML document that is not well-formed, or an element or attribute of a PLUS config that is invalid.
    #[error("{at}: {message}{}", cause_text(.source))]
    Config {
        /// File and line.
        at: Location,
        /// What is wrong.
        message: String,
        /// The error behind it, when there is one: the XML parser's ([`roxmltree::Error`]) for a document that is
        /// not well-formed, a [`GeometryError`] for a transform that is not rigid.
        #[source]
        source: Option<Box<dyn std::error::Error + Send + Sync + 'static>>,
    },
    /// An N-wire pattern that breaks PLUS's N-wire rules.
    #[error("{at}: phantom pattern {pattern}: {message}")]
    InvalidPhantom {
        /// File and line of the `Pattern` element.
        at: Location,
        /// 0-based index of the pattern in the phantom definition.
        pattern: usize,
        /// Which rule is broken, with the measured value and the tolerance.
        message: String,
    },
    /// A wire-segmentation parameter that is missing (PLUS has no usable value for it) or out of range.
    #[error("segmentation parameter `{name}`: {message}")]
    SegmentationParameter {
        /// PLUS's attribute name (`ApproximateSpacingMmPerPixel`).
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A phantom definition the wire segmentation cannot use (no patterns, degenerate geometry).
    #[error("phantom definition unusable for wire segmentation: {0}")]
    SegmentationPhantom(String),
    /// A point-target segmentation or reconstruction input that cannot be used: a setting out of range, a
    /// covariance that is not one, poses that do not match the frames.
    #[error("point target: {0}")]
    PointTarget(String),
    /// An image buffer that does not match the size it is said to have.
    #[error("image {width}x{height}: {message}")]
    ImageBuffer {
        /// Stated width (pixels).
        width: usize,
        /// Stated height (pixels).
        height: usize,
        /// What is wrong.
        message: String,
    },
    /// A geometric conversion failed (a matrix that is not a rigid transform, ...).
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// The ultrasound calibration cannot be computed from its input (too few points, degenerate geometry, ...).
    #[error("ultrasound calibration: {0}")]
    Calibration(String),
    /// One group of a reproducibility study (a calibration from a subset of the frames) cannot be computed.
    #[error("ultrasound calibration: group {group} of {groups}: {source}")]
    CalibrationGroup {
        /// 0-based index of the group.
        group: usize,
        /// Number of groups.
        groups: usize,
        /// Why the group's calibration failed: always an [`UltrasoundError`] (boxed as a trait object so that
        /// `source()` is that error itself, which `downcast_ref::<UltrasoundError>()` recovers).
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    /// A record file (the ultrasound calibration) is not valid JSON, or does not have the record's structure; the
    /// cause is serde_json's message with its line and column.
    #[error("{path}: not a readable {what} file", path = .path.display())]
    Json {
        /// The file (or the source name given for a string).
        path: PathBuf,
        /// Which record (`"ultrasound calibration"`).
        what: &'static str,
        /// The parser's error.
        #[source]
        source: serde_json::Error,
    },
    /// A record is unsupported or inconsistent: another format or version, a matrix that is not rigid, a covariance
    /// that is not symmetric, counts that disagree, a non-finite value, ...
    #[error("{path}: {message}", path = .path.display())]
    Record {
        /// The file (or the source name given for a string).
        path: PathBuf,
        /// What is wrong (names the field).
        message: String,
        /// The geometric refusal behind it, when there is one (a matrix that is not a rotation).
        #[source]
        source: Option<GeometryError>,
    },
    /// Tracking results that cannot be merged into a sequence (counts that differ, a transform that is not rigid).
    #[error("{message}")]
    Merge {
        /// What is wrong (names the frame).
        message: String,
        /// The geometric refusal behind it, when there is one.
        #[source]
        source: Option<GeometryError>,
    },
}

/// `": <cause>"` when there is a cause, so that the one-line message still ends with the cause's text.
fn cause_text(source: &Option<impl fmt::Display>) -> String {
    match source {
        Some(cause) => format!(": {cause}"),
        None => String::new(),
    }
}

fn witness_text(witness: Option<usize>) -> String {
    match witness {
        Some(w) => format!(" (frame {w} has it)"),
        None => String::new(),
    }
}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, UltrasoundError>;

/// Wraps an I/O error with the file it came from.
pub(crate) fn io_error(path: &Path, source: std::io::Error) -> UltrasoundError {
    UltrasoundError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A write refused by `lusar_io` as this crate's error.
pub(crate) fn write_error(e: lusar_io::WriteError) -> UltrasoundError {
    match e {
        lusar_io::WriteError::Exists { path } => UltrasoundError::Exists { path },
        lusar_io::WriteError::Io { path, source } => io_error(&path, source),
        lusar_io::WriteError::NotAFile { path } => io_error(
            &path,
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path"),
        ),
    }
}

/// A record (ultrasound calibration, point reconstruction) refused by its checks, naming the source.
pub(crate) fn record_error(source: &Path, message: String) -> UltrasoundError {
    UltrasoundError::Record {
        path: source.to_path_buf(),
        message,
        source: None,
    }
}

/// A failure of a record file itself ([`lusar_io::record::Record::file_error`]) as this crate's error: the text is
/// not JSON or not the record's structure, the header is of another kind or version, or the file could not be
/// read or written.
pub(crate) fn record_file_error(
    source: &Path,
    what: &'static str,
    e: lusar_io::record::RecordError,
) -> UltrasoundError {
    use lusar_io::record::RecordError;
    match e {
        RecordError::Json(e) => UltrasoundError::Json {
            path: source.to_path_buf(),
            what,
            source: e,
        },
        RecordError::Header(h) => record_error(source, h.to_string()),
        RecordError::Read(e) => io_error(source, e),
        RecordError::Write(e) => write_error(e),
    }
}
