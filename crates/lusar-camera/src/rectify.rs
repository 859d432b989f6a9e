//! Stereo rectification by Bouguet's method, scaled as OpenCV's `stereoRectify` (with `CALIB_ZERO_DISPARITY`).
//!
//! # Rotations
//! With `R = R(ω)` and `T` from [`StereoRig::right_from_left`] (`x_r = R x_l + T`), each camera is first turned half
//! way towards the other, `r_r = R(-ω/2)`, so that both share an orientation and the baseline becomes `t = r_r T`.
//! A second rotation `w_R` turns `t` onto the x axis: about the axis `t × e_x` (with `e_x = (sign t_x, 0, 0)`) by the
//! angle `acos(|t_x| / |t|)`. Then (Bouguet's toolbox `rectify_stereo_pair.m`; OpenCV `cvStereoRectify`)
//!
//! ```text
//! R1 = rectified_from_left  = w_R · r_rᵀ
//! R2 = rectified_from_right = w_R · r_r
//! T' = R2 T = (T'x, 0, 0)
//! ```
//!
//! so that `R2 x_r = R1 x_l + T'`: in the rectified frames the cameras differ by a pure x translation, and
//! corresponding points lie on the same image row.
//!
//! # New camera matrix
//! Both rectified images share `K' = [[f, 0, c_x], [0, f, c_y], [0, 0, 1]]` (square pixels, no skew, equal principal
//! points: OpenCV's `CALIB_ZERO_DISPARITY`) and the left image's size `W' x H'`; a rectified pixel is `f b + c` for
//! the rectified normalised point `b = (X/Z, Y/Z)` of its ray. As in OpenCV:
//!
//! 1. **Principal point.** With `f_c` the mean of the two cameras' `fy`, each camera's four image corners are
//!    undistorted and rotated into the rectified frame, giving `b_1..b_4`; that camera's centre is
//!    `((W'-1)/2, (H'-1)/2) - f_c · mean(b_i)`, and `c` is the mean of the two centres. A corner beyond the
//!    distortion fold (see [`crate::valid_region`]) has no undistorted point; it is replaced by the last point of the
//!    segment from the principal point to it that undistorts (found by bisection), so the centre still follows the
//!    image's valid extent.
//! 2. **Valid region.** The outline of each camera's *valid* source pixels (image border samples that undistort, and
//!    the fold curve where it crosses the image; [`crate::valid_region`]) gives, in the rectified normalised plane, an
//!    inner rectangle (every point inside has a valid source pixel) and an outer one (the bounding box: every valid
//!    source pixel is inside). Pixels beyond the fold are thus left out of both, never an error.
//! 3. **Focal length.** With the box extents `e = (c_x, W'-1-c_x, c_y, H'-1-c_y)` around `c`,
//!
//!    ```text
//!    f₀ = max over both cameras of max(e_l / -inner.x0, e_r / inner.x1, e_t / -inner.y0, e_b / inner.y1)
//!    f₁ = min over both cameras of min(e_l / -outer.x0, e_r / outer.x1, e_t / -outer.y0, e_b / outer.y1)
//!    f  = (1 - α) f₀ + α f₁
//!    ```
//!
//!    `α` = [`RectifyScaling::alpha`] is OpenCV's `alpha` (OpenCV scales `f_c` by `s = (1 - α) s₀ + α s₁`, the same
//!    number): at `α = 0` the new image just fits inside both inner rectangles, so every rectified pixel of both images
//!    has a valid source and some source pixels are cropped; at `α = 1` both outer rectangles just fit inside it, so
//!    no valid source pixel is lost and some rectified pixels have none. OpenCV's `α = -1` (its own focal-length
//!    heuristic) is not offered.
//!
//! The *valid region* of a rectified image ([`Rectification::valid_region`], OpenCV's `validPixROI`) is the inner
//! rectangle in rectified pixels, `c + f · inner`, clipped to the image: the whole image at `α = 0`.
//!
//! # Projection matrices and reprojection
//! ```text
//! P1 = K' [I | 0]        P2 = K' [I | (T'x, 0, 0)ᵀ]
//!
//!     | 1  0   0      -c_x |        Q (u, v, d, 1)ᵀ = (X, Y, Z, W)ᵀ, point = (X, Y, Z) / W in the rectified
//! Q = | 0  1   0      -c_y |        left frame, for disparity d = u_left - u_right.
//!     | 0  0   0       f   |
//!     | 0  0  -1/T'x   0   |
//! ```
//!
//! # Points and maps beyond the fold
//! Rectifying the whole image never fails on a fold; rectifying one given pixel ([`Rectification::rectify_pixels`])
//! that lies beyond it is the typed error [`CameraError::UndistortNotConverged`], as asking to undistort it is. In the
//! rectification maps ([`Rectification::map`]) a rectified pixel whose ray lies beyond the fold has no source (`NaN`,
//! [`PixelMap::get`] gives `None`), and one whose source lies outside the source image is told apart by
//! [`PixelMap::get_inside`].
//!
//! Only horizontal rigs (`|t_x| >= |t_y|`) are handled; a vertical rig gives [`CameraError::DegenerateRig`], as does a
//! rig whose rectified images have no valid pixel around the principal point (when `α < 1` needs one).

