//! The part of a camera's image that undistorts validly, as seen by a rotated pinhole camera: the outline that
//! rectification ([`crate::rectify`]) sizes its images by, and the rectangle of valid rectified pixels.
//!
//! # The valid source region and the distortion fold
//! A pixel has an undistorted point `x` (with `distort(x) = A⁻¹ (pixel - c)`, [`crate::undistort`]) only where the
//! radial mapping `r ↦ r_d(r) = r · radial(r²)` still increases: its slope `g(r²) = 1 + 3 k1 r² + 5 k2 r⁴ + 7 k3 r⁶`
//! first reaches zero at the fold radius `r_f` ([`crate::Distortion::radial_limit_sq`]), where `r_d` peaks at
//! `r_d(r_f)`. Beyond the fold two scene directions would share a pixel, and the model describes no lens there; a
//! pixel further than `r_d(r_f)` (in distorted normalised units) from the principal point has no undistorted point at
//! all. A wide-angle scope's calibration (k1 ≈ -0.3), or one fitted to few views (a negative k3 that the data do not
//! pin down), often folds inside the image, at its corners.
//!
//! The valid source region is therefore `S = [0, W-1] x [0, H-1] ∩ distort(|x| < r_f)` (pixel centres; see
//! [`crate::intrinsics`]). Its outline is sampled every 1/[`BORDER_SAMPLES_PER_PIXEL`] px and consists of
//!
//! - **border samples:** points of the four image edges whose undistortion converges (a sample beyond the fold
//!   fails to undistort and is left out, never an error), each labelled with its edge (a corner with both);
//! - **fold samples:** the fold curve `distort(r_f (cos θ, sin θ))` where it falls inside the image, with the points
//!   where it crosses the image border found by bisection on `θ`. Their undistorted points are known without
//!   iterating: `r_f (cos θ, sin θ)` itself. The crossings matter: just inside the fold undistortion is so
//!   ill-conditioned (`dr/dr_d → ∞`) that border pixels within ~1e-3 of `r_d(r_f)` may not converge and are left
//!   out, although their undistorted points run far (pixels, in the rectified image) towards the crossing; along
//!   an image edge the undistorted coordinates grow monotonically towards the fold, so the crossing bounds them.
//!
//! Each sample's ray `(x, 1)` is rotated into the new camera (`R = new_from_camera`) and kept as the normalised point
//! `b = (X/Z, Y/Z)` when `Z > 0`.
//!
//! # Inner and outer rectangles
//! The new image has the pixel-centre box `[0, W'-1] x [0, H'-1]` and the principal point `c`, so that pixel
//! `= f b + c`. The *outer* rectangle is the bounding box of all `b`. The *inner* rectangle is OpenCV's
//! (`icvGetRectangles`): its left side is the largest `b.x` of the left-edge samples, its right side the smallest `b.x`
//! of the right-edge samples, and so for top and bottom. A fold sample has no edge of its own; it bounds the side of
//! the new image through which the ray from `c` along `b` leaves it, the side with the largest of
//! `-b.x / c_x, b.x / (W'-1-c_x), -b.y / c_y, b.y / (H'-1-c_y)`. Every sample then lies on or outside the inner
//! rectangle, so (for an outline that is star-shaped about the axis `b = 0`, as any lens's is) every point inside it
//! has a valid source.

use nalgebra::{Point2, Rotation3, Vector2, Vector3};

use crate::error::{CameraError, Result};
use crate::intrinsics::CameraModel;

/// Outline samples per pixel of outline length. The border of a strongly distorted image, undistorted, curves by
/// about 1e-3 px⁻¹ (in new pixels per pixel²); at 1/4 px spacing the extremum of a sampled edge is then within ~1e-5 px
/// of the true one.
pub(crate) const BORDER_SAMPLES_PER_PIXEL: u32 = 4;

/// The fold curve is sampled only when its distorted radius, in pixels, is below this multiple of the largest
/// distance from the principal point to an image corner: beyond that it is wholly outside the image (tangential
/// distortion moves it by far less than the image size).
const FOLD_SEARCH_FACTOR: f64 = 2.0;

/// Bisection steps for a point where the fold curve crosses the image border: 2⁻⁵⁰ of a 1/4 px sample step.
const FOLD_CROSSING_BISECTIONS: usize = 50;

