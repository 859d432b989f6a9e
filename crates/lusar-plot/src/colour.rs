//! Colours: a categorical palette for series and the viridis colour map for heat maps.
//!
//! The colour map is viridis (van der Walt & Smith, matplotlib's default since 2.0): perceptually uniform, readable in
//! grey scale and by colour-blind readers. It is sampled here at 9 anchors (matplotlib's `_viridis_data` at indices
//! 0, 32, ..., 224, 255) and interpolated linearly in sRGB between them; the largest value maps to the yellow
//! `(253, 231, 37)`, the smallest to the dark purple `(68, 1, 84)`.

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// Viridis anchors at t = 0, 1/8, ..., 1 (matplotlib's table at 0, 32, ..., 224, 255, rounded to 8 bits).
const VIRIDIS: [Rgb; 9] = [
    [68, 1, 84],
    [71, 44, 122],
    [59, 81, 139],
    [44, 113, 142],
    [33, 144, 141],
    [39, 173, 129],
    [92, 200, 99],
    [170, 220, 50],
    [253, 231, 37],
];

/// The categorical palette for series (the "tab10" colours of matplotlib / Tableau), repeated past ten series.
pub const PALETTE: [Rgb; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// The colour of series `i` in the palette.
pub fn palette(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

/// The viridis colour of `t` in `[0, 1]` (clamped; NaN maps to the lowest colour).
pub fn viridis(t: f64) -> Rgb {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f64;
    // x is in [0, 8]: the cast cannot overflow.
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |k: usize| (f64::from(a[k]) + f * (f64::from(b[k]) - f64::from(a[k]))).round() as u8;
    [mix(0), mix(1), mix(2)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_monotone_green() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(2.0), [253, 231, 37]);
        assert_eq!(viridis(f64::NAN), [68, 1, 84]);
        let mut last = 0u8;
        for i in 0..=100 {
            let g = viridis(f64::from(i) / 100.0)[1];
            assert!(g >= last);
            last = g;
        }
    }
}
