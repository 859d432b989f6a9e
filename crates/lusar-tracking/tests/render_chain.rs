//! The whole chain on pixels: the virtual lab renders the probe through the narrow rig, then detect, estimate the pose;
//! and the tracker over a short sequence, with predictions good and adversarial.

mod common;

use common::*;
use lusar_geometry::transform::difference;
use lusar_tracking::{
    MarkerObservations, PoseConfig, PoseMethod, Prediction, ProbeMarker, Tracker, TrackerConfig,
    track_frame,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Largest distance (px) of a detected point from its true projection: beyond it the id is wrong (a square is
/// ~13 px here) or the corner is broken.
const ID_TOLERANCE_PX: f64 = 1.5;

/// Detected points farther than [`ID_TOLERANCE_PX`] from their true pixel (the strip detector's own misplacements,
/// which the pose methods' epipolar check must keep out).
fn misplaced(obs: &MarkerObservations, truth: &MarkerObservations) -> Vec<u32> {
    let mut out = Vec::new();
    for p in obs.points() {
        let Some(t) = truth.get(p.id) else {
            out.push(p.id);
            continue;
        };
        for (d, e) in [(p.left, t.left), (p.right, t.right)] {
            if let Some(d) = d
                && e.is_none_or(|e| (d - e).norm() >= ID_TOLERANCE_PX)
            {
                out.push(p.id);
            }
        }
    }
    out
}

/// Checks every detected point against the truth; returns the RMS corner error (px).
fn check_ids(obs: &MarkerObservations, truth: &MarkerObservations) -> f64 {
    let (mut s, mut n) = (0.0, 0);
    for p in obs.points() {
        let t = truth
            .get(p.id)
            .unwrap_or_else(|| panic!("id {} detected but not visible", p.id));
        for (d, e) in [(p.left, t.left), (p.right, t.right)] {
            if let Some(d) = d {
                let e = e
                    .unwrap_or_else(|| panic!("id {} detected on a side where it is hidden", p.id));
                let err = (d - e).norm();
                assert!(
                    err < ID_TOLERANCE_PX,
                    "id {}: {err:.2} px from its true pixel",
                    p.id
                );
                s += err * err;
                n += 1;
            }
        }
    }
    (s / n.max(1) as f64).sqrt()
}

#[test]
fn rendered_pairs_give_the_pose() {
    let rig = narrow_rig();
    let marker = ProbeMarker::paper();
    let poses = reconstruction_poses(7);
    let mut tracked = [0usize; 2];
    let mut errs = [Vec::new(), Vec::new()];
    let mut points = Vec::new();
    let mut corner_rms = Vec::new();
    for (k, truth) in poses.iter().enumerate().take(8) {
        let (l, r) = render_stereo(&rig, truth, k as u64);
        let exact = exact_observations(&rig, &marker, truth);
        for (m, method) in [
            PoseMethod::TriangulateRegister,
            PoseMethod::StereoReprojection,
        ]
        .into_iter()
        .enumerate()
        {
            let cfg = TrackerConfig {
                pose: PoseConfig {
                    method,
                    ..PoseConfig::default()
                },
                ..TrackerConfig::default()
            };
            let f = track_frame(&rig, &marker, &l, &r, &cfg).unwrap();
            let bad = misplaced(&f.observations, &exact);
            if m == 0 {
                points.push(f.observations.num_stereo());
                if bad.is_empty() {
                    corner_rms.push(check_ids(&f.observations, &exact));
                } else {
                    println!("pose {k}: the strip detector misplaced ids {bad:?}");
                }
            }
            if let Some(p) = f.outcome.pose() {
                // No misplaced point may be used: each is off its epipolar line in the stereo pair.
                assert!(
                    bad.iter().all(|id| !p.ids.contains(id)),
                    "pose {k} used misplaced {bad:?}"
                );
                tracked[m] += 1;
                let (rot, pos) = difference(&p.camera_from_probe, truth);
                errs[m].push((k, pos, rot.to_degrees()));
            }
        }
    }
    println!("stereo points detected per pose: {points:?}");
    println!("corner RMS error per pose (px): {corner_rms:.3?}");
    for (m, name) in ["paper", "optimal"].iter().enumerate() {
        println!(
            "{name}: tracked {}/8, (pose, position mm, rotation deg) errors {:.3?}",
            tracked[m], errs[m]
        );
    }
    // Measured on the virtual lab's renders: 7/8 by both methods (45 stereo points on most poses); pose 4 is seen so
    // obliquely that the strip detector finds 6 stereo points only, and neither method gives a pose from them.
    // Every pose given is right, by either method (worst 0.16 mm / 0.77° paper, 0.14 mm / 0.58° optimal).
    for (m, name) in ["paper", "optimal"].iter().enumerate() {
        assert!(tracked[m] >= 7, "{name} tracked only {}/8", tracked[m]);
        for (k, pos, rot) in &errs[m] {
            assert!(
                *pos < 0.5 && *rot < 1.0,
                "{name}, pose {k}: error {pos:.3} mm {rot:.3} deg"
            );
        }
    }
}

/// A smooth sequence: the tracker's predictions hit the ROI, and the poses stay right.
#[test]
fn tracker_uses_the_roi_and_stays_right() {
    let rig = narrow_rig();
    let marker = ProbeMarker::paper();
    let mut tracker = Tracker::new(rig.clone(), marker.clone(), TrackerConfig::default()).unwrap();
    let (mut hits, mut searches, mut vetoes) = (0, 0, 0);
    for i in 0..6 {
        let t = i as f64;
        let truth = Isometry3::from_parts(
            Translation3::new(0.4 * t, -0.3 * t, 110.0 + 0.5 * t),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.02 * t, -0.01 * t, 0.03 * t)),
        );
        let (l, r) = render_stereo(&rig, &truth, 100 + i);
        let f = tracker.track(&l, &r).unwrap();
        check_ids(&f.observations, &exact_observations(&rig, &marker, &truth));
        let p = f.outcome.pose().expect("tracked");
        let (rot, pos) = difference(&p.camera_from_probe, &truth);
        assert!(pos < 0.5 && rot.to_degrees() < 1.0);
        println!("frame {i}: {:?}", f.search);
        hits += f.search.roi_hits;
        searches += f.search.roi_searches;
        vetoes += f.search.roi_vetoes;
    }
    println!("ROI: {hits} hits of {searches} searches, {vetoes} vetoes");
    // Frames 2..6 have a prediction: 4 face searches each; nearly all must be answered in the ROI (measured: 20 of
    // 20 on the virtual lab's renders, none vetoed).
    assert!(
        searches == 20 && 5 * hits >= 4 * searches,
        "only {hits} ROI hits of {searches}"
    );
}

