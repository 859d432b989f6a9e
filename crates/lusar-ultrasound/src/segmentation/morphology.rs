//! Grey-scale morphology restricted to a region: PLUS's four bar top-hats and the disc opening.
//!
//! PLUS (`PlusFidSegmentation::MorphologicalOperations`) computes, on 8-bit pixels,
//! `W ← I; for d in (0°, 45°, 90°, 135°): W ← W ⊖sat (W ∘ bar_d)`, then `W ∘ disc`, where `∘` is the opening
//! (erosion then dilation) and `⊖sat` the subtraction saturating at 0. Subtracting each bar opening removes what is
//! longer than the bar in that direction (tissue boundaries, reverberation streaks); the disc opening removes
//! specks smaller than a wire echo. What is left are compact blobs: the wire echoes.
//!
//! Every erosion and dilation writes only the pixels of the region and leaves the rest 0, reading its input up to
//! the structuring element's reach outside the region; the working image keeps the original pixels outside the
//! region until the disc opening. This is PLUS's data flow, so the result is PLUS's, pixel for pixel.
//!
//! # Method
//! A bar along direction `d` is `2b + 1` pixels at flat (row-major) offsets `k * s`, `k = -b..=b`, with
//! `s = 1` (0°), `width - 1` (45°: one row down, one column left), `width` (90°) and `width + 1` (135°). The min
//! (max) over it is computed for the whole buffer at once by doubling, `p_{2m}[i] = min(p_m[i], p_m[i + m s])`,
//! and two overlapping windows of the largest power of two: `ceil(log2(2b + 1))` element-wise passes over
//! contiguous memory, which the compiler vectorises, instead of `2b + 1` comparisons per pixel. The region's
//! margin (bar half-length + 1) keeps every window inside the frame, so no window wraps around a row. The disc is
//! the union of horizontal runs `|dx| <= isqrt(r² - dy²)`: horizontal min filters of each run length, then a
//! min over the `2r + 1` rows.

use super::params::PixelRect;

/// Min or max.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Op {
    Min,
    Max,
}

/// `out[i] = op(a[i], b[i])`; separate loops per op so that each vectorises.
#[inline]
fn combine(op: Op, out: &mut [u8], a: &[u8], b: &[u8]) {
    let n = out.len().min(a.len()).min(b.len());
    let (out, a, b) = (&mut out[..n], &a[..n], &b[..n]);
    match op {
        Op::Min => {
            for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
                *o = (*x).min(*y);
            }
        }
        Op::Max => {
            for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
                *o = (*x).max(*y);
            }
        }
    }
}

/// `out[i] = op(out[i], a[i])`.
#[inline]
fn combine_into(op: Op, out: &mut [u8], a: &[u8]) {
    let n = out.len().min(a.len());
    let (out, a) = (&mut out[..n], &a[..n]);
    match op {
        Op::Min => {
            for (o, x) in out.iter_mut().zip(a) {
                *o = (*o).min(*x);
            }
        }
        Op::Max => {
            for (o, x) in out.iter_mut().zip(a) {
                *o = (*o).max(*x);
            }
        }
    }
}

/// The preallocated buffers and the precomputed shapes of the morphology for one frame size and region.
#[derive(Debug, Clone)]
pub(crate) struct Morphology {
    width: usize,
    region: PixelRect,
    bar_half: usize,
    disc_radius: usize,
    /// Half-width of the disc's run in row `dy`, at index `dy + r`.
    disc_runs: Vec<usize>,
    eroded: Vec<u8>,
    dilated: Vec<u8>,
    scratch: [Vec<u8>; 2],
    /// Horizontal filters of half-width 0..=r (index 0 unused: it is the input itself).
    runs: Vec<Vec<u8>>,
}

impl Morphology {
    /// Buffers for `width x height` frames; `region` must keep `max(bar_half, disc_radius) + 1` pixels from every
    /// edge (as [`super::params::PixelSettings::region`] does) or be empty.
    pub(crate) fn new(
        width: usize,
        height: usize,
        region: PixelRect,
        bar_half: usize,
        disc_radius: usize,
    ) -> Self {
        let n = width * height;
        let r = disc_radius as i64;
        let disc_runs = (-r..=r)
            .map(|dy| {
                // The largest w with w² <= r² - dy² (PLUS's disc: sqrt(dx² + dy²) <= r, integer offsets).
                let limit = (r * r - dy * dy) as usize;
                let mut w = 0;
                while (w + 1) * (w + 1) <= limit {
                    w += 1;
                }
                w
            })
            .collect();
        Self {
            width,
            region,
            bar_half,
            disc_radius,
            disc_runs,
            eroded: vec![0; n],
            dilated: vec![0; n],
            scratch: [vec![0; n], vec![0; n]],
            runs: (0..=disc_radius).map(|_| vec![0; n]).collect(),
        }
    }

