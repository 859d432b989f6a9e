//! A single-camera pose from one planar face: homography, then its decomposition (the PnP-style start of the
//! optimal method when only one camera sees the marker).
//!
//! ## Mathematics
//! The face points `(X, Y, 0)` (face frame, mm) and their undistorted normalised image coordinates `(x, y)` are
//! related by a homography `λ (x, y, 1)ᵀ = H (X, Y, 1)ᵀ`, `H ∝ [r1 r2 t]` of `camera_from_face = [R | t]`
//! (Zhang 2000, §2.2 and §3.1). `H` is the DLT solution on Hartley-normalised coordinates (the eigenvector of the
//! smallest eigenvalue of `AᵀA`, 9x9, so that 4 points suffice); then `λ = 2 / (|h1| + |h2|)` with the sign giving
//! `t_z > 0`, `r3 = r1 × r2` and `R` the nearest rotation (SVD). The result is a start for the reprojection-error
//! minimisation, not an estimate in its own right.

use lusar_camera::CameraModel;
use lusar_geometry::rotation::nearest_rotation;
use nalgebra::{Isometry3, Matrix3, Point2, SMatrix, Translation3, UnitQuaternion, Vector3};

/// Fewest points for a homography.
pub(crate) const MIN_HOMOGRAPHY_POINTS: usize = 4;

/// Hartley's normalisation: centroid to the origin, mean distance √2.
fn normaliser(points: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    let n = points.len() as f64;
    let c = points
        .iter()
        .fold(Vector3::zeros(), |s, p| s + Vector3::new(p.x, p.y, 0.0))
        / n;
    let d = points
        .iter()
        .map(|p| (p.x - c.x).hypot(p.y - c.y))
        .sum::<f64>()
        / n;
    if !(d > 0.0 && d.is_finite()) {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / d;
    Some(Matrix3::new(
        s,
        0.0,
        -s * c.x,
        0.0,
        s,
        -s * c.y,
        0.0,
        0.0,
        1.0,
    ))
}

/// The homography mapping `face` points (mm) to `image` points (normalised), `None` when degenerate.
pub(crate) fn homography(face: &[Point2<f64>], image: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    if face.len() != image.len() || face.len() < MIN_HOMOGRAPHY_POINTS {
        return None;
    }
    let tf = normaliser(face)?;
    let ti = normaliser(image)?;
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for (f, i) in face.iter().zip(image) {
        let p = tf * Vector3::new(f.x, f.y, 1.0);
        let q = ti * Vector3::new(i.x, i.y, 1.0);
        let (x, y, u, v) = (p.x / p.z, p.y / p.z, q.x / q.z, q.y / q.z);
        let rows = [
            [x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y, -u],
            [0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y, -v],
        ];
        for r in rows {
            let r = SMatrix::<f64, 9, 1>::from_row_slice(&r);
            ata += r * r.transpose();
        }
    }
    let eig = ata.symmetric_eigen();
    let k = eig.eigenvalues.imin();
    let h = eig.eigenvectors.column(k);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let out = ti.try_inverse()? * hn * tf;
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// `camera_from_face` of a planar face from its points `(X, Y)` (face frame, mm) and their distorted pixels in
/// `camera`; `None` when the points are too few or degenerate or cannot be undistorted.
pub(crate) fn planar_pose(
    camera: &CameraModel,
    face: &[Point2<f64>],
    pixels: &[Point2<f64>],
) -> Option<Isometry3<f64>> {
    let normalised: Vec<Point2<f64>> = pixels
        .iter()
        .map(|p| camera.undistort(p).ok())
        .collect::<Option<_>>()?;
    let h = homography(face, &normalised)?;
    let (h1, h2, h3) = (h.column(0), h.column(1), h.column(2));
    let mut lambda = 2.0 / (h1.norm() + h2.norm());
    if !lambda.is_finite() {
        return None;
    }
    if (lambda * h3).z < 0.0 {
        lambda = -lambda;
    }
    let r1 = h1 * lambda;
    let r2 = h2 * lambda;
    let r3 = r1.cross(&r2);
    let r = nearest_rotation(&Matrix3::from_columns(&[r1, r2, r3]));
    let t = h3 * lambda;
    Some(Isometry3::from_parts(
        Translation3::from(t),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}
