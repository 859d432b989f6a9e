//! Undistortion: from a distorted pixel back to undistorted normalised coordinates, and undistortion maps.
//!
//! # Method
//! A pixel gives the distorted normalised point `t = A⁻¹ (pixel - c)` (see [`crate::intrinsics`]); undistortion
//! solves `distort(x) = t` for `x` by Newton's method on the 2x2 Jacobian `J = ∂distort/∂x`:
//!
//! - **start:** one fixed-point step `x₀ = t / radial(|t|²)`. For a monotonic radial mapping this starts on the same
//!   side of the solution as `t` but closer to it; Newton then converges monotonically for barrel (concave) or
//!   pincushion (convex) radial mappings.
//! - **step control:** the Newton step `δ = -J⁻¹ (distort(x) - t)` is halved until the re-distortion residual decreases
//!   and the new point stays where the mapping is locally invertible (`det J > 0` and `r² <` the radial fold
//!   [`CameraModel::radial_limit_sq`]).
//! - **stop:** when the residual, measured in pixels as `|A (distort(x) - t)|`, is at most [`UNDISTORT_TOLERANCE_PX`].
//!
//! Where no such point exists (the pixel lies beyond the image of the fold radius, so the distortion is not invertible
//! there) or it is not reached within `UNDISTORT_MAX_ITERATIONS` (50), the result is
//! [`CameraError::UndistortNotConverged`] with the best residual: never a silently wrong point.
//!
//! # Maps
//! [`CameraModel::undistort_rectify_map`] is the analogue of OpenCV's `initUndistortRectifyMap`: for each pixel
//! `(u, v)` of a new pinhole image with camera matrix `K'` and rotation `R = new_from_camera`, the source pixel in this
//! camera's distorted image is `project(Rᵀ K'⁻¹ [u, v, 1]ᵀ)`. It needs no iteration. Entries whose ray cannot be
//! projected (behind the camera, or beyond the fold) are `NaN` and [`PixelMap::get`] returns `None` for them. Entries
//! outside the source image are kept, as OpenCV keeps them (a remap's border rule may still use them);
//! [`PixelMap::get_inside`] leaves them out.

use nalgebra::{Matrix2, Matrix3, Point2, Point3, Rotation3, Vector2, Vector3};

use crate::error::{CameraError, Result};
use crate::intrinsics::CameraModel;

/// Re-distortion residual (pixels) at which undistortion stops iterating; one final Newton step (kept only if it does
/// not increase the residual) then takes the result to the rounding level of pixel coordinates, ~1e-13 px.
pub const UNDISTORT_TOLERANCE_PX: f64 = 1e-10;

/// Newton iterations before undistortion gives up. Inside the invertible region 3-6 suffice even for k1 = -0.3 at the
/// image corners; the margin covers starts far from the solution near the fold.
pub(crate) const UNDISTORT_MAX_ITERATIONS: usize = 50;

/// Step halvings per Newton iteration before the step is declared unusable (2⁻⁶⁰ of a step is below the rounding of
/// the iterate).
const UNDISTORT_MAX_HALVINGS: usize = 60;

/// A per-pixel map to source pixels (row-major, `width x height` entries `[u, v]` as `f32`), like the `map1`/`map2`
/// pair of OpenCV's `initUndistortRectifyMap` in one array. `NaN` marks pixels with no source.
#[derive(Debug, Clone, PartialEq)]
pub struct PixelMap {
    /// Width of the mapped (output) image.
    pub width: u32,
    /// Height of the mapped (output) image.
    pub height: u32,
    /// `data[v * width + u]` is the source pixel of output pixel `(u, v)`, or `[NaN, NaN]`.
    pub data: Vec<[f32; 2]>,
}

impl PixelMap {
    /// The source pixel of output pixel `(u, v)`, or `None` outside the map or where there is no source.
    pub fn get(&self, u: u32, v: u32) -> Option<[f32; 2]> {
        if u >= self.width || v >= self.height {
            return None;
        }
        let e = *self
            .data
            .get(v as usize * self.width as usize + u as usize)?;
        if e[0].is_nan() || e[1].is_nan() {
            None
        } else {
            Some(e)
        }
    }

    /// The source pixel of output pixel `(u, v)` when it lies inside a `source_width x source_height` source image
    /// (pixel centres `[0, width-1] x [0, height-1]`, so bilinear interpolation has all four neighbours); `None`
    /// where [`PixelMap::get`] gives none or the source is outside.
    pub fn get_inside(
        &self,
        u: u32,
        v: u32,
        source_width: u32,
        source_height: u32,
    ) -> Option<[f32; 2]> {
        let e = self.get(u, v)?;
        let inside = |x: f32, n: u32| x >= 0.0 && f64::from(x) <= f64::from(n) - 1.0;
        (inside(e[0], source_width) && inside(e[1], source_height)).then_some(e)
    }
}

