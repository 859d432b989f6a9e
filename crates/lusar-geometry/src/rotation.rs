//! Rotations: rotation vectors (Rodrigues), their Jacobians, and Tait-Bryan (Euler) angles.
//!
//! # Mathematics
//! A rotation vector `w` (OpenCV's `rvec`, the Caltech toolbox's `omc`) encodes the rotation by the angle
//! `θ = |w|` about the unit axis `w / θ`. Its rotation matrix is Rodrigues' formula
//!
//! ```text
//! R(w) = I + sin θ / θ · [w]× + (1 - cos θ) / θ² · [w]×²
//! ```
//!
//! with `[w]×` the cross-product matrix. Derivatives of a rotated point are taken with respect to `w` itself (not a
//! local perturbation), so the covariance of `w` reported by a solver is the covariance of the vector written to files:
//!
//! ```text
//! ∂(R(w) p) / ∂w = -[R(w) p]× · J_l(w),
//! J_l(w) = I + (1 - cos θ) / θ² · [w]× + (θ - sin θ) / θ³ · [w]×²
//! ```
//!
//! `J_l` is the left Jacobian of SO(3): `R(w + δ) ≈ R(J_l(w) δ) R(w)`.
//!
//! # Euler angles
//! [`EulerOrder`] names the axis sequence of *intrinsic* rotations: `EulerOrder::Zyx` with angles `(a, b, c)` is
//! `R = Rz(a) · Ry(b) · Rx(c)` (rotate about z, then about the new y, then about the newest x), which is the same
//! matrix as extrinsic rotations about x by `c`, then y by `b`, then z by `a`. Angles are in radians.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use crate::error::{GeometryError, Result};

/// Below this angle (radians) the series expansions of the Rodrigues coefficients are used: the closed forms lose
/// all precision there (`1 - cos θ` cancels), while the series' truncation error (θ⁴/720) is below 1e-19.
const SMALL_ANGLE: f64 = 1e-4;

/// Cosine of the middle Euler angle below which the decomposition is treated as gimbal-locked: the first and last
/// angles are then not separately determined and the last is set to zero. `1e-12` keeps full precision elsewhere.
const GIMBAL_LOCK_COS: f64 = 1e-12;

/// Tolerance on `|RᵀR - I|` (max element) and `|det R - 1|` when a matrix from outside is accepted as a rotation.
/// Files written with 9 significant digits are orthonormal to ~1e-9; anything worse than 1e-6 is not a rotation.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// The cross-product (skew-symmetric) matrix `[v]×`, so that `[v]× u = v × u`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The rotation of a rotation vector (Rodrigues' formula).
pub fn rotation_from_vector(w: &Vector3<f64>) -> Rotation3<f64> {
    let theta2 = w.norm_squared();
    let theta = theta2.sqrt();
    let (a, b) = if theta < SMALL_ANGLE {
        (1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0)
    } else {
        (theta.sin() / theta, (1.0 - theta.cos()) / theta2)
    };
    let k = skew(w);
    Rotation3::from_matrix_unchecked(Matrix3::identity() + k * a + k * k * b)
}

/// The rotation vector of a rotation, with angle in `[0, π]`.
///
/// Accurate to machine precision everywhere, including near the identity and near half turns (where the antisymmetric
/// part vanishes and the axis is taken from the symmetric part instead).
pub fn vector_from_rotation(r: &Rotation3<f64>) -> Vector3<f64> {
    let m = r.matrix();
    let cos_theta = ((m.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    // 2 sin θ · axis = vee(R - Rᵀ)
    let v = Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    );
    let sin_theta = 0.5 * v.norm();
    let theta = sin_theta.atan2(cos_theta);
    if theta < SMALL_ANGLE {
        // θ / sin θ ≈ 1 + θ²/6
        return v * (0.5 * (1.0 + theta * theta / 6.0));
    }
    if cos_theta > -0.5 {
        return v * (0.5 * theta / sin_theta);
    }
    // Near a half turn: R + Rᵀ - 2 cos θ I = 2 (1 - cos θ) a aᵀ. Take the best-conditioned column.
    let s = m + m.transpose() - Matrix3::identity() * (2.0 * cos_theta);
    let mut best = 0;
    for i in 1..3 {
        if s[(i, i)] > s[(best, best)] {
            best = i;
        }
    }
    let mut axis: Vector3<f64> = s.column(best).into_owned();
    let n = axis.norm();
    if n == 0.0 {
        return Vector3::zeros();
    }
    axis /= n;
    // Choose the sign of the axis that agrees with the antisymmetric part (sin θ ≥ 0).
    if axis.dot(&v) < 0.0 {
        axis = -axis;
    }
    axis * theta
}

/// The left Jacobian of SO(3), `J_l(w)`, with `R(w + δ) ≈ R(J_l(w) δ) · R(w)`.
pub fn left_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = w.norm_squared();
    let theta = theta2.sqrt();
    let (b, c) = if theta < SMALL_ANGLE {
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        (
            (1.0 - theta.cos()) / theta2,
            (theta - theta.sin()) / (theta2 * theta),
        )
    };
    let k = skew(w);
    Matrix3::identity() + k * b + k * k * c
}

