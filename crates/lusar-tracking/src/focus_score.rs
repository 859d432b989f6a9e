//! Scoring every pre-calibrated focus setting of a [`CalibrationLibrary`] on one frame, from the probe's marker
//! alone: how well the rigid marker model explains both images under each calibration.
//!
//! ## Mathematics
//! Every setting sees the same observations (see "Observations"). Under setting `s`, `x̂_s` is the rigid
//! stereo-reprojection pose ([`crate::stereo_reprojection`], plain least squares) with `m` scalar residuals `r`
//! (pixels). The corner errors are modelled as independent noise of σ px per axis plus, per image, an offset shared
//! by all its corners of σ_b px per axis ([`FocusConfig::shared_offset_sigma_px`]): the lab's renders show exactly
//! this structure (`docs/tracking.md`: the inner saddles of a frame share a mean offset of 0.055 px per axis), and a
//! small error of a calibration's relative principal points has the same effect.
//!
//! ```text
//! score      ℓ_s     = −½ T_fit,   T_fit = Σ |r|² / σ²           (σ = FocusConfig::corner_sigma_px)
//! scale      λ̂       = −g_λ / S_λ,  g_λ = Σ j_λᵀ r,  S_λ = H_λλ − H_λpᵀ H_pp⁻¹ H_λp
//!            var λ̂   = σ̂² / S_λ + σ_b² Σ_k |Σ_{i∈k} b_i|² / S_λ² + σ_s²,   b_i = j_λ,i − J_p,i H_pp⁻¹ H_pλ
//!            T_scale = λ̂² / var λ̂                                   ~ χ²(1)
//! epipolar   d̄       = mean signed epipolar distance of the n stereo pairs
//!            T_epi   = d̄² / (2σ̂²/n + 2σ_b²)                          ~ χ²(1)
//! σ̂²        = (Σ |r|² − g_λ² / S_λ) / (m − 7)                        (the frame's own noise, scale removed)
//! ```
//!
//! - **Scale.** `λ` is the log-scale of the marker model (`b → e^λ b` about the probe origin), so `e^λ̂ · 3.175 mm`
//!   is the square size the two images imply under `s` (the "triangulated square size"); `j_λ = ∂π/∂p · R_cam ·
//!   R(x̂) b` is its Jacobian column and `H` the Gauss-Newton matrix of `[pose, λ]` at `(x̂_s, 0)`. `λ̂` is one
//!   Gauss-Newton step from the rigid fit (where the pose gradient vanishes), `T_scale` Rao's score test of `λ = 0`.
//!   It is the direction a refocus shows in: the two channels' relative offset changes (a disparity change), which
//!   moves the depth the stereo pair implies against the size the marker's image implies. A pure focal-length
//!   change (a zoom) is invisible to it, and harmless: it rescales depth and size alike. The variance's first term
//!   is the noise (σ estimated from the frame's residuals, so the test does not depend on the configured σ), the
//!   second the shared offsets: an offset `o_k` of image `k` moves `λ̂` by `Σ_{i∈k} b_iᵀ o_k / S_λ`, the third
//!   the model's own scale uncertainty `σ_s²` ([`FocusConfig::model_scale_sd`]: a marker printed 0.2 % large, or
//!   a rig calibrated on a board printed 0.2 % small, is a true `λ` of that size).
//! - **Epipolar.** The signed distance of each right pixel to the epipolar line of its left pixel (and back,
//!   averaged; pixels of the undistorted images, `StereoRig::fundamental`): a vertical misalignment of the channels
//!   shifts them all alike, noise averages out (`2σ̂²/n`), a shared offset does not (`2σ_b²`: one offset per image,
//!   across the lines).
//! - **Fit.** `T_fit` (with its p-value under `χ²(m − 6)`, reported) is the log-likelihood under independent noise:
//!   the score that ranks the settings (equal σ for all settings, so the ranking does not depend on it). It is not
//!   part of the stale test: on the lab's renders it rejected correct calibrations in 1-8 % of frames at α = 10⁻³
//!   (`T_fit/dof` up to 2.2: the corner errors are not independent), see `docs/tracking.md`.
//! - **Calibration covariance** ([`FocusConfig::use_calibration_covariance`], off by default): the files' covariance
//!   blocks (each camera's 10x10, `right_from_left`'s 6x6) propagated to `λ̂` (`dλ̂/dθ = −Σ b_iᵀ J_θ,i / S_λ`). The
//!   files do not store the cross-covariances between the blocks, and the two cameras' principal points are
//!   strongly correlated in a stereo calibration (their difference is far better known than each), so the blocks
//!   overstate the disparity's uncertainty: on the lab it made the scale test blind (stale frames' `T_scale` ≤ 1.6).
//!
//! Setting `s` **fits** when `p_s = min(1, 2 min(p_scale, p_epi)) ≥ α` (Bonferroni over the two tests,
//! [`FocusConfig::false_alarm_rate`]): under the model a correct calibration is rejected in at most a fraction α of
//! frames. `χ²(1)` is the large-sample law of both statistics (σ̂ is estimated from `m − 7` ≥ 60 residuals on a
//! tracked marker, so the Student correction is under 2 % of the statistic).
//!
//! ## Observations
//! A stereo pair farther than [`FocusConfig::max_epipolar_px`] from its epipolar line under *every* setting is
//! dropped (a wrong id or a broken corner is off by squares, tens of pixels; a focus change by a pixel or two). All
//! settings are fitted; observations farther than `max(1 px, 6σ)` (the pose estimator's outlier rule) from their
//! reprojection under the best-fitting setting are dropped from every setting and all are refitted once.