use lusar_geometry::rotation::{rotation_from_vector, vector_from_rotation};
use nalgebra::{Matrix3, Matrix3x4, Matrix4, Point2, Point3, Rotation3, Vector2, Vector3, Vector4};

use crate::error::{CameraError, Result};
use crate::intrinsics::CameraModel;
use crate::stereo::{Side, StereoRig};
use crate::undistort::PixelMap;
use crate::valid_region::{BoxExtents, PixelRect, outline, rectangles};

/// Bisection steps along the segment from the principal point to an image corner beyond the distortion fold: 2⁻⁴⁰
/// of a diagonal of a few hundred pixels is below 1e-9 px.
const CORNER_BISECTIONS: usize = 40;

/// How the new camera matrix of the rectified images is scaled; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RectifyScaling {
    /// OpenCV's `alpha = 0`: every rectified pixel of both images has a valid source pixel.
    ValidOnly,
    /// OpenCV's `alpha = 1`: every valid source pixel of both images appears in the rectified images.
    AllSource,
    /// OpenCV's `alpha` in `[0, 1]`: the focal length interpolated linearly between the two.
    Alpha(f64),
}

impl RectifyScaling {
    /// OpenCV's `alpha` of this choice (0, 1, or the given value).
    pub fn alpha(self) -> f64 {
        match self {
            RectifyScaling::ValidOnly => 0.0,
            RectifyScaling::AllSource => 1.0,
            RectifyScaling::Alpha(a) => a,
        }
    }
}

/// The result of rectifying a stereo rig.
#[derive(Debug, Clone, PartialEq)]
pub struct Rectification {
    /// The original left camera.
    pub left: CameraModel,
    /// The original right camera.
    pub right: CameraModel,
    /// `R1`: left-camera to rectified-left coordinates.
    pub rectified_from_left: Rotation3<f64>,
    /// `R2`: right-camera to rectified-right coordinates.
    pub rectified_from_right: Rotation3<f64>,
    /// The common camera matrix `K'` of both rectified images.
    pub new_k: Matrix3<f64>,
    /// `P1 = K' [I | 0]`.
    pub p1: Matrix3x4<f64>,
    /// `P2 = K' [I | (T'x, 0, 0)]`.
    pub p2: Matrix3x4<f64>,
    /// The disparity-to-depth matrix `Q`.
    pub q: Matrix4<f64>,
    /// The rectified baseline `T'x` (negative when the right camera is to the right, as usual).
    pub rectified_tx: f64,
    /// Width of the rectified images.
    pub width: u32,
    /// Height of the rectified images.
    pub height: u32,
}

/// The rectified normalised point of a pixel, when it undistorts and its ray is in front of the rectified camera.
fn rectified_point(
    camera: &CameraModel,
    rectified_from_camera: &Rotation3<f64>,
    pixel: &Point2<f64>,
) -> Option<Vector2<f64>> {
    let ray = rectified_from_camera * camera.undistort_ray(pixel).ok()?;
    (ray.z > 0.0).then(|| Vector2::new(ray.x / ray.z, ray.y / ray.z))
}

/// The rectified normalised point of an image corner, or, beyond the fold, of the last point on the segment from the
/// principal point to it that undistorts (see the module documentation, step 1).
fn corner_point(
    camera: &CameraModel,
    rectified_from_camera: &Rotation3<f64>,
    corner: Point2<f64>,
    side: Side,
) -> Result<Vector2<f64>> {
    if let Some(b) = rectified_point(camera, rectified_from_camera, &corner) {
        return Ok(b);
    }
    let centre = Point2::new(camera.cx(), camera.cy());
    let at = |lambda: f64| centre + (corner - centre) * lambda;
    let mut best = rectified_point(camera, rectified_from_camera, &centre).ok_or_else(|| {
        CameraError::DegenerateRig(format!(
            "the {} camera's principal ray is not in front of its rectified camera",
            side.name()
        ))
    })?;
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..CORNER_BISECTIONS {
        let mid = 0.5 * (lo + hi);
        match rectified_point(camera, rectified_from_camera, &at(mid)) {
            Some(b) => {
                best = b;
                lo = mid;
            }
            None => hi = mid,
        }
    }
    Ok(best)
}