/// `R(w)` and `J_l(w)` together, sharing one evaluation of the trigonometric coefficients.
pub(crate) fn rotation_and_left_jacobian(w: &Vector3<f64>) -> (Rotation3<f64>, Matrix3<f64>) {
    let theta2 = w.norm_squared();
    let theta = theta2.sqrt();
    let (a, b, c) = if theta < SMALL_ANGLE {
        (
            1.0 - theta2 / 6.0,
            0.5 - theta2 / 24.0,
            1.0 / 6.0 - theta2 / 120.0,
        )
    } else {
        let (sin, cos) = theta.sin_cos();
        (
            sin / theta,
            (1.0 - cos) / theta2,
            (theta - sin) / (theta2 * theta),
        )
    };
    let k = skew(w);
    let k2 = k * k;
    let r = Rotation3::from_matrix_unchecked(Matrix3::identity() + k * a + k2 * b);
    (r, Matrix3::identity() + k * b + k2 * c)
}

/// `R(w) p` and its 3x3 Jacobian with respect to the rotation vector `w`.
pub fn rotate_with_jacobian(w: &Vector3<f64>, p: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let (r, jl) = rotation_and_left_jacobian(w);
    let rp = r * p;
    (rp, -skew(&rp) * jl)
}

/// Accepts a 3x3 matrix from outside (a file, a user) as a rotation if it is orthonormal with determinant +1 within
/// [`ROTATION_TOLERANCE`], and returns the nearest exact rotation (by SVD). Reflections are rejected.
pub fn rotation_from_matrix_checked(m: &Matrix3<f64>) -> Result<Rotation3<f64>> {
    if m.iter().any(|x| !x.is_finite()) {
        return Err(GeometryError::NonFinite {
            what: "rotation matrix",
            index: 0,
        });
    }
    let orth = (m.transpose() * m - Matrix3::identity()).amax();
    let det = m.determinant();
    if orth > ROTATION_TOLERANCE || (det - 1.0).abs() > ROTATION_TOLERANCE {
        return Err(GeometryError::NotARotation(format!(
            "max |RᵀR - I| = {orth:.3e}, det = {det:.9}"
        )));
    }
    Ok(nearest_rotation(m))
}

/// The rotation nearest to `m` in the Frobenius norm (the orthogonal Procrustes solution), with det = +1.
pub fn nearest_rotation(m: &Matrix3<f64>) -> Rotation3<f64> {
    let svd = m.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => {
            let d = (u * v_t).determinant().signum();
            let fix = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d));
            Rotation3::from_matrix_unchecked(u * fix * v_t)
        }
        _ => Rotation3::identity(),
    }
}

/// The angle (radians, in `[0, π]`) of the rotation taking `a` to `b`.
pub fn angle_between(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    vector_from_rotation(&(a.inverse() * b)).norm()
}

/// The axis sequence of intrinsic Tait-Bryan angles; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EulerOrder {
    /// `R = Rx(a) Ry(b) Rz(c)`.
    Xyz,
    /// `R = Rx(a) Rz(b) Ry(c)`.
    Xzy,
    /// `R = Ry(a) Rx(b) Rz(c)`.
    Yxz,
    /// `R = Ry(a) Rz(b) Rx(c)`.
    Yzx,
    /// `R = Rz(a) Rx(b) Ry(c)`.
    Zxy,
    /// `R = Rz(a) Ry(b) Rx(c)`: yaw, pitch, roll (the aerospace convention).
    Zyx,
}

impl EulerOrder {
    fn axes(self) -> (usize, usize, usize) {
        match self {
            EulerOrder::Xyz => (0, 1, 2),
            EulerOrder::Xzy => (0, 2, 1),
            EulerOrder::Yxz => (1, 0, 2),
            EulerOrder::Yzx => (1, 2, 0),
            EulerOrder::Zxy => (2, 0, 1),
            EulerOrder::Zyx => (2, 1, 0),
        }
    }
}

