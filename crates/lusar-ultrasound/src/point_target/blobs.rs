//! The image operations of [`super::segment`]: Gaussian smoothing, 8-connected blobs above a threshold with their
//! moments and noise, and the sub-pixel axial peak of a blob (the mathematics is in that module's doc).
//!
//! Coordinates inside this module are relative to the search region; results ([`BlobCandidate`]) are in frame pixels.

use nalgebra::Point2;

use crate::segmentation::PixelRect;

/// Below this standard deviation (px) the smoothing is skipped (a kernel narrower than a pixel changes nothing).
const MIN_SMOOTHING_SIGMA_PX: f64 = 0.2;

/// The Gaussian kernel reaches this many standard deviations.
const KERNEL_REACH_SIGMA: f64 = 3.0;

/// One blob above the threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct BlobCandidate {
    /// Mass-weighted centroid (px).
    pub centroid_px: Point2<f64>,
    /// Pixels in the blob.
    pub pixels: usize,
    /// Area (mm²).
    pub area_mm2: f64,
    /// Highest smoothed value (grey levels).
    pub peak: f64,
    /// `Σ (v − T)` over the blob's smoothed values `v` (grey levels × pixels): the ranking score.
    pub mass: f64,
    /// Mass-weighted variances along x and y (px²): the blob's extent.
    pub spread_px2: [f64; 2],
    /// RMS difference (grey levels) between the frame and its smoothed version over the blob: the noise the
    /// smoothing removed.
    pub noise_grey: f64,
    /// Standard error (px) of the centroid along x and y from that noise (see [`super::segment`]'s doc).
    pub centroid_sd_px: [f64; 2],
    /// Its bounding box (pixels, half-open).
    pub bounds: PixelRect,
    /// Whether it touches the search region's edge.
    pub at_region_edge: bool,
}

/// Gaussian kernel of standard deviation `sigma_px`, normalised; `[1]` for a negligible sigma.
fn kernel(sigma_px: f64) -> Vec<f64> {
    if sigma_px < MIN_SMOOTHING_SIGMA_PX {
        return vec![1.0];
    }
    let r = (KERNEL_REACH_SIGMA * sigma_px).ceil() as isize;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-0.5 * (i as f64 / sigma_px).powi(2)).exp())
        .collect();
    let s: f64 = k.iter().sum();
    k.into_iter().map(|v| v / s).collect()
}

/// Separable convolution of a `w x h` buffer, edges clamped.
pub(super) fn smooth(values: &mut [f64], w: usize, h: usize, sigma_px: [f64; 2]) {
    let (kx, ky) = (kernel(sigma_px[0]), kernel(sigma_px[1]));
    let (rx, ry) = ((kx.len() / 2) as isize, (ky.len() / 2) as isize);
    let mut tmp = vec![0.0; w * h];
    if kx.len() > 1 {
        for y in 0..h {
            let row = &values[y * w..(y + 1) * w];
            for x in 0..w {
                let mut a = 0.0;
                for (k, c) in kx.iter().enumerate() {
                    let xx = (x as isize + k as isize - rx).clamp(0, w as isize - 1) as usize;
                    a += c * row[xx];
                }
                tmp[y * w + x] = a;
            }
        }
    } else {
        tmp.copy_from_slice(values);
    }
    if ky.len() > 1 {
        for y in 0..h {
            for x in 0..w {
                let mut a = 0.0;
                for (k, c) in ky.iter().enumerate() {
                    let yy = (y as isize + k as isize - ry).clamp(0, h as isize - 1) as usize;
                    a += c * tmp[yy * w + x];
                }
                values[y * w + x] = a;
            }
        }
    } else {
        values.copy_from_slice(&tmp);
    }
}

