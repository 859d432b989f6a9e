//! Dot candidates: the threshold relative to the frame's range, 8-connected components and intensity-weighted
//! centroids (PLUS's `PlusFidSegmentation::Suppress` and `Cluster`).
//!
//! - **Threshold.** After the morphology, pixels below `min + floor((max - min) * percent / 100 + 0.5)` are set to
//!   0, `min` and `max` taken over the whole frame (0 outside the region, so `min` is 0).
//! - **Components.** 8-connected sets of non-zero pixels, found in row-major order of their first pixel.
//! - **Centroid.** `(Σ v x, Σ v y) / Σ v` over the component's pixels `(x, y)` with values `v`: pixel
//!   coordinates with (0, 0) the centre of the top-left pixel (PLUS uses the pixel indices the same way; its
//!   baselines agree with these centroids to their printed precision, see the tests).
//! - **Intensity.** `Σ v / 255` (PLUS's score); with `use_original_intensity`, the original image's `Σ v / 255`
//!   over the component's pixels within [`ORIGINAL_INTENSITY_RADIUS_PX`] of the centroid.
//! - **Accepted** when the centroid is at least [`DOT_EDGE_MARGIN_PX`] inside the region. Candidates are sorted by
//!   intensity, brightest first (ties keep the scan order), and the brightest `max_candidates` kept.

use super::params::{DOT_EDGE_MARGIN_PX, ORIGINAL_INTENSITY_RADIUS_PX, PixelRect};
use super::result::DotCandidate;

/// The threshold PLUS's `Suppress` applies to `image` (0 outside `region`): `floor(max * percent / 100 + 0.5)`.
pub(crate) fn threshold_value(image: &[u8], width: usize, region: PixelRect, percent: f64) -> u8 {
    let mut max = 0u8;
    for y in region.y0..region.y1 {
        let row = &image[y * width + region.x0..y * width + region.x1];
        max = max.max(row.iter().copied().max().unwrap_or(0));
    }
    // The pixels outside the region are 0, so the frame's minimum is 0 (the region never covers the frame: it keeps
    // a margin for the morphology).
    let min = 0u8;
    let range = f64::from(max - min);
    // Same operation order as PLUS: percent / 100 first.
    let step = (range * (percent / 100.0) + 0.5).floor();
    min.saturating_add(step.clamp(0.0, 255.0) as u8)
}

/// Clears the pixels of `region` below `threshold`.
pub(crate) fn apply_threshold(image: &mut [u8], width: usize, region: PixelRect, threshold: u8) {
    for y in region.y0..region.y1 {
        for p in &mut image[y * width + region.x0..y * width + region.x1] {
            if *p < threshold {
                *p = 0;
            }
        }
    }
}

/// Reusable buffers of the component search.
#[derive(Debug, Clone, Default)]
pub(crate) struct DotFinder {
    stack: Vec<(u32, u32)>,
    pixels: Vec<(u32, u32, u8)>,
}

