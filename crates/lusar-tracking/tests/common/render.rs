//! An area-sampled renderer of the probe marker's strips through the rig's distorted cameras, for ground truth.
//!
//! Each face is a plane carrying its checkerboard (dark 40 / bright 215 grey) on bright tape (215) from the ridge
//! to one square beyond the board's far edge (the preset's 9 mm face, made a little deeper so the far border has
//! tape beyond it), with the tape-covered flat top of the body between the faces; everything else is the probe body / background (120).
//! A pixel `(u, v)` covers `[u - 0.5, u + 0.5] x [v - 0.5, v + 0.5]`: inside the bounding box of the projected
//! faces it is the mean of `SUB x SUB` sub-samples, each back-projected (exact undistortion at the pixel-lattice
//! corners, interpolated inside the pixel) and intersected with the nearest face plane in front of the camera; outside it is background. Then Gaussian noise (seeded
//! `ChaCha8Rng`) and rounding to 8 bits. Truth: the marker points projected through the same camera.
#![allow(dead_code)]

use lusar_camera::{CameraModel, Distortion, StereoRig};
use lusar_tracking::ProbeMarker;
use lusar_tracking::marker::{PAPER_BODY_HEIGHT_MM, PAPER_FACE_SIZE_MM, PAPER_TOP_HALF_WIDTH_MM};
use lusar_vision::GreyImage;
use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Sub-samples per axis and pixel.
const SUB: usize = 6;
/// Dark squares.
pub const DARK: f64 = 40.0;
/// Bright squares and tape.
pub const BRIGHT: f64 = 215.0;
/// Probe body and background.
pub const BACKGROUND: f64 = 120.0;
/// Tape between a board and the ridge (mm): the paper preset centres 6.35 mm boards on 9 mm faces.
pub const RIDGE_MARGIN_MM: f64 = 0.5 * (9.0 - 6.35);
/// Margin (squares) of the bounding box searched beyond each board.
const BOX_SQUARES: f64 = 1.5;

/// A flat rectangle `[x0, x1] x [y0, y1]` of a plane (z = 0 of `frame_from_camera`), carrying a board of
/// `(square_mm, squares_long, squares_short)` at its origin, or plain tape.
struct Panel {
    frame_from_camera: Isometry3<f64>,
    x: [f64; 2],
    y: [f64; 2],
    board: Option<(f64, u32, u32)>,
}

/// The grey level seen along the ray `d` (camera frame) from the camera centre: the nearest panel hit.
fn shade(d: &Vector3<f64>, panels: &[Panel]) -> f64 {
    let mut best = (f64::MAX, BACKGROUND);
    for p in panels {
        let o = p.frame_from_camera * Point3::origin();
        let dir = p.frame_from_camera.rotation * d;
        if dir.z.abs() < 1e-12 {
            continue;
        }
        let lambda = -o.z / dir.z;
        if !(lambda > 0.0) || lambda >= best.0 {
            continue;
        }
        let x = o.x + lambda * dir.x;
        let y = o.y + lambda * dir.y;
        if x < p.x[0] || x > p.x[1] || y < p.y[0] || y > p.y[1] {
            continue;
        }
        let v = match p.board {
            Some((s, long, short))
                if x >= 0.0 && y >= 0.0 && x < f64::from(long) * s && y < f64::from(short) * s =>
            {
                let (i, j) = ((x / s).floor() as i64, (y / s).floor() as i64);
                if (i + j) % 2 == 0 { DARK } else { BRIGHT }
            }
            _ => BRIGHT,
        };
        best = (lambda, v);
    }
    best.1
}

/// The probe's visible panels: each face (tape from the ridge, [`RIDGE_MARGIN_MM`] above its board, to one square
/// below it, and to the face's ends) and the tape-covered flat top between the faces.
fn panels(camera_from_probe: &Isometry3<f64>, marker: &ProbeMarker) -> Vec<Panel> {
    let mut out: Vec<Panel> = marker
        .faces
        .iter()
        .filter(|f| {
            let c_from_face = camera_from_probe * f.probe_from_face;
            let n = c_from_face.rotation * -Vector3::z();
            n.dot(&c_from_face.translation.vector) < 0.0
        })
        .map(|f| {
            let [l, w] = f.size_mm();
            let ml = 0.5 * (PAPER_FACE_SIZE_MM[0] - l).max(0.0);
            Panel {
                frame_from_camera: (camera_from_probe * f.probe_from_face).inverse(),
                x: [-ml, l + ml],
                y: [-RIDGE_MARGIN_MM, w + f.square_mm],
                board: Some((f.square_mm, f.squares_long, f.squares_short)),
            }
        })
        .collect();
    out.push(Panel {
        frame_from_camera: (camera_from_probe
            * Isometry3::translation(0.0, 0.0, -PAPER_BODY_HEIGHT_MM))
        .inverse(),
        x: [-0.5 * PAPER_FACE_SIZE_MM[0], 0.5 * PAPER_FACE_SIZE_MM[0]],
        y: [-PAPER_TOP_HALF_WIDTH_MM, PAPER_TOP_HALF_WIDTH_MM],
        board: None,
    });
    out
}

