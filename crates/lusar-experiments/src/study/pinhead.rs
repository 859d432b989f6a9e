//! The pinhead: its echo segmented in each reconstruction frame, mapped into the tracking rig's camera frame
//! through `camera_from_probe · probe_from_image`, and its reference position triangulated by the tracking rig.
//!
//! - **Segmentation** (`lusar_ultrasound::point_target`), twice per frame. The paper's method: the echo blob's
//!   centroid, as the paper segments every echo. lusar's best: the lateral centroid and the axial peak (the
//!   sphere's front surface, one radius shallower than its centre) moved one radius deeper along the beam
//!   (`front_surface_radius_mm`). A frame counts when both found the pinhead.
//! - **Reference** ("after the bath is drained"): the pinhead's centre picked by hand in both images of the
//!   tracking rig (the lab's true projection plus the error model's click error, as for the fiducials) and
//!   triangulated with the rig's calibration (refined two-view triangulation). It is called the reference, never
//!   the truth: the truth (the lab's pinhead) only judges.

use lusar_camera::StereoRig;
use lusar_geometry::triangulation::{Method, triangulate};
use lusar_sim::{GreyFrame, Lab};
use lusar_tracking::PoseEstimate;
use lusar_ultrasound::calibration::UsCalibration;
use lusar_ultrasound::point_target::{
    CalibrationWithCovariance, ImagePoint, PointTarget, PointTargetConfig, PositionEstimator,
    TrackedPose, map_point, segment_point_target,
};
use nalgebra::{Isometry3, Matrix2, Matrix3, Point2, Point3};
use rand::Rng;

use crate::error::{ExperimentError, Result};
use crate::study::phantom::click;

/// The pinhead in one frame: the paper's estimate (the blob's centroid) and lusar's (the front surface's peak,
/// corrected to the centre), pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinheadEcho {
    /// The blob's mass centroid, uncorrected.
    pub centroid_px: Point2<f64>,
    /// Its covariance (px²), from the segmentation.
    pub centroid_covariance_px: Matrix2<f64>,
    /// The axial peak moved by the sphere's radius along the beam.
    pub corrected_px: Point2<f64>,
    /// Its covariance (px²).
    pub corrected_covariance_px: Matrix2<f64>,
}

/// Segments the pinhead in every frame (see the module doc; `None` where it was not found).
pub fn segment_pinheads(lab: &Lab, frames: &[GreyFrame]) -> Result<Vec<Option<PinheadEcho>>> {
    let stage = "segmenting the pinhead";
    let centroid = PointTargetConfig {
        estimator: PositionEstimator::Centroid,
        ..PointTargetConfig::default()
    };
    let corrected = PointTargetConfig {
        front_surface_radius_mm: Some(lab.apparatus.phantom.pinhead_diameter_mm / 2.0),
        ..PointTargetConfig::default()
    };
    let spacing = lab.apparatus.ultrasound.spacing_mm;
    let find = |f: &GreyFrame, config: &PointTargetConfig| -> Result<Option<PointTarget>> {
        let seg = segment_point_target(
            f.data(),
            f.width() as usize,
            f.height() as usize,
            spacing,
            config,
        )
        .map_err(|e| ExperimentError::stage(stage, e))?;
        Ok(seg.outcome.ok())
    };
    frames
        .iter()
        .map(|f| {
            Ok(match (find(f, &centroid)?, find(f, &corrected)?) {
                (Some(a), Some(b)) => Some(PinheadEcho {
                    centroid_px: a.px,
                    centroid_covariance_px: a.covariance_px,
                    corrected_px: b.px,
                    corrected_covariance_px: b.covariance_px,
                }),
                _ => None,
            })
        })
        .collect()
}

/// The reference pinhead: clicked in both images (see the module doc), triangulated with `rig`.
pub fn reference<R: Rng>(
    true_rig: &StereoRig,
    true_pinhead_camera: &Point3<f64>,
    rig: &StereoRig,
    click_px: f64,
    rng: &mut R,
) -> Result<Point3<f64>> {
    let [l, r] = click(true_rig, true_pinhead_camera, click_px, rng)?;
    let (lv, rv) = (rig.left_view(), rig.right_view());
    let t = triangulate(&[&lv, &rv], &[l, r], Method::Refined, click_px.max(0.1))
        .map_err(|e| ExperimentError::stage("triangulating the reference pinhead", e))?;
    Ok(t.point)
}

/// The pinhead estimates of the frames with both a target and a pose: `camera_from_probe · probe_from_image ·
/// (sx·x, sy·y, 0)`, from the paper's estimate (`corrected = false`) or lusar's.
pub fn estimates(
    targets: &[Option<PinheadEcho>],
    camera_from_probe: &[Option<Isometry3<f64>>],
    calibration: &UsCalibration,
    corrected: bool,
) -> Vec<Point3<f64>> {
    targets
        .iter()
        .zip(camera_from_probe)
        .filter_map(|(t, p)| {
            let (t, p) = (t.as_ref()?, p.as_ref()?);
            let px: Point2<f64> = if corrected {
                t.corrected_px
            } else {
                t.centroid_px
            };
            Some(p * calibration.map_pixel(&px))
        })
        .collect()
}

/// The first-order covariance (mm²) of the mean of the estimates, from what each stage reports about itself: per
/// frame, `lusar_ultrasound::point_target::map_point` propagates the tracked pose's covariance, the calibration's
/// covariance and the image point's (segmentation, and the elevation offset `elevation_sd_mm`). The pose and image
/// shares are independent between frames and average as `(1/n²) Σ`; the calibration's is shared by every frame and
/// enters as its mean over the frames. What no stage reports (the phantom registration and the rig calibration
/// behind the calibration poses, the reference) is not in it. `None` without estimates.
pub fn predicted_mean_covariance(
    targets: &[Option<PinheadEcho>],
    poses: &[Option<&PoseEstimate>],
    calibration: &CalibrationWithCovariance,
    corrected: bool,
    elevation_sd_mm: f64,
) -> Result<Option<Matrix3<f64>>> {
    let (mut independent, mut shared, mut n) = (Matrix3::zeros(), Matrix3::zeros(), 0usize);
    for (t, p) in targets.iter().zip(poses) {
        let (Some(t), Some(p)) = (t, p) else { continue };
        let (px, covariance_px) = if corrected {
            (t.corrected_px, t.corrected_covariance_px)
        } else {
            (t.centroid_px, t.centroid_covariance_px)
        };
        let m = map_point(
            &ImagePoint {
                px,
                covariance_px,
                elevation_sd_mm,
            },
            calibration,
            &TrackedPose {
                camera_from_probe: p.camera_from_probe,
                covariance: p.covariance,
            },
        )
        .map_err(|e| ExperimentError::stage("propagating the pinhead's covariance", e))?;
        independent += m.covariance_from_pose + m.covariance_from_image;
        shared += m.covariance_from_calibration;
        n += 1;
    }
    if n == 0 {
        return Ok(None);
    }
    let n = n as f64;
    Ok(Some(independent / (n * n) + shared / n))
}
