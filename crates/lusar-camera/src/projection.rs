//! Projection of 3D points to pixels, with analytic Jacobians.
//!
//! # Mathematics
//! A point `p = (X, Y, Z)` in the camera frame (mm, `Z > 0`) is projected in three steps:
//!
//! ```text
//! (x, y)   = (X / Z, Y / Z)                          ∂(x,y)/∂p   = [[1/Z, 0, -x/Z], [0, 1/Z, -y/Z]]
//! (xd, yd) = distort(x, y)                           see crate::distortion
//! (u, v)   = (fx xd + skew yd + cx, fy yd + cy)      ∂(u,v)/∂(xd,yd) = A = [[fx, skew], [0, fy]]
//! ```
//!
//! so `∂pixel/∂p = A · ∂(xd,yd)/∂(x,y) · ∂(x,y)/∂p` and, in parameter order `[fx, fy, cx, cy, skew, k1, k2, p1, p2,
//! k3]`,
//!
//! ```text
//! ∂u/∂(fx, fy, cx, cy, skew) = (xd, 0, 1, 0, yd)     ∂v/∂(fx, fy, cx, cy, skew) = (0, yd, 0, 1, 0)
//! ∂pixel/∂(k1, k2, p1, p2, k3) = A · ∂(xd,yd)/∂(k1, k2, p1, p2, k3)
//! ```
//!
//! A point of a world (board, probe, ...) frame is first mapped by the pose parameters `[rvec, tvec]` of
//! `camera_from_world` (see `lusar_geometry::transform`); its Jacobians follow by the chain rule.
//!
//! Points with `Z <= 0` give [`CameraError::BehindCamera`]; points whose normalised radius is beyond the model's fold
//! ([`CameraModel::radial_limit_sq`]) give [`CameraError::OutsideValidRegion`]. Nothing here allocates.

use lusar_geometry::transform::transform_point_with_jacobians;
use nalgebra::{Matrix2, Matrix2x3, Matrix2x6, Point2, Point3, SMatrix, Vector2, Vector6};

use crate::error::{CameraError, Result};
use crate::intrinsics::{CameraModel, NUM_INTRINSICS};

/// The 2x10 Jacobian of a pixel with respect to the intrinsic parameters.
pub type Matrix2x10 = SMatrix<f64, 2, NUM_INTRINSICS>;

/// A pixel with its Jacobians with respect to the camera-frame point and the intrinsics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraProjection {
    /// The pixel.
    pub pixel: Point2<f64>,
    /// `∂pixel / ∂p_camera` (2x3).
    pub d_point: Matrix2x3<f64>,
    /// `∂pixel / ∂[fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]` (2x10).
    pub d_intrinsics: Matrix2x10,
}

/// A pixel with its Jacobians with respect to the pose, the world point and the intrinsics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldProjection {
    /// The pixel.
    pub pixel: Point2<f64>,
    /// `∂pixel / ∂[rvec, tvec]` of `camera_from_world` (2x6).
    pub d_pose: Matrix2x6<f64>,
    /// `∂pixel / ∂p_world` (2x3).
    pub d_point: Matrix2x3<f64>,
    /// `∂pixel / ∂[fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]` (2x10).
    pub d_intrinsics: Matrix2x10,
}

