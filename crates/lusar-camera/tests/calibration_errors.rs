//! Bad input to mono and stereo calibration gives a typed error naming the problem, never a panic or a silently
//! wrong calibration.

mod calibration_synthetic;

use calibration_synthetic as syn;
use lusar_camera::CameraError;
use lusar_camera::calibration::{
    CalibrationView, MonoOptions, StereoOptions, calibrate_mono, calibrate_stereo,
    check_stereo_pairing,
};
use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn good(n: usize) -> (Vec<CalibrationView>, Vec<CalibrationView>) {
    let poses = syn::poses(3, n, 0.6);
    let right_poses: Vec<_> = poses.iter().map(|p| syn::right_from_left() * p).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    (
        syn::views(&syn::left_camera(), &poses, 0.2, &mut rng),
        syn::views(&syn::right_camera(), &right_poses, 0.2, &mut rng),
    )
}

fn mono(views: &[CalibrationView]) -> Result<lusar_camera::MonoCalibration, CameraError> {
    calibrate_mono(views, 1280, 1024, &MonoOptions::default())
}

/// Corner noise of [`good`] (px per axis).
const NOISE_PX: f64 = 0.2;

/// The RMS reprojection error (OpenCV's: `sqrt(Σ|e|² / N)` over N corners, two axes each) that noise of
/// [`NOISE_PX`] per axis gives after fitting `params` parameters to `corners` corners:
/// `σ √2 · sqrt((2N − params) / 2N)`.
fn expected_rms(corners: usize, params: usize) -> f64 {
    let n2 = 2.0 * corners as f64;
    NOISE_PX * 2f64.sqrt() * ((n2 - params as f64) / n2).sqrt()
}

/// Allowed relative departure of the RMS from [`expected_rms`]: the RMS of 2N = 864 squared normal residuals has a
/// relative standard deviation of about 1/sqrt(2 · 2N) = 2.4%, so 10% is four of them; a calibration that does not
/// converge (or fits the noise) leaves that band.
const RMS_RELATIVE_TOLERANCE: f64 = 0.10;
/// Parameters recovered within this many of their own standard deviations.
const SIGMAS: f64 = 4.0;

#[test]
fn the_good_case_works() {
    let (l, r) = good(8);
    let m = mono(&l).unwrap();
    // 9 free intrinsics (skew fixed) and 6 per view.
    let corners: usize = l.iter().map(|v| v.image_points.len()).sum();
    let expected = expected_rms(m.num_points, 9 + 6 * l.len());
    println!(
        "mono: RMS {:.4} px over {} of {corners} corners (expected {expected:.4}); fx {:.2} ± {:.2}",
        m.rms_px,
        m.num_points,
        m.camera.fx(),
        m.intrinsics_std[0]
    );
    assert_eq!(m.num_points, corners, "no corner of clean data is dropped");
    assert!(
        (m.rms_px / expected - 1.0).abs() < RMS_RELATIVE_TOLERANCE,
        "mono RMS {} px, expected {expected}",
        m.rms_px
    );
    let truth = syn::left_camera().to_params();
    let ours = m.camera.to_params();
    for i in [0, 1, 2, 3, 5] {
        assert!(
            (ours[i] - truth[i]).abs() < SIGMAS * m.intrinsics_std[i],
            "intrinsic {i}: {} vs truth {} (σ {})",
            ours[i],
            truth[i],
            m.intrinsics_std[i]
        );
    }

    let s = calibrate_stereo(
        &l,
        &r,
        1280,
        1024,
        &MonoOptions::default(),
        &StereoOptions::default(),
    )
    .unwrap();
    let t = s.right_from_left.translation.vector;
    let t_truth = syn::right_from_left().translation.vector;
    // Both cameras' 9 intrinsics, 6 per left view and 6 for right_from_left.
    let expected = expected_rms(s.num_points.0 + s.num_points.1, 18 + 6 * l.len() + 6);
    println!(
        "stereo: RMS {:.4} px (expected {expected:.4}); T {:?} ± {:?} (truth {:?})",
        s.rms_px,
        t.as_slice(),
        s.translation_std.as_slice(),
        t_truth.as_slice()
    );
    assert!(
        (s.rms_px / expected - 1.0).abs() < RMS_RELATIVE_TOLERANCE,
        "stereo RMS {} px, expected {expected}",
        s.rms_px
    );
    for i in 0..3 {
        assert!(
            (t[i] - t_truth[i]).abs() < SIGMAS * s.translation_std[i],
            "T[{i}] {} vs truth {} (σ {})",
            t[i],
            t_truth[i],
            s.translation_std[i]
        );
    }
}

#[test]
fn fewer_than_three_views() {
    let (l, _) = good(3);
    assert!(matches!(
        mono(&l[..2]),
        Err(CameraError::TooFewViews { needed: 3, got: 2 })
    ));
    assert!(matches!(
        mono(&[]),
        Err(CameraError::TooFewViews { got: 0, .. })
    ));
}

#[test]
fn too_few_points_for_a_homography() {
    let (mut l, _) = good(4);
    l[2].board_points.truncate(3);
    l[2].image_points.truncate(3);
    l[2].point_ids.truncate(3);
    let err = mono(&l).unwrap_err();
    assert!(
        matches!(&err, CameraError::TooFewPoints { view, needed: 4, got: 3 } if view == "view02"),
        "{err}"
    );
}

