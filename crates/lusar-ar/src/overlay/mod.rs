//! The ultrasound image in the laparoscope's view: warped into a camera image through the real, distorted camera
//! model, blended, outlined, with the probe's axes and the projected 95 % error of a point.
//!
//! # Mathematics
//! An ultrasound pixel `u = (x, y)` lies in the image plane at `p = (sx x, sy y, 0)` (mm) and in the camera frame at
//!
//! ```text
//! q = camera_from_image · p,    camera_from_image = camera_from_probe · probe_from_image,
//! ```
//!
//! seen at the camera pixel `π(q)`, `π` the camera's projection *with* its Brown distortion
//! (`lusar_camera::CameraModel::project`). The overlay needs the inverse, the ultrasound pixel seen at each camera
//! pixel. Rather than undistorting every camera pixel (the iterative inverse of the distortion, a round trip of the
//! whole frame), the warp goes forward: a grid of ultrasound pixels every [`OverlayConfig::grid_px`] is projected
//! exactly, and inside each grid triangle the ultrasound coordinates are interpolated linearly in camera pixels
//! (barycentric). `π` is smooth, so the interpolation error is second order in the cell size: with 16-pixel cells
//! (1.6 mm at 0.1 mm/pixel) at laparoscopic depths it is a few hundredths of an ultrasound pixel
//! (`tests::mesh_interpolation_is_close_to_the_exact_projection` measures it). Grid nodes behind the camera or
//! closer than [`MIN_DEPTH_MM`] drop their cells. The ultrasound image is sampled bilinearly and blended:
//! `out = (1 - a) cam + a colour(v)`, `a` = [`OverlayConfig::alpha`], `colour(v)` a warm tint of the echo
//! brightness `v` ([`tint`]).
//!
//! # The error ring
//! A point of the ultrasound image mapped into the camera frame has the 3x3 covariance `Σ_q` propagated from the
//! tracking, the calibration and the image point (`lusar_ultrasound::point_target::map_point`). Its pixel has,
//! to first order, `Σ_π = J Σ_q Jᵀ` with `J = ∂π/∂q` (2x3, `CameraModel::project_with_point_jacobian`). The ring
//! drawn is the 95 % ellipse `dᵀ Σ_π⁻¹ d = χ²₂(0.95) = 5.991`; its size is reported as the largest semi-axis,
//! `sqrt(5.991 λ_max(Σ_π))`.
//!
//! # Conventions
//! Pixels (0, 0) are the centre of the first pixel, x = column, y = row, in the camera image and the ultrasound
//! image alike. Canvases are 8-bit RGB, row-major.

pub mod draw;

use lusar_camera::CameraModel;
use lusar_ultrasound::calibration::UsCalibration;
use nalgebra::{Isometry3, Matrix2, Matrix3, Point2, Point3};

use crate::error::{ArError, Result};

/// χ²(2 degrees of freedom) at 95 %: the squared Mahalanobis radius of a 2-D 95 % ellipse.
pub const CHI2_2DOF_95: f64 = 5.991_464_547_107_979;

/// Nearest depth (mm) a grid node may have in front of the camera: nearer, the projection's Jacobian explodes and a
/// cell would smear over the whole frame; a laparoscope sees tissue from a few mm on.
pub const MIN_DEPTH_MM: f64 = 1.0;

/// Largest extent (camera pixels) of one grid triangle: a larger one is a cell seen edge-on or across the image
/// border's fold, whose linear interpolation means nothing; it is skipped.
pub const MAX_TRIANGLE_EXTENT_PX: f64 = 512.0;

/// How the overlay is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OverlayConfig {
    /// Blend weight of the ultrasound image, in (0, 1].
    pub alpha: f64,
    /// Grid step (ultrasound pixels) of the forward mesh.
    pub grid_px: usize,
}

impl Default for OverlayConfig {
    fn default() -> Self {
        Self {
            alpha: 0.6,
            grid_px: 16,
        }
    }
}

