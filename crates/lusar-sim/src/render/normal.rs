//! Cheap, deterministic standard-normal draws for the sensor noise: a counter-based generator and a tabulated
//! inverse CDF.
//!
//! ## Generator
//! A row of noise has a 64-bit key (the sensor takes it from `ChaCha8Rng::seed_from_u64(seed)` on stream `v` for
//! row `v`). Draw `u` of the row is SplitMix64's output function (Steele, Lea & Flood, "Fast splittable
//! pseudorandom number generators", OOPSLA 2014; the finaliser of `java.util.SplittableRandom`) applied to
//! `key + (u + 1) γ`, `γ = 0x9e37_79b9_7f4a_7c15`: the `u + 1`-th output of a SplitMix64 generator started at
//! `key`, which passes BigCrush. A draw depends only on `(key, u)`, so no state is carried along the row and the
//! result does not depend on the order of evaluation or the number of threads.
//!
//! ## Inverse CDF
//! A 64-bit word `x` gives `p = x / 2⁶⁴` uniform in `[0, 1)` and `z = Φ⁻¹(p)`. The top `CELL_BITS` bits pick one
//! of `N = 2^CELL_BITS` equal-probability cells `[i/N, (i+1)/N)`, the next 32 bits the position `f` inside it,
//! and `z = T_i + f (T_{i+1} − T_i)` with `T_i = Φ⁻¹(i/N)` tabulated once. In the two outermost cells on each side,
//! where `Φ⁻¹` is unbounded or steep, `z = Φ⁻¹(p)` is evaluated directly with `p` from 52 bits.
//! `Φ⁻¹` is Acklam's rational approximation (P. J. Acklam, "An algorithm for computing the inverse normal
//! cumulative distribution function", 2003; relative error < 1.15e-9, checked against Python's
//! `statistics.NormalDist.inv_cdf`).
//!
//! ## Accuracy
//! Linear interpolation errs by at most `h² / 8 · max |Φ⁻¹''|` in a cell of width `h = 1/N`, with
//! `Φ⁻¹''(p) = z / φ(z)²`: 5e-6 σ for `|z| < 2`, 0.008 σ at worst (in the third cell from either end, `|z| ≈ 3.3`,
//! reached by 1 draw in 2000), below `MAX_TABLE_ERROR_SIGMA` (tested). Moving a draw by `δ` moves its CDF by
//! `φ(z) δ`, so the drawn distribution's CDF is within 2e-5 of `Φ` everywhere. The sensor's noise has σ below 2.9 grey
//! levels (paper preset: 0.4 at black, 1.3 at the background, 2.9 at white), so a draw is off by < 0.03 grey levels in the worst cell and by < 2e-5 grey levels in 95 % of
//! draws: far below the 8-bit quantisation step (1 grey level) the image is rounded to.

use std::sync::OnceLock;

/// Bits of the word that pick the cell: 4096 cells, a 32 KiB table of `f64` that stays in the L1 cache.
pub(crate) const CELL_BITS: u32 = 12;
/// Cells at each end where `Φ⁻¹` is computed directly (the interpolation error grows as `1 / φ(z)²` there).
const DIRECT_CELLS: usize = 2;
/// Bound on `|z_table − Φ⁻¹(p)|` (σ) over all `p` (tested on a fine grid; the analysis gives 0.008).
#[cfg(test)]
pub(crate) const MAX_TABLE_ERROR_SIGMA: f64 = 0.01;

const CELLS: usize = 1 << CELL_BITS;
/// SplitMix64's increment, `2⁶⁴ / φ` rounded to odd.
const GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;
/// 2⁻³².
const INV_2_32: f64 = 1.0 / 4_294_967_296.0;
/// 2⁻⁵².
const INV_2_52: f64 = 1.0 / 4_503_599_627_370_496.0;

/// SplitMix64's output function.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The 64-bit word of draw `u` of the row keyed `key`.
#[inline]
pub(crate) fn word(key: u64, u: u64) -> u64 {
    mix(key.wrapping_add(u.wrapping_add(1).wrapping_mul(GAMMA)))
}

/// Acklam's lower-tail coefficients, numerator and denominator.
const C: [f64; 6] = [
    -7.784_894_002_430_293e-3,
    -3.223_964_580_411_365e-1,
    -2.400_758_277_161_838,
    -2.549_732_539_343_734,
    4.374_664_141_464_968,
    2.938_163_982_698_783,
];
const D: [f64; 4] = [
    7.784_695_709_041_462e-3,
    3.224_671_290_700_398e-1,
    2.445_134_137_142_996,
    3.754_408_661_907_416,
];
/// Acklam's central coefficients.
const A: [f64; 6] = [
    -3.969_683_028_665_376e1,
    2.209_460_984_245_205e2,
    -2.759_285_104_469_687e2,
    1.383_577_518_672_69e2,
    -3.066_479_806_614_716e1,
    2.506_628_277_459_239,
];
const B: [f64; 5] = [
    -5.447_609_879_822_406e1,
    1.615_858_368_580_409e2,
    -1.556_989_798_598_866e2,
    6.680_131_188_771_972e1,
    -1.328_068_155_288_572e1,
];
/// Below this `p` (and above `1 − p`) Acklam's tail formula applies.
const P_LOW: f64 = 0.02425;

