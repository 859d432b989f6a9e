//! PLUS's calibration result and segmentation baselines.

use lusar_ultrasound::plus_results::{read_calibration_result, read_segmentation_baseline};

#[test]
fn fcal_calibration_result() {
    let Some(path) =
        lusar_testdata::data_file("plus-fcal-1.2/FreehandCalibration3NWires.results.xml")
    else {
        return;
    };
    let r = read_calibration_result(&path).unwrap();
    assert_eq!(
        r.probe_from_image.rows[0],
        [0.00183186, 0.0729281, -0.0100928, 11.1551]
    );
    assert_eq!(r.probe_from_image.rows[2][3], -7.35909);
    assert_eq!(r.validation_error_mm, Some((1.24684, 0.493905)));
    assert_eq!(r.calibration_error_mm, Some((1.15532, 0.519517)));
    assert_eq!(r.validation_frames.len(), 94);
    assert_eq!(r.calibration_frames.len(), 188);
    assert!(
        r.validation_frames
            .iter()
            .chain(&r.calibration_frames)
            .all(|f| f.segmentation_ok && f.points.len() == 9)
    );
    let v0 = &r.validation_frames[0];
    assert_eq!(v0.points[1].wire, "2:I2_f2");
    assert_eq!(v0.points[1].position_px, [446.906, 276.884]);
    assert_eq!(
        v0.reprojection_errors_3d_mm[2],
        ("8:J4_f4".to_string(), 1.4437)
    );
    assert_eq!(
        r.calibration_frames[0].points[0].position_px,
        [583.436, 238.673]
    );
    assert_eq!(r.calibration_frames[187].index, 187);
    // Every 3-D error is listed: 3 per frame. Untrimmed validation mean is 1.31138 mm (SOURCE.md).
    let all: Vec<f64> = r
        .validation_frames
        .iter()
        .flat_map(|f| f.reprojection_errors_3d_mm.iter().map(|e| e.1))
        .collect();
    assert_eq!(all.len(), 94 * 3);
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    assert!((mean - 1.31138).abs() < 1e-4, "{mean}");
}

#[test]
fn segmentation_baselines() {
    let Some(path) = lusar_testdata::data_file(
        "plus-segmentation/SegmentationTest_VLCUS_RandomStepperMotionData2_Segmentation_baseline.xml",
    ) else {
        return;
    };
    let cases = read_segmentation_baseline(&path).unwrap();
    assert_eq!(cases.len(), 201);
    assert_eq!(cases.iter().filter(|c| c.success).count(), 196);
    let c0 = &cases[0];
    assert_eq!(c0.frame_index, 0);
    assert_eq!(c0.points_px.len(), 6);
    assert_eq!(c0.points_px[0], [356.703, 235.086]);
    assert_eq!(c0.candidates.len(), 8);
    assert_eq!(c0.candidates[0].intensity, 21.749);
    assert_eq!(c0.candidates[0].position_px, [356.939, 329.442]);
    assert!(
        cases
            .iter()
            .filter(|c| !c.success)
            .all(|c| c.points_px.is_empty())
    );

    let Some(bk) = lusar_testdata::data_file(
        "plus-segmentation/SegmentationTest_BKMedical_RandomStepperMotionData2_Segmentation_baseline.xml",
    ) else {
        return;
    };
    let cases = read_segmentation_baseline(&bk).unwrap();
    assert_eq!(cases.len(), 200);
    assert!(
        cases[..6]
            .iter()
            .all(|c| c.success && c.points_px.len() == 6)
    );
    assert_eq!(cases[5].frame_index, 5);
}
