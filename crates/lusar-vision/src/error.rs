//! The error type of `lusar-vision`: one enum for the whole crate.
//!
//! "No board in this image" is not an error: detectors return `Ok(None)` for it. Errors are for input that cannot be
//! used at all (an unreadable file, a zero-size image, an impossible board specification or configuration).

use std::path::PathBuf;

use lusar_geometry::GeometryError;
use thiserror::Error;

/// Everything that can go wrong in `lusar-vision`.
#[derive(Debug, Error)]
pub enum VisionError {
    /// The file could not be read (missing, permissions, ...).
    #[error("cannot read image file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file was read but is not an image this crate decodes (PNG, JPEG), or its data is corrupt.
    #[error("cannot decode image file {path}: {source}")]
    Decode {
        /// The file (empty for in-memory bytes).
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: image::ImageError,
    },
    /// The file's header claims a size over [`crate::decode::MAX_IMAGE_SIDE`] a side or
    /// [`crate::decode::MAX_IMAGE_PIXELS`] pixels: refused before any pixel buffer is allocated.
    #[error(
        "image file {path}: {width}x{height} pixels is larger than lusar decodes (at most {side} a side and {mpx} \
         megapixels)",
        path = .path.display(),
        side = crate::decode::MAX_IMAGE_SIDE,
        mpx = crate::decode::MAX_IMAGE_PIXELS / (1024 * 1024)
    )]
    TooLarge {
        /// The file (empty for in-memory bytes).
        path: PathBuf,
        /// Width the header claims.
        width: u64,
        /// Height the header claims.
        height: u64,
    },
    /// The image has no pixels.
    #[error("image size {width}x{height} is empty: both dimensions must be positive")]
    EmptyImage {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// A pixel buffer does not hold `width * height` bytes.
    #[error("pixel buffer holds {len} bytes, but {width}x{height} needs {expected}")]
    BufferSize {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// Bytes given.
        len: usize,
        /// Bytes needed.
        expected: usize,
    },
    /// The board specification is impossible (too few corners on an axis, too many corners, a bad square size):
    /// [`crate::BoardSpec::validate`]'s error.
    #[error(transparent)]
    Board(#[from] GeometryError),
    /// The strip specification is impossible (not two squares across, too few or too many along).
    #[error("invalid strip {squares_long}x{squares_short} squares: {reason}")]
    InvalidStrip {
        /// Squares along the strip.
        squares_long: u32,
        /// Squares across.
        squares_short: u32,
        /// What is required.
        reason: &'static str,
    },
    /// A configuration value is out of its valid range.
    #[error("invalid detector configuration: {field} = {value}: {reason}")]
    InvalidConfig {
        /// The field's name.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// A region of interest has no pixel inside the image.
    #[error(
        "region of interest {width}x{height} at ({x}, {y}) has no pixel inside the {image_width}x{image_height} image"
    )]
    EmptyRoi {
        /// First column of the region.
        x: u32,
        /// First row of the region.
        y: u32,
        /// Width of the region.
        width: u32,
        /// Height of the region.
        height: u32,
        /// Width of the image.
        image_width: u32,
        /// Height of the image.
        image_height: u32,
    },
    /// Writing a diagnostic image failed.
    #[error("cannot write image file {path}: {source}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// The encoder's (or the operating system's) error.
        #[source]
        source: image::ImageError,
    },
    /// A board's square size is not a positive length.
    #[error("square size {square} is not a positive length (mm)")]
    InvalidSquare {
        /// The square size given.
        square: f64,
    },
    /// One camera's images differ in size.
    #[error(
        "{}: {}x{} pixels, but {} is {}x{}: one camera's images have one size",
        .path.display(), .size.0, .size.1, .first.display(), .first_size.0, .first_size.1
    )]
    ImageSizeMismatch {
        /// The image that differs.
        path: PathBuf,
        /// Its size `(width, height)`.
        size: (u32, u32),
        /// The first image.
        first: PathBuf,
        /// The first image's size.
        first_size: (u32, u32),
    },
    /// Left and right image lists of different lengths.
    #[error("{left} left images but {right} right images: they pair up in order")]
    PairCount {
        /// Left images.
        left: usize,
        /// Right images.
        right: usize,
    },
}

/// `Result` with [`VisionError`].
pub type Result<T> = std::result::Result<T, VisionError>;