impl CameraModel {
    /// The normalised coordinates `(X/Z, Y/Z)` of a camera-frame point, checked (finite, in front, inside the valid
    /// region).
    #[inline]
    fn normalised_checked(&self, p: &Point3<f64>) -> Result<Vector2<f64>> {
        if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
            return Err(CameraError::NonFiniteInput {
                what: "point to project",
            });
        }
        if p.z <= 0.0 {
            return Err(CameraError::BehindCamera {
                x: p.x,
                y: p.y,
                z: p.z,
            });
        }
        let n = Vector2::new(p.x / p.z, p.y / p.z);
        let r2 = n.norm_squared();
        if r2 >= self.radial_limit_sq() {
            return Err(CameraError::OutsideValidRegion {
                r2,
                limit_r2: self.radial_limit_sq(),
            });
        }
        Ok(n)
    }

    /// The 2x2 matrix `A = [[fx, skew], [0, fy]]` mapping distorted normalised coordinates to pixel offsets.
    #[inline]
    pub(crate) fn pixel_scale(&self) -> Matrix2<f64> {
        Matrix2::new(self.fx(), self.skew(), 0.0, self.fy())
    }

    /// The pixel of distorted normalised coordinates.
    #[inline]
    pub fn pixel_from_distorted(&self, d: &Vector2<f64>) -> Point2<f64> {
        Point2::new(
            self.fx() * d.x + self.skew() * d.y + self.cx(),
            self.fy() * d.y + self.cy(),
        )
    }

    /// The distorted normalised coordinates of a pixel (`A⁻¹ (pixel - c)`).
    #[inline]
    pub fn distorted_from_pixel(&self, pixel: &Point2<f64>) -> Vector2<f64> {
        let yd = (pixel.y - self.cy()) / self.fy();
        let xd = (pixel.x - self.cx() - self.skew() * yd) / self.fx();
        Vector2::new(xd, yd)
    }

    /// The pixel of undistorted normalised coordinates `(x, y) = (X/Z, Y/Z)` (distortion then `K`), without the
    /// valid-region check.
    #[inline]
    pub fn pixel_from_normalised(&self, n: &Vector2<f64>) -> Point2<f64> {
        self.pixel_from_distorted(&self.distortion().distort(n))
    }

    /// The pixel of a point in the camera frame.
    #[inline]
    pub fn project(&self, p_camera: &Point3<f64>) -> Result<Point2<f64>> {
        let n = self.normalised_checked(p_camera)?;
        Ok(self.pixel_from_normalised(&n))
    }

    /// The pixel of a camera-frame point and `∂pixel / ∂p_camera` (2x3); cheaper than
    /// [`CameraModel::project_with_jacobians`] when the intrinsics are fixed.
    #[inline]
    pub fn project_with_point_jacobian(
        &self,
        p_camera: &Point3<f64>,
    ) -> Result<(Point2<f64>, Matrix2x3<f64>)> {
        let n = self.normalised_checked(p_camera)?;
        let (distorted, d_dist) = self.distortion().distort_with_point_jacobian(&n);
        let iz = 1.0 / p_camera.z;
        let d_norm = Matrix2x3::new(iz, 0.0, -n.x * iz, 0.0, iz, -n.y * iz);
        Ok((
            self.pixel_from_distorted(&distorted),
            self.pixel_scale() * d_dist * d_norm,
        ))
    }

    /// The pixel of a camera-frame point with its Jacobians with respect to the point and the ten intrinsics.
    #[inline]
    pub fn project_with_jacobians(&self, p_camera: &Point3<f64>) -> Result<CameraProjection> {
        let n = self.normalised_checked(p_camera)?;
        let dj = self.distortion().distort_with_jacobians(&n);
        let a = self.pixel_scale();
        let iz = 1.0 / p_camera.z;
        let d_norm = Matrix2x3::new(iz, 0.0, -n.x * iz, 0.0, iz, -n.y * iz);
        let (xd, yd) = (dj.distorted.x, dj.distorted.y);
        let mut d_intrinsics = Matrix2x10::zeros();
        // fx, fy, cx, cy, skew
        d_intrinsics[(0, 0)] = xd;
        d_intrinsics[(1, 1)] = yd;
        d_intrinsics[(0, 2)] = 1.0;
        d_intrinsics[(1, 3)] = 1.0;
        d_intrinsics[(0, 4)] = yd;
        d_intrinsics
            .fixed_view_mut::<2, 5>(0, 5)
            .copy_from(&(a * dj.d_coefficients));
        Ok(CameraProjection {
            pixel: self.pixel_from_distorted(&dj.distorted),
            d_point: a * dj.d_point * d_norm,
            d_intrinsics,
        })
    }

    /// The pixel of a world point seen through `camera_from_world` given as pose parameters `[rvec, tvec]`, with the
    /// Jacobians with respect to the pose (2x6), the world point (2x3) and the intrinsics (2x10).
    #[inline]
    pub fn project_world_with_jacobians(
        &self,
        camera_from_world: &Vector6<f64>,
        p_world: &Point3<f64>,
    ) -> Result<WorldProjection> {
        let (p_camera, d_cam_d_pose, d_cam_d_world) =
            transform_point_with_jacobians(camera_from_world, p_world);
        let cp = self.project_with_jacobians(&p_camera)?;
        Ok(WorldProjection {
            pixel: cp.pixel,
            d_pose: cp.d_point * d_cam_d_pose,
            d_point: cp.d_point * d_cam_d_world,
            d_intrinsics: cp.d_intrinsics,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distortion::Distortion;
    use approx::assert_relative_eq;

    #[test]
    fn pinhole_projection_and_refusals() {
        let c = CameraModel::pinhole(640, 480, 500.0, 510.0, 320.0, 240.0).unwrap();
        let px = c.project(&Point3::new(10.0, -20.0, 100.0)).unwrap();
        assert_relative_eq!(px, Point2::new(370.0, 138.0), epsilon = 1e-12);
        assert!(matches!(
            c.project(&Point3::new(1.0, 1.0, 0.0)),
            Err(CameraError::BehindCamera { .. })
        ));
        assert!(matches!(
            c.project(&Point3::new(1.0, 1.0, -5.0)),
            Err(CameraError::BehindCamera { .. })
        ));
        assert!(matches!(
            c.project(&Point3::new(f64::NAN, 1.0, 5.0)),
            Err(CameraError::NonFiniteInput { .. })
        ));
        let strong = CameraModel::new(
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
        .unwrap();
        // r² = 1.21 > 1/0.9: beyond the fold
        assert!(matches!(
            strong.project(&Point3::new(1.1, 0.0, 1.0)),
            Err(CameraError::OutsideValidRegion { .. })
        ));
        assert!(strong.project(&Point3::new(1.0, 0.0, 1.0)).is_ok());
    }

    #[test]
    fn skew_enters_u_only() {
        let c =
            CameraModel::new(640, 480, 500.0, 500.0, 320.0, 240.0, 2.0, Distortion::NONE).unwrap();
        let px = c.project(&Point3::new(0.0, 10.0, 100.0)).unwrap();
        assert_relative_eq!(
            px,
            Point2::new(320.0 + 2.0 * 0.1, 240.0 + 50.0),
            epsilon = 1e-12
        );
        let back = c.distorted_from_pixel(&px);
        assert_relative_eq!(back, Vector2::new(0.0, 0.1), epsilon = 1e-15);
    }
}