use lusar_camera::StereoRig;
use lusar_geometry::lsq::Loss;
use lusar_geometry::transform::{
    isometry_from_params, params_from_isometry, transform_point_with_jacobians,
};
use lusar_models::marker::ProbeMarker;
use nalgebra::{Isometry3, Matrix2x6, SMatrix, SVector, Vector2, Vector6};

use crate::calibration_library::{CalibrationLibrary, CalibrationSetting};
use crate::chi_square::chi_square_p_value;
use crate::error::{Result, TrackingError};
use crate::observation::{MarkerObservations, Side};
use crate::pose::{
    DEFAULT_CORNER_SIGMA_PX, DEFAULT_MAX_EPIPOLAR_PX, MIN_POINT_SPREAD_MM, NotTracked,
    line_spread_mm,
};
use crate::stereo_reprojection::{
    OUTLIER_PX, OUTLIER_SIGMAS, Ray, cholesky_inverse6, rays_for, solve_lm, start_pose,
};
use crate::triangulate_register::MIN_STEREO_POINTS;

/// Default false-alarm rate α of the per-frame stale test: a correct calibration is called stale in at most one frame
/// in a thousand under the null hypothesis (at 30 frames/s, one false warning every half minute at worst; the
/// selector's hysteresis does not depend on it).
pub const DEFAULT_FALSE_ALARM_RATE: f64 = 1e-3;
/// Default evidence (natural log of the likelihood ratio) for switching settings: 1000:1, Wald's usual bound for a
/// sequential test with error rates of 10⁻³ ([`crate::focus_select`]).
pub const DEFAULT_SWITCH_LOG_ODDS: f64 = 6.907_755_278_982_137;
/// Fewest scalar residuals to score a setting: the seven parameters of the scale step (pose and scale) plus two
/// left to estimate σ̂ (`m − 7` degrees of freedom).
const MIN_SCALAR_RESIDUALS: usize = 9;
/// The number of component tests in the Bonferroni combination (scale, epipolar).
const NUM_TESTS: f64 = 2.0;
/// Default shared offset σ_b (px per axis) of one image's corners: the lab's renders, measured by
/// `cargo test -p lusar-sim --test tracking_accuracy` (the narrow rig at 100 mm, seeds 100-105, not the focus tests'
/// frames): the inner saddles of a frame share a mean offset of 0.055 px per axis (RMS over frames,
/// `docs/tracking.md`).
pub const DEFAULT_SHARED_OFFSET_SIGMA_PX: f64 = 0.055;
/// Default relative SD of the marker model's scale against the rig's ([`FocusConfig::model_scale_sd`]): the
/// marker's and the calibration board's print scales, each ~0.2 % on an office printer, in quadrature (0.28 %),
/// rounded up. Without it, on the paper's study (whose lab prints both at 0.2 %), 18 % of correctly calibrated
/// frames were called stale (50 of 274, 20 trials).
pub const DEFAULT_MODEL_SCALE_SD: f64 = 0.003;

