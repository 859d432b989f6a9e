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
use lusar_ultrasound::calibration::UsCalibration;
use lusar_ultrasound::point_target::{
    PointTarget, PointTargetConfig, PositionEstimator, segment_point_target,
};
use nalgebra::{Isometry3, Point2, Point3};
use rand::Rng;

use crate::error::{ExperimentError, Result};
use crate::study::phantom::click;

/// The pinhead in one frame: the paper's estimate (the blob's centroid) and lusar's (the front surface's peak,
/// corrected to the centre), pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinheadEcho {
    /// The blob's mass centroid, uncorrected.
    pub centroid_px: Point2<f64>,
    /// The axial peak moved by the sphere's radius along the beam.
    pub corrected_px: Point2<f64>,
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
                    corrected_px: b.px,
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