/// Renders the marker at `camera_from_probe` (this camera's frame) with `noise` grey levels of Gaussian noise.
pub fn render_view(
    camera: &CameraModel,
    camera_from_probe: &Isometry3<f64>,
    marker: &ProbeMarker,
    noise: f64,
    seed: u64,
) -> GreyImage {
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let mut img = vec![BACKGROUND; w * h];
    let faces = panels(camera_from_probe, marker);
    // Bounding box of the projected faces with their tape (corners and edge midpoints).
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for f in &marker.faces {
        let m = BOX_SQUARES * f.square_mm;
        let [l, s] = f.size_mm();
        for i in 0..=8 {
            for j in 0..=2 {
                let p = Point3::new(
                    -m + (l + 2.0 * m) * i as f64 / 8.0,
                    -m + (s + 2.0 * m) * j as f64 / 2.0,
                    0.0,
                );
                if let Ok(q) = camera.project(&(camera_from_probe * f.probe_from_face * p)) {
                    x0 = x0.min(q.x);
                    y0 = y0.min(q.y);
                    x1 = x1.max(q.x);
                    y1 = y1.max(q.y);
                }
            }
        }
    }
    let xa = (x0.floor() - 2.0).max(0.0) as usize;
    let ya = (y0.floor() - 2.0).max(0.0) as usize;
    let xb = ((x1.ceil() + 2.0).max(0.0) as usize).min(w - 1);
    let yb = ((y1.ceil() + 2.0).max(0.0) as usize).min(h - 1);
    if x0 < x1 {
        // Rays at the pixel-lattice corners (u ± 0.5, v ± 0.5), interpolated bilinearly inside each pixel (the
        // mapping is smooth: the interpolation error is far below the sub-sample spacing).
        let (nu, nv) = (xb - xa + 2, yb - ya + 2);
        let mut rays = vec![Vector3::zeros(); nu * nv];
        for j in 0..nv {
            for i in 0..nu {
                let p = Point2::new((xa + i) as f64 - 0.5, (ya + j) as f64 - 0.5);
                rays[j * nu + i] = match camera.undistort(&p) {
                    Ok(n) => Vector3::new(n.x, n.y, 1.0),
                    Err(_) => Vector3::zeros(),
                };
            }
        }
        for v in ya..=yb {
            for u in xa..=xb {
                let (i, j) = (u - xa, v - ya);
                let c = [
                    rays[j * nu + i],
                    rays[j * nu + i + 1],
                    rays[(j + 1) * nu + i],
                    rays[(j + 1) * nu + i + 1],
                ];
                if c.iter().any(|r| r.z == 0.0) {
                    continue;
                }
                let mut sum = 0.0;
                for sy in 0..SUB {
                    let fy = (sy as f64 + 0.5) / SUB as f64;
                    for sx in 0..SUB {
                        let fx = (sx as f64 + 0.5) / SUB as f64;
                        let d = c[0] * ((1.0 - fx) * (1.0 - fy))
                            + c[1] * (fx * (1.0 - fy))
                            + c[2] * ((1.0 - fx) * fy)
                            + c[3] * (fx * fy);
                        sum += shade(&d, &faces);
                    }
                }
                img[v * w + u] = sum / (SUB * SUB) as f64;
            }
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = Normal::new(0.0, noise.max(1e-9)).unwrap();
    let data = img
        .iter()
        .map(|&g| {
            (g + if noise > 0.0 { n.sample(&mut rng) } else { 0.0 })
                .round()
                .clamp(0.0, 255.0) as u8
        })
        .collect();
    GreyImage::from_raw(w as u32, h as u32, data).unwrap()
}

/// Renders both images of the rig with the marker at `camera_from_probe` (left camera).
pub fn render_stereo(
    rig: &StereoRig,
    marker: &ProbeMarker,
    camera_from_probe: &Isometry3<f64>,
    noise: f64,
    seed: u64,
) -> (GreyImage, GreyImage) {
    (
        render_view(&rig.left, camera_from_probe, marker, noise, seed),
        render_view(
            &rig.right,
            &(rig.right_from_left * camera_from_probe),
            marker,
            noise,
            seed + 1,
        ),
    )
}

/// The speed benchmark's rig (narrow, distorted), shared by `benches/track.rs` and `tests/roi_path.rs`.
pub fn bench_rig() -> StereoRig {
    let cam = |fx: f64, k1: f64| {
        CameraModel::new(
            720,
            486,
            fx,
            fx,
            359.5,
            242.5,
            0.0,
            Distortion::from_array([k1, 0.12, 0.0, 0.0, 0.0]),
        )
        .unwrap()
    };
    StereoRig::new(
        cam(430.0, -0.30),
        cam(429.0, -0.29),
        Isometry3::from_parts(
            Translation3::new(-5.0, 0.02, 0.05),
            UnitQuaternion::identity(),
        ),
    )
    .unwrap()
}
