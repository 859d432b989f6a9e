//! Corresponding-point registration (absolute orientation): rigid, similarity, and weighted.
//!
//! # Mathematics
//! Given points `b_i` in frame `b` and their counterparts `a_i` in frame `a`, with weights `w_i ≥ 0`, find
//! `a_from_b = (R, t)` (and for a similarity, a scale `s`) minimising `Σ w_i |a_i - (s R b_i + t)|²`.
//! With weighted centroids `ā`, `b̄` and the cross-covariance `H = Σ w_i (b_i - b̄)(a_i - ā)ᵀ = U S Vᵀ`, the optimum is
//! `R = V diag(1, 1, d) Uᵀ` with `d = sign det(V Uᵀ)` (Arun, Huang & Blostein 1987, with Umeyama's 1991 reflection
//! correction, so a reflection is never returned), `s = tr(diag(1, 1, d) S) / Σ w_i |b_i - b̄|²` (Umeyama) or `s = 1`,
//! and `t = ā - s R b̄`.
//!
//! # What is returned
//! [`Registration`] holds the transform, the scale, each point's residual distance `|a_i - (s R b_i + t)|` (mm) and
//! their root mean square, the fiducial registration error (FRE). [`expected_tre`] gives Fitzpatrick's prediction of the
//! target registration error at a point from the fiducial localisation error.
//!
//! # Failures
//! Fewer than 3 points (or 3 with positive weight), length mismatch, NaN, negative weights, and point sets whose spread
//! is (nearly) one-dimensional or zero all return a [`GeometryError`]: such configurations do not determine a rotation.

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::error::{GeometryError, Result};

/// Minimum ratio of the second to the first principal spread (square roots of the scatter-matrix eigenvalues) of a
/// point set. Below it the points are treated as collinear: the rotation about their line would be decided by noise at
/// the 1e-6 relative level, i.e. not at all for data given to ~9 significant digits.
pub(crate) const COLLINEARITY_TOLERANCE: f64 = 1e-6;

/// Minimum RMS spread (mm) of a point set about its centroid: below it the points coincide.
pub(crate) const COINCIDENCE_TOLERANCE_MM: f64 = 1e-9;

/// Gauss-Newton polishing steps after the closed form: the first removes the SVD's error, the second confirms.
const POLISH_ITERATIONS: usize = 2;

/// Which transform family to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RegistrationKind {
    /// Rotation and translation.
    Rigid,
    /// Rotation, translation and one isotropic scale.
    Similarity,
}

/// The result of a registration.
#[derive(Debug, Clone, PartialEq)]
pub struct Registration {
    /// The rigid part, mapping `b` coordinates to `a` coordinates: `a ≈ scale · R b + t`.
    pub a_from_b: Isometry3<f64>,
    /// The isotropic scale (exactly 1 for a rigid registration).
    pub scale: f64,
    /// Per-point residual distances `|a_i - (s R b_i + t)|` (mm), in input order.
    pub residuals: Vec<f64>,
    /// The fiducial registration error: RMS of `residuals` (unweighted).
    pub fre: f64,
}

impl Registration {
    /// Maps a point of frame `b` into frame `a` with the fitted transform (including the scale).
    pub fn apply(&self, b: &Point3<f64>) -> Point3<f64> {
        Point3::from(
            self.a_from_b.rotation * (b.coords * self.scale) + self.a_from_b.translation.vector,
        )
    }
}

/// Rigid registration `a_from_b` of corresponding points, all weighted equally.
pub fn register_rigid(b: &[Point3<f64>], a: &[Point3<f64>]) -> Result<Registration> {
    register(b, a, None, RegistrationKind::Rigid)
}

/// Similarity registration (rigid + isotropic scale) of corresponding points, all weighted equally.
pub fn register_similarity(b: &[Point3<f64>], a: &[Point3<f64>]) -> Result<Registration> {
    register(b, a, None, RegistrationKind::Similarity)
}