/// Wrong predictions (shifted by one and two squares along the strips, turned by 180°, swapped sides) never give a
/// wrong id: the frame is still tracked right (the ROI result is vetoed and the full image searched) or not at all.
#[test]
fn adversarial_predictions_never_give_a_wrong_id() {
    let rig = narrow_rig();
    let marker = ProbeMarker::paper();
    let truth = reconstruction_poses(7)[2];
    let (l, r) = render_stereo(&rig, &truth, 5);
    let exact = exact_observations(&rig, &marker, &truth);
    let s = marker.faces[0].square_mm;
    let wrong = [
        truth * Translation3::new(s, 0.0, 0.0),
        truth * Translation3::new(-2.0 * s, 0.0, 0.0),
        truth * UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, std::f64::consts::PI)),
        truth * Translation3::new(0.0, 2.0 * s, 0.0),
        truth * Translation3::new(0.5 * s, 0.0, 0.0),
    ];
    let mut vetoes = 0;
    for (k, w) in wrong.iter().enumerate() {
        for prediction in [Prediction::ConstantPosition, Prediction::ConstantVelocity] {
            let cfg = TrackerConfig {
                prediction,
                ..TrackerConfig::default()
            };
            let mut tracker = Tracker::new(rig.clone(), marker.clone(), cfg).unwrap();
            tracker.set_last_pose(Some(*w));
            let f = tracker.track(&l, &r).unwrap();
            check_ids(&f.observations, &exact);
            vetoes += f.search.roi_vetoes;
            if let Some(p) = f.outcome.pose() {
                let (rot, pos) = difference(&p.camera_from_probe, &truth);
                assert!(
                    pos < 0.5 && rot.to_degrees() < 1.0,
                    "wrong prediction {k}: pose off by {pos} mm"
                );
            }
        }
    }
    println!("adversarial predictions: {vetoes} ROI detections vetoed");
    // The wrong predictions must have been caught by the veto (measured: 26 vetoes), not merely missed the strips.
    assert!(vetoes > 0, "no ROI detection was vetoed");
}

// Timing per pose (render, detect, both pose methods) lives in `benches/track.rs`, not in a test.
