//! An exact-area checkerboard renderer through a distorted camera, for ground truth.
//!
//! Every pixel `(u, v)` covers `[u - 0.5, u + 0.5] x [v - 0.5, v + 0.5]`. The board coordinates of the pixel lattice
//! corners are found by undistorting each lattice point and intersecting its ray with the board plane; a pixel whose
//! four corners fall in one region (square, margin or background) takes that region's value, any other is
//! integrated on a 16x16 sub-lattice with board coordinates interpolated bilinearly inside the pixel (the mapping is
//! smooth: the interpolation error is far below 1e-3 px). Then a Gaussian blur (σ px), Gaussian noise (seeded
//! `ChaCha8Rng`) and rounding to 8 bits. Truth: the inner corners projected through the same camera.
//!
//! Kept where exactness is what is checked: the sub-pixel accuracy tests (`tests/ground_truth.rs`), the cases the
//! `rendered_cases` example writes for the OpenCV comparison, and `benches/strip.rs`. The tests that check ids,
//! counts and configuration render the same [`Scene`] through the virtual lab (`super::lab_board`).

use lusar_camera::{CameraModel, Distortion};
use lusar_vision::GreyImage;
use nalgebra::{Point2, Point3, Rotation3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Sub-samples per axis for pixels that straddle an edge.
const SUPERSAMPLE: usize = 16;
/// Grey levels of the dark squares, bright squares/margin, background.
pub const DARK: f64 = 40.0;
/// Bright squares and margin.
pub const BRIGHT: f64 = 215.0;
/// Background beyond the margin.
pub const BACKGROUND: f64 = 120.0;

/// What to render.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
    /// Focal length (px); principal point at the image centre.
    pub f: f64,
    /// Radial distortion k1, k2 (OpenCV's sample has about -0.28, 0.03).
    pub k1: f64,
    /// k2.
    pub k2: f64,
    /// Inner corners.
    pub cols: u32,
    /// Inner corners.
    pub rows: u32,
    /// Square size in pixels at the board's centre (sets the distance).
    pub square_px: f64,
    /// Rotation of the board about the camera's x then y axes (degrees).
    pub tilt_deg: [f64; 2],
    /// In-plane rotation (degrees).
    pub roll_deg: f64,
    /// Offset of the board centre from the optical axis (pixels at the board's distance).
    pub shift_px: [f64; 2],
    /// Margin width in squares.
    pub margin_squares: f64,
    /// Gaussian blur σ (px).
    pub blur: f64,
    /// Noise σ (grey levels).
    pub noise: f64,
    /// Seed.
    pub seed: u64,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            width: 640,
            height: 480,
            f: 530.0,
            k1: -0.28,
            k2: 0.03,
            cols: 9,
            rows: 6,
            square_px: 20.0,
            tilt_deg: [0.0, 0.0],
            roll_deg: 0.0,
            shift_px: [0.0, 0.0],
            margin_squares: 1.0,
            blur: 1.0,
            noise: 2.0,
            seed: 1,
        }
    }
}

impl Scene {
    /// The camera: focal length `f`, principal point at the image centre, radial distortion `k1`, `k2`.
    pub fn camera(&self) -> CameraModel {
        CameraModel::new(
            self.width,
            self.height,
            self.f,
            self.f,
            (self.width as f64 - 1.0) / 2.0,
            (self.height as f64 - 1.0) / 2.0,
            0.0,
            Distortion::from_array([self.k1, self.k2, 0.0, 0.0, 0.0]),
        )
        .unwrap()
    }

    /// `camera_from_board` as `(rot, centre, t)`: `p_cam = rot (p_board - centre) + t`, board units one square, at
    /// the distance that makes a square `square_px` pixels at the board's centre.
    pub fn pose(&self) -> (Rotation3<f64>, Vector3<f64>, Vector3<f64>) {
        let z = self.f / self.square_px;
        let rot = Rotation3::from_axis_angle(&Vector3::x_axis(), self.tilt_deg[0].to_radians())
            * Rotation3::from_axis_angle(&Vector3::y_axis(), self.tilt_deg[1].to_radians())
            * Rotation3::from_axis_angle(&Vector3::z_axis(), self.roll_deg.to_radians());
        let centre = Vector3::new(
            (self.cols as f64 - 1.0) / 2.0,
            (self.rows as f64 - 1.0) / 2.0,
            0.0,
        );
        let t = Vector3::new(
            self.shift_px[0] / self.f * z,
            self.shift_px[1] / self.f * z,
            z,
        );
        (rot, centre, t)
    }

    /// The inner corners projected through `cam` (by id `r * cols + c`; `None` outside the image).
    pub fn truth(&self, cam: &CameraModel) -> Vec<Option<[f64; 2]>> {
        let (rot, centre, t) = self.pose();
        let (w, h) = (self.width as f64, self.height as f64);
        (0..self.rows)
            .flat_map(|r| (0..self.cols).map(move |c| (c, r)))
            .map(|(c, r)| {
                let pc = rot * (Vector3::new(c as f64, r as f64, 0.0) - centre) + t;
                let px = cam.project(&Point3::from(pc)).ok()?;
                (px.x >= 0.0 && px.y >= 0.0 && px.x <= w - 1.0 && px.y <= h - 1.0)
                    .then_some([px.x, px.y])
            })
            .collect()
    }
}