impl DotFinder {
    /// Appends to `out` the accepted components of `image` within `region`, clearing every non-zero pixel of
    /// `region` (so `image` is all 0 on return). `original` is the frame before processing, read only when
    /// `use_original_intensity` is set. Candidates are not sorted here.
    pub(crate) fn find(
        &mut self,
        image: &mut [u8],
        original: &[u8],
        width: usize,
        region: PixelRect,
        use_original_intensity: bool,
        out: &mut Vec<DotCandidate>,
    ) {
        let accept_x = (
            region.x0 as f64 + DOT_EDGE_MARGIN_PX,
            region.x1 as f64 - DOT_EDGE_MARGIN_PX,
        );
        let accept_y = (
            region.y0 as f64 + DOT_EDGE_MARGIN_PX,
            region.y1 as f64 - DOT_EDGE_MARGIN_PX,
        );
        for y in region.y0..region.y1 {
            let row_start = y * width;
            let mut x = region.x0;
            while x < region.x1 {
                // Skip zeros quickly: most of a processed frame is 0.
                match image[row_start + x..row_start + region.x1]
                    .iter()
                    .position(|&v| v != 0)
                {
                    Some(offset) => x += offset,
                    None => break,
                }
                self.flood(image, width, region, x, y);
                let (mut sum, mut sum_x, mut sum_y) = (0u64, 0u64, 0u64);
                for &(px, py, v) in &self.pixels {
                    let v = u64::from(v);
                    sum += v;
                    sum_x += u64::from(px) * v;
                    sum_y += u64::from(py) * v;
                }
                let total = sum as f64;
                let cx = sum_x as f64 / total;
                let cy = sum_y as f64 / total;
                let accepted =
                    cy >= accept_y.0 && cy < accept_y.1 && cx >= accept_x.0 && cx < accept_x.1;
                if accepted {
                    let intensity = if use_original_intensity {
                        let r2 = ORIGINAL_INTENSITY_RADIUS_PX * ORIGINAL_INTENSITY_RADIUS_PX;
                        let s: u64 = self
                            .pixels
                            .iter()
                            .filter(|&&(px, py, _)| {
                                let (dx, dy) = (f64::from(px) - cx, f64::from(py) - cy);
                                dx * dx + dy * dy <= r2
                            })
                            .map(|&(px, py, _)| {
                                u64::from(original[py as usize * width + px as usize])
                            })
                            .sum();
                        s as f64 / f64::from(u8::MAX)
                    } else {
                        total / f64::from(u8::MAX)
                    };
                    out.push(DotCandidate {
                        position_px: [cx, cy],
                        intensity,
                        area_px: self.pixels.len(),
                        minor_semi_axis_px: minor_semi_axis(&self.pixels),
                    });
                }
                x += 1;
            }
        }
    }

    /// Collects the 8-connected component of non-zero pixels containing `(x, y)` into `self.pixels`, clearing
    /// them in `image`. Pixels outside `region` are 0, so the component stays inside it.
    fn flood(&mut self, image: &mut [u8], width: usize, region: PixelRect, x: usize, y: usize) {
        self.pixels.clear();
        self.stack.clear();
        let at = y * width + x;
        self.pixels.push((x as u32, y as u32, image[at]));
        image[at] = 0;
        self.stack.push((x as u32, y as u32));
        while let Some((cx, cy)) = self.stack.pop() {
            let (cx, cy) = (cx as usize, cy as usize);
            let ys = cy.saturating_sub(1).max(region.y0)..(cy + 2).min(region.y1);
            for ny in ys {
                let xs = cx.saturating_sub(1).max(region.x0)..(cx + 2).min(region.x1);
                for nx in xs {
                    let i = ny * width + nx;
                    let v = image[i];
                    if v != 0 {
                        image[i] = 0;
                        self.pixels.push((nx as u32, ny as u32, v));
                        self.stack.push((nx as u32, ny as u32));
                    }
                }
            }
        }
    }
}

/// The minor semi-axis (pixels) of the uniform ellipse with the same second moments as the pixel set (each pixel
/// counted once, whatever its value): `2 sqrt(λ_min)` of the coordinates' covariance (a uniform ellipse of semi-axis
/// `a` has variance `a² / 4` along it), and at least half a pixel (a blob one pixel thick).
fn minor_semi_axis(pixels: &[(u32, u32, u8)]) -> f64 {
    let n = pixels.len() as f64;
    let (mut sx, mut sy) = (0.0, 0.0);
    for &(x, y, _) in pixels {
        sx += f64::from(x);
        sy += f64::from(y);
    }
    let (mx, my) = (sx / n, sy / n);
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for &(x, y, _) in pixels {
        let (dx, dy) = (f64::from(x) - mx, f64::from(y) - my);
        xx += dx * dx;
        xy += dx * dy;
        yy += dy * dy;
    }
    let (xx, xy, yy) = (xx / n, xy / n, yy / n);
    let half_trace = (xx + yy) / 2.0;
    let lambda_min = half_trace - (((xx - yy) / 2.0).powi(2) + xy * xy).sqrt();
    (2.0 * lambda_min.max(0.0).sqrt()).max(0.5)
}

/// Sorts `candidates` brightest first (a stable sort: equal intensities keep the scan order) and keeps the first
/// `max`. Returns how many there were before.
pub(crate) fn rank(candidates: &mut Vec<DotCandidate>, max: usize) -> usize {
    candidates.sort_by(|a, b| b.intensity.total_cmp(&a.intensity));
    let found = candidates.len();
    candidates.truncate(max);
    found
}