    /// Runs PLUS's morphology on `working` (the frame on entry; on return the pixels outside the region are the
    /// original ones and inside they are the bar top-hats) and writes the disc opening into `out`, which must be
    /// 0 outside the region (it is never written there).
    pub(crate) fn run(&mut self, working: &mut [u8], out: &mut [u8]) {
        if self.region.is_empty() {
            return;
        }
        let w = self.width;
        // PLUS's order: 0°, 45°, 90°, 135°.
        for stride in [1, w - 1, w, w + 1] {
            // An erosion that is 0 everywhere makes the opening 0 and leaves the image as it is.
            if !self.bar_filter(Op::Min, stride, Source::Working(working)) {
                continue;
            }
            if !self.bar_filter(Op::Max, stride, Source::Eroded) {
                continue;
            }
            let Self {
                region, dilated, ..
            } = self;
            for y in region.y0..region.y1 {
                let row = y * w + region.x0..y * w + region.x1;
                for (p, d) in working[row.clone()].iter_mut().zip(&dilated[row]) {
                    *p = p.saturating_sub(*d);
                }
            }
        }
        self.disc_filter(Op::Min, working, None);
        self.disc_filter(Op::Max, &[], Some(out));
    }

    /// Erosion (min) or dilation (max) along a bar of offsets `k * stride`, `|k| <= bar_half`: into `eroded`
    /// (min, from the working image) or into `dilated` (max, from `eroded`). Returns `false`, leaving the
    /// destination as it was, when the result is 0 everywhere; otherwise every pixel of the region is written.
    ///
    /// Only the index range that can be non-zero is processed: it shrinks by the offset at each doubling pass of a
    /// min and grows by it for a max. The scratch buffers are all 0 on entry and are cleared again on exit, so
    /// that reads outside the processed range see 0.
    fn bar_filter(&mut self, op: Op, stride: usize, source: Source<'_>) -> bool {
        let Self {
            width,
            region,
            bar_half,
            eroded,
            dilated,
            scratch,
            ..
        } = self;
        let (src, dst): (&[u8], &mut [u8]) = match source {
            Source::Working(working) => (working, eroded.as_mut_slice()),
            Source::Eroded => (eroded.as_slice(), dilated.as_mut_slice()),
        };
        let w = *width;
        let half = *bar_half;
        let first = region.y0 * w + region.x0;
        let last = (region.y1 - 1) * w + region.x1 - 1;
        let lo = first - half * stride;
        let hi = last + half * stride;
        let src = &src[lo..=hi];
        let Some((mut a, mut b)) = nonzero_bounds(src) else {
            return false;
        };
        let window = 2 * half + 1;
        // Doubling passes: p_1 = src, then p_{2m} in scratch[cur].
        let mut written: [Option<(usize, usize)>; 2] = [None, None];
        let mut cur: Option<usize> = None;
        let mut span = 1;
        let mut len = src.len();
        let mut empty = false;
        while 2 * span <= window {
            let off = span * stride;
            let new_len = len - off;
            let (na, nb) = match op {
                Op::Min => {
                    if b < a + off {
                        empty = true;
                        break;
                    }
                    (a, b - off)
                }
                Op::Max => (a.saturating_sub(off), b.min(new_len - 1)),
            };
            let next = cur.map_or(0, |c| 1 - c);
            let [s0, s1] = &mut *scratch;
            let (from, to): (&[u8], &mut [u8]) = match (cur, next) {
                (None, _) => (src, s0.as_mut_slice()),
                (Some(0), _) => (s0.as_slice(), s1.as_mut_slice()),
                _ => (s1.as_slice(), s0.as_mut_slice()),
            };
            // Clear what an earlier pass left in `to` outside the new range.
            if let Some((oa, ob)) = written[next] {
                if oa < na {
                    to[oa..na.min(ob + 1)].fill(0);
                }
                if ob > nb {
                    to[(nb + 1).max(oa)..=ob].fill(0);
                }
            }
            combine(
                op,
                &mut to[na..=nb],
                &from[na..=nb],
                &from[na + off..=nb + off],
            );
            written[next] = Some((na, nb));
            (a, b) = (na, nb);
            if op == Op::Min {
                // A min only loses non-zero pixels: tighten the range, and stop when nothing is left.
                match nonzero_bounds(&to[na..=nb]) {
                    Some((ta, tb)) => (a, b) = (na + ta, na + tb),
                    None => {
                        empty = true;
                        cur = Some(next);
                        break;
                    }
                }
            }
            cur = Some(next);
            len = new_len;
            span *= 2;
        }
        if !empty {
            let p: &[u8] = match cur {
                None => src,
                Some(0) => &scratch[0],
                Some(_) => &scratch[1],
            };
            let second = (window - span) * stride;
            let cols = region.width();
            for y in region.y0..region.y1 {
                let at = y * w + region.x0;
                let start = at - half * stride - lo;
                let row = &mut dst[at..at + cols];
                // Columns t whose result can be non-zero: both reads in [a, b] (min), either (max).
                let (t0, t1) = match op {
                    Op::Min => (
                        a.saturating_sub(start),
                        (b + 1).saturating_sub(start + second),
                    ),
                    Op::Max => (
                        a.saturating_sub(start + second),
                        (b + 1).saturating_sub(start),
                    ),
                };
                let (t0, t1) = (t0.min(cols), t1.min(cols));
                if t0 >= t1 {
                    row.fill(0);
                    continue;
                }
                row[..t0].fill(0);
                row[t1..].fill(0);
                combine(
                    op,
                    &mut row[t0..t1],
                    &p[start + t0..start + t1],
                    &p[start + second + t0..start + second + t1],
                );
            }
        }
        // Restore the all-zero scratch buffers.
        for (buffer, range) in scratch.iter_mut().zip(written) {
            if let Some((ra, rb)) = range {
                buffer[ra..=rb].fill(0);
            }
        }
        !empty
    }

