//! Closed-form initialisation: the camera matrix from board homographies (Zhang), its fallback with the principal
//! point at the image centre (OpenCV's `initCameraMatrix2D`), and each view's pose from its homography.
//!
//! # Zhang's closed form
//! Z. Zhang, "A flexible new technique for camera calibration", IEEE PAMI 22(11), 2000, §3.1 and Appendix B. With
//! `H = [h₁ h₂ h₃] ~ K [r₁ r₂ t]` and `B = K⁻ᵀK⁻¹` (symmetric, `b = [B₁₁, B₁₂, B₂₂, B₁₃, B₂₃, B₃₃]`), the
//! orthonormality of `r₁, r₂` gives two linear constraints per view,
//!
//! ```text
//! v₁₂ᵀ b = 0,   (v₁₁ − v₂₂)ᵀ b = 0,   vᵢⱼ = [h₁ᵢh₁ⱼ, h₁ᵢh₂ⱼ + h₂ᵢh₁ⱼ, h₂ᵢh₂ⱼ, h₃ᵢh₁ⱼ + h₁ᵢh₃ⱼ, h₃ᵢh₂ⱼ + h₂ᵢh₃ⱼ, h₃ᵢh₃ⱼ]
//! ```
//!
//! (`hᵢⱼ` the j-th entry of column i), plus `B₁₂ = 0` when the skew is fixed at zero. `b` is the eigenvector of
//! `VᵀV` with the smallest eigenvalue, and `K` follows from Zhang's Appendix B. The homographies are first mapped by
//! `N⁻¹` with `N = [[s, 0, w/2], [0, s, h/2], [0, 0, 1]]`, `s = (w + h)/2`, so that `VᵀV` is well scaled; the result
//! is `K = N K'`.
//!
//! # Fallback
//! The closed form is rejected when it is not a camera (`B` not definite, a focal length not positive, the
//! principal point outside the image, an aspect ratio beyond `MAX_INIT_ASPECT_RATIO` (2)). Then, as OpenCV's
//! `initIntrinsicParams2D`, the principal point is put at the image centre and `a = 1/fx²`, `b = 1/fy²` solve the
//! linear least-squares system of the same two constraints per view on the centred homographies
//! (`h₁ ⊥ h₂` and `(h₁ + h₂) ⊥ (h₁ − h₂)` under `diag(a, b, 1)`). Unlike OpenCV (which takes `|a|`, `|b|`) a
//! non-positive solution is refused: it means the views do not determine the focal length.
//!
//! # Poses
//! `[r₁ r₂ t] = λ K⁻¹ H` with `λ = 2 / (|K⁻¹h₁| + |K⁻¹h₂|)` and its sign chosen so that `t_z > 0`; `r₃ = r₁ × r₂`,
//! and `[r₁ r₂ r₃]` is projected onto SO(3) (Zhang, Appendix C).

use lusar_geometry::rotation::nearest_rotation;
use nalgebra::{
    Isometry3, Matrix2, Matrix3, SMatrix, SVector, SymmetricEigen, Translation3, UnitQuaternion,
    Vector2, Vector3,
};

use crate::error::{CameraError, Result};

/// Largest `fx / fy` (or its inverse) accepted from the closed form; real sensors have square pixels to within a few
/// percent, so a ratio of 2 is a failed closed form, not a camera.
pub(crate) const MAX_INIT_ASPECT_RATIO: f64 = 2.0;

/// Which initialisation produced the camera matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InitMethod {
    /// Zhang's closed form.
    Zhang,
    /// Principal point at the image centre, focal lengths from the homographies (OpenCV's `initCameraMatrix2D`).
    CentredPrincipalPoint,
    /// The caller's intrinsic guess.
    Guess,
}

/// The constraint vector `vᵢⱼ` of Zhang's paper (columns `i`, `j` of `H`, 0-based).
fn v_ij(h: &Matrix3<f64>, i: usize, j: usize) -> SVector<f64, 6> {
    let (a, b) = (h.column(i), h.column(j));
    SVector::<f64, 6>::from_column_slice(&[
        a[0] * b[0],
        a[0] * b[1] + a[1] * b[0],
        a[1] * b[1],
        a[2] * b[0] + a[0] * b[2],
        a[2] * b[1] + a[1] * b[2],
        a[2] * b[2],
    ])
}

/// `N` of the module documentation.
fn pixel_normaliser(width: u32, height: u32) -> Matrix3<f64> {
    let (w, h) = (f64::from(width), f64::from(height));
    let s = 0.5 * (w + h);
    Matrix3::new(
        s,
        0.0,
        0.5 * (w - 1.0),
        0.0,
        s,
        0.5 * (h - 1.0),
        0.0,
        0.0,
        1.0,
    )
}

