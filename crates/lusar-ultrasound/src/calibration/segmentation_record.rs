//! The segmentation part of an ultrasound calibration record: the settings used, what the tuning changed, why
//! the segmentation rejected frames, and the quality gates a result was accepted past.
//!
//! Written into the calibration file as the optional field `segmentation` (absent in files from before it, so
//! version 1 is kept): `settings` (PLUS's `Segmentation` attribute names and the values used), `tuned` (whether
//! the tuning ran), `changes` (`parameter`, `hint`, `tuned`, `reason`: the values to write back into the PLUS
//! config), `calibration_rejections` and `validation_rejections` (`rejected` frames, `by_rule`: `parameter`,
//! `frames`, `worst`; `other`: `reason`, `frames`; `suggestion`). The optional `quality_warnings` (the record's
//! own field) lists the gates a result failed and was kept past with `--accept`.

use serde::{Deserialize, Serialize};

use crate::pipeline::CalibrationReport;
use crate::segmentation::SegmentationConfig;
use crate::segmentation::diagnosis::RejectionSummary;

/// One setting: PLUS's attribute name and the value used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettingRecord {
    /// PLUS's `Segmentation` attribute name.
    pub parameter: String,
    /// The value used.
    pub value: f64,
}

/// One value the tuning changed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TunedValueRecord {
    /// PLUS's attribute name.
    pub parameter: String,
    /// The device set's value.
    pub hint: f64,
    /// The value used.
    pub tuned: f64,
    /// Why, with the figures.
    pub reason: String,
}

/// Frames one rule rejected.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RuleCountRecord {
    /// The PLUS attribute that sets the rule's limit.
    pub parameter: String,
    /// Frames whose closest miss was this rule.
    pub frames: usize,
    /// The worst of them, for people ("angle between lines 12.40°, tolerance 10.00° (AngleToleranceDegrees)").
    pub worst: String,
}

/// Frames rejected for a reason no pattern rule explains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OtherRejectionRecord {
    /// The reason.
    pub reason: String,
    /// Frames.
    pub frames: usize,
}

/// The segmentation's rejections over one sequence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RejectionRecord {
    /// Frames the segmentation rejected.
    pub rejected: usize,
    /// Per rule, most frames first.
    pub by_rule: Vec<RuleCountRecord>,
    /// Reasons no rule explains.
    pub other: Vec<OtherRejectionRecord>,
    /// The suggested change, if any.
    pub suggestion: Option<String>,
}

impl From<&RejectionSummary> for RejectionRecord {
    fn from(s: &RejectionSummary) -> Self {
        RejectionRecord {
            rejected: s.rejected,
            by_rule: s
                .by_rule
                .iter()
                .map(|(rule, n, worst)| RuleCountRecord {
                    parameter: rule.parameter().to_string(),
                    frames: *n,
                    worst: worst.to_string(),
                })
                .collect(),
            other: s
                .other
                .iter()
                .map(|(reason, n)| OtherRejectionRecord {
                    reason: reason.clone(),
                    frames: *n,
                })
                .collect(),
            suggestion: s.suggestion(),
        }
    }
}

/// The segmentation of a calibration: settings, tuning and rejections.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentationRecord {
    /// The settings used, by PLUS attribute name.
    pub settings: Vec<SettingRecord>,
    /// Whether the tuning ran.
    pub tuned: bool,
    /// The values the tuning changed (empty when none, or when it did not run).
    pub changes: Vec<TunedValueRecord>,
    /// Rejections over the calibration sequence.
    pub calibration_rejections: RejectionRecord,
    /// Rejections over the validation sequence, if one was given.
    pub validation_rejections: Option<RejectionRecord>,
}

/// The settings of `c` a user can write back into a PLUS `Segmentation` element.
pub fn settings_of(c: &SegmentationConfig) -> Vec<SettingRecord> {
    [
        ("ApproximateSpacingMmPerPixel", c.spacing_mm_per_px),
        ("MorphologicalOpeningCircleRadiusMm", c.disc_radius_mm),
        ("MorphologicalOpeningBarSizeMm", c.bar_size_mm),
        ("ThresholdImagePercent", c.threshold_percent),
        (
            "CollinearPointsMaxDistanceFromLineMm",
            c.collinear_max_distance_mm,
        ),
        (
            "MaxLinePairDistanceErrorPercent",
            c.line_pair_distance_error_percent,
        ),
        ("AngleToleranceDegrees", c.angle_tolerance_deg),
        ("MinThetaDegrees", c.min_theta_deg),
        ("MaxThetaDegrees", c.max_theta_deg),
        ("MaxLineShiftMm", c.max_line_shift_mm),
    ]
    .into_iter()
    .map(|(p, v)| SettingRecord {
        parameter: p.to_string(),
        value: v,
    })
    .collect()
}

impl SegmentationRecord {
    /// The record of a pipeline report.
    pub fn from_report(report: &CalibrationReport) -> Self {
        SegmentationRecord {
            settings: settings_of(&report.segmentation),
            tuned: report.tuning.is_some(),
            changes: report
                .tuning
                .iter()
                .flat_map(|t| &t.changes)
                .map(|c| TunedValueRecord {
                    parameter: c.parameter.to_string(),
                    hint: c.hint,
                    tuned: c.tuned,
                    reason: c.reason.clone(),
                })
                .collect(),
            calibration_rejections: (&report.calibration.rejections).into(),
            validation_rejections: report.validation.as_ref().map(|v| (&v.rejections).into()),
        }
    }
}
