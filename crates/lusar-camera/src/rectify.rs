//! Stereo rectification by Bouguet's method (as OpenCV's `stereoRectify`).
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
//! Both rectified images share `K' = [[f, 0, c_x], [0, f, c_y], [0, 0, 1]]` (square pixels, no skew, OpenCV's
//! `CALIB_ZERO_DISPARITY`: equal principal points) and the left image's size. The border of each original image is
//! sampled every 1/`BORDER_SAMPLES_PER_PIXEL` (1/4) px, undistorted and rotated into the rectified frame; this gives, per
//! camera, an inner rectangle (every point inside comes from the image: OpenCV's `inner` rectangle of
//! `icvGetRectangles`) and an outer one (the bounding box). [`RectifyScaling`] chooses between OpenCV's `alpha = 0`
//! (the intersection of the inner rectangles fills the new image: every rectified pixel of both images has a source;
//! some source pixels are cropped) and `alpha = 1` (the union of the outer rectangles fits: no source pixel is lost;
//! some rectified pixels have none). OpenCV's `alpha = -1` (its own focal-length heuristic) is not offered.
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
//! Only horizontal rigs (`|t_x| >= |t_y|`) are handled; a vertical rig gives [`CameraError::DegenerateRig`].

use lusar_geometry::rotation::{rotation_from_vector, vector_from_rotation};
use nalgebra::{Matrix3, Matrix3x4, Matrix4, Point2, Point3, Rotation3, Vector3, Vector4};

use crate::error::{CameraError, Result};
use crate::intrinsics::CameraModel;
use crate::stereo::{Side, StereoRig};
use crate::undistort::PixelMap;

/// Border samples per pixel of edge length when the valid rectangles are found. The border of a strongly distorted
/// image, undistorted, curves by about 1e-3 px⁻¹ (in new pixels per pixel²); at 1/4 px spacing the extremum of a
/// sampled edge is then within ~1e-5 px of the true one.
pub(crate) const BORDER_SAMPLES_PER_PIXEL: u32 = 4;

/// How the new camera matrix of the rectified images is scaled; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RectifyScaling {
    /// OpenCV's `alpha = 0`: every rectified pixel of both images has a source pixel.
    ValidOnly,
    /// OpenCV's `alpha = 1`: every source pixel of both images appears in the rectified images.
    AllSource,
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

/// An axis-aligned rectangle in rectified normalised coordinates.
#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

/// The inner and outer rectangles of a camera's image in the rectified normalised plane (see the module docs).
fn image_rectangles(
    camera: &CameraModel,
    rectified_from_camera: &Rotation3<f64>,
) -> Result<(Rect, Rect)> {
    let (w, h) = (
        f64::from(camera.width() - 1),
        f64::from(camera.height() - 1),
    );
    let mut inner = Rect {
        x0: f64::NEG_INFINITY,
        y0: f64::NEG_INFINITY,
        x1: f64::INFINITY,
        y1: f64::INFINITY,
    };
    let mut outer = Rect {
        x0: f64::INFINITY,
        y0: f64::INFINITY,
        x1: f64::NEG_INFINITY,
        y1: f64::NEG_INFINITY,
    };
    let rectified = |u: f64, v: f64| -> Result<Point2<f64>> {
        let ray = rectified_from_camera * camera.undistort_ray(&Point2::new(u, v))?;
        if ray.z <= 0.0 {
            return Err(CameraError::BehindCamera {
                x: ray.x,
                y: ray.y,
                z: ray.z,
            });
        }
        Ok(Point2::new(ray.x / ray.z, ray.y / ray.z))
    };
    let mut grow = |p: &Point2<f64>| {
        outer.x0 = outer.x0.min(p.x);
        outer.y0 = outer.y0.min(p.y);
        outer.x1 = outer.x1.max(p.x);
        outer.y1 = outer.y1.max(p.y);
    };
    let nu = camera.width().saturating_sub(1).max(1) * BORDER_SAMPLES_PER_PIXEL;
    for i in 0..=nu {
        let u = w * f64::from(i) / f64::from(nu);
        let top = rectified(u, 0.0)?;
        let bottom = rectified(u, h)?;
        inner.y0 = inner.y0.max(top.y);
        inner.y1 = inner.y1.min(bottom.y);
        grow(&top);
        grow(&bottom);
    }
    let nv = camera.height().saturating_sub(1).max(1) * BORDER_SAMPLES_PER_PIXEL;
    for i in 0..=nv {
        let v = h * f64::from(i) / f64::from(nv);
        let left = rectified(0.0, v)?;
        let right = rectified(w, v)?;
        inner.x0 = inner.x0.max(left.x);
        inner.x1 = inner.x1.min(right.x);
        grow(&left);
        grow(&right);
    }
    Ok((inner, outer))
}