/// Zhang's closed form; `None` when the result is not a camera (see the module documentation).
pub(crate) fn zhang_camera_matrix(
    homographies: &[Matrix3<f64>],
    width: u32,
    height: u32,
    zero_skew: bool,
) -> Option<Matrix3<f64>> {
    let n = pixel_normaliser(width, height);
    let n_inv = n.try_inverse()?;
    let mut vtv = SMatrix::<f64, 6, 6>::zeros();
    for h in homographies {
        let hn = n_inv * h;
        let hn = hn / hn.norm();
        let a = v_ij(&hn, 0, 1);
        let b = v_ij(&hn, 0, 0) - v_ij(&hn, 1, 1);
        vtv += a * a.transpose() + b * b.transpose();
    }
    if zero_skew {
        let scale = vtv.trace() / 6.0;
        vtv[(1, 1)] += scale;
    }
    let eig = SymmetricEigen::new(vtv);
    let k = (0..6).min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))?;
    let bv = eig.eigenvectors.column(k);
    let (b11, b12, b22, b13, b23, b33) = (bv[0], bv[1], bv[2], bv[3], bv[4], bv[5]);
    let den = b11 * b22 - b12 * b12;
    if !(den.abs() > 0.0 && b11 != 0.0) {
        return None;
    }
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha2 = lambda / b11;
    let beta2 = lambda * b11 / den;
    if !(alpha2 > 0.0 && beta2 > 0.0) {
        return None;
    }
    let (alpha, beta) = (alpha2.sqrt(), beta2.sqrt());
    let gamma = if zero_skew {
        0.0
    } else {
        -b12 * alpha2 * beta / lambda
    };
    let u0 = gamma * v0 / beta - b13 * alpha2 / lambda;
    let kn = Matrix3::new(alpha, gamma, u0, 0.0, beta, v0, 0.0, 0.0, 1.0);
    let k = n * kn;
    let (fx, fy, cx, cy) = (k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)]);
    let ratio = fx / fy;
    let inside =
        cx > -0.5 && cy > -0.5 && cx < f64::from(width) - 0.5 && cy < f64::from(height) - 0.5;
    if !(fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0 && inside)
        || !(ratio < MAX_INIT_ASPECT_RATIO && ratio > 1.0 / MAX_INIT_ASPECT_RATIO)
    {
        return None;
    }
    Some(k)
}

/// Focal lengths with the principal point fixed at `(cx, cy)` (the fallback of the module documentation). With
/// `equal_focal`, one focal length `fx = fy` is fitted.
///
/// Errors ([`CameraError::IllConditioned`]) when the system is singular or gives a non-positive `1/f²`: the views
/// do not determine the focal length (all nearly parallel to the image plane).
pub(crate) fn focal_lengths_at_principal_point(
    homographies: &[Matrix3<f64>],
    cx: f64,
    cy: f64,
    equal_focal: bool,
) -> Result<(f64, f64)> {
    let shift = Matrix3::new(1.0, 0.0, -cx, 0.0, 1.0, -cy, 0.0, 0.0, 1.0);
    let mut ata = Matrix2::zeros();
    let mut atb = Vector2::zeros();
    let mut add = |x: Vector3<f64>, y: Vector3<f64>| {
        // x ⊥ y under diag(a, b, 1): a x₀y₀ + b x₁y₁ = −x₂y₂
        let row = Vector2::new(x[0] * y[0], x[1] * y[1]);
        ata += row * row.transpose();
        atb += row * (-x[2] * y[2]);
    };
    for h in homographies {
        let hs = shift * h;
        let h1: Vector3<f64> = hs.column(0).into_owned();
        let h2: Vector3<f64> = hs.column(1).into_owned();
        let (h1, h2) = (h1 / h1.norm(), h2 / h2.norm());
        add(h1, h2);
        add(h1 + h2, h1 - h2);
    }
    let ill = |why: String| {
        CameraError::IllConditioned(format!(
            "focal length: {why}; the views do not determine it (are they all nearly parallel to the image plane?)"
        ))
    };
    let (a, b) = if equal_focal {
        let s = ata.sum();
        if !(s > 0.0) {
            return Err(ill("the closed-form system is singular".into()));
        }
        let a = atb.sum() / s;
        (a, a)
    } else {
        let det = ata.determinant();
        if !(det.abs() > FOCAL_SYSTEM_MIN_RELATIVE_DET * ata.norm_squared()) {
            return Err(ill(format!(
                "the closed-form system is singular (det {det:.3e})"
            )));
        }
        let x = ata
            .try_inverse()
            .ok_or_else(|| ill("singular system".into()))?
            * atb;
        (x[0], x[1])
    };
    if !(a > 0.0 && b > 0.0) {
        return Err(ill(format!(
            "the closed form gives 1/fx² = {a:.3e}, 1/fy² = {b:.3e} (must be positive)"
        )));
    }
    Ok((1.0 / a.sqrt(), 1.0 / b.sqrt()))
}

/// The relative determinant (`det / |AᵀA|²_F`) of the 2x2 focal system below which it is taken as singular: the two
/// focal lengths are then indistinguishable from the data (a 1e-10 relative determinant leaves ~5 digits).
pub(crate) const FOCAL_SYSTEM_MIN_RELATIVE_DET: f64 = 1e-10;

/// The pose `camera_from_board` from a homography and the camera matrix (see the module documentation).
pub(crate) fn pose_from_homography(k: &Matrix3<f64>, h: &Matrix3<f64>) -> Option<Isometry3<f64>> {
    let m = k.try_inverse()? * h;
    let (m1, m2, m3) = (m.column(0), m.column(1), m.column(2));
    let mut lambda = 2.0 / (m1.norm() + m2.norm());
    if m3[2] * lambda < 0.0 {
        lambda = -lambda;
    }
    let r1 = m1 * lambda;
    let r2 = m2 * lambda;
    let r3 = r1.cross(&r2);
    let t = m3 * lambda;
    let r = nearest_rotation(&Matrix3::from_columns(&[r1, r2, r3]));
    if !(t.iter().all(|v| v.is_finite()) && t.z > 0.0) {
        return None;
    }
    Some(Isometry3::from_parts(
        Translation3::from(t),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}