/// Checks that a matrix is a finite, invertible pinhole camera matrix and returns its inverse.
fn checked_inverse(what: &'static str, k: &Matrix3<f64>) -> Result<Matrix3<f64>> {
    if k.iter().any(|x| !x.is_finite()) {
        return Err(CameraError::InvalidMatrix {
            what,
            reason: "non-finite element".into(),
        });
    }
    k.try_inverse()
        .filter(|inv| inv.iter().all(|x| x.is_finite()))
        .ok_or_else(|| CameraError::InvalidMatrix {
            what,
            reason: "singular".into(),
        })
}

impl CameraModel {
    /// Whether a normalised point lies where the distortion is locally invertible.
    #[inline]
    fn invertible_at(&self, x: &Vector2<f64>, j: &Matrix2<f64>) -> bool {
        x.norm_squared() < self.radial_limit_sq() && j.determinant() > 0.0
    }

    /// One more full Newton step from a converged iterate, kept if it does not increase the residual: quadratic
    /// convergence takes a residual just under the tolerance down to the rounding level (~1e-13 px) for the price of
    /// one distortion evaluation.
    fn polish(
        &self,
        x: Vector2<f64>,
        d: Vector2<f64>,
        j: &Matrix2<f64>,
        res: f64,
        t: &Vector2<f64>,
    ) -> Vector2<f64> {
        let Some(j_inv) = j.try_inverse() else {
            return x;
        };
        let candidate = x - j_inv * (d - t);
        let (dc, jc) = self.distortion().distort_with_point_jacobian(&candidate);
        let rc = (self.pixel_scale() * (dc - t)).norm();
        if rc <= res && self.invertible_at(&candidate, &jc) {
            candidate
        } else {
            x
        }
    }

    /// The undistorted normalised coordinates `(X/Z, Y/Z)` of a distorted pixel (see the module documentation).
    pub fn undistort(&self, pixel: &Point2<f64>) -> Result<Point2<f64>> {
        if !(pixel.x.is_finite() && pixel.y.is_finite()) {
            return Err(CameraError::NonFiniteInput {
                what: "pixel to undistort",
            });
        }
        let t = self.distorted_from_pixel(pixel);
        let dist = *self.distortion();
        if dist.is_none() {
            return Ok(Point2::from(t));
        }
        let a = self.pixel_scale();
        let radial0 = dist.radial(t.norm_squared());
        let mut x = if radial0 > 0.0 { t / radial0 } else { t };
        let (mut d, mut j) = dist.distort_with_point_jacobian(&x);
        if !self.invertible_at(&x, &j) {
            // The fixed-point start left the invertible region: start from t itself, or fail if that is outside too.
            x = t;
            (d, j) = dist.distort_with_point_jacobian(&x);
        }
        let mut res = (a * (d - t)).norm();
        let not_converged =
            |iterations: usize, residual_px: f64| CameraError::UndistortNotConverged {
                pixel: [pixel.x, pixel.y],
                iterations,
                residual_px,
            };
        if !self.invertible_at(&x, &j) {
            return Err(not_converged(0, res));
        }
        for iteration in 0..UNDISTORT_MAX_ITERATIONS {
            if res <= UNDISTORT_TOLERANCE_PX {
                return Ok(Point2::from(self.polish(x, d, &j, res, &t)));
            }
            let Some(j_inv) = j.try_inverse() else {
                return Err(not_converged(iteration, res));
            };
            let step = -(j_inv * (d - t));
            let mut lambda = 1.0;
            let mut accepted = false;
            for _ in 0..UNDISTORT_MAX_HALVINGS {
                let candidate = x + step * lambda;
                let (dc, jc) = dist.distort_with_point_jacobian(&candidate);
                let rc = (a * (dc - t)).norm();
                if rc < res && self.invertible_at(&candidate, &jc) {
                    (x, d, j, res) = (candidate, dc, jc, rc);
                    accepted = true;
                    break;
                }
                lambda *= 0.5;
            }
            if !accepted {
                return Err(not_converged(iteration + 1, res));
            }
        }
        if res <= UNDISTORT_TOLERANCE_PX {
            return Ok(Point2::from(self.polish(x, d, &j, res, &t)));
        }
        Err(not_converged(UNDISTORT_MAX_ITERATIONS, res))
    }

    /// The ray direction `(x, y, 1)` of a distorted pixel in the camera frame.
    pub fn undistort_ray(&self, pixel: &Point2<f64>) -> Result<Vector3<f64>> {
        let n = self.undistort(pixel)?;
        Ok(Vector3::new(n.x, n.y, 1.0))
    }

    /// Undistorts pixels into the pixels of a pinhole camera `new_k` (OpenCV's `undistortPoints` with `R = I` and
    /// `P = new_k`). Fails on the first pixel that cannot be undistorted (the error holds that pixel).
    pub fn undistort_pixels(
        &self,
        pixels: &[Point2<f64>],
        new_k: &Matrix3<f64>,
    ) -> Result<Vec<Point2<f64>>> {
        self.undistort_rectify_pixels(pixels, &Rotation3::identity(), new_k)
    }