    /// Erosion (min, `src` → `eroded`) or dilation (max, `eroded` → `out`) by the disc. Every pixel of the
    /// region is written; only the rows within the disc's reach of a non-zero input row are computed.
    fn disc_filter(&mut self, op: Op, src: &[u8], out: Option<&mut [u8]>) {
        let Self {
            width,
            region,
            disc_radius,
            disc_runs,
            eroded,
            runs,
            ..
        } = self;
        let w = *width;
        let r = *disc_radius;
        let (src, dst): (&[u8], &mut [u8]) = match out {
            None => (src, eroded.as_mut_slice()),
            Some(out) => (eroded.as_slice(), out),
        };
        let cols = region.width();
        // Rows of the output that can be non-zero: within r of an input row with a non-zero pixel in reach.
        let read_lo = (region.y0 - r) * w + region.x0 - r;
        let read_hi = (region.y1 - 1 + r) * w + region.x1 - 1 + r;
        let (oy0, oy1) = match nonzero_bounds(&src[read_lo..=read_hi]) {
            Some((a, b)) => {
                let (ra, rb) = ((read_lo + a) / w, (read_lo + b) / w);
                (
                    ra.saturating_sub(r).max(region.y0),
                    (rb + r + 1).min(region.y1),
                )
            }
            None => (region.y0, region.y0),
        };
        for y in (region.y0..oy0).chain(oy1.max(oy0)..region.y1) {
            dst[y * w + region.x0..y * w + region.x1].fill(0);
        }
        if oy0 >= oy1 {
            return;
        }
        // runs[k][i] = op over src[i - k ..= i + k], needed on rows oy0 - r .. oy1 + r, columns x0 .. x1; each
        // level is needed one column further on each side by the next.
        let lo = (oy0 - r) * w + region.x0;
        let hi = (oy1 - 1 + r) * w + region.x1 - 1;
        for k in 1..=r {
            let grow = r - k;
            let (a, b) = (lo - grow, hi + grow);
            let (prev, rest) = runs.split_at_mut(k);
            let prev: &[u8] = if k == 1 { src } else { &prev[k - 1] };
            let cur = &mut rest[0];
            combine(op, &mut cur[a..=b], &prev[a - 1..b], &prev[a + 1..=b + 1]);
            if k == 1 {
                combine_into(op, &mut cur[a..=b], &prev[a..=b]);
            }
        }
        for y in oy0..oy1 {
            let at = y * w + region.x0;
            for (j, &run) in disc_runs.iter().enumerate() {
                let from = (y + j - r) * w + region.x0;
                let row: &[u8] = if run == 0 {
                    &src[from..from + cols]
                } else {
                    &runs[run][from..from + cols]
                };
                if j == 0 {
                    dst[at..at + cols].copy_from_slice(row);
                } else {
                    combine_into(op, &mut dst[at..at + cols], row);
                }
            }
        }
    }
}

/// The first and last index of a non-zero byte, scanning 64-byte blocks (which vectorises) before bytes.
fn nonzero_bounds(s: &[u8]) -> Option<(usize, usize)> {
    const BLOCK: usize = 64;
    let any = |c: &[u8]| c.iter().fold(0u8, |acc, &v| acc | v) != 0;
    let first_block = s.chunks(BLOCK).position(any)?;
    let a = first_block * BLOCK + s[first_block * BLOCK..].iter().position(|&v| v != 0)?;
    let blocks = s.len().div_ceil(BLOCK);
    let last_block = (0..blocks)
        .rev()
        .find(|&k| any(&s[k * BLOCK..((k + 1) * BLOCK).min(s.len())]))?;
    let block = &s[last_block * BLOCK..((last_block + 1) * BLOCK).min(s.len())];
    let b = last_block * BLOCK + block.iter().rposition(|&v| v != 0)?;
    Some((a, b))
}