/// An 8-bit RGB image, row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Canvas {
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels).
    pub height: usize,
    /// `3 · width · height` bytes, R G B per pixel.
    pub rgb: Vec<u8>,
}

impl Canvas {
    /// A canvas from a grey camera image (each value into R, G and B).
    pub fn from_grey(width: usize, height: usize, grey: &[u8]) -> Result<Self> {
        let mut c = Self {
            width,
            height,
            rgb: Vec::new(),
        };
        c.set_from_grey(width, height, grey)?;
        Ok(c)
    }

    /// Makes this canvas a copy of a grey camera image, reusing its buffer (a real-time loop allocates once).
    pub fn set_from_grey(&mut self, width: usize, height: usize, grey: &[u8]) -> Result<()> {
        if grey.len() != width * height {
            return Err(ArError::Overlay(format!(
                "a {width}x{height} camera image needs {} bytes, got {}",
                width * height,
                grey.len()
            )));
        }
        self.width = width;
        self.height = height;
        self.rgb.resize(3 * grey.len(), 0);
        let mut out = self.rgb.chunks_exact_mut(12);
        let mut inp = grey.chunks_exact(4);
        // Four pixels at a time (12 bytes), which the compiler turns into a few shuffles.
        for (o, g) in (&mut out).zip(&mut inp) {
            let [a, b, c, d] = [g[0], g[1], g[2], g[3]];
            o.copy_from_slice(&[a, a, a, b, b, b, c, c, c, d, d, d]);
        }
        for (o, &v) in out
            .into_remainder()
            .chunks_exact_mut(3)
            .zip(inp.remainder())
        {
            o.copy_from_slice(&[v, v, v]);
        }
        Ok(())
    }

    /// Blends `colour` into pixel `(x, y)` with weight `a` in [0, 1], to 1/256 (outside the canvas: nothing).
    #[inline]
    pub fn blend(&mut self, x: i64, y: i64, colour: [u8; 3], a: f64) {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return;
        }
        let i = 3 * (y as usize * self.width + x as usize);
        // weights in 1/256ths: out = (old (256 - w) + new w + 128) / 256
        let w = (a.clamp(0.0, 1.0) * 256.0).round() as u32;
        for (k, c) in colour.iter().enumerate() {
            let v = (u32::from(self.rgb[i + k]) * (256 - w) + u32::from(*c) * w + 128) >> 8;
            self.rgb[i + k] = v.min(255) as u8;
        }
    }
}

/// An 8-bit ultrasound frame.
#[derive(Debug, Clone, Copy)]
pub struct UsFrame<'a> {
    /// Pixels, row-major.
    pub pixels: &'a [u8],
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels).
    pub height: usize,
}

impl UsFrame<'_> {
    /// Bilinear sample at `(x, y)`; `None` outside `[0, w-1] x [0, h-1]`.
    #[inline]
    fn sample(&self, x: f64, y: f64) -> Option<f64> {
        let (w, h) = (self.width, self.height);
        if !(x >= 0.0 && y >= 0.0 && x <= (w - 1) as f64 && y <= (h - 1) as f64) {
            return None;
        }
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (fx, fy) = (x - x0 as f64, y - y0 as f64);
        let p = |xx: usize, yy: usize| f64::from(self.pixels[yy * w + xx]);
        let top = p(x0, y0) * (1.0 - fx) + p(x1, y0) * fx;
        let bottom = p(x0, y1) * (1.0 - fx) + p(x1, y1) * fx;
        Some(top * (1.0 - fy) + bottom * fy)
    }
}

/// The overlay colour of echo brightness `v` (0-255): a warm tint (R = v, G = 0.85 v, B = 0.35 v, lifted by 20 so
/// that dark tissue still shows where the image is).
#[inline]
pub fn tint(v: f64) -> [u8; 3] {
    let lift = |k: f64| (20.0 + k * v * (235.0 / 255.0)).round().clamp(0.0, 255.0) as u8;
    [lift(1.0), lift(0.85), lift(0.35)]
}