fn axis_rotation(axis: usize, angle: f64) -> Rotation3<f64> {
    let mut v = Vector3::zeros();
    v[axis] = 1.0;
    Rotation3::from_axis_angle(&Unit::new_unchecked(v), angle)
}

/// The rotation `R_i(a) R_j(b) R_k(c)` of Euler angles `[a, b, c]` (radians) in the given order.
pub fn rotation_from_euler(order: EulerOrder, angles: [f64; 3]) -> Rotation3<f64> {
    let (i, j, k) = order.axes();
    axis_rotation(i, angles[0]) * axis_rotation(j, angles[1]) * axis_rotation(k, angles[2])
}

/// The Euler angles `[a, b, c]` (radians) of a rotation in the given order, with `b` in `[-π/2, π/2]` and `a`, `c` in
/// `(-π, π]`. At gimbal lock (`|cos b| < 1e-12`) `c` is set to 0 and `a` absorbs the whole free rotation.
pub fn euler_from_rotation(order: EulerOrder, r: &Rotation3<f64>) -> [f64; 3] {
    let (i, j, k) = order.axes();
    let m = r.matrix();
    // +1 for cyclic sequences (xyz, yzx, zxy), -1 for the others.
    let s = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
    let sin_b = (s * m[(i, k)]).clamp(-1.0, 1.0);
    let cos_b = (m[(i, i)].powi(2) + m[(i, j)].powi(2)).sqrt();
    // atan2 keeps full precision near ±π/2, where asin does not.
    let b = sin_b.atan2(cos_b);
    if cos_b < GIMBAL_LOCK_COS {
        let a = (s * m[(k, j)]).atan2(m[(j, j)]);
        return [a, b, 0.0];
    }
    let a = (-s * m[(j, k)]).atan2(m[(k, k)]);
    let c = (-s * m[(i, j)]).atan2(m[(i, i)]);
    [a, b, c]
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn exp_log_round_trip_including_small_and_half_turns() {
        for w in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1e-9, -2e-9, 3e-10),
            Vector3::new(3e-5, 1e-5, -2e-5),
            Vector3::new(0.3, -1.2, 0.7),
            Vector3::new(0.0, 0.0, std::f64::consts::PI - 1e-9),
            Vector3::new(1.0, 1.0, 1.0).normalize() * (std::f64::consts::PI - 1e-7),
        ] {
            let r = rotation_from_vector(&w);
            let back = vector_from_rotation(&r);
            assert_relative_eq!(back, w, epsilon = 1e-9);
            let ours = r.matrix();
            let theirs = Rotation3::new(w);
            assert_relative_eq!(*ours, *theirs.matrix(), epsilon = 1e-14);
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let p = Vector3::new(0.4, -1.3, 2.2);
        for w in [
            Vector3::new(0.3, -1.2, 0.7),
            Vector3::new(1e-6, 2e-6, -1e-6),
            Vector3::zeros(),
        ] {
            let (_, j) = rotate_with_jacobian(&w, &p);
            let h = 1e-6;
            for c in 0..3 {
                let mut wp = w;
                wp[c] += h;
                let mut wm = w;
                wm[c] -= h;
                let d = (rotation_from_vector(&wp) * p - rotation_from_vector(&wm) * p) / (2.0 * h);
                assert_relative_eq!(j.column(c).into_owned(), d, epsilon = 1e-8);
            }
        }
    }

    #[test]
    fn euler_round_trip_every_order() {
        for order in [
            EulerOrder::Xyz,
            EulerOrder::Xzy,
            EulerOrder::Yxz,
            EulerOrder::Yzx,
            EulerOrder::Zxy,
            EulerOrder::Zyx,
        ] {
            let angles = [0.4, -0.3, 1.1];
            let r = rotation_from_euler(order, angles);
            let back = euler_from_rotation(order, &r);
            for (x, y) in back.iter().zip(angles) {
                assert_relative_eq!(*x, y, epsilon = 1e-12);
            }
            // gimbal lock still reproduces the rotation
            let locked = rotation_from_euler(order, [0.4, std::f64::consts::FRAC_PI_2, 0.3]);
            let e = euler_from_rotation(order, &locked);
            assert!(angle_between(&rotation_from_euler(order, e), &locked) < 1e-7);
        }
    }

    #[test]
    fn reflections_are_not_rotations() {
        let m = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        assert!(matches!(
            rotation_from_matrix_checked(&m),
            Err(GeometryError::NotARotation(_))
        ));
        let ok = rotation_from_matrix_checked(Rotation3::new(Vector3::new(0.1, 0.2, 0.3)).matrix());
        assert!(ok.is_ok());
    }
}
