//! Brown-Conrady lens distortion (the Caltech toolbox's and OpenCV's 5-term model) on normalised coordinates.
//!
//! # Mathematics
//! For an undistorted normalised point `(x, y) = (X/Z, Y/Z)` and `r² = x² + y²`:
//!
//! ```text
//! radial = 1 + k1 r² + k2 r⁴ + k3 r⁶
//! xd = x · radial + 2 p1 x y + p2 (r² + 2 x²)
//! yd = y · radial + p1 (r² + 2 y²) + 2 p2 x y
//! ```
//!
//! (Bouguet, Camera Calibration Toolbox for Matlab, `comp_distortion_oulu.m` / OpenCV `projectPoints`; the
//! coefficient order `k1 k2 p1 p2 k3` is OpenCV's `distCoeffs`, Bouguet's `kc`.)
//!
//! The 2x2 Jacobian with `D = ∂radial/∂r² = k1 + 2 k2 r² + 3 k3 r⁴`:
//!
//! ```text
//! ∂xd/∂x = radial + 2 D x² + 2 p1 y + 6 p2 x      ∂xd/∂y = 2 D x y + 2 p1 x + 2 p2 y
//! ∂yd/∂x = 2 D x y + 2 p1 x + 2 p2 y             ∂yd/∂y = radial + 2 D y² + 6 p1 y + 2 p2 x
//! ```
//!
//! # Valid region
//! The radial part maps the undistorted radius `r` to `r · radial(r²)`, whose derivative is
//! `g(r²) = 1 + 3 k1 r² + 5 k2 r⁴ + 7 k3 r⁶`. Where `g` first reaches zero the mapping folds back: beyond that radius
//! the model no longer describes a lens (two scene directions land on one pixel). [`radial_limit_sq`] finds that first
//! positive root `r²` exactly (by splitting `[0, ∞)` at the roots of `g'` into monotonic pieces and bisecting the one
//! that changes sign), or `f64::INFINITY` when there is none.

use nalgebra::{Matrix2, Matrix2x5, Vector2};

/// Above this normalised r² (r = 1000, i.e. 89.94° off axis) a sign change of `g` is not searched for: rays that far
/// off axis are not imaged by any lens this model describes, so no limit is reported there.
const RADIAL_LIMIT_SEARCH_MAX_R2: f64 = 1.0e6;

/// Bisection steps for the fold radius: 200 halvings of an interval of at most [`RADIAL_LIMIT_SEARCH_MAX_R2`] reach
/// the spacing of adjacent doubles long before; the loop stops early when the midpoint no longer moves.
const RADIAL_LIMIT_BISECTIONS: usize = 200;

/// The five Brown-Conrady distortion coefficients, in OpenCV / Bouguet order `k1, k2, p1, p2, k3`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distortion {
    /// Radial coefficient of r².
    pub k1: f64,
    /// Radial coefficient of r⁴.
    pub k2: f64,
    /// First tangential (decentring) coefficient.
    pub p1: f64,
    /// Second tangential (decentring) coefficient.
    pub p2: f64,
    /// Radial coefficient of r⁶.
    pub k3: f64,
}

/// The distorted point and its Jacobians, as computed by [`Distortion::distort_with_jacobians`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DistortionJacobians {
    /// The distorted normalised point `(xd, yd)`.
    pub distorted: Vector2<f64>,
    /// `∂(xd, yd) / ∂(x, y)`.
    pub d_point: Matrix2<f64>,
    /// `∂(xd, yd) / ∂(k1, k2, p1, p2, k3)`.
    pub d_coefficients: Matrix2x5<f64>,
}

impl Distortion {
    /// No distortion.
    pub const NONE: Distortion = Distortion {
        k1: 0.0,
        k2: 0.0,
        p1: 0.0,
        p2: 0.0,
        k3: 0.0,
    };

    /// The coefficients from an array in OpenCV order `[k1, k2, p1, p2, k3]`.
    pub fn from_array(c: [f64; 5]) -> Self {
        Distortion {
            k1: c[0],
            k2: c[1],
            p1: c[2],
            p2: c[3],
            k3: c[4],
        }
    }

    /// The coefficients as an array in OpenCV order `[k1, k2, p1, p2, k3]`.
    pub fn to_array(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// Whether every coefficient is exactly zero.
    pub fn is_none(&self) -> bool {
        self.to_array().iter().all(|c| *c == 0.0)
    }

    /// The radial factor `1 + k1 r² + k2 r⁴ + k3 r⁶`.
    #[inline]
    pub fn radial(&self, r2: f64) -> f64 {
        1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3))
    }

    /// The distorted normalised point of an undistorted one.
    #[inline]
    pub fn distort(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = self.radial(r2);
        let xy2 = 2.0 * x * y;
        Vector2::new(
            x * radial + self.p1 * xy2 + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + self.p2 * xy2,
        )
    }

    /// The distorted point and its 2x2 Jacobian with respect to the undistorted point.
    #[inline]
    pub fn distort_with_point_jacobian(&self, p: &Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let radial = self.radial(r2);
        let d = self.k1 + r2 * (2.0 * self.k2 + 3.0 * r2 * self.k3);
        let xy2 = 2.0 * x * y;
        let distorted = Vector2::new(
            x * radial + self.p1 * xy2 + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + self.p2 * xy2,
        );
        let off = d * xy2 + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
        let j = Matrix2::new(
            radial + 2.0 * d * x * x + 2.0 * self.p1 * y + 6.0 * self.p2 * x,
            off,
            off,
            radial + 2.0 * d * y * y + 6.0 * self.p1 * y + 2.0 * self.p2 * x,
        );
        (distorted, j)
    }

    /// The distorted point with its Jacobians with respect to the point and to the coefficients `(k1, k2, p1, p2, k3)`.
    #[inline]
    pub(crate) fn distort_with_jacobians(&self, p: &Vector2<f64>) -> DistortionJacobians {
        let (distorted, d_point) = self.distort_with_point_jacobian(p);
        let (x, y) = (p.x, p.y);
        let r2 = x * x + y * y;
        let r4 = r2 * r2;
        let r6 = r4 * r2;
        let xy2 = 2.0 * x * y;
        #[rustfmt::skip]
        let d_coefficients = Matrix2x5::new(
            x * r2, x * r4, xy2,                 r2 + 2.0 * x * x, x * r6,
            y * r2, y * r4, r2 + 2.0 * y * y,    xy2,              y * r6,
        );
        DistortionJacobians {
            distorted,
            d_point,
            d_coefficients,
        }
    }

    /// The derivative of the radial mapping `r ↦ r · radial(r²)` as a function of `s = r²`:
    /// `g(s) = 1 + 3 k1 s + 5 k2 s² + 7 k3 s³`.
    #[inline]
    pub(crate) fn radial_mapping_slope(&self, r2: f64) -> f64 {
        1.0 + r2 * (3.0 * self.k1 + r2 * (5.0 * self.k2 + r2 * 7.0 * self.k3))
    }

    /// The first positive `r²` where the radial mapping stops increasing (see the module documentation), or
    /// `f64::INFINITY` if it increases for all `r² ≤` 1e6.
    pub fn radial_limit_sq(&self) -> f64 {
        radial_limit_sq(self)
    }
}