/// The camera pixel of ultrasound pixel `(x, y)`, `None` when behind the camera or not projectable.
pub fn project_us_pixel(
    camera: &CameraModel,
    camera_from_image: &Isometry3<f64>,
    spacing_mm: [f64; 2],
    x: f64,
    y: f64,
) -> Option<Point2<f64>> {
    let q = camera_from_image * Point3::new(spacing_mm[0] * x, spacing_mm[1] * y, 0.0);
    if !(q.z >= MIN_DEPTH_MM) {
        return None;
    }
    camera.project(&q).ok()
}

/// What [`warp_ultrasound`] drew.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WarpStats {
    /// Camera pixels that received ultrasound.
    pub pixels: usize,
    /// Grid cells skipped (a node behind the camera, or a triangle too large).
    pub cells_skipped: usize,
}

/// The forward mesh: ultrasound grid nodes and their camera pixels.
struct Mesh {
    cols: usize,
    rows: usize,
    us: Vec<[f64; 2]>,
    cam: Vec<Option<Point2<f64>>>,
}

fn grid(n: usize, step: usize) -> Vec<f64> {
    let last = (n - 1) as f64;
    let mut v: Vec<f64> = (0..n).step_by(step).map(|k| k as f64).collect();
    if v.last().is_some_and(|&l| l < last) {
        v.push(last);
    }
    v
}

fn mesh(
    camera: &CameraModel,
    camera_from_image: &Isometry3<f64>,
    spacing_mm: [f64; 2],
    us: &UsFrame<'_>,
    step: usize,
) -> Mesh {
    let xs = grid(us.width, step);
    let ys = grid(us.height, step);
    let mut m = Mesh {
        cols: xs.len(),
        rows: ys.len(),
        us: Vec::with_capacity(xs.len() * ys.len()),
        cam: Vec::with_capacity(xs.len() * ys.len()),
    };
    for &y in &ys {
        for &x in &xs {
            m.us.push([x, y]);
            m.cam.push(project_us_pixel(
                camera,
                camera_from_image,
                spacing_mm,
                x,
                y,
            ));
        }
    }
    m
}

/// Fills one triangle of camera pixels `p` (with ultrasound coordinates `u`) into `canvas`; returns the pixels
/// filled, or `None` when the triangle is degenerate or too large.
fn fill_triangle(
    canvas: &mut Canvas,
    us: &UsFrame<'_>,
    p: [Point2<f64>; 3],
    u: [[f64; 2]; 3],
    alpha: f64,
) -> Option<usize> {
    let (min_x, max_x) = (
        p[0].x.min(p[1].x).min(p[2].x),
        p[0].x.max(p[1].x).max(p[2].x),
    );
    let (min_y, max_y) = (
        p[0].y.min(p[1].y).min(p[2].y),
        p[0].y.max(p[1].y).max(p[2].y),
    );
    if max_x - min_x > MAX_TRIANGLE_EXTENT_PX || max_y - min_y > MAX_TRIANGLE_EXTENT_PX {
        return None;
    }
    let det = (p[1].x - p[0].x) * (p[2].y - p[0].y) - (p[2].x - p[0].x) * (p[1].y - p[0].y);
    if det.abs() < 1e-12 {
        return Some(0);
    }
    let x0 = min_x.ceil().max(0.0) as i64;
    let x1 = max_x.floor().min(canvas.width as f64 - 1.0) as i64;
    let y0 = min_y.ceil().max(0.0) as i64;
    let y1 = max_y.floor().min(canvas.height as f64 - 1.0) as i64;
    // A pixel on an edge shared by two triangles is filled by the first; the tolerance closes rounding gaps.
    const EDGE: f64 = -1e-9;
    let mut n = 0;
    for yy in y0..=y1 {
        for xx in x0..=x1 {
            let (px, py) = (xx as f64, yy as f64);
            let l1 = ((px - p[0].x) * (p[2].y - p[0].y) - (p[2].x - p[0].x) * (py - p[0].y)) / det;
            let l2 = ((p[1].x - p[0].x) * (py - p[0].y) - (px - p[0].x) * (p[1].y - p[0].y)) / det;
            let l0 = 1.0 - l1 - l2;
            if l0 < EDGE || l1 < EDGE || l2 < EDGE {
                continue;
            }
            let ux = l0 * u[0][0] + l1 * u[1][0] + l2 * u[2][0];
            let uy = l0 * u[0][1] + l1 * u[1][1] + l2 * u[2][1];
            if let Some(v) = us.sample(ux, uy) {
                canvas.blend(xx, yy, tint(v), alpha);
                n += 1;
            }
        }
    }
    Some(n)
}

