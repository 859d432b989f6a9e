//! The ultrasound calibration solver on PLUS's real fCal 1.2 recording, from PLUS's own segmented points (this isolates
//! the solver from the segmentation), compared with PLUS's ImageToProbe and validation error.

use lusar_geometry::rotation::{angle_between, nearest_rotation};
use lusar_ultrasound::calibration::{
    UsCalibration, WirePoint, reprojection_errors_3d, solve_closed_form, solve_known_spacing,
    trimmed_mean, wire_points,
};
use lusar_ultrasound::nwire::NWireGeometry;
use lusar_ultrasound::plus_results::{ResultFrame, read_calibration_result};
use lusar_ultrasound::{read_device_set, read_sequence};
use nalgebra::{Matrix3, Matrix4, Point2, Vector3};

struct Data {
    calibration: Vec<WirePoint>,
    validation: Vec<WirePoint>,
    plus_image_to_probe: Matrix4<f64>,
    plus_validation_mean: f64,
}

fn points(
    geometry: &NWireGeometry,
    frames: &[ResultFrame],
    sequence: &lusar_ultrasound::Sequence,
    reference_from_phantom: &nalgebra::Isometry3<f64>,
) -> Vec<WirePoint> {
    let mut out = Vec::new();
    for f in frames.iter().filter(|f| f.segmentation_ok) {
        let frame = sequence.frame(f.index).unwrap();
        let tracker_from_probe = frame.rigid_transform("ProbeToTracker").unwrap();
        let tracker_from_reference = frame.rigid_transform("ReferenceToTracker").unwrap();
        let probe_from_phantom =
            tracker_from_probe.inverse() * tracker_from_reference * reference_from_phantom;
        assert_eq!(
            f.points.len(),
            3 * geometry.patterns.len(),
            "frame {}",
            f.index
        );
        let echoes: Vec<Option<[Point2<f64>; 3]>> = f
            .points
            .chunks(3)
            .map(|c| Some([0, 1, 2].map(|k| Point2::new(c[k].position_px[0], c[k].position_px[1]))))
            .collect();
        out.extend(wire_points(geometry, f.index, &echoes, &probe_from_phantom).unwrap());
    }
    out
}

fn load() -> Option<Data> {
    let [config, result, cal, val] = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/FreehandCalibration3NWires.results.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
    ])?;
    let set = read_device_set(&config).unwrap();
    let phantom = set.phantom.unwrap();
    let geometry = NWireGeometry::new(&phantom).unwrap();
    let reference_from_phantom = set
        .coordinates
        .rigid("reference_from_phantom", &config)
        .unwrap();
    let result = read_calibration_result(&result).unwrap();
    let cal_seq = read_sequence(&cal).unwrap();
    let val_seq = read_sequence(&val).unwrap();
    let r = result.probe_from_image.rows;
    Some(Data {
        calibration: points(
            &geometry,
            &result.calibration_frames,
            &cal_seq,
            &reference_from_phantom,
        ),
        validation: points(
            &geometry,
            &result.validation_frames,
            &val_seq,
            &reference_from_phantom,
        ),
        plus_image_to_probe: Matrix4::from_fn(|i, j| r[i][j]),
        plus_validation_mean: result.validation_error_mm.unwrap().0,
    })
}

/// PLUS's comparison: translation difference (mm) and the angle (degrees) between the orthonormalised rotation parts.
fn compare(ours: &Matrix4<f64>, plus: &Matrix4<f64>) -> (f64, f64) {
    let rot = |m: &Matrix4<f64>| {
        let c: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        let c = Matrix3::from_columns(&[
            c.column(0).normalize(),
            c.column(1).normalize(),
            c.column(2).normalize(),
        ]);
        nearest_rotation(&c)
    };
    let t = |m: &Matrix4<f64>| Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
    (
        (t(ours) - t(plus)).norm(),
        angle_between(&rot(ours), &rot(plus)).to_degrees(),
    )
}

fn report(name: &str, cal: &UsCalibration, data: &Data) -> (f64, f64, f64) {
    let (dt, da) = compare(&cal.image_to_probe(), &data.plus_image_to_probe);
    let val = trimmed_mean(&reprojection_errors_3d(cal, &data.validation), 0.95).unwrap();
    println!(
        "{name}: spacing {:.5} x {:.5} mm/px; vs PLUS ImageToProbe: {dt:.3} mm, {da:.3} deg; validation PRE3D (95%) {val:.3} mm (PLUS {:.3})",
        cal.spacing_mm[0], cal.spacing_mm[1], data.plus_validation_mean
    );
    (dt, da, val)
}

#[test]
fn closed_form_matches_plus_on_real_data() {
    let Some(data) = load() else { return };
    assert_eq!(data.calibration.len(), 188 * 3);
    assert_eq!(data.validation.len(), 94 * 3);
    let cal = solve_closed_form(&data.calibration).unwrap();
    let (dt, da, val) = report("closed form", &cal, &data);
    // PLUS's own pass criterion against its baseline: 1 mm, 0.5 degrees.
    assert!(dt < 1.0 && da < 0.5, "{dt} mm, {da} deg");
    assert!(val <= data.plus_validation_mean, "validation {val}");
}

