//! The whole ultrasound calibration from PLUS's real fCal recording: the project's own segmentation, N-wire geometry,
//! solver and metrics, against PLUS's result.

mod common;

use lusar_geometry::rotation::{angle_between, nearest_rotation};
use lusar_ultrasound::calibration::ScaleModel;
use lusar_ultrasound::pipeline::{Objective, PipelineOptions, calibrate};
use lusar_ultrasound::plus_results::read_calibration_result;
use lusar_ultrasound::{read_device_set, read_sequence};
use nalgebra::{Matrix3, Matrix4, Vector3};

fn compare(ours: &Matrix4<f64>, plus: &Matrix4<f64>) -> (f64, f64) {
    let rot = |m: &Matrix4<f64>| {
        let c: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        nearest_rotation(&Matrix3::from_columns(&[
            c.column(0).normalize(),
            c.column(1).normalize(),
            c.column(2).normalize(),
        ]))
    };
    let t = |m: &Matrix4<f64>| Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
    (
        (t(ours) - t(plus)).norm(),
        angle_between(&rot(ours), &rot(plus)).to_degrees(),
    )
}

#[test]
fn end_to_end_calibration_matches_plus() {
    let Some(dir) = common::data_dir("ultrasound pipeline on plus-fcal-1.2") else {
        return;
    };
    let dir = dir.join("plus-fcal-1.2");
    let config = dir.join("PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml");
    let set = read_device_set(&config).unwrap();
    let cal = read_sequence(dir.join("fCal_Test_Calibration_3NWires.igs.mha")).unwrap();
    let val = read_sequence(dir.join("fCal_Test_Validation_3NWires.igs.mha")).unwrap();
    let plus = read_calibration_result(dir.join("FreehandCalibration3NWires.results.xml")).unwrap();
    let r = plus.probe_from_image.rows;
    let plus_m = Matrix4::from_fn(|i, j| r[i][j]);
    let plus_val = plus.validation_error_mm.unwrap().0;

    let report = calibrate(&set, &config, &cal, Some(&val), &PipelineOptions::default()).unwrap();
    // every frame PLUS segmented is segmented and used
    assert_eq!(
        report.calibration.used_frames, 188,
        "{:?}",
        report.calibration.skipped
    );
    assert_eq!(report.validation.as_ref().unwrap().used_frames, 94);
    let (dt, da) = compare(&report.refined.calibration.image_to_probe(), &plus_m);
    let v = report.validation_error.as_ref().unwrap();
    let cf = report.closed_form_validation_error.as_ref().unwrap();
    let (dt_cf, da_cf) = compare(&report.closed_form.image_to_probe(), &plus_m);
    // the standard error of a mean of ~280 PRE3Ds
    let se = v.all.sd / (v.all.n as f64).sqrt();
    println!(
        "LM: {dt:.3} mm, {da:.3} deg from PLUS; validation PRE3D 95% {:.4} mm (PLUS {plus_val:.4}; standard error {se:.4}); \
         closed form: {dt_cf:.3} mm, {da_cf:.3} deg, validation {:.4} mm; outliers rejected {}",
        v.trimmed_mean,
        cf.trimmed_mean,
        report.kept.iter().filter(|k| !**k).count()
    );
    // PLUS's pass criterion: 1 mm and 0.5 degrees from its baseline
    assert!(dt < 1.0 && da < 0.5);
    assert!(dt_cf < 1.0 && da_cf < 0.5);
    // PLUS's linear method, reproduced, meets PLUS's validation error; the LM optimum of the calibration error
    // differs from it by far less than the standard error of the figure.
    assert!(
        cf.trimmed_mean <= plus_val,
        "closed form {} vs PLUS {plus_val}",
        cf.trimmed_mean
    );
    assert!(
        v.trimmed_mean <= plus_val + 2.0 * se,
        "LM {} vs PLUS {plus_val} ± {se}",
        v.trimmed_mean
    );
    // in-plane errors: every wire seen, means of a few pixels as PLUS reports (its calibration means are 0.2-2.5 px)
    assert_eq!(report.in_plane.len(), 9);
    for w in &report.in_plane {
        assert!(
            w.n == 94 && w.mean_px.norm() < 20.0 && w.sd_px.norm() < 20.0,
            "{w:?}"
        );
    }

    // the in-plane objective: all three echoes of every N, error in pixels
    let in_plane = PipelineOptions {
        objective: Objective::InPlane,
        ..PipelineOptions::default()
    };
    let ri = calibrate(&set, &config, &cal, Some(&val), &in_plane).unwrap();
    let (dt, da) = compare(&ri.refined.calibration.image_to_probe(), &plus_m);
    let vi = ri.validation_error.as_ref().unwrap();
    let sd = ri.refined.std_devs();
    let means = |r: &lusar_ultrasound::pipeline::CalibrationReport| -> Vec<f64> {
        r.in_plane
            .iter()
            .map(|w| (w.mean_px.norm() * 100.0).round() / 100.0)
            .collect()
    };
    println!(
        "in-plane objective: {dt:.3} mm, {da:.3} deg from PLUS; spacing {:?}; sd rot [{:.3} {:.3} {:.3}] deg; \
         validation PRE3D 95% {:.4} mm; |mean in-plane error| per wire {:?} px (PRE3D objective: {:?})",
        ri.refined.calibration.spacing_mm,
        sd[0].to_degrees(),
        sd[1].to_degrees(),
        sd[2].to_degrees(),
        vi.trimmed_mean,
        means(&ri),
        means(&report)
    );
    assert!(vi.trimmed_mean <= plus_val);

    // PLUS's linear method as the result: its covariance evaluated where it stands
    let linear = PipelineOptions {
        objective: Objective::Linear,
        ..PipelineOptions::default()
    };
    let rl = calibrate(&set, &config, &cal, Some(&val), &linear).unwrap();
    let (dt, da) = compare(&rl.refined.calibration.image_to_probe(), &plus_m);
    let vl = rl.validation_error.as_ref().unwrap();
    println!(
        "linear objective: {dt:.3} mm, {da:.3} deg from PLUS; validation PRE3D 95% {:.4} mm",
        vl.trimmed_mean
    );
    assert!(dt < 1.0 && da < 0.5);
    assert!(vl.trimmed_mean <= plus_val);
    assert!(
        rl.refined
            .std_devs()
            .iter()
            .take(6)
            .all(|s| s.is_finite() && *s > 0.0)
    );
    assert_eq!(rl.refined.summary.iterations, 0);

    // the paper's rigid solve with the spacing known
    let known = PipelineOptions {
        scale_model: ScaleModel::Known,
        known_spacing_mm: Some(report.refined.calibration.spacing_mm),
        ..PipelineOptions::default()
    };
    let rk = calibrate(&set, &config, &cal, Some(&val), &known).unwrap();
    let (dt, da) = compare(&rk.refined.calibration.image_to_probe(), &plus_m);
    assert!(dt < 1.0 && da < 0.5);
    assert_eq!(rk.refined.std_devs()[6], 0.0);
}
