//! A calibrated view: what triangulation needs to know about a camera.
//!
//! # Conventions
//! `camera_from_world` maps world (or rig, or left-camera) coordinates into this camera's frame; the camera looks along
//! +z. [`View::project`] maps a point already in the camera frame to a pixel ((0, 0) is the centre of the top-left
//! pixel, x right, y down) and gives the 2x3 Jacobian of the pixel with respect to that point. [`View::normalize`]
//! inverts the projection up to depth: it returns the undistorted normalised coordinates `(x/z, y/z)`.
//!
//! `lusar-camera` implements this trait for its distorted camera model; [`PinholeView`] is the distortion-free case.

use nalgebra::{Isometry3, Matrix2x3, Point2, Point3};

/// A camera with a known pose, as triangulation sees it.
pub trait View {
    /// The transform from world coordinates to this camera's coordinates.
    fn camera_from_world(&self) -> Isometry3<f64>;
    /// The pixel of a point given in this camera's frame and the Jacobian `∂pixel / ∂p_camera` (2x3), or `None`
    /// when the point cannot be projected (on or behind the camera plane, or outside the model's valid region).
    fn project(&self, p_camera: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)>;
    /// The undistorted normalised coordinates `(x/z, y/z)` of a pixel, or `None` where the model cannot invert it.
    fn normalize(&self, pixel: &Point2<f64>) -> Option<Point2<f64>>;
}

/// A distortion-free pinhole camera with a pose: `u = fx x/z + cx`, `v = fy y/z + cy`.
#[derive(Debug, Clone, PartialEq)]
pub struct PinholeView {
    /// Focal length in x (pixels).
    pub fx: f64,
    /// Focal length in y (pixels).
    pub fy: f64,
    /// Principal point x (pixels).
    pub cx: f64,
    /// Principal point y (pixels).
    pub cy: f64,
    /// The transform from world to camera coordinates.
    pub camera_from_world: Isometry3<f64>,
}

impl View for PinholeView {
    fn camera_from_world(&self) -> Isometry3<f64> {
        self.camera_from_world
    }

    fn project(&self, p: &Point3<f64>) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        if !(p.z > 0.0) {
            return None;
        }
        let iz = 1.0 / p.z;
        let (x, y) = (p.x * iz, p.y * iz);
        let pixel = Point2::new(self.fx * x + self.cx, self.fy * y + self.cy);
        let j = Matrix2x3::new(
            self.fx * iz,
            0.0,
            -self.fx * x * iz,
            0.0,
            self.fy * iz,
            -self.fy * y * iz,
        );
        Some((pixel, j))
    }

    fn normalize(&self, pixel: &Point2<f64>) -> Option<Point2<f64>> {
        if self.fx == 0.0 || self.fy == 0.0 {
            return None;
        }
        Some(Point2::new(
            (pixel.x - self.cx) / self.fx,
            (pixel.y - self.cy) / self.fy,
        ))
    }
}
