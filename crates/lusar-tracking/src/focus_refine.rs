//! Refining a pre-calibrated setting online from the marker: the channels' relative offset, starting from the
//! nearest setting, with its uncertainty.
//!
//! ## What is refined, and why only that
//! A refocus changes the focal lengths (a zoom), the principal points (both channels alike) and their difference
//! (`docs/virtual-lab.md`, "Focus change"). From a rigid marker of known size the first two are nearly invisible: a
//! common zoom rescales the depth the pair implies and the size the image implies alike, and a common principal-point
//! move is a small rotation of the rig, absorbed by the pose. They also do little harm (a zoom by 1 % moves a 160 mm
//! point by ~1.6 mm along the ray, the rest less). The channels' *relative* offset is what the marker measures
//! precisely (it is the disparity direction) and what does the harm (1 px is ~9 mm of depth at 160 mm). So one
//! parameter is refined: a correction `δ` of the right camera's principal point x.
//!
//! ## Estimate
//! Each scored frame gives, under the setting in use, `δ̂_t` with standard deviation `s_t`
//! ([`crate::focus_score`]: one Gauss-Newton step from the rigid fit, reduced against the pose). The frames' errors
//! are independent (the noise, and the shared offsets, are drawn per frame), so the estimate is the inverse-variance
//! mean `δ̄ = Σ δ̂_t / s_t² / Σ 1/s_t²` with standard deviation `(Σ 1/s_t²)^{-1/2}`. The first-order step is exact
//! to `O(δ²)` of the pose's nonlinearity: for offsets of a pixel or two, far below the pose's curvature scale.
//! Changing the setting in use restarts the estimate.

use lusar_camera::{CameraModel, StereoRig};

use crate::calibration_library::CalibrationLibrary;
use crate::error::Result;
use crate::focus_score::FrameFocusScores;

/// The refined channel offset of one setting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelOffsetEstimate {
    /// The setting it refines (index in the library).
    pub setting: usize,
    /// The correction of the right camera's principal point x (px).
    pub right_cx_offset_px: f64,
    /// Its standard deviation (px).
    pub sd_px: f64,
    /// Frames used.
    pub frames: usize,
}

/// Accumulates the per-frame channel offsets of the setting in use (see the module documentation).
#[derive(Clone, Debug, Default)]
pub struct ChannelOffsetRefiner {
    setting: Option<usize>,
    weight: f64,
    weighted_sum: f64,
    frames: usize,
}

impl ChannelOffsetRefiner {
    /// An empty refiner.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one frame's estimate under `setting` (the one in use); a different setting than before restarts.
    /// Frames where that setting's fit failed add nothing.
    pub fn update(&mut self, scores: &FrameFocusScores, setting: usize) {
        if self.setting != Some(setting) {
            *self = Self {
                setting: Some(setting),
                ..Self::default()
            };
        }
        let Some(Some(s)) = scores.settings.get(setting) else {
            return;
        };
        let sd = s.right_cx_offset_sd_px;
        if !(sd > 0.0 && sd.is_finite() && s.right_cx_offset_px.is_finite()) {
            return;
        }
        let w = 1.0 / (sd * sd);
        self.weight += w;
        self.weighted_sum += w * s.right_cx_offset_px;
        self.frames += 1;
    }

    /// The estimate so far (`None` before a frame was added).
    pub fn estimate(&self) -> Option<ChannelOffsetEstimate> {
        let setting = self.setting?;
        (self.frames > 0 && self.weight > 0.0).then(|| ChannelOffsetEstimate {
            setting,
            right_cx_offset_px: self.weighted_sum / self.weight,
            sd_px: self.weight.sqrt().recip(),
            frames: self.frames,
        })
    }
}

impl ChannelOffsetEstimate {
    /// The refined rig: the setting's rig with the right camera's principal point x moved by the estimate.
    pub fn refined_rig(&self, library: &CalibrationLibrary) -> Result<Option<StereoRig>> {
        let Some(setting) = library.settings().get(self.setting) else {
            return Ok(None);
        };
        let rig = &setting.rig;
        let r = &rig.right;
        let right = CameraModel::new(
            r.width(),
            r.height(),
            r.fx(),
            r.fy(),
            r.cx() + self.right_cx_offset_px,
            r.cy(),
            r.skew(),
            *r.distortion(),
        )?;
        Ok(Some(StereoRig::new(
            rig.left.clone(),
            right,
            rig.right_from_left,
        )?))
    }
}