/// A valid region's side this close to a pixel centre counts that pixel in ([`PixelRect::pixel_roi`]): at `alpha =
/// 0` a side lies on the image's border up to the rounding of `c + f b` (~1e-13 px).
pub const PIXEL_ROI_ROUNDING_PX: f64 = 1e-9;

/// Which part of the outline a sample comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Edge {
    /// The image's left column (`u = 0`).
    Left,
    /// The right column (`u = W - 1`).
    Right,
    /// The top row (`v = 0`).
    Top,
    /// The bottom row (`v = H - 1`).
    Bottom,
    /// The fold curve inside the image.
    Fold,
}

/// One outline sample: its rotated normalised point and where it comes from.
#[derive(Debug, Clone, Copy)]
pub(crate) struct OutlineSample {
    /// `b = (X/Z, Y/Z)` of the rotated ray.
    pub b: Vector2<f64>,
    /// Its edge.
    pub edge: Edge,
}

/// The rotated normalised point of a ray, when it is in front of the new camera.
fn in_front(rotation: &Rotation3<f64>, ray: Vector3<f64>) -> Option<Vector2<f64>> {
    let r = rotation * ray;
    (r.z > 0.0).then(|| Vector2::new(r.x / r.z, r.y / r.z))
}

/// The outline samples of a camera's valid source region, rotated by `new_from_camera` (see the module
/// documentation). Samples that do not undistort, or whose ray is behind the new camera, are left out.
pub(crate) fn outline(
    camera: &CameraModel,
    new_from_camera: &Rotation3<f64>,
) -> Vec<OutlineSample> {
    let (w, h) = (
        f64::from(camera.width() - 1),
        f64::from(camera.height() - 1),
    );
    let mut samples = Vec::new();
    let mut push = |u: f64, v: f64, edge: Edge| {
        if let Ok(ray) = camera.undistort_ray(&Point2::new(u, v))
            && let Some(b) = in_front(new_from_camera, ray)
        {
            samples.push(OutlineSample { b, edge });
        }
    };
    let nu = camera.width().saturating_sub(1).max(1) * BORDER_SAMPLES_PER_PIXEL;
    for i in 0..=nu {
        let u = w * f64::from(i) / f64::from(nu);
        push(u, 0.0, Edge::Top);
        push(u, h, Edge::Bottom);
    }
    let nv = camera.height().saturating_sub(1).max(1) * BORDER_SAMPLES_PER_PIXEL;
    for i in 0..=nv {
        let v = h * f64::from(i) / f64::from(nv);
        push(0.0, v, Edge::Left);
        push(w, v, Edge::Right);
    }
    fold_samples(camera, new_from_camera, &mut samples);
    samples
}

