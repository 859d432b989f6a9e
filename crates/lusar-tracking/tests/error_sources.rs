//! Errors keep their cause: `std::error::Error::source()` is the other library's original error (the detector's
//! refusal of a strip, serde_json's parse error), and the message keeps the location it names (face, file and line).

use std::error::Error as _;
use std::path::Path;

use lusar_models::{FaceColour, MarkerFace};
use lusar_tracking::TrackingError;
use lusar_tracking::detect::strip_spec;
use lusar_tracking::phantom_registration::parse_picked_json;
use nalgebra::Isometry3;

#[test]
fn a_face_that_is_no_strip_keeps_the_detector_refusal() {
    let face = MarkerFace {
        name: "wide".into(),
        squares_long: 6,
        squares_short: 3,
        square_mm: 3.0,
        first_square: FaceColour::Dark,
        id_offset: 0,
        probe_from_face: Isometry3::identity(),
    };
    let err = strip_spec(&face).unwrap_err();
    assert!(matches!(err, TrackingError::FaceStrip { .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.starts_with("face `wide` cannot be detected as a strip: "),
        "{text}"
    );
    let cause = err.source().expect("the detector's refusal is kept");
    assert!(
        matches!(
            cause.downcast_ref::<lusar_vision::VisionError>(),
            Some(lusar_vision::VisionError::InvalidStrip {
                squares_short: 3,
                ..
            })
        ),
        "{cause:?}"
    );
}

#[test]
fn unreadable_picked_fiducials_keep_the_parser_error() {
    let err = parse_picked_json(
        "{\n  \"fiducials\": [\n    {\"name\": \"A\", \"left\": [1, 2]}\n  ]\n}\n",
        Path::new("picked.json"),
    )
    .unwrap_err();
    assert!(matches!(err, TrackingError::ConfigJson { .. }), "{err}");
    let text = err.to_string();
    assert!(text.starts_with("picked.json:3: "), "{text}");
    let cause = err.source().expect("the parser's error is kept");
    let json = cause
        .downcast_ref::<serde_json::Error>()
        .expect("a serde_json error");
    assert_eq!(json.line(), 3);
    assert!(text.contains(&json.to_string()), "{text}");
}
