//! The plain records a calibration is stored as: [`CalibratedCamera`] and [`CalibratedRig`].
//!
//! They hold the estimate and its uncertainty, nothing about how it was found: the solver's results are converted into
//! them, and every file format of [`crate::formats`] reads and writes them.
//!
//! # Uncertainty
//! - Intrinsics: standard deviations and the 10x10 covariance in the order `[fx, fy, cx, cy, skew, k1, k2, p1, p2,
//!   k3]` ([`crate::INTRINSIC_NAMES`]); pixels for the first five, dimensionless for the distortion.
//! - Extrinsics: the 6x6 covariance of `right_from_left` in the pose parameters `[rx, ry, rz, tx, ty, tz]`
//!   (rotation vector in radians, then T in the units of the board), as everywhere in lusar
//!   (`docs/conventions.md`, "Pose parameters").

use nalgebra::{Isometry3, SMatrix, SVector};

use crate::error::{CameraError, Result};
use crate::intrinsics::{CameraModel, NUM_INTRINSICS};
use crate::rectify::Rectification;
use crate::stereo::StereoRig;

/// Number of pose parameters `[rx, ry, rz, tx, ty, tz]`.
pub const NUM_POSE_PARAMS: usize = 6;

/// Names of the pose parameters, in order.
pub const POSE_PARAM_NAMES: [&str; NUM_POSE_PARAMS] = ["rx", "ry", "rz", "tx", "ty", "tz"];

/// 10x10 covariance of the intrinsics.
pub type IntrinsicCovariance = SMatrix<f64, NUM_INTRINSICS, NUM_INTRINSICS>;
/// 6x6 covariance of a pose in `[rx, ry, rz, tx, ty, tz]`.
pub type PoseCovariance = SMatrix<f64, NUM_POSE_PARAMS, NUM_POSE_PARAMS>;

/// A calibrated camera: the model and what is known of its quality.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratedCamera {
    /// The model (image size, intrinsics, distortion).
    pub model: CameraModel,
    /// Standard deviations of the ten intrinsics (Bouguet order), if estimated.
    pub intrinsic_sigmas: Option<SVector<f64, NUM_INTRINSICS>>,
    /// Covariance of the ten intrinsics (Bouguet order), if estimated.
    pub intrinsic_covariance: Option<IntrinsicCovariance>,
    /// RMS reprojection error in pixels, if known.
    pub rms_px: Option<f64>,
    /// Number of views the calibration used, if known.
    pub num_views: Option<usize>,
    /// Number of corner observations the calibration used, if known.
    pub num_points: Option<usize>,
    /// Free text: which tool, data and settings produced it (one line is best; files keep it verbatim).
    pub provenance: String,
}

/// A calibrated stereo rig.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratedRig {
    /// The left camera (the rig's reference frame).
    pub left: CalibratedCamera,
    /// The right camera.
    pub right: CalibratedCamera,
    /// Left-camera to right-camera coordinates: OpenCV's `R, T`, `x_right = R x_left + T`.
    pub right_from_left: Isometry3<f64>,
    /// Standard deviations of `[rx, ry, rz, tx, ty, tz]` of `right_from_left`, if estimated.
    pub pose_sigmas: Option<SVector<f64, NUM_POSE_PARAMS>>,
    /// Covariance of `[rx, ry, rz, tx, ty, tz]` of `right_from_left`, if estimated.
    pub pose_covariance: Option<PoseCovariance>,
    /// RMS reprojection error of the stereo solve in pixels, if known.
    pub rms_px: Option<f64>,
    /// Number of stereo pairs used, if known.
    pub num_views: Option<usize>,
    /// The rectification (`R1 R2 P1 P2 Q`), if computed.
    pub rectification: Option<Rectification>,
    /// Free text: which tool, data and settings produced it.
    pub provenance: String,
}

fn check_finite<'a>(what: &'static str, mut values: impl Iterator<Item = &'a f64>) -> Result<()> {
    if values.any(|v| !v.is_finite()) {
        return Err(CameraError::NonFiniteInput { what });
    }
    Ok(())
}

fn check_sigmas<'a>(what: &'static str, mut values: impl Iterator<Item = &'a f64>) -> Result<()> {
    if let Some(v) = values.find(|v| !(v.is_finite() && **v >= 0.0)) {
        return Err(CameraError::InvalidMatrix {
            what,
            reason: format!("standard deviation {v} is not finite and non-negative"),
        });
    }
    Ok(())
}

impl CalibratedCamera {
    /// A record with only the model: no uncertainty, no statistics, empty provenance.
    pub fn from_model(model: CameraModel) -> Self {
        CalibratedCamera {
            model,
            intrinsic_sigmas: None,
            intrinsic_covariance: None,
            rms_px: None,
            num_views: None,
            num_points: None,
            provenance: String::new(),
        }
    }

    /// `(width, height)` of the image in pixels.
    pub fn image_size(&self) -> (u32, u32) {
        (self.model.width(), self.model.height())
    }

    /// Checks what the files can hold: finite values, non-negative sigmas and RMS (the model is valid by
    /// construction). Every writer calls this first, so that no file holds a NaN.
    pub fn validate(&self) -> Result<()> {
        if let Some(s) = &self.intrinsic_sigmas {
            check_sigmas("intrinsic_sigmas", s.iter())?;
        }
        if let Some(c) = &self.intrinsic_covariance {
            check_finite("intrinsic_covariance", c.iter())?;
        }
        if let Some(r) = self.rms_px {
            check_sigmas("rms_px", std::iter::once(&r))?;
        }
        Ok(())
    }
}

impl CalibratedRig {
    /// A record from a rig: no uncertainty, statistics or rectification.
    pub fn from_stereo_rig(rig: &StereoRig) -> Self {
        CalibratedRig {
            left: CalibratedCamera::from_model(rig.left.clone()),
            right: CalibratedCamera::from_model(rig.right.clone()),
            right_from_left: rig.right_from_left,
            pose_sigmas: None,
            pose_covariance: None,
            rms_px: None,
            num_views: None,
            rectification: None,
            provenance: String::new(),
        }
    }

    /// The rig for projection and triangulation (checked: non-zero baseline).
    pub fn stereo_rig(&self) -> Result<StereoRig> {
        StereoRig::new(
            self.left.model.clone(),
            self.right.model.clone(),
            self.right_from_left,
        )
    }

    /// Checks what the files can hold (see [`CalibratedCamera::validate`]), and that a rectification, when present,
    /// is finite and belongs to these cameras.
    pub fn validate(&self) -> Result<()> {
        self.left.validate()?;
        self.right.validate()?;
        self.stereo_rig()?;
        if let Some(s) = &self.pose_sigmas {
            check_sigmas("pose_sigmas", s.iter())?;
        }
        if let Some(c) = &self.pose_covariance {
            check_finite("pose_covariance", c.iter())?;
        }
        if let Some(r) = self.rms_px {
            check_sigmas("rms_px", std::iter::once(&r))?;
        }
        if let Some(r) = &self.rectification {
            check_finite(
                "rectification",
                r.rectified_from_left
                    .matrix()
                    .iter()
                    .chain(r.rectified_from_right.matrix().iter())
                    .chain(r.p1.iter())
                    .chain(r.p2.iter())
                    .chain(r.q.iter())
                    .chain(std::iter::once(&r.rectified_tx)),
            )?;
            if r.left != self.left.model || r.right != self.right.model {
                return Err(CameraError::InvalidMatrix {
                    what: "rectification",
                    reason: "computed for other cameras than the rig's".into(),
                });
            }
        }
        Ok(())
    }
}