/// Options of the focus scoring and selection.
#[derive(Clone, Debug, PartialEq)]
pub struct FocusConfig {
    /// Corner noise σ (px per axis) of the null hypothesis. Default [`DEFAULT_CORNER_SIGMA_PX`] (the pose
    /// estimator's; the lab's renders measure 0.085 px, `docs/tracking.md`).
    pub corner_sigma_px: f64,
    /// Per-frame false-alarm rate α of the fit test. Default [`DEFAULT_FALSE_ALARM_RATE`].
    pub false_alarm_rate: f64,
    /// Evidence (log likelihood ratio) the selector needs to switch settings. Default
    /// [`DEFAULT_SWITCH_LOG_ODDS`].
    pub switch_log_odds: f64,
    /// Stereo pairs farther than this (px) from their epipolar line under every setting are dropped. Default
    /// [`DEFAULT_MAX_EPIPOLAR_PX`] (the pose estimator's).
    pub max_epipolar_px: f64,
    /// The shared per-image corner offset σ_b (px per axis). Default [`DEFAULT_SHARED_OFFSET_SIGMA_PX`].
    pub shared_offset_sigma_px: f64,
    /// Relative SD of the marker model's scale against the rig's (the print scales of the marker and of the
    /// board that calibrated the rig): a bias `λ` the scale test must tolerate, added to `var λ̂`. Default
    /// [`DEFAULT_MODEL_SCALE_SD`]; 0 for a measured marker and a certified board.
    pub model_scale_sd: f64,
    /// Whether the calibration files' covariance blocks enter the scale test. Default `false` (see the module
    /// documentation: without the cross-covariances they overstate the disparity's uncertainty).
    pub use_calibration_covariance: bool,
}

impl Default for FocusConfig {
    fn default() -> Self {
        Self {
            corner_sigma_px: DEFAULT_CORNER_SIGMA_PX,
            false_alarm_rate: DEFAULT_FALSE_ALARM_RATE,
            switch_log_odds: DEFAULT_SWITCH_LOG_ODDS,
            max_epipolar_px: DEFAULT_MAX_EPIPOLAR_PX,
            shared_offset_sigma_px: DEFAULT_SHARED_OFFSET_SIGMA_PX,
            model_scale_sd: DEFAULT_MODEL_SCALE_SD,
            use_calibration_covariance: false,
        }
    }
}

impl FocusConfig {
    /// Checks the values: σ, the epipolar limit and the switching evidence positive and finite, σ_b finite and
    /// not negative, α in (0, 1).
    pub fn validate(&self) -> Result<()> {
        if !(self.shared_offset_sigma_px.is_finite() && self.shared_offset_sigma_px >= 0.0) {
            return Err(TrackingError::InvalidInput(format!(
                "focus option shared_offset_sigma_px must be finite and not negative, got {}",
                self.shared_offset_sigma_px
            )));
        }
        if !(self.model_scale_sd.is_finite() && self.model_scale_sd >= 0.0) {
            return Err(TrackingError::InvalidInput(format!(
                "focus option model_scale_sd must be finite and not negative, got {}",
                self.model_scale_sd
            )));
        }
        for (name, v) in [
            ("corner_sigma_px", self.corner_sigma_px),
            ("max_epipolar_px", self.max_epipolar_px),
            ("switch_log_odds", self.switch_log_odds),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(TrackingError::InvalidInput(format!(
                    "focus option {name} must be positive and finite, got {v}"
                )));
            }
        }
        if !(self.false_alarm_rate > 0.0 && self.false_alarm_rate < 1.0) {
            return Err(TrackingError::InvalidInput(format!(
                "focus option false_alarm_rate must be in (0, 1), got {}",
                self.false_alarm_rate
            )));
        }
        Ok(())
    }
}