#[test]
fn known_spacing_rigid_solve_on_real_data() {
    let Some(data) = load() else { return };
    // The spacing PLUS's matrix implies (column norms), given to the paper's rigid solve.
    let m = data.plus_image_to_probe;
    let spacing = [
        m.fixed_view::<3, 1>(0, 0).norm(),
        m.fixed_view::<3, 1>(0, 1).norm(),
    ];
    let cal = solve_known_spacing(&data.calibration, spacing).unwrap();
    let (dt, da, _) = report("known spacing", &cal, &data);
    assert!(dt < 1.0 && da < 0.5, "{dt} mm, {da} deg");
}

#[test]
fn rejection_and_reproducibility_on_real_data() {
    let Some(data) = load() else { return };
    let robust = lusar_ultrasound::calibration::solve_with_rejection(
        &data.calibration,
        3.0,
        solve_closed_form,
    )
    .unwrap();
    let dropped = robust.kept.iter().filter(|k| !**k).count();
    let (dt, da, val) = report("closed form, 3-sigma rejection", &robust.calibration, &data);
    println!(
        "rejection dropped {dropped} of {} points in {} rounds",
        data.calibration.len(),
        robust.rounds
    );
    assert!(dt < 1.0 && da < 0.5);
    assert!(val <= data.plus_validation_mean);
    assert!(dropped < data.calibration.len() / 10, "dropped {dropped}");
    let rep = lusar_ultrasound::calibration::reproducibility(
        &data.calibration,
        3,
        820.0,
        616.0,
        solve_closed_form,
    )
    .unwrap();
    println!(
        "reproducibility over 3 disjoint subsets (corners TL TR BR BL, centre), mm: {:?}",
        rep.spread_mm
    );
    for c in &rep.calibrations {
        println!("  subset spacing {:?}", c.spacing_mm);
    }
    let m = data.plus_image_to_probe;
    let spacing = [
        m.fixed_view::<3, 1>(0, 0).norm(),
        m.fixed_view::<3, 1>(0, 1).norm(),
    ];
    let rigid =
        lusar_ultrasound::calibration::reproducibility(&data.calibration, 3, 820.0, 616.0, |p| {
            solve_known_spacing(p, spacing)
        })
        .unwrap();
    println!("known spacing: {:?}", rigid.spread_mm);
    // Each third of this one sweep spans few orientations, so the subsets disagree by millimetres at the image's
    // corners (a rotation error grows with the lever arm) and least at the centre, near the wires' centroid.
    for r in [&rep, &rigid] {
        assert!(r.spread_mm.iter().all(|s| s.is_finite() && *s > 0.0));
        assert!(
            r.spread_mm[..4].iter().all(|s| *s > r.spread_mm[4]),
            "{:?}",
            r.spread_mm
        );
    }
}

#[test]
fn refined_calibration_with_uncertainty_on_real_data() {
    use lusar_geometry::lsq::Loss;
    use lusar_ultrasound::calibration::{ScaleModel, refine};
    let Some(data) = load() else { return };
    let start = solve_closed_form(&data.calibration).unwrap();
    let r = refine(
        &data.calibration,
        &start,
        ScaleModel::Anisotropic,
        Loss::Squared,
    )
    .unwrap();
    let (dt, da, val) = report("LM, anisotropic spacing", &r.calibration, &data);
    assert!(dt < 1.0 && da < 0.5, "{dt} mm, {da} deg");
    // Minimising the calibration PRE3D is not what PLUS minimises; on the validation sequence it lands within 0.3 %
    // of PLUS's figure (measured 1.2499 vs 1.2468 mm; the closed form above gives 1.240).
    assert!(
        val <= data.plus_validation_mean * 1.01,
        "validation {val} vs PLUS {}",
        data.plus_validation_mean
    );
    let sd = r.std_devs();
    println!(
        "sd: rotation [{:.4} {:.4} {:.4}] deg, translation [{:.3} {:.3} {:.3}] mm, spacing [{:.2e} {:.2e}] mm/px",
        sd[0].to_degrees(),
        sd[1].to_degrees(),
        sd[2].to_degrees(),
        sd[3],
        sd[4],
        sd[5],
        sd[6],
        sd[7]
    );
    let centre = r
        .pixel_covariance(&Point2::new(410.0, 308.0))
        .diagonal()
        .map(f64::sqrt);
    println!("image centre position sd {centre:?} mm; {}", r.summary);
    assert!(sd.iter().all(|s| s.is_finite() && *s > 0.0));
    // the refinement lowers the calibration PRE3D relative to its closed-form start
    let e0: f64 = reprojection_errors_3d(&start, &data.calibration)
        .iter()
        .map(|e| e * e)
        .sum();
    let e1: f64 = reprojection_errors_3d(&r.calibration, &data.calibration)
        .iter()
        .map(|e| e * e)
        .sum();
    assert!(e1 <= e0, "{e1} > {e0}");
}
