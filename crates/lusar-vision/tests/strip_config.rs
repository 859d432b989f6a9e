//! Every [`StripConfig`] field is used: changed from its default, it changes what `detect_strip` reports on a
//! rendered strip, in the direction its documentation gives; out-of-range values are errors naming the field.

mod common;

use common::lab_board::render;
use common::render::Scene;
use lusar_vision::{
    DetectorConfig, GreyImage, RefineMethod, StripConfig, StripDetection, StripSpec, VisionError,
    detect_strip,
};

/// A 7x2 strip rendered as in `tests/strip_render.rs` (blur 0.7 px, noise 2 grey levels).
fn strip_image(sq: f64, tilt: [f64; 2], roll: f64, shift: [f64; 2], seed: u64) -> GreyImage {
    render(&Scene {
        cols: 6,
        rows: 1,
        square_px: sq,
        tilt_deg: tilt,
        roll_deg: roll,
        shift_px: shift,
        margin_squares: 1.0,
        blur: 0.7,
        noise: 2.0,
        seed,
        ..Scene::default()
    })
    .image
}

fn spec() -> StripSpec {
    StripSpec::new(7, 3.175).unwrap()
}

fn detect(img: &GreyImage, cfg: &StripConfig) -> Option<StripDetection> {
    detect_strip(img, &spec(), cfg).unwrap()
}

fn ids(d: &StripDetection) -> Vec<u32> {
    d.points.iter().map(|p| p.id).collect()
}

/// Inner corners (vertex row 1, columns 1..=6) among the points.
fn inner(d: &StripDetection) -> usize {
    d.points
        .iter()
        .filter(|p| p.id / 8 == 1 && p.id % 8 != 0 && p.id % 8 != 7)
        .count()
}

/// Largest distance between the points of two detections with the same ids (pixels).
fn moved(a: &StripDetection, b: &StripDetection) -> f64 {
    assert_eq!(ids(a), ids(b), "a refinement setting changed the ids");
    a.points
        .iter()
        .zip(&b.points)
        .map(|(p, q)| (p.xy[0] - q.xy[0]).hypot(p.xy[1] - q.xy[1]))
        .fold(0.0, f64::max)
}

#[test]
fn every_field_changes_the_result() {
    let d = StripConfig::default();
    // A whole 7x2 at 12 px squares, and one cut by the image's left edge at 16 px squares (five inner corners
    // left; the half resolution sees no complete row, so the full-resolution region search runs).
    let full = strip_image(12.0, [10.0, -8.0], 15.0, [0.0, 0.0], 100);
    let cut = strip_image(16.0, [8.0, 6.0], 0.0, [-340.0, 0.0], 105);
    let base = detect(&full, &d).expect("full view: found");
    assert_eq!(base.points.len(), 24, "full view: every vertex");
    let base_cut = detect(&cut, &d).expect("cut view: found");
    assert_eq!(inner(&base_cut), 5, "cut view: five inner corners");
    // Measured: 16 of its 24 points (5 inner corners, 11 border vertices).
    assert_eq!(base_cut.points.len(), 16, "cut view: points");

    // The saddle search: a threshold only the strongest peak passes, or links shorter than the squares, find no
    // row; corners found with a higher smallest contrast, but border vertices need twice it (the strip's
    // contrast is about 170 grey levels), so only the six inner corners are left.
    let none = [
        (
            "relative_threshold",
            StripConfig {
                relative_threshold: 0.99,
                ..d.clone()
            },
        ),
        (
            "max_square_px",
            StripConfig {
                max_square_px: 8.0,
                ..d.clone()
            },
        ),
    ];
    for (field, cfg) in none {
        assert!(detect(&full, &cfg).is_none(), "{field}: still found");
    }
    let dim = detect(
        &full,
        &StripConfig {
            min_contrast: 100.0,
            ..d.clone()
        },
    )
    .expect("min_contrast 100: inner corners");
    assert_eq!(
        (dim.points.len(), inner(&dim)),
        (6, 6),
        "min_contrast 100: inner corners only"
    );
    let no_border = detect(
        &full,
        &StripConfig {
            border_contrast_ratio: 20.0,
            ..d.clone()
        },
    )
    .expect("border_contrast_ratio 20: inner corners");
    assert_eq!(
        (no_border.points.len(), inner(&no_border)),
        (6, 6),
        "border_contrast_ratio 20: inner corners only"
    );

    // Refinement: the same ids, the points moved (within the refiners' differences, far below a wrong corner).
    // Measured moves: 0.088 (saddle fit), 0.070, 0.024, 0.069 px, and 0.0001 px for the border check window (it
    // only corrects the across vectors that predict the border lines).
    let refinement = [
        (
            "refine",
            StripConfig {
                refine: RefineMethod::SaddleFit,
                ..d.clone()
            },
        ),
        (
            "window_ratio",
            StripConfig {
                window_ratio: 0.25,
                ..d.clone()
            },
        ),
        (
            "min_half_window",
            StripConfig {
                min_half_window: 6.0,
                ..d.clone()
            },
        ),
        (
            "max_half_window",
            StripConfig {
                max_half_window: 3.0,
                ..d.clone()
            },
        ),
        (
            "border_window_ratio",
            StripConfig {
                border_window_ratio: 0.2,
                ..d.clone()
            },
        ),
    ];
    for (field, cfg) in refinement {
        let r = detect(&full, &cfg).unwrap_or_else(|| panic!("{field}: not found"));
        let m = moved(&base, &r);
        println!("{field}: points moved by up to {m:.4} px");
        assert!(m > 0.0 && m < 0.3, "{field}: moved {m} px");
    }

    // The partial view: five inner corners are too few when six are required; with no margin around the half
    // resolution's peaks the full-resolution search misses structure near the cut (one point fewer, measured).
    assert!(
        detect(
            &cut,
            &StripConfig {
                min_inner_corners: 6,
                ..d.clone()
            }
        )
        .is_none(),
        "min_inner_corners 6: the cut view's five corners accepted"
    );
    let narrow = detect(
        &cut,
        &StripConfig {
            full_res_margin_px: 0.0,
            ..d.clone()
        },
    )
    .expect("full_res_margin_px 0: found");
    assert!(
        narrow.points.len() < base_cut.points.len(),
        "full_res_margin_px 0: {} points, default {}",
        narrow.points.len(),
        base_cut.points.len()
    );
}

