//! Pose of the probe from one stereo frame's observations: the method choice, the result and the "not tracked"
//! statuses.
//!
//! ## Conventions
//! - The pose is `camera_from_probe`, `camera` being the rig's left camera.
//! - Its 6x6 covariance is in the pose parameters `[rx, ry, rz, tx, ty, tz]` of `camera_from_probe` (rotation vector
//!   in radians, translation in mm; `lusar_geometry::transform`), first-order, for pixel noise of standard deviation
//!   [`PoseEstimate::sigma_px`] per axis.
//! - Two methods ([`PoseMethod`]): [`crate::triangulate_register`] (triangulate, then absolute orientation) and [`crate::stereo_reprojection`]
//!   (stereo reprojection-error minimisation). [`estimate_pose`] runs the chosen one.
//! - Too little information is not an error: [`PoseOutcome::NotTracked`] says why ([`NotTracked`]). Errors are for
//!   unusable input (a non-finite pixel, an invalid configuration).

use lusar_models::marker::ProbeMarker;
use nalgebra::{Isometry3, Matrix6, Point3};

use crate::error::{Result, TrackingError};
use crate::observation::MarkerObservations;
use crate::{stereo_reprojection, triangulate_register};

/// Default corner noise (px per axis) assumed for covariances: the strip detector's vertices are within about
/// 0.05 px (inner) to 0.2 px (border) RMS on rendered strips (`lusar_vision::strip`), so 0.1 px is a middle figure.
pub const DEFAULT_CORNER_SIGMA_PX: f64 = 0.1;
/// Default largest symmetric epipolar distance (px) of a stereo pair: 20x the corner noise; a wrong match or id is
/// usually off by a square (tens of pixels).
pub const DEFAULT_MAX_EPIPOLAR_PX: f64 = 2.0;
/// Default largest position standard deviation (mm) of a pose still called tracked: a pose known only to a
/// centimetre is of no use for ultrasound reconstruction.
pub const DEFAULT_MAX_POSITION_SD_MM: f64 = 10.0;
/// Default largest rotation standard deviation (rad) of a pose still called tracked (about 6 degrees).
pub const DEFAULT_MAX_ROTATION_SD_RAD: f64 = 0.1;
/// Fewest points (stereo points for the paper's method, distinct points for the optimal one) for a pose: three
/// fix a rigid pose in stereo; four avoid the P3P ambiguity in one image.
pub(crate) const MIN_POSE_POINTS: usize = 4;
/// Smallest spread (mm) of the used points across their best-fit line: below it they are collinear (one row of a
/// strip) and the rotation about that line is not determined.
pub(crate) const MIN_POINT_SPREAD_MM: f64 = 1.0;

/// Which pose estimator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseMethod {
    /// The paper's method: triangulate the stereo points, register the model to them (absolute orientation).
    /// Its word in files and on the command line is `"paper"`.
    TriangulateRegister,
    /// Minimise the reprojection error of the model points in both images at once (the statistically optimal
    /// estimator under independent pixel noise). Its word in files and on the command line is `"optimal"`.
    StereoReprojection,
}

impl PoseMethod {
    /// The method's word in files and on the command line: `"paper"` or `"optimal"`.
    pub fn name(self) -> &'static str {
        match self {
            PoseMethod::TriangulateRegister => "paper",
            PoseMethod::StereoReprojection => "optimal",
        }
    }
}

/// Where the pixel noise σ of the covariance comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SigmaSource {
    /// The configured corner noise ([`PoseConfig::corner_sigma_px`]).
    Known,
    /// Estimated from the fit's residuals (needs redundant observations).
    Estimated,
}

