//! Table 3 with the focus setting chosen automatically from the probe's own marker (issue 15; the paper's future
//! work).
//!
//! The refocused poses are scored frame by frame against a library of the two pre-calibrated settings (the narrow
//! rig's 100 mm and 160 mm calibrations, `lusar_tracking::CalibrationLibrary`), from the marker corners found with
//! the stale (100 mm) calibration, which is what a system that does not know the focus starts with. The selector
//! (`lusar_tracking::FocusSelector`: Page's CUSUM of the log-likelihood gains, switching at `ln 1000`) picks the
//! setting; each frame's pose is then the chosen setting's tracking of that frame; a frame before the first scored
//! one has no setting and is left out. The stale test (`lusar_tracking::focus_score`: the marker's scale and the
//! epipolar offset against their expected spread, α = 10⁻³) is run twice: with both settings (a flag is then a
//! false alarm, since the 160 mm setting is right) and with the 100 mm setting alone (every frame is then stale: a
//! flag is a detection). The interlaced narrow rig's field jitter enters the tests' shared per-image offset σ_b
//! (`field_jitter_px / √2` in quadrature with the renders' own 0.055 px).

use lusar_camera::StereoCalibration;
use lusar_models::ProbeMarker;
use lusar_tracking::focus_score::DEFAULT_SHARED_OFFSET_SIGMA_PX;
use lusar_tracking::{
    CalibrationLibrary, FocusConfig, FocusOutcome, FocusSelector, score_settings,
};
use serde::Serialize;

use crate::error::{ExperimentError, Result};
use crate::study::track::FramePoses;

/// What the automatic selection did over the refocused poses.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FocusSelectionSummary {
    /// Frames.
    pub frames: usize,
    /// Frames with enough of the marker to score.
    pub scored: usize,
    /// Frames given the right (refocused) setting.
    pub picked_right: usize,
    /// Frames given the stale setting.
    pub picked_stale: usize,
    /// Scored frames flagged stale with both settings in the library (false alarms).
    pub false_alarms: usize,
    /// Frames scored with the stale setting alone.
    pub scored_stale_only: usize,
    /// Of those, frames flagged stale (detections).
    pub flagged_stale_only: usize,
}

fn library(settings: &[(&str, f64, &StereoCalibration)]) -> Result<CalibrationLibrary> {
    let mut v = Vec::new();
    for (name, focus_mm, c) in settings {
        let record = c
            .to_record("lusar experiment paper", None)
            .map_err(|e| ExperimentError::stage("focus library", e))?;
        v.push(((*name).to_string(), *focus_mm, record));
    }
    CalibrationLibrary::new(v).map_err(|e| ExperimentError::stage("focus library", e))
}

/// Chooses a setting per frame (see the module doc): `stale` and `right` are the two calibrations with their focus
/// distances, `frames` the refocused poses tracked with the stale one (their corners are what is scored). Returns
/// per frame `Some(false)` for the stale setting, `Some(true)` for the right one, `None` before the first scored
/// frame; and the summary.
pub fn select(
    stale: (&str, f64, &StereoCalibration),
    right: (&str, f64, &StereoCalibration),
    marker: &ProbeMarker,
    frames: &[FramePoses],
    field_jitter_px: f64,
) -> Result<(Vec<Option<bool>>, FocusSelectionSummary)> {
    let both = library(&[stale, right])?;
    let alone = library(&[stale])?;
    // An interlaced camera's two fields each shift by the line-sync jitter (σ_j px along x): an image's mean offset
    // is σ_j/√2, shared by all its corners, on top of the renders' own shared offset. A user of such a scope sets
    // this from its video standard; the study knows it from its error model.
    let jitter = field_jitter_px / std::f64::consts::SQRT_2;
    let config = FocusConfig {
        shared_offset_sigma_px: DEFAULT_SHARED_OFFSET_SIGMA_PX.hypot(jitter),
        ..FocusConfig::default()
    };
    let mut selector = FocusSelector::new(&both, &config)
        .map_err(|e| ExperimentError::stage("focus selector", e))?;
    let right_index = both.position(right.0).ok_or_else(|| {
        ExperimentError::failed("focus library", "the refocused setting is missing")
    })?;
    let mut summary = FocusSelectionSummary {
        frames: frames.len(),
        ..Default::default()
    };
    let mut chosen = Vec::with_capacity(frames.len());
    for f in frames {
        let outcome = score_settings(&both, marker, &f.observations, &config)
            .map_err(|e| ExperimentError::stage("scoring the focus settings", e))?;
        if let FocusOutcome::Scored(s) = &outcome {
            summary.scored += 1;
            summary.false_alarms += usize::from(s.stale());
        }
        let decision = selector.update(&outcome);
        let pick = decision.setting.map(|k| k == right_index);
        match pick {
            Some(true) => summary.picked_right += 1,
            Some(false) => summary.picked_stale += 1,
            None => {}
        }
        chosen.push(pick);
        if let FocusOutcome::Scored(s) = score_settings(&alone, marker, &f.observations, &config)
            .map_err(|e| ExperimentError::stage("scoring the stale setting", e))?
        {
            summary.scored_stale_only += 1;
            summary.flagged_stale_only += usize::from(s.stale());
        }
    }
    Ok((chosen, summary))
}
