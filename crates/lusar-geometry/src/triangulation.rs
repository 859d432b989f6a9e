//! Triangulation of one point from two or more calibrated views, with its covariance.
//!
//! # Methods
//! - [`Method::Linear`]: the homogeneous DLT on undistorted normalised coordinates. For view `i` with
//!   `camera_from_world = [R_i | t_i]` (3x4, `P_i`) and normalised point `(x_i, y_i)`, the rows
//!   `x_i P_i³ - P_i¹` and `y_i P_i³ - P_i²` are stacked into `A` (2N x 4) and `X` is the right singular vector of the
//!   smallest singular value (Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §12.2).
//! - [`Method::Midpoint`]: the point nearest (in the least-squares sense) to all back-projected rays: with ray centres
//!   `c_i` and unit directions `d_i`, `X = (Σ (I - d_i d_iᵀ))⁻¹ Σ (I - d_i d_iᵀ) c_i`; for two views, the midpoint of the
//!   common perpendicular.
//! - [`Method::Refined`]: Gauss-Newton (with Levenberg damping) on the reprojection error in pixels, started from the
//!   linear solution: the maximum-likelihood estimate under isotropic Gaussian pixel noise.
//!
//! # Covariance
//! Each method returns the first-order covariance *of its own estimator* for isotropic Gaussian pixel noise of
//! standard deviation `σ` per axis: `Σ = σ² G Gᵀ`, `G = ∂X̂ / ∂(pixels)` (3 x 2N). For the refined (maximum-likelihood)
//! point `G Gᵀ = (Jᵀ J)⁻¹`, with `J` the 2N x 3 Jacobian of the projected pixels with respect to the point. For the linear
//! and midpoint estimators `G` is obtained by central differences of the estimator itself (each pixel coordinate moved
//! by `PIXEL_STEP` (1e-4 px)); those estimators are smooth, so this is exact to O(step²).
//!
//! # Conventions
//! Points are returned in the common world frame of the views (for a stereo rig: the left camera's frame). Pixels follow
//! the project convention ((0, 0) is the centre of the top-left pixel).

use nalgebra::{DMatrix, Matrix3, Matrix3x4, Point2, Point3, Vector3};

use crate::error::{GeometryError, Result};
use crate::view::View;

/// Pixel step for the central-difference covariance of the linear and midpoint estimators: small enough that the
/// O(h²) truncation is ~1e-8 relative, large enough that rounding (1e-16 / h) stays below 1e-12 relative.
pub(crate) const PIXEL_STEP: f64 = 1e-4;

/// Smallest acceptable ratio of the smallest to the largest eigenvalue of the midpoint normal matrix (or the relevant
/// singular values of the DLT): below it the rays are (nearly) parallel and depth is not determined.
pub(crate) const PARALLEL_RAY_TOLERANCE: f64 = 1e-12;

/// Gauss-Newton iterations for the refined method: it converges quadratically from the linear start, typically in 3-5.
pub(crate) const MAX_REFINE_ITERATIONS: usize = 50;

/// Relative step below which the refinement has converged (mm per mm of depth).
pub(crate) const REFINE_STEP_TOLERANCE: f64 = 1e-12;

/// Which triangulation method to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// DLT on normalised coordinates.
    Linear,
    /// Least-squares closest point to the rays.
    Midpoint,
    /// Reprojection-error minimisation started from the linear solution.
    Refined,
}

/// A triangulated point.
#[derive(Debug, Clone, PartialEq)]
pub struct Triangulated {
    /// The point, in the views' common world frame (mm).
    pub point: Point3<f64>,
    /// Its 3x3 covariance (mm²) for the given per-axis pixel noise.
    pub covariance: Matrix3<f64>,
    /// Reprojection error (pixels) in each view.
    pub reprojection_px: Vec<f64>,
}

impl Triangulated {
    /// RMS of the per-view reprojection errors (pixels).
    pub fn reprojection_rms(&self) -> f64 {
        let n = self.reprojection_px.len().max(1) as f64;
        (self.reprojection_px.iter().map(|e| e * e).sum::<f64>() / n).sqrt()
    }
}