/// Registration of `b` points onto `a` points with optional per-point weights (e.g. inverse variances).
pub fn register(
    b: &[Point3<f64>],
    a: &[Point3<f64>],
    weights: Option<&[f64]>,
    kind: RegistrationKind,
) -> Result<Registration> {
    if a.len() != b.len() {
        return Err(GeometryError::LengthMismatch {
            what: "registration point sets",
            left: b.len(),
            right: a.len(),
        });
    }
    let n = a.len();
    let ones;
    let w: &[f64] = match weights {
        Some(w) => {
            if w.len() != n {
                return Err(GeometryError::LengthMismatch {
                    what: "registration weights",
                    left: w.len(),
                    right: n,
                });
            }
            w
        }
        None => {
            ones = vec![1.0; n];
            &ones
        }
    };
    for (i, (pa, pb)) in a.iter().zip(b).enumerate() {
        if !pa
            .coords
            .iter()
            .chain(pb.coords.iter())
            .all(|x| x.is_finite())
        {
            return Err(GeometryError::NonFinite {
                what: "registration points",
                index: i,
            });
        }
    }
    if let Some((i, bad)) = w
        .iter()
        .enumerate()
        .find(|(_, x)| !x.is_finite() || **x < 0.0)
    {
        return Err(GeometryError::InvalidWeight(format!("weight {i} is {bad}")));
    }
    let used = w.iter().filter(|x| **x > 0.0).count();
    if used < 3 {
        return Err(GeometryError::TooFew {
            what: "points with positive weight",
            needed: 3,
            got: used,
        });
    }
    let wsum: f64 = w.iter().sum();
    let centroid = |p: &[Point3<f64>]| -> Vector3<f64> {
        p.iter()
            .zip(w)
            .fold(Vector3::zeros(), |acc, (q, wi)| acc + q.coords * *wi)
            / wsum
    };
    let ca = centroid(a);
    let cb = centroid(b);
    let mut h = Matrix3::zeros();
    let mut sb = Matrix3::zeros();
    let mut sa = Matrix3::zeros();
    let mut var_b = 0.0;
    for ((pa, pb), wi) in a.iter().zip(b).zip(w) {
        let da = pa.coords - ca;
        let db = pb.coords - cb;
        h += db * da.transpose() * *wi;
        sb += db * db.transpose() * *wi;
        sa += da * da.transpose() * *wi;
        var_b += db.norm_squared() * *wi;
    }
    check_spread("frame-b points", &sb, wsum)?;
    if kind == RegistrationKind::Similarity {
        check_spread("frame-a points", &sa, wsum)?;
    }
    let svd = h.svd(true, true);
    let (u, v_t) = match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => (u, v_t),
        _ => {
            return Err(GeometryError::Numerical(
                "SVD of the cross-covariance failed".into(),
            ));
        }
    };
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let fix = Vector3::new(1.0, 1.0, d);
    let r = v * Matrix3::from_diagonal(&fix) * u.transpose();
    let scale = match kind {
        RegistrationKind::Rigid => 1.0,
        RegistrationKind::Similarity => {
            let s = svd.singular_values.component_mul(&fix).sum() / var_b;
            if !(s > 0.0 && s.is_finite()) {
                return Err(GeometryError::Degenerate(format!(
                    "similarity scale is {s}"
                )));
            }
            s
        }
    };
    // Polish: Gauss-Newton steps on the rotation (and the scale) take the SVD's answer, accurate to ~1e-12
    // relative for nearly collinear sets, to the rounding level of the data.
    let mut r = r;
    let mut scale = scale;
    for _ in 0..POLISH_ITERATIONS {
        let mut lhs = Matrix3::zeros();
        let mut rhs = Vector3::zeros();
        for ((pa, pb), wi) in a.iter().zip(b).zip(w) {
            let db = pb.coords - cb;
            let e = r * db * scale - (pa.coords - ca);
            lhs += (Matrix3::identity() * db.norm_squared() - db * db.transpose())
                * (*wi * scale * scale);
            rhs -= db.cross(&(r.transpose() * e)) * (*wi * scale);
        }
        let Some(step) = lhs.try_inverse().map(|inv| inv * rhs) else {
            break;
        };
        r *= crate::rotation::rotation_from_vector(&step).matrix();
        if kind == RegistrationKind::Similarity {
            let num: f64 = a
                .iter()
                .zip(b)
                .zip(w)
                .map(|((pa, pb), wi)| (pa.coords - ca).dot(&(r * (pb.coords - cb))) * *wi)
                .sum();
            scale = num / var_b;
        }
    }
    let rot = UnitQuaternion::from_matrix(&r);
    let t = ca - rot * (cb * scale);
    let out = Registration {
        a_from_b: Isometry3::from_parts(Translation3::from(t), rot),
        scale,
        residuals: Vec::new(),
        fre: 0.0,
    };
    let residuals: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(pa, pb)| (pa - out.apply(pb)).norm())
        .collect();
    let fre = (residuals.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    Ok(Registration {
        residuals,
        fre,
        ..out
    })
}

