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

#[test]
fn the_good_case_works() {
    let (l, r) = good(8);
    assert!(mono(&l).is_ok());
    assert!(
        calibrate_stereo(
            &l,
            &r,
            1280,
            1024,
            &MonoOptions::default(),
            &StereoOptions::default()
        )
        .is_ok()
    );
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
