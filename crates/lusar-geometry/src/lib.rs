//! # lusar-geometry
//!
//! The mathematics under every other lusar crate: rigid transforms, corresponding-point registration, triangulation,
//! a sparse Levenberg-Marquardt solver and the paper's statistics; and the checkerboard specification shared by
//! detection and calibration ([`board`]).
//!
//! ## Conventions
//! - Transforms are named `a_from_b` (`camera_from_probe` maps probe coordinates to camera coordinates) and are
//!   nalgebra `Isometry3<f64>`; see [`transform`].
//! - Units: millimetres and radians. Degrees appear only at the edges, with `_deg` in the name.
//! - Pose parameters are `[rvec, tvec]` (OpenCV order); rotation vectors follow [`rotation`].
//! - Pixels: (0, 0) is the centre of the top-left pixel; x right, y down.
//! - No function panics on bad input: it returns a [`GeometryError`].
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod average;
pub mod board;
pub mod error;
pub mod lsq;
pub mod registration;
pub mod rotation;
pub mod stats;
pub mod transform;
pub mod triangulation;
pub mod view;

pub use error::{GeometryError, Result};
