//! Row-major conversion of nalgebra matrices (nalgebra stores and serialises column-major; files are row-major) and
//! the checks shared by the readers.

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Rotation3, SMatrix, UnitQuaternion};

use crate::intrinsics::CameraModel;
use crate::rectify::Rectification;

/// Largest accepted `‖RᵀR - I‖` (max element) of a rotation read from a file. Our writers and OpenCV's write 16-17
/// significant digits (orthonormal to ~1e-16); 1e-6 also accepts files rounded to 7 digits by hand or by other tools,
/// while anything that is not a rotation (a transposed K, a scaled matrix) is off by far more.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// The rows of a matrix, as nested arrays.
pub(crate) fn to_rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> [[f64; C]; R] {
    let mut out = [[0.0; C]; R];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = m[(r, c)];
        }
    }
    out
}

/// A matrix from its rows.
pub fn from_rows<const R: usize, const C: usize>(rows: &[[f64; C]; R]) -> SMatrix<f64, R, C> {
    SMatrix::from_fn(|r, c| rows[r][c])
}

/// The elements of a matrix in row-major order.
pub fn row_major<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<f64> {
    to_rows(m).iter().flatten().copied().collect()
}

/// A rotation from a matrix that must be orthonormal with determinant +1 (within [`ROTATION_TOLERANCE`]); the
/// elements are kept as they are (no re-orthonormalisation, so a file's matrix reads back bit for bit).
pub(crate) fn checked_rotation(m: &Matrix3<f64>) -> std::result::Result<Rotation3<f64>, String> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err("non-finite element".into());
    }
    let off = (m.transpose() * m - Matrix3::identity()).abs().max();
    if off > ROTATION_TOLERANCE || (m.determinant() - 1.0).abs() > ROTATION_TOLERANCE {
        return Err(format!(
            "not a rotation: max |RᵀR - I| = {off:.3e}, det = {:.9} (tolerance {ROTATION_TOLERANCE:e})",
            m.determinant()
        ));
    }
    Ok(Rotation3::from_matrix_unchecked(*m))
}

/// A unit quaternion from `[w, x, y, z]` whose norm must be 1 within [`ROTATION_TOLERANCE`], kept as written.
pub(crate) fn checked_quaternion(
    wxyz: &[f64; 4],
) -> std::result::Result<UnitQuaternion<f64>, String> {
    let q = nalgebra::Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
    if !(q.norm() - 1.0).abs().le(&ROTATION_TOLERANCE) {
        return Err(format!("quaternion norm {} is not 1", q.norm()));
    }
    Ok(UnitQuaternion::new_unchecked(q))
}

/// `[w, x, y, z]` of a unit quaternion.
pub(crate) fn quaternion_wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

/// The parts of a rectification as files hold them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RectificationParts {
    /// `R1` (rectified_from_left).
    pub r1: Matrix3<f64>,
    /// `R2` (rectified_from_right).
    pub r2: Matrix3<f64>,
    /// `P1`.
    pub p1: Matrix3x4<f64>,
    /// `P2`.
    pub p2: Matrix3x4<f64>,
    /// `Q`.
    pub q: Matrix4<f64>,
    /// `T'x`, if the file has it; otherwise `P2[0][3] / P2[0][0]`.
    pub rectified_tx: Option<f64>,
    /// Rectified image size.
    pub size: (u32, u32),
}

/// A [`Rectification`] of these cameras from its parts; the error says which part is wrong.
pub(crate) fn rectification_from_parts(
    left: &CameraModel,
    right: &CameraModel,
    parts: &RectificationParts,
) -> std::result::Result<Rectification, (&'static str, String)> {
    let r1 = checked_rotation(&parts.r1).map_err(|e| ("R1", e))?;
    let r2 = checked_rotation(&parts.r2).map_err(|e| ("R2", e))?;
    for (key, m) in [("P1", &parts.p1), ("P2", &parts.p2)] {
        if m.iter().any(|v| !v.is_finite()) || !(m[(0, 0)] > 0.0) {
            return Err((
                key,
                "non-finite, or P[0][0] (the focal length) not positive".into(),
            ));
        }
    }
    if parts.q.iter().any(|v| !v.is_finite()) {
        return Err(("Q", "non-finite element".into()));
    }
    let rectified_tx = parts
        .rectified_tx
        .unwrap_or(parts.p2[(0, 3)] / parts.p2[(0, 0)]);
    if !rectified_tx.is_finite() || rectified_tx == 0.0 {
        return Err((
            "P2",
            format!("rectified baseline {rectified_tx} is zero or not finite"),
        ));
    }
    if parts.size.0 == 0 || parts.size.1 == 0 {
        return Err(("image size", "zero".into()));
    }
    Ok(Rectification {
        left: left.clone(),
        right: right.clone(),
        rectified_from_left: r1,
        rectified_from_right: r2,
        new_k: parts.p1.fixed_view::<3, 3>(0, 0).into_owned(),
        p1: parts.p1,
        p2: parts.p2,
        q: parts.q,
        rectified_tx,
        width: parts.size.0,
        height: parts.size.1,
    })
}