/// Warps `us` into `canvas` as seen by `camera` (see the module docs).
pub fn warp_ultrasound(
    canvas: &mut Canvas,
    camera: &CameraModel,
    camera_from_image: &Isometry3<f64>,
    calibration: &UsCalibration,
    us: &UsFrame<'_>,
    config: &OverlayConfig,
) -> Result<WarpStats> {
    if !(config.alpha > 0.0 && config.alpha <= 1.0) {
        return Err(ArError::Overlay(format!(
            "alpha must be in (0, 1], got {}",
            config.alpha
        )));
    }
    if config.grid_px == 0
        || us.width < 2
        || us.height < 2
        || us.pixels.len() != us.width * us.height
    {
        return Err(ArError::Overlay(format!(
            "an ultrasound frame of {}x{} pixels ({} bytes) with a grid of {} pixels cannot be warped",
            us.width,
            us.height,
            us.pixels.len(),
            config.grid_px
        )));
    }
    let m = mesh(
        camera,
        camera_from_image,
        calibration.spacing_mm,
        us,
        config.grid_px,
    );
    let mut stats = WarpStats::default();
    for r in 0..m.rows - 1 {
        for c in 0..m.cols - 1 {
            let idx = [
                r * m.cols + c,
                r * m.cols + c + 1,
                (r + 1) * m.cols + c + 1,
                (r + 1) * m.cols + c,
            ];
            let (Some(a), Some(b), Some(cc), Some(d)) =
                (m.cam[idx[0]], m.cam[idx[1]], m.cam[idx[2]], m.cam[idx[3]])
            else {
                stats.cells_skipped += 1;
                continue;
            };
            let u = idx.map(|i| m.us[i]);
            let first = fill_triangle(canvas, us, [a, b, cc], [u[0], u[1], u[2]], config.alpha);
            let second = fill_triangle(canvas, us, [a, cc, d], [u[0], u[2], u[3]], config.alpha);
            match (first, second) {
                (Some(x), Some(y)) => stats.pixels += x + y,
                _ => stats.cells_skipped += 1,
            }
        }
    }
    Ok(stats)
}

/// Colours of the drawn marks.
pub mod colours {
    /// The ultrasound image's outline.
    pub const OUTLINE: [u8; 3] = [255, 220, 0];
    /// The image centre's 95 % ring.
    pub const CENTRE_RING: [u8; 3] = [0, 230, 255];
    /// A point target's 95 % ring.
    pub const TARGET_RING: [u8; 3] = [255, 60, 200];
    /// The border of a tracked frame.
    pub const TRACKED: [u8; 3] = [40, 200, 60];
    /// The border of a frame not tracked.
    pub const LOST: [u8; 3] = [230, 30, 30];
}

/// Length (mm) of the drawn probe axes.
pub const AXIS_LENGTH_MM: f64 = 10.0;

/// Border (pixels) showing the tracking status.
pub const STATUS_BORDER_PX: usize = 4;