/// A rendered image and the true corners (by id `r * cols + c`; `None` where the corner is outside the image).
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The image.
    pub image: GreyImage,
    /// True positions by id.
    pub truth: Vec<Option<[f64; 2]>>,
}

/// Renders a scene.
pub fn render(s: &Scene) -> Rendered {
    let (w, h) = (s.width as usize, s.height as usize);
    let cam = s.camera();
    let sq = 1.0; // board units: one square
    let (rot, centre, t) = s.pose();
    let rot_inv = rot.inverse();
    // Board coordinates of a pixel-plane point, None if it does not see the board plane.
    let board_at = |u: f64, v: f64| -> Option<[f64; 2]> {
        let n = cam.undistort(&Point2::new(u, v)).ok()?;
        let d = rot_inv * Vector3::new(n.x, n.y, 1.0);
        let o = rot_inv * (-t) + centre;
        if d.z.abs() < 1e-12 {
            return None;
        }
        let lambda = -o.z / d.z;
        (lambda > 0.0).then(|| [o.x + lambda * d.x, o.y + lambda * d.y])
    };
    let (c0, r0) = (-sq, -sq);
    let (c1, r1) = (s.cols as f64 * sq, s.rows as f64 * sq);
    let m = s.margin_squares;
    // Region id and value at a board point.
    let region = |p: Option<[f64; 2]>| -> (i64, f64) {
        let Some([x, y]) = p else {
            return (-1, BACKGROUND);
        };
        if x >= c0 && x < c1 && y >= r0 && y < r1 {
            let (i, j) = (x.floor() as i64, y.floor() as i64);
            let v = if (i + j).rem_euclid(2) == 0 {
                DARK
            } else {
                BRIGHT
            };
            (1 + (i + 2) * 10_000 + (j + 2), v)
        } else if x >= c0 - m && x < c1 + m && y >= r0 - m && y < r1 + m {
            (0, BRIGHT)
        } else {
            (-1, BACKGROUND)
        }
    };
    let lattice: Vec<Option<[f64; 2]>> = (0..=h)
        .flat_map(|v| (0..=w).map(move |u| (u, v)))
        .map(|(u, v)| board_at(u as f64 - 0.5, v as f64 - 0.5))
        .collect();
    let mut img = vec![0.0f64; w * h];
    for v in 0..h {
        for u in 0..w {
            let q = [
                lattice[v * (w + 1) + u],
                lattice[v * (w + 1) + u + 1],
                lattice[(v + 1) * (w + 1) + u],
                lattice[(v + 1) * (w + 1) + u + 1],
            ];
            let regs: Vec<(i64, f64)> = q.iter().map(|&p| region(p)).collect();
            if regs.iter().all(|r| r.0 == regs[0].0) && q.iter().all(|p| p.is_some()) {
                img[v * w + u] = regs[0].1;
                continue;
            }
            if q.iter().any(|p| p.is_none()) {
                img[v * w + u] = BACKGROUND;
                continue;
            }
            let [a, b, c, d] = [q[0].unwrap(), q[1].unwrap(), q[2].unwrap(), q[3].unwrap()];
            let mut sum = 0.0;
            for sy in 0..SUPERSAMPLE {
                let fy = (sy as f64 + 0.5) / SUPERSAMPLE as f64;
                for sx in 0..SUPERSAMPLE {
                    let fx = (sx as f64 + 0.5) / SUPERSAMPLE as f64;
                    let p = [
                        (1.0 - fy) * ((1.0 - fx) * a[0] + fx * b[0])
                            + fy * ((1.0 - fx) * c[0] + fx * d[0]),
                        (1.0 - fy) * ((1.0 - fx) * a[1] + fx * b[1])
                            + fy * ((1.0 - fx) * c[1] + fx * d[1]),
                    ];
                    sum += region(Some(p)).1;
                }
            }
            img[v * w + u] = sum / (SUPERSAMPLE * SUPERSAMPLE) as f64;
        }
    }
    if s.blur > 0.0 {
        img = gaussian(&img, w, h, s.blur);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let normal = Normal::new(0.0, s.noise.max(1e-12)).unwrap();
    let data: Vec<u8> = img
        .iter()
        .map(|&x| {
            let n = if s.noise > 0.0 {
                normal.sample(&mut rng)
            } else {
                0.0
            };
            (x + n).round().clamp(0.0, 255.0) as u8
        })
        .collect();
    let truth = s.truth(&cam);
    Rendered {
        image: GreyImage::from_raw(s.width, s.height, data).unwrap(),
        truth,
    }
}

fn gaussian(src: &[f64], w: usize, h: usize, sigma: f64) -> Vec<f64> {
    let r = (4.0 * sigma).ceil() as isize;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-((i * i) as f64) / (2.0 * sigma * sigma)).exp())
        .collect();
    let ks: f64 = k.iter().sum();
    let mut tmp = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (j, kv) in k.iter().enumerate() {
                let xx = (x as isize + j as isize - r).clamp(0, w as isize - 1) as usize;
                s += kv * src[y * w + xx];
            }
            tmp[y * w + x] = s / ks;
        }
    }
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (j, kv) in k.iter().enumerate() {
                let yy = (y as isize + j as isize - r).clamp(0, h as isize - 1) as usize;
                s += kv * tmp[yy * w + x];
            }
            out[y * w + x] = s / ks;
        }
    }
    out
}
