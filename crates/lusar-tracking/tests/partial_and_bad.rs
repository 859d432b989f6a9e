//! Jacobians, partial visibility (larger covariance, then "not tracked" with the reason) and bad input.

mod common;

use common::*;
use lusar_geometry::lsq::{DEFAULT_CHECK_STEP, check_jacobians};
use lusar_geometry::transform::params_from_isometry;
use lusar_tracking::stereo_reprojection::ReprojectionResidual;
use lusar_tracking::{
    MarkerObservations, NotTracked, PoseConfig, PoseMethod, PoseOutcome, ProbeMarker, Side,
    TrackerConfig, estimate_pose, track_frame,
};
use nalgebra::{Isometry3, Point2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn cfg(method: PoseMethod) -> PoseConfig {
    PoseConfig {
        method,
        ..PoseConfig::default()
    }
}

#[test]
fn reprojection_jacobians_are_right() {
    let rig = narrow_rig();
    let marker = ProbeMarker::paper();
    let pose = reconstruction_poses(7)[3];
    let x = params_from_isometry(&pose);
    for (camera, c_from_l) in [
        (&rig.left, Isometry3::identity()),
        (&rig.right, rig.right_from_left),
    ] {
        for p in marker.points().iter().step_by(7) {
            let r = ReprojectionResidual {
                camera: camera.clone(),
                camera_from_left: c_from_l,
                point: p.position,
                observed: Point2::new(300.0, 200.0),
            };
            let c = check_jacobians(&r, &[x.as_slice()], DEFAULT_CHECK_STEP).unwrap();
            assert!(c.max_rel_error() < 1e-6, "{c:?}");
        }
    }
}

fn sd_pos(o: &PoseOutcome) -> f64 {
    let p = o.pose().unwrap_or_else(|| panic!("{o:?}"));
    let s = p.std_devs();
    (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]).sqrt()
}

#[test]
fn partial_views_give_larger_covariance_then_a_reason() {
    let rig = narrow_rig();
    let marker = ProbeMarker::paper();
    let truth = reconstruction_poses(7)[0];
    let exact = exact_observations(&rig, &marker, &truth);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let full = noisy(&exact, 0.1, &mut rng);
    // One face only (the 7x2, ids 100..).
    let mut one_face = full.clone();
    for id in 0..21 {
        one_face.clear(id, Side::Left);
        one_face.clear(id, Side::Right);
    }
    // Part of a strip: 6 points of the 7x2.
    let mut part = MarkerObservations::new();
    for p in one_face
        .points()
        .iter()
        .filter(|p| [101, 102, 103, 109, 110, 111].contains(&p.id))
    {
        part.set(p.id, Side::Left, p.left.unwrap());
        part.set(p.id, Side::Right, p.right.unwrap());
    }
    // One camera only.
    let mut mono = full.clone();
    for p in full.points() {
        mono.clear(p.id, Side::Right);
    }
    for method in [
        PoseMethod::TriangulateRegister,
        PoseMethod::StereoReprojection,
    ] {
        let a = sd_pos(&estimate_pose(&rig, &marker, &full, &cfg(method)).unwrap());
        let b = sd_pos(&estimate_pose(&rig, &marker, &one_face, &cfg(method)).unwrap());
        println!("{method:?}: position sd full {a:.4}, one face {b:.4} mm");
        assert!(a < b);
        // Part of a strip: a larger covariance still (optimal), or too uncertain to be called tracked (paper).
        let o = estimate_pose(&rig, &marker, &part, &cfg(method)).unwrap();
        match method {
            PoseMethod::StereoReprojection => {
                let c = sd_pos(&o);
                println!("{method:?}: part of a strip (6 points) position sd {c:.4} mm");
                assert!(b < c);
            }
            PoseMethod::TriangulateRegister => {
                println!("{method:?}: part of a strip: {o:?}");
                assert!(matches!(
                    o,
                    PoseOutcome::NotTracked(NotTracked::IllConditioned { .. })
                ));
            }
        }
    }
    // One camera: the paper's method cannot, the optimal one can (larger covariance).
    let o = estimate_pose(&rig, &marker, &mono, &cfg(PoseMethod::TriangulateRegister)).unwrap();
    assert!(
        matches!(
            o,
            PoseOutcome::NotTracked(NotTracked::TooFewPoints { got: 0, .. })
        ),
        "{o:?}"
    );
    let o = estimate_pose(&rig, &marker, &mono, &cfg(PoseMethod::StereoReprojection)).unwrap();
    let d = sd_pos(&o);
    println!("optimal, left camera only: position sd {d:.4} mm");
    let (rot, pos) =
        lusar_geometry::transform::difference(&o.pose().unwrap().camera_from_probe, &truth);
    assert!(pos < 5.0 * d + 0.01 && rot < 0.05, "{pos} {rot}");
    // Too little: nothing, two points, one row (collinear).
    for method in [
        PoseMethod::TriangulateRegister,
        PoseMethod::StereoReprojection,
    ] {
        let o = estimate_pose(&rig, &marker, &MarkerObservations::new(), &cfg(method)).unwrap();
        assert_eq!(o, PoseOutcome::NotTracked(NotTracked::NoMarker));
        let mut two = MarkerObservations::new();
        let mut row = MarkerObservations::new();
        for p in full.points() {
            if p.id == 109 || p.id == 110 {
                two.set(p.id, Side::Left, p.left.unwrap());
                two.set(p.id, Side::Right, p.right.unwrap());
            }
            if (108..=115).contains(&p.id) {
                row.set(p.id, Side::Left, p.left.unwrap());
                row.set(p.id, Side::Right, p.right.unwrap());
            }
        }
        let o = estimate_pose(&rig, &marker, &two, &cfg(method)).unwrap();
        assert!(
            matches!(o, PoseOutcome::NotTracked(NotTracked::TooFewPoints { .. })),
            "{o:?}"
        );
        let o = estimate_pose(&rig, &marker, &row, &cfg(method)).unwrap();
        assert!(
            matches!(o, PoseOutcome::NotTracked(NotTracked::Collinear { .. })),
            "{o:?}"
        );
        println!(
            "{method:?}: {}",
            match o {
                PoseOutcome::NotTracked(w) => w.to_string(),
                _ => String::new(),
            }
        );
    }
    // Ill-conditioned: a strict limit turns the one-camera pose into a reason.
    let strict = PoseConfig {
        max_position_sd_mm: 1e-4,
        ..PoseConfig::default()
    };
    let o = estimate_pose(&rig, &marker, &mono, &strict).unwrap();
    assert!(
        matches!(
            o,
            PoseOutcome::NotTracked(NotTracked::IllConditioned { .. })
        ),
        "{o:?}"
    );
}

