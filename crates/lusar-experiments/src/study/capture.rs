//! What the lab records for the study: rendered stereo images (as the detector reads them), ultrasound frames and
//! the truth, held in memory.
//!
//! A part recorded by two rigs at once (the calibration poses seen by the narrow and the wide rig, as the paper's
//! two rigs watched the same probe) comes from [`lusar_sim::Lab::plan_joint`]: one set of probe poses in the
//! phantom's frame, each rig at its own place. The ultrasound frames are the first rig's (the transducer does not
//! depend on who watches it).

use lusar_sim::lab::{PartPlan, RigRays};
use lusar_sim::truth::FrameTruth;
use lusar_sim::{GreyFrame, Job, Lab};
use lusar_vision::GreyImage;

use crate::error::{ExperimentError, Result};

/// One stereo frame as the tracker reads it.
#[derive(Clone, Debug)]
pub struct StereoImages {
    /// Left image.
    pub left: GreyImage,
    /// Right image.
    pub right: GreyImage,
}

/// One rig's view of a part.
#[derive(Clone, Debug)]
pub struct RigView {
    /// The plan (poses, the rig's true cameras, `camera_from_phantom`).
    pub plan: PartPlan,
    /// The stereo frames, in pose order.
    pub images: Vec<StereoImages>,
    /// The truth of each frame.
    pub truth: Vec<FrameTruth>,
}

/// A part: every rig's view and the ultrasound frames.
#[derive(Clone, Debug)]
pub struct Capture {
    /// The views, the first rig first.
    pub views: Vec<RigView>,
    /// The ultrasound frames (probe parts), in pose order.
    pub us: Vec<GreyFrame>,
}

fn grey(f: &GreyFrame) -> Result<GreyImage> {
    GreyImage::from_raw(f.width(), f.height(), f.data().to_vec())
        .map_err(|e| ExperimentError::stage("rendered frame", e))
}

/// Renders `plan`'s first `frames` frames (all with `None`); returns the view and the ultrasound frames.
pub fn render_view(
    lab: &Lab,
    plan: &PartPlan,
    frames: Option<usize>,
) -> Result<(RigView, Vec<GreyFrame>)> {
    let rays = RigRays::new(&plan.cams)?;
    let n = frames.unwrap_or(usize::MAX).min(Lab::frame_count(plan));
    let (mut images, mut truth, mut us) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        let f = lab.render_frame(plan, &rays, i)?;
        images.push(StereoImages {
            left: grey(&f.left)?,
            right: grey(&f.right)?,
        });
        truth.push(f.truth);
        us.extend(f.us);
    }
    Ok((
        RigView {
            plan: plan.clone(),
            images,
            truth,
        },
        us,
    ))
}

/// Records `job` with its rig and, at the same time, with the rigs in `also` (see the module doc).
pub fn record(
    lab: &Lab,
    job: &Job,
    also: &[&str],
    seed: u64,
    frames: Option<usize>,
) -> Result<Capture> {
    let plans = lab.plan_joint(job, also, seed)?;
    let mut views = Vec::with_capacity(plans.len());
    let mut us = Vec::new();
    for (k, plan) in plans.iter().enumerate() {
        let (view, frames_us) = render_view(lab, plan, frames)?;
        if k == 0 {
            us = frames_us;
        }
        views.push(view);
    }
    Ok(Capture { views, us })
}
