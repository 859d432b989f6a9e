//! Saddle-point candidates: the X-junctions where four checkerboard squares meet.
//!
//! ## Mathematics
//! The image is smoothed with the binomial kernel `[1 4 6 4 1] / 16` in x and y (a Gaussian of variance 1 px²), giving
//! `B`. At every pixel the Hessian of `B` is taken by central differences,
//! `Bxx = B(x+1,y) - 2B(x,y) + B(x-1,y)`, `Byy` likewise, `Bxy = (B(x+1,y+1) - B(x+1,y-1) - B(x-1,y+1) + B(x-1,y-1)) / 4`,
//! and the saddle response is `R = Bxy² - Bxx·Byy = -det H`: positive only where the surface curves up one way and down
//! the other. Near an X-junction of two edges with unit normals `n1, n2` the smoothed image is
//! `B ≈ k (n1·x)(n2·x)`, so `H ∝ n1 n2ᵀ + n2 n1ᵀ`, and the two directions `d` with `dᵀ H d = 0` (the asymptotes of
//! the quadratic form) are exactly the two edge directions, also under skew (perspective). Writing
//! `m = (Bxx + Byy)/2`, `A = sqrt(((Bxx - Byy)/2)² + Bxy²)`, `φ = atan2(Bxy, (Bxx - Byy)/2)`, they are
//! `θ = (φ ± acos(-m/A)) / 2`, real exactly when `R > 0`. An ideal corner of contrast `C` blurred by `σ` has
//! `Bxy(0) = C / (π σ²)`.
//!
//! Candidates are the 3x3 local maxima of `R` above `max(RESPONSE_FLOOR, rel · max R)`. Each is then checked on a ring
//! of radius `RING_RADIUS_PX` of `B`: the four samples on the bisectors of its two edges must form two opposite
//! pairs (bright, bright / dark, dark) with a contrast of at least `min_contrast`, and the four samples on the edges
//! themselves must lie near the mean (an edge passes through them). Blobs, edges, noise and texture fail one of these.
//!
//! ## Conventions
//! Positions are pixels with `(0, 0)` the centre of the top-left pixel, x right, y down. Edge directions are unit
//! vectors defined up to sign.

use crate::image::{GreyImage, Roi};
use crate::scratch;

/// Radius of the validation ring (pixels). 3 px keeps the bisector samples (at 2.1 px from each edge of a right-angled
/// corner) inside squares as small as 8 px, and clear of the edge blur (σ up to 1.5 px) of larger ones.
pub(crate) const RING_RADIUS_PX: f32 = 3.0;
/// Smallest absolute saddle response kept, in grey levels² (after the binomial smoothing). An ideal corner of contrast
/// `C` gives `R ≈ (C/π)² ≈ 0.1 C²`; 10 corresponds to a contrast of about 10 grey levels, below any usable corner.
pub(crate) const RESPONSE_FLOOR: f32 = 10.0;
/// Largest allowed asymmetry `|q1 - q3|` (and `|q2 - q4|`) of opposite bisector samples, as a fraction of the
/// contrast: opposite squares of an X-junction have the same colour; perspective and light gradients make them
/// differ by much less than half the contrast.
pub(crate) const RING_SYMMETRY_TOLERANCE: f32 = 0.5;
/// Largest allowed distance of an on-edge ring sample from the ring's mean, as a fraction of the contrast (an edge
/// sampled at its centre gives the mean; curvature and blur shift it by a fraction of that).
pub(crate) const RING_EDGE_TOLERANCE: f32 = 0.45;
/// The eight ring samples of the direction-free pre-check: radius 2 (the response border of 2 px keeps them inside).
const PRECHECK_OFFSETS: [(isize, isize); 8] = [
    (2, 0),
    (1, 1),
    (0, 2),
    (-1, 1),
    (-2, 0),
    (-1, -1),
    (0, -2),
    (1, -1),
];
/// The pre-check's opposite-pair spread must reach this fraction of the minimum contrast (its ring of radius 2 is
/// closer to the centre than the validation ring, so it sees less of the contrast; blur reduces it further).
const PRECHECK_CONTRAST_FRACTION: f32 = 0.4;
/// Largest difference of two opposite pre-check samples relative to the pair spread: opposite samples of an
/// X-junction lie in equally coloured squares (blur and perspective at radius 2 leave them within about a third of
/// the spread), while noise's opposite samples are unrelated.
const PRECHECK_ASYMMETRY: f32 = 0.75;
/// Row step of the noise estimate (every 4th row is plenty for a median).
pub(crate) const NOISE_ROW_STEP: usize = 4;
/// The smallest ring contrast is at least this many times the noise level of [`noise_level`]: the ring contrast of
/// pure noise after the smoothing has σ ≈ 0.3 σ_noise ≈ 0.3 × the level, so 2.5 × the level is about 8 of its σ.
pub const NOISE_CONTRAST_FACTOR: f32 = 2.5;
/// Hard cap on candidates kept (strongest first): bounds the work on texture or noise; a 30x30-corner board with
/// as many distractors fits well within it.
pub(crate) const MAX_CANDIDATES: usize = 2000;

