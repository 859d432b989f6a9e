//! Reading OpenCV FileStorage YAML: the formats written by OpenCV's samples, and typed errors for bad files.

use lusar_camera::{CameraError, CameraModel, StereoRig};

const STEREO: &str = "%YAML:1.0
---
image_width: 640
image_height: 480
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 532.8, 0., 342.5, 0., 532.9, 233.9, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.281, 0.0273, 0.00122, -0.00013, 0.1585 ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 537.4, 0., 327.6, 0., 536.9, 248.9, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.297, 0.1497, -0.00076, 0.00032, -0.0663 ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -3.328, 0.037, 0.0148 ]
";

const MONO: &str = "%YAML:1.0
---
calibration_time: \"Mon 01 Jan 2024\"
image_width: 720
image_height: 486
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0.5, 360, 0., 801., 243., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ -0.3, 0.1, 0.001, -0.002 ]
avg_reprojection_error: 0.2
";

fn bad_key(r: Result<impl std::fmt::Debug, CameraError>) -> (String, u64, String) {
    match r {
        Err(CameraError::BadKey {
            key,
            line,
            reason,
            path,
        }) => {
            assert_eq!(path.to_str().unwrap(), "test.yml");
            (key, line, reason)
        }
        // A value the model refused keeps the refusal as its source; its text is the reason.
        Err(CameraError::RefusedKey {
            key,
            line,
            source,
            path,
        }) => {
            assert_eq!(path.to_str().unwrap(), "test.yml");
            (key, line, source.to_string())
        }
        other => panic!("expected BadKey or RefusedKey, got {other:?}"),
    }
}

#[test]
fn reads_stereo_calib_sample_keys() {
    let rig = StereoRig::from_opencv_yaml_str(STEREO, "test.yml").unwrap();
    assert_eq!((rig.left.width(), rig.left.height()), (640, 480));
    assert_eq!(rig.left.fx(), 532.8);
    assert_eq!(rig.left.cy(), 233.9);
    assert_eq!(rig.left.distortion().k3, 0.1585);
    assert_eq!(rig.right.distortion().k1, -0.297);
    assert_eq!(rig.right.cx(), 327.6);
    assert_eq!(rig.right_from_left.translation.vector.x, -3.328);
}

#[test]
fn reads_mono_calibration_sample_with_four_terms_and_skew() {
    let cam = CameraModel::from_opencv_yaml_str(MONO, "test.yml").unwrap();
    assert_eq!((cam.width(), cam.height()), (720, 486));
    assert_eq!(cam.fx(), 800.0);
    assert_eq!(cam.skew(), 0.5);
    assert_eq!(cam.cx(), 360.0); // an integer in `data` reads as a number
    assert_eq!(cam.distortion().p2, -0.002);
    assert_eq!(cam.distortion().k3, 0.0);
}

#[test]
fn header_without_document_marker_and_without_header() {
    // The same camera as the full file: the header lines change how the text is framed, not what it says.
    let reference = CameraModel::from_opencv_yaml_str(MONO, "test.yml").unwrap();
    assert_eq!(reference.fx(), 800.0);
    let no_marker = MONO.replacen("---\n", "", 1);
    assert_ne!(no_marker, MONO);
    assert_eq!(
        CameraModel::from_opencv_yaml_str(&no_marker, "test.yml").unwrap(),
        reference
    );
    let plain = MONO.replacen("%YAML:1.0\n---\n", "", 1);
    assert!(!plain.contains("%YAML"));
    assert_eq!(
        CameraModel::from_opencv_yaml_str(&plain, "test.yml").unwrap(),
        reference
    );
}

