//! Input that holds no board, the wrong board, or cannot be used: `Ok(None)` or a typed error, never a panic.

mod common;

use lusar_geometry::GeometryError;
use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, VisionError, detect_board};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn board96() -> BoardSpec {
    BoardSpec::new(9, 6).unwrap()
}

#[test]
fn blank_noise_and_natural_like_images_have_no_board() {
    let cfg = DetectorConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let noise = GreyImage::from_raw(
        720,
        486,
        (0..720 * 486).map(|_| rng.random::<u8>()).collect(),
    )
    .unwrap();
    let gauss = GreyImage::from_raw(
        720,
        486,
        (0..720 * 486)
            .map(|_| (128.0 + 20.0 * (rng.random::<f64>() - 0.5)) as u8)
            .collect(),
    )
    .unwrap();
    for (name, img) in [
        ("blank", GreyImage::filled(720, 486, 128).unwrap()),
        ("black", GreyImage::filled(720, 486, 0).unwrap()),
        ("white", GreyImage::filled(720, 486, 255).unwrap()),
        ("noise", noise),
        ("low noise", gauss),
        ("natural-like", common::natural_like(720, 486, 11)),
    ] {
        assert!(
            detect_board(&img, &board96(), &cfg).unwrap().is_none(),
            "{name}: found a board"
        );
    }
}

#[test]
fn wrong_board_size_is_not_found() {
    let Some(dir) = common::stereo_dir() else {
        return;
    };
    let img = GreyImage::load(dir.join("left01.jpg")).unwrap();
    let cfg = DetectorConfig::default();
    for (c, r) in [(8, 6), (9, 5), (10, 7), (7, 4), (10, 6), (6, 9)] {
        let det = detect_board(&img, &BoardSpec::new(c, r).unwrap(), &cfg).unwrap();
        // 6x9 is the same board turned: it must be found, with its ids in that board's own order.
        if (c, r) == (6, 9) {
            assert!(
                det.is_some_and(|d| d.is_complete()),
                "6x9 (the board turned) not found"
            );
        } else {
            assert!(det.is_none(), "{c}x{r} found in a 9x6 image");
        }
    }
}

#[test]
fn invalid_boards_and_configs_are_errors() {
    let img = GreyImage::filled(64, 64, 0).unwrap();
    for (c, r) in [(1, 5), (5, 1), (0, 0), (2000, 3)] {
        let b = BoardSpec {
            cols: c,
            rows: r,
            square_size: 1.0,
            first_square: lusar_vision::SquareColour::Dark,
        };
        assert!(matches!(
            detect_board(&img, &b, &DetectorConfig::default()),
            Err(VisionError::Board(GeometryError::InvalidBoard { .. }))
        ));
    }
    for cfg in [
        DetectorConfig {
            window_ratio: 0.0,
            ..Default::default()
        },
        DetectorConfig {
            relative_threshold: f32::NAN,
            ..Default::default()
        },
        DetectorConfig {
            min_half_window: 9.0,
            max_half_window: 4.0,
            ..Default::default()
        },
        DetectorConfig {
            min_corners: 2,
            ..Default::default()
        },
        DetectorConfig {
            max_square_px: f32::INFINITY,
            ..Default::default()
        },
    ] {
        assert!(
            matches!(
                detect_board(&img, &board96(), &cfg),
                Err(VisionError::InvalidConfig { .. })
            ),
            "{cfg:?}"
        );
    }
}

#[test]
fn unreadable_non_image_and_empty_inputs_are_typed_errors() {
    let dir = lusar_testdata::scratch("vision-bad-input");
    assert!(matches!(
        GreyImage::load(dir.join("does-not-exist.png")),
        Err(VisionError::Io { .. })
    ));
    let text = dir.join("not-an-image.png");
    std::fs::write(&text, "this is text, not a PNG").unwrap();
    assert!(matches!(
        GreyImage::load(&text),
        Err(VisionError::Decode { .. })
    ));
    let truncated = dir.join("truncated.png");
    let mut png = Vec::new();
    GreyImage::filled(8, 8, 9)
        .unwrap()
        .save_png(&truncated)
        .unwrap();
    png.extend_from_slice(&std::fs::read(&truncated).unwrap()[..20]);
    std::fs::write(&truncated, &png).unwrap();
    assert!(matches!(
        GreyImage::load(&truncated),
        Err(VisionError::Decode { .. })
    ));
    assert!(matches!(
        GreyImage::from_raw(0, 5, vec![]),
        Err(VisionError::EmptyImage { .. })
    ));
    assert!(matches!(
        GreyImage::from_raw(5, 0, vec![]),
        Err(VisionError::EmptyImage { .. })
    ));
    assert!(matches!(
        GreyImage::from_raw(3, 3, vec![0; 8]),
        Err(VisionError::BufferSize { .. })
    ));
    assert!(matches!(
        GreyImage::decode(&[]),
        Err(VisionError::Decode { .. })
    ));
}

#[test]
fn tiny_and_random_images_never_panic() {
    let cfg = DetectorConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..300 {
        let (w, h) = (rng.random_range(1..80u32), rng.random_range(1..80u32));
        let kind = rng.random_range(0..3);
        let data: Vec<u8> = (0..w * h)
            .map(|k| match kind {
                0 => rng.random(),
                1 => {
                    if ((k % w) / 4 + (k / w) / 4) % 2 == 0 {
                        20
                    } else {
                        230
                    }
                }
                _ => 0,
            })
            .collect();
        let img = GreyImage::from_raw(w, h, data).unwrap();
        let _ = detect_board(&img, &BoardSpec::new(3, 3).unwrap(), &cfg).unwrap();
        let _ = detect_board(&img, &board96(), &cfg).unwrap();
    }
}

#[test]
fn decode_and_encode_errors_keep_the_image_crate_error_as_their_source() {
    use std::error::Error as _;
    let dir = lusar_testdata::scratch("vision-error-source");
    let text = dir.join("not-an-image.png");
    std::fs::write(&text, "this is text, not a PNG").unwrap();
    let err = GreyImage::load(&text).unwrap_err();
    assert!(matches!(err, VisionError::Decode { .. }), "{err}");
    let cause = err.source().expect("a decode error keeps its cause");
    assert!(
        cause.downcast_ref::<image::ImageError>().is_some(),
        "{cause:?}"
    );
    assert!(err.to_string().contains("not-an-image.png"), "{err}");
    assert!(err.to_string().contains(&cause.to_string()), "{err}");

    // Writing into a folder that does not exist: the encoder's error is kept too.
    let missing = dir.join("no-such-folder").join("out.png");
    let err = GreyImage::filled(4, 4, 7)
        .unwrap()
        .save_png(&missing)
        .unwrap_err();
    assert!(matches!(err, VisionError::Encode { .. }), "{err}");
    let cause = err.source().expect("an encode error keeps its cause");
    assert!(
        cause.downcast_ref::<image::ImageError>().is_some(),
        "{cause:?}"
    );
}