/// Appends the samples of the fold curve that fall inside the image (see the module documentation).
fn fold_samples(
    camera: &CameraModel,
    new_from_camera: &Rotation3<f64>,
    samples: &mut Vec<OutlineSample>,
) {
    let limit_sq = camera.radial_limit_sq();
    if !limit_sq.is_finite() {
        return;
    }
    let r_f = limit_sq.sqrt();
    let (w, h) = (
        f64::from(camera.width() - 1),
        f64::from(camera.height() - 1),
    );
    let fold_px = r_f * camera.distortion().radial(limit_sq) * camera.fx().min(camera.fy());
    let farthest_corner = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
        .iter()
        .map(|&(u, v)| (u - camera.cx()).hypot(v - camera.cy()))
        .fold(0.0, f64::max);
    if !(fold_px.is_finite() && fold_px < FOLD_SEARCH_FACTOR * farthest_corner) {
        return;
    }
    let perimeter_px = std::f64::consts::TAU * fold_px.max(1.0);
    // fold_px < 2 x the image diagonal, so n is at most ~ 4π diagonal x 4: tens of thousands of samples.
    let n = (perimeter_px * f64::from(BORDER_SAMPLES_PER_PIXEL)).ceil() as usize;
    let point = |theta: f64| Vector2::new(r_f * theta.cos(), r_f * theta.sin());
    let inside = |theta: f64| {
        let p = camera.pixel_from_normalised(&point(theta));
        p.x >= 0.0 && p.y >= 0.0 && p.x <= w && p.y <= h
    };
    let mut push = |x: Vector2<f64>| {
        if let Some(b) = in_front(new_from_camera, Vector3::new(x.x, x.y, 1.0)) {
            samples.push(OutlineSample {
                b,
                edge: Edge::Fold,
            });
        }
    };
    let theta_at = |i: usize| std::f64::consts::TAU * i as f64 / n as f64;
    for i in 0..n {
        let (t0, t1) = (theta_at(i), theta_at(i + 1));
        let (in0, in1) = (inside(t0), inside(t1));
        if in0 {
            push(point(t0));
        }
        if in0 != in1 {
            // The fold leaves (or enters) the image between the two samples: that vertex of the valid region is an
            // extreme of the outline, so it is found exactly rather than to a sample spacing.
            let (mut a, mut b) = if in0 { (t0, t1) } else { (t1, t0) };
            for _ in 0..FOLD_CROSSING_BISECTIONS {
                let mid = 0.5 * (a + b);
                if inside(mid) {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            push(point(a));
        }
    }
}

/// An axis-aligned rectangle `[x0, x1] x [y0, y1]` (in pixels, or in normalised coordinates inside this crate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelRect {
    /// Left side.
    pub x0: f64,
    /// Top side.
    pub y0: f64,
    /// Right side.
    pub x1: f64,
    /// Bottom side.
    pub y1: f64,
}

impl PixelRect {
    /// Whether the rectangle has positive width and height.
    pub fn is_empty(&self) -> bool {
        !(self.x1 > self.x0 && self.y1 > self.y0)
    }

    /// The intersection with another rectangle (possibly empty).
    pub fn intersect(&self, o: &PixelRect) -> PixelRect {
        PixelRect {
            x0: self.x0.max(o.x0),
            y0: self.y0.max(o.y0),
            x1: self.x1.min(o.x1),
            y1: self.y1.min(o.y1),
        }
    }

    /// The whole pixel columns and rows inside the rectangle as OpenCV's `Rect` `(x, y, width, height)`: the first
    /// column is `ceil(x0)`, the last `floor(x1)` (and so for rows; a side within [`PIXEL_ROI_ROUNDING_PX`] of a
    /// pixel centre counts that pixel in); `None` when no pixel centre is inside.
    pub fn pixel_roi(&self) -> Option<(u32, u32, u32, u32)> {
        let e = PIXEL_ROI_ROUNDING_PX;
        let (c0, c1, r0, r1) = (
            (self.x0 - e).ceil(),
            (self.x1 + e).floor(),
            (self.y0 - e).ceil(),
            (self.y1 + e).floor(),
        );
        if !(c0 >= 0.0 && r0 >= 0.0 && c1 >= c0 && r1 >= r0 && c1 < f64::from(u32::MAX)) {
            return None;
        }
        // Non-negative, ordered and below u32::MAX (checked above): the casts are exact.
        Some((
            c0 as u32,
            r0 as u32,
            (c1 - c0) as u32 + 1,
            (r1 - r0) as u32 + 1,
        ))
    }
}

/// The extents of the new image's box around the principal point: `(left, right, top, bottom)` =
/// `(c_x, W'-1-c_x, c_y, H'-1-c_y)`.
pub(crate) type BoxExtents = [f64; 4];

/// The side (0 left, 1 right, 2 top, 3 bottom) through which the ray from the principal point along `b` leaves the
/// new image's box.
fn exit_side(b: &Vector2<f64>, e: &BoxExtents) -> usize {
    let (sx, rx) = if b.x < 0.0 {
        (0, -b.x / e[0])
    } else {
        (1, b.x / e[1])
    };
    let (sy, ry) = if b.y < 0.0 {
        (2, -b.y / e[2])
    } else {
        (3, b.y / e[3])
    };
    if rx >= ry { sx } else { sy }
}

/// The inner and outer rectangles (normalised coordinates) of an outline, with the fold samples assigned by
/// [`exit_side`] for the new image's box `extents` (see the module documentation). Fails when the outline is empty.
pub(crate) fn rectangles(
    samples: &[OutlineSample],
    extents: &BoxExtents,
    side: &'static str,
) -> Result<(PixelRect, PixelRect)> {
    if samples.is_empty() {
        return Err(CameraError::DegenerateRig(format!(
            "no pixel of the {side} image's border or distortion fold undistorts in front of the rectified camera"
        )));
    }
    let mut inner = PixelRect {
        x0: f64::NEG_INFINITY,
        y0: f64::NEG_INFINITY,
        x1: f64::INFINITY,
        y1: f64::INFINITY,
    };
    let mut outer = PixelRect {
        x0: f64::INFINITY,
        y0: f64::INFINITY,
        x1: f64::NEG_INFINITY,
        y1: f64::NEG_INFINITY,
    };
    for s in samples {
        let b = &s.b;
        outer.x0 = outer.x0.min(b.x);
        outer.y0 = outer.y0.min(b.y);
        outer.x1 = outer.x1.max(b.x);
        outer.y1 = outer.y1.max(b.y);
        let side = match s.edge {
            Edge::Left => 0,
            Edge::Right => 1,
            Edge::Top => 2,
            Edge::Bottom => 3,
            Edge::Fold => exit_side(b, extents),
        };
        match side {
            0 => inner.x0 = inner.x0.max(b.x),
            1 => inner.x1 = inner.x1.min(b.x),
            2 => inner.y0 = inner.y0.max(b.y),
            _ => inner.y1 = inner.y1.min(b.y),
        }
    }
    Ok((inner, outer))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distortion::Distortion;

    fn folded() -> CameraModel {
        // k1 = -0.3 alone folds at r_d = 0.7027, 351 px from the centre at f = 500: the corners (400 px) are beyond.
        CameraModel::new(
            640,
            480,
            500.0,
            500.0,
            320.0,
            240.0,
            0.0,
            Distortion {
                k1: -0.3,
                ..Distortion::NONE
            },
        )
        .unwrap()
    }

    #[test]
    fn fold_replaces_the_corners_of_the_outline() {
        let c = folded();
        let s = outline(&c, &Rotation3::identity());
        let fold: Vec<_> = s.iter().filter(|s| s.edge == Edge::Fold).collect();
        let border = s.len() - fold.len();
        // fold samples lie on r = r_f, inside the image near its four corners only
        let r_f = c.radial_limit_sq().sqrt();
        assert!(!fold.is_empty());
        for f in &fold {
            assert!((f.b.norm() - r_f).abs() < 1e-12);
            assert!(f.b.x.abs() > 0.4 && f.b.y.abs() > 0.2, "{:?}", f.b);
        }
        // the border near the corners is left out: fewer samples than the full border
        let full = 2 * (639 * 4 + 1) + 2 * (479 * 4 + 1);
        assert!(border < full && border > full / 2, "{border} of {full}");
        let ext = [320.0, 319.0, 240.0, 239.0];
        let (inner, outer) = rectangles(&s, &ext, "left").unwrap();
        assert!(!inner.is_empty());
        // the outer box reaches the fold radius along the diagonals, not the (missing) corners
        assert!(outer.x1.hypot(outer.y1) > r_f);
        assert!(outer.x1 < r_f && outer.y1 < r_f);
        // no sample strictly inside the inner rectangle
        for q in &s {
            let b = q.b;
            assert!(
                !(b.x > inner.x0 + 1e-12
                    && b.x < inner.x1 - 1e-12
                    && b.y > inner.y0 + 1e-12
                    && b.y < inner.y1 - 1e-12),
                "{b:?} inside {inner:?}"
            );
        }
    }

    #[test]
    fn no_fold_without_distortion() {
        let c = CameraModel::pinhole(64, 48, 50.0, 50.0, 31.5, 23.5).unwrap();
        let s = outline(&c, &Rotation3::identity());
        assert!(s.iter().all(|s| s.edge != Edge::Fold));
        let (inner, outer) = rectangles(&s, &[31.5, 31.5, 23.5, 23.5], "left").unwrap();
        assert_eq!(inner, outer);
        assert!((inner.x0 + 31.5 / 50.0).abs() < 1e-15 && (inner.y1 - 23.5 / 50.0).abs() < 1e-15);
        assert!(rectangles(&[], &[1.0; 4], "left").is_err());
    }

    #[test]
    fn pixel_roi_counts_whole_pixels() {
        let r = PixelRect {
            x0: 2.3,
            y0: 0.0,
            x1: 10.0,
            y1: 4.9,
        };
        assert_eq!(r.pixel_roi(), Some((3, 0, 8, 5)));
        let e = PixelRect {
            x0: 2.3,
            y0: 0.0,
            x1: 2.7,
            y1: 4.9,
        };
        assert_eq!(e.pixel_roi(), None);
        let rounded = PixelRect {
            x0: 3e-14,
            y0: -2e-13,
            x1: 639.0 - 1e-13,
            y1: 479.0,
        };
        assert_eq!(rounded.pixel_roi(), Some((0, 0, 640, 480)));
    }
}
