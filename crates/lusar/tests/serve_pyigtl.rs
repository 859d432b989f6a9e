//! Interop with a real peer: pyigtl's client (`tests/python/pyigtl_client.py`) receives `lusar serve --sim`'s
//! stream and its values are checked against the virtual lab's tracking truth: every frame's ProbeToReference is
//! the sweep's `camera_from_probe`, ImageToProbe the lab's calibration, and the IMAGE is placed by their product.
//! Needs `LUSAR_PYTHON` (a python with pyigtl, which `.ci/run` installs in its venv); prints SKIP without it.

use std::process::Command;

use lusar_sim::{Kind, Lab};
use lusar_ultrasound::calibration::UsCalibration;
use nalgebra::Matrix4;
use serde_json::Value;

mod common;

/// Frames of the paper apparatus's reconstruction sweep.
const SWEEP_FRAMES: usize = 22;
/// The seed `lusar serve --sim` uses by default.
const SEED: u64 = 1;

fn matrix(v: &Value) -> Matrix4<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    Matrix4::from_fn(|r, c| rows[r][c])
}

/// Largest difference relative to the matrix's size: the wire carries f32 (7 significant digits).
fn close(a: &Matrix4<f64>, b: &Matrix4<f64>) -> f64 {
    (a - b).abs().max() / (1.0 + b.abs().max())
}

#[test]
fn pyigtl_receives_the_tracked_stream() {
    let Some(py) = std::env::var_os("LUSAR_PYTHON") else {
        println!("SKIP: pyigtl interop needs a python with pyigtl (set LUSAR_PYTHON)");
        return;
    };
    let (mut server, addr) = common::spawn_serve(&[
        "--sim",
        "--port",
        "0",
        "--wait-clients",
        "1",
        "--fps",
        "10",
        "--duration",
        "60",
    ]);
    let port = addr
        .strip_prefix("127.0.0.1:")
        .expect("loopback")
        .to_string();
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/pyigtl_client.py");
    let out = Command::new(py)
        .arg(script)
        .args(["127.0.0.1", &port, &SWEEP_FRAMES.to_string(), "40"])
        .output()
        .expect("run LUSAR_PYTHON");
    let _ = server.kill();
    let _ = server.wait();
    assert!(
        out.status.success(),
        "pyigtl client failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(
        frames.len(),
        SWEEP_FRAMES,
        "complete frames received by pyigtl"
    );

    let lab = Lab::paper().unwrap();
    let job = lab
        .apparatus
        .jobs
        .iter()
        .find(|j| j.kind == Kind::Reconstruction)
        .unwrap();
    let plan = lab.plan(job, SEED).unwrap();
    let us = &lab.apparatus.ultrasound;
    let image_to_probe = UsCalibration {
        probe_from_image: lab.probe_from_image,
        spacing_mm: us.spacing_mm,
    }
    .image_to_probe();
    for (k, f) in frames.iter().enumerate() {
        let probe = matrix(&f["ProbeToReference"]);
        let truth = plan.probe_poses[k].camera_from_probe.to_homogeneous();
        assert!(
            close(&probe, &truth) < 1e-6,
            "frame {k}: ProbeToReference off by {}",
            close(&probe, &truth)
        );
        let cal = matrix(&f["ImageToProbe"]);
        assert!(
            close(&cal, &image_to_probe) < 1e-6,
            "frame {k}: ImageToProbe"
        );
        let image = &f["Image"];
        let shape: Vec<usize> = serde_json::from_value(image["shape"].clone()).unwrap();
        assert_eq!(shape[0], 1, "one slice");
        assert!(shape[1] > 0 && shape[2] > 0);
        assert_eq!(image["dtype"], "uint8");
        assert!(
            image["pixel_sum"].as_i64().unwrap() > 0,
            "frame {k}: a black image"
        );
        // pixel (i, j) -> reference: the in-plane columns and the origin of ProbeToReference * ImageToProbe
        let expected = truth * image_to_probe;
        let placed = matrix(&image["ijk_to_world"]);
        for c in [0, 1, 3] {
            let d = (placed.column(c) - expected.column(c)).abs().max();
            assert!(d < 1e-3, "frame {k}: IMAGE column {c} off by {d} mm");
        }
    }
}