/// Accumulators of one blob (coordinates relative to the region).
#[derive(Default)]
struct Moments {
    pixels: usize,
    mass: f64,
    /// Mass-weighted sums of x, y, x², y².
    wx: f64,
    wy: f64,
    wxx: f64,
    wyy: f64,
    /// Unweighted sums of x, y, x², y².
    ux: f64,
    uy: f64,
    uxx: f64,
    uyy: f64,
    /// Σ (raw − smoothed)².
    residual2: f64,
    peak: f64,
    bounds: [usize; 4],
    at_edge: bool,
}

impl Moments {
    /// Adds pixel `(x, y)` with its smoothed and raw values; `at_edge`: it lies on the region's border.
    fn add(&mut self, x: usize, y: usize, smoothed: f64, raw: f64, threshold: f64, at_edge: bool) {
        let v = smoothed - threshold;
        let (xf, yf) = (x as f64, y as f64);
        self.pixels += 1;
        self.mass += v;
        self.wx += v * xf;
        self.wy += v * yf;
        self.wxx += v * xf * xf;
        self.wyy += v * yf * yf;
        self.ux += xf;
        self.uy += yf;
        self.uxx += xf * xf;
        self.uyy += yf * yf;
        self.residual2 += (raw - smoothed).powi(2);
        self.peak = self.peak.max(smoothed);
        self.bounds = [
            self.bounds[0].min(x),
            self.bounds[1].min(y),
            self.bounds[2].max(x + 1),
            self.bounds[3].max(y + 1),
        ];
        self.at_edge |= at_edge;
    }

    /// The candidate these sums describe (`region` offsets the coordinates back to the frame).
    fn candidate(&self, region: PixelRect, rules: &BlobRules) -> BlobCandidate {
        let n = self.pixels as f64;
        // A blob exactly at the threshold has no mass: its pixels are then weighted equally.
        let (mass, cx, cy, vx, vy) = if self.mass > 0.0 {
            let (cx, cy) = (self.wx / self.mass, self.wy / self.mass);
            (
                self.mass,
                cx,
                cy,
                (self.wxx / self.mass - cx * cx).max(0.0),
                (self.wyy / self.mass - cy * cy).max(0.0),
            )
        } else {
            let (cx, cy) = (self.ux / n, self.uy / n);
            (
                0.0,
                cx,
                cy,
                (self.uxx / n - cx * cx).max(0.0),
                (self.uyy / n - cy * cy).max(0.0),
            )
        };
        let noise_grey = (self.residual2 / n).sqrt();
        // Standard error of the centroid (module doc): σ² Σ (x_i − c)² / W².
        let sum_dx2 = (self.uxx - 2.0 * cx * self.ux + n * cx * cx).max(0.0);
        let sum_dy2 = (self.uyy - 2.0 * cy * self.uy + n * cy * cy).max(0.0);
        let weight = if mass > 0.0 { mass } else { n };
        let k = noise_grey * noise_grey / (weight * weight);
        BlobCandidate {
            centroid_px: Point2::new(cx + region.x0 as f64, cy + region.y0 as f64),
            pixels: self.pixels,
            area_mm2: n * rules.spacing[0] * rules.spacing[1],
            peak: self.peak,
            mass,
            spread_px2: [vx, vy],
            noise_grey,
            centroid_sd_px: [(k * sum_dx2).sqrt(), (k * sum_dy2).sqrt()],
            bounds: PixelRect {
                x0: self.bounds[0] + region.x0,
                y0: self.bounds[1] + region.y0,
                x1: self.bounds[2] + region.x0,
                y1: self.bounds[3] + region.y0,
            },
            at_region_edge: self.at_edge,
        }
    }
}

/// What makes a blob, in pixels.
pub(super) struct BlobRules {
    /// The threshold (grey levels, smoothed).
    pub(super) threshold: f64,
    /// Smallest blob kept (pixels).
    pub(super) min_pixels: f64,
    /// Pixel spacing (mm).
    pub(super) spacing: [f64; 2],
}