/// One saddle candidate (full-resolution pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Saddle {
    /// Position (pixels), the response peak interpolated by a parabola on each axis.
    pub x: f32,
    /// Position (pixels).
    pub y: f32,
    /// Saddle response `R` at the peak (grey levels²).
    pub response: f32,
    /// The two edge directions (unit vectors, each up to sign).
    pub edges: [[f32; 2]; 2],
    /// Ring contrast (grey levels, positive): half the difference between the bright and the dark pairs.
    pub contrast: f32,
}

/// The smoothed image and the saddle response of every pixel of a region, at full or half resolution.
///
/// All positions taken and returned are in the **full-resolution** image's pixels; at half resolution (`scale` 2)
/// pixel `(x, y)` of the level is centred at `(2x + 0.5, 2y + 0.5)`. The map covers the level's pixels
/// `x0..x0 + width`, `y0..y0 + height` (the whole level unless made by `ResponseMap::compute_roi`); its buffers are
/// indexed from that origin. The smoothing reads the image beyond the region (edges repeated only at the image's
/// border), so a region's map equals the whole image's map inside it.
#[derive(Debug)]
pub struct ResponseMap {
    /// Width in pixels of the region (at the map's level).
    pub width: usize,
    /// Height in pixels of the region (at the map's level).
    pub height: usize,
    /// First column of the region (level pixels).
    pub x0: usize,
    /// First row of the region (level pixels).
    pub y0: usize,
    /// 1 (full resolution) or 2 (half).
    pub scale: usize,
    /// The binomially smoothed image `B`, row-major over the region.
    pub smoothed: Vec<f32>,
    /// The saddle response `R`, row-major over the region (0 on its one-pixel border).
    pub response: Vec<f32>,
    /// The largest response.
    pub max_response: f32,
}

impl Clone for ResponseMap {
    fn clone(&self) -> Self {
        let copy = |v: &Vec<f32>| {
            let mut c = scratch::take(v.len());
            c.copy_from_slice(v);
            c
        };
        ResponseMap {
            smoothed: copy(&self.smoothed),
            response: copy(&self.response),
            width: self.width,
            height: self.height,
            x0: self.x0,
            y0: self.y0,
            scale: self.scale,
            max_response: self.max_response,
        }
    }
}

impl Drop for ResponseMap {
    fn drop(&mut self) {
        scratch::give(std::mem::take(&mut self.smoothed));
        scratch::give(std::mem::take(&mut self.response));
    }
}

/// Binomial weights `[1 4 6 4 1]` applied to five values (sum of weights 16; exact in integers).
#[inline(always)]
fn binomial5(a: u16, b: u16, c: u16, d: u16, e: u16) -> u16 {
    a + e + 4 * (b + d) + 6 * c
}

/// Horizontal binomial pass of one image row over the columns `x0..x0 + out.len()` (columns beyond the image
/// repeat its edge pixels); `pad` is scratch of `out.len() + 4` values. Results are 16 times the smoothed value
/// (at most 4080).
fn smooth_row(row: &[u8], x0: usize, pad: &mut [u16], out: &mut [u16]) {
    let n = out.len();
    let iw = row.len() as isize;
    let (first, last) = (row[0] as u16, row[row.len() - 1] as u16);
    // pad[i] is the pixel at column x0 + i - 2, clamped into the image.
    let lo = (2 - x0 as isize).clamp(0, n as isize + 4) as usize;
    let hi = (iw + 2 - x0 as isize).clamp(lo as isize, n as isize + 4) as usize;
    pad[..lo].fill(first);
    let src0 = (x0 + lo) - 2;
    for (p, &v) in pad[lo..hi].iter_mut().zip(&row[src0..src0 + (hi - lo)]) {
        *p = v as u16;
    }
    pad[hi..].fill(last);
    let taps = pad[..n]
        .iter()
        .zip(&pad[1..n + 1])
        .zip(&pad[2..n + 2])
        .zip(&pad[3..n + 3])
        .zip(&pad[4..n + 4]);
    for (o, ((((&a, &b), &c), &d), &e)) in out.iter_mut().zip(taps) {
        *o = binomial5(a, b, c, d, e);
    }
}

