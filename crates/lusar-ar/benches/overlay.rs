//! Speed of the augmented-reality loop on the virtual lab's narrow rig: one 720x486 stereo pair and a 560x400
//! ultrasound frame (the lab's frame resampled to that size, its spacing scaled to match), from frames already
//! decoded in memory.
//!
//! - `overlay, both views`: the ultrasound frame warped into the left and right images, outline, axes, the status
//!   border (`lusar_ar::overlay::render_view` twice, into canvases reused from frame to frame and refilled from the
//!   grey images, as a real-time loop does); `canvases from the grey images` is a fresh allocation's cost alone;
//! - `track + overlay, one pair`: detection and pose (`lusar_tracking::Tracker`, predicted from the previous frame,
//!   as in a video) and the above: issue 16's target is under 5 ms on one core;
//! - `pipelined on 2 threads`: tracking of frame k+1 on one thread while frame k is overlaid on another (a bounded
//!   channel between them); criterion's time per iteration is the time per frame, so its inverse is the sustained
//!   rate (issue 16's target: 60 frames/s on 2 cores).
//!
//! `cargo bench -p lusar-ar --bench overlay`

use std::hint::black_box;
use std::sync::mpsc::sync_channel;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_ar::overlay::{Canvas, OverlayConfig, UsFrame, render_view};
use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, RigRays};
use lusar_tracking::{PoseOutcome, Tracker, TrackerConfig};
use lusar_ultrasound::calibration::UsCalibration;
use lusar_vision::GreyImage;
use nalgebra::Isometry3;

/// The ultrasound frame size.
const US_WIDTH: usize = 560;
const US_HEIGHT: usize = 400;
/// Frames rendered and cycled through.
const FRAMES: usize = 8;

struct Frame {
    left: GreyImage,
    right: GreyImage,
    us: Vec<u8>,
}

fn resample(src: &[u8], w: usize, h: usize) -> Vec<u8> {
    let mut out = vec![0u8; US_WIDTH * US_HEIGHT];
    for y in 0..US_HEIGHT {
        for x in 0..US_WIDTH {
            let sx = (x * w / US_WIDTH).min(w - 1);
            let sy = (y * h / US_HEIGHT).min(h - 1);
            out[y * US_WIDTH + x] = src[sy * w + sx];
        }
    }
    out
}

fn overlay_pair(
    canvases: &mut [Canvas; 2],
    rig: &lusar_camera::StereoRig,
    camera_from_probe: &Isometry3<f64>,
    cal: &UsCalibration,
    f: &Frame,
    config: &OverlayConfig,
) -> usize {
    let us = UsFrame {
        pixels: &f.us,
        width: US_WIDTH,
        height: US_HEIGHT,
    };
    let views = [
        (&rig.left, &f.left, *camera_from_probe),
        (
            &rig.right,
            &f.right,
            rig.right_from_left * camera_from_probe,
        ),
    ];
    let mut n = 0;
    for ((camera, image, pose), canvas) in views.into_iter().zip(canvases.iter_mut()) {
        canvas
            .set_from_grey(
                image.width() as usize,
                image.height() as usize,
                image.data(),
            )
            .unwrap();
        n += render_view(canvas, camera, &pose, cal, &us, &[], config)
            .unwrap()
            .pixels;
        black_box(&canvas);
    }
    n
}