/// The smoothed region and its blob labels (`w x h`, row-major).
#[derive(Clone, Copy)]
pub(super) struct Grid<'a> {
    /// Smoothed values.
    pub(super) smoothed: &'a [f64],
    /// Blob labels (0 = background).
    pub(super) labels: &'a [u32],
    /// Width.
    pub(super) w: usize,
    /// Height.
    pub(super) h: usize,
}

/// A blob's label and moments.
pub(super) struct Blob {
    /// Its label in the label buffer.
    pub(super) label: u32,
    /// Its description.
    pub(super) candidate: BlobCandidate,
}

/// Finds the 8-connected blobs of `smoothed >= threshold` (`raw`: the region before smoothing), labelling `labels`
/// (0 = background, then 1, 2, ... in scan order). Returns the blobs of at least `min_pixels` and the area (mm²) of
/// the largest blob of any size.
pub(super) fn find_blobs(
    smoothed: &[f64],
    raw: &[f64],
    labels: &mut [u32],
    region: PixelRect,
    rules: &BlobRules,
) -> (Vec<Blob>, f64) {
    let (w, h) = (region.width(), region.height());
    let threshold = rules.threshold;
    let mut blobs = Vec::new();
    let mut largest = 0usize;
    let mut stack: Vec<usize> = Vec::new();
    let mut next: u32 = 0;
    for start in 0..w * h {
        if labels[start] != 0 || smoothed[start] < threshold {
            continue;
        }
        next += 1;
        let label = next;
        labels[start] = label;
        stack.push(start);
        let mut m = Moments {
            bounds: [usize::MAX, usize::MAX, 0, 0],
            ..Default::default()
        };
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            let at_edge = x == 0 || y == 0 || x + 1 == w || y + 1 == h;
            m.add(x, y, smoothed[i], raw[i], threshold, at_edge);
            for dy in -1isize..=1 {
                for dx in -1isize..=1 {
                    let (xx, yy) = (x as isize + dx, y as isize + dy);
                    if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
                        continue;
                    }
                    let j = yy as usize * w + xx as usize;
                    if labels[j] == 0 && smoothed[j] >= threshold {
                        labels[j] = label;
                        stack.push(j);
                    }
                }
            }
        }
        largest = largest.max(m.pixels);
        if (m.pixels as f64) < rules.min_pixels {
            continue;
        }
        blobs.push(Blob {
            label,
            candidate: m.candidate(region, rules),
        });
    }
    (blobs, largest as f64 * rules.spacing[0] * rules.spacing[1])
}

/// The sub-pixel row (region coordinates) of the maximum of the smoothed column profile at column `x` (region
/// coordinates, interpolated between its two neighbouring columns) over the rows of the blob `label`.
/// `fallback` is returned when no row of the blob meets those columns (not possible for a blob's own centroid column
/// unless the blob is not convex across it, e.g. a ring).
pub(super) fn axial_peak(grid: &Grid<'_>, x: f64, label: u32, fallback: f64) -> f64 {
    let Grid {
        smoothed,
        labels,
        w,
        h,
    } = *grid;
    let c0 = (x.floor().max(0.0) as usize).min(w - 1);
    let c1 = (c0 + 1).min(w - 1);
    let a = (x - c0 as f64).clamp(0.0, 1.0);
    let profile = |y: usize| (1.0 - a) * smoothed[y * w + c0] + a * smoothed[y * w + c1];
    let mut best: Option<(usize, f64)> = None;
    for y in 0..h {
        if labels[y * w + c0] != label && labels[y * w + c1] != label {
            continue;
        }
        let v = profile(y);
        if best.is_none_or(|(_, b)| v > b) {
            best = Some((y, v));
        }
    }
    let Some((y, v)) = best else {
        return fallback;
    };
    if y == 0 || y + 1 >= h {
        return y as f64;
    }
    let (up, down) = (profile(y - 1), profile(y + 1));
    let curvature = up - 2.0 * v + down;
    if curvature >= 0.0 {
        return y as f64;
    }
    y as f64 + (0.5 * (up - down) / curvature).clamp(-0.5, 0.5)
}
