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
//! ## Modules
//! [`image`] (grey image, loading), [`board`] (board spec, ids), [`saddle`] (candidates), [`grid`] (links, growing by
//! ids), [`refine`] (sub-pixel), [`identify`] (board ids, ambiguity), [`detector`] (trait, pipeline, config),
//! [`draw`] (diagnostic images).
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod board;
pub mod detector;
pub mod draw;
pub mod error;
pub mod grid;
pub mod identify;
pub mod image;
pub mod refine;
pub mod saddle;

pub use board::{BoardSpec, SquareColour};
pub use detector::{
    BoardDetection, BoardDetector, CheckerboardDetector, Corner, DetectorConfig, detect_board,
    find_grid,
};
pub use error::{Result, VisionError};
pub use image::GreyImage;
pub use refine::RefineMethod;