#[test]
fn missing_keys_are_named() {
    let no_r = STEREO.replace("R: !!opencv-matrix", "R_unused: !!opencv-matrix");
    match StereoRig::from_opencv_yaml_str(&no_r, "test.yml") {
        Err(CameraError::MissingKey { key, path }) => {
            assert_eq!(key, "R");
            assert_eq!(path.to_str().unwrap(), "test.yml");
        }
        other => panic!("expected MissingKey, got {other:?}"),
    }
    let no_width = MONO.replace("image_width: 720\n", "");
    match CameraModel::from_opencv_yaml_str(&no_width, "test.yml") {
        Err(CameraError::MissingKey { key, .. }) => assert_eq!(key, "image_width"),
        other => panic!("expected MissingKey, got {other:?}"),
    }
    let no_d2 = STEREO.replace("D2:", "X2:");
    match StereoRig::from_opencv_yaml_str(&no_d2, "test.yml") {
        Err(CameraError::MissingKey { key, .. }) => {
            assert!(key.starts_with("D2 or right_dist_coeffs"), "{key}")
        }
        other => panic!("expected MissingKey, got {other:?}"),
    }
    // The message names file and key.
    let msg = StereoRig::from_opencv_yaml_str(&no_r, "test.yml")
        .unwrap_err()
        .to_string();
    assert_eq!(msg, "test.yml: missing key R");
}

#[test]
fn wrong_shape_is_reported_with_key_and_line() {
    // T declared 3x1 with two values. A matrix's line is where its mapping starts: the line after `T:` (line 30).
    let short_t = STEREO.replace("data: [ -3.328, 0.037, 0.0148 ]", "data: [ -3.328, 0.037 ]");
    let (key, line, reason) = bad_key(StereoRig::from_opencv_yaml_str(&short_t, "test.yml"));
    assert_eq!(key, "T");
    assert_eq!(line, 31);
    assert!(reason.contains("3 x 1") && reason.contains("2"), "{reason}");
    let k_2x3 = MONO.replacen("rows: 3\n   cols: 3", "rows: 3\n   cols: 2", 1);
    let (key, line, _) = bad_key(CameraModel::from_opencv_yaml_str(&k_2x3, "test.yml"));
    assert_eq!((key.as_str(), line), ("camera_matrix", 8));
    let r_not_rotation = STEREO.replace(
        "data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]",
        "data: [ 2., 0., 0., 0., 1., 0., 0., 0., 1. ]",
    );
    let (key, _, reason) = bad_key(StereoRig::from_opencv_yaml_str(&r_not_rotation, "test.yml"));
    assert_eq!(key, "R");
    assert!(reason.contains("not a rotation"), "{reason}");
}

#[test]
fn rational_model_is_refused_unless_its_extra_terms_are_zero() {
    let eight = MONO
        .replace("rows: 4\n   cols: 1", "rows: 8\n   cols: 1")
        .replace(
            "data: [ -0.3, 0.1, 0.001, -0.002 ]",
            "data: [ -0.3, 0.1, 0.001, -0.002, 0.01, 0.2, 0.0, 0.0 ]",
        );
    let (key, _, reason) = bad_key(CameraModel::from_opencv_yaml_str(&eight, "test.yml"));
    assert_eq!(key, "distortion_coefficients");
    assert!(
        reason.contains("rational model is not supported"),
        "{reason}"
    );
    let eight_zero = eight.replace("0.01, 0.2, 0.0, 0.0", "0.01, 0.0, 0.0, 0.0");
    let cam = CameraModel::from_opencv_yaml_str(&eight_zero, "test.yml").unwrap();
    assert_eq!(cam.distortion().k3, 0.01);
    let three = MONO
        .replace("rows: 4\n   cols: 1", "rows: 3\n   cols: 1")
        .replace(
            "data: [ -0.3, 0.1, 0.001, -0.002 ]",
            "data: [ -0.3, 0.1, 0.001 ]",
        );
    let (_, _, reason) = bad_key(CameraModel::from_opencv_yaml_str(&three, "test.yml"));
    assert!(reason.contains("3 distortion terms"), "{reason}");
}