/// One setting's score on one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SettingScore {
    /// The rigid stereo-reprojection pose under this setting.
    pub camera_from_probe: Isometry3<f64>,
    /// Its 6x6 covariance (`σ² H⁻¹`, `[rvec, tvec]`, σ the configured corner noise).
    pub covariance: nalgebra::Matrix6<f64>,
    /// `T_fit = Σ|r|²/σ²`.
    pub chi2_fit: f64,
    /// Its degrees of freedom `m − 6`.
    pub dof_fit: usize,
    /// Its p-value under `χ²(m − 6)` (reported, not part of the stale test).
    pub p_fit: f64,
    /// RMS reprojection residual (px per observation).
    pub reprojection_rms_px: f64,
    /// σ̂, the frame's corner noise estimated from the residuals with the scale direction removed (px per axis).
    pub residual_sigma_px: f64,
    /// `e^λ̂`: the marker's size the images imply, relative to the model.
    pub scale: f64,
    /// Standard deviation of `λ̂` (noise, shared offsets and, when enabled, the calibration covariance).
    pub scale_sd: f64,
    /// `T_scale`.
    pub chi2_scale: f64,
    /// Mean signed epipolar distance of the stereo pairs (px).
    pub epipolar_offset_px: f64,
    /// Its standard deviation (px).
    pub epipolar_offset_sd_px: f64,
    /// RMS (unsigned) symmetric epipolar distance of the stereo pairs (px).
    pub epipolar_rms_px: f64,
    /// `T_epi`.
    pub chi2_epipolar: f64,
    /// The correction `δ̂` (px) of the right camera's principal point x that best explains this frame under this
    /// setting (the channels' relative offset, what a refocus changes; [`crate::focus_refine`]).
    pub right_cx_offset_px: f64,
    /// Its standard deviation (px; noise and shared offsets).
    pub right_cx_offset_sd_px: f64,
    /// Stereo pairs.
    pub stereo_pairs: usize,
    /// The Bonferroni-combined p-value of the scale and epipolar tests.
    pub p_value: f64,
    /// The score `ℓ = −½ T_fit`.
    pub log_likelihood: f64,
    /// Whether the setting fits (`p_value ≥ α`).
    pub fits: bool,
}

/// Every setting's score on one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameFocusScores {
    /// Per setting of the library, in its order; `None` when the fit failed under that setting.
    pub settings: Vec<Option<SettingScore>>,
    /// Single-image observations used (the same for every setting).
    pub observations_used: usize,
    /// Stereo pairs used.
    pub stereo_points: usize,
    /// Observations dropped by the outlier rule.
    pub outliers_dropped: usize,
    /// Nominal square size of the marker (mm, the mean over its faces), for [`SettingScore::scale`].
    pub model_square_mm: f64,
}

