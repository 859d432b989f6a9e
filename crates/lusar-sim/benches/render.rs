//! One 720x486 narrow-rig frame: a board view and a probe view (rays precomputed, as the dataset writer does), and
//! one ultrasound frame; each camera stage timed against the renderer before the speed work (`baseline/`, the same
//! code as commit 9f02d46) in the same run, so the ratios hold whatever the machine's load.

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, PartPlan, RigRays};
use lusar_sim::render::camera::{CameraScene, Exposure};
use lusar_sim::render::radiance::radiance;
use lusar_sim::render::sensor::expose;
use lusar_sim::render::ultrasound::{UsScene, render_us};

#[path = "baseline/camera_v0.rs"]
mod camera_v0;
#[path = "baseline/threads_v0.rs"]
mod threads_v0;

fn exposure(lab: &Lab, plan: &PartPlan) -> Exposure {
    lab.exposure(&plan.rig)
}

/// The stages of one camera frame, new and old.
fn stages(
    c: &mut Criterion,
    what: &str,
    scene: &CameraScene,
    plan: &PartPlan,
    rays: &RigRays,
    e: &Exposure,
) {
    let cam = &plan.cams.left;
    let mut g = c.benchmark_group(what);
    g.bench_function("frame", |b| {
        b.iter(|| lusar_sim::render::camera::render(scene, cam, &rays.left, e, 3).unwrap())
    });
    g.bench_function("frame (old)", |b| {
        b.iter(|| camera_v0::render(scene, cam, &rays.left, e, 3).unwrap())
    });
    g.bench_function("radiance", |b| {
        b.iter(|| radiance(scene, cam, &rays.left, e).unwrap())
    });
    g.bench_function("radiance (old)", |b| {
        b.iter(|| camera_v0::radiance(scene, cam, &rays.left, e).unwrap())
    });
    let rad = radiance(scene, cam, &rays.left, e).unwrap();
    g.bench_function("vignetting+blur+noise", |b| {
        b.iter(|| expose(&rad, cam, e, 3).unwrap())
    });
    let old = camera_v0::radiance(scene, cam, &rays.left, e).unwrap();
    g.bench_function("vignetting (old)", |b| {
        b.iter_batched_ref(
            || old.clone(),
            |r| camera_v0::vignette(r, cam, e),
            criterion::BatchSize::LargeInput,
        )
    });
    g.bench_function("blur (old)", |b| {
        b.iter_batched_ref(
            || old.clone(),
            |r| camera_v0::blur(r, cam, e),
            criterion::BatchSize::LargeInput,
        )
    });
    g.bench_function("noise (old)", |b| {
        b.iter(|| camera_v0::noise(&old, cam, e, 3).unwrap())
    });
    g.finish();
}

fn bench(c: &mut Criterion) {
    let lab = Lab::paper().unwrap();
    let board = lab
        .plan(
            &Job {
                rig: "narrow-100".into(),
                kind: Kind::Board,
            },
            1,
        )
        .unwrap();
    let probe = lab
        .plan(
            &Job {
                rig: "narrow-100".into(),
                kind: Kind::Calibration,
            },
            1,
        )
        .unwrap();
    let rays = RigRays::new(&board.cams).unwrap();
    let e = exposure(&lab, &board);
    let scene = lusar_sim::scene::board_scene(&lab.apparatus.board, &board.board_poses[0]);
    stages(c, "720x486 board frame", &scene, &board, &rays, &e);
    let a = &lab.apparatus;
    let cp = probe.probe_poses[0].camera_from_probe;
    let cph = probe.camera_from_phantom.unwrap();
    let m = &lab.models;
    let scene = lusar_sim::scene::probe_scene(
        &a.probe,
        &m.marker,
        Some((&m.fiducials, &cph)),
        &a.imaging,
        &cp,
    );
    stages(c, "720x486 probe frame", &scene, &probe, &rays, &e);
    let image_from_phantom = (cp * lab.probe_from_image).inverse() * cph;
    let pin = lusar_sim::nwire_phantom::pinhead_centre(&a.phantom);
    let us = UsScene {
        phantom: &lab.phantom,
        image_from_phantom,
        pinhead: Some((pin, a.phantom.pinhead_diameter_mm / 2.0)),
    };
    c.bench_function("ultrasound frame", |b| {
        b.iter(|| render_us(&a.ultrasound, &us, 3).unwrap())
    });
    for (plan, name) in [(&board, "board"), (&probe, "calibration")] {
        c.bench_function(
            &format!("narrow-100 {name} frame (stereo pair, + ultrasound for probe views)"),
            |b| b.iter(|| lab.render_frame(plan, &rays, 0).unwrap()),
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