/// One camera's overlay of a tracked frame: the ultrasound image warped and blended, its outline, the probe's
/// axes, the rings given (projected points and their colours) and a green border. `camera_from_probe` is in this
/// camera's frame.
pub fn render_view(
    canvas: &mut Canvas,
    camera: &CameraModel,
    camera_from_probe: &Isometry3<f64>,
    calibration: &UsCalibration,
    us: &UsFrame<'_>,
    rings: &[(ProjectedPoint, [u8; 3])],
    config: &OverlayConfig,
) -> Result<WarpStats> {
    let camera_from_image = camera_from_probe * calibration.probe_from_image;
    let stats = warp_ultrasound(canvas, camera, &camera_from_image, calibration, us, config)?;
    draw::outline(
        canvas,
        camera,
        &camera_from_image,
        calibration.spacing_mm,
        us.width,
        us.height,
        colours::OUTLINE,
    );
    draw::axes(canvas, camera, camera_from_probe, AXIS_LENGTH_MM);
    for (p, colour) in rings {
        draw::ring(canvas, p, *colour);
    }
    draw::border(canvas, colours::TRACKED, STATUS_BORDER_PX);
    Ok(stats)
}

/// A point's projected uncertainty: its pixel and the 2x2 pixel covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectedPoint {
    /// The pixel.
    pub px: Point2<f64>,
    /// `J Σ_q Jᵀ` (px²).
    pub covariance_px: Matrix2<f64>,
}

impl ProjectedPoint {
    /// The largest semi-axis (px) of the 95 % ellipse.
    pub fn radius_95_px(&self) -> f64 {
        let e = self.covariance_px.symmetric_eigenvalues();
        (CHI2_2DOF_95 * e.max().max(0.0)).sqrt()
    }

    /// Squared Mahalanobis distance of `truth` from the pixel (inside the 95 % ellipse when at most
    /// [`CHI2_2DOF_95`]); infinite for a singular covariance.
    pub fn mahalanobis2(&self, truth: &Point2<f64>) -> f64 {
        let d = truth - self.px;
        match self.covariance_px.try_inverse() {
            Some(inv) => (d.transpose() * inv * d)[(0, 0)],
            None => f64::INFINITY,
        }
    }
}

