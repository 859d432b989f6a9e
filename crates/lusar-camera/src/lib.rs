//! # lusar-camera
//!
//! The camera model of lusar: a pinhole camera with skew and 5-term Brown-Conrady distortion (the Caltech toolbox's
//! and OpenCV's default model), projection with analytic Jacobians, iterative undistortion, undistortion and
//! rectification maps, stereo rigs (epipolar geometry, Bouguet rectification) and OpenCV FileStorage YAML reading.
//! Mono and stereo calibration from planar boards, with covariance and projection uncertainty: [`calibration`].
//!
//! ## Mathematics
//! A point `p = (X, Y, Z)` in the camera frame maps to the pixel `(u, v)` by
//!
//! ```text
//! x = X / Z,  y = Y / Z,  r² = x² + y²
//! radial = 1 + k1 r² + k2 r⁴ + k3 r⁶
//! xd = x · radial + 2 p1 x y + p2 (r² + 2 x²)
//! yd = y · radial + p1 (r² + 2 y²) + 2 p2 x y
//! u  = fx · xd + skew · yd + cx
//! v  = fy · yd + cy
//! ```
//!
//! ## Conventions
//! - **Units:** millimetres and radians; pixels for image coordinates and for `fx, fy, cx, cy, skew`.
//! - **Pixels:** `(0, 0)` is the centre of the top-left pixel, x to the right, y down (OpenCV's convention). The camera
//!   looks along +z; points with `Z <= 0` are not projected.
//! - **Parameters:** the ten intrinsics are ordered as Bouguet / OpenCV, `[fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]`
//!   ([`IntrinsicParams`]); every Jacobian with respect to the intrinsics uses this order.
//! - **Skew:** `skew` is `K[0][1]` in pixels (OpenCV's camera matrix). Bouguet's `alpha_c` is `skew / fx`
//!   ([`CameraModel::alpha_c`]).
//! - **Transforms** are named `a_from_b`; poses for projection are `[rvec, tvec]` of `camera_from_world`
//!   (`lusar_geometry::transform`). Stereo rigs hold `right_from_left` (OpenCV's `R, T`: `x_right = R x_left + T`).
//! - **Errors:** bad input gives a [`CameraError`], never a panic or a silently wrong value.
//!
//! ## Modules
//! [`intrinsics`] (the model and its parameters), [`distortion`], [`projection`] (with Jacobians), [`undistort`]
//! (Newton inversion and maps), [`posed`] (the `View` for triangulation), [`stereo`], [`rectify`] (with [`valid_region`]: the valid pixels' outline, the distortion fold), [`formats`]
//! (calibration records and their files: JSON, OpenCV and ROS YAML, point files; [`opencv_yaml`] is kept as a path),
//! [`report`] (a calibration's residuals, coverage and uncertainty as report data; their PNG charts with the cargo
//! feature `report`, off by default), [`calibration`] (mono and stereo calibration with parameter uncertainty).
//!
//! ## Features
//! - `report`: `report::write_report`, the PNG charts (pulls in `lusar-plot` and `plotters`). Off by default; the
//!   `lusar` CLI turns it on.
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod calibration;
pub mod distortion;
pub mod error;
pub mod formats;
pub mod intrinsics;
pub mod posed;
pub mod projection;
pub mod rectify;
pub mod report;
pub mod stereo;
pub mod undistort;
pub mod valid_region;

pub use calibration::{
    CalibrationView, MonoCalibration, MonoOptions, StereoCalibration, StereoOptions,
    calibrate_mono, calibrate_stereo, refine_stereo,
};
pub use distortion::Distortion;
pub use error::{CameraError, Cause, Result};
/// OpenCV FileStorage YAML reading (moved into [`formats`]; this path is kept).
pub use formats::opencv_yaml;
pub use formats::{
    BoardSpec, CalibratedCamera, CalibratedRig, PointView, PointViews, RosCameraInfo, ViewPoint,
};
pub use intrinsics::{CameraModel, INTRINSIC_NAMES, IntrinsicParams, NUM_INTRINSICS};
pub use posed::PosedCamera;
pub use projection::{CameraProjection, Matrix2x10, WorldProjection};
pub use rectify::{Rectification, RectifyScaling};
pub use stereo::{Side, StereoRig};
pub use undistort::{PixelMap, UNDISTORT_TOLERANCE_PX};
pub use valid_region::{PIXEL_ROI_ROUNDING_PX, PixelRect};
