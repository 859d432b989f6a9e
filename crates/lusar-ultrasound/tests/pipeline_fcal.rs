//! The whole ultrasound calibration from PLUS's real fCal recording: the project's own segmentation, N-wire geometry,
//! solver and metrics, against PLUS's result.

use lusar_ultrasound::calibration::ScaleModel;
use lusar_ultrasound::pipeline::{Objective, PipelineOptions, calibrate};
use lusar_ultrasound::plus_results::read_calibration_result;
use lusar_ultrasound::{read_device_set, read_sequence};
use nalgebra::{Matrix4, Vector2};

mod common;

/// Agreement of each wire's in-plane error statistics on the validation frames with PLUS's (px, norm of the
/// difference of the (x, y) means, and of the sds). Measured (2026-12-17): means 0.25-0.35 px apart, sds 0.036-0.055
/// px apart (PLUS's means are 2.7-13 px, its sds 4-9 px): the bounds leave about 3x and catch a wire order, sign or
/// axis mix-up, or statistics taken over the wrong frames.
const IN_PLANE_MEAN_PX: f64 = 1.0;
const IN_PLANE_SD_PX: f64 = 0.2;
/// Distance of the in-plane objective's result from PLUS's (mm, degrees). Measured (2026-12-17): 3.79 mm, 5.46°.
const IN_PLANE_OBJECTIVE_MM: f64 = 5.0;
const IN_PLANE_OBJECTIVE_DEG: f64 = 7.0;

/// PLUS's per-wire in-plane validation statistics from its results file: (mean x y, sd x y) in pixels, in file order
/// (pattern by pattern, wire by wire). Read from the text, independently of the crate's reader (which skips them).
fn plus_wire_stats(results: &std::path::Path) -> Vec<([f64; 2], [f64; 2])> {
    let text = std::fs::read_to_string(results).unwrap();
    let attr = |line: &str, key: &str| -> [f64; 2] {
        let start = line.find(&format!("{key}=\"")).unwrap() + key.len() + 2;
        let end = start + line[start..].find('"').unwrap();
        let v: Vec<f64> = line[start..end]
            .split_whitespace()
            .map(|s| s.parse().unwrap())
            .collect();
        [v[0], v[1]]
    };
    text.lines()
        .map(str::trim)
        .filter(|l| l.starts_with("<Wire ") && l.contains("ValidationMeanPx"))
        .map(|l| (attr(l, "ValidationMeanPx"), attr(l, "ValidationStdDevPx")))
        .collect()
}

#[test]
fn end_to_end_calibration_matches_plus() {
    let Some([config, result, cal, val]) = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/FreehandCalibration3NWires.results.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
    ]) else {
        return;
    };
    let set = read_device_set(&config).unwrap();
    let cal = read_sequence(&cal).unwrap();
    let val = read_sequence(&val).unwrap();
    let plus = read_calibration_result(&result).unwrap();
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
    let (dt, da) =
        common::image_to_probe_difference(&report.refined.calibration.image_to_probe(), &plus_m);
    let v = report.validation_error.as_ref().unwrap();
    let cf = report.closed_form_validation_error.as_ref().unwrap();
    let (dt_cf, da_cf) =
        common::image_to_probe_difference(&report.closed_form.image_to_probe(), &plus_m);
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
    // in-plane errors on the validation frames: every wire seen in every frame, each wire's mean and sd as PLUS
    // reports them for its own calibration (means of 2.7-13 px, sds of 4-9 px: the validation recording is offset
    // from the calibration one)
    let plus_wires = plus_wire_stats(&result);
    assert_eq!(plus_wires.len(), 9);
    assert_eq!(report.in_plane.len(), 9);
    for (w, (pm, ps)) in report.in_plane.iter().zip(&plus_wires) {
        let dm = (w.mean_px - Vector2::from(*pm)).norm();
        let ds = (w.sd_px - Vector2::from(*ps)).norm();
        println!(
            "wire {}:{}: mean {:.3?} px (PLUS {pm:?}, off by {dm:.3}); sd {:.3?} px (PLUS {ps:?}, off by {ds:.3})",
            w.pattern,
            w.wire,
            w.mean_px.as_slice(),
            w.sd_px.as_slice()
        );
        assert_eq!(w.n, 94, "{w:?}");
        assert!(
            dm < IN_PLANE_MEAN_PX,
            "{w:?}: mean {dm} px from PLUS's {pm:?}"
        );
        assert!(ds < IN_PLANE_SD_PX, "{w:?}: sd {ds} px from PLUS's {ps:?}");
    }

    // the in-plane objective: all three echoes of every N, error in pixels
    let in_plane = PipelineOptions {
        objective: Objective::InPlane,
        ..PipelineOptions::default()
    };
    let ri = calibrate(&set, &config, &cal, Some(&val), &in_plane).unwrap();
    let (dt, da) =
        common::image_to_probe_difference(&ri.refined.calibration.image_to_probe(), &plus_m);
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
    assert_eq!(ri.in_plane.len(), 9);
    let rms = |r: &lusar_ultrasound::pipeline::CalibrationReport| {
        let s: f64 = r
            .in_plane
            .iter()
            .map(|w| w.mean_px.norm_squared() + w.sd_px.norm_squared())
            .sum();
        (s / r.in_plane.len() as f64).sqrt()
    };
    println!(
        "in-plane RMS on validation: in-plane objective {:.3} px, PRE3D objective {:.3} px",
        rms(&ri),
        rms(&report)
    );
    // The objective does what it says, out of sample: a smaller in-plane error on the validation frames than the
    // PRE3D objective's (an option that is ignored gives the same figure).
    assert!(
        rms(&ri) < rms(&report),
        "in-plane objective does not reduce the in-plane error"
    );
    // It lands away from PLUS's PRE3D optimum (measured 3.79 mm, 5.46 deg: beyond PLUS's 1 mm / 0.5 deg criterion and
    // its own σ_rot of 0.4-0.6 deg, so the two objectives disagree on this recording), but within a bound that a
    // diverged or mis-parametrised solve would leave.
    assert!(
        dt < IN_PLANE_OBJECTIVE_MM && da < IN_PLANE_OBJECTIVE_DEG,
        "in-plane objective: {dt} mm, {da} deg from PLUS"
    );

    // PLUS's linear method as the result: its covariance evaluated where it stands
    let linear = PipelineOptions {
        objective: Objective::Linear,
        ..PipelineOptions::default()
    };
    let rl = calibrate(&set, &config, &cal, Some(&val), &linear).unwrap();
    let (dt, da) =
        common::image_to_probe_difference(&rl.refined.calibration.image_to_probe(), &plus_m);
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
    let (dt, da) =
        common::image_to_probe_difference(&rk.refined.calibration.image_to_probe(), &plus_m);
    assert!(dt < 1.0 && da < 0.5);
    assert_eq!(rk.refined.std_devs()[6], 0.0);
}