#[test]
fn invalid_values_name_the_key() {
    let zero_fx = MONO.replace("data: [ 800., 0.5,", "data: [ 0., 0.5,");
    let (key, line, reason) = bad_key(CameraModel::from_opencv_yaml_str(&zero_fx, "test.yml"));
    assert_eq!((key.as_str(), line), ("camera_matrix", 8));
    assert!(reason.contains("fx"), "{reason}");
    let nan_fx = MONO.replace("data: [ 800., 0.5,", "data: [ .nan, 0.5,");
    let (key, _, reason) = bad_key(CameraModel::from_opencv_yaml_str(&nan_fx, "test.yml"));
    assert_eq!(key, "camera_matrix");
    assert!(reason.contains("non-finite"), "{reason}");
    let zero_height = MONO.replace("image_height: 486", "image_height: 0");
    let (key, line, _) = bad_key(CameraModel::from_opencv_yaml_str(&zero_height, "test.yml"));
    assert_eq!((key.as_str(), line), ("image_height", 5));
    let bad_dt = MONO.replacen("dt: d", "dt: u", 1);
    let (key, _, reason) = bad_key(CameraModel::from_opencv_yaml_str(&bad_dt, "test.yml"));
    assert_eq!(key, "camera_matrix");
    assert!(reason.contains("dt"), "{reason}");
    let both = STEREO.replace("M1:", "left_camera_matrix:").replace("image_width: 640\n", "image_width: 640\nM1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 1., 0., 1., 1., 0., 0., 1. ]\n");
    let (_, _, reason) = bad_key(StereoRig::from_opencv_yaml_str(&both, "test.yml"));
    assert!(
        reason.contains("both M1 and left_camera_matrix"),
        "{reason}"
    );
    let zero_t = STEREO.replace("data: [ -3.328, 0.037, 0.0148 ]", "data: [ 0., 0., 0. ]");
    let (key, _, _) = bad_key(StereoRig::from_opencv_yaml_str(&zero_t, "test.yml"));
    assert_eq!(key, "T");
}

#[test]
fn malformed_yaml_and_missing_file() {
    let broken = MONO.replace("   cols: 3\n", "  cols: [3\n");
    match CameraModel::from_opencv_yaml_str(&broken, "test.yml") {
        Err(CameraError::Yaml { path, source }) => {
            assert_eq!(path.to_str().unwrap(), "test.yml");
            let message = source.to_string();
            assert!(message.contains("line"), "{message}");
        }
        other => panic!("expected Yaml error, got {other:?}"),
    }
    let not_number = MONO.replace("rows: 4", "rows: four");
    match CameraModel::from_opencv_yaml_str(&not_number, "test.yml") {
        Err(CameraError::Yaml { source, .. }) => {
            assert!(source.to_string().contains("line 13"), "{source}")
        }
        other => panic!("expected Yaml error, got {other:?}"),
    }
    match CameraModel::from_opencv_yaml("/nonexistent/calib.yml") {
        Err(CameraError::Io { path, .. }) => {
            assert_eq!(path.to_str().unwrap(), "/nonexistent/calib.yml")
        }
        other => panic!("expected Io error, got {other:?}"),
    }
}

#[test]
fn a_refused_value_keeps_the_model_error_as_its_source() {
    use lusar_camera::Cause;
    use std::error::Error as _;
    let zero_fx = MONO.replace("data: [ 800., 0.5,", "data: [ 0., 0.5,");
    let err = CameraModel::from_opencv_yaml_str(&zero_fx, "test.yml").unwrap_err();
    let cause = err
        .source()
        .expect("the refusal is kept as the source")
        .downcast_ref::<Cause>()
        .expect("kept in a Cause");
    match cause.downcast_ref::<CameraError>() {
        Some(CameraError::InvalidParameter { name, .. }) => assert_eq!(*name, "fx"),
        other => panic!("expected the model's InvalidParameter, got {other:?}"),
    }
    // The message still shows the reason, after the file, line and key.
    let text = err.to_string();
    assert!(
        text.starts_with(
            "test.yml:8: bad value for key camera_matrix: invalid camera parameter fx"
        ),
        "{text}"
    );
    // A parser error keeps the parser's error.
    let broken = MONO.replace("rows: 4", "rows: four");
    let err = CameraModel::from_opencv_yaml_str(&broken, "test.yml").unwrap_err();
    let cause = err.source().and_then(|s| s.downcast_ref::<Cause>());
    assert!(
        cause.is_some_and(|c| c.downcast_ref::<serde_saphyr::Error>().is_some()),
        "{err:?}"
    );
}
