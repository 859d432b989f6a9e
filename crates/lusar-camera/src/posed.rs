//! A camera model with a pose: what triangulation (`lusar_geometry::view::View`) sees.
//!
//! # Conventions
//! `camera_from_world` maps world coordinates (for a stereo rig: left-camera coordinates) into this camera's frame.
//! [`View::project`] takes a point already in the camera frame and returns the distorted pixel and
//! `∂pixel/∂p_camera`; it returns `None` exactly where [`CameraModel::project`] fails (behind the camera, non-finite,
//! beyond the distortion's fold). [`View::normalize`] is [`CameraModel::undistort`] (`None` where it fails).

use lusar_geometry::view::View;
use nalgebra::{Isometry3, Matrix2x3, Point2, Point3};

use crate::error::Result;
use crate::intrinsics::CameraModel;

/// A camera model placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct PosedCamera {
    /// The camera's intrinsics and distortion.
    pub model: CameraModel,
    /// The transform from world to camera coordinates.
    pub camera_from_world: Isometry3<f64>,
}

impl PosedCamera {
    /// A camera at `camera_from_world`.
    pub fn new(model: CameraModel, camera_from_world: Isometry3<f64>) -> Self {
        PosedCamera {
            model,
            camera_from_world,
        }
    }

    /// The pixel of a point given in world coordinates.
    pub fn project_world(&self, p_world: &Point3<f64>) -> Result<Point2<f64>> {
        self.model.project(&(self.camera_from_world * p_world))
    }
}

impl View for PosedCamera {
    fn camera_from_world(&self) -> Isometry3<f64> {
        self.camera_from_world
    }

    fn project(&self, p_camera: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        self.model.project_with_point_jacobian(p_camera).ok()
    }

    fn normalize(&self, pixel: &Point2<f64>) -> Option<Point2<f64>> {
        self.model.undistort(pixel).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distortion::Distortion;
    use approx::assert_relative_eq;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    #[test]
    fn view_round_trip() {
        let model = CameraModel::new(
            640,
            480,
            600.0,
            610.0,
            330.0,
            250.0,
            0.5,
            Distortion::from_array([-0.25, 0.1, 1e-3, -2e-3, 0.0]),
        )
        .unwrap();
        let pose = Isometry3::from_parts(
            Translation3::new(5.0, -3.0, 10.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.1, -0.2, 0.05)),
        );
        let cam = PosedCamera::new(model, pose);
        let p_world = Point3::new(20.0, 10.0, 300.0);
        let p_cam = cam.camera_from_world() * p_world;
        let (px, _) = View::project(&cam, &p_cam).unwrap();
        assert_relative_eq!(px, cam.project_world(&p_world).unwrap(), epsilon = 1e-12);
        let n = cam.normalize(&px).unwrap();
        assert_relative_eq!(
            n,
            Point2::new(p_cam.x / p_cam.z, p_cam.y / p_cam.z),
            epsilon = 1e-12
        );
        assert!(View::project(&cam, &Point3::new(0.0, 0.0, -1.0)).is_none());
    }
}