/// Options of the pose estimators.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseConfig {
    /// The estimator. Default [`PoseMethod::StereoReprojection`] (the better one, see `docs/tracking.md`).
    pub method: PoseMethod,
    /// Corner noise (px per axis) for the covariances. Default [`DEFAULT_CORNER_SIGMA_PX`].
    pub corner_sigma_px: f64,
    /// Whether σ is the known corner noise or estimated from the residuals. Default [`SigmaSource::Known`]: a
    /// frame has few redundant observations (the paper's method: one per stereo point), so the estimate is noisy.
    pub sigma: SigmaSource,
    /// Paper's method: weight the registration by the triangulation covariances (each residual by its inverse 3x3
    /// covariance). Default `false`: the paper's unweighted absolute orientation.
    pub weighted_registration: bool,
    /// Optimal method: Huber loss with threshold `huber_k · corner_sigma_px` (px). Default `None` (plain least
    /// squares: the maximum-likelihood estimate for Gaussian corner noise).
    pub huber_k: Option<f64>,
    /// Stereo pairs farther than this from their epipolar lines (px) are dropped. Default
    /// [`DEFAULT_MAX_EPIPOLAR_PX`].
    pub max_epipolar_px: f64,
    /// A pose with a larger position standard deviation (mm, largest axis) is "not tracked". Default
    /// [`DEFAULT_MAX_POSITION_SD_MM`].
    pub max_position_sd_mm: f64,
    /// A pose with a larger rotation standard deviation (rad, largest axis) is "not tracked". Default
    /// [`DEFAULT_MAX_ROTATION_SD_RAD`].
    pub max_rotation_sd_rad: f64,
}

impl Default for PoseConfig {
    fn default() -> Self {
        PoseConfig {
            method: PoseMethod::StereoReprojection,
            corner_sigma_px: DEFAULT_CORNER_SIGMA_PX,
            sigma: SigmaSource::Known,
            weighted_registration: false,
            huber_k: None,
            max_epipolar_px: DEFAULT_MAX_EPIPOLAR_PX,
            max_position_sd_mm: DEFAULT_MAX_POSITION_SD_MM,
            max_rotation_sd_rad: DEFAULT_MAX_ROTATION_SD_RAD,
        }
    }
}

impl PoseConfig {
    /// Checks the values (positive, finite).
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("corner_sigma_px", self.corner_sigma_px),
            ("max_epipolar_px", self.max_epipolar_px),
            ("max_position_sd_mm", self.max_position_sd_mm),
            ("max_rotation_sd_rad", self.max_rotation_sd_rad),
            ("huber_k", self.huber_k.unwrap_or(1.0)),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(TrackingError::InvalidInput(format!(
                    "pose option {name} must be positive and finite, got {v}"
                )));
            }
        }
        Ok(())
    }
}

/// Why a frame gives no pose.
#[derive(Clone, Debug, PartialEq)]
pub enum NotTracked {
    /// No marker point was found in either image.
    NoMarker,
    /// Too few usable points.
    TooFewPoints {
        /// What was counted (`"stereo points"`, `"points"`, ...).
        what: &'static str,
        /// How many there were.
        got: usize,
        /// How many are needed.
        needed: usize,
    },
    /// The usable points lie on a line.
    Collinear {
        /// Their spread across the line (mm).
        spread_mm: f64,
    },
    /// A pose was computed but is too uncertain, or its normal equations are singular.
    IllConditioned {
        /// What is wrong (largest standard deviations, or which solver step refused).
        detail: String,
        /// The geometry layer's refusal behind it, when there is one (the closed-form registration's).
        source: Option<lusar_geometry::GeometryError>,
    },
}

impl std::fmt::Display for NotTracked {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotTracked::NoMarker => write!(f, "no marker point found"),
            NotTracked::TooFewPoints { what, got, needed } => {
                write!(f, "{got} {what}, need at least {needed}")
            }
            NotTracked::Collinear { spread_mm } => write!(
                f,
                "the points are collinear (spread {spread_mm:.3} mm across their line, need {MIN_POINT_SPREAD_MM})"
            ),
            NotTracked::IllConditioned { detail, source } => {
                write!(f, "ill-conditioned pose: {detail}")?;
                match source {
                    Some(e) => write!(f, ": {e}"),
                    None => Ok(()),
                }
            }
        }
    }
}

impl std::error::Error for NotTracked {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            NotTracked::IllConditioned {
                source: Some(e), ..
            } => Some(e),
            _ => None,
        }
    }
}

