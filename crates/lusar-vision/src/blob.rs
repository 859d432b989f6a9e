//! Bright round blobs (the phantom's spherical fiducials) and their sub-pixel centres.
//!
//! ## Method
//! 1. 4-connected components brighter than `median + min_contrast` (the image's median grey: the background).
//! 2. Each component is cut at its own half maximum: `b + ½ (peak − b)`, `b` the median grey of the outline of its
//!    bounding box grown by `CENTROID_GROW_PX`; the 4-connected region above it around the peak is the blob. A
//!    threshold per blob, not per image: a sphere lit less (farther from the light, a darker part of the image)
//!    is not lost to a brighter one (an image-wide threshold half way to the brightest structure lost the dimmest
//!    of the virtual lab's four fiducials, contrast 29 against 158). Regions touching the image border are dropped
//!    (their centre would be biased), so are those whose area is outside `[π r_min², π r_max²]`.
//! 3. Shape: the region's second central moments give its ellipse (semi-axes `a ≥ b`, `a = 2√λ₁`,
//!    `b = 2√λ₂` for a uniform ellipse); kept when `b / a ≥ min_axis_ratio` (a sphere images as a near-circle, an
//!    ellipse away from the centre of a wide-angle lens) and `area / (π a b)` is within `FILL_TOLERANCE` of 1
//!    (an ellipse, not a ring or a blot).
//! 4. Centre: the grey-level-weighted centroid over the component's bounding box grown by `CENTROID_GROW_PX`,
//!    with weights `max(I − background, 0)`, `background` the median grey of that box's outline. This uses the
//!    blob's anti-aliased edge, so the centre is sub-pixel (about 0.02 px on a rendered disc of radius 6 px).
//!
//! ## Conventions
//! Pixel `(0, 0)` is the centre of the top-left pixel, x right, y down. The centre of a sphere's image is not
//! exactly the projection of the sphere's centre (perspective: the bias grows as `r² / Z²`, ~1e-3 of the radius for
//! a 3 mm sphere at 100 mm); callers triangulating centres accept it.

use crate::error::{Result, VisionError};
use crate::image::GreyImage;

/// Largest relative departure of `area / (π a b)` from 1 for an ellipse (a digitised disc of radius 2 px is within
/// ~15 %).
pub(crate) const FILL_TOLERANCE: f64 = 0.25;
/// Growth (px) of a blob's bounding box for its centroid: covers the anti-aliased edge below the threshold.
pub(crate) const CENTROID_GROW_PX: u32 = 2;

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
    /// Pixels above the blob's half-maximum threshold.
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

fn median_grey(img: &GreyImage) -> f64 {
    let mut hist = [0usize; 256];
    for &v in img.data() {
        hist[v as usize] += 1;
    }
    let target = img.data().len() / 2;
    let mut acc = 0;
    for (v, &c) in hist.iter().enumerate() {
        acc += c;
        if acc > target {
            return v as f64;
        }
    }
    255.0
}

/// A 4-connected region found by flood fill: its pixels' moments and bounding box.
#[derive(Default)]
struct Region {
    n: usize,
    sx: f64,
    sy: f64,
    sxx: f64,
    syy: f64,
    sxy: f64,
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    border: bool,
    /// The brightest pixel (index) and its grey level.
    peak: (usize, u8),
}

/// Flood fills from `start` over the pixels `inside` accepts, marking them in `seen`.
fn flood(
    data: &[u8],
    w: usize,
    h: usize,
    start: usize,
    inside: impl Fn(usize) -> bool,
    seen: &mut [bool],
    stack: &mut Vec<usize>,
) -> Region {
    let mut r = Region {
        x0: usize::MAX,
        y0: usize::MAX,
        peak: (start, data[start]),
        ..Region::default()
    };
    seen[start] = true;
    stack.clear();
    stack.push(start);
    while let Some(i) = stack.pop() {
        let (x, y) = (i % w, i / w);
        let (fx, fy) = (x as f64, y as f64);
        r.n += 1;
        r.sx += fx;
        r.sy += fy;
        r.sxx += fx * fx;
        r.syy += fy * fy;
        r.sxy += fx * fy;
        r.x0 = r.x0.min(x);
        r.x1 = r.x1.max(x);
        r.y0 = r.y0.min(y);
        r.y1 = r.y1.max(y);
        if data[i] > r.peak.1 {
            r.peak = (i, data[i]);
        }
        if x == 0 || y == 0 || x == w - 1 || y == h - 1 {
            r.border = true;
        }
        let mut visit = |j: usize| {
            if !seen[j] && inside(j) {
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
    r
}

/// The median grey of the outline of a region's bounding box grown by `g` pixels.
fn outline_median(data: &[u8], w: usize, h: usize, r: &Region, g: usize) -> f64 {
    let (bx0, by0) = (r.x0.saturating_sub(g), r.y0.saturating_sub(g));
    let (bx1, by1) = ((r.x1 + g).min(w - 1), (r.y1 + g).min(h - 1));
    let mut outline = Vec::with_capacity(2 * (bx1 - bx0 + by1 - by0 + 2));
    for x in bx0..=bx1 {
        outline.push(data[by0 * w + x]);
        outline.push(data[by1 * w + x]);
    }
    for y in by0..=by1 {
        outline.push(data[y * w + bx0]);
        outline.push(data[y * w + bx1]);
    }
    outline.sort_unstable();
    f64::from(outline[outline.len() / 2])
}

/// Finds bright round blobs (see the module documentation), sorted by decreasing contrast.
pub fn detect_blobs(img: &GreyImage, config: &BlobConfig) -> Result<Vec<Blob>> {
    config.validate()?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let data = img.data();
    let low = median_grey(img) + config.min_contrast;
    let mut seen = vec![false; w * h];
    let mut seen_half = vec![false; w * h];
    let mut out = Vec::new();
    let area_min = std::f64::consts::PI * config.min_radius_px * config.min_radius_px;
    let area_max = std::f64::consts::PI * config.max_radius_px * config.max_radius_px;
    let mut stack = Vec::new();
    for start in 0..w * h {
        if seen[start] || f64::from(data[start]) <= low {
            continue;
        }
        // 1. The component above the low threshold, and its own background and peak.
        let comp = flood(
            data,
            w,
            h,
            start,
            |j| f64::from(data[j]) > low,
            &mut seen,
            &mut stack,
        );
        let local_bg = outline_median(data, w, h, &comp, CENTROID_GROW_PX as usize);
        let half = local_bg + 0.5 * (f64::from(comp.peak.1) - local_bg);
        // 2. Its half-maximum region around the peak.
        let r = flood(
            data,
            w,
            h,
            comp.peak.0,
            |j| f64::from(data[j]) > half,
            &mut seen_half,
            &mut stack,
        );
        let area = r.n as f64;
        if r.border || area < area_min || area > area_max {
            continue;
        }
        // 3. Shape.
        let (mx, my) = (r.sx / area, r.sy / area);
        let (cxx, cyy, cxy) = (
            r.sxx / area - mx * mx,
            r.syy / area - my * my,
            r.sxy / area - mx * my,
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
        // 4. Weighted centroid over the grown box, background from its outline.
        let g = CENTROID_GROW_PX as usize;
        let background = outline_median(data, w, h, &r, g);
        let (bx0, by0) = (r.x0.saturating_sub(g), r.y0.saturating_sub(g));
        let (bx1, by1) = ((r.x1 + g).min(w - 1), (r.y1 + g).min(h - 1));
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
            area_px: r.n,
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
