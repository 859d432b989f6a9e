//! The predicted-ROI search must find exactly what the whole-image search finds (the speed benchmark's frame:
//! `benches/track.rs`), and both must give the same pose.

use lusar_tracking::detect::{DetectConfig, detect_marker};
use lusar_tracking::{PoseConfig, ProbeMarker, estimate_pose};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

mod common;

#[test]
fn roi_search_equals_whole_image_search_on_the_bench_frame() {
    let rig = common::bench_rig();
    let marker = ProbeMarker::paper();
    let truth = Isometry3::from_parts(
        Translation3::new(1.0, -1.5, 108.0),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.15, -0.1, 0.3)),
    );
    let (l, r) = common::render_stereo(&rig, &truth, 3);
    let cfg = DetectConfig::default();
    let (whole, _) = detect_marker(&rig, &marker, &l, &r, None, &cfg).unwrap();
    let predicted = truth
        * Isometry3::from_parts(
            Translation3::new(0.5, 0.0, 0.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.017)),
        );
    let (roi, report) = detect_marker(&rig, &marker, &l, &r, Some(&predicted), &cfg).unwrap();
    assert_eq!(report.roi_hits, 4, "{report:?}");
    // Same ids on the same sides; the same pixels up to the refiners' convergence (their start differs by the
    // f32 rounding of the saddle candidates' positions, which depends on the crop's origin): 1e-3 px, against
    // the detector's ~0.05-0.2 px accuracy. (With an odd ROI origin the half-resolution pixels differed and so
    // did the positions, by up to 0.07 px.)
    assert_eq!(whole.points().len(), roi.points().len());
    let mut worst = 0.0f64;
    for (p, q) in whole.points().iter().zip(roi.points()) {
        assert_eq!(p.id, q.id);
        for (a, b) in [(p.left, q.left), (p.right, q.right)] {
            assert_eq!(a.is_some(), b.is_some(), "id {}", p.id);
            if let (Some(a), Some(b)) = (a, b) {
                worst = worst.max((a - b).norm());
            }
        }
    }
    println!("largest ROI / whole-image difference {worst:.2e} px");
    assert!(
        worst < 1e-3,
        "ROI and whole-image positions differ by {worst} px"
    );
    let pose = |o| {
        estimate_pose(&rig, &marker, o, &PoseConfig::default())
            .unwrap()
            .pose()
            .unwrap()
            .camera_from_probe
    };
    let (rot, pos) = lusar_geometry::transform::difference(&pose(&whole), &pose(&roi));
    println!("pose difference {rot:.2e} rad, {pos:.2e} mm");
    // The pose's sd is ~0.1 mm / ~2 mrad at 0.1 px corner noise: a difference 1000x below it is none.
    assert!(pos < 1e-4 && rot < 1e-5, "{pos} mm, {rot} rad");
}
