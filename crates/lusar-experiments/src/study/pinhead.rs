//! The pinhead: its echo segmented in each reconstruction frame, mapped into the tracking rig's camera frame
//! through `camera_from_probe · probe_from_image`, and its reference position triangulated by the tracking rig.
//!
//! - **Segmentation** (`lusar_ultrasound::point_target`): the echo's lateral centroid and axial peak. The echo
//!   comes from the sphere's front surface, one radius shallower than its centre; the paper used the echo as it
//!   is, lusar's best adds the radius along the beam (`front_surface_radius_mm`), both from one segmentation
//!   (`PointTarget::echo_px` and `PointTarget::px`).
//! - **Reference** ("after the bath is drained"): the pinhead's centre picked by hand in both images of the
//!   tracking rig (the lab's true projection plus the error model's click error, as for the fiducials) and
//!   triangulated with the rig's calibration (refined two-view triangulation). It is called the reference, never
//!   the truth: the truth (the lab's pinhead) only judges.

use lusar_camera::StereoRig;
use lusar_geometry::triangulation::{Method, triangulate};
use lusar_sim::{GreyFrame, Lab};
use lusar_ultrasound::calibration::UsCalibration;
use lusar_ultrasound::point_target::{PointTarget, PointTargetConfig, segment_point_target};
use nalgebra::{Isometry3, Point2, Point3};
use rand::Rng;

use crate::error::{ExperimentError, Result};
use crate::study::phantom::click;

/// Segments the pinhead in every frame (`None` where it was not found), with the front-surface shift computed
/// for the lab's pinhead radius (the uncorrected echo is kept beside it).
pub fn segment_pinheads(lab: &Lab, frames: &[GreyFrame]) -> Result<Vec<Option<PointTarget>>> {
    let stage = "segmenting the pinhead";
    let config = PointTargetConfig {
        front_surface_radius_mm: Some(lab.apparatus.phantom.pinhead_diameter_mm / 2.0),
        ..PointTargetConfig::default()
    };
    let spacing = lab.apparatus.ultrasound.spacing_mm;
    frames
        .iter()
        .map(|f| {
            let seg = segment_point_target(
                f.data(),
                f.width() as usize,
                f.height() as usize,
                spacing,
                &config,
            )
            .map_err(|e| ExperimentError::stage(stage, e))?;
            Ok(seg.outcome.ok())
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
/// (sx·x, sy·y, 0)`, from the echo as segmented (`corrected = false`) or shifted to the sphere's centre.
pub fn estimates(
    targets: &[Option<PointTarget>],
    camera_from_probe: &[Option<Isometry3<f64>>],
    calibration: &UsCalibration,
    corrected: bool,
) -> Vec<Point3<f64>> {
    targets
        .iter()
        .zip(camera_from_probe)
        .filter_map(|(t, p)| {
            let (t, p) = (t.as_ref()?, p.as_ref()?);
            let px: Point2<f64> = if corrected { t.px } else { t.echo_px };
            Some(p * calibration.map_pixel(&px))
        })
        .collect()
}
