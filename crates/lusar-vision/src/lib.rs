//! # lusar-vision
//!
//! Checkerboard detection for lusar: saddle candidates, grid assembly by ids (full and partial boards), sub-pixel
//! saddle refinement with a window tied to the local square size, and diagnostics.
//!
//! ## Conventions
//! - **Pixels:** `(0, 0)` is the centre of the top-left pixel, x to the right, y down (OpenCV's convention).
//! - **Corner ids:** `r * cols + c` for inner corner `(c, r)` of a `cols x rows` board; orientation fixed by the
//!   board's chirality and the colour of its first square ([`board`]). For OpenCV's 9x6 board the order is OpenCV's.
//! - **Never a wrong id:** a corner that cannot be identified is dropped; an ambiguous partial view gives nothing.
//! - **Errors:** unusable input gives a [`VisionError`]; "no board" is `Ok(None)`. No input panics.
//!
//! ## Method (details in each module)
//! 1. [`saddle`]: binomial smoothing, Hessian saddle response `R = Bxy² - Bxx Byy`, 3x3 maxima, a direction-free
//!    pre-check and a ring test along the Hessian's asymptotes (the two edge directions). Run first on the image at
//!    half resolution, then at full resolution if needed (small squares).
//! 2. [`grid`]: mutual links along edge directions (one-edge test between corners), breadth-first growing by
//!    integer ids with fixed chirality, prediction of missing corners, geometric checks (second differences, local
//!    affine fit). These use only local square-size estimates, so two-row strip markers can reuse them (seeds with
//!    three links are accepted when no interior corner exists).
//! 3. [`refine`]: sub-pixel refinement on the full-resolution image with a half window of `0.4 x` the local
//!    square size, clamped to 2-8 px (gradient orthogonality by default; a quadratic saddle fit is the alternative).
//! 4. [`identify`]: colour of the first square, evidence about each side (board edge, continuing, unknown), and all
//!    placements on the board consistent with both: one gives ids, none or several give nothing.
//!
//! ## Measured (see the tests and `bench/vision/run.sh`)
//! On OpenCV's 26 stereo images every corner is found with OpenCV 4.10's id, within 0.07 px median / 0.4 px worst
//! of its `findChessboardCorners + cornerSubPix(5x5)`; homography residuals after undistortion with OpenCV's
//! calibration are 0.19 px for ours against 0.21 px for OpenCV's corners. On rendered boards (20 px squares,
//! 2 grey levels of noise) the RMS error is about 0.03 px.
//!
//! ## Modules
//! [`image`] (grey image, loading), [`board`] (board spec, ids), [`saddle`] (candidates), [`grid`] (links, growing by
//! ids), [`refine`] (sub-pixel), [`identify`] (board ids, ambiguity), [`detector`] (trait, pipeline, config),
//! [`draw`] (diagnostic images), [`calibration_views`] (detections to calibration views, size and pairing checks), [`strip`] (two-square-wide strip markers with their border vertices).
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod blob;
pub mod board;
pub mod calibration_views;
pub mod decode;
pub mod detector;
pub mod draw;
pub mod error;
pub mod grid;
pub mod identify;
pub mod image;
pub mod pixel_aspect;
pub mod refine;
pub mod saddle;
mod scratch;
pub mod strip;

pub use blob::{Blob, BlobConfig, detect_blobs};
pub use board::{BoardSpec, SquareColour};
pub use detector::{
    BoardDetection, BoardDetector, CheckerboardDetector, Corner, DetectorConfig, detect_board,
    find_grid,
};
pub use error::{Result, VisionError};
pub use image::{GreyImage, Roi};
pub use pixel_aspect::{AspectDetector, pixel_aspect_for};
pub use refine::RefineMethod;
pub use strip::{
    StripConfig, StripDetection, StripPoint, StripSpec, detect_strip, detect_strip_in,
};
