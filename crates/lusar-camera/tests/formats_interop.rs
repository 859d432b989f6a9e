//! Interop with a real peer: OpenCV's `cv2.FileStorage` reads the YAML we write (every value equal), and we read
//! what it writes. Needs `LUSAR_PYTHON` (a python with opencv-python-headless and numpy); prints SKIP without it.

mod common;

use std::path::PathBuf;

use lusar_camera::formats::matrix::row_major;
use lusar_camera::formats::{CalibratedCamera, CalibratedRig};
use lusar_camera::{CameraModel, Distortion, RectifyScaling, StereoRig};
use nalgebra::{Isometry3, Matrix3, SVector, Translation3, UnitQuaternion, Vector3};
use serde_json::{Value, json};

fn dir(name: &str) -> PathBuf {
    lusar_testdata::scratch(name)
}

fn camera(seed: f64) -> CalibratedCamera {
    let model = CameraModel::new(
        640,
        480,
        532.8 + seed / 3.0,
        532.9 + seed / 7.0,
        342.5 + seed / 11.0,
        233.9,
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
    CalibratedCamera {
        model,
        intrinsic_sigmas: Some(SVector::from_fn(|i, _| (i as f64 + 1.0) / 37.0)),
        intrinsic_covariance: None,
        rms_px: Some(0.2175 / 3.0),
        num_views: Some(13),
        num_points: Some(702),
        provenance: "lusar \"interop\" test, C:\\data".into(),
    }
}

fn rows<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> Value {
    let v = row_major(m);
    json!(v.chunks(C).map(|r| r.to_vec()).collect::<Vec<_>>())
}

#[test]
fn cv2_reads_what_we_write() {
    let Some(py) = common::python() else { return };
    let d = dir("interop_write");
    let cam = camera(0.0);
    let cam_path = d.join("camera.yml");
    cam.write_opencv_yaml(&cam_path, false).unwrap();
    let rfl = Isometry3::from_parts(
        Translation3::new(-100.0 / 3.0, 1.0 / 7.0, 0.5 / 9.0),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.005 / 3.0, 0.004 / 7.0, -0.003 / 11.0)),
    );
    let stereo = StereoRig::new(camera(1.0).model, camera(2.0).model, rfl).unwrap();
    let mut rig = CalibratedRig::from_stereo_rig(&stereo);
    rig.rectification = Some(stereo.rectify(RectifyScaling::ValidOnly).unwrap());
    rig.pose_sigmas = Some(SVector::from_fn(|i, _| (i as f64 + 1.0) * 1e-4 / 3.0));
    rig.rms_px = Some(0.3 / 7.0);
    let rig_path = d.join("rig.yml");
    rig.write_opencv_yaml(&rig_path, false).unwrap();

    let m = &cam.model;
    let rect = rig.rectification.as_ref().unwrap();
    let row = |v: &[f64]| json!([v.to_vec()]);
    let expected = json!({
        cam_path.to_str().unwrap(): {
            "image_width": 640, "image_height": 480,
            "camera_matrix": rows(&m.k_matrix()),
            "distortion_coefficients": row(&m.distortion().to_array()),
            "intrinsic_sigmas": row(cam.intrinsic_sigmas.unwrap().as_slice()),
            "avg_reprojection_error": cam.rms_px.unwrap(),
            "nr_of_frames": 13, "nr_of_points": 702,
            "provenance": cam.provenance,
        },
        rig_path.to_str().unwrap(): {
            "M1": rows(&rig.left.model.k_matrix()),
            "D1": row(&rig.left.model.distortion().to_array()),
            "M2": rows(&rig.right.model.k_matrix()),
            "D2": row(&rig.right.model.distortion().to_array()),
            "R": rows(rfl.rotation.to_rotation_matrix().matrix()),
            "T": json!(rfl.translation.vector.iter().map(|v| vec![*v]).collect::<Vec<_>>()),
            "E": rows(&stereo.essential()),
            "F": rows(&stereo.fundamental()),
            "R1": rows(rect.rectified_from_left.matrix()),
            "R2": rows(rect.rectified_from_right.matrix()),
            "P1": rows(&rect.p1), "P2": rows(&rect.p2), "Q": rows(&rect.q),
            "pose_sigmas": row(rig.pose_sigmas.unwrap().as_slice()),
            "avg_reprojection_error": rig.rms_px.unwrap(),
        }
    });
    let exp_path = d.join("expected.json");
    std::fs::write(&exp_path, serde_json::to_string(&expected).unwrap()).unwrap();
    let out = common::run_interop(&py, &["check", exp_path.to_str().unwrap()]);
    println!("{}", out.trim());
    assert!(out.contains(" values equal"));
}

#[test]
fn we_read_what_cv2_writes() {
    let Some(py) = common::python() else { return };
    let d = dir("interop_read");
    let (cam_path, rig_path) = (d.join("camera.yml"), d.join("rig.yml"));
    let out = common::run_interop(
        &py,
        &[
            "write",
            cam_path.to_str().unwrap(),
            rig_path.to_str().unwrap(),
        ],
    );
    let v: Value = serde_json::from_str(out.trim()).unwrap();
    let mat = |key: &str| -> Vec<f64> {
        v[key]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|x| match x.as_array() {
                Some(r) => r.iter().map(|y| y.as_f64().unwrap()).collect(),
                None => vec![x.as_f64().unwrap()],
            })
            .collect()
    };
    let cam = CalibratedCamera::read_opencv_yaml(&cam_path).unwrap();
    assert_eq!(row_major(&cam.model.k_matrix()), mat("K"), "K exact");
    assert_eq!(
        cam.model.distortion().to_array().to_vec(),
        mat("D"),
        "D exact"
    );
    assert_eq!(cam.rms_px, v["rms"].as_f64());
    let rig = CalibratedRig::read_opencv_yaml(&rig_path).unwrap();
    assert_eq!(row_major(&rig.left.model.k_matrix()), mat("K"));
    assert_eq!(row_major(&rig.right.model.k_matrix()), mat("K2"));
    assert_eq!(rig.right.model.distortion().to_array().to_vec(), mat("D2"));
    assert_eq!(
        rig.right_from_left.translation.vector.as_slice(),
        mat("T").as_slice(),
        "T exact"
    );
    let r_file = Matrix3::from_row_slice(&mat("R"));
    let dr = (rig.right_from_left.rotation.to_rotation_matrix().matrix() - r_file)
        .abs()
        .max();
    assert!(dr < 1e-15, "R through a quaternion: {dr:e}");
    let rect = rig.rectification.as_ref().expect("R1 R2 P1 P2 Q read");
    assert_eq!(row_major(rect.rectified_from_left.matrix()), mat("R1"));
    assert_eq!(row_major(rect.rectified_from_right.matrix()), mat("R2"));
    assert_eq!(row_major(&rect.p1), mat("P1"));
    assert_eq!(row_major(&rect.p2), mat("P2"));
    assert_eq!(row_major(&rect.q), mat("Q"));
    // Our rectification of the same rig agrees with OpenCV's (same method, Bouguet's; alpha = 0)
    let ours = rig
        .stereo_rig()
        .unwrap()
        .rectify(RectifyScaling::ValidOnly)
        .unwrap();
    let dr1 = (ours.rectified_from_left.matrix() - rect.rectified_from_left.matrix())
        .abs()
        .max();
    println!("R1 ours vs cv2: max |diff| {dr1:e}");
    assert!(dr1 < 1e-9, "R1 ours vs cv2 {dr1:e}");
}