/// Where a bar filter reads.
enum Source<'a> {
    /// The working image (erosion).
    Working(&'a [u8]),
    /// The erosion result (dilation).
    Eroded,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// PLUS's data flow written out pixel by pixel, as the reference.
    fn reference(image: &[u8], w: usize, h: usize, roi: PixelRect, b: usize, r: usize) -> Vec<u8> {
        let inside = |x: usize, y: usize| x >= roi.x0 && x < roi.x1 && y >= roi.y0 && y < roi.y1;
        let bar = |src: &[u8], dx: i64, dy: i64, max: bool| {
            let mut dst = vec![0u8; w * h];
            for y in 0..h {
                for x in 0..w {
                    if !inside(x, y) {
                        continue;
                    }
                    let mut v = if max { 0 } else { 255 };
                    for k in -(b as i64)..=(b as i64) {
                        let p = src[((y as i64 + k * dy) * w as i64 + x as i64 + k * dx) as usize];
                        v = if max { v.max(p) } else { v.min(p) };
                    }
                    dst[y * w + x] = v;
                }
            }
            dst
        };
        let disc = |src: &[u8], max: bool| {
            let mut dst = vec![0u8; w * h];
            let r = r as i64;
            for y in 0..h {
                for x in 0..w {
                    if !inside(x, y) {
                        continue;
                    }
                    let mut v = if max { 0 } else { 255 };
                    for dy in -r..=r {
                        for dx in -r..=r {
                            if dx * dx + dy * dy <= r * r {
                                let p = src[((y as i64 + dy) * w as i64 + x as i64 + dx) as usize];
                                v = if max { v.max(p) } else { v.min(p) };
                            }
                        }
                    }
                    dst[y * w + x] = v;
                }
            }
            dst
        };
        let mut working = image.to_vec();
        for (dx, dy) in [(1, 0), (-1, 1), (0, 1), (1, 1)] {
            let e = bar(&working, dx, dy, false);
            let d = bar(&e, dx, dy, true);
            for (p, q) in working.iter_mut().zip(&d) {
                *p = p.saturating_sub(*q);
            }
        }
        let e = disc(&working, false);
        disc(&e, true)
    }

    /// Pseudo-random pixels; `keep_one_in` > 1 leaves only about that fraction non-zero.
    fn lcg_image(w: usize, h: usize, seed: u64, keep_one_in: u64) -> Vec<u8> {
        let mut s = seed;
        (0..w * h)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let v = (s >> 33) as u8;
                if !(s >> 20).is_multiple_of(keep_one_in) {
                    0
                } else {
                    v
                }
            })
            .collect()
    }

    /// Bright bars and blobs on a mostly zero background (the fCal case): long runs survive the erosions.
    fn blob_image(w: usize, h: usize) -> Vec<u8> {
        let mut image = lcg_image(w, h, 9, 50);
        for x in 12..w - 12 {
            image[(h / 2) * w + x] = 200;
            image[(h / 2 + 1) * w + x] = 180;
        }
        for y in 10..h - 10 {
            image[y * w + w / 3] = 150;
        }
        for d in 0..20 {
            image[(12 + d) * w + 14 + d] = 120;
            image[(12 + d) * w + 40 - d] = 110;
        }
        for (cx, cy) in [(20, 15), (30, 30)] {
            for dy in 0..4 {
                for dx in 0..4 {
                    image[(cy + dy) * w + cx + dx] = 90 + (dx * dy) as u8;
                }
            }
        }
        image
    }

    #[test]
    fn matches_plus_data_flow() {
        for (w, h, b, r, seed, keep) in [
            (40, 30, 3, 2, 1, 1),
            (41, 37, 5, 3, 2, 4),
            (25, 23, 1, 1, 3, 1),
            (30, 30, 0, 2, 4, 4),
            (33, 29, 4, 0, 5, 1),
            (47, 44, 6, 3, 6, 60),
            (47, 44, 6, 3, 0, 0),
            (47, 44, 6, 3, 0, 1),
        ] {
            let image = match (seed, keep) {
                (0, 0) => vec![0; w * h],
                (0, _) => blob_image(w, h),
                _ => lcg_image(w, h, seed, keep),
            };
            let m = b.max(r) + 1;
            let roi = PixelRect {
                x0: m + 1,
                y0: m,
                x1: w - m - 2,
                y1: h - m,
            };
            let expected = reference(&image, w, h, roi, b, r);
            let mut morph = Morphology::new(w, h, roi, b, r);
            let mut working = image.clone();
            let mut out = vec![0u8; w * h];
            morph.run(&mut working, &mut out);
            assert_eq!(out, expected, "{w}x{h} b={b} r={r}");
        }
    }
}
