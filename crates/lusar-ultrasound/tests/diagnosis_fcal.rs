//! Why frames were rejected, and the quality gates, on PLUS's real fCal 1.2 recording: a deliberately wrong
//! `AngleToleranceDegrees` gives a rejection summary naming that tolerance (and the tuning repairs it); the correct
//! config passes every gate; a disc larger than the echoes (4 of 188 frames used) fails the frames-used gate; a
//! phantom definition with two wires swapped fails the gross-outlier gate.

use lusar_ultrasound::calibration::ScaleModel;
use lusar_ultrasound::quality::{Gate, check_quality};
use lusar_ultrasound::segmentation::diagnosis::Rule;

mod common;

#[test]
fn a_wrong_angle_tolerance_is_named_and_tuned_and_the_gates_judge() {
    let Some((config, set, cal, val)) = common::fcal() else {
        return;
    };
    let correct = common::calibrate_tuned(&set, &config, &cal, &val, false);
    assert_eq!(correct.calibration.rejections.rejected, 0);
    let findings = check_quality(&correct, ScaleModel::Anisotropic);
    assert!(findings.is_empty(), "the correct config fails {findings:?}");

    // 0.5° instead of PLUS's 10°: the fCal lines are up to 1.1° apart.
    let mut tight = set.clone();
    let mut p = set.segmentation.clone().unwrap();
    p.angle_tolerance_deg = Some(0.5);
    tight.segmentation = Some(p);
    let r = common::calibrate_tuned(&tight, &config, &cal, &val, false);
    let summary = &r.calibration.rejections;
    println!("{summary}");
    assert!(summary.rejected > 94, "{} rejected", summary.rejected);
    let (rule, frames, worst) = summary.by_rule[0];
    assert_eq!(rule, Rule::AngleBetweenLines);
    assert_eq!(frames, summary.rejected, "every rejection is the angle's");
    assert!(worst.value > 0.5 && worst.value < 2.0, "{worst}");
    assert!(worst.to_string().contains("tolerance 0.50°"), "{worst}");
    let suggestion = summary.suggestion().unwrap();
    assert!(
        suggestion.contains("raise AngleToleranceDegrees to"),
        "{suggestion}"
    );
    let rejected_frame = r
        .calibration
        .skipped
        .iter()
        .find(|(_, why)| why.starts_with("segmentation"))
        .unwrap();
    assert!(
        rejected_frame.1.contains("dots,") && rejected_frame.1.contains("(AngleToleranceDegrees)"),
        "{rejected_frame:?}"
    );
    let findings = check_quality(&r, ScaleModel::Anisotropic);
    assert!(
        findings
            .iter()
            .any(|f| f.gate == Gate::FramesUsed && f.message.contains("AngleToleranceDegrees")),
        "{findings:?}"
    );

    // Tuned: the tolerance is raised, every frame of both recordings is used.
    let t = common::calibrate_tuned(&tight, &config, &cal, &val, true);
    let change = t
        .tuning
        .as_ref()
        .unwrap()
        .changes
        .iter()
        .find(|c| c.parameter == "AngleToleranceDegrees")
        .expect("the angle tolerance is tuned");
    println!(
        "tuned: {change:?}; validation rejections {}",
        t.validation.as_ref().unwrap().rejections
    );
    assert!(change.tuned > 1.1 && change.tuned < 10.0, "{change:?}");
    assert_eq!(t.calibration.used_frames, correct.calibration.used_frames);
    assert_eq!(
        t.validation.as_ref().unwrap().used_frames,
        correct.validation.as_ref().unwrap().used_frames
    );
    assert!(check_quality(&t, ScaleModel::Anisotropic).is_empty());

    // A disc twice PLUS's erases most echoes: 4 frames used, the gate fails it.
    let mut wide = set.clone();
    let mut p = set.segmentation.clone().unwrap();
    p.morphological_opening_circle_radius_mm = Some(0.54);
    wide.segmentation = Some(p);
    let r = common::calibrate_tuned(&wide, &config, &cal, &val, false);
    println!(
        "disc doubled, untuned: {} frames used",
        r.calibration.used_frames
    );
    let findings = check_quality(&r, ScaleModel::Anisotropic);
    assert!(
        findings.iter().any(|f| f.gate == Gate::FramesUsed),
        "{findings:?}"
    );
}

/// Wires 1 and 3 of the first N swapped in the phantom definition (a wiring mistake): every frame's first
/// middle-wire point is placed at the mirrored ratio, millimetres off. The quality gates fail the calibration.
#[test]
fn a_miswired_phantom_fails_the_gates() {
    let Some((config, set, cal, val)) = common::fcal() else {
        return;
    };
    let mut miswired = set.clone();
    let phantom = miswired.phantom.as_mut().unwrap();
    phantom.patterns[0].wires.swap(0, 2);
    let r = common::calibrate_tuned(&miswired, &config, &cal, &val, false);
    let findings = check_quality(&r, ScaleModel::Anisotropic);
    println!(
        "miswired: {} of {} points rejected, calibration {:.2} mm, validation {:.2} mm; {findings:?}",
        r.kept.iter().filter(|k| !**k).count(),
        r.kept.len(),
        r.calibration_error.trimmed_mean,
        r.validation_error.as_ref().unwrap().trimmed_mean
    );
    // Measured: the k-sigma rejection removes all 188 points of that N, 167 of them more than 5 mm off; the
    // validation error (2.85 mm against 1.07) stays under the validation gate's 3x.
    assert!(
        findings.iter().any(|f| f.gate == Gate::Outliers),
        "a miswired phantom passes the outlier gate: {findings:?}"
    );
}
