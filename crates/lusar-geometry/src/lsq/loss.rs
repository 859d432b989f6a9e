//! Robust loss functions `ρ(s)` of the squared norm `s = |r|²` of one residual block.
//!
//! The cost of a residual block is `½ ρ(|r|²)`. Every loss here has `ρ(s) = s` for small `s`, so a loss only changes
//! blocks whose residual is large compared with its scale parameter; see the module documentation of
//! [`crate::lsq`] for how the solver uses `ρ` and `ρ'`.

use crate::error::{GeometryError, Result};

/// A loss `ρ(s)` applied to the squared norm `s = |r|²` of a residual block.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Loss {
    /// Ordinary least squares: `ρ(s) = s`.
    #[default]
    Squared,
    /// Huber's loss with threshold `δ` (same units as the residual): `ρ(s) = s` for `s ≤ δ²`, else
    /// `2δ√s − δ²`. Quadratic for inliers, linear (influence bounded) beyond `δ`.
    Huber(f64),
    /// Cauchy (Lorentzian) loss with scale `c` (same units as the residual): `ρ(s) = c² ln(1 + s/c²)`.
    /// The influence of a residual falls to zero as it grows, so gross outliers are almost ignored.
    Cauchy(f64),
}

impl Loss {
    /// `(ρ(s), ρ'(s))` for the squared norm `s ≥ 0`.
    pub fn evaluate(&self, s: f64) -> (f64, f64) {
        match *self {
            Loss::Squared => (s, 1.0),
            Loss::Huber(delta) => {
                let d2 = delta * delta;
                if s <= d2 {
                    (s, 1.0)
                } else {
                    let norm = s.sqrt();
                    (2.0 * delta * norm - d2, delta / norm)
                }
            }
            Loss::Cauchy(c) => {
                let c2 = c * c;
                let t = s / c2;
                (c2 * t.ln_1p(), 1.0 / (1.0 + t))
            }
        }
    }

    /// Whether this is the plain squared loss (no reweighting needed).
    pub fn is_squared(&self) -> bool {
        matches!(self, Loss::Squared)
    }

    /// Checks that the scale parameter is positive and finite.
    pub(crate) fn validate(&self) -> Result<()> {
        let scale = match *self {
            Loss::Squared => return Ok(()),
            Loss::Huber(d) => d,
            Loss::Cauchy(c) => c,
        };
        if scale.is_finite() && scale > 0.0 {
            Ok(())
        } else {
            Err(GeometryError::InvalidArgument(format!(
                "loss scale must be positive and finite, got {scale}"
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn derivatives_match_finite_differences() {
        for loss in [Loss::Squared, Loss::Huber(1.5), Loss::Cauchy(0.7)] {
            for s in [0.01, 0.5, 2.0, 9.0, 400.0] {
                let h = 1e-6 * s;
                let d = (loss.evaluate(s + h).0 - loss.evaluate(s - h).0) / (2.0 * h);
                assert_relative_eq!(loss.evaluate(s).1, d, max_relative = 1e-7);
            }
        }
    }

    #[test]
    fn quadratic_near_zero_and_continuous_at_the_huber_threshold() {
        for loss in [Loss::Squared, Loss::Huber(1.5), Loss::Cauchy(0.7)] {
            let (rho, rho1) = loss.evaluate(1e-8);
            assert_relative_eq!(rho, 1e-8, max_relative = 1e-7);
            assert_relative_eq!(rho1, 1.0, max_relative = 1e-7);
        }
        let huber = Loss::Huber(2.0);
        let below = huber.evaluate(4.0 - 1e-12);
        let above = huber.evaluate(4.0 + 1e-12);
        assert_relative_eq!(below.0, above.0, epsilon = 1e-9);
        assert_relative_eq!(below.1, above.1, epsilon = 1e-9);
        // Large residuals are down-weighted: Huber's influence ~ δ/|r|, Cauchy's ~ c²/|r|².
        assert_relative_eq!(huber.evaluate(100.0).1, 0.2, epsilon = 1e-15);
        assert!(Loss::Cauchy(1.0).evaluate(100.0).1 < 0.01);
    }

    #[test]
    fn invalid_scales_are_rejected() {
        assert!(Loss::Huber(0.0).validate().is_err());
        assert!(Loss::Cauchy(f64::NAN).validate().is_err());
        assert!(Loss::Huber(-1.0).validate().is_err());
        assert!(Loss::Cauchy(2.0).validate().is_ok());
    }
}