impl ResponseMap {
    /// Smooths `image` and computes the saddle response everywhere (full resolution).
    pub fn compute(image: &GreyImage) -> Self {
        Self::compute_level(image, 1)
    }

    /// As [`ResponseMap::compute`] on an image already reduced by `scale` (1 or 2) from the full-resolution one.
    pub fn compute_level(image: &GreyImage, scale: usize) -> Self {
        Self::compute_roi(image, scale, Roi::full(image))
    }

    /// As [`ResponseMap::compute_level`], over the region `roi` of `image` only (pixels of `image`, i.e. of the
    /// level); a region reaching beyond the image is clipped to it (an empty one gives an empty map).
    pub(crate) fn compute_roi(image: &GreyImage, scale: usize, roi: Roi) -> Self {
        let roi = roi.clipped(image.width(), image.height()).unwrap_or(Roi {
            x: 0,
            y: 0,
            width: 0,
            height: 0,
        });
        let (w, h) = (roi.width as usize, roi.height as usize);
        let (x0, y0) = (roi.x as usize, roi.y as usize);
        let (iw, ih) = (image.width() as usize, image.height() as usize);
        let mut smoothed = scratch::take(w * h);
        let mut response = scratch::take(w * h);
        let mut max_response = 0.0f32;
        if w > 0 && h > 0 {
            // Row by row: a ring of the five horizontally smoothed rows that the vertical pass needs, in integers
            // (16 x and 256 x the smoothed values fit in u16: the binomial smoothing is exact).
            let mut pad = vec![0u16; w + 4];
            let mut ring = vec![vec![0u16; w]; 5];
            let mut ring_row = [usize::MAX; 5];
            let data = image.data();
            for (y, out) in smoothed.chunks_exact_mut(w).enumerate() {
                let yy =
                    |dy: isize| (y0 as isize + y as isize + dy).clamp(0, ih as isize - 1) as usize;
                for dy in -2..=2 {
                    let src = yy(dy);
                    let slot = src % 5;
                    if ring_row[slot] != src {
                        smooth_row(
                            &data[src * iw..(src + 1) * iw],
                            x0,
                            &mut pad,
                            &mut ring[slot],
                        );
                        ring_row[slot] = src;
                    }
                }
                let r = |dy: isize| &ring[yy(dy) % 5];
                let taps = r(-2).iter().zip(r(-1)).zip(r(0)).zip(r(1)).zip(r(2));
                for (o, ((((&a, &b), &c), &d), &e)) in out.iter_mut().zip(taps) {
                    *o = binomial5(a, b, c, d, e) as f32 * (1.0 / 256.0);
                }
            }
            response[..w].fill(0.0);
            response[(h - 1) * w..].fill(0.0);
        }
        if w >= 3 && h >= 3 {
            for y in 1..h - 1 {
                let a = &smoothed[(y - 1) * w..y * w];
                let c = &smoothed[y * w..(y + 1) * w];
                let b = &smoothed[(y + 1) * w..(y + 2) * w];
                let row = &mut response[y * w..(y + 1) * w];
                row[0] = 0.0;
                row[w - 1] = 0.0;
                let out = &mut row[1..w - 1];
                let m = w - 2;
                // Shifted views: left (x-1), centre (x), right (x+1) of the rows above, at and below.
                let (al, ac, ar) = (&a[..m], &a[1..m + 1], &a[2..]);
                let (cl, cc, cr) = (&c[..m], &c[1..m + 1], &c[2..]);
                let (bl, bc, br) = (&b[..m], &b[1..m + 1], &b[2..]);
                for k in 0..m {
                    let ixx = cr[k] - 2.0 * cc[k] + cl[k];
                    let iyy = ac[k] - 2.0 * cc[k] + bc[k];
                    let ixy = (br[k] - bl[k] - ar[k] + al[k]) * 0.25;
                    out[k] = ixy * ixy - ixx * iyy;
                }
                max_response = max_response.max(lane_max(out));
            }
        } else {
            response.fill(0.0);
        }
        ResponseMap {
            width: w,
            height: h,
            x0,
            y0,
            scale: scale.max(1),
            smoothed,
            response,
            max_response,
        }
    }

