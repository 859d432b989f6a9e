//! The phantom's registration with a rig: its four fiducials located in both images of the first calibration
//! frame (the phantom does not move during the part), triangulated with the rig's *calibration* and registered to
//! the fiducial model (`lusar_tracking`'s corresponding-point registration): `camera_from_phantom`.
//!
//! Two ways to locate them:
//! - **clicked** (the paper): each centre where the lab projects it through the rig's *true* cameras, plus an
//!   independent N(0, σ²) error per axis and image, σ = the error model's `click_px`;
//! - **detected** (lusar): the bright round blobs found by `lusar_tracking::phantom_from_images` at sub-pixel
//!   precision, matched to the model by their distances, and registered with each triangulated centre weighted by
//!   its inverse covariance (a narrow rig's depth is ~20 times less certain than its lateral position, so the
//!   unweighted registration lets the depth errors rotate the phantom).

use lusar_camera::StereoRig;
use lusar_models::PhantomFiducials;
use lusar_tracking::phantom_registration::{
    DEFAULT_FIDUCIAL_SIGMA_PX, PhantomConfig, PhantomOutcome, PhantomPose, PickedFiducial,
    phantom_from_images, phantom_from_picked,
};
use nalgebra::{Isometry3, Point2};
use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::error::{ExperimentError, Result};
use crate::study::capture::StereoImages;

/// A pixel as the lab's true camera sees `p_left` (left-camera coordinates), plus a click error.
pub(crate) fn click<R: Rng>(
    true_rig: &StereoRig,
    p_left: &nalgebra::Point3<f64>,
    click_px: f64,
    rng: &mut R,
) -> Result<[Point2<f64>; 2]> {
    let noise = Normal::new(0.0, click_px.max(0.0))
        .map_err(|e| ExperimentError::failed("click", e.to_string()))?;
    let mut jitter = |q: Point2<f64>| Point2::new(q.x + noise.sample(rng), q.y + noise.sample(rng));
    let l = true_rig
        .left
        .project(p_left)
        .map_err(|e| ExperimentError::stage("click", e))?;
    let r = true_rig
        .right
        .project(&(true_rig.right_from_left * p_left))
        .map_err(|e| ExperimentError::stage("click", e))?;
    Ok([jitter(l), jitter(r)])
}

fn registered(outcome: PhantomOutcome, stage: &str) -> Result<PhantomPose> {
    match outcome {
        PhantomOutcome::Registered(p) => Ok(p),
        PhantomOutcome::NotRegistered(why) => Err(ExperimentError::failed(
            stage,
            format!("the phantom was not registered: {why}"),
        )),
    }
}

/// The phantom registered from clicked fiducials (see the module doc): `true_rig` places the clicks,
/// `rig` (the calibration) triangulates them.
pub fn register_clicked<R: Rng>(
    true_rig: &StereoRig,
    true_camera_from_phantom: &Isometry3<f64>,
    rig: &StereoRig,
    fiducials: &PhantomFiducials,
    click_px: f64,
    rng: &mut R,
) -> Result<PhantomPose> {
    let mut picked = Vec::with_capacity(fiducials.fiducials.len());
    for f in &fiducials.fiducials {
        let [left, right] = click(
            true_rig,
            &(true_camera_from_phantom * f.position),
            click_px,
            rng,
        )?;
        picked.push(PickedFiducial {
            name: f.name.clone(),
            left,
            right,
        });
    }
    let config = PhantomConfig {
        sigma_px: click_px.max(DEFAULT_FIDUCIAL_SIGMA_PX),
        ..PhantomConfig::default()
    };
    let stage = "registering the phantom (clicked fiducials)";
    let outcome = phantom_from_picked(rig, fiducials, &picked, &config)
        .map_err(|e| ExperimentError::stage(stage, e))?;
    registered(outcome, stage)
}

/// The phantom registered from the fiducials detected in `images` (see the module doc).
pub fn register_detected(
    rig: &StereoRig,
    fiducials: &PhantomFiducials,
    images: &StereoImages,
) -> Result<PhantomPose> {
    let stage = "registering the phantom (detected fiducials)";
    let outcome = phantom_from_images(
        rig,
        fiducials,
        &images.left,
        &images.right,
        &PhantomConfig {
            weighted: true,
            ..PhantomConfig::default()
        },
    )
    .map_err(|e| ExperimentError::stage(stage, e))?;
    registered(outcome, stage)
}
