//! Per-pixel rays of a distorted camera, computed once per camera model.
//!
//! For pixel centre `(u, v)` the map holds the undistorted normalised coordinates `n = (x, y)` (the ray `(x, y, 1)`
//! in the camera frame, by `lusar_camera`'s undistortion to 1e-10 px) and the Jacobian `∂n/∂(u, v) = (A · D)⁻¹`,
//! `A = [[fx, skew], [0, fy]]`, `D = ∂(distorted)/∂n`. A ray through any point `(u + du, v + dv)` of the pixel is
//! `n + J (du, dv)` to second order: within half a pixel the neglected term is ~1e-6 px for the paper's lenses.

use lusar_camera::CameraModel;
use nalgebra::{Matrix2, Point2};

use crate::error::{Result, SimError};
use crate::render::threads::for_each_row_chunk;

/// One row's rays and Jacobians, for the row-parallel loop.
type RowCells<'a> = (&'a mut [[f64; 2]], &'a mut [[f64; 4]]);

/// The rays of every pixel of a camera.
#[derive(Clone, Debug)]
pub struct RayMap {
    width: usize,
    height: usize,
    /// `(x, y)` per pixel, row-major.
    xy: Vec<[f64; 2]>,
    /// `[∂x/∂u, ∂x/∂v, ∂y/∂u, ∂y/∂v]` per pixel.
    jac: Vec<[f64; 4]>,
}

impl RayMap {
    /// Builds the map (fails if a pixel cannot be undistorted: a distortion that folds inside the image).
    pub fn new(camera: &CameraModel) -> Result<Self> {
        let (w, h) = (camera.width() as usize, camera.height() as usize);
        let a = Matrix2::new(camera.fx(), camera.skew(), 0.0, camera.fy());
        let mut xy = vec![[0.0; 2]; w * h];
        let mut jac = vec![[0.0; 4]; w * h];
        let mut cells: Vec<RowCells<'_>> = xy.chunks_mut(w).zip(jac.chunks_mut(w)).collect();
        let failures = for_each_row_chunk(&mut cells, |row, (xy_row, jac_row)| {
            for u in 0..w {
                let n = camera
                    .undistort(&Point2::new(u as f64, row as f64))
                    .map_err(SimError::from)?;
                let (_, d) = camera.distortion().distort_with_point_jacobian(&n.coords);
                let j = (a * d)
                    .try_inverse()
                    .ok_or_else(|| SimError::InvalidParameter {
                        field: "camera".into(),
                        message: format!("the distortion is singular at pixel ({u}, {row})"),
                    })?;
                xy_row[u] = [n.x, n.y];
                jac_row[u] = [j[(0, 0)], j[(0, 1)], j[(1, 0)], j[(1, 1)]];
            }
            Ok(())
        });
        failures?;
        Ok(Self {
            width: w,
            height: h,
            xy,
            jac,
        })
    }

    /// Image width.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The ray `(x, y)` (z = 1) and Jacobian of pixel `(u, v)`.
    #[inline]
    pub fn at(&self, u: usize, v: usize) -> ([f64; 2], [f64; 4]) {
        let i = v * self.width + u;
        (self.xy[i], self.jac[i])
    }
}
