//! Quality gates of an ultrasound calibration: the signs that a calibration which converged is probably wrong,
//! so that `lusar calibrate ultrasound` never exits 0 silently with a bad matrix.
//!
//! # The gates ([`check_quality`])
//! - **Frames used:** fewer than [`MIN_USED_FRACTION`] of the *tracked* frames (those whose transforms are valid)
//!   segmented and used. The segmentation then rejects most of what the tracker saw: a parameter is off, and the
//!   few frames that pass are the ones where the wrong parameter happens to fit (a disc larger than the echoes
//!   keeps 4 of fCal 1.2's 188 frames, and the matrix from them is ~1 mm off).
//! - **Outliers:** more than [`MAX_OUTLIER_SHARE`] of the middle-wire points removed by the k-sigma rejection
//!   *and* grossly off: more than [`GROSS_ERROR_FACTOR`] times the kept points' trimmed error and more than
//!   [`GROSS_ERROR_MIN_MM`].
//!   Mislabelled wires (labels that disagree between frames) or a tracking fault make whole frames inconsistent,
//!   which shows as a large share of outliers rather than a few.
//! - **Validation:** the validation error (PLUS's 95 % trimmed PRE3D) above [`VALIDATION_RATIO`] times the
//!   calibration's and more than [`VALIDATION_MARGIN_MM`] above it. A calibration that explains its own frames but
//!   not others has fitted a systematic error (a mirrored image, a wrong phantom registration).
//! - **Spacing:** the calibrated spacing (`sqrt(sx sy)`, the isotropic equivalent) more than
//!   [`MAX_SPACING_MISMATCH`] from the segmentation's `ApproximateSpacingMmPerPixel`. The segmentation's pattern
//!   lengths assume that spacing: a calibration far from it was made from echoes labelled under wrong assumptions.
//!   Not applied with a known spacing (`--scale known`), which the solve does not estimate.
//!
//! Each finding carries its figures; the command prints them in one line and fails (exit 1) unless the user
//! accepts the result (`--accept`), in which case they are kept in the record.

use std::fmt;

use crate::calibration::{ScaleModel, WirePoint, reprojection_errors_3d};
use crate::pipeline::CalibrationReport;

/// Smallest share of the tracked calibration frames that must be used: half. The fCal 1.2 recording uses all 188
/// with the right settings; a share below half means the segmentation, not the scene, decides which frames count.
pub const MIN_USED_FRACTION: f64 = 0.5;

/// Largest share of the calibration points the outlier rejection may remove: a fifth. At k = 3 a Gaussian sample
/// loses 0.3 %; even heavy-tailed echo noise loses a few percent, so a fifth is a systematic fault.
pub const MAX_OUTLIER_SHARE: f64 = 0.2;

/// A rejected point counts against the outlier gate when its error is more than this many times the kept points'
/// trimmed mean error: a mislabelled wire puts a point millimetres to centimetres off (the wires are 5-25 mm apart),
/// while the k-sigma rejection on very precise data (the virtual lab: 0.08 mm) also removes a tail of honest points
/// a few tenths of a millimetre off, which say nothing about the calibration.
pub const GROSS_ERROR_FACTOR: f64 = 5.0;

/// ... and more than this (mm): below 1 mm a point agrees with the calibration to better than the accuracy the
/// application reports (the paper's best is 1.3 mm).
pub const GROSS_ERROR_MIN_MM: f64 = 1.0;

/// Largest ratio of the validation error to the calibration error (both PLUS's 95 % trimmed PRE3D). Held-out frames
/// of the same session typically give 1-1.5 times the calibration's error (fCal 1.2: 1.25 mm against 0.9 mm).
pub const VALIDATION_RATIO: f64 = 3.0;

/// The validation gate also needs the validation error this far (mm) above the calibration's, so that a very small
/// calibration error (a simulation, a few frames) does not fail the gate on a ratio of two small numbers.
pub const VALIDATION_MARGIN_MM: f64 = 0.5;

/// Largest relative difference between the calibrated isotropic spacing and the segmentation's: 15 %, about the
/// line-length tolerance's relative width on a 25-30 mm N (4 mm), beyond which a correct segmentation could not have
/// labelled the frames.
pub const MAX_SPACING_MISMATCH: f64 = 0.15;