/// Triangulates one point seen at `pixels[i]` in `views[i]`, with covariance for per-axis pixel noise `pixel_sigma`.
pub fn triangulate(
    views: &[&dyn View],
    pixels: &[Point2<f64>],
    method: Method,
    pixel_sigma: f64,
) -> Result<Triangulated> {
    if views.len() != pixels.len() {
        return Err(GeometryError::LengthMismatch {
            what: "views and pixels",
            left: views.len(),
            right: pixels.len(),
        });
    }
    if views.len() < 2 {
        return Err(GeometryError::TooFew {
            what: "views",
            needed: 2,
            got: views.len(),
        });
    }
    for (i, p) in pixels.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return Err(GeometryError::NonFinite {
                what: "pixels",
                index: i,
            });
        }
    }
    if !(pixel_sigma.is_finite() && pixel_sigma >= 0.0) {
        return Err(GeometryError::InvalidArgument(format!(
            "pixel sigma must be finite and >= 0, got {pixel_sigma}"
        )));
    }
    let point = estimate(views, pixels, method)?;
    let (reprojection_px, jtj) = reprojection(views, pixels, &point)?;
    let covariance = match method {
        Method::Refined => {
            let inv = jtj.try_inverse().ok_or_else(|| {
                GeometryError::Degenerate(
                    "reprojection Jacobian is rank deficient (parallel rays)".into(),
                )
            })?;
            inv * (pixel_sigma * pixel_sigma)
        }
        Method::Linear | Method::Midpoint => {
            let g = estimator_jacobian(views, pixels, method)?;
            let ggt = &g * g.transpose();
            Matrix3::from_fn(|r, c| ggt[(r, c)]) * (pixel_sigma * pixel_sigma)
        }
    };
    Ok(Triangulated {
        point,
        covariance,
        reprojection_px,
    })
}

fn estimate(views: &[&dyn View], pixels: &[Point2<f64>], method: Method) -> Result<Point3<f64>> {
    let normalised = normalise_all(views, pixels)?;
    let p = match method {
        Method::Linear => linear(views, &normalised)?,
        Method::Midpoint => midpoint(views, &normalised)?,
        Method::Refined => {
            let start = linear(views, &normalised)?;
            refine(views, pixels, start)?
        }
    };
    for (i, v) in views.iter().enumerate() {
        if (v.camera_from_world() * p).z <= 0.0 {
            return Err(GeometryError::BehindCamera { view: i });
        }
    }
    Ok(p)
}

fn normalise_all(views: &[&dyn View], pixels: &[Point2<f64>]) -> Result<Vec<Point2<f64>>> {
    views
        .iter()
        .zip(pixels)
        .enumerate()
        .map(|(i, (v, p))| {
            v.normalize(p).ok_or_else(|| {
                GeometryError::Numerical(format!(
                    "pixel ({:.3}, {:.3}) of view {i} could not be undistorted",
                    p.x, p.y
                ))
            })
        })
        .collect()
}

fn linear(views: &[&dyn View], normalised: &[Point2<f64>]) -> Result<Point3<f64>> {
    let n = views.len();
    let mut a = DMatrix::<f64>::zeros(2 * n, 4);
    for (i, (v, x)) in views.iter().zip(normalised).enumerate() {
        let p: Matrix3x4<f64> = v
            .camera_from_world()
            .to_homogeneous()
            .fixed_view::<3, 4>(0, 0)
            .into_owned();
        for c in 0..4 {
            a[(2 * i, c)] = x.x * p[(2, c)] - p[(0, c)];
            a[(2 * i + 1, c)] = x.y * p[(2, c)] - p[(1, c)];
        }
    }
    // Equilibrate the columns (the homogeneous coordinate multiplies translations of ~100 mm, the others ~1), then
    // take the right singular vector of the smallest singular value: accurate to eps · cond(A), where the normal
    // matrix AᵀA would give eps · cond(A)².
    let mut scale = [1.0; 4];
    for (c, s) in scale.iter_mut().enumerate() {
        let norm = a.column(c).norm();
        if norm > 0.0 {
            *s = 1.0 / norm;
            a.column_mut(c).scale_mut(*s);
        }
    }
    let svd = a.svd(false, true);
    let v_t = svd
        .v_t
        .ok_or_else(|| GeometryError::Numerical("SVD of the DLT system failed".into()))?;
    let sv = &svd.singular_values;
    let mut order: Vec<usize> = (0..sv.len()).collect();
    order.sort_by(|&i, &j| sv[i].total_cmp(&sv[j]));
    if sv.len() < 4 || sv[order[1]] <= PARALLEL_RAY_TOLERANCE.sqrt() * sv[order[sv.len() - 1]] {
        return Err(GeometryError::Degenerate(
            "DLT null space is not one-dimensional (parallel rays)".into(),
        ));
    }
    let row = v_t.row(order[0]);
    let x: Vec<f64> = (0..4).map(|c| row[c] * scale[c]).collect();
    if x[3].abs() <= f64::EPSILON * (x[0].abs() + x[1].abs() + x[2].abs()) {
        return Err(GeometryError::Degenerate(
            "point at infinity (parallel rays)".into(),
        ));
    }
    Ok(Point3::new(x[0] / x[3], x[1] / x[3], x[2] / x[3]))
}