    /// Full-resolution position of the map pixel `(x, y)` (indices into the region).
    #[inline]
    pub(crate) fn to_full(&self, x: f32, y: f32) -> (f32, f32) {
        let s = self.scale as f32;
        (
            s * (x + self.x0 as f32) + 0.5 * (s - 1.0),
            s * (y + self.y0 as f32) + 0.5 * (s - 1.0),
        )
    }

    /// The full-resolution box `[x0, y0, x1, y1]` (pixel positions) that the map's region covers.
    pub(crate) fn full_bounds(&self) -> [f32; 4] {
        let s = self.scale as f32;
        let (x0, y0) = (s * self.x0 as f32, s * self.y0 as f32);
        [
            x0,
            y0,
            x0 + s * self.width as f32 - 1.0,
            y0 + s * self.height as f32 - 1.0,
        ]
    }

    /// Bilinear sample of the smoothed image at a full-resolution position (edges of the region repeated).
    #[inline]
    pub(crate) fn sample(&self, x: f32, y: f32) -> f32 {
        let s = self.scale as f32;
        let off = 0.5 * (s - 1.0);
        let x = if x.is_finite() {
            (x - off) / s - self.x0 as f32
        } else {
            0.0
        };
        let y = if y.is_finite() {
            (y - off) / s - self.y0 as f32
        } else {
            0.0
        };
        let (w, h) = (self.width as i64, self.height as i64);
        if w == 0 || h == 0 {
            return 0.0;
        }
        // Floor without a libm call (the x86-64 baseline has no rounding instruction); NaN and huge values saturate.
        let (xi, yi) = (
            x as i64 - (x < 0.0 && x != (x as i64) as f32) as i64,
            y as i64 - (y < 0.0 && y != (y as i64) as f32) as i64,
        );
        let fx = x - xi as f32;
        let fy = y - yi as f32;
        let sm = &self.smoothed;
        if xi >= 0 && yi >= 0 && xi + 1 < w && yi + 1 < h {
            let o = (yi * w + xi) as usize;
            let (p00, p10) = (sm[o], sm[o + 1]);
            let (p01, p11) = (sm[o + w as usize], sm[o + w as usize + 1]);
            let top = p00 + fx * (p10 - p00);
            let bot = p01 + fx * (p11 - p01);
            return top + fy * (bot - top);
        }
        let at = |xi: i64, yi: i64| sm[(yi.clamp(0, h - 1) * w + xi.clamp(0, w - 1)) as usize];
        let top = at(xi, yi) + fx * (at(xi + 1, yi) - at(xi, yi));
        let bot = at(xi, yi + 1) + fx * (at(xi + 1, yi + 1) - at(xi, yi + 1));
        top + fy * (bot - top)
    }

    /// The Hessian `(Bxx, Byy, Bxy)` at an interior pixel of the region.
    fn hessian(&self, x: usize, y: usize) -> (f32, f32, f32) {
        let w = self.width;
        let s = &self.smoothed;
        let c =
            |dx: isize, dy: isize| s[((y as isize + dy) as usize) * w + (x as isize + dx) as usize];
        let ixx = c(1, 0) - 2.0 * c(0, 0) + c(-1, 0);
        let iyy = c(0, 1) - 2.0 * c(0, 0) + c(0, -1);
        let ixy = (c(1, 1) - c(1, -1) - c(-1, 1) + c(-1, -1)) * 0.25;
        (ixx, iyy, ixy)
    }
}

/// The largest value of a slice (0 for an empty one), lane-wise so that it vectorises (a serial `f32::max` chain
/// does not).
fn lane_max(v: &[f32]) -> f32 {
    let mut lanes = [0.0f32; 8];
    let chunks = v.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for (l, &x) in lanes.iter_mut().zip(c) {
            *l = if x > *l { x } else { *l };
        }
    }
    rest.iter()
        .chain(&lanes)
        .fold(0.0f32, |m, &x| if x > m { x } else { m })
}