/// `Φ⁻¹(p)` for `0 < p < 1` (Acklam); `±∞` at 0 and 1.
pub(crate) fn inverse_cdf(p: f64) -> f64 {
    if !(p > 0.0) {
        return f64::NEG_INFINITY;
    }
    if !(p < 1.0) {
        return f64::INFINITY;
    }
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < P_LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - P_LOW {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// `T_i = Φ⁻¹(i / N)` for `i = 0..=N` (the ends, infinite, are never read).
fn table() -> &'static [f64] {
    static TABLE: OnceLock<Vec<f64>> = OnceLock::new();
    TABLE.get_or_init(|| {
        (0..=CELLS)
            .map(|i| inverse_cdf(i as f64 / CELLS as f64))
            .collect()
    })
}

/// Standard-normal draws by the tabulated inverse CDF (see the module doc).
#[derive(Clone, Copy, Debug)]
pub(crate) struct NormalTable {
    t: &'static [f64],
}

impl Default for NormalTable {
    fn default() -> Self {
        Self::new()
    }
}

impl NormalTable {
    /// The table (built on first use, then shared).
    pub(crate) fn new() -> Self {
        Self { t: table() }
    }

    /// The standard-normal value of the 64-bit word `x` (`p = x / 2⁶⁴`).
    #[inline]
    pub(crate) fn z(&self, x: u64) -> f64 {
        let i = (x >> (64 - CELL_BITS)) as usize;
        if !(DIRECT_CELLS..CELLS - DIRECT_CELLS).contains(&i) {
            return self.direct(x);
        }
        let f = ((x >> (64 - CELL_BITS - 32)) & 0xffff_ffff) as f64 * INV_2_32;
        match (self.t.get(i), self.t.get(i + 1)) {
            (Some(a), Some(b)) => a + f * (b - a),
            _ => self.direct(x),
        }
    }

    /// `Φ⁻¹(p)` for the word's `p` to 52 bits (the cell's position).
    #[cold]
    fn direct(&self, x: u64) -> f64 {
        inverse_cdf(((x >> 12) as f64 + 0.5) * INV_2_52)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn acklam_matches_reference_values() {
        // Python's statistics.NormalDist().inv_cdf.
        for (p, z) in [
            (1e-10, -6.361_340_902_404_056),
            (1e-4, -3.719_016_485_455_68),
            (0.02, -2.053_748_910_631_822_5),
            (0.03, -1.880_793_608_151_250_9),
            (0.5, 0.0),
            (0.975, 1.959_963_984_540_054),
        ] {
            assert!((inverse_cdf(p) - z).abs() < 2e-9 * z.abs().max(1.0), "{p}");
        }
    }

    #[test]
    fn the_table_is_within_its_error_bound_everywhere() {
        let n = NormalTable::new();
        let mut worst: f64 = 0.0;
        let mut central: f64 = 0.0;
        // Sixteen points per cell, across all cells (the fraction bits set, the rest zero).
        for k in 0..(CELLS as u64 * 16) {
            let x = k << (64 - CELL_BITS - 4);
            let p = ((x >> 12) as f64 + 0.5) * INV_2_52;
            let exact = inverse_cdf(p);
            let e = (n.z(x) - exact).abs();
            worst = worst.max(e);
            if exact.abs() < 2.0 {
                central = central.max(e);
            }
        }
        println!("table error: worst {worst:.2e} sigma, |z| < 2: {central:.2e} sigma");
        assert!(worst < MAX_TABLE_ERROR_SIGMA, "{worst}");
        assert!(central < 1e-5, "{central}");
    }

    #[test]
    fn draws_have_normal_moments_and_tails() {
        let n = NormalTable::new();
        let m = 2_000_000u64;
        let (mut s1, mut s2, mut s4, mut beyond3, mut lag) = (0.0, 0.0, 0.0, 0u64, 0.0);
        let mut prev = 0.0;
        for u in 0..m {
            let z = n.z(word(0x1234_5678, u));
            s1 += z;
            s2 += z * z;
            s4 += z * z * z * z;
            beyond3 += u64::from(z.abs() > 3.0);
            lag += z * prev;
            prev = z;
        }
        let mf = m as f64;
        let se = 1.0 / mf.sqrt();
        assert!((s1 / mf).abs() < 5.0 * se, "mean {}", s1 / mf);
        assert!(
            (s2 / mf - 1.0).abs() < 5.0 * 2f64.sqrt() * se,
            "var {}",
            s2 / mf
        );
        assert!(
            (s4 / mf - 3.0).abs() < 5.0 * 96f64.sqrt() * se,
            "kurt {}",
            s4 / mf
        );
        assert!(
            (lag / mf).abs() < 5.0 * se,
            "lag-1 correlation {}",
            lag / mf
        );
        // P(|z| > 3) = 0.0026998.
        let p3 = beyond3 as f64 / mf;
        let sd = (0.0027 * 0.9973 / mf).sqrt();
        assert!((p3 - 0.002_699_8).abs() < 5.0 * sd, "{p3}");
    }

    #[test]
    fn rows_with_different_keys_are_uncorrelated() {
        let n = NormalTable::new();
        let (mut c, m) = (0.0, 200_000u64);
        for u in 0..m {
            c += n.z(word(7, u)) * n.z(word(8, u));
        }
        assert!(
            (c / m as f64).abs() < 5.0 / (m as f64).sqrt(),
            "{}",
            c / m as f64
        );
    }
}