fn midpoint(views: &[&dyn View], normalised: &[Point2<f64>]) -> Result<Point3<f64>> {
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for (v, x) in views.iter().zip(normalised) {
        let world_from_camera = v.camera_from_world().inverse();
        let c = world_from_camera.translation.vector;
        let d = (world_from_camera.rotation * Vector3::new(x.x, x.y, 1.0)).normalize();
        let m = Matrix3::identity() - d * d.transpose();
        a += m;
        b += m * c;
    }
    let eig = a.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if lo <= PARALLEL_RAY_TOLERANCE * hi {
        return Err(GeometryError::Degenerate(
            "rays are parallel: depth is not determined".into(),
        ));
    }
    let x = a.try_inverse().ok_or_else(|| {
        GeometryError::Degenerate("rays are parallel: depth is not determined".into())
    })? * b;
    Ok(Point3::from(x))
}

/// Reprojection errors (pixels) per view and the 3x3 Gauss-Newton matrix `Jᵀ J`.
fn reprojection(
    views: &[&dyn View],
    pixels: &[Point2<f64>],
    x: &Point3<f64>,
) -> Result<(Vec<f64>, Matrix3<f64>)> {
    let mut errors = Vec::with_capacity(views.len());
    let mut jtj = Matrix3::zeros();
    for (i, (v, px)) in views.iter().zip(pixels).enumerate() {
        let iso = v.camera_from_world();
        let pc = iso * x;
        let (proj, j) = v
            .project(&pc)
            .ok_or(GeometryError::BehindCamera { view: i })?;
        let jw = j * iso.rotation.to_rotation_matrix().matrix();
        jtj += jw.transpose() * jw;
        errors.push((proj - px).norm());
    }
    Ok((errors, jtj))
}

