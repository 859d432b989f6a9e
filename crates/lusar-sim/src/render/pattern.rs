//! Planar patterns (checkerboards on a surround on a background) and their exact box-filtered means.
//!
//! ## Mathematics
//! A pattern on a plane with coordinates `(x, y)` (mm) is
//!
//! ```text
//! f(x, y) = outside + (surround − outside) · 1_S(x, y) + (m − surround) · 1_R(x, y) + a · 1_R(x, y) · q(x) q(y)
//! ```
//!
//! with `R` the squares' rectangle, `S` the surround's (tape, margin), `m = (dark + bright)/2`, `a = (dark −
//! bright)/2` and the square wave `q(t) = +1` where `floor(t / s)` is even, `−1` elsewhere, so that square
//! `(floor(x/s), floor(y/s))` is dark when the sum of its indices is even (the convention of
//! `lusar_vision::board` and `lusar_vision::strip`: square (0, 0) dark). Every term is a product of a function of
//! `x` and one of `y`, so its mean over an axis-aligned box `[x ± hx] × [y ± hy]` is exact: the mean of an
//! indicator is its overlap length over the box's, and `∫ q = Q(b) − Q(a)` with the triangle wave
//! `Q(t) = r` for `r = t mod 2s ≤ s`, `2s − r` beyond.
//!
//! The renderer chooses the box so that its per-axis variance (`h² / 3`) is that of the pixel footprint (plus the
//! defocus and in-focus blur) mapped onto the plane: exact area sampling for an axis-aligned footprint, a
//! variance-matched approximation for a sheared one.

/// A checkerboard: squares of `square` filling `rect = [x0, x1, y0, y1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checker {
    /// The squares' rectangle `[x0, x1, y0, y1]` (mm).
    pub rect: [f64; 4],
    /// Square side (mm).
    pub square: f64,
    /// Value of the dark squares.
    pub dark: f64,
    /// Value of the bright squares.
    pub bright: f64,
}

/// A planar pattern (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanarPattern {
    /// The checkerboard, if any.
    pub checker: Option<Checker>,
    /// The surround's rectangle and value (tape, white margin), if any.
    pub surround: Option<([f64; 4], f64)>,
    /// Value beyond the surround.
    pub outside: f64,
}

/// Smallest half-width (mm) of a box: keeps the means finite for a degenerate footprint.
const MIN_HALF_WIDTH: f64 = 1e-9;

#[inline]
fn overlap(a: f64, b: f64, lo: f64, hi: f64) -> f64 {
    (b.min(hi) - a.max(lo)).max(0.0)
}

/// `floor(x)` for `|x| < 2⁵³` (the pattern's coordinates in periods are far smaller) without a call into libm,
/// which the baseline x86-64 target needs for `f64::floor`; beyond, `x` itself (already an integer there).
#[inline]
fn floor(x: f64) -> f64 {
    const EXACT: f64 = 9_007_199_254_740_992.0; // 2⁵³
    if !(x.abs() < EXACT) {
        return x;
    }
    let i = x as i64 as f64;
    if i > x { i - 1.0 } else { i }
}

/// `∫₀ᵗ q`, the triangle wave of period `p = 2s`, with `inv_p = 1 / p` (one division per box instead of four;
/// where `t · inv_p` rounds across an integer the wave is at a zero, so either side gives the same value).
#[inline]
fn tri(t: f64, s: f64, inv_p: f64) -> f64 {
    let p = 2.0 * s;
    let r = t - p * floor(t * inv_p);
    if r <= s { r } else { p - r }
}

/// `∫ q` over `[a, b] ∩ [lo, hi]`.
#[inline]
fn wave_integral(a: f64, b: f64, lo: f64, hi: f64, s: f64, inv_p: f64) -> f64 {
    let (a, b) = (a.max(lo), b.min(hi));
    if b <= a {
        0.0
    } else {
        tri(b, s, inv_p) - tri(a, s, inv_p)
    }
}