/// Which gate a finding comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gate {
    /// Too few of the tracked frames used.
    FramesUsed,
    /// Too many points removed as outliers.
    Outliers,
    /// Validation error far above the calibration error.
    Validation,
    /// Calibrated spacing far from the segmentation's.
    Spacing,
}

/// One failed gate with its figures.
#[derive(Debug, Clone, PartialEq)]
pub struct QualityFinding {
    /// The gate.
    pub gate: Gate,
    /// What was measured against what limit, for people.
    pub message: String,
}

impl fmt::Display for QualityFinding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// The gates a report fails (see the module docs); empty when it passes them all.
pub fn check_quality(report: &CalibrationReport, scale_model: ScaleModel) -> Vec<QualityFinding> {
    let mut out = Vec::new();
    let obs = &report.calibration;
    let tracked = obs.frames.saturating_sub(obs.untracked);
    if tracked > 0 && (obs.used_frames as f64) < MIN_USED_FRACTION * tracked as f64 {
        out.push(QualityFinding {
            gate: Gate::FramesUsed,
            message: format!(
                "only {} of {tracked} tracked calibration frames were segmented ({:.0} %, at least {:.0} % \
                 expected): {}",
                obs.used_frames,
                100.0 * obs.used_frames as f64 / tracked as f64,
                100.0 * MIN_USED_FRACTION,
                obs.rejections
                    .suggestion()
                    .unwrap_or_else(|| "see the rejected frames' reasons".to_string())
            ),
        });
    }
    let points = report.kept.len();
    let removed: Vec<WirePoint> = report
        .calibration
        .points
        .iter()
        .zip(&report.kept)
        .filter(|(_, k)| !**k)
        .map(|(p, _)| p.clone())
        .collect();
    let gross_mm =
        (GROSS_ERROR_FACTOR * report.calibration_error.trimmed_mean).max(GROSS_ERROR_MIN_MM);
    let gross = reprojection_errors_3d(&report.refined.calibration, &removed)
        .into_iter()
        .filter(|e| !(*e <= gross_mm))
        .count();
    if points > 0 && gross as f64 > MAX_OUTLIER_SHARE * points as f64 {
        out.push(QualityFinding {
            gate: Gate::Outliers,
            message: format!(
                "{gross} of {points} calibration points are gross outliers, more than {gross_mm:.2} mm off ({:.0} \
                 %, at most {:.0} % expected): wires mislabelled in some frames, or a tracking fault",
                100.0 * gross as f64 / points as f64,
                100.0 * MAX_OUTLIER_SHARE
            ),
        });
    }
    if let Some(v) = &report.validation_error {
        let c = report.calibration_error.trimmed_mean;
        let e = v.trimmed_mean;
        if e > VALIDATION_RATIO * c && e > c + VALIDATION_MARGIN_MM {
            out.push(QualityFinding {
                gate: Gate::Validation,
                message: format!(
                    "validation error {e:.2} mm is {:.1} times the calibration's {c:.2} mm (at most \
                     {VALIDATION_RATIO} expected): the calibration fits a systematic error of its own frames",
                    e / c.max(f64::MIN_POSITIVE)
                ),
            });
        }
    }
    if scale_model != ScaleModel::Known {
        let [sx, sy] = report.refined.calibration.spacing_mm;
        let calibrated = (sx * sy).abs().sqrt();
        let assumed = report.segmentation.spacing_mm_per_px;
        let mismatch = (calibrated / assumed - 1.0).abs();
        if !(mismatch <= MAX_SPACING_MISMATCH) {
            out.push(QualityFinding {
                gate: Gate::Spacing,
                message: format!(
                    "calibrated spacing {calibrated:.4} mm/pixel is {:.0} % from the segmentation's \
                     ApproximateSpacingMmPerPixel {assumed:.4} (at most {:.0} % expected): the echoes were labelled \
                     under a wrong spacing",
                    100.0 * mismatch,
                    100.0 * MAX_SPACING_MISMATCH
                ),
            });
        }
    }
    out
}