    /// Undistorts pixels, rotates their rays by `new_from_camera` and projects them with the pinhole camera `new_k`
    /// (OpenCV's `undistortPoints(src, K, D, R, P)` with `P`'s left 3x3 block). Fails on the first pixel that cannot
    /// be undistorted, or whose rotated ray is not in front of the new camera.
    pub fn undistort_rectify_pixels(
        &self,
        pixels: &[Point2<f64>],
        new_from_camera: &Rotation3<f64>,
        new_k: &Matrix3<f64>,
    ) -> Result<Vec<Point2<f64>>> {
        if new_k.iter().any(|x| !x.is_finite()) {
            return Err(CameraError::InvalidMatrix {
                what: "new camera matrix",
                reason: "non-finite element".into(),
            });
        }
        pixels
            .iter()
            .map(|px| {
                let ray = new_from_camera * self.undistort_ray(px)?;
                if ray.z <= 0.0 {
                    return Err(CameraError::BehindCamera {
                        x: ray.x,
                        y: ray.y,
                        z: ray.z,
                    });
                }
                let h = new_k * (ray / ray.z);
                Ok(Point2::new(h.x / h.z, h.y / h.z))
            })
            .collect()
    }

    /// The undistortion map for a new pinhole image of size `width x height` with camera matrix `new_k` (OpenCV's
    /// `initUndistortRectifyMap` with `R = I`); see the module documentation.
    pub fn undistort_image_map(
        &self,
        new_k: &Matrix3<f64>,
        width: u32,
        height: u32,
    ) -> Result<PixelMap> {
        self.undistort_rectify_map(&Rotation3::identity(), new_k, width, height)
    }

    /// The undistortion-rectification map: for each pixel of the new image (camera matrix `new_k`, orientation
    /// `new_from_camera`), the source pixel in this camera's distorted image; see the module documentation.
    pub fn undistort_rectify_map(
        &self,
        new_from_camera: &Rotation3<f64>,
        new_k: &Matrix3<f64>,
        width: u32,
        height: u32,
    ) -> Result<PixelMap> {
        if width == 0 || height == 0 {
            return Err(CameraError::InvalidImageSize { width, height });
        }
        let k_inv = checked_inverse("new camera matrix", new_k)?;
        // camera ray of new pixel (u, v) = Rᵀ K'⁻¹ (u, v, 1)
        let m = new_from_camera.inverse().matrix() * k_inv;
        let mut data = Vec::with_capacity(width as usize * height as usize);
        for v in 0..height {
            for u in 0..width {
                let ray = m * Vector3::new(f64::from(u), f64::from(v), 1.0);
                let entry = match self.project(&Point3::from(ray)) {
                    Ok(px) => [px.x as f32, px.y as f32],
                    Err(_) => [f32::NAN, f32::NAN],
                };
                data.push(entry);
            }
        }
        Ok(PixelMap {
            width,
            height,
            data,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distortion::Distortion;
    use approx::assert_relative_eq;

    fn strong() -> CameraModel {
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
    fn undistort_inverts_projection() {
        let c = strong();
        let p = Point3::new(0.3, -0.2, 1.0);
        let px = c.project(&p).unwrap();
        let n = c.undistort(&px).unwrap();
        assert_relative_eq!(n, Point2::new(0.3, -0.2), epsilon = 1e-12);
    }

    #[test]
    fn beyond_the_fold_is_an_error() {
        // k1 = -0.3 alone: r_d = r - 0.3 r³ peaks at r² = 1/0.9 with r_d = 0.7027; at fx = 500 that is 351 px from the
        // centre, so the image corner (400 px away) has no undistorted point.
        let c = strong();
        match c.undistort(&Point2::new(0.0, 0.0)) {
            Err(CameraError::UndistortNotConverged {
                pixel, residual_px, ..
            }) => {
                assert_eq!(pixel, [0.0, 0.0]);
                assert!(residual_px > 1.0, "residual {residual_px}");
            }
            other => panic!("expected UndistortNotConverged, got {other:?}"),
        }
        // just inside the peak radius it converges
        let inside = Point2::new(320.0 + 0.70 * 500.0, 240.0);
        let n = c.undistort(&inside).unwrap();
        assert!(n.x * n.x < 1.0 / 0.9);
        assert!(c.undistort(&Point2::new(f64::NAN, 1.0)).is_err());
    }

    #[test]
    fn map_of_identity_camera_is_identity() {
        let c = CameraModel::pinhole(8, 6, 5.0, 5.0, 3.5, 2.5).unwrap();
        let map = c.undistort_image_map(&c.k_matrix(), 8, 6).unwrap();
        for v in 0..6 {
            for u in 0..8 {
                let e = map.get(u, v).unwrap();
                assert_relative_eq!(e[0], u as f32, epsilon = 1e-5);
                assert_relative_eq!(e[1], v as f32, epsilon = 1e-5);
            }
        }
        assert!(map.get(8, 0).is_none());
        assert!(c.undistort_image_map(&Matrix3::zeros(), 8, 6).is_err());
        assert!(c.undistort_image_map(&c.k_matrix(), 0, 6).is_err());
    }
}
