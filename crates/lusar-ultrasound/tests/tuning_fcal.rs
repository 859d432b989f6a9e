//! Self-tuning segmentation on PLUS's real fCal 1.2 recording: with `ApproximateSpacingMmPerPixel` or the
//! morphology sizes wrong, the tuned calibration uses at least 95 % of the frames the correct config uses and gives
//! `probe_from_image` within 0.1 mm and 0.1° of the correct config's result (issue 18's must-show).

mod common;

/// The bounds for "the same calibration".
const SAME_MM: f64 = 0.1;
const SAME_DEG: f64 = 0.1;
/// The share of the correct config's frames that every tuned run must use.
const MIN_FRAME_SHARE: f64 = 0.95;

#[test]
fn wrong_spacing_and_morphology_are_tuned_to_the_correct_result() {
    let Some((config, set, cal, val)) = common::fcal() else {
        return;
    };
    let plus = common::calibrate_tuned(&set, &config, &cal, &val, false);
    let correct = common::calibrate_tuned(&set, &config, &cal, &val, true);
    let tuning = correct.tuning.as_ref().unwrap();
    println!(
        "correct config: {:?}, echo semi-axis {:?} px",
        tuning.changes, tuning.echo_semi_axis_px
    );
    assert!(
        !tuning.changed(),
        "a correct config is kept: {:?}",
        tuning.changes
    );
    assert_eq!(correct.segmentation, plus.segmentation);
    let reference = correct.refined.calibration.image_to_probe();
    let used = correct.calibration.used_frames as f64;

    let segmentation = set.segmentation.clone().unwrap();
    type Edit = fn(&mut lusar_ultrasound::config::SegmentationParameters);
    let variants: [(&str, Edit); 8] = [
        ("spacing 0.05", |p| {
            p.approximate_spacing_mm_per_pixel = Some(0.05)
        }),
        ("spacing 0.06", |p| {
            p.approximate_spacing_mm_per_pixel = Some(0.06)
        }),
        ("spacing 0.10", |p| {
            p.approximate_spacing_mm_per_pixel = Some(0.10)
        }),
        ("spacing 0.12", |p| {
            p.approximate_spacing_mm_per_pixel = Some(0.12)
        }),
        ("disc halved", |p| {
            p.morphological_opening_circle_radius_mm = Some(0.135)
        }),
        ("disc doubled", |p| {
            p.morphological_opening_circle_radius_mm = Some(0.54)
        }),
        ("bar halved", |p| {
            p.morphological_opening_bar_size_mm = Some(1.0)
        }),
        ("bar doubled", |p| {
            p.morphological_opening_bar_size_mm = Some(4.0)
        }),
    ];
    for (name, edit) in variants {
        let mut s = set.clone();
        let mut p = segmentation.clone();
        edit(&mut p);
        s.segmentation = Some(p);
        let r = common::calibrate_tuned(&s, &config, &cal, &val, true);
        let t = r.tuning.as_ref().unwrap();
        let (dt, da) =
            common::image_to_probe_difference(&reference, &r.refined.calibration.image_to_probe());
        let (pt, pa) = common::image_to_probe_difference(
            &plus.refined.calibration.image_to_probe(),
            &r.refined.calibration.image_to_probe(),
        );
        println!(
            "{name}: {} of 188 frames, {dt:.4} mm {da:.4} deg from the correct config ({pt:.4} mm {pa:.4} deg \
             untuned); sample {} -> {} of {}; echo semi-axis {:?} px; changes {:?}",
            r.calibration.used_frames,
            t.labelled_with_hint,
            t.labelled_tuned,
            t.sample.len(),
            t.echo_semi_axis_px,
            t.changes
                .iter()
                .map(|c| format!("{} {} -> {:.4}", c.parameter, c.hint, c.tuned))
                .collect::<Vec<_>>()
        );
        assert!(
            r.calibration.used_frames as f64 >= MIN_FRAME_SHARE * used,
            "{name}: {} frames",
            r.calibration.used_frames
        );
        assert!(dt < SAME_MM && da < SAME_DEG, "{name}: {dt} mm {da} deg");
    }
}
