//! Calibration records through the project's JSON and OpenCV YAML: everything written reads back (bit for bit where
//! the format allows), and bad files give typed errors with file and line.

use lusar_camera::formats::{CalibratedCamera, CalibratedRig, IntrinsicCovariance, PoseCovariance};
use lusar_camera::{CameraError, CameraModel, Distortion, RectifyScaling, StereoRig};
use nalgebra::{Isometry3, SVector, Translation3, UnitQuaternion, Vector3};

fn out_dir(name: &str) -> std::path::PathBuf {
    lusar_testdata::scratch(name)
}

/// Values with full 53-bit mantissas (thirds, sevenths), so that a format that rounds cannot pass.
fn camera(seed: f64) -> CalibratedCamera {
    let model = CameraModel::new(
        640,
        480,
        532.8 + seed / 3.0,
        532.9 + seed / 7.0,
        342.5 + seed / 11.0,
        233.9 - seed / 13.0,
        0.1 / 3.0,
        Distortion::from_array([
            -0.281 / 3.0,
            0.0273 / 7.0,
            1.2e-3 / 9.0,
            -1.3e-4 / 11.0,
            0.1585 / 13.0,
        ]),
    )
    .unwrap();
    let sig = SVector::<f64, 10>::from_fn(|i, _| (i as f64 + 1.0) / 37.0 * 1e-2);
    let cov = IntrinsicCovariance::from_fn(|r, c| {
        sig[r]
            * sig[c]
            * if r == c {
                1.0
            } else {
                0.1 / (1.0 + (r + c) as f64)
            }
    });
    CalibratedCamera {
        model,
        intrinsic_sigmas: Some(sig),
        intrinsic_covariance: Some(cov),
        rms_px: Some(0.2175 / 3.0),
        num_views: Some(13),
        num_points: Some(13 * 54),
        provenance: format!("synthetic \"test\" camera {seed}, back\\slash"),
    }
}

fn rig(with_rectification: bool) -> CalibratedRig {
    let left = camera(1.0);
    let right = camera(2.0);
    let right_from_left = Isometry3::from_parts(
        Translation3::new(-100.0 / 3.0, 1.0 / 7.0, 0.5 / 9.0),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.005 / 3.0, 0.004 / 7.0, -0.003 / 11.0)),
    );
    let stereo = StereoRig::new(left.model.clone(), right.model.clone(), right_from_left).unwrap();
    let ps = SVector::<f64, 6>::from_fn(|i, _| (i as f64 + 1.0) * 1e-4 / 3.0);
    CalibratedRig {
        left,
        right,
        right_from_left,
        pose_sigmas: Some(ps),
        pose_covariance: Some(PoseCovariance::from_fn(|r, c| {
            ps[r] * ps[c] * if r == c { 1.0 } else { -0.2 }
        })),
        rms_px: Some(0.3 / 7.0),
        num_views: Some(13),
        rectification: with_rectification
            .then(|| stereo.rectify(RectifyScaling::ValidOnly).unwrap()),
        provenance: "lusar test rig".into(),
    }
}

#[test]
fn camera_json_round_trip_is_bit_identical() {
    let c = camera(0.0);
    let text = c.to_json_string().unwrap();
    assert!(
        text.contains("\"format\": \"lusar-camera\"")
            && text.contains("\"units\"")
            && text.contains("conventions")
    );
    let back = CalibratedCamera::from_json_str(&text, "c.json").unwrap();
    assert_eq!(back, c);
    let (a, b) = (
        c.intrinsic_covariance.unwrap(),
        back.intrinsic_covariance.unwrap(),
    );
    assert!(
        a.iter()
            .zip(b.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits())
    );
    assert_eq!(back.to_json_string().unwrap(), text);
    // row-major: K[0][1] (skew) is the second number of the first row
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        v["camera"]["camera_matrix"][0][1].as_f64().unwrap(),
        0.1 / 3.0
    );
    assert_eq!(v["camera"]["camera_matrix"][1][0].as_f64().unwrap(), 0.0);
}

#[test]
fn rig_json_round_trip_is_bit_identical() {
    for rect in [false, true] {
        let r = rig(rect);
        let text = r.to_json_string().unwrap();
        let back = CalibratedRig::from_json_str(&text, "r.json").unwrap();
        assert_eq!(back, r, "rectification {rect}");
        assert_eq!(
            back.right_from_left.rotation.coords.map(f64::to_bits),
            r.right_from_left.rotation.coords.map(f64::to_bits)
        );
        assert_eq!(back.to_json_string().unwrap(), text);
    }
}