#[test]
fn non_finite_points_name_view_and_index() {
    let (mut l, _) = good(4);
    l[1].image_points[7].x = f64::NAN;
    let err = mono(&l).unwrap_err();
    assert!(
        matches!(&err, CameraError::NonFinitePoint { view, what: "image point", index: 7 } if view == "view01"),
        "{err}"
    );
    let (mut l, _) = good(4);
    l[3].board_points[0].y = f64::INFINITY;
    assert!(matches!(
        mono(&l),
        Err(CameraError::NonFinitePoint {
            what: "board point",
            index: 0,
            ..
        })
    ));
}

#[test]
fn inconsistent_views() {
    let (mut l, _) = good(4);
    l[0].image_points.pop();
    assert!(matches!(mono(&l), Err(CameraError::CalibrationInput(m)) if m.contains("view00")));
    let (mut l, _) = good(4);
    l[1].board_points[3] = Point3::new(1.0, 2.0, 0.5);
    assert!(matches!(mono(&l), Err(CameraError::CalibrationInput(m)) if m.contains("z = 0")));
    let (mut l, _) = good(4);
    l[2].point_ids[5] = l[2].point_ids[4];
    assert!(matches!(mono(&l), Err(CameraError::CalibrationInput(m)) if m.contains("twice")));
    let (l, _) = good(4);
    assert!(matches!(
        calibrate_mono(&l, 0, 1024, &MonoOptions::default()),
        Err(CameraError::InvalidImageSize { .. })
    ));
    let guess = MonoOptions {
        intrinsic_guess: Some(
            lusar_camera::CameraModel::pinhole(640, 480, 500.0, 500.0, 320.0, 240.0).unwrap(),
        ),
        ..Default::default()
    };
    assert!(
        matches!(calibrate_mono(&l, 1280, 1024, &guess), Err(CameraError::CalibrationInput(m)) if m.contains("guess"))
    );
}

#[test]
fn collinear_points_have_no_homography() {
    let (mut l, _) = good(4);
    let v = &mut l[1];
    for (k, (b, q)) in v
        .board_points
        .iter_mut()
        .zip(&mut v.image_points)
        .enumerate()
    {
        *b = Point3::new(k as f64, 0.0, 0.0);
        q.y = 100.0 + 0.5 * q.x;
    }
    let err = mono(&l).unwrap_err();
    assert!(
        matches!(&err, CameraError::IllConditioned(m) if m.contains("view01") && m.contains("collinear")),
        "{err}"
    );
}

#[test]
fn stereo_views_that_do_not_pair_up() {
    let (l, r) = good(5);
    let run = |l: &[CalibrationView], r: &[CalibrationView]| {
        calibrate_stereo(
            l,
            r,
            1280,
            1024,
            &MonoOptions::default(),
            &StereoOptions::default(),
        )
    };
    // different counts
    assert!(
        matches!(run(&l, &r[..4]), Err(CameraError::CalibrationInput(m)) if m.contains("5 left views but 4"))
    );
    // different names
    let mut r2 = r.clone();
    r2[2].name = "other".into();
    assert!(
        matches!(run(&l, &r2), Err(CameraError::CalibrationInput(m)) if m.contains("\"other\""))
    );
    // different point counts in one view
    let mut r3 = r.clone();
    r3[1].board_points.pop();
    r3[1].image_points.pop();
    r3[1].point_ids.pop();
    assert!(
        matches!(run(&l, &r3), Err(CameraError::CalibrationInput(m)) if m.contains("54 points on the left but 53"))
    );
    // different point ids
    let mut r4 = r.clone();
    r4[3].point_ids.swap(0, 1);
    let err = check_stereo_pairing(&l, &r4).unwrap_err();
    assert!(
        matches!(&err, CameraError::CalibrationInput(m) if m.contains("view03") && m.contains("id")),
        "{err}"
    );
}

#[test]
fn views_parallel_to_the_image_plane_are_refused() {
    // 15 views tilted by at most 0.3°: the focal length trades off against distance.
    let poses = syn::poses(5, 15, 0.005);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let l = syn::views(&syn::left_camera(), &poses, 0.2, &mut rng);
    let err = mono(&l).unwrap_err();
    println!("{err}");
    assert!(
        matches!(&err, CameraError::IllConditioned(m) if m.contains("focal") || m.contains("not all determined")),
        "{err}"
    );
}

#[test]
fn parallel_views_with_a_guess_are_refused_by_the_focal_sigma() {
    // With an intrinsic guess the closed form is skipped: the focal length's relative σ is what refuses.
    let poses = syn::poses(5, 15, 0.005);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let l = syn::views(&syn::left_camera(), &poses, 0.2, &mut rng);
    let options = MonoOptions {
        intrinsic_guess: Some(syn::left_camera()),
        ..Default::default()
    };
    let err = calibrate_mono(&l, 1280, 1024, &options).unwrap_err();
    println!("{err}");
    assert!(matches!(&err, CameraError::IllConditioned(_)), "{err}");
    // The same guess with well-tilted views is accepted.
    let (good_views, _) = good(8);
    assert!(calibrate_mono(&good_views, 1280, 1024, &options).is_ok());
}