#[test]
fn from_detector_config_takes_the_shared_fields() {
    assert_eq!(
        StripConfig::from(&DetectorConfig::default()),
        StripConfig::default(),
        "the shared defaults agree"
    );
    let cfg = DetectorConfig {
        relative_threshold: 0.1,
        min_contrast: 20.0,
        max_square_px: 50.0,
        refine: RefineMethod::SaddleFit,
        window_ratio: 0.3,
        min_half_window: 3.0,
        max_half_window: 6.0,
        min_corners: 9,
    };
    assert_eq!(
        StripConfig::from(&cfg),
        StripConfig {
            relative_threshold: 0.1,
            min_contrast: 20.0,
            max_square_px: 50.0,
            refine: RefineMethod::SaddleFit,
            window_ratio: 0.3,
            min_half_window: 3.0,
            max_half_window: 6.0,
            ..StripConfig::default()
        }
    );
}

#[test]
fn out_of_range_values_are_errors_naming_the_field() {
    let img = GreyImage::filled(64, 64, 128).unwrap();
    let d = StripConfig::default();
    let cases = [
        (
            "relative_threshold",
            StripConfig {
                relative_threshold: 1.0,
                ..d.clone()
            },
        ),
        (
            "min_contrast",
            StripConfig {
                min_contrast: f32::NAN,
                ..d.clone()
            },
        ),
        (
            "max_square_px",
            StripConfig {
                max_square_px: 3.0,
                ..d.clone()
            },
        ),
        (
            "window_ratio",
            StripConfig {
                window_ratio: 0.0,
                ..d.clone()
            },
        ),
        (
            "border_window_ratio",
            StripConfig {
                border_window_ratio: 1.5,
                ..d.clone()
            },
        ),
        (
            "min_half_window",
            StripConfig {
                min_half_window: 9.0,
                max_half_window: 4.0,
                ..d.clone()
            },
        ),
        (
            "min_inner_corners",
            StripConfig {
                min_inner_corners: 1,
                ..d.clone()
            },
        ),
        (
            "full_res_margin_px",
            StripConfig {
                full_res_margin_px: -1.0,
                ..d.clone()
            },
        ),
        (
            "border_contrast_ratio",
            StripConfig {
                border_contrast_ratio: f32::INFINITY,
                ..d.clone()
            },
        ),
    ];
    for (field, cfg) in cases {
        match detect_strip(&img, &spec(), &cfg) {
            Err(VisionError::InvalidConfig { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    assert!(detect_strip(&img, &spec(), &d).unwrap().is_none());
}
