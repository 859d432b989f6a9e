//! Options of mono and stereo calibration, mirroring the Caltech toolbox's `est_*` switches and OpenCV's
//! `CALIB_*` flags.

use lusar_geometry::lsq::SolverOptions;

use crate::error::{CameraError, Result};
use crate::intrinsics::CameraModel;

/// Default `k` of the corner outlier rule: a corner is an outlier when `|e| > k σ_r`. For Gaussian corner noise
/// `|e|²/σ²` is χ² with 2 degrees of freedom, so a good corner exceeds `5σ` with probability `exp(−25/2)` ≈ 4e-6:
/// fewer than one false alarm in a hundred calibrations of 2000 corners, while a corner 1 px off in 0.2 px noise is
/// caught.
pub const DEFAULT_CORNER_OUTLIER_K: f64 = 5.0;

/// Default `k` of the view outlier rule: a view is an outlier when its RMS exceeds the median view RMS by more than
/// `k` robust standard deviations (MAD × 1.4826) of the view RMS values. 5 as for corners: view RMS values of a
/// good calibration scatter by ~10 %, so only a view that fits far worse than the others is dropped.
pub const DEFAULT_VIEW_OUTLIER_K: f64 = 5.0;

/// Default bound on the focal lengths' relative standard deviation: above it the calibration is refused as
/// ill-conditioned. Well-posed calibrations have σ_f / f ≈ 0.1–0.5 % (OpenCV's sample: 0.1 %); 2 % means the focal
/// length is barely determined (views nearly parallel to the image plane), and every 3D result would inherit it.
pub const DEFAULT_MAX_FOCAL_RELATIVE_SD: f64 = 0.02;

/// Default number of outlier rounds (flag, drop, re-solve): two catch an outlier hidden by a worse one.
pub const DEFAULT_OUTLIER_ROUNDS: usize = 2;

/// The outlier rule and how often it is applied.
#[derive(Debug, Clone, PartialEq)]
pub struct OutlierOptions {
    /// Apply it at all. Default `true`.
    pub enabled: bool,
    /// `k` for corners; default [`DEFAULT_CORNER_OUTLIER_K`].
    pub corner_k: f64,
    /// `k` for views; default [`DEFAULT_VIEW_OUTLIER_K`].
    pub view_k: f64,
    /// Rounds of flag-drop-re-solve; default [`DEFAULT_OUTLIER_ROUNDS`]. Stops early when nothing is flagged.
    pub max_rounds: usize,
}

impl Default for OutlierOptions {
    fn default() -> Self {
        OutlierOptions {
            enabled: true,
            corner_k: DEFAULT_CORNER_OUTLIER_K,
            view_k: DEFAULT_VIEW_OUTLIER_K,
            max_rounds: DEFAULT_OUTLIER_ROUNDS,
        }
    }
}

impl OutlierOptions {
    /// No outlier rejection (OpenCV's behaviour).
    pub fn disabled() -> Self {
        OutlierOptions {
            enabled: false,
            ..Default::default()
        }
    }
}

/// Options of [`crate::calibration::calibrate_mono`].
#[derive(Debug, Clone, PartialEq)]
pub struct MonoOptions {
    /// Hold the skew at 0 (or at the guess). Default `true`, as the Caltech toolbox (`est_alpha = 0`) and OpenCV
    /// (which has no skew at all).
    pub fix_skew: bool,
    /// Hold `k3` fixed. Default `false` (OpenCV `flags = 0` estimates it; OpenCV's `CALIB_FIX_K3`).
    pub fix_k3: bool,
    /// Hold `p1, p2` fixed. Default `false` (OpenCV's `CALIB_ZERO_TANGENT_DIST`).
    pub fix_tangential: bool,
    /// Hold `fx / fy` at its initial value. Default `false` (OpenCV's `CALIB_FIX_ASPECT_RATIO`).
    pub fix_aspect_ratio: bool,
    /// Hold `(cx, cy)` fixed (at the image centre, or at the guess). Default `false` (`CALIB_FIX_PRINCIPAL_POINT`).
    pub fix_principal_point: bool,
    /// Hold individual distortion terms `[k1, k2, p1, p2, k3]` fixed at their initial value (0 without a guess, so
    /// this also zeroes them). Default all `false` (OpenCV's `CALIB_FIX_K1` ... ).
    pub fix_distortion: [bool; 5],
    /// Start from these intrinsics instead of the closed form (OpenCV's `CALIB_USE_INTRINSIC_GUESS`); its image size
    /// must match. Default `None`.
    pub intrinsic_guess: Option<CameraModel>,
    /// The outlier rule; default [`OutlierOptions::default`].
    pub outliers: OutlierOptions,
    /// Refuse the result when `σ_fx / fx` or `σ_fy / fy` exceeds this. Default [`DEFAULT_MAX_FOCAL_RELATIVE_SD`].
    pub max_focal_relative_sd: f64,
    /// The Levenberg-Marquardt stop rule and limits. Default: the project solver's defaults with
    /// `max_iterations = 100`.
    pub solver: SolverOptions,
}