/// Projects a camera-frame point with covariance `covariance_mm2` into `camera`.
pub fn project_with_covariance(
    camera: &CameraModel,
    camera_mm: &Point3<f64>,
    covariance_mm2: &Matrix3<f64>,
) -> Result<ProjectedPoint> {
    let (px, j) = camera
        .project_with_point_jacobian(camera_mm)
        .map_err(|e| ArError::Overlay(format!("the point {camera_mm:?} does not project: {e}")))?;
    Ok(ProjectedPoint {
        px,
        covariance_px: j * covariance_mm2 * j.transpose(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use lusar_camera::Distortion;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn scope() -> CameraModel {
        // The paper preset's wide-angle laparoscope: 720x486, f 550, k1 -0.30.
        CameraModel::new(
            720,
            486,
            550.0,
            550.0,
            360.0,
            243.0,
            0.0,
            Distortion::from_array([-0.30, 0.1, 0.0, 0.0, 0.0]),
        )
        .unwrap()
    }

    fn pose() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(-20.0, -15.0, 80.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.5, -0.3, 0.2)),
        )
    }

    #[test]
    fn mesh_interpolation_is_close_to_the_exact_projection() {
        let camera = scope();
        let cal_spacing = [0.1, 0.1];
        let us_px = [[3.0, 5.0], [100.5, 77.25], [250.0, 190.0], [399.0, 299.0]];
        for step in [8usize, 16] {
            let frame = UsFrame {
                pixels: &[0; 400 * 300],
                width: 400,
                height: 300,
            };
            let m = mesh(&camera, &pose(), cal_spacing, &frame, step);
            let mut worst: f64 = 0.0;
            for u in us_px {
                let p = project_us_pixel(&camera, &pose(), cal_spacing, u[0], u[1]).unwrap();
                // locate u's cell and interpolate back from the camera pixel
                let c = ((u[0] as usize) / step).min(m.cols - 2);
                let r = ((u[1] as usize) / step).min(m.rows - 2);
                let idx = [
                    r * m.cols + c,
                    r * m.cols + c + 1,
                    (r + 1) * m.cols + c + 1,
                    (r + 1) * m.cols + c,
                ];
                let q = idx.map(|i| m.cam[i].unwrap());
                let uu = idx.map(|i| m.us[i]);
                let mut best = f64::INFINITY;
                for (t, tu) in [
                    ([q[0], q[1], q[2]], [uu[0], uu[1], uu[2]]),
                    ([q[0], q[2], q[3]], [uu[0], uu[2], uu[3]]),
                ] {
                    let det = (t[1].x - t[0].x) * (t[2].y - t[0].y)
                        - (t[2].x - t[0].x) * (t[1].y - t[0].y);
                    let l1 = ((p.x - t[0].x) * (t[2].y - t[0].y)
                        - (t[2].x - t[0].x) * (p.y - t[0].y))
                        / det;
                    let l2 = ((t[1].x - t[0].x) * (p.y - t[0].y)
                        - (p.x - t[0].x) * (t[1].y - t[0].y))
                        / det;
                    let l0 = 1.0 - l1 - l2;
                    if l0 >= -1e-6 && l1 >= -1e-6 && l2 >= -1e-6 {
                        let ux = l0 * tu[0][0] + l1 * tu[1][0] + l2 * tu[2][0];
                        let uy = l0 * tu[0][1] + l1 * tu[1][1] + l2 * tu[2][1];
                        best = best.min((ux - u[0]).hypot(uy - u[1]));
                    }
                }
                worst = worst.max(best);
            }
            println!("grid {step} px: worst interpolation error {worst:.4} ultrasound px");
            assert!(worst < 0.1, "grid {step}: {worst} px");
        }
    }

    #[test]
    fn warp_fills_the_projected_image_and_nothing_else() {
        let camera = scope();
        let cal = UsCalibration {
            probe_from_image: Isometry3::identity(),
            spacing_mm: [0.1, 0.1],
        };
        let pixels = vec![200u8; 400 * 300];
        let frame = UsFrame {
            pixels: &pixels,
            width: 400,
            height: 300,
        };
        let mut canvas = Canvas::from_grey(720, 486, &vec![0u8; 720 * 486]).unwrap();
        let stats = warp_ultrasound(
            &mut canvas,
            &camera,
            &pose(),
            &cal,
            &frame,
            &OverlayConfig::default(),
        )
        .unwrap();
        assert!(stats.pixels > 1000, "{stats:?}");
        assert_eq!(stats.cells_skipped, 0);
        // the projected centre is tinted, a far corner of the camera image is not
        let c = project_us_pixel(&camera, &pose(), cal.spacing_mm, 199.5, 149.5).unwrap();
        let at = |x: f64, y: f64| canvas.rgb[3 * (y.round() as usize * 720 + x.round() as usize)];
        assert!(at(c.x, c.y) > 100);
        let covered = canvas.rgb.chunks(3).filter(|p| p[0] > 0).count();
        assert_eq!(covered, stats.pixels);
        // behind the camera: nothing drawn, every cell skipped
        let behind = Isometry3::translation(0.0, 0.0, -50.0);
        let mut empty = Canvas::from_grey(720, 486, &vec![0u8; 720 * 486]).unwrap();
        let s = warp_ultrasound(
            &mut empty,
            &camera,
            &behind,
            &cal,
            &frame,
            &OverlayConfig::default(),
        )
        .unwrap();
        assert_eq!(s.pixels, 0);
        assert!(s.cells_skipped > 0);
    }

    #[test]
    fn ring_is_the_95_percent_ellipse() {
        let p = ProjectedPoint {
            px: Point2::new(10.0, 10.0),
            covariance_px: Matrix2::new(4.0, 0.0, 0.0, 1.0),
        };
        assert!((p.radius_95_px() - (CHI2_2DOF_95 * 4.0).sqrt()).abs() < 1e-12);
        assert!((p.mahalanobis2(&Point2::new(12.0, 10.0)) - 1.0).abs() < 1e-12);
    }
}
