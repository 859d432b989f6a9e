//! Bright round blobs (the phantom's spherical fiducials) and their sub-pixel centres.
//!
//! ## Method
//! 1. Threshold `t = median + max(min_contrast, ½ (p_high − median))` of the image's grey levels (`p_high` the
//!    [`HIGH_QUANTILE`] quantile): half way from the background to the brightest structures, never closer to the
//!    background than `min_contrast`.
//! 2. 4-connected components above `t` (scanline flood fill). Components touching the image border are dropped
//!    (their centre would be biased), so are those whose area is outside `[π r_min², π r_max²]`.
//! 3. Shape: the component's second central moments give its ellipse (semi-axes `a ≥ b`, `a = 2√λ₁`,
//!    `b = 2√λ₂` for a uniform ellipse); kept when `b / a ≥ min_axis_ratio` (a sphere images as a near-circle, an
//!    ellipse away from the centre of a wide-angle lens) and `area / (π a b)` is within [`FILL_TOLERANCE`] of 1
//!    (an ellipse, not a ring or a blot).
//! 4. Centre: the grey-level-weighted centroid over the component's bounding box grown by [`CENTROID_GROW_PX`],
//!    with weights `max(I − background, 0)`, `background` the median grey of that box's outline. This uses the
//!    blob's anti-aliased edge, so the centre is sub-pixel (about 0.02 px on a rendered disc of radius 6 px).
//!
//! ## Conventions
//! Pixel `(0, 0)` is the centre of the top-left pixel, x right, y down. The centre of a sphere's image is not
//! exactly the projection of the sphere's centre (perspective: the bias grows as `r² / Z²`, ~1e-3 of the radius for
//! a 3 mm sphere at 100 mm); callers triangulating centres accept it.

use crate::error::{Result, VisionError};
use crate::image::GreyImage;

/// Quantile of the grey levels taken as "the brightest structures" in the threshold.
pub const HIGH_QUANTILE: f64 = 0.999;
/// Largest relative departure of `area / (π a b)` from 1 for an ellipse (a digitised disc of radius 2 px is within
/// ~15 %).
pub const FILL_TOLERANCE: f64 = 0.25;
/// Growth (px) of a blob's bounding box for its centroid: covers the anti-aliased edge below the threshold.
pub const CENTROID_GROW_PX: u32 = 2;

/// Options of [`detect_blobs`].
#[derive(Debug, Clone, PartialEq)]
pub struct BlobConfig {
    /// Smallest blob radius (px). Default 2: below it a blob is a few pixels, its centre noise.
    pub min_radius_px: f64,
    /// Largest blob radius (px). Default 60: an eighth of a 486-pixel image height.
    pub max_radius_px: f64,
    /// Smallest blob contrast above the background (grey levels). Default 20 (as the checkerboard detector's
    /// `min_contrast` order of magnitude: well above sensor noise).
    pub min_contrast: f64,
    /// Smallest ratio of the ellipse's minor to major axis. Default 0.6: a sphere 40° off-axis through a
    /// wide-angle lens.
    pub min_axis_ratio: f64,
}

impl Default for BlobConfig {
    fn default() -> Self {
        BlobConfig {
            min_radius_px: 2.0,
            max_radius_px: 60.0,
            min_contrast: 20.0,
            min_axis_ratio: 0.6,
        }
    }
}

impl BlobConfig {
    /// Checks the values.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, value, reason| {
            Err(VisionError::InvalidConfig {
                field,
                value,
                reason,
            })
        };
        if !(self.min_radius_px > 0.0 && self.min_radius_px.is_finite()) {
            return bad("min_radius_px", self.min_radius_px, "must be positive");
        }
        if !(self.max_radius_px >= self.min_radius_px && self.max_radius_px.is_finite()) {
            return bad(
                "max_radius_px",
                self.max_radius_px,
                "must be >= min_radius_px",
            );
        }
        if !(self.min_contrast > 0.0 && self.min_contrast.is_finite()) {
            return bad("min_contrast", self.min_contrast, "must be positive");
        }
        if !(self.min_axis_ratio > 0.0 && self.min_axis_ratio <= 1.0) {
            return bad("min_axis_ratio", self.min_axis_ratio, "must be in (0, 1]");
        }
        Ok(())
    }
}