impl PlanarPattern {
    /// The mean of the pattern over the box `[x − hx, x + hx] × [y − hy, y + hy]`.
    #[inline]
    pub fn box_mean(&self, x: f64, y: f64, hx: f64, hy: f64) -> f64 {
        let hx = hx.max(MIN_HALF_WIDTH);
        let hy = hy.max(MIN_HALF_WIDTH);
        let (ax, bx, ay, by) = (x - hx, x + hx, y - hy, y + hy);
        let (iwx, iwy) = (0.5 / hx, 0.5 / hy);
        let mut v = self.outside;
        let mut base = self.outside;
        if let Some((r, s)) = self.surround {
            let f = overlap(ax, bx, r[0], r[1]) * iwx * overlap(ay, by, r[2], r[3]) * iwy;
            v += (s - self.outside) * f;
            base = s;
        }
        if let Some(c) = &self.checker {
            let r = c.rect;
            let ox = overlap(ax, bx, r[0], r[1]) * iwx;
            if ox > 0.0 {
                let oy = overlap(ay, by, r[2], r[3]) * iwy;
                if oy > 0.0 {
                    let m = 0.5 * (c.dark + c.bright);
                    let a = 0.5 * (c.dark - c.bright);
                    let inv_p = 0.5 / c.square;
                    let qx = wave_integral(ax, bx, r[0], r[1], c.square, inv_p) * iwx;
                    let qy = wave_integral(ay, by, r[2], r[3], c.square, inv_p) * iwy;
                    v += (m - base) * ox * oy + a * qx * qy;
                }
            }
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn board() -> PlanarPattern {
        PlanarPattern {
            checker: Some(Checker {
                rect: [-1.0, 3.0, -1.0, 2.0],
                square: 1.0,
                dark: 0.0,
                bright: 1.0,
            }),
            surround: Some(([-2.0, 4.0, -2.0, 3.0], 0.9)),
            outside: 0.3,
        }
    }

    /// Brute-force mean on a fine grid.
    fn brute(p: &PlanarPattern, x: f64, y: f64, hx: f64, hy: f64) -> f64 {
        let n = 400;
        let mut s = 0.0;
        for i in 0..n {
            for j in 0..n {
                let px = x - hx + (i as f64 + 0.5) / n as f64 * 2.0 * hx;
                let py = y - hy + (j as f64 + 0.5) / n as f64 * 2.0 * hy;
                s += p.box_mean(px, py, 0.0, 0.0);
            }
        }
        s / (n * n) as f64
    }

    #[test]
    fn floor_matches_the_standard_one() {
        for x in [
            -3.5,
            -3.0,
            -2.999_999,
            -0.5,
            -0.0,
            0.0,
            1e-300,
            0.5,
            2.0,
            2.000_001,
            1e15 + 0.5,
            1e300,
            -1e300,
        ] {
            assert_eq!(floor(x), x.floor(), "{x}");
        }
        assert!(floor(f64::NAN).is_nan());
    }

    #[test]
    fn point_values_follow_the_colouring() {
        let p = board();
        assert!((p.box_mean(0.5, 0.5, 1e-6, 1e-6) - 0.0).abs() < 1e-9); // square (0, 0): dark
        assert!((p.box_mean(1.5, 0.5, 1e-6, 1e-6) - 1.0).abs() < 1e-9);
        assert!((p.box_mean(-0.5, -0.5, 1e-6, 1e-6) - 0.0).abs() < 1e-9); // square (-1, -1): dark
        assert!((p.box_mean(3.5, 0.5, 1e-6, 1e-6) - 0.9).abs() < 1e-9); // surround
        assert!((p.box_mean(5.0, 0.5, 1e-6, 1e-6) - 0.3).abs() < 1e-9); // outside
    }

    #[test]
    fn box_means_are_exact() {
        let p = board();
        for &(x, y, hx, hy) in &[
            (0.0, 0.0, 0.3, 0.2),
            (0.9, 1.1, 0.5, 0.7),
            (2.9, 1.9, 0.4, 0.4),
            (3.1, -1.2, 1.3, 0.6),
            (-0.37, 0.81, 0.05, 2.0),
        ] {
            let e = p.box_mean(x, y, hx, hy);
            let b = brute(&p, x, y, hx, hy);
            assert!((e - b).abs() < 5e-3, "{x} {y}: {e} vs {b}");
        }
    }
}