/// Rejects point sets that are coincident or collinear (see [`COLLINEARITY_TOLERANCE`]).
fn check_spread(what: &str, scatter: &Matrix3<f64>, wsum: f64) -> Result<()> {
    let eig = scatter.symmetric_eigenvalues();
    let mut e: Vec<f64> = eig.iter().map(|x| x.max(0.0)).collect();
    e.sort_by(|x, y| y.total_cmp(x));
    let spread0 = (e[0] / wsum).sqrt();
    if spread0 < COINCIDENCE_TOLERANCE_MM {
        return Err(GeometryError::Degenerate(format!(
            "{what} coincide (spread {spread0:.3e} mm)"
        )));
    }
    let ratio = (e[1] / e[0]).sqrt();
    if ratio < COLLINEARITY_TOLERANCE {
        return Err(GeometryError::Degenerate(format!(
            "{what} are collinear (spread ratio {ratio:.3e}): the rotation about their line is not determined"
        )));
    }
    Ok(())
}

/// Fitzpatrick's expected target registration error (RMS, mm) at `target` for a rigid registration on `fiducials`
/// with RMS fiducial localisation error `fle_rms` (the 3D RMS, i.e. `sqrt(3) σ` for isotropic per-axis noise `σ`):
///
/// ```text
/// ⟨TRE²(r)⟩ ≈ FLE² / N · (1 + 1/3 Σ_k d_k² / f_k²)
/// ```
///
/// where `d_k` is the distance of the target from principal axis `k` of the fiducial configuration and `f_k` the RMS
/// distance of the fiducials from that axis (Fitzpatrick, West & Maurer, IEEE TMI 17(5), 1998, eq. 46).
pub fn expected_tre(fiducials: &[Point3<f64>], target: &Point3<f64>, fle_rms: f64) -> Result<f64> {
    let n = fiducials.len();
    if n < 3 {
        return Err(GeometryError::TooFew {
            what: "fiducials",
            needed: 3,
            got: n,
        });
    }
    let c = fiducials
        .iter()
        .fold(Vector3::zeros(), |acc, p| acc + p.coords)
        / n as f64;
    let mut scatter = Matrix3::zeros();
    for p in fiducials {
        let d = p.coords - c;
        scatter += d * d.transpose();
    }
    check_spread("fiducials", &scatter, n as f64)?;
    let eig = scatter.symmetric_eigen();
    let r = target.coords - c;
    let mut sum = 0.0;
    for k in 0..3 {
        let axis = eig.eigenvectors.column(k);
        // distance of the target from axis k
        let along = axis.dot(&r);
        let d2 = r.norm_squared() - along * along;
        // mean squared distance of fiducials from axis k = sum of the other two eigenvalues / N
        let f2 = (eig.eigenvalues.sum() - eig.eigenvalues[k]) / n as f64;
        sum += d2 / f2;
    }
    Ok((fle_rms * fle_rms / n as f64 * (1.0 + sum / 3.0)).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn sample() -> Vec<Point3<f64>> {
        vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(10.0, 0.0, 0.0),
            Point3::new(0.0, 20.0, 0.0),
            Point3::new(3.0, 4.0, 15.0),
        ]
    }

    #[test]
    fn recovers_a_known_similarity() {
        let b = sample();
        let truth = Isometry3::new(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.3, -0.2, 2.9));
        let a: Vec<_> = b
            .iter()
            .map(|p| truth * Point3::from(p.coords * 2.5))
            .collect();
        let reg = register_similarity(&b, &a).unwrap();
        assert_relative_eq!(reg.scale, 2.5, epsilon = 1e-12);
        assert_relative_eq!(
            reg.a_from_b.to_homogeneous(),
            truth.to_homogeneous(),
            epsilon = 1e-10
        );
        assert!(reg.fre < 1e-10);
    }

    #[test]
    fn never_returns_a_reflection() {
        // a mirrored copy: the best rotation is not the reflection
        let b = sample();
        let a: Vec<_> = b.iter().map(|p| Point3::new(p.x, p.y, -p.z)).collect();
        let reg = register_rigid(&b, &a).unwrap();
        assert_relative_eq!(
            reg.a_from_b
                .rotation
                .to_rotation_matrix()
                .matrix()
                .determinant(),
            1.0,
            epsilon = 1e-12
        );
        assert!(reg.fre > 1.0);
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let line: Vec<_> = (0..5)
            .map(|i| Point3::new(i as f64, 2.0 * i as f64, 0.0))
            .collect();
        assert!(matches!(
            register_rigid(&line, &line),
            Err(GeometryError::Degenerate(_))
        ));
        let same = vec![Point3::new(1.0, 1.0, 1.0); 4];
        assert!(matches!(
            register_rigid(&same, &same),
            Err(GeometryError::Degenerate(_))
        ));
        let two = &sample()[..2];
        assert!(matches!(
            register_rigid(two, two),
            Err(GeometryError::TooFew { .. })
        ));
        let mut nan = sample();
        nan[2].y = f64::NAN;
        assert!(matches!(
            register_rigid(&nan, &sample()),
            Err(GeometryError::NonFinite { index: 2, .. })
        ));
        assert!(matches!(
            register_rigid(&sample(), &sample()[..3]),
            Err(GeometryError::LengthMismatch { .. })
        ));
        let w = [1.0, -1.0, 1.0, 1.0];
        assert!(matches!(
            register(&sample(), &sample(), Some(&w), RegistrationKind::Rigid),
            Err(GeometryError::InvalidWeight(_))
        ));
        let w = [1.0, 0.0, 0.0, 1.0];
        assert!(matches!(
            register(&sample(), &sample(), Some(&w), RegistrationKind::Rigid),
            Err(GeometryError::TooFew { .. })
        ));
    }

    #[test]
    fn zero_weight_points_are_ignored() {
        let b = sample();
        let truth = Isometry3::new(Vector3::new(5.0, 0.0, -1.0), Vector3::new(0.1, 0.2, 0.3));
        let mut a: Vec<_> = b.iter().map(|p| truth * p).collect();
        a.push(Point3::new(1000.0, 0.0, 0.0));
        let mut b2 = b.clone();
        b2.push(Point3::new(0.0, 0.0, 0.0));
        let w = [1.0, 1.0, 1.0, 1.0, 0.0];
        let reg = register(&b2, &a, Some(&w), RegistrationKind::Rigid).unwrap();
        assert_relative_eq!(
            reg.a_from_b.to_homogeneous(),
            truth.to_homogeneous(),
            epsilon = 1e-10
        );
        assert!(reg.residuals[4] > 900.0);
    }
}
