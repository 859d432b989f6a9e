//! Tracking the probe in every stereo frame of a part with a rig's calibration: the marker's saddle points found
//! once per frame (`lusar_tracking::track_frame`, no motion prediction: the study's poses are independent), then
//! the pose estimated from the same detections by both methods: triangulate + register (the paper) and stereo
//! reprojection (lusar's), so the two differ only in the estimator.

use lusar_camera::StereoRig;
use lusar_models::ProbeMarker;
use lusar_tracking::observation::MarkerObservations;
use lusar_tracking::{
    PoseConfig, PoseEstimate, PoseMethod, Prediction, TrackerConfig, estimate_pose, track_frame,
};
use rayon::prelude::*;

use crate::error::{ExperimentError, Result};
use crate::study::capture::StereoImages;

/// The two pose methods, in the order of [`FramePoses::by_method`].
pub const METHODS: [PoseMethod; 2] = [
    PoseMethod::TriangulateRegister,
    PoseMethod::StereoReprojection,
];

/// One frame's poses, `None` where the method did not track it.
#[derive(Clone, Debug)]
pub struct FramePoses {
    /// Indexed as [`METHODS`].
    pub by_method: [Option<PoseEstimate>; 2],
    /// The marker's corners found in the frame (what both poses were estimated from).
    pub observations: MarkerObservations,
}

impl FramePoses {
    /// The pose of `method`.
    pub fn pose(&self, method: PoseMethod) -> Option<&PoseEstimate> {
        let k = METHODS.iter().position(|m| *m == method)?;
        self.by_method[k].as_ref()
    }
}

/// Tracks every frame of `images` with `rig` (see the module doc); frames in parallel.
pub fn track_frames(
    rig: &StereoRig,
    marker: &ProbeMarker,
    images: &[StereoImages],
    stage: &str,
) -> Result<Vec<FramePoses>> {
    let config = TrackerConfig {
        pose: PoseConfig {
            method: PoseMethod::TriangulateRegister,
            ..PoseConfig::default()
        },
        prediction: Prediction::None,
        ..TrackerConfig::default()
    };
    let optimal = PoseConfig {
        method: PoseMethod::StereoReprojection,
        ..PoseConfig::default()
    };
    images
        .par_iter()
        .map(|s| {
            let r = track_frame(rig, marker, &s.left, &s.right, &config)
                .map_err(|e| ExperimentError::stage(stage, e))?;
            let sr = estimate_pose(rig, marker, &r.observations, &optimal)
                .map_err(|e| ExperimentError::stage(stage, e))?;
            Ok(FramePoses {
                by_method: [r.outcome.pose().cloned(), sr.pose().cloned()],
                observations: r.observations,
            })
        })
        .collect()
}

/// The poses of already tracked frames re-estimated by `method` from their corners with another calibration of the
/// same rig (the bundle adjustment's, see `us::GroupResult`); `None` where it does not track.
pub fn retrack(
    rig: &StereoRig,
    marker: &ProbeMarker,
    frames: &[FramePoses],
    method: PoseMethod,
) -> Result<Vec<Option<PoseEstimate>>> {
    let config = PoseConfig {
        method,
        ..PoseConfig::default()
    };
    frames
        .iter()
        .map(|f| {
            let out = estimate_pose(rig, marker, &f.observations, &config)
                .map_err(|e| ExperimentError::stage("tracking with the adjusted rig", e))?;
            Ok(out.pose().cloned())
        })
        .collect()
}