fn refine(views: &[&dyn View], pixels: &[Point2<f64>], start: Point3<f64>) -> Result<Point3<f64>> {
    let mut x = start;
    let cost = |p: &Point3<f64>| -> Option<f64> {
        let mut c = 0.0;
        for (v, px) in views.iter().zip(pixels) {
            let (proj, _) = v.project(&(v.camera_from_world() * p))?;
            c += (proj - px).norm_squared();
        }
        Some(c)
    };
    let mut current = cost(&x).ok_or(GeometryError::BehindCamera { view: 0 })?;
    let mut lambda = 1e-6;
    for _ in 0..MAX_REFINE_ITERATIONS {
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        for (i, (v, px)) in views.iter().zip(pixels).enumerate() {
            let iso = v.camera_from_world();
            let (proj, j) = v
                .project(&(iso * x))
                .ok_or(GeometryError::BehindCamera { view: i })?;
            let jw = j * iso.rotation.to_rotation_matrix().matrix();
            let r = proj - px;
            jtj += jw.transpose() * jw;
            jtr += jw.transpose() * r;
        }
        let mut accepted = false;
        for _ in 0..10 {
            let mut damped = jtj;
            for k in 0..3 {
                damped[(k, k)] *= 1.0 + lambda;
            }
            let Some(step) = damped.cholesky().map(|c| c.solve(&(-jtr))) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = x + step;
            if let Some(c) = cost(&candidate).filter(|c| *c <= current) {
                let done = step.norm() <= REFINE_STEP_TOLERANCE * (1.0 + x.coords.norm());
                x = candidate;
                current = c;
                lambda = (lambda * 0.1).max(1e-12);
                accepted = true;
                if done {
                    return Ok(x);
                }
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            // No descent direction reduces the cost: x is a minimum to machine precision.
            return Ok(x);
        }
    }
    Ok(x)
}

/// `∂X̂ / ∂pixels` (3 x 2N) of the estimator `method`, by central differences.
fn estimator_jacobian(
    views: &[&dyn View],
    pixels: &[Point2<f64>],
    method: Method,
) -> Result<DMatrix<f64>> {
    let n = pixels.len();
    let mut g = DMatrix::zeros(3, 2 * n);
    let mut moved = pixels.to_vec();
    for i in 0..n {
        for axis in 0..2 {
            moved[i][axis] = pixels[i][axis] + PIXEL_STEP;
            let plus = estimate(views, &moved, method)?;
            moved[i][axis] = pixels[i][axis] - PIXEL_STEP;
            let minus = estimate(views, &moved, method)?;
            moved[i][axis] = pixels[i][axis];
            let d = (plus - minus) / (2.0 * PIXEL_STEP);
            g.fixed_view_mut::<3, 1>(0, 2 * i + axis).copy_from(&d);
        }
    }
    Ok(g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::PinholeView;
    use nalgebra::Isometry3;

    fn rig() -> (PinholeView, PinholeView) {
        let left = PinholeView {
            fx: 800.0,
            fy: 800.0,
            cx: 360.0,
            cy: 243.0,
            camera_from_world: Isometry3::identity(),
        };
        let right = PinholeView {
            camera_from_world: Isometry3::new(
                Vector3::new(-5.0, 0.0, 0.0),
                Vector3::new(0.0, 0.01, 0.0),
            ),
            ..left.clone()
        };
        (left, right)
    }

    #[test]
    fn exact_without_noise_for_every_method() {
        let (l, r) = rig();
        let x = Point3::new(3.0, -4.0, 100.0);
        let views: [&dyn View; 2] = [&l, &r];
        let pixels: Vec<_> = views
            .iter()
            .map(|v| v.project(&(v.camera_from_world() * x)).unwrap().0)
            .collect();
        for m in [Method::Linear, Method::Midpoint, Method::Refined] {
            let t = triangulate(&views, &pixels, m, 0.5).unwrap();
            assert!(
                (t.point - x).norm() < 1e-9,
                "{m:?}: {}",
                (t.point - x).norm()
            );
            assert!(t.reprojection_rms() < 1e-9);
            // the narrow baseline makes depth the worst-determined direction
            assert!(t.covariance[(2, 2)] > 100.0 * t.covariance[(0, 0)]);
        }
    }

    #[test]
    fn bad_input_is_an_error() {
        let (l, r) = rig();
        let views: [&dyn View; 2] = [&l, &r];
        let px = [Point2::new(360.0, 243.0), Point2::new(f64::NAN, 243.0)];
        assert!(matches!(
            triangulate(&views, &px, Method::Linear, 1.0),
            Err(GeometryError::NonFinite { index: 1, .. })
        ));
        let one: [&dyn View; 1] = [&l];
        assert!(matches!(
            triangulate(&one, &px[..1], Method::Linear, 1.0),
            Err(GeometryError::TooFew { .. })
        ));
        // the same camera twice: parallel rays
        let same: [&dyn View; 2] = [&l, &l];
        let px = [Point2::new(300.0, 200.0), Point2::new(300.0, 200.0)];
        for m in [Method::Linear, Method::Midpoint, Method::Refined] {
            assert!(
                matches!(
                    triangulate(&same, &px, m, 1.0),
                    Err(GeometryError::Degenerate(_))
                ),
                "{m:?}"
            );
        }
        // a point behind the cameras: rays diverge forward
        let px = [Point2::new(300.0, 243.0), Point2::new(420.0, 243.0)];
        assert!(triangulate(&views, &px, Method::Midpoint, 1.0).is_err());
    }
}