/// The two asymptotic directions of the quadratic form `[[a, b], [b, c]]` (unit vectors), `None` unless `b² > ac`.
pub(crate) fn asymptotes(a: f32, c: f32, b: f32) -> Option<[[f32; 2]; 2]> {
    let m = 0.5 * (a + c);
    let hd = 0.5 * (a - c);
    let amp = (hd * hd + b * b).sqrt();
    if !(amp > m.abs()) || !(amp > 0.0) {
        return None;
    }
    let phi = b.atan2(hd);
    let delta = (-m / amp).clamp(-1.0, 1.0).acos();
    let t1 = 0.5 * (phi + delta);
    let t2 = 0.5 * (phi - delta);
    Some([[t1.cos(), t1.sin()], [t2.cos(), t2.sin()]])
}

/// The ring test at `(x, y)` with edge directions `edges`: the contrast (grey levels, >= 0) if the ring looks like an
/// X-junction, else `None`.
pub(crate) fn ring_contrast(
    map: &ResponseMap,
    x: f32,
    y: f32,
    edges: &[[f32; 2]; 2],
    radius: f32,
) -> Option<f32> {
    let [e1, e2] = edges;
    let norm = |v: [f32; 2]| {
        let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
        if n > 1e-6 {
            Some([v[0] / n, v[1] / n])
        } else {
            None
        }
    };
    let u = norm([e1[0] + e2[0], e1[1] + e2[1]])?;
    let v = norm([e1[0] - e2[0], e1[1] - e2[1]])?;
    let s = |d: [f32; 2], k: f32| map.sample(x + k * radius * d[0], y + k * radius * d[1]);
    let (q1, q3, q2, q4) = (s(u, 1.0), s(u, -1.0), s(v, 1.0), s(v, -1.0));
    let contrast = 0.5 * ((q1 + q3) - (q2 + q4));
    let c = contrast.abs();
    if (q1 - q3).abs() > RING_SYMMETRY_TOLERANCE * c
        || (q2 - q4).abs() > RING_SYMMETRY_TOLERANCE * c
    {
        return None;
    }
    let mean = 0.25 * (q1 + q2 + q3 + q4);
    for d in [e1, e2] {
        for k in [1.0, -1.0] {
            if (s(*d, k) - mean).abs() > RING_EDGE_TOLERANCE * c {
                return None;
            }
        }
    }
    Some(c)
}

/// Robust noise level of an image (grey levels): the median of `|I(x+1, y) - I(x, y)|` over every
/// `NOISE_ROW_STEP`-th row. Flat regions dominate any real image, so edges and corners do not move the median; for
/// Gaussian noise of σ it is `0.95 σ`.
pub fn noise_level(image: &GreyImage) -> f32 {
    let w = image.width() as usize;
    let mut hist = [0u32; 256];
    let mut n = 0u32;
    for row in image.data().chunks_exact(w).step_by(NOISE_ROW_STEP) {
        for pair in row.windows(2) {
            hist[pair[0].abs_diff(pair[1]) as usize] += 1;
            n += 1;
        }
    }
    let mut acc = 0;
    for (v, &c) in hist.iter().enumerate() {
        acc += c;
        if 2 * acc >= n && n > 0 {
            return v as f32;
        }
    }
    0.0
}

/// Finds saddle candidates in a response map (strongest first, at most `MAX_CANDIDATES`).
///
/// `relative_threshold` is the fraction of the largest response a peak must reach, `min_contrast` the smallest ring
/// contrast (grey levels).
pub fn find_saddles(map: &ResponseMap, relative_threshold: f32, min_contrast: f32) -> Vec<Saddle> {
    find_saddles_counted(map, relative_threshold, min_contrast).0
}

/// As [`find_saddles`], also returning how many response peaks passed the direction-free pre-check (evidence of
/// X-junction-like structure even where the validation ring is too large for the squares, e.g. 8 px squares at half
/// resolution).
pub(crate) fn find_saddles_counted(
    map: &ResponseMap,
    relative_threshold: f32,
    min_contrast: f32,
) -> (Vec<Saddle>, usize) {
    let s = search_saddles(map, relative_threshold, min_contrast, false);
    (s.saddles, s.prechecked)
}

/// What [`search_saddles`] found.
#[derive(Debug, Clone, Default)]
pub(crate) struct SaddleSearch {
    /// The candidates, strongest first (at most [`MAX_CANDIDATES`]).
    pub saddles: Vec<Saddle>,
    /// How many response peaks passed the direction-free pre-check.
    pub prechecked: usize,
    /// The full-resolution box `[x0, y0, x1, y1]` of those peaks (`None` if there were none): where X-junction-like
    /// structure is, for a finer search restricted to it.
    pub prechecked_bounds: Option<[f32; 4]>,
}

