//! The renderer after the speed work against the one before it (`benches/baseline/`, the code of commit 9f02d46):
//! the same scenes give the same expected images (up to the documented differences: silhouette pixels decided by
//! the pixel's corners instead of its sub-pixel centres, and the background's blur), and with noise the same
//! statistics (mean and variance about the expected image; the draws themselves changed with the sensor's
//! generator).

use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, PartPlan, RigRays};
use lusar_sim::render::camera::{CameraScene, Exposure, render};

#[path = "../benches/baseline/camera_v0.rs"]
mod camera_v0;
#[path = "../benches/baseline/threads_v0.rs"]
mod threads_v0;

/// Largest difference (grey levels) of the noiseless images at a pixel away from silhouettes: the two compute
/// the same box means, the background's blur differs by < 0.05.
const SAME_PIXEL_DN: f64 = 0.05;
/// Largest share of pixels whose noiseless values differ by more than [`SAME_PIXEL_DN`]: silhouette pixels
/// (the board's outline, the probe's edges, the fiducials') of a 720x486 image.
const MAX_CHANGED_SHARE: f64 = 0.01;
/// Largest mean difference over the changed pixels (grey levels): both are area samples of the same edges.
const MAX_CHANGED_MEAN_DN: f64 = 3.0;
/// Largest difference of the noise's mean (grey levels) between the renderers: each mean over 350k pixels has a
/// standard error of ~0.003 (σ ≈ 1.5 grey levels).
const SAME_NOISE_MEAN_DN: f64 = 0.02;
/// Largest relative difference of the noise's variance: each has a standard error of ~0.3 % (`sqrt(2 / n)`).
const SAME_NOISE_VARIANCE_REL: f64 = 0.02;

fn exposure(lab: &Lab, plan: &PartPlan, noise: bool) -> Exposure {
    Exposure {
        noise,
        ..lab.exposure(&plan.rig)
    }
}

fn scenes(lab: &Lab, rig: &str) -> (Vec<CameraScene>, PartPlan) {
    let a = &lab.apparatus;
    let board = lab
        .plan(
            &Job {
                rig: rig.into(),
                kind: Kind::Board,
            },
            3,
        )
        .unwrap();
    let probe = lab
        .plan(
            &Job {
                rig: rig.into(),
                kind: Kind::Calibration,
            },
            3,
        )
        .unwrap();
    let mut out: Vec<CameraScene> = board.board_poses[..3]
        .iter()
        .map(|p| lusar_sim::scene::board_scene(&a.board, p))
        .collect();
    let cph = probe.camera_from_phantom.unwrap();
    let m = &lab.models;
    for p in &probe.probe_poses[..3] {
        out.push(lusar_sim::scene::probe_scene(
            &a.probe,
            &m.marker,
            Some((&m.fiducials, &cph)),
            &a.imaging,
            &p.camera_from_probe,
        ));
    }
    (out, board)
}

/// Three board and three probe scenes of a rig, old and new renderers compared pixel by pixel.
fn compare(rig: &str) {
    let lab = Lab::paper().unwrap();
    let (scenes, plan) = scenes(&lab, rig);
    let rays = RigRays::new(&plan.cams).unwrap();
    let cam = &plan.cams.left;
    let quiet = exposure(&lab, &plan, false);
    let noisy = exposure(&lab, &plan, true);
    for (k, scene) in scenes.iter().enumerate() {
        // Noiseless 8-bit images (the rounded expectations): at most silhouette pixels may differ by more than
        // one level.
        let mut old = camera_v0::radiance(scene, cam, &rays.left, &quiet).unwrap();
        camera_v0::vignette(&mut old, cam, &quiet);
        camera_v0::blur(&mut old, cam, &quiet);
        let new = render(scene, cam, &rays.left, &quiet, 1).unwrap();
        let quiet8 = new.clone();
        let old8 = camera_v0::noise(&old, cam, &quiet, 1).unwrap();
        let (mut changed, mut sum) = (0usize, 0.0);
        for (a, b) in new.data().iter().zip(old8.data()) {
            let d = (f64::from(*a) - f64::from(*b)).abs();
            if d > 1.0 {
                changed += 1;
                sum += d;
            }
        }
        let n = new.data().len();
        let share = changed as f64 / n as f64;
        let mean = if changed > 0 {
            sum / changed as f64
        } else {
            0.0
        };
        println!(
            "{rig} scene {k}: noiseless 8-bit images differ by > 1 level at {changed} of {n} pixels (mean {mean:.2})"
        );
        assert!(
            share < MAX_CHANGED_SHARE,
            "{rig} scene {k}: {changed} pixels changed"
        );
        assert!(
            mean < MAX_CHANGED_MEAN_DN,
            "{rig} scene {k}: mean change {mean}"
        );
        // The float radiance away from silhouettes: exactly the same box means.
        let rad = lusar_sim::render::radiance::radiance(scene, cam, &rays.left, &quiet).unwrap();
        let old_rad = camera_v0::radiance(scene, cam, &rays.left, &quiet).unwrap();
        let w = rad.width();
        let (mut same, mut total) = (0usize, 0usize);
        for v in 0..rad.height() {
            for u in 0..w {
                total += 1;
                if (f64::from(rad.at(u, v)) - f64::from(old_rad[v * w + u])).abs() <= SAME_PIXEL_DN
                {
                    same += 1;
                }
            }
        }
        assert!(
            (total - same) as f64 / (total as f64) < MAX_CHANGED_SHARE,
            "{rig} scene {k}: radiance differs at {} pixels",
            total - same
        );
        // With noise: the draws differ (the new sensor's counter-based generator and tabulated inverse CDF
        // replace the old ziggurat on ChaCha8), so compare the noise's statistics, each about its own noiseless image:
        // the same mean (no bias) and the same variance (the same shot + read model).
        let new = render(scene, cam, &rays.left, &noisy, 9).unwrap();
        let old = camera_v0::render(scene, cam, &rays.left, &noisy, 9).unwrap();
        let stats = |img: &[u8], expected: &[u8]| {
            let d: Vec<f64> = img
                .iter()
                .zip(expected)
                .map(|(a, b)| f64::from(*a) - f64::from(*b))
                .collect();
            let m = d.iter().sum::<f64>() / d.len() as f64;
            let v = d.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / d.len() as f64;
            (m, v)
        };
        let ((mn, vn), (mo, vo)) = (
            stats(new.data(), quiet8.data()),
            stats(old.data(), old8.data()),
        );
        println!(
            "{rig} scene {k}: noise about the noiseless image: mean {mn:.4} / {mo:.4}, variance {vn:.4} / {vo:.4} (new / old)"
        );
        assert!((mn - mo).abs() < SAME_NOISE_MEAN_DN, "{mn} vs {mo}");
        assert!(
            (vn / vo - 1.0).abs() < SAME_NOISE_VARIANCE_REL,
            "{vn} vs {vo}"
        );
    }
}

#[test]
fn narrow_rig_renders_as_before() {
    compare("narrow-100");
}

#[test]
fn wide_rig_renders_as_before() {
    compare("wide");
}