fn bench(c: &mut Criterion) {
    let lab = Lab::paper().unwrap();
    let plan = lab
        .plan(
            &Job {
                rig: "narrow-100".into(),
                kind: Kind::Reconstruction,
            },
            1,
        )
        .unwrap();
    let rays = RigRays::new(&plan.cams).unwrap();
    let rig = plan.cams.stereo_rig().unwrap();
    let frames: Vec<Frame> = (0..FRAMES)
        .map(|i| {
            let r = lab.render_frame(&plan, &rays, i).unwrap();
            let grey = |g: &lusar_sim::GreyFrame| {
                GreyImage::from_raw(g.width(), g.height(), g.data().to_vec()).unwrap()
            };
            let us = r.us.as_ref().unwrap();
            Frame {
                left: grey(&r.left),
                right: grey(&r.right),
                us: resample(us.data(), us.width() as usize, us.height() as usize),
            }
        })
        .collect();
    let us0 = lab.render_frame(&plan, &rays, 0).unwrap().us.unwrap();
    let scale = [
        us0.width() as f64 / US_WIDTH as f64,
        us0.height() as f64 / US_HEIGHT as f64,
    ];
    let cal = UsCalibration {
        probe_from_image: lab.probe_from_image,
        spacing_mm: [
            lab.apparatus.ultrasound.spacing_mm[0] * scale[0],
            lab.apparatus.ultrasound.spacing_mm[1] * scale[1],
        ],
    };
    let config = OverlayConfig::default();
    let blank = || Canvas::from_grey(1, 1, &[0]).unwrap();
    let mut canvases = [blank(), blank()];
    let truth = plan.probe_poses[0].camera_from_probe;
    assert!(
        overlay_pair(&mut canvases, &rig, &truth, &cal, &frames[0], &config) > 0,
        "the overlay draws nothing"
    );

    let mut g = c.benchmark_group("AR 720x486 pair + 560x400 ultrasound");
    g.bench_function(
        "canvases from the grey images, both views (part of the overlay)",
        |b| {
            b.iter(|| {
                for im in [&frames[0].left, &frames[0].right] {
                    black_box(
                        Canvas::from_grey(im.width() as usize, im.height() as usize, im.data())
                            .unwrap(),
                    );
                }
            })
        },
    );
    g.bench_function("overlay, both views", |b| {
        b.iter(|| {
            overlay_pair(
                &mut canvases,
                &rig,
                &truth,
                &cal,
                black_box(&frames[0]),
                &config,
            )
        })
    });
    let mut tracker = Tracker::new(
        rig.clone(),
        lab.models.marker.clone(),
        TrackerConfig::default(),
    )
    .unwrap();
    let mut k = 0usize;
    g.bench_function("track + overlay, one pair", |b| {
        b.iter(|| {
            let f = &frames[k % FRAMES];
            k += 1;
            let r = tracker.track(&f.left, &f.right).unwrap();
            if let PoseOutcome::Tracked(p) = &r.outcome {
                overlay_pair(&mut canvases, &rig, &p.camera_from_probe, &cal, f, &config);
            }
        })
    });
    g.bench_function(
        "track + overlay, pipelined on 2 threads (time per frame)",
        |b| {
            b.iter_custom(|iters| {
                let (tx, rx) = sync_channel::<(usize, Option<Isometry3<f64>>)>(2);
                let start = Instant::now();
                std::thread::scope(|s| {
                    let frames = &frames;
                    let rig_t = rig.clone();
                    let marker = lab.models.marker.clone();
                    s.spawn(move || {
                        let mut t = Tracker::new(rig_t, marker, TrackerConfig::default()).unwrap();
                        for i in 0..iters as usize {
                            let f = &frames[i % FRAMES];
                            let pose = t
                                .track(&f.left, &f.right)
                                .unwrap()
                                .outcome
                                .pose()
                                .map(|p| p.camera_from_probe);
                            if tx.send((i, pose)).is_err() {
                                return;
                            }
                        }
                    });
                    let mut canvases = [blank(), blank()];
                    for (i, pose) in rx.iter() {
                        if let Some(p) = pose {
                            overlay_pair(
                                &mut canvases,
                                &rig,
                                &p,
                                &cal,
                                &frames[i % FRAMES],
                                &config,
                            );
                        }
                    }
                });
                let elapsed = start.elapsed();
                elapsed.max(Duration::from_nanos(1))
            })
        },
    );
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