/// Pixels scanned per block for a response above the threshold before looking at any one of them (most blocks of
/// an image have none, and the block test vectorises).
const SCAN_BLOCK: usize = 16;

/// As [`find_saddles_counted`], with the box of the pre-checked peaks. With `centred_precheck` the pre-check's ring
/// is centred on the interpolated response peak instead of its pixel: an axis-aligned corner half-way between pixel
/// centres then passes (centred on the pixel, two opposite samples fall either side of an edge), at the price of
/// more noise peaks passing too (the interpolation averages their samples). The strip search, which has no grid to
/// predict a missed corner from, uses it; the board search does not (its "not found" path stays fast on noise).
pub(crate) fn search_saddles(
    map: &ResponseMap,
    relative_threshold: f32,
    min_contrast: f32,
    centred_precheck: bool,
) -> SaddleSearch {
    let (w, h) = (map.width, map.height);
    let mut out = Vec::new();
    let mut prechecked = 0;
    let mut bounds = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
    if w < 5 || h < 5 {
        return SaddleSearch::default();
    }
    // A corner of contrast C blurred to σ² = 5 px² (σ = 2 px) has R = (C / 5π)² ≈ C² / 250.
    let floor = RESPONSE_FLOOR.max(min_contrast * min_contrast / 250.0);
    let thr = (relative_threshold * map.max_response).max(floor);
    let r = &map.response;
    for y in 2..h - 2 {
        let row = &r[y * w..(y + 1) * w];
        let mut x = 2;
        while x < w - 2 {
            let end = (x + SCAN_BLOCK).min(w - 2);
            let start = x;
            x = end;
            // Bit k set: pixel start + k is above the threshold (a compare-and-pack the compiler vectorises).
            let mut mask = row[start..end]
                .iter()
                .enumerate()
                .fold(0u32, |m, (k, &v)| m | (((v > thr) as u32) << k));
            while mask != 0 {
                let x = start + mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let v = row[x];
                // 3x3 non-maximum suppression; ties go to the first pixel in raster order.
                let up = &r[(y - 1) * w + x - 1..(y - 1) * w + x + 2];
                let dn = &r[(y + 1) * w + x - 1..(y + 1) * w + x + 2];
                if up.iter().any(|&q| q >= v)
                    || row[x - 1] >= v
                    || row[x + 1] > v
                    || dn.iter().any(|&q| q > v)
                {
                    continue;
                }
                // Parabolic peak interpolation on each axis.
                let px = {
                    let (l, c, rr) = (row[x - 1], v, row[x + 1]);
                    let d = l - 2.0 * c + rr;
                    if d < 0.0 {
                        (0.5 * (l - rr) / d).clamp(-0.5, 0.5)
                    } else {
                        0.0
                    }
                };
                let py = {
                    let (l, c, rr) = (r[(y - 1) * w + x], v, r[(y + 1) * w + x]);
                    let d = l - 2.0 * c + rr;
                    if d < 0.0 {
                        (0.5 * (l - rr) / d).clamp(-0.5, 0.5)
                    } else {
                        0.0
                    }
                };
                // Direction-free pre-check on the smoothed map (cheap, rejects most noise and texture): on a ring of
                // radius 2 the opposite samples of an X-junction lie in opposite, equally coloured squares. The
                // ring is centred on the pixel, or on the interpolated peak (see `centred_precheck`).
                let ring = if centred_precheck {
                    let (cx, cy) = (x as f32 + px, y as f32 + py);
                    PRECHECK_OFFSETS.map(|(dx, dy)| {
                        let (fx, fy) = map.to_full(cx + dx as f32, cy + dy as f32);
                        map.sample(fx, fy)
                    })
                } else {
                    let sm = &map.smoothed;
                    PRECHECK_OFFSETS.map(|(dx, dy)| {
                        sm[((y as isize + dy) as usize) * w + (x as isize + dx) as usize]
                    })
                };
                let mut pairs = [0.0f32; 4];
                let mut asym = 0.0f32;
                for k in 0..4 {
                    pairs[k] = ring[k] + ring[k + 4];
                    asym = asym.max((ring[k] - ring[k + 4]).abs());
                }
                let (lo, hi) = pairs
                    .iter()
                    .fold((f32::MAX, f32::MIN), |(a, b), &p| (a.min(p), b.max(p)));
                let spread = 0.5 * (hi - lo);
                if spread < PRECHECK_CONTRAST_FRACTION * min_contrast
                    || asym > PRECHECK_ASYMMETRY * spread
                {
                    continue;
                }
                prechecked += 1;
                let (fx, fy) = map.to_full(x as f32, y as f32);
                bounds = [
                    bounds[0].min(fx),
                    bounds[1].min(fy),
                    bounds[2].max(fx),
                    bounds[3].max(fy),
                ];
                // Hessian summed over 3x3 for stable edge directions.
                let (mut a, mut c, mut b) = (0.0, 0.0, 0.0);
                for yy in y - 1..=y + 1 {
                    for xx in x - 1..=x + 1 {
                        let (hxx, hyy, hxy) = map.hessian(xx, yy);
                        a += hxx;
                        c += hyy;
                        b += hxy;
                    }
                }
                let Some(edges) = asymptotes(a, c, b) else {
                    continue;
                };
                let (sx, sy) = map.to_full(x as f32 + px, y as f32 + py);
                let Some(contrast) =
                    ring_contrast(map, sx, sy, &edges, RING_RADIUS_PX * map.scale as f32)
                else {
                    continue;
                };
                if contrast < min_contrast {
                    continue;
                }
                out.push(Saddle {
                    x: sx,
                    y: sy,
                    response: v,
                    edges,
                    contrast,
                });
            }
        }
    }
    out.sort_by(|p, q| q.response.total_cmp(&p.response));
    out.truncate(MAX_CANDIDATES);
    SaddleSearch {
        saddles: out,
        prechecked,
        prechecked_bounds: (prechecked > 0).then_some(bounds),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asymptotes_of_axis_aligned_saddle_are_the_axes() {
        // B = x*y has H = [[0,1],[1,0]]: edges along the axes.
        let e = asymptotes(0.0, 0.0, 1.0).unwrap();
        for d in e {
            assert!(d[0].abs() < 1e-6 || d[1].abs() < 1e-6, "{d:?}");
        }
        assert!(asymptotes(1.0, 1.0, 0.0).is_none());
    }

    #[test]
    fn a_region_map_equals_the_whole_map_inside_it() {
        let (w, h) = (37u32, 29u32);
        let data: Vec<u8> = (0..w * h)
            .map(|i| ((i * 7919 + (i / w) * 31) % 251) as u8)
            .collect();
        let img = GreyImage::from_raw(w, h, data).unwrap();
        let whole = ResponseMap::compute(&img);
        for roi in [
            Roi {
                x: 0,
                y: 0,
                width: 10,
                height: 8,
            },
            Roi {
                x: 5,
                y: 7,
                width: 20,
                height: 15,
            },
            Roi {
                x: 30,
                y: 20,
                width: 50,
                height: 50,
            },
        ] {
            let part = ResponseMap::compute_roi(&img, 1, roi);
            let r = roi.clipped(w, h).unwrap();
            assert_eq!(
                (part.width, part.height),
                (r.width as usize, r.height as usize)
            );
            for y in 0..part.height {
                for x in 0..part.width {
                    let (gx, gy) = (x + part.x0, y + part.y0);
                    let k = gy * whole.width + gx;
                    assert_eq!(part.smoothed[y * part.width + x], whole.smoothed[k]);
                    let border = x == 0 || y == 0 || x + 1 == part.width || y + 1 == part.height;
                    if !border {
                        assert_eq!(part.response[y * part.width + x], whole.response[k]);
                    }
                    // Bilinear samples agree where their four pixels are in the region (beyond, it repeats its edge).
                    if x + 1 < part.width && y + 1 < part.height {
                        let (fx, fy) = part.to_full(x as f32 + 0.3, y as f32 + 0.6);
                        assert_eq!(
                            part.sample(fx, fy).to_bits(),
                            whole.sample(fx, fy).to_bits()
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn tiny_images_give_no_candidates() {
        for (w, h) in [(1, 1), (2, 7), (4, 4), (5, 5)] {
            let img = GreyImage::filled(w, h, 7).unwrap();
            let map = ResponseMap::compute(&img);
            assert!(find_saddles(&map, 0.01, 10.0).is_empty());
        }
    }
}