/// A probe pose with its uncertainty.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseEstimate {
    /// The estimator that produced it.
    pub method: PoseMethod,
    /// Probe coordinates to left-camera coordinates.
    pub camera_from_probe: Isometry3<f64>,
    /// 6x6 covariance of `[rvec, tvec]` of `camera_from_probe` (rad², mm²).
    pub covariance: Matrix6<f64>,
    /// The pixel noise σ (px per axis) the covariance is scaled by.
    pub sigma_px: f64,
    /// Whether σ is the configured corner noise or estimated from the residuals.
    pub sigma_source: SigmaSource,
    /// Paper's method: the fiducial registration error (RMS 3D residual of the triangulated points, mm); `None`
    /// for the optimal method.
    pub fre_mm: Option<f64>,
    /// RMS reprojection error (px per observation, both axes) of the model points at this pose.
    pub reprojection_rms_px: f64,
    /// Distinct marker points used.
    pub points_used: usize,
    /// Single-image observations used (a stereo point counts twice).
    pub observations_used: usize,
    /// Ids of the points used.
    pub ids: Vec<u32>,
}

impl PoseEstimate {
    /// Standard deviations of `[rx, ry, rz, tx, ty, tz]` (rad, mm).
    pub fn std_devs(&self) -> [f64; 6] {
        std::array::from_fn(|i| self.covariance[(i, i)].max(0.0).sqrt())
    }
}

/// The result of one frame.
#[allow(clippy::large_enum_variant)] // one per frame: boxing would only add an allocation
#[derive(Clone, Debug, PartialEq)]
pub enum PoseOutcome {
    /// A pose.
    Tracked(PoseEstimate),
    /// No pose, and why.
    NotTracked(NotTracked),
}

impl PoseOutcome {
    /// The pose, if tracked.
    pub fn pose(&self) -> Option<&PoseEstimate> {
        match self {
            PoseOutcome::Tracked(p) => Some(p),
            PoseOutcome::NotTracked(_) => None,
        }
    }

    /// Whether a pose was found.
    pub fn is_tracked(&self) -> bool {
        matches!(self, PoseOutcome::Tracked(_))
    }
}

/// The pose of the probe from a frame's observations by the configured method.
pub fn estimate_pose(
    rig: &lusar_camera::StereoRig,
    marker: &ProbeMarker,
    observations: &MarkerObservations,
    config: &PoseConfig,
) -> Result<PoseOutcome> {
    config.validate()?;
    match config.method {
        PoseMethod::TriangulateRegister => {
            triangulate_register::estimate(rig, marker, observations, config)
        }
        PoseMethod::StereoReprojection => {
            stereo_reprojection::estimate(rig, marker, observations, config)
        }
    }
}

/// The spread (mm) of points across their best-fit line: the square root of the middle eigenvalue of their
/// scatter matrix divided by their number (0 for fewer than two points).
pub(crate) fn line_spread_mm(points: &[Point3<f64>]) -> f64 {
    if points.len() < 2 {
        return 0.0;
    }
    let n = points.len() as f64;
    let c = points
        .iter()
        .fold(Point3::origin().coords, |s, p| s + p.coords)
        / n;
    let scatter = points.iter().fold(nalgebra::Matrix3::zeros(), |s, p| {
        let d = p.coords - c;
        s + d * d.transpose()
    }) / n;
    let mut e = scatter.symmetric_eigenvalues();
    e.as_mut_slice().sort_by(|a, b| b.total_cmp(a));
    e[1].max(0.0).sqrt()
}

/// Applies the conditioning limits to a covariance: `Some(reason)` when the pose is too uncertain.
pub(crate) fn conditioning_failure(cov: &Matrix6<f64>, config: &PoseConfig) -> Option<NotTracked> {
    let sd: [f64; 6] = std::array::from_fn(|i| cov[(i, i)]);
    if sd.iter().any(|v| !v.is_finite() || *v < 0.0) {
        return Some(NotTracked::IllConditioned {
            detail: "the covariance is not finite and positive".into(),
            source: None,
        });
    }
    let rot = sd[..3].iter().fold(0.0f64, |m, v| m.max(v.sqrt()));
    let pos = sd[3..].iter().fold(0.0f64, |m, v| m.max(v.sqrt()));
    if pos > config.max_position_sd_mm || rot > config.max_rotation_sd_rad {
        return Some(NotTracked::IllConditioned {
            detail: format!(
                "position sd {pos:.3} mm (limit {}), rotation sd {rot:.4} rad (limit {})",
                config.max_position_sd_mm, config.max_rotation_sd_rad
            ),
            source: None,
        });
    }
    None
}
