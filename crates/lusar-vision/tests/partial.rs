//! Partial views: a board cut by the image edge or occluded gives the corners it can identify, each with its true
//! id, or nothing; an ambiguous view (no board edge visible) gives nothing.

mod common;

use common::lab_board::render;
use common::render::Scene;
use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, detect_board};

/// Detects and checks every id against the truth; returns how many corners were reported.
fn check(name: &str, img: &GreyImage, truth: &[Option<[f64; 2]>], board: &BoardSpec) -> usize {
    let det = detect_board(img, board, &DetectorConfig::default()).unwrap();
    let Some(det) = det else {
        println!("{name}: nothing");
        return 0;
    };
    for c in &det.corners {
        let t = truth[c.id as usize]
            .unwrap_or_else(|| panic!("{name}: id {} reported but outside the image", c.id));
        let d = (c.xy[0] - t[0]).hypot(c.xy[1] - t[1]);
        assert!(
            d < 1.0,
            "{name}: id {} is {d:.2} px from its truth: WRONG ID",
            c.id
        );
    }
    println!(
        "{name}: {} of {} corners, all ids right",
        det.corners.len(),
        board.len()
    );
    det.corners.len()
}

#[test]
fn board_cut_by_the_image_edge_keeps_its_ids() {
    let mut identified = 0;
    for (k, shift) in [
        [-250.0, 0.0],
        [250.0, 0.0],
        [0.0, 170.0],
        [0.0, -170.0],
        [-230.0, -150.0],
    ]
    .iter()
    .enumerate()
    {
        let scene = Scene {
            square_px: 40.0,
            shift_px: *shift,
            roll_deg: 3.0,
            tilt_deg: [10.0, 5.0],
            seed: 600 + k as u64,
            ..Scene::default()
        };
        let r = render(&scene);
        let board = BoardSpec::new(scene.cols, scene.rows).unwrap();
        let visible = r.truth.iter().filter(|t| t.is_some()).count();
        assert!(visible < board.len(), "case {k} is not partial");
        if check(&format!("cut {shift:?}"), &r.image, &r.truth, &board) > 0 {
            identified += 1;
        }
    }
    // With three board edges in view, the ids are unique: most cut views must be identified.
    assert!(
        identified >= 3,
        "only {identified} of 5 cut views identified"
    );
}

/// Fewest corners an identified occluded view must give, and fewest such views of the three (measured: the tall
/// occluder splits the board and gives nothing; the long thin one leaves 25 corners, the square one 44).
const OCCLUDED_MIN_CORNERS: usize = 20;
/// See [`OCCLUDED_MIN_CORNERS`].
const OCCLUDED_MIN_VIEWS: usize = 2;
/// Fewest corners over the three occluded views (measured 69).
const OCCLUDED_MIN_TOTAL: usize = 60;

#[test]
fn occluded_board_keeps_its_ids_or_gives_nothing() {
    let mut counts = Vec::new();
    for (k, rect) in [
        (250, 150, 60, 200),
        (150, 200, 400, 40),
        (300, 100, 120, 120),
    ]
    .iter()
    .enumerate()
    {
        let scene = Scene {
            square_px: 32.0,
            roll_deg: 8.0,
            seed: 700 + k as u64,
            ..Scene::default()
        };
        let r = render(&scene);
        let (x0, y0, w, h) = *rect;
        let mut data = r.image.data().to_vec();
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                data[y * 640 + x] = 90;
            }
        }
        let img = GreyImage::from_raw(640, 480, data).unwrap();
        let board = BoardSpec::new(scene.cols, scene.rows).unwrap();
        counts.push(check(&format!("occluded {rect:?}"), &img, &r.truth, &board));
    }
    let identified = counts
        .iter()
        .filter(|&&n| n >= OCCLUDED_MIN_CORNERS)
        .count();
    assert!(
        identified >= OCCLUDED_MIN_VIEWS,
        "corners per occluded view: {counts:?}"
    );
    assert!(
        counts.iter().sum::<usize>() >= OCCLUDED_MIN_TOTAL,
        "corners per occluded view: {counts:?}"
    );
}

#[test]
fn interior_view_without_any_board_edge_gives_nothing() {
    // 60 px squares of a 15x11 board: the image sees only the interior, so the offset cannot be known.
    let scene = Scene {
        square_px: 60.0,
        cols: 15,
        rows: 11,
        roll_deg: 4.0,
        seed: 800,
        ..Scene::default()
    };
    let r = render(&scene);
    let board = BoardSpec::new(15, 11).unwrap();
    assert!(r.truth.iter().any(|t| t.is_none()));
    assert_eq!(
        check("interior", &r.image, &r.truth, &board),
        0,
        "an ambiguous view must give nothing"
    );
}

#[test]
fn colour_symmetric_board_with_a_cut_side_keeps_its_ids() {
    // 8x6: cols + rows even, so a 180° turn keeps the colouring; with one side of the board (its outer squares)
    // cut by the image edge, the ids rest on the three visible sides alone. Every inner corner is in view, and
    // every one is found (measured: 48 of 48 in both views).
    for (k, shift) in [[-220.0, 0.0], [0.0, 150.0]].iter().enumerate() {
        let scene = Scene {
            square_px: 40.0,
            cols: 8,
            rows: 6,
            shift_px: *shift,
            seed: 900 + k as u64,
            ..Scene::default()
        };
        let r = render(&scene);
        let visible = r.truth.iter().filter(|t| t.is_some()).count();
        let n = check(
            &format!("8x6 cut {shift:?}"),
            &r.image,
            &r.truth,
            &BoardSpec::new(8, 6).unwrap(),
        );
        assert_eq!(n, visible, "8x6 cut {shift:?}: corners found");
    }
}

#[test]
fn two_row_strip_is_found_by_the_same_machinery() {
    // The probe's strip markers have two rows of inner corners: no corner has four links.
    let scene = Scene {
        square_px: 25.0,
        cols: 6,
        rows: 2,
        roll_deg: 12.0,
        tilt_deg: [20.0, 0.0],
        seed: 1000,
        ..Scene::default()
    };
    let r = render(&scene);
    let n = check(
        "strip 6x2",
        &r.image,
        &r.truth,
        &BoardSpec::new(6, 2).unwrap(),
    );
    assert_eq!(n, 12, "strip not found complete");
}
