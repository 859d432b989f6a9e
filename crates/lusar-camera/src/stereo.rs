//! A calibrated stereo rig: two camera models and the rigid transform between them.
//!
//! # Conventions
//! `right_from_left` is OpenCV `stereoCalibrate`'s `(R, T)`: `x_right = R x_left + T`. The rig's world frame is the
//! left camera's frame, so the left view sits at the identity and the right view at `right_from_left`.
//!
//! # Epipolar geometry
//! For normalised (undistorted) coordinates `x̂_l`, `x̂_r` of one scene point (Hartley & Zisserman, *Multiple View
//! Geometry*, 2nd ed., §9.6 and §9.2):
//!
//! ```text
//! E = [T]× R,            x̂_rᵀ E x̂_l = 0
//! F = K_r⁻ᵀ E K_l⁻¹,     q_rᵀ F q_l = 0     (q = K x̂: pixels of the undistorted, pinhole images)
//! ```
//!
//! [`StereoRig::epipolar_distance`] undistorts both pixels, maps them to the pinhole images (`q = K x̂`) and returns
//! the symmetric distance `(d(q_r, F q_l) + d(q_l, Fᵀ q_r)) / 2`: the mean of the two point-to-epipolar-line distances,
//! in pixels.

use lusar_geometry::rotation::skew;
use nalgebra::{Isometry3, Matrix3, Point2, Vector3};

use crate::error::{CameraError, Result};
use crate::intrinsics::CameraModel;
use crate::posed::PosedCamera;

/// Which camera of a rig: the one type for "left or right" across lusar (rectification, tracking observations).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The left camera (the rig's reference frame, and the frame of the poses).
    Left,
    /// The right camera.
    Right,
}

impl Side {
    /// `"left"` or `"right"`, for messages and files.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

/// A stereo pair of cameras.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoRig {
    /// The left camera (the rig's reference frame).
    pub left: CameraModel,
    /// The right camera.
    pub right: CameraModel,
    /// Left-camera to right-camera coordinates (OpenCV's `R`, `T`).
    pub right_from_left: Isometry3<f64>,
}

/// The distance of a homogeneous pixel `q` from the line `l` (`l₀ u + l₁ v + l₂ = 0`), in pixels.
fn point_line_distance(q: &Vector3<f64>, l: &Vector3<f64>) -> f64 {
    (q.dot(l) / q.z).abs() / l.x.hypot(l.y)
}

impl StereoRig {
    /// A rig, checked: `right_from_left` finite with a non-zero baseline.
    pub fn new(
        left: CameraModel,
        right: CameraModel,
        right_from_left: Isometry3<f64>,
    ) -> Result<Self> {
        let t = right_from_left.translation.vector;
        let q = right_from_left.rotation.coords;
        if t.iter().chain(q.iter()).any(|x| !x.is_finite()) {
            return Err(CameraError::NonFiniteInput {
                what: "right_from_left",
            });
        }
        if t.norm() == 0.0 {
            return Err(CameraError::DegenerateRig("zero baseline (T = 0)".into()));
        }
        Ok(StereoRig {
            left,
            right,
            right_from_left,
        })
    }

    /// The baseline length `|T|` (the distance between the optical centres, in the units of `T`).
    pub fn baseline(&self) -> f64 {
        self.right_from_left.translation.vector.norm()
    }

    /// The essential matrix `E = [T]× R`.
    pub fn essential(&self) -> Matrix3<f64> {
        let r = self.right_from_left.rotation.to_rotation_matrix();
        skew(&self.right_from_left.translation.vector) * r.matrix()
    }

    /// The fundamental matrix `F = K_r⁻ᵀ E K_l⁻¹` of the undistorted (pinhole) images, scaled to unit Frobenius norm.
    pub fn fundamental(&self) -> Matrix3<f64> {
        let f = self.right.k_inverse().transpose() * self.essential() * self.left.k_inverse();
        f / f.norm()
    }

    /// The symmetric epipolar distance (pixels) of a pair of distorted pixels; see the module documentation.
    pub fn epipolar_distance(
        &self,
        left_pixel: &Point2<f64>,
        right_pixel: &Point2<f64>,
    ) -> Result<f64> {
        let ql = self.left.k_matrix() * self.left.undistort_ray(left_pixel)?;
        let qr = self.right.k_matrix() * self.right.undistort_ray(right_pixel)?;
        let f = self.fundamental();
        Ok(0.5
            * (point_line_distance(&qr, &(f * ql))
                + point_line_distance(&ql, &(f.transpose() * qr))))
    }

    /// The left view (at the identity) for triangulation in left-camera coordinates.
    pub fn left_view(&self) -> PosedCamera {
        PosedCamera::new(self.left.clone(), Isometry3::identity())
    }

    /// The right view (at `right_from_left`) for triangulation in left-camera coordinates.
    pub fn right_view(&self) -> PosedCamera {
        PosedCamera::new(self.right.clone(), self.right_from_left)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distortion::Distortion;
    use approx::assert_relative_eq;
    use nalgebra::{Point3, Translation3, UnitQuaternion};

    fn rig() -> StereoRig {
        let left = CameraModel::new(
            640,
            480,
            530.0,
            531.0,
            330.0,
            240.0,
            0.0,
            Distortion::from_array([-0.28, 0.03, 1e-3, 0.0, 0.15]),
        )
        .unwrap();
        let right = CameraModel::new(
            640,
            480,
            537.0,
            536.0,
            328.0,
            249.0,
            0.0,
            Distortion::from_array([-0.3, 0.15, 0.0, 3e-4, -0.07]),
        )
        .unwrap();
        let right_from_left = Isometry3::from_parts(
            Translation3::new(-100.0, 1.0, 0.5),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.005, 0.004, -0.003)),
        );
        StereoRig::new(left, right, right_from_left).unwrap()
    }

    #[test]
    fn corresponding_points_satisfy_epipolar_constraint() {
        let rig = rig();
        let e = rig.essential();
        for p in [
            Point3::new(10.0, 20.0, 400.0),
            Point3::new(-80.0, 50.0, 600.0),
            Point3::new(30.0, -60.0, 250.0),
        ] {
            let pr = rig.right_from_left * p;
            let xl = p.coords / p.z;
            let xr = pr.coords / pr.z;
            assert!((xr.dot(&(e * xl))).abs() < 1e-12);
            let d = rig
                .epipolar_distance(
                    &rig.left.project(&p).unwrap(),
                    &rig.right.project(&pr).unwrap(),
                )
                .unwrap();
            assert!(d < 1e-9, "d = {d}");
            // moving the right pixel 1 px perpendicular to a (nearly horizontal) epipolar line gives ~1/2 px
            let mut off = rig.right.project(&pr).unwrap();
            off.y += 1.0;
            let d1 = rig
                .epipolar_distance(&rig.left.project(&p).unwrap(), &off)
                .unwrap();
            assert!(d1 > 0.3 && d1 < 1.5, "d1 = {d1}");
        }
        assert_relative_eq!(
            rig.baseline(),
            (100.0f64 * 100.0 + 1.0 + 0.25).sqrt(),
            epsilon = 1e-12
        );
    }

    #[test]
    fn zero_baseline_is_rejected() {
        let r = rig();
        assert!(matches!(
            StereoRig::new(r.left.clone(), r.right.clone(), Isometry3::identity()),
            Err(CameraError::DegenerateRig(_))
        ));
    }
}