/// The first positive root of `g(s) = 1 + 3 k1 s + 5 k2 s² + 7 k3 s³` (see the module documentation).
pub fn radial_limit_sq(d: &Distortion) -> f64 {
    // g'(s) = a + b s + c s², whose positive roots split [0, max] into pieces on which g is monotonic.
    let (a, b, c) = (3.0 * d.k1, 10.0 * d.k2, 21.0 * d.k3);
    let mut cuts: Vec<f64> = Vec::with_capacity(4);
    cuts.push(0.0);
    let mut roots = quadratic_roots(c, b, a);
    roots.sort_by(f64::total_cmp);
    for r in roots {
        if r > 0.0 && r < RADIAL_LIMIT_SEARCH_MAX_R2 {
            cuts.push(r);
        }
    }
    cuts.push(RADIAL_LIMIT_SEARCH_MAX_R2);
    let g = |s: f64| d.radial_mapping_slope(s);
    for w in cuts.windows(2) {
        let (mut lo, mut hi) = (w[0], w[1]);
        if g(hi) > 0.0 {
            continue;
        }
        // g(lo) > 0 (g(0) = 1 and no earlier piece changed sign) and g(hi) <= 0: bisect on the monotonic piece.
        for _ in 0..RADIAL_LIMIT_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if g(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        return lo;
    }
    f64::INFINITY
}

/// Real roots of `c s² + b s + a = 0` (any of the coefficients may be zero).
fn quadratic_roots(c: f64, b: f64, a: f64) -> Vec<f64> {
    if c == 0.0 {
        if b == 0.0 {
            return Vec::new();
        }
        return vec![-a / b];
    }
    let disc = b * b - 4.0 * c * a;
    if disc < 0.0 {
        return Vec::new();
    }
    // Numerically stable form (no cancellation between -b and sqrt(disc)).
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        return vec![0.0];
    }
    vec![q / c, a / q]
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn pure_k1_limit_is_one_over_three_k1() {
        // g(s) = 1 + 3 k1 s = 0  at s = -1 / (3 k1)
        let d = Distortion {
            k1: -0.3,
            ..Distortion::NONE
        };
        assert_relative_eq!(d.radial_limit_sq(), 1.0 / 0.9, max_relative = 1e-15);
        assert!(Distortion::NONE.radial_limit_sq().is_infinite());
        assert!(
            Distortion {
                k1: 0.2,
                ..Distortion::NONE
            }
            .radial_limit_sq()
            .is_infinite()
        );
    }

    #[test]
    fn limit_is_first_root_of_slope() {
        let d = Distortion {
            k1: -0.29749,
            k2: 0.14968,
            p1: 0.0,
            p2: 0.0,
            k3: -0.066315,
        };
        let s = d.radial_limit_sq();
        assert!(s.is_finite());
        assert!(d.radial_mapping_slope(s * (1.0 - 1e-9)) > 0.0);
        assert!(d.radial_mapping_slope(s * (1.0 + 1e-9)) <= 0.0);
        // g stays positive on a fine grid below s: s is the first root
        for i in 0..10_000 {
            assert!(d.radial_mapping_slope(s * i as f64 / 10_000.0) > 0.0);
        }
    }

    #[test]
    fn double_root_touching_zero_is_found() {
        // g(s) = (1 - s)² (1 + s) = 1 - s - s² + s³  ⇒  k1 = -1/3, k2 = -1/5, k3 = 1/7: g touches zero at s = 1
        // without changing sign. The module's rule is the first r² where g *reaches* zero (the slope of the radial
        // mapping vanishes there, so undistortion is singular), so the one right answer is s = 1, from below: a
        // double root is located to about sqrt(ε) ≈ 1.5e-8 (g ≈ (1 - s)² drops under rounding there). Reporting
        // no limit (infinity) misses the root.
        let d = Distortion {
            k1: -1.0 / 3.0,
            k2: -1.0 / 5.0,
            p1: 0.0,
            p2: 0.0,
            k3: 1.0 / 7.0,
        };
        let s = d.radial_limit_sq();
        assert!(s <= 1.0 && 1.0 - s < 1e-7, "s = {s}");
    }
}
