//! The chi-square distribution's upper tail, for the focus tests ([`crate::focus_score`]).
//!
//! ## Mathematics
//! For `T ~ χ²(k)`, `P(T > t) = Q(k/2, t/2)` with `Q(a, x) = Γ(a, x) / Γ(a)` the regularised upper incomplete gamma
//! function. `Q` is evaluated as in Press et al., *Numerical Recipes* (3rd ed., §6.2): for `x < a + 1` by the series
//! `P(a, x) = e^{−x} x^a Σₙ xⁿ / Γ(a + n + 1)` (then `Q = 1 − P`), otherwise by the continued fraction of `Γ(a, x)`
//! (modified Lentz). `ln Γ` is Lanczos' approximation (g = 7, 9 terms: ~15 significant digits for `a > 0`).

/// Relative accuracy at which the series and the continued fraction stop.
const EPSILON: f64 = 1e-15;
/// Most terms of the series or the continued fraction: for the degrees of freedom of a frame (a few hundred) both
/// converge in well under 100 terms; the cap only guards against a non-finite input.
const MAX_TERMS: usize = 1000;
/// Smallest magnitude in the modified Lentz recursion (avoids a division by zero).
const TINY: f64 = 1e-300;

/// Lanczos' coefficients for g = 7, n = 9.
const LANCZOS: [f64; 9] = [
    0.999_999_999_999_809_9,
    676.520_368_121_885_1,
    -1_259.139_216_722_402_8,
    771.323_428_777_653_1,
    -176.615_029_162_140_6,
    12.507_343_278_686_905,
    -0.138_571_095_265_720_12,
    9.984_369_578_019_572e-6,
    1.505_632_735_149_311_6e-7,
];

/// `ln Γ(a)` for `a > 0` (Lanczos, with the reflection formula below 0.5).
pub(crate) fn ln_gamma(a: f64) -> f64 {
    if a < 0.5 {
        // Γ(a) Γ(1 − a) = π / sin(πa)
        let pi = std::f64::consts::PI;
        return (pi / (pi * a).sin()).ln() - ln_gamma(1.0 - a);
    }
    let z = a - 1.0;
    let mut s = LANCZOS[0];
    for (i, c) in LANCZOS.iter().enumerate().skip(1) {
        s += c / (z + i as f64);
    }
    let t = z + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (z + 0.5) * t.ln() - t + s.ln()
}

/// The regularised upper incomplete gamma function `Q(a, x)`, `a > 0`, `x ≥ 0` (NaN otherwise).
pub(crate) fn gamma_q(a: f64, x: f64) -> f64 {
    if !(a > 0.0 && x >= 0.0 && a.is_finite()) {
        return f64::NAN;
    }
    if x == 0.0 {
        return 1.0;
    }
    if x.is_infinite() {
        return 0.0;
    }
    let log_prefix = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        // Series for P(a, x).
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..MAX_TERMS {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * EPSILON {
                break;
            }
        }
        (1.0 - sum * log_prefix.exp()).clamp(0.0, 1.0)
    } else {
        // Continued fraction for Γ(a, x) / (e^{−x} x^a), modified Lentz.
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..=MAX_TERMS {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < TINY {
                d = TINY;
            }
            c = b + an / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < EPSILON {
                break;
            }
        }
        (log_prefix.exp() * h).clamp(0.0, 1.0)
    }
}

/// `P(T > t)` for `T ~ χ²(dof)`: the p-value of a chi-square statistic (1 for `t ≤ 0`; NaN for `dof = 0`).
pub fn chi_square_p_value(t: f64, dof: usize) -> f64 {
    if dof == 0 {
        return f64::NAN;
    }
    if t <= 0.0 {
        return 1.0;
    }
    gamma_q(0.5 * dof as f64, 0.5 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_quantiles() {
        // Table values: χ²(1) 0.95 -> 3.841459, χ²(2) 0.999 -> 13.81551, χ²(10) 0.99 -> 23.20925,
        // χ²(100) 0.95 -> 124.3421.
        for (t, k, p) in [
            (3.841_459, 1, 0.05),
            (13.815_51, 2, 0.001),
            (23.209_25, 10, 0.01),
            (124.342_1, 100, 0.05),
        ] {
            let got = chi_square_p_value(t, k);
            assert!(
                (got - p).abs() < 1e-6 * p.max(1e-3) * 10.0,
                "{t} {k}: {got}"
            );
        }
        // χ²(2) has P(T > t) = exp(−t/2) exactly.
        for t in [0.1, 1.0, 5.0, 40.0] {
            assert!((chi_square_p_value(t, 2) - (-t / 2.0f64).exp()).abs() < 1e-13);
        }
        assert_eq!(chi_square_p_value(0.0, 3), 1.0);
        assert!(chi_square_p_value(1.0, 0).is_nan());
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
    }
}