/// One bright round blob.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// Sub-pixel centre `[x, y]`.
    pub xy: [f64; 2],
    /// Pixels above the threshold.
    pub area_px: usize,
    /// Semi-major and semi-minor axes of the moment ellipse (px).
    pub axes_px: [f64; 2],
    /// Peak grey level minus the local background.
    pub contrast: f64,
}

impl Blob {
    /// The equivalent radius `√(area / π)` (px).
    pub fn radius_px(&self) -> f64 {
        (self.area_px as f64 / std::f64::consts::PI).sqrt()
    }
}

fn threshold(img: &GreyImage, min_contrast: f64) -> f64 {
    let mut hist = [0usize; 256];
    for &v in img.data() {
        hist[v as usize] += 1;
    }
    let n = img.data().len();
    let quantile = |q: f64| {
        let target = (q * (n - 1) as f64).round() as usize;
        let mut acc = 0;
        for (v, &c) in hist.iter().enumerate() {
            acc += c;
            if acc > target {
                return v as f64;
            }
        }
        255.0
    };
    let median = quantile(0.5);
    let high = quantile(HIGH_QUANTILE);
    median + min_contrast.max(0.5 * (high - median))
}

/// Finds bright round blobs (see the module documentation), sorted by decreasing contrast.
pub fn detect_blobs(img: &GreyImage, config: &BlobConfig) -> Result<Vec<Blob>> {
    config.validate()?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let t = threshold(img, config.min_contrast);
    let data = img.data();
    let above: Vec<bool> = data.iter().map(|&v| f64::from(v) > t).collect();
    let mut seen = vec![false; w * h];
    let mut out = Vec::new();
    let area_min = std::f64::consts::PI * config.min_radius_px * config.min_radius_px;
    let area_max = std::f64::consts::PI * config.max_radius_px * config.max_radius_px;
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !above[start] || seen[start] {
            continue;
        }
        // Flood fill, with moments.
        let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0usize, 0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0usize, 0usize);
        let mut border = false;
        seen[start] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            let (fx, fy) = (x as f64, y as f64);
            n += 1;
            sx += fx;
            sy += fy;
            sxx += fx * fx;
            syy += fy * fy;
            sxy += fx * fy;
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
            if x == 0 || y == 0 || x == w - 1 || y == h - 1 {
                border = true;
            }
            let mut visit = |j: usize| {
                if above[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - w);
            }
            if y + 1 < h {
                visit(i + w);
            }
        }
        let area = n as f64;
        if border || area < area_min || area > area_max {
            continue;
        }
        let (mx, my) = (sx / area, sy / area);
        let (cxx, cyy, cxy) = (
            sxx / area - mx * mx,
            syy / area - my * my,
            sxy / area - mx * my,
        );
        let tr = cxx + cyy;
        let disc = ((cxx - cyy) * (cxx - cyy) / 4.0 + cxy * cxy).sqrt();
        let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(0.0));
        let (a, b) = (2.0 * l1.sqrt(), 2.0 * l2.sqrt());
        if !(a > 0.0) || b / a < config.min_axis_ratio {
            continue;
        }
        let fill = area / (std::f64::consts::PI * a * b);
        if (fill - 1.0).abs() > FILL_TOLERANCE {
            continue;
        }
        // Weighted centroid over the grown box, background from its outline.
        let g = CENTROID_GROW_PX as usize;
        let (bx0, by0) = (x0.saturating_sub(g), y0.saturating_sub(g));
        let (bx1, by1) = ((x1 + g).min(w - 1), (y1 + g).min(h - 1));
        let mut outline = Vec::new();
        for x in bx0..=bx1 {
            outline.push(data[by0 * w + x]);
            outline.push(data[by1 * w + x]);
        }
        for y in by0..=by1 {
            outline.push(data[y * w + bx0]);
            outline.push(data[y * w + bx1]);
        }
        outline.sort_unstable();
        let background = f64::from(outline[outline.len() / 2]);
        let (mut sw, mut swx, mut swy, mut peak) = (0.0, 0.0, 0.0, 0.0f64);
        for y in by0..=by1 {
            for x in bx0..=bx1 {
                let v = f64::from(data[y * w + x]);
                peak = peak.max(v);
                let wgt = (v - background).max(0.0);
                sw += wgt;
                swx += wgt * x as f64;
                swy += wgt * y as f64;
            }
        }
        let contrast = peak - background;
        if !(sw > 0.0) || contrast < config.min_contrast {
            continue;
        }
        out.push(Blob {
            xy: [swx / sw, swy / sw],
            area_px: n,
            axes_px: [a, b],
            contrast,
        });
    }
    out.sort_by(|p, q| q.contrast.total_cmp(&p.contrast));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disc of radius `r` at `(cx, cy)`, area-sampled (16x16 per pixel), grey `fg` on `bg`.
    fn disc(w: u32, h: u32, cx: f64, cy: f64, r: f64, fg: f64, bg: f64) -> Vec<f64> {
        let mut out = vec![bg; (w * h) as usize];
        for y in 0..h {
            for x in 0..w {
                let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
                if d > r + 1.0 {
                    continue;
                }
                let mut inside = 0;
                for sy in 0..16 {
                    for sx in 0..16 {
                        let px = x as f64 - 0.5 + (sx as f64 + 0.5) / 16.0;
                        let py = y as f64 - 0.5 + (sy as f64 + 0.5) / 16.0;
                        if (px - cx).powi(2) + (py - cy).powi(2) <= r * r {
                            inside += 1;
                        }
                    }
                }
                let f = inside as f64 / 256.0;
                out[(y * w + x) as usize] = bg + f * (fg - bg);
            }
        }
        out
    }

    fn image(v: &[f64], w: u32, h: u32) -> GreyImage {
        GreyImage::from_raw(w, h, v.iter().map(|x| x.round() as u8).collect()).unwrap()
    }

    #[test]
    fn sub_pixel_centres_of_discs() {
        let (w, h) = (120, 90);
        let mut worst: f64 = 0.0;
        for (k, &(cx, cy, r)) in [(30.3, 40.7, 6.0), (81.55, 22.1, 4.0), (60.0, 65.25, 9.5)]
            .iter()
            .enumerate()
        {
            let img = image(&disc(w, h, cx, cy, r, 230.0, 60.0), w, h);
            let blobs = detect_blobs(&img, &BlobConfig::default()).unwrap();
            assert_eq!(blobs.len(), 1, "disc {k}");
            let b = blobs[0];
            let e = ((b.xy[0] - cx).powi(2) + (b.xy[1] - cy).powi(2)).sqrt();
            worst = worst.max(e);
            assert!((b.radius_px() - r).abs() < 1.0);
        }
        assert!(worst < 0.05, "centre error {worst} px");
    }

    #[test]
    fn rejects_non_round_and_border_blobs() {
        let (w, h) = (100, 80);
        let mut v: Vec<f64> = vec![60.0; (w * h) as usize];
        // A bar 30 x 4 px (axis ratio ~0.13).
        for y in 20..24 {
            for x in 10..40 {
                v[(y * w + x) as usize] = 230.0;
            }
        }
        // A disc cut by the left border.
        let d = disc(w, h, 1.0, 60.0, 6.0, 230.0, 60.0);
        for (a, b) in v.iter_mut().zip(d) {
            *a = f64::max(*a, b);
        }
        let blobs = detect_blobs(&image(&v, w, h), &BlobConfig::default()).unwrap();
        assert!(blobs.is_empty(), "{blobs:?}");
        // Uniform image: nothing.
        let flat = GreyImage::filled(50, 40, 128).unwrap();
        assert!(
            detect_blobs(&flat, &BlobConfig::default())
                .unwrap()
                .is_empty()
        );
        let bad = BlobConfig {
            min_radius_px: -1.0,
            ..BlobConfig::default()
        };
        assert!(detect_blobs(&flat, &bad).is_err());
    }
}
