//! Camera and stereo calibration from views of a planar board, with honest uncertainty.
//!
//! # Input
//! Per view ([`CalibrationView`]): a name, the board points `bᵢ` (board frame, `z = 0`, in board units: mm or
//! squares) and the matching image points `qᵢ` (pixels), with point ids; the image size. Checks: [`input`].
//!
//! # Mono calibration ([`calibrate_mono`])
//! **State vector.** `x = [θ, ξ₁, …, ξ_V]` with the intrinsics `θ = [fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]` (one
//! global block) and per view `ξᵥ = [rvec, tvec]` of `camera_from_board` (eliminated by the Schur complement).
//!
//! **Residuals.** One 2-vector per corner in use, in pixels, unweighted:
//!
//! ```text
//! eᵥᵢ = π(θ, T(ξᵥ) bᵥᵢ) − qᵥᵢ          cost F = ½ Σ |eᵥᵢ|²
//! ```
//!
//! (`π` the projection of [`crate::projection`]; Jacobians in [`residuals`]).
//!
//! **What is optimised.** All of `θ` except the components held fixed by [`MonoOptions`] (skew by default, as the
//! Caltech toolbox and OpenCV; optionally k3, p1 p2, any distortion term, the principal point, the aspect ratio
//! `fx/fy`), and every pose. Solved by `lusar_geometry::lsq` (Levenberg-Marquardt, Schur complement over the poses)
//! from the closed form of [`zhang`] (Zhang's `B` matrix on normalised DLT homographies, falling back to OpenCV's
//! centred principal point), or from an intrinsic guess. The stop rule and iterations are in
//! [`MonoCalibration::summary`].
//!
//! **Covariance.** At the solution, with `J` the Jacobian of all residuals wrt the free parameters (m = 2N rows, n
//! columns):
//!
//! ```text
//! Σ = σ̂² (JᵀJ)⁻¹,     σ̂² = Σ|e|² / (m − n)
//! ```
//!
//! (OpenCV's `stdDeviationsIntrinsics` and mrcal's observed-noise formula). Only the `θ` block (10x10) and the
//! per-view 6x6 pose blocks are reported, plus the joint `θ, ξ` matrix for [`uncertainty`]; they are marginal
//! covariances (the other parameters' uncertainty is integrated over). Fixed parameters have zero rows.
//!
//! **RMS.** As OpenCV's `calibrateCamera`: `sqrt(Σ|e|² / N)` over the N corners in use (not per coordinate).
//!
//! **Outliers.** After each solve the rule of [`outliers`] flags corners with `|e| > k_c σ_r` (`σ_r` = 1.4826 ·
//! MAD of all residual components) and views whose RMS exceeds the median view RMS by `k_v` MADs; they are dropped
//! and the problem re-solved (up to [`OutlierOptions::max_rounds`]), and each drop is recorded ([`Dropped`]).
//!
//! **Conditioning.** The calibration is refused ([`crate::CameraError::IllConditioned`]) when the closed form
//! cannot determine the focal length, when `JᵀJ` is singular, or when `σ_f / f` exceeds
//! [`MonoOptions::max_focal_relative_sd`] (views nearly parallel to the image plane).
//!
//! # Stereo calibration ([`calibrate_stereo`], [`refine_stereo`])
//! **State vector.** `x = [θ_l, θ_r, η, ξ₁, …, ξ_V]` with `η = [rvec, tvec]` of `right_from_left` (OpenCV's R, T)
//! and `ξᵥ` the *left* camera's `camera_from_board` (eliminated).
//!
//! **Residuals.** For each view used by both mono calibrations, the left corners `π(θ_l, T(ξᵥ) b) − q_l` and the
//! right corners `π(θ_r, T(η) T(ξᵥ) b) − q_r`, each camera's corners as its mono calibration kept them.
//!
//! **Initialisation.** `θ` from the mono calibrations; `η` the mean ([`lusar_geometry::average::mean_pose`]) of the
//! per-view relative poses `T_r,v T_l,v⁻¹` after leaving out those more than
//! `RELATIVE_POSE_OUTLIER_K` (3) MADs from the first mean; `ξᵥ` the left mono poses.
//!
//! **What is optimised.** Everything, or with [`StereoOptions::fix_intrinsics`] only `η` and the `ξᵥ` (OpenCV's
//! `CALIB_FIX_INTRINSIC`). Each camera's fixed components stay fixed.
//!
//! **Covariance** as for mono, over `[θ_l, θ_r, η]` (26x26, poses marginalised); σ of R (the rotation vector) and T
//! are its last six diagonal entries. **RMS** as OpenCV's `stereoCalibrate`: `sqrt(Σ|e|² / (N_l + N_r))` over both
//! cameras' corners. Epipolar distances ([`crate::StereoRig::epipolar_distance`]) of the corners used in both
//! images are summarised in [`EpipolarStats`].
//!
//! # Projection uncertainty
//! [`projection_uncertainty`] and [`projection_uncertainty_grid`]: see [`uncertainty`].
//!
//! # References
//! Z. Zhang, "A flexible new technique for camera calibration", IEEE PAMI 22(11), 2000; J.-Y. Bouguet, Camera
//! Calibration Toolbox for Matlab; OpenCV `calib3d` (`calibrateCamera`, `stereoCalibrate`, `initCameraMatrix2D`);
//! mrcal's formulation and uncertainty documents (D. Kogan), whose layout this documentation follows.

pub mod export;
pub mod homography;
pub mod input;
pub mod mono;
pub mod options;
pub mod outliers;
pub mod residuals;
pub mod stereo;
pub mod uncertainty;
pub mod zhang;

pub use export::{UncertaintyMapSpec, views_from_points};
pub use input::{
    CalibrationView, MIN_POINTS_PER_VIEW, MIN_VIEWS, check_points_inside, check_stereo_pairing,
    validate_views,
};
pub use mono::{MonoCalibration, MonoView, calibrate_mono};
pub use options::{MonoOptions, OutlierOptions, StereoOptions};
pub use outliers::{DropReason, Dropped};
pub use residuals::{BoardCornerResidual, IntrinsicsMap, RightCornerResidual};
pub use stereo::{EpipolarStats, StereoCalibration, StereoView, calibrate_stereo, refine_stereo};
pub use uncertainty::{
    ProjectionUncertainty, UncertaintyGrid, UncertaintyMode, projection_uncertainty,
    projection_uncertainty_grid,
};
pub use zhang::InitMethod;