/// Iteration limit of calibration solves: they converge in 5-20 iterations from the closed form; 100 leaves room
/// for a poor start without running on when something is wrong.
pub(crate) const DEFAULT_MAX_ITERATIONS: usize = 100;

/// The solver options used by default.
pub(crate) fn default_solver_options() -> SolverOptions {
    SolverOptions {
        max_iterations: DEFAULT_MAX_ITERATIONS,
        ..SolverOptions::default()
    }
}

impl Default for MonoOptions {
    fn default() -> Self {
        MonoOptions {
            fix_skew: true,
            fix_k3: false,
            fix_tangential: false,
            fix_aspect_ratio: false,
            fix_principal_point: false,
            fix_distortion: [false; 5],
            intrinsic_guess: None,
            outliers: OutlierOptions::default(),
            max_focal_relative_sd: DEFAULT_MAX_FOCAL_RELATIVE_SD,
            solver: default_solver_options(),
        }
    }
}

impl MonoOptions {
    /// The components of the intrinsics block held fixed (indices into `[fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]`).
    pub fn fixed_components(&self) -> Vec<usize> {
        let mut fixed = Vec::new();
        if self.fix_aspect_ratio {
            fixed.push(0);
        }
        if self.fix_principal_point {
            fixed.extend([2, 3]);
        }
        if self.fix_skew {
            fixed.push(4);
        }
        for (i, &f) in self.fix_distortion.iter().enumerate() {
            let f = f || (self.fix_tangential && (i == 2 || i == 3)) || (self.fix_k3 && i == 4);
            if f {
                fixed.push(5 + i);
            }
        }
        fixed
    }

    /// Checks the numeric options.
    pub fn validate(&self) -> Result<()> {
        let o = &self.outliers;
        if o.enabled
            && !(o.corner_k > 0.0
                && o.view_k > 0.0
                && o.corner_k.is_finite()
                && o.view_k.is_finite())
        {
            return Err(CameraError::CalibrationInput(format!(
                "outlier thresholds must be positive, got corner_k = {}, view_k = {}",
                o.corner_k, o.view_k
            )));
        }
        if !(self.max_focal_relative_sd > 0.0) {
            return Err(CameraError::CalibrationInput(format!(
                "max_focal_relative_sd must be positive, got {}",
                self.max_focal_relative_sd
            )));
        }
        Ok(())
    }
}

/// Options of [`crate::calibration::calibrate_stereo`].
#[derive(Debug, Clone, PartialEq)]
pub struct StereoOptions {
    /// Hold both cameras' intrinsics at their mono calibrations (OpenCV's `CALIB_FIX_INTRINSIC`): only
    /// `right_from_left` and the left board poses are refined. Default `false` (all free).
    pub fix_intrinsics: bool,
    /// The Levenberg-Marquardt stop rule and limits; default as [`MonoOptions::solver`].
    pub solver: SolverOptions,
}

impl Default for StereoOptions {
    fn default() -> Self {
        StereoOptions {
            fix_intrinsics: false,
            solver: default_solver_options(),
        }
    }
}
