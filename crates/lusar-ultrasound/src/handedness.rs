//! Whether the echoes say a sequence's frames are mirrored left-right relative to the orientation they declare.
//!
//! # Why the echoes can tell
//! The segmentation labels the three echoes of an N in MF order (wire 1 at the marked side, the larger x). A
//! frame mirrored left-right but declared MF (a lying header) still segments, but wires 1 and 3 of every N swap:
//! the middle echo's ratio `r = |p2 - p1| / |p3 - p1|` becomes `1 - r`, so the middle-wire point is placed on the
//! other half of the diagonal wire, up to the N's width away. No single `probe_from_image` fits those points with
//! the tracking, and the calibration error is many times that of the right handedness (on the fCal 1.2 recording
//! 1.15 mm as recorded against 11.7 mm mirrored, measured 2026-12-18). The handedness of the N (the diagonal's
//! direction relative to the two parallel wires, seen as the middle echo's motion along the tracked sweep) is what
//! decides.
//!
//! # The test
//! [`check_handedness`] compares the calibration of the sequence as declared with one of its frames mirrored
//! (`x' = (W - 1) - x`, every frame; same options, no validation): the 95% trimmed PRE3D of the calibration points.
//! The sequence is judged mirrored when the mirrored reading fits at least [`MIRROR_EVIDENCE_RATIO`] times better.

use std::path::Path;

use crate::config::DeviceSet;
use crate::pipeline::{CalibrationReport, PipelineOptions, calibrate};
use crate::sequence::Sequence;
use crate::sequence::orientation::flip_frames;

/// How many times lower the mirrored reading's calibration error must be to call a sequence mirrored. The wrong
/// handedness moves middle-wire points by up to the N's width (about ten times the typical 1 mm error); a factor of
/// 3 keeps the noise of a correct calibration (errors of the two readings of the same order when neither fits)
/// from deciding.
pub const MIRROR_EVIDENCE_RATIO: f64 = 3.0;

/// The two readings' calibration errors.
#[derive(Debug, Clone, PartialEq)]
pub struct HandednessCheck {
    /// 95% trimmed PRE3D (mm) of the calibration as declared.
    pub as_declared_mm: f64,
    /// 95% trimmed PRE3D (mm) of the calibration of the mirrored frames; `None` when they could not be calibrated.
    pub mirrored_mm: Option<f64>,
}

impl HandednessCheck {
    /// `true` when the mirrored reading fits [`MIRROR_EVIDENCE_RATIO`] times better: the header's orientation is
    /// wrong about the left-right direction.
    pub fn mirrored(&self) -> bool {
        self.mirrored_mm
            .is_some_and(|m| m * MIRROR_EVIDENCE_RATIO < self.as_declared_mm)
    }
}

/// Compares `as_declared` (the calibration of `calibration` as declared, with `options`) with a calibration of the
/// frames mirrored left-right (see the module docs). `source` names the device set in errors. A mirrored reading
/// that cannot be calibrated is `mirrored_mm = None`.
pub fn check_handedness(
    device_set: &DeviceSet,
    source: &Path,
    calibration: &Sequence,
    as_declared: &CalibrationReport,
    options: &PipelineOptions,
) -> HandednessCheck {
    let mut mirrored = calibration.clone();
    flip_frames(&mut mirrored, true, false);
    let mirrored_mm = calibrate(device_set, source, &mirrored, None, options)
        .ok()
        .map(|r| r.calibration_error.trimmed_mean);
    HandednessCheck {
        as_declared_mm: as_declared.calibration_error.trimmed_mean,
        mirrored_mm,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratio_decides() {
        let c = |a, m| HandednessCheck {
            as_declared_mm: a,
            mirrored_mm: m,
        };
        assert!(c(14.0, Some(1.2)).mirrored());
        assert!(!c(1.2, Some(14.0)).mirrored());
        assert!(!c(2.0, Some(1.0)).mirrored());
        assert!(!c(14.0, None).mirrored());
    }
}