impl FrameFocusScores {
    /// The setting with the highest score (`None` if every fit failed).
    pub fn best(&self) -> Option<usize> {
        self.settings
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.as_ref().map(|s| (i, s.log_likelihood)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// Whether no setting fits (the calibration library is stale for this frame).
    pub fn stale(&self) -> bool {
        !self.settings.iter().flatten().any(|s| s.fits)
    }
}

/// The result of scoring one frame.
#[allow(clippy::large_enum_variant)] // one per frame
#[derive(Clone, Debug, PartialEq)]
pub enum FocusOutcome {
    /// The scores.
    Scored(FrameFocusScores),
    /// Too little of the marker to score, and why.
    NotScored(NotTracked),
}

/// Scores every setting of `library` on a frame's observations (see the module documentation).
pub fn score_settings(
    library: &CalibrationLibrary,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    config: &FocusConfig,
) -> Result<FocusOutcome> {
    config.validate()?;
    if observations.is_empty() {
        return Ok(FocusOutcome::NotScored(NotTracked::NoMarker));
    }
    // Pairs that no setting's epipolar geometry accepts are wrong matches; every setting sees what is left.
    let mut obs = observations.clone();
    for o in observations.points() {
        if let (Some(l), Some(r)) = (o.left, o.right) {
            let accepted = library.settings().iter().any(|s| {
                s.rig
                    .epipolar_distance(&l, &r)
                    .is_ok_and(|d| d <= config.max_epipolar_px)
            });
            if !accepted {
                obs.clear(o.id, Side::Left);
                obs.clear(o.id, Side::Right);
            }
        }
    }
    if let Some(why) = unscorable(marker, &obs) {
        return Ok(FocusOutcome::NotScored(why));
    }
    let model_square_mm =
        marker.faces.iter().map(|f| f.square_mm).sum::<f64>() / marker.faces.len().max(1) as f64;
    let mut settings = fit_all(library, marker, &obs, config);
    // One round of outlier rejection under the best-fitting setting, applied to all.
    let mut outliers_dropped = 0;
    let best = settings
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.as_ref().map(|s| (i, s.chi2_fit)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i);
    if let Some(b) = best
        && let Some(score) = &settings[b]
    {
        let limit = OUTLIER_PX.max(OUTLIER_SIGMAS * config.corner_sigma_px);
        let rig = &library.settings()[b].rig;
        let mut cleaned = obs.clone();
        for o in obs.points() {
            let Some(mp) = marker.point(o.id) else {
                continue;
            };
            for (side, camera, c_from_l) in [
                (Side::Left, &rig.left, Isometry3::identity()),
                (Side::Right, &rig.right, rig.right_from_left),
            ] {
                if let Some(px) = o.pixel(side) {
                    let p = c_from_l * (score.camera_from_probe * mp.position);
                    let far = match camera.project(&p) {
                        Ok(q) => (q - px).norm() > limit,
                        Err(_) => true,
                    };
                    if far {
                        cleaned.clear(o.id, side);
                        outliers_dropped += 1;
                    }
                }
            }
        }
        if outliers_dropped > 0 {
            if let Some(why) = unscorable(marker, &cleaned) {
                return Ok(FocusOutcome::NotScored(why));
            }
            obs = cleaned;
            settings = fit_all(library, marker, &obs, config);
        }
    }
    Ok(FocusOutcome::Scored(FrameFocusScores {
        settings,
        observations_used: obs.num_observations(),
        stereo_points: obs.num_stereo(),
        outliers_dropped,
        model_square_mm,
    }))
}

/// Why these observations cannot be scored (too few stereo pairs for a stereo start and the epipolar test, or
/// collinear points), or `None`.
fn unscorable(marker: &ProbeMarker, obs: &MarkerObservations) -> Option<NotTracked> {
    let stereo = obs.num_stereo();
    if stereo < MIN_STEREO_POINTS {
        return Some(NotTracked::TooFewPoints {
            what: "stereo points",
            got: stereo,
            needed: MIN_STEREO_POINTS,
        });
    }
    let model: Vec<_> = obs
        .points()
        .iter()
        .filter_map(|p| marker.point(p.id).map(|m| m.position))
        .collect();
    let spread_mm = line_spread_mm(&model);
    if spread_mm < MIN_POINT_SPREAD_MM {
        return Some(NotTracked::Collinear { spread_mm });
    }
    None
}

fn fit_all(
    library: &CalibrationLibrary,
    marker: &ProbeMarker,
    obs: &MarkerObservations,
    config: &FocusConfig,
) -> Vec<Option<SettingScore>> {
    let ids: Vec<u32> = obs.points().iter().map(|p| p.id).collect();
    library
        .settings()
        .iter()
        .map(|s| score_one(s, marker, obs, &ids, config))
        .collect()
}

/// Per-ray quantities of the scale test.
struct RayTerms {
    right: bool,
    residual: Vector2<f64>,
    j_pose: Matrix2x6<f64>,
    j_scale: Vector2<f64>,
    j_intrinsics: SMatrix<f64, 2, 10>,
    j_extrinsics: Matrix2x6<f64>,
}

/// The Gauss-Newton estimate of a correction `δ` of the right camera's principal point x at the rigid fit (the
/// column `∂r/∂δ = (1, 0)` on right-image rays, reduced against the pose as the scale's), with its standard deviation
/// under the noise model of the module documentation: `δ̂ = −Σ b_iᵀ r_i / S_δ`, `var = σ̂²/S_δ + σ_b² Σ_k |Σ_{i∈k}
/// b_i|² / S_δ²`. `None` when the right image has no ray or the direction is not observable.
fn channel_offset(
    terms: &[RayTerms],
    h_inv: &nalgebra::Matrix6<f64>,
    sigma_hat2: f64,
    sb2: f64,
) -> Option<(f64, f64)> {
    let e_x = Vector2::new(1.0, 0.0);
    let mut h_pd = Vector6::zeros();
    let mut h_dd = 0.0;
    for t in terms.iter().filter(|t| t.right) {
        h_pd += t.j_pose.transpose() * e_x;
        h_dd += 1.0;
    }
    let u = h_inv * h_pd;
    let s_d = h_dd - h_pd.dot(&u);
    if !(s_d > 0.0 && s_d.is_finite()) {
        return None;
    }
    let (mut g, mut sum_left, mut sum_right) = (0.0, Vector2::zeros(), Vector2::zeros());
    for t in terms {
        let column = if t.right { e_x } else { Vector2::zeros() };
        let b = column - t.j_pose * u;
        g += b.dot(&t.residual);
        if t.right {
            sum_right += b;
        } else {
            sum_left += b;
        }
    }
    let var =
        sigma_hat2 / s_d + sb2 * (sum_left.norm_squared() + sum_right.norm_squared()) / (s_d * s_d);
    Some((-g / s_d, var.sqrt()))
}

/// The signed symmetric epipolar distance (px of the undistorted images) of a stereo pair: `q_rᵀ F q_l` over the
/// norm of each line's normal, averaged (the sign of `q_rᵀ F q_l`; [`StereoRig::epipolar_distance`] is its absolute
/// value).
fn signed_epipolar(
    rig: &StereoRig,
    f: &nalgebra::Matrix3<f64>,
    l: &nalgebra::Point2<f64>,
    r: &nalgebra::Point2<f64>,
) -> Option<f64> {
    let ql = rig.left.k_matrix() * rig.left.undistort_ray(l).ok()?;
    let qr = rig.right.k_matrix() * rig.right.undistort_ray(r).ok()?;
    let (ql, qr) = (ql / ql.z, qr / qr.z);
    let line_r = f * ql;
    let line_l = f.transpose() * qr;
    let e = qr.dot(&line_r);
    let nr = line_r.x.hypot(line_r.y);
    let nl = line_l.x.hypot(line_l.y);
    (nr > 0.0 && nl > 0.0).then(|| 0.5 * (e / nr + e / nl))
}

/// One setting's score, or `None` when its fit fails.
fn score_one(
    setting: &CalibrationSetting,
    marker: &ProbeMarker,
    obs: &MarkerObservations,
    ids: &[u32],
    config: &FocusConfig,
) -> Option<SettingScore> {
    let rig: &StereoRig = &setting.rig;
    let start = start_pose(rig, marker, obs)?;
    let rays: Vec<Ray> = rays_for(rig, marker, obs, ids);
    let m = 2 * rays.len();
    if m < MIN_SCALAR_RESIDUALS {
        return None;
    }
    let (x, eqs) = solve_lm(&rays, params_from_isometry(&start), Loss::Squared).ok()?;
    let h_inv = cholesky_inverse6(&eqs.h)?;
    let sigma2 = config.corner_sigma_px * config.corner_sigma_px;
    let translation = x.fixed_rows::<3>(3).into_owned();
    let x_ext = params_from_isometry(&rig.right_from_left);
    // Scale test: one pass for the Jacobian columns and the gradient.
    let mut terms = Vec::with_capacity(rays.len());
    let (mut h_pl, mut h_ll, mut g_l) = (Vector6::zeros(), 0.0, 0.0);
    for ray in &rays {
        let (p_left, j_x, _) = transform_point_with_jacobians(&x, &ray.point);
        let p_cam = ray.camera_from_left * p_left;
        let proj = ray.camera.project_with_jacobians(&p_cam).ok()?;
        let dp_left = proj.d_point * ray.rotation;
        let j_pose: Matrix2x6<f64> = dp_left * j_x;
        let j_scale: Vector2<f64> = dp_left * (p_left.coords - translation);
        let right = !std::ptr::eq(ray.camera, &rig.left);
        let j_extrinsics = if right && config.use_calibration_covariance {
            let (_, j_e, _) = transform_point_with_jacobians(&x_ext, &p_left);
            proj.d_point * j_e
        } else {
            Matrix2x6::zeros()
        };
        let r = proj.pixel - ray.observed;
        h_pl += j_pose.transpose() * j_scale;
        h_ll += j_scale.norm_squared();
        g_l += j_scale.dot(&r);
        terms.push(RayTerms {
            right,
            residual: r,
            j_pose,
            j_scale,
            j_intrinsics: proj.d_intrinsics,
            j_extrinsics,
        });
    }
    let u = h_inv * h_pl;
    let s_l = h_ll - h_pl.dot(&u);
    if !(s_l > 0.0 && s_l.is_finite()) {
        return None;
    }
    let lambda = -g_l / s_l;
    let explained = g_l * g_l / s_l;
    let sigma_hat2 = (eqs.squared_px - explained).max(0.0) / (m - 7) as f64;
    // Sums of the reduced scale column per image (shared offsets) and, when enabled, its calibration Jacobians.
    let (mut sum_b_left, mut sum_b_right) = (Vector2::zeros(), Vector2::zeros());
    let (mut a_l, mut a_r, mut a_e) = (
        SVector::<f64, 10>::zeros(),
        SVector::<f64, 10>::zeros(),
        Vector6::zeros(),
    );
    for t in &terms {
        let b = t.j_scale - t.j_pose * u;
        if t.right {
            sum_b_right += b;
            a_r += t.j_intrinsics.transpose() * b;
            a_e += t.j_extrinsics.transpose() * b;
        } else {
            sum_b_left += b;
            a_l += t.j_intrinsics.transpose() * b;
        }
    }
    let sb2 = config.shared_offset_sigma_px * config.shared_offset_sigma_px;
    let mut var_lambda = sigma_hat2 / s_l
        + sb2 * (sum_b_left.norm_squared() + sum_b_right.norm_squared()) / (s_l * s_l)
        + config.model_scale_sd * config.model_scale_sd;
    if config.use_calibration_covariance {
        let c = &setting.calibration;
        let mut v = 0.0;
        if let Some(cov) = &c.left.intrinsic_covariance {
            v += (a_l.transpose() * cov * a_l)[(0, 0)];
        }
        if let Some(cov) = &c.right.intrinsic_covariance {
            v += (a_r.transpose() * cov * a_r)[(0, 0)];
        }
        if let Some(cov) = &c.pose_covariance {
            v += (a_e.transpose() * cov * a_e)[(0, 0)];
        }
        var_lambda += v.max(0.0) / (s_l * s_l);
    }
    // A frame fitted exactly (synthetic, noise-free) has no variance: the statistic is then 0, not 0/0.
    let var_lambda = var_lambda.max(f64::MIN_POSITIVE);
    let chi2_scale = lambda * lambda / var_lambda;
    let (right_cx_offset_px, right_cx_offset_sd_px) =
        channel_offset(&terms, &h_inv, sigma_hat2, sb2)?;
    // Epipolar offset test on the stereo pairs.
    let f = rig.fundamental();
    let (mut sum_d, mut sum_d2, mut n) = (0.0, 0.0, 0usize);
    for o in obs.points() {
        if let (Some(l), Some(r)) = (o.left, o.right) {
            let d = signed_epipolar(rig, &f, &l, &r)?;
            sum_d += d;
            sum_d2 += d * d;
            n += 1;
        }
    }
    let nf = n.max(1) as f64;
    let epipolar_offset_px = sum_d / nf;
    let var_offset = (2.0 * sigma_hat2 / nf + 2.0 * sb2).max(f64::MIN_POSITIVE);
    let chi2_epipolar = epipolar_offset_px * epipolar_offset_px / var_offset;
    let chi2_fit = eqs.squared_px / sigma2;
    let dof_fit = m - 6;
    let p_min = chi_square_p_value(chi2_scale, 1).min(chi_square_p_value(chi2_epipolar, 1));
    let p_value = (NUM_TESTS * p_min).min(1.0);
    let c = h_inv * sigma2;
    Some(SettingScore {
        camera_from_probe: isometry_from_params(&x),
        covariance: nalgebra::Matrix6::from_fn(|r, k| 0.5 * (c[(r, k)] + c[(k, r)])),
        chi2_fit,
        dof_fit,
        p_fit: chi_square_p_value(chi2_fit, dof_fit),
        reprojection_rms_px: (eqs.squared_px / rays.len() as f64).sqrt(),
        residual_sigma_px: sigma_hat2.sqrt(),
        scale: lambda.exp(),
        scale_sd: var_lambda.sqrt(),
        chi2_scale,
        epipolar_offset_px,
        epipolar_offset_sd_px: var_offset.sqrt(),
        epipolar_rms_px: (sum_d2 / nf).sqrt(),
        chi2_epipolar,
        right_cx_offset_px,
        right_cx_offset_sd_px,
        stereo_pairs: n,
        p_value,
        log_likelihood: -0.5 * chi2_fit,
        fits: p_value >= config.false_alarm_rate,
    })
}
