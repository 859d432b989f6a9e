//! The per-frame focus record of a tracked sequence (`focus` of a frame, written when `lusar track` runs with a
//! calibration library): the chosen setting, its score and tests, the stale flag, every setting's score.
//! Field meanings: `docs/formats.md` ("Tracked pose sequence", `focus`) and [`crate::focus_score`].

use serde::{Deserialize, Serialize};

use crate::calibration_library::CalibrationLibrary;
use crate::focus_refine::ChannelOffsetEstimate;
use crate::focus_score::{FocusOutcome, SettingScore};
use crate::focus_select::FocusDecision;

/// One setting's score in a frame's focus record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettingBrief {
    /// The setting's name.
    pub name: String,
    /// Its score `ℓ = −½ T_fit` (null when its fit failed).
    pub log_likelihood: Option<f64>,
    /// Its combined p-value (null when its fit failed).
    pub p_value: Option<f64>,
}

/// The focus part of one tracked frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FocusRecord {
    /// The chosen setting's name (null before the first scored frame).
    pub setting: Option<String>,
    /// Its focus distance (mm).
    pub focus_mm: Option<f64>,
    /// Whether no setting fits this frame (null when the frame could not be scored).
    pub stale: Option<bool>,
    /// Whether the choice changed at this frame.
    pub switched: bool,
    /// Why the frame could not be scored (null when it was).
    pub reason: Option<String>,
    /// The chosen setting's score `ℓ = −½ T_fit`.
    pub log_likelihood: Option<f64>,
    /// Its combined p-value (Bonferroni over the scale and epipolar tests).
    pub p_value: Option<f64>,
    /// Its `T_fit` and degrees of freedom.
    pub chi2_fit: Option<f64>,
    /// Degrees of freedom of `chi2_fit`.
    pub dof_fit: Option<usize>,
    /// The square size the images imply under the chosen setting (mm).
    pub square_mm: Option<f64>,
    /// Its standard deviation (mm; corner noise and shared offsets).
    pub square_sd_mm: Option<f64>,
    /// `T_scale` (1 degree of freedom).
    pub chi2_scale: Option<f64>,
    /// The mean signed epipolar distance of the stereo pairs (px) and its standard deviation.
    pub epipolar_offset_px: Option<f64>,
    /// Standard deviation of `epipolar_offset_px` (px).
    pub epipolar_offset_sd_px: Option<f64>,
    /// `T_epi` (1 degree of freedom).
    pub chi2_epipolar: Option<f64>,
    /// The corner noise σ̂ estimated from the frame's residuals under the chosen setting (px per axis).
    pub residual_sigma_px: Option<f64>,
    /// The CUSUM evidence (nats) of the strongest challenger.
    pub challenger_evidence: f64,
    /// Every setting's score, in the library's order (empty when the frame could not be scored).
    pub scores: Vec<SettingBrief>,
    /// The online refinement of the chosen setting so far ([`crate::focus_refine`]): the correction of the right
    /// camera's principal point x (px), null before a frame was scored under it.
    pub refined_right_cx_offset_px: Option<f64>,
    /// Its standard deviation (px).
    pub refined_right_cx_offset_sd_px: Option<f64>,
    /// Frames it is estimated from.
    pub refined_frames: usize,
}

impl FocusRecord {
    /// The record of one frame from its scores, the selector's decision and the refinement of the chosen setting
    /// so far (`None` when not refined).
    pub fn new(
        library: &CalibrationLibrary,
        outcome: &FocusOutcome,
        decision: &FocusDecision,
        refined: Option<&ChannelOffsetEstimate>,
    ) -> Self {
        let refined = refined.filter(|r| Some(r.setting) == decision.setting);
        let chosen = decision.setting.and_then(|i| library.settings().get(i));
        let (reason, score, square, scores): (_, Option<&SettingScore>, _, _) = match outcome {
            FocusOutcome::NotScored(why) => (Some(why.to_string()), None, None, Vec::new()),
            FocusOutcome::Scored(s) => {
                let score = decision
                    .setting
                    .and_then(|i| s.settings.get(i))
                    .and_then(|x| x.as_ref());
                let briefs = library
                    .settings()
                    .iter()
                    .zip(&s.settings)
                    .map(|(set, sc)| SettingBrief {
                        name: set.name.clone(),
                        log_likelihood: sc.as_ref().map(|x| x.log_likelihood),
                        p_value: sc.as_ref().map(|x| x.p_value),
                    })
                    .collect();
                (None, score, Some(s.model_square_mm), briefs)
            }
        };
        Self {
            setting: chosen.map(|c| c.name.clone()),
            focus_mm: chosen.map(|c| c.focus_mm),
            stale: decision.stale,
            switched: decision.switched,
            reason,
            log_likelihood: score.map(|s| s.log_likelihood),
            p_value: score.map(|s| s.p_value),
            chi2_fit: score.map(|s| s.chi2_fit),
            dof_fit: score.map(|s| s.dof_fit),
            square_mm: score.zip(square).map(|(s, q)| q * s.scale),
            square_sd_mm: score.zip(square).map(|(s, q)| q * s.scale * s.scale_sd),
            chi2_scale: score.map(|s| s.chi2_scale),
            epipolar_offset_px: score.map(|s| s.epipolar_offset_px),
            epipolar_offset_sd_px: score.map(|s| s.epipolar_offset_sd_px),
            chi2_epipolar: score.map(|s| s.chi2_epipolar),
            residual_sigma_px: score.map(|s| s.residual_sigma_px),
            challenger_evidence: decision.challenger_evidence,
            scores,
            refined_right_cx_offset_px: refined.map(|r| r.right_cx_offset_px),
            refined_right_cx_offset_sd_px: refined.map(|r| r.sd_px),
            refined_frames: refined.map_or(0, |r| r.frames),
        }
    }
}