#[test]
fn opencv_yaml_round_trip() {
    let dir = out_dir("formats_yaml");
    let c = camera(0.0);
    let p = dir.join("camera.yml");
    c.write_opencv_yaml(&p, false).unwrap();
    let back = CalibratedCamera::read_opencv_yaml(&p).unwrap();
    assert_eq!(back, c, "camera: every value exact");
    // The plain reader (the model only) reads the same file.
    assert_eq!(CameraModel::from_opencv_yaml(&p).unwrap(), c.model);
    assert!(matches!(
        c.write_opencv_yaml(&p, false),
        Err(CameraError::FileExists { .. })
    ));
    c.write_opencv_yaml(&p, true).unwrap();

    for rect in [false, true] {
        let r = rig(rect);
        let p = dir.join(format!("rig{rect}.yml"));
        r.write_opencv_yaml(&p, false).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with("%YAML:1.0\n---\n"));
        for key in ["M1:", "D1:", "M2:", "D2:", "R:", "T:", "E:", "F:"] {
            assert!(text.contains(&format!("\n{key} !!opencv-matrix")), "{key}");
        }
        assert_eq!(text.contains("\nR1: !!opencv-matrix"), rect);
        let back = CalibratedRig::read_opencv_yaml(&p).unwrap();
        assert_eq!(back.left, r.left);
        assert_eq!(back.right, r.right);
        assert_eq!(back.pose_sigmas, r.pose_sigmas);
        assert_eq!(back.pose_covariance, r.pose_covariance);
        assert_eq!(
            (back.rms_px, back.num_views, &back.provenance),
            (r.rms_px, r.num_views, &r.provenance)
        );
        assert_eq!(
            back.right_from_left.translation,
            r.right_from_left.translation
        );
        // The file holds R as a matrix; the rig stores a quaternion, so R -> q -> R costs at most an ulp or two.
        let dr = (back.right_from_left.rotation.to_rotation_matrix().matrix()
            - r.right_from_left.rotation.to_rotation_matrix().matrix())
        .abs()
        .max();
        assert!(dr < 1e-15, "R differs by {dr:e}");
        assert_eq!(
            back.rectification, r.rectification,
            "R1 R2 P1 P2 Q rectified_tx exact"
        );
    }
}

#[test]
fn bad_files_are_typed_errors_with_lines() {
    let text = camera(0.0).to_json_string().unwrap();
    let cut = &text[..text.len() / 2];
    match CalibratedCamera::from_json_str(cut, "cut.json") {
        Err(CameraError::Json { path, line, .. }) => {
            assert_eq!(path.to_str().unwrap(), "cut.json");
            assert_eq!(line, cut.lines().count(), "EOF error on the last line");
        }
        other => panic!("{other:?}"),
    }
    let rig_text = rig(false).to_json_string().unwrap();
    assert!(
        matches!(CalibratedCamera::from_json_str(&rig_text, "x.json"), Err(CameraError::BadRecord { what, .. }) if what == "format")
    );
    let v2 = text.replace("\"version\": 1", "\"version\": 2");
    assert!(
        matches!(CalibratedCamera::from_json_str(&v2, "x.json"), Err(CameraError::BadRecord { what, .. }) if what == "version")
    );
    // A rotation that is not one
    let mut v: serde_json::Value = serde_json::from_str(&rig_text).unwrap();
    v["right_from_left"]["rotation"][0][0] = serde_json::json!(2.0);
    let bent = serde_json::to_string(&v).unwrap();
    assert!(
        matches!(CalibratedRig::from_json_str(&bent, "x.json"), Err(CameraError::BadRecord { what, .. }) if what == "right_from_left.rotation")
    );
    // NaN is refused on writing (JSON has no NaN; serde_json would write null)
    let mut c = camera(0.0);
    c.rms_px = Some(f64::NAN);
    assert!(c.to_json_string().is_err());
    assert!(c.to_opencv_yaml_string().is_err());
    // YAML: half a rectification
    let y = rig(true).to_opencv_yaml_string().unwrap();
    let start = y.find("\nQ: !!opencv-matrix").unwrap();
    let end = start + 1 + y[start + 1..].find("rectified_tx").unwrap();
    let no_q = format!("{}\n{}", &y[..start], &y[end..]);
    assert!(matches!(
        CalibratedRig::from_opencv_yaml_str(&no_q, "r.yml"),
        Err(CameraError::MissingKey { .. })
    ));
    // YAML: wrong shape of a sigma vector names key and line
    let bad = y.replacen(
        "pose_sigmas: !!opencv-matrix\n   rows: 1\n   cols: 6",
        "pose_sigmas: !!opencv-matrix\n   rows: 2\n   cols: 3",
        1,
    );
    match CalibratedRig::from_opencv_yaml_str(&bad, "r.yml") {
        Err(CameraError::BadKey { key, line, .. }) => {
            assert_eq!(key, "pose_sigmas");
            let expected = bad
                .lines()
                .position(|l| l.starts_with("pose_sigmas:"))
                .unwrap() as u64
                + 1;
            assert!(
                line == expected || line == expected + 1,
                "line {line}, key on {expected}"
            );
        }
        other => panic!("{other:?}"),
    }
}