impl StereoRig {
    /// Rectifies the rig by Bouguet's method; see the module documentation.
    ///
    /// Fails with the undistortion error if a border pixel of either image cannot be undistorted (the distortion is
    /// not invertible there), and with [`CameraError::DegenerateRig`] for a vertical rig or when the two rectified
    /// images share no valid region.
    pub fn rectify(&self, scaling: RectifyScaling) -> Result<Rectification> {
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

        let (inner_l, outer_l) = image_rectangles(&self.left, &rectified_from_left)?;
        let (inner_r, outer_r) = image_rectangles(&self.right, &rectified_from_right)?;
        let (width, height) = (self.left.width(), self.left.height());
        let (span_u, span_v) = (
            f64::from(width - 1).max(1.0),
            f64::from(height - 1).max(1.0),
        );
        let (rect, f) = match scaling {
            RectifyScaling::ValidOnly => {
                let r = Rect {
                    x0: inner_l.x0.max(inner_r.x0),
                    y0: inner_l.y0.max(inner_r.y0),
                    x1: inner_l.x1.min(inner_r.x1),
                    y1: inner_l.y1.min(inner_r.y1),
                };
                if !(r.x1 > r.x0 && r.y1 > r.y0) {
                    return Err(CameraError::DegenerateRig(
                        "the two rectified images have no common valid region".into(),
                    ));
                }
                (r, (span_u / (r.x1 - r.x0)).max(span_v / (r.y1 - r.y0)))
            }
            RectifyScaling::AllSource => {
                let r = Rect {
                    x0: outer_l.x0.min(outer_r.x0),
                    y0: outer_l.y0.min(outer_r.y0),
                    x1: outer_l.x1.max(outer_r.x1),
                    y1: outer_l.y1.max(outer_r.y1),
                };
                (r, (span_u / (r.x1 - r.x0)).min(span_v / (r.y1 - r.y0)))
            }
        };
        if !(f.is_finite() && f > 0.0) {
            return Err(CameraError::DegenerateRig(format!(
                "rectified focal length {f} is not usable"
            )));
        }
        let cx = 0.5 * span_u - f * 0.5 * (rect.x0 + rect.x1);
        let cy = 0.5 * span_v - f * 0.5 * (rect.y0 + rect.y1);
        let new_k = Matrix3::new(f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0);
        let mut p1 = Matrix3x4::zeros();
        p1.fixed_view_mut::<3, 3>(0, 0).copy_from(&new_k);
        let mut p2 = p1;
        p2[(0, 3)] = f * rectified_tx;
        #[rustfmt::skip]
        let q = Matrix4::new(
            1.0, 0.0, 0.0, -cx,
            0.0, 1.0, 0.0, -cy,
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

    /// The rectified pixels of distorted pixels of one camera (undistort, rotate, project with `K'`).
    pub fn rectify_pixels(&self, side: Side, pixels: &[Point2<f64>]) -> Result<Vec<Point2<f64>>> {
        let (camera, rotation) = self.side(side);
        camera.undistort_rectify_pixels(pixels, rotation, &self.new_k)
    }

    /// The rectification map of one camera: for each rectified pixel, the source pixel in that camera's original
    /// (distorted) image (OpenCV's `initUndistortRectifyMap(K, D, R_i, P_i)`).
    pub fn map(&self, side: Side) -> Result<PixelMap> {
        let (camera, rotation) = self.side(side);
        camera.undistort_rectify_map(rotation, &self.new_k, self.width, self.height)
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
