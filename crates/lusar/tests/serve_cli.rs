//! `lusar serve --sim`: the virtual lab's reconstruction sweep streamed over OpenIGTLink on loopback, read back by
//! lusar's client: every frame's TRANSFORM ProbeToReference (rigid), ImageToProbe (the lab's true calibration, to
//! f32 precision) and IMAGE arrive, in order, and the server exits 0 with its summary.

use std::time::{Duration, Instant};

use lusar_ar::Client;
use lusar_ar::igtl::message::Content;
use lusar_sim::Lab;
use lusar_ultrasound::calibration::UsCalibration;

mod common;

/// Frames of the paper apparatus's reconstruction sweep (the pinhead's 22 poses).
const SWEEP_FRAMES: usize = 22;

#[test]
fn serve_sim_streams_every_frame_to_a_client() {
    let (child, addr) = common::spawn_serve(&[
        "--sim",
        "--port",
        "0",
        "--wait-clients",
        "1",
        "--fps",
        "100",
        "--duration",
        "60",
    ]);
    assert!(
        addr.starts_with("127.0.0.1:"),
        "loopback by default: {addr}"
    );
    let mut client = Client::connect(addr.as_str(), Duration::from_secs(10)).unwrap();
    client
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();

    let lab = Lab::paper().unwrap();
    let truth = UsCalibration {
        probe_from_image: lab.probe_from_image,
        spacing_mm: lab.apparatus.ultrasound.spacing_mm,
    }
    .image_to_probe();
    let (mut poses, mut calibrations, mut images) = (0, 0, 0);
    let start = Instant::now();
    while images < SWEEP_FRAMES && start.elapsed() < Duration::from_secs(60) {
        let m = client.receive().unwrap();
        match (&m.content, m.device_name.as_str()) {
            (Content::Transform(t), "ProbeToReference") => {
                let r = t.matrix().fixed_view::<3, 3>(0, 0).into_owned();
                let orthogonality = (r.transpose() * r - nalgebra::Matrix3::identity()).norm();
                assert!(orthogonality < 1e-5, "not rigid: {orthogonality}");
                poses += 1;
            }
            (Content::Transform(t), "ImageToProbe") => {
                let worst = (t.matrix() - truth).abs().max();
                assert!(
                    worst < 1e-4 * (1.0 + truth.abs().max()),
                    "ImageToProbe off by {worst}"
                );
                calibrations += 1;
            }
            (Content::Image(i), _) => {
                assert_eq!(i.size[2], 1);
                assert!(i.size[0] > 0 && i.size[1] > 0);
                images += 1;
            }
            _ => {}
        }
    }
    assert_eq!(
        (poses, calibrations, images),
        (SWEEP_FRAMES, SWEEP_FRAMES, SWEEP_FRAMES)
    );
    client.close();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "exit {:?}", out.status.code());
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(
        summary.contains(&format!("streamed {SWEEP_FRAMES} frames")),
        "{summary}"
    );
}
