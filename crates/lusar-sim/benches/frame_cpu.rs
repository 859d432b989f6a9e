//! CPU time per 720x486 frame, new renderer against the old one (`baseline/`, commit 9f02d46), alternating in
//! batches so that both see the same load. Wall time on a shared, oversubscribed machine (other jobs, hypervisor
//! steal) swings by 2-3x within a minute; the process's CPU time (`utime + stime` of `/proc/self/stat`, all
//! threads) counts only the work done, so it is the load-independent figure: on two otherwise idle cores a frame
//! takes about half of it (rows run in parallel). Run: `cargo bench -p lusar-sim --bench frame_cpu`.

use std::time::Instant;

use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, PartPlan, RigRays};
use lusar_sim::render::camera::{CameraScene, Exposure, render};

#[path = "baseline/camera_v0.rs"]
mod camera_v0;
#[path = "baseline/threads_v0.rs"]
mod threads_v0;

/// Frames per batch, and batches per renderer.
const FRAMES: usize = 10;
const BATCHES: usize = 6;

/// The process's CPU time (s): fields 14 and 15 of `/proc/self/stat`, in clock ticks of 1/100 s.
fn cpu_s() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap();
    let rest = &s[s.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // After the command: state is field 3, utime 14 and stime 15 (1-based over the whole line).
    let ticks: u64 = f[11].parse::<u64>().unwrap() + f[12].parse::<u64>().unwrap();
    ticks as f64 / 100.0
}

fn exposure(lab: &Lab, plan: &PartPlan) -> Exposure {
    lab.exposure(&plan.rig)
}

fn measure(what: &str, scene: &CameraScene, plan: &PartPlan, rays: &RigRays, e: &Exposure) {
    let cam = &plan.cams.left;
    let (mut cpu, mut wall) = ([0.0f64; 2], [0.0f64; 2]);
    for _ in 0..BATCHES {
        for (k, c) in cpu.iter_mut().enumerate() {
            let (c0, t0) = (cpu_s(), Instant::now());
            for f in 0..FRAMES {
                let seed = f as u64;
                let img = if k == 0 {
                    render(scene, cam, &rays.left, e, seed).unwrap()
                } else {
                    camera_v0::render(scene, cam, &rays.left, e, seed).unwrap()
                };
                std::hint::black_box(img);
            }
            *c += cpu_s() - c0;
            wall[k] += t0.elapsed().as_secs_f64();
        }
    }
    let n = (FRAMES * BATCHES) as f64;
    println!(
        "{what}: CPU per frame {:.1} ms (old {:.1} ms, {:.1}x); wall per frame {:.1} ms (old {:.1} ms)",
        cpu[0] / n * 1e3,
        cpu[1] / n * 1e3,
        cpu[1] / cpu[0],
        wall[0] / n * 1e3,
        wall[1] / n * 1e3
    );
}

fn main() {
    let lab = Lab::paper().unwrap();
    let job = |kind| Job {
        rig: "narrow-100".into(),
        kind,
    };
    let board = lab.plan(&job(Kind::Board), 1).unwrap();
    let probe = lab.plan(&job(Kind::Calibration), 1).unwrap();
    let rays = RigRays::new(&board.cams).unwrap();
    let e = exposure(&lab, &board);
    let scene = lusar_sim::scene::board_scene(&lab.apparatus.board, &board.board_poses[0]);
    measure("720x486 board frame", &scene, &board, &rays, &e);
    let a = &lab.apparatus;
    let m = &lab.models;
    let cph = probe.camera_from_phantom.unwrap();
    let scene = lusar_sim::scene::probe_scene(
        &a.probe,
        &m.marker,
        Some((&m.fiducials, &cph)),
        &a.imaging,
        &probe.probe_poses[0].camera_from_probe,
    );
    measure("720x486 probe frame", &scene, &probe, &rays, &e);
}
