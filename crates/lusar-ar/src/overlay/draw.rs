//! Drawing on a [`Canvas`]: lines, the ultrasound image's outline, the probe's axes, a point's 95 % ellipse.
//!
//! Lines are drawn by stepping half a pixel along them and blending a 2x2 footprint (no anti-aliasing beyond that:
//! the marks are for people, the measurements are in the overlay's record). Curves through the distorted camera
//! model (the outline, the axes) are drawn as polylines of exactly projected points.

use lusar_camera::CameraModel;
use nalgebra::{Isometry3, Point2, Point3};

use super::{CHI2_2DOF_95, Canvas, MIN_DEPTH_MM, ProjectedPoint, project_us_pixel};

/// Step (ultrasound pixels) between the outline's projected points: the outline bends with the distortion.
pub const OUTLINE_STEP_PX: f64 = 8.0;

/// Points of a drawn ellipse.
pub const ELLIPSE_POINTS: usize = 96;

/// Opacity of the drawn marks.
const MARK_ALPHA: f64 = 0.9;

/// Longest line drawn (px): beyond, a segment crosses a fold of the projection and is dropped.
const MAX_SEGMENT_PX: f64 = 2000.0;

/// Draws the segment `a`-`b`.
pub fn line(canvas: &mut Canvas, a: Point2<f64>, b: Point2<f64>, colour: [u8; 3]) {
    let d = b - a;
    let n = d.norm();
    if !(n.is_finite() && n <= MAX_SEGMENT_PX) {
        return;
    }
    let steps = (2.0 * n).ceil().max(1.0) as usize;
    for k in 0..=steps {
        let p = a + d * (k as f64 / steps as f64);
        let (x, y) = (p.x.floor() as i64, p.y.floor() as i64);
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            canvas.blend(x + dx, y + dy, colour, MARK_ALPHA);
        }
    }
}

/// Draws a polyline through the points given, skipping the gaps (`None`).
pub fn polyline(canvas: &mut Canvas, points: &[Option<Point2<f64>>], colour: [u8; 3]) {
    for w in points.windows(2) {
        if let (Some(a), Some(b)) = (w[0], w[1]) {
            line(canvas, a, b, colour);
        }
    }
}

/// Draws the outline of a `width x height` ultrasound image as seen by `camera`.
pub fn outline(
    canvas: &mut Canvas,
    camera: &CameraModel,
    camera_from_image: &Isometry3<f64>,
    spacing_mm: [f64; 2],
    width: usize,
    height: usize,
    colour: [u8; 3],
) {
    let (w, h) = ((width - 1) as f64, (height - 1) as f64);
    let corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h), (0.0, 0.0)];
    let mut points = Vec::new();
    for c in corners.windows(2) {
        let (a, b) = (c[0], c[1]);
        let length: f64 = (b.0 - a.0).hypot(b.1 - a.1);
        let n = (length / OUTLINE_STEP_PX).ceil().max(1.0) as usize;
        for k in 0..n {
            let t = k as f64 / n as f64;
            points.push(project_us_pixel(
                camera,
                camera_from_image,
                spacing_mm,
                a.0 + t * (b.0 - a.0),
                a.1 + t * (b.1 - a.1),
            ));
        }
    }
    points.push(points.first().copied().flatten());
    polyline(canvas, &points, colour);
}

/// Draws the probe frame's x (red), y (green) and z (blue) axes, `length_mm` long, from its origin.
pub fn axes(
    canvas: &mut Canvas,
    camera: &CameraModel,
    camera_from_probe: &Isometry3<f64>,
    length_mm: f64,
) {
    let project = |p: Point3<f64>| {
        let q = camera_from_probe * p;
        if q.z >= MIN_DEPTH_MM {
            camera.project(&q).ok()
        } else {
            None
        }
    };
    let Some(origin) = project(Point3::origin()) else {
        return;
    };
    for (axis, colour) in [
        (Point3::new(length_mm, 0.0, 0.0), [230, 40, 40]),
        (Point3::new(0.0, length_mm, 0.0), [40, 220, 60]),
        (Point3::new(0.0, 0.0, length_mm), [60, 110, 255]),
    ] {
        if let Some(end) = project(axis) {
            line(canvas, origin, end, colour);
        }
    }
}

/// Draws the 95 % ellipse of a projected point and a small cross at its centre.
pub fn ring(canvas: &mut Canvas, point: &ProjectedPoint, colour: [u8; 3]) {
    let c = point.px;
    let size = 4.0;
    line(
        canvas,
        c + nalgebra::Vector2::new(-size, 0.0),
        c + nalgebra::Vector2::new(size, 0.0),
        colour,
    );
    line(
        canvas,
        c + nalgebra::Vector2::new(0.0, -size),
        c + nalgebra::Vector2::new(0.0, size),
        colour,
    );
    let e = point.covariance_px.symmetric_eigen();
    let scale = CHI2_2DOF_95.sqrt();
    let axes = [
        e.eigenvectors.column(0) * (e.eigenvalues[0].max(0.0).sqrt() * scale),
        e.eigenvectors.column(1) * (e.eigenvalues[1].max(0.0).sqrt() * scale),
    ];
    let points: Vec<Option<Point2<f64>>> = (0..=ELLIPSE_POINTS)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / ELLIPSE_POINTS as f64;
            Some(c + axes[0] * t.cos() + axes[1] * t.sin())
        })
        .collect();
    polyline(canvas, &points, colour);
}

/// Draws a frame border (`thickness` pixels) in `colour`: the tracking status (green tracked, red not).
pub fn border(canvas: &mut Canvas, colour: [u8; 3], thickness: usize) {
    let (w, h) = (canvas.width, canvas.height);
    let t = thickness.min(w / 2).min(h / 2);
    for y in 0..h {
        let full = y < t || y + t >= h;
        let xs: Box<dyn Iterator<Item = usize>> = if full {
            Box::new(0..w)
        } else {
            Box::new((0..t).chain(w - t..w))
        };
        for x in xs {
            canvas.blend(x as i64, y as i64, colour, MARK_ALPHA);
        }
    }
}