/// The focal lengths `f₀` (inner rectangle fits) and `f₁` (outer rectangle fits) of one camera (module docs, step
/// 3); `f₀` is `None` when the inner rectangle does not contain the principal point.
fn focal_bounds(inner: &PixelRect, outer: &PixelRect, e: &BoxExtents) -> (Option<f64>, f64) {
    let inner_sides = [-inner.x0, inner.x1, -inner.y0, inner.y1];
    let f0 = if inner_sides.iter().all(|d| *d > 0.0) {
        Some(
            e.iter()
                .zip(inner_sides)
                .map(|(e, d)| e / d)
                .fold(0.0, f64::max),
        )
    } else {
        None
    };
    // a side the outline does not reach (the whole outline on the other side of the axis) does not bound f₁
    let f1 = e
        .iter()
        .zip([-outer.x0, outer.x1, -outer.y0, outer.y1])
        .filter(|(_, d)| *d > 0.0)
        .map(|(e, d)| e / d)
        .fold(f64::INFINITY, f64::min);
    (f0, f1)
}

/// The extents `(c_x, W'-1-c_x, c_y, H'-1-c_y)` of a `width x height` image around the principal point `c`.
fn box_extents(c: &Vector2<f64>, width: u32, height: u32) -> BoxExtents {
    let (w, h) = (f64::from(width - 1), f64::from(height - 1));
    [c.x, w - c.x, c.y, h - c.y]
}

impl StereoRig {
    /// Rectifies the rig by Bouguet's method, scaled as OpenCV's `stereoRectify`; see the module documentation.
    ///
    /// Pixels beyond either camera's distortion fold are left out of the rectified images, never an error. Fails with
    /// [`CameraError::InvalidParameter`] for an `alpha` outside `[0, 1]`, and with [`CameraError::DegenerateRig`] for
    /// a vertical rig, or when no valid pixel surrounds the rectified principal point and `alpha < 1` needs one.
    pub fn rectify(&self, scaling: RectifyScaling) -> Result<Rectification> {
        let alpha = scaling.alpha();
        if !(0.0..=1.0).contains(&alpha) {
            return Err(CameraError::InvalidParameter {
                name: "alpha",
                value: alpha,
                reason: "must be in [0, 1] (0: only valid pixels, 1: all source pixels)",
            });
        }
        let r = self.right_from_left.rotation.to_rotation_matrix();
        let t_lr = self.right_from_left.translation.vector;
        let om = vector_from_rotation(&r);
        let r_half = rotation_from_vector(&(-0.5 * om));
        let t = r_half * t_lr;
        if t.x.abs() < t.y.abs() {
            return Err(CameraError::DegenerateRig(format!(
                "vertical rig (|t_x| = {} < |t_y| = {}) is not supported by rectification",
                t.x.abs(),
                t.y.abs()
            )));
        }
        let e_x = Vector3::new(t.x.signum(), 0.0, 0.0);
        let axis = t.cross(&e_x);
        let axis_norm = axis.norm();
        let w_r = if axis_norm > 0.0 {
            let angle = (t.x.abs() / t.norm()).clamp(-1.0, 1.0).acos();
            rotation_from_vector(&(axis * (angle / axis_norm)))
        } else {
            Rotation3::identity()
        };
        let rectified_from_left = w_r * r_half.inverse();
        let rectified_from_right = w_r * r_half;
        let rectified_tx = (rectified_from_right * t_lr).x;

        let (width, height) = (self.left.width(), self.left.height());
        let (w, h) = (f64::from(width - 1), f64::from(height - 1));
        let sides = [
            (Side::Left, &self.left, &rectified_from_left),
            (Side::Right, &self.right, &rectified_from_right),
        ];
        // step 1: the principal point
        let f_c = 0.5 * (self.left.fy() + self.right.fy());
        let mut c = Vector2::zeros();
        for (side, camera, rotation) in sides {
            let mut mean = Vector2::zeros();
            for corner in [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)] {
                mean += corner_point(camera, rotation, Point2::new(corner.0, corner.1), side)?;
            }
            c += 0.5 * (Vector2::new(0.5 * w, 0.5 * h) - f_c * 0.25 * mean);
        }
        let extents = box_extents(&c, width, height);
        if extents.iter().any(|e| !(*e > 0.0)) {
            return Err(CameraError::DegenerateRig(format!(
                "the rectified principal point ({}, {}) is outside the {width}x{height} image",
                c.x, c.y
            )));
        }
        // steps 2 and 3: the valid regions and the focal length
        let (mut f0, mut f1) = (Some(0.0_f64), f64::INFINITY);
        for (side, camera, rotation) in sides {
            let (inner, outer) = rectangles(&outline(camera, rotation), &extents, side.name())?;
            let (f0_side, f1_side) = focal_bounds(&inner, &outer, &extents);
            f0 = f0.zip(f0_side).map(|(a, b)| a.max(b));
            f1 = f1.min(f1_side);
        }
        let f = match f0 {
            Some(f0) => (1.0 - alpha) * f0 + alpha * f1,
            None if alpha == 1.0 => f1,
            None => {
                return Err(CameraError::DegenerateRig(
                    "the rectified images have no valid pixels around their principal point (alpha = 1 keeps \
                     every source pixel instead)"
                        .into(),
                ));
            }
        };
        if !(f.is_finite() && f > 0.0) {
            return Err(CameraError::DegenerateRig(format!(
                "rectified focal length {f} is not usable"
            )));
        }
        let new_k = Matrix3::new(f, 0.0, c.x, 0.0, f, c.y, 0.0, 0.0, 1.0);
        let mut p1 = Matrix3x4::zeros();
        p1.fixed_view_mut::<3, 3>(0, 0).copy_from(&new_k);
        let mut p2 = p1;
        p2[(0, 3)] = f * rectified_tx;
        #[rustfmt::skip]
        let q = Matrix4::new(
            1.0, 0.0, 0.0, -c.x,
            0.0, 1.0, 0.0, -c.y,
            0.0, 0.0, 0.0, f,
            0.0, 0.0, -1.0 / rectified_tx, 0.0,
        );
        Ok(Rectification {
            left: self.left.clone(),
            right: self.right.clone(),
            rectified_from_left,
            rectified_from_right,
            new_k,
            p1,
            p2,
            q,
            rectified_tx,
            width,
            height,
        })
    }
}

