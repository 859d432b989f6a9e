//! Tracking over a sequence of stereo frames: detect (in a predicted region first), then estimate the pose.
//!
//! ## Prediction
//! From the last tracked poses `T_{t-1}`, `T_{t-2}` (`camera_from_probe`):
//! - [`Prediction::ConstantPosition`]: `T̂_t = T_{t-1}`;
//! - [`Prediction::ConstantVelocity`]: `T̂_t = Δ T_{t-1}` with `Δ = T_{t-1} T_{t-2}⁻¹` (the last frame-to-frame motion,
//!   in the camera frame), or constant position after one tracked frame.
//!
//! A frame that is not tracked clears the history, so the next frame is searched in the whole image. The prediction
//! only chooses where to look first; [`crate::detect`] vetoes any detection whose ids disagree with it and falls
//! back to the whole image, so a prediction never makes an id.

use lusar_camera::StereoRig;
use lusar_models::marker::ProbeMarker;
use lusar_vision::GreyImage;
use nalgebra::Isometry3;

use crate::detect::{DetectConfig, SearchReport, detect_marker};
use crate::error::Result;
use crate::observation::MarkerObservations;
use crate::pose::{PoseConfig, PoseOutcome, estimate_pose};

/// How the next pose is predicted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prediction {
    /// No prediction: every frame is searched in the whole image.
    None,
    /// The last pose.
    ConstantPosition,
    /// The last pose moved by the last frame-to-frame motion.
    ConstantVelocity,
}

/// Options of the tracker.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackerConfig {
    /// The pose estimator. Default `PoseConfig::default()`.
    pub pose: PoseConfig,
    /// The marker search. Default `DetectConfig::default()`.
    pub detect: DetectConfig,
    /// The motion model. Default [`Prediction::ConstantVelocity`] (the probe moves smoothly at video rate).
    pub prediction: Prediction,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            pose: PoseConfig::default(),
            detect: DetectConfig::default(),
            prediction: Prediction::ConstantVelocity,
        }
    }
}

/// The result of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameResult {
    /// The pose, or why there is none.
    pub outcome: PoseOutcome,
    /// What was detected.
    pub observations: MarkerObservations,
    /// How the images were searched.
    pub search: SearchReport,
    /// The prediction used, if any.
    pub predicted: Option<Isometry3<f64>>,
}

/// One stereo frame without history: detect in the whole images, estimate the pose.
pub fn track_frame(
    rig: &StereoRig,
    marker: &ProbeMarker,
    left: &GreyImage,
    right: &GreyImage,
    config: &TrackerConfig,
) -> Result<FrameResult> {
    let (observations, search) = detect_marker(rig, marker, left, right, None, &config.detect)?;
    let outcome = estimate_pose(rig, marker, &observations, &config.pose)?;
    Ok(FrameResult {
        outcome,
        observations,
        search,
        predicted: None,
    })
}

/// A tracker over frames (see the module documentation).
#[derive(Clone, Debug)]
pub struct Tracker {
    rig: StereoRig,
    marker: ProbeMarker,
    config: TrackerConfig,
    /// The last tracked poses, newest last (at most two).
    history: Vec<Isometry3<f64>>,
}

impl Tracker {
    /// A tracker, with the marker and the configuration checked.
    pub fn new(rig: StereoRig, marker: ProbeMarker, config: TrackerConfig) -> Result<Self> {
        marker.validate()?;
        config.pose.validate()?;
        for f in &marker.faces {
            crate::detect::strip_spec(f)?;
        }
        Ok(Tracker {
            rig,
            marker,
            config,
            history: Vec::new(),
        })
    }

    /// The predicted pose of the next frame, if the motion model and the history give one.
    pub fn predict(&self) -> Option<Isometry3<f64>> {
        let last = *self.history.last()?;
        match self.config.prediction {
            Prediction::None => None,
            Prediction::ConstantPosition => Some(last),
            Prediction::ConstantVelocity => Some(match self.history.len() {
                n if n >= 2 => {
                    let prev = self.history[n - 2];
                    last * prev.inverse() * last
                }
                _ => last,
            }),
        }
    }

    /// Replaces the rig (another focus setting was chosen, `crate::focus_select`); the motion history is kept (the
    /// poses are in the left camera's frame under either calibration, and only choose where to search).
    pub fn set_rig(&mut self, rig: StereoRig) {
        self.rig = rig;
    }

    /// The rig in use.
    pub fn rig(&self) -> &StereoRig {
        &self.rig
    }

    /// Replaces the history by one pose (e.g. the pose of a frame tracked elsewhere), or clears it with `None`.
    pub fn set_last_pose(&mut self, pose: Option<Isometry3<f64>>) {
        self.history = pose.into_iter().collect();
    }

    /// Tracks one stereo frame.
    pub fn track(&mut self, left: &GreyImage, right: &GreyImage) -> Result<FrameResult> {
        let predicted = self.predict();
        let (observations, search) = detect_marker(
            &self.rig,
            &self.marker,
            left,
            right,
            predicted.as_ref(),
            &self.config.detect,
        )?;
        let outcome = estimate_pose(&self.rig, &self.marker, &observations, &self.config.pose)?;
        match &outcome {
            PoseOutcome::Tracked(p) => {
                self.history.push(p.camera_from_probe);
                if self.history.len() > 2 {
                    self.history.remove(0);
                }
            }
            PoseOutcome::NotTracked(_) => self.history.clear(),
        }
        Ok(FrameResult {
            outcome,
            observations,
            search,
            predicted,
        })
    }
}