#[test]
fn bad_input_is_an_error_or_a_status() {
    let rig = narrow_rig();
    let marker = ProbeMarker::paper();
    // Wrong image size for the rig.
    let small = lusar_vision::GreyImage::filled(640, 480, 100).unwrap();
    let ok = lusar_vision::GreyImage::filled(WIDTH, HEIGHT, 100).unwrap();
    let e = track_frame(&rig, &marker, &small, &ok, &TrackerConfig::default()).unwrap_err();
    assert!(e.to_string().contains("left image is 640x480"), "{e}");
    // No marker visible: a status.
    let f = track_frame(&rig, &marker, &ok, &ok, &TrackerConfig::default()).unwrap();
    assert_eq!(f.outcome, PoseOutcome::NotTracked(NotTracked::NoMarker));
    // Inconsistent marker geometry.
    let mut m = ProbeMarker::paper();
    m.faces[1].id_offset = 5;
    assert!(lusar_tracking::Tracker::new(rig.clone(), m, TrackerConfig::default()).is_err());
    let mut m = ProbeMarker::paper();
    m.faces[0].squares_short = 3;
    let e = lusar_tracking::Tracker::new(rig.clone(), m, TrackerConfig::default()).unwrap_err();
    assert!(e.to_string().contains("strip"), "{e}");
    // Observations of ids that are not on the marker, non-finite pixels, bad options.
    let bad = vec![lusar_tracking::PointObservation {
        id: 50,
        left: Some(Point2::new(1.0, 1.0)),
        right: None,
    }];
    assert!(MarkerObservations::from_points(&marker, bad).is_err());
    let nan = vec![lusar_tracking::PointObservation {
        id: 1,
        left: Some(Point2::new(f64::NAN, 1.0)),
        right: None,
    }];
    assert!(MarkerObservations::from_points(&marker, nan).is_err());
    let c = PoseConfig {
        corner_sigma_px: -1.0,
        ..PoseConfig::default()
    };
    assert!(estimate_pose(&rig, &marker, &MarkerObservations::new(), &c).is_err());
}