impl Rectification {
    fn side(&self, side: Side) -> (&CameraModel, &Rotation3<f64>) {
        match side {
            Side::Left => (&self.left, &self.rectified_from_left),
            Side::Right => (&self.right, &self.rectified_from_right),
        }
    }

    /// The rectified pixels of distorted pixels of one camera (undistort, rotate, project with `K'`). A pixel beyond
    /// the distortion fold fails with [`CameraError::UndistortNotConverged`] (holding that pixel).
    pub fn rectify_pixels(&self, side: Side, pixels: &[Point2<f64>]) -> Result<Vec<Point2<f64>>> {
        let (camera, rotation) = self.side(side);
        camera.undistort_rectify_pixels(pixels, rotation, &self.new_k)
    }

    /// The rectification map of one camera: for each rectified pixel, the source pixel in that camera's original
    /// (distorted) image (OpenCV's `initUndistortRectifyMap(K, D, R_i, P_i)`); see the module documentation for the
    /// pixels without a source.
    pub fn map(&self, side: Side) -> Result<PixelMap> {
        let (camera, rotation) = self.side(side);
        camera.undistort_rectify_map(rotation, &self.new_k, self.width, self.height)
    }

    /// The valid region of one rectified image (OpenCV's `validPixROI1`/`validPixROI2` before rounding to whole
    /// pixels): the inner rectangle of that camera's valid source pixels in rectified pixels, clipped to the image
    /// `[0, width-1] x [0, height-1]`; see the module documentation. [`PixelRect::pixel_roi`] gives its whole pixels.
    pub fn valid_region(&self, side: Side) -> Result<PixelRect> {
        let (camera, rotation) = self.side(side);
        let (f, c) = (
            self.new_k[(0, 0)],
            Vector2::new(self.new_k[(0, 2)], self.new_k[(1, 2)]),
        );
        let extents = box_extents(&c, self.width, self.height);
        let (inner, _) = rectangles(&outline(camera, rotation), &extents, side.name())?;
        let image = PixelRect {
            x0: 0.0,
            y0: 0.0,
            x1: f64::from(self.width - 1),
            y1: f64::from(self.height - 1),
        };
        Ok(PixelRect {
            x0: c.x + f * inner.x0,
            y0: c.y + f * inner.y0,
            x1: c.x + f * inner.x1,
            y1: c.y + f * inner.y1,
        }
        .intersect(&image))
    }

    /// The point (rectified-left frame) of a rectified left pixel `(u, v)` with disparity `d = u_left - u_right`,
    /// through `Q`; `None` for zero disparity (a point at infinity).
    pub fn reproject(&self, u: f64, v: f64, disparity: f64) -> Option<Point3<f64>> {
        let h = self.q * Vector4::new(u, v, disparity, 1.0);
        if h.w == 0.0 || !h.w.is_finite() {
            return None;
        }
        Some(Point3::new(h.x / h.w, h.y / h.w, h.z / h.w))
    }
}
