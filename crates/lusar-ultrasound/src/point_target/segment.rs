//! Segmentation of one point target (a pinhead, a bead) in an 8-bit B-mode frame.
//!
//! # Method
//! 1. **Region.** The search region ([`PointTargetConfig::search_region`], the whole frame by default) clipped to
//!    the frame.
//! 2. **Smoothing.** A separable Gaussian with the point-spread function's standard deviations,
//!    `σ = FWHM / (2 √(2 ln 2))` per axis ([`PointTargetConfig::psf_fwhm_mm`] over the pixel spacing): the matched
//!    filter of a point echo, which averages the speckle inside one resolution cell. Edges are clamped to the region.
//! 3. **Threshold.** `T = min + f (max − min)` over the smoothed region, `f` =
//!    [`PointTargetConfig::threshold_fraction`]: relative to the frame's range, so it does not depend on the gain.
//! 4. **Blobs.** 8-connected components of the pixels at or above `T`. Each has its area, its peak, its mass
//!    `Σ (v − T)` and its mass-weighted centroid and second moments. Blobs smaller than
//!    [`PointTargetConfig::min_blob_area_mm2`] are speckle and dropped. The rest are ranked by mass, largest first:
//!    a specular target's echo is both brighter and wider than a speckle spot.
//! 5. **Checks.** No blob: [`PointTargetFailure::NoBlob`]. The runner-up's mass over the best's
//!    ([`PointTarget::runner_up_ratio`]) above [`PointTargetConfig::max_runner_up_ratio`]: two targets or a strong
//!    artefact, [`PointTargetFailure::Ambiguous`]. The best blob touching the region's edge is cut by it:
//!    [`PointTargetFailure::AtRegionEdge`].
//! 6. **Position** of the echo ([`PositionEstimator`]): the lateral position is the blob's centroid `x` (the echo of a
//!    sphere is symmetric about its axis); the axial position is the sub-pixel maximum of the smoothed column
//!    profile at that `x` (a parabola through the highest sample and its neighbours), [`PositionEstimator::AxialPeak`],
//!    or the blob's centroid `y`, [`PositionEstimator::Centroid`]. A sphere's echo is an arc, concave towards the
//!    transducer, whose arms lie deeper than its top: the centroid is pulled deeper by an amount that depends on the
//!    threshold; the peak is not. On the virtual lab's 22 pinhead frames (narrow-100 rig, seed 5;
//!    `crates/lusar-sim/tests/pinhead_reconstruction.rs`) the axial peak lies 0.84 px (0.084 mm) below the sphere's
//!    true top on average, the centroid 1.41 px; laterally both are within 0.03 px on average, 0.17 px RMS.
//! 7. **Front-surface correction.** The echo comes from the part of the sphere nearest the transducer, so the centre
//!    lies one radius deeper along the beam (image +y). With [`PointTargetConfig::front_surface_radius_mm`] set, the
//!    estimate is shifted by `radius / sy` pixels. A sphere whose centre is off the image plane by `dz` (the elevation
//!    slab) echoes from `√(R² − dz²)` above its centre: the shift by `R` is exact for `dz = 0` and overshoots by
//!    `R − √(R² − dz²)` otherwise (0.016 mm for `dz` = 0.2 mm and `R` = 1.25 mm).
//!
//! # Uncertainty
//! The position's covariance (px²) is diagonal, per axis the sum of two terms:
//! - **noise**: the standard error of the weighted centroid `c = Σ w_i x_i / W`. Pixel noise of standard deviation
//!   `σ`, white, smoothed by a kernel `k` (Σ k = 1) before it enters the weights, gives
//!   `var(c) = Σ_ij a_i a_j cov(w_i, w_j) ≈ σ² Σ_i a_i²` with `a_i = (x_i − c) / W` (the kernel's correlation sums
//!   to 1 where `a` varies slowly across it), so `var(c) = σ² Σ (x_i − c)² / W²`: the smoothing spreads the noise but
//!   does not remove it from a centroid. `σ` is estimated as the RMS difference between the frame and its smoothed
//!   version over the blob ([`BlobCandidate::noise_grey`]); speckle is not white (it is correlated over a
//!   resolution cell, which would raise the variance) and that difference also holds echo structure finer than the
//!   kernel (which raises the estimate): on the lab the two roughly cancel laterally (the term is 0.18-0.20 px, the
//!   lateral errors' RMS 0.17 px). The same term is used for the axial peak;
//! - **floor** ([`PointTargetConfig::position_floor_mm`]): what the noise does not show, the echo's shape. The beam's
//!   elevation slab (Gaussian, `σ_z` = FWHM / 2.355) integrates the sphere's surface across elevation, whose points
//!   at `dz` lie `≈ dz² / 2R` deeper than the top: the echo's axial peak sits about `σ_z² / 2R` below the top (0.10
//!   mm for the paper's 1.2 mm slab and 1.25 mm pinhead; 0.084 mm measured on the lab, where the smoothing adds to
//!   it). The lateral position has no such bias (the echo is symmetric about the sphere's axis).
//!
//! It is an estimate. On the lab, mapped through the true transforms with the elevation term of
//! [`super::ReconstructionConfig::elevation_sd_mm`], the mean squared Mahalanobis distance of the 22 estimates from
//! the true centre is 2.66 (3 for a right covariance).
//!
//! # Conventions
//! Pixels `(x, y)` = (column, row), (0, 0) the centre of the top-left pixel; images 8-bit, row-major, `width *
//! height` bytes; spacing `[sx, sy]` in mm per pixel (x along the array, y in depth); mm-valued settings are
//! converted with that spacing.

use nalgebra::{Matrix2, Point2};

use super::blobs::{BlobRules, Grid, axial_peak, find_blobs, smooth};
use crate::error::{Result, UltrasoundError};
use crate::segmentation::{PixelRect, check_image};

pub use super::blobs::BlobCandidate;

/// FWHM of a Gaussian over its standard deviation: `2 √(2 ln 2)`.
pub const FWHM_PER_SIGMA: f64 = 2.354_820_045_030_949;

/// Default point-spread function FWHM `[lateral, axial]` (mm): a 10 MHz linear array (the paper's), lateral ≈
/// λ · F-number ≈ 0.154 mm · 4 ≈ 0.6 mm, axial ≈ a two-cycle pulse, 2 × 0.154 mm ≈ 0.3 mm. The virtual lab's
/// transducer (`lusar_sim::apparatus::Transducer`) has the same figures for the same reasons.
pub const DEFAULT_PSF_FWHM_MM: [f64; 2] = [0.6, 0.3];

/// Default threshold fraction: half the smoothed range. The log-compressed echo of a specular target reaches the top
/// of the range while speckle sits in its lower third (the lab's speckle at −38 dB over a 50 dB display range is at
/// 24 % of it), so half the range separates them with margin on both sides.
pub const DEFAULT_THRESHOLD_FRACTION: f64 = 0.5;

/// Default smallest blob (mm²): half a resolution cell of the default PSF (0.6 × 0.3 mm / 2). A blob narrower than
/// one cell cannot be an echo of anything: it is a speckle maximum that crossed the threshold.
pub const DEFAULT_MIN_BLOB_AREA_MM2: f64 = 0.09;

/// Default largest runner-up mass ratio: a second blob with half the best one's mass is a second target or an
/// artefact as strong as the echo (reverberation, a wire), and the frame is reported as ambiguous.
pub const DEFAULT_MAX_RUNNER_UP_RATIO: f64 = 0.5;

/// Default floor of the position uncertainty `[lateral, axial]` (mm, standard deviations): laterally 0 (the echo of
/// a sphere is symmetric about its axis), axially the elevation sag `σ_z² / 2R` of the module doc for the paper's
/// beam (1.2 mm elevation FWHM) and pinhead (R = 1.25 mm): 0.10 mm.
pub const DEFAULT_POSITION_FLOOR_MM: [f64; 2] = [0.0, 0.10];

/// Default number of ranked candidates kept in the result (for diagnostics).
pub const DEFAULT_MAX_CANDIDATES: usize = 5;

/// A range (max − min of the smoothed region) below this many grey levels is a blank frame: nothing can stand out.
const MIN_RANGE_GREY: f64 = 1.0;

/// How the axial position of the echo is estimated (the lateral one is always the blob's centroid).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PositionEstimator {
    /// The sub-pixel maximum of the smoothed column profile through the centroid's `x`: the top of the echo.
    AxialPeak,
    /// The blob's mass-weighted centroid `y` (deeper than the top for a curved echo).
    Centroid,
}

/// Settings of [`segment_point_target`].
#[derive(Debug, Clone, PartialEq)]
pub struct PointTargetConfig {
    /// The point-spread function's full widths at half maximum `[lateral (x), axial (y)]` (mm): the smoothing and
    /// the resolution cell. Default [`DEFAULT_PSF_FWHM_MM`]. 0 on an axis: no smoothing along it.
    pub psf_fwhm_mm: [f64; 2],
    /// The threshold as a fraction of the smoothed region's range, in `(0, 1)`. Default
    /// [`DEFAULT_THRESHOLD_FRACTION`].
    pub threshold_fraction: f64,
    /// Smallest blob kept (mm²). Default [`DEFAULT_MIN_BLOB_AREA_MM2`].
    pub min_blob_area_mm2: f64,
    /// Where to search (pixels, half-open); `None` (default): the whole frame.
    pub search_region: Option<PixelRect>,
    /// The axial estimator. Default [`PositionEstimator::AxialPeak`] (see the module doc).
    pub estimator: PositionEstimator,
    /// Largest accepted ratio of the runner-up's mass to the best blob's, in `(0, 1]` (1: never ambiguous).
    /// Default [`DEFAULT_MAX_RUNNER_UP_RATIO`].
    pub max_runner_up_ratio: f64,
    /// The target's radius (mm) for the front-surface correction; `None` (default): the echo's position is
    /// reported uncorrected.
    pub front_surface_radius_mm: Option<f64>,
    /// Floor of the position uncertainty `[lateral (x), axial (y)]` (mm, standard deviations). Default
    /// [`DEFAULT_POSITION_FLOOR_MM`].
    pub position_floor_mm: [f64; 2],
    /// Ranked candidates kept in the result. Default [`DEFAULT_MAX_CANDIDATES`].
    pub max_candidates: usize,
}

impl Default for PointTargetConfig {
    fn default() -> Self {
        Self {
            psf_fwhm_mm: DEFAULT_PSF_FWHM_MM,
            threshold_fraction: DEFAULT_THRESHOLD_FRACTION,
            min_blob_area_mm2: DEFAULT_MIN_BLOB_AREA_MM2,
            search_region: None,
            estimator: PositionEstimator::AxialPeak,
            max_runner_up_ratio: DEFAULT_MAX_RUNNER_UP_RATIO,
            front_surface_radius_mm: None,
            position_floor_mm: DEFAULT_POSITION_FLOOR_MM,
            max_candidates: DEFAULT_MAX_CANDIDATES,
        }
    }
}

fn bad(message: String) -> UltrasoundError {
    UltrasoundError::PointTarget(message)
}

impl PointTargetConfig {
    /// Checks every setting: an error names the setting and its value.
    pub fn validate(&self) -> Result<()> {
        for (axis, v) in ["lateral", "axial"].iter().zip(self.psf_fwhm_mm) {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(format!(
                    "psf_fwhm_mm ({axis}) must be finite and >= 0, got {v}"
                )));
            }
        }
        let f = self.threshold_fraction;
        if !(f > 0.0 && f < 1.0) {
            return Err(bad(format!(
                "threshold_fraction must be in (0, 1), got {f}"
            )));
        }
        let a = self.min_blob_area_mm2;
        if !(a.is_finite() && a >= 0.0) {
            return Err(bad(format!(
                "min_blob_area_mm2 must be finite and >= 0, got {a}"
            )));
        }
        let r = self.max_runner_up_ratio;
        if !(r > 0.0 && r <= 1.0) {
            return Err(bad(format!(
                "max_runner_up_ratio must be in (0, 1], got {r}"
            )));
        }
        if let Some(r) = self.front_surface_radius_mm
            && !(r.is_finite() && r >= 0.0)
        {
            return Err(bad(format!(
                "front_surface_radius_mm must be finite and >= 0, got {r}"
            )));
        }
        let p = self.position_floor_mm;
        if !p.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return Err(bad(format!(
                "position_floor_mm must be finite and >= 0, got {p:?}"
            )));
        }
        Ok(())
    }
}

/// The point target found in a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PointTarget {
    /// Where the echo is (px), before any front-surface correction.
    pub echo_px: Point2<f64>,
    /// The target's estimate (px): `echo_px` shifted by [`PointTarget::front_surface_shift_px`] along +y.
    pub px: Point2<f64>,
    /// The front-surface shift applied (px along +y; 0 without the correction).
    pub front_surface_shift_px: f64,
    /// Covariance of `px` (px²), see the module doc.
    pub covariance_px: Matrix2<f64>,
    /// The blob it came from.
    pub blob: BlobCandidate,
    /// The runner-up blob's mass over this one's, `None` when it is the only blob.
    pub runner_up_ratio: Option<f64>,
}

/// Why a frame gave no point target.
#[derive(Debug, Clone, PartialEq)]
pub enum PointTargetFailure {
    /// The search region has no pixel inside the frame.
    EmptyRegion,
    /// The smoothed region is flat (its range is below one grey level).
    Flat,
    /// No blob above the threshold reaches the smallest area.
    NoBlob {
        /// Area (mm²) of the largest blob found (0 when none crossed the threshold).
        largest_area_mm2: f64,
    },
    /// A second blob almost as strong as the best.
    Ambiguous {
        /// Runner-up mass over the best's.
        ratio: f64,
    },
    /// The best blob touches the search region's edge: it may be cut.
    AtRegionEdge,
}

impl std::fmt::Display for PointTargetFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::EmptyRegion => write!(f, "the search region has no pixel inside the frame"),
            Self::Flat => write!(f, "the frame is flat (no contrast in the search region)"),
            Self::NoBlob { largest_area_mm2 } => write!(
                f,
                "no blob above the threshold is large enough (largest {largest_area_mm2:.3} mm²)"
            ),
            Self::Ambiguous { ratio } => write!(
                f,
                "ambiguous: a second blob has {:.0} % of the best one's mass",
                100.0 * ratio
            ),
            Self::AtRegionEdge => write!(f, "the target touches the search region's edge"),
        }
    }
}

/// The segmentation of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PointTargetSegmentation {
    /// The search region used (pixels, half-open).
    pub region: PixelRect,
    /// The threshold on the smoothed image (grey levels).
    pub threshold: f64,
    /// Blobs at least the smallest area (before truncation to `max_candidates`).
    pub blobs_found: usize,
    /// The best blobs, largest mass first (at most `max_candidates`).
    pub candidates: Vec<BlobCandidate>,
    /// The target, or why there is none.
    pub outcome: std::result::Result<PointTarget, PointTargetFailure>,
}

/// The region clipped to the frame.
fn clip_region(region: Option<PixelRect>, width: usize, height: usize) -> PixelRect {
    let full = PixelRect {
        x0: 0,
        y0: 0,
        x1: width,
        y1: height,
    };
    match region {
        None => full,
        Some(r) => PixelRect {
            x0: r.x0.min(width),
            y0: r.y0.min(height),
            x1: r.x1.min(width),
            y1: r.y1.min(height),
        },
    }
}

/// Finds the point target in one frame (8-bit, row-major, `width * height` bytes; `spacing_mm` = `[sx, sy]` mm per
/// pixel): see the module doc. An error for a buffer that does not match its size, a non-positive spacing or an
/// invalid configuration; a frame without a usable target is an `Ok` result whose `outcome` says why.
pub fn segment_point_target(
    image: &[u8],
    width: usize,
    height: usize,
    spacing_mm: [f64; 2],
    config: &PointTargetConfig,
) -> Result<PointTargetSegmentation> {
    check_image(image, width, height)?;
    config.validate()?;
    if !spacing_mm.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(bad(format!(
            "pixel spacing must be finite and positive, got {spacing_mm:?} mm"
        )));
    }
    let region = clip_region(config.search_region, width, height);
    let mut result = PointTargetSegmentation {
        region,
        threshold: 0.0,
        blobs_found: 0,
        candidates: Vec::new(),
        outcome: Err(PointTargetFailure::EmptyRegion),
    };
    if region.is_empty() {
        return Ok(result);
    }
    let (w, h) = (region.width(), region.height());
    let raw: Vec<f64> = (region.y0..region.y1)
        .flat_map(|y| image[y * width + region.x0..y * width + region.x1].iter())
        .map(|&v| f64::from(v))
        .collect();
    let mut smoothed = raw.clone();
    let sigma_px = [
        config.psf_fwhm_mm[0] / FWHM_PER_SIGMA / spacing_mm[0],
        config.psf_fwhm_mm[1] / FWHM_PER_SIGMA / spacing_mm[1],
    ];
    smooth(&mut smoothed, w, h, sigma_px);
    let (min, max) = smoothed
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if !(max - min >= MIN_RANGE_GREY) {
        result.outcome = Err(PointTargetFailure::Flat);
        return Ok(result);
    }
    let threshold = min + config.threshold_fraction * (max - min);
    result.threshold = threshold;
    let rules = BlobRules {
        threshold,
        min_pixels: config.min_blob_area_mm2 / (spacing_mm[0] * spacing_mm[1]),
        spacing: spacing_mm,
    };
    let mut labels = vec![0u32; w * h];
    let (mut blobs, largest_area_mm2) = find_blobs(&smoothed, &raw, &mut labels, region, &rules);
    blobs.sort_by(|a, b| b.candidate.mass.total_cmp(&a.candidate.mass));
    result.blobs_found = blobs.len();
    result.candidates = blobs
        .iter()
        .take(config.max_candidates)
        .map(|b| b.candidate.clone())
        .collect();
    let Some(best) = blobs.first() else {
        result.outcome = Err(PointTargetFailure::NoBlob { largest_area_mm2 });
        return Ok(result);
    };
    let runner_up_ratio = blobs.get(1).map(|b| {
        if best.candidate.mass > 0.0 {
            b.candidate.mass / best.candidate.mass
        } else {
            1.0
        }
    });
    if let Some(ratio) = runner_up_ratio
        && ratio > config.max_runner_up_ratio
    {
        result.outcome = Err(PointTargetFailure::Ambiguous { ratio });
        return Ok(result);
    }
    let blob = &best.candidate;
    if blob.at_region_edge {
        result.outcome = Err(PointTargetFailure::AtRegionEdge);
        return Ok(result);
    }
    let echo_y = match config.estimator {
        PositionEstimator::Centroid => blob.centroid_px.y,
        PositionEstimator::AxialPeak => {
            let x = blob.centroid_px.x - region.x0 as f64;
            let grid = Grid {
                smoothed: &smoothed,
                labels: &labels,
                w,
                h,
            };
            let fallback = blob.centroid_px.y - region.y0 as f64;
            axial_peak(&grid, x, best.label, fallback) + region.y0 as f64
        }
    };
    let echo_px = Point2::new(blob.centroid_px.x, echo_y);
    let shift = config
        .front_surface_radius_mm
        .map_or(0.0, |r| r / spacing_mm[1]);
    let floor = [
        config.position_floor_mm[0] / spacing_mm[0],
        config.position_floor_mm[1] / spacing_mm[1],
    ];
    let sd = blob.centroid_sd_px;
    let covariance_px = Matrix2::new(
        sd[0] * sd[0] + floor[0] * floor[0],
        0.0,
        0.0,
        sd[1] * sd[1] + floor[1] * floor[1],
    );
    result.outcome = Ok(PointTarget {
        echo_px,
        px: Point2::new(echo_px.x, echo_px.y + shift),
        front_surface_shift_px: shift,
        covariance_px,
        blob: blob.clone(),
        runner_up_ratio,
    });
    Ok(result)
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 120;
    const H: usize = 90;
    const SPACING: [f64; 2] = [0.1, 0.1];

    /// A deterministic background of 30 ± 10 grey levels (an integer hash, no RNG needed).
    fn background() -> Vec<f64> {
        (0..W * H)
            .map(|i| {
                let mut z = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
                z ^= z >> 29;
                z = z.wrapping_mul(0xbf58_476d_1ce4_e5b9);
                30.0 + ((z >> 40) % 21) as f64 - 10.0
            })
            .collect()
    }

    /// Adds a Gaussian spot of `peak` grey levels at `(x0, y0)` px with standard deviations 2.5 x 1.3 px (the
    /// default PSF's at 0.1 mm/px).
    fn add_spot(img: &mut [f64], x0: f64, y0: f64, peak: f64) {
        for y in 0..H {
            for x in 0..W {
                let (dx, dy) = ((x as f64 - x0) / 2.5, (y as f64 - y0) / 1.3);
                img[y * W + x] += peak * (-0.5 * (dx * dx + dy * dy)).exp();
            }
        }
    }

    fn bytes(img: &[f64]) -> Vec<u8> {
        img.iter()
            .map(|v| v.round().clamp(0.0, 255.0) as u8)
            .collect()
    }

    fn segment(img: &[u8], config: &PointTargetConfig) -> PointTargetSegmentation {
        segment_point_target(img, W, H, SPACING, config).unwrap()
    }

    #[test]
    fn finds_a_spot_to_a_tenth_of_a_pixel_with_either_estimator() {
        let mut img = background();
        add_spot(&mut img, 61.3, 40.7, 200.0);
        let img = bytes(&img);
        for estimator in [PositionEstimator::AxialPeak, PositionEstimator::Centroid] {
            let config = PointTargetConfig {
                estimator,
                ..Default::default()
            };
            let s = segment(&img, &config);
            let t = s.outcome.as_ref().unwrap();
            let (ex, ey) = (t.px.x - 61.3, t.px.y - 40.7);
            assert!(
                ex.abs() < 0.1 && ey.abs() < 0.1,
                "{estimator:?}: error ({ex:.3}, {ey:.3}) px"
            );
            assert_eq!(t.px, t.echo_px);
            assert_eq!(t.front_surface_shift_px, 0.0);
            assert!(t.blob.pixels > 20, "{}", t.blob.pixels);
            assert!(s.blobs_found >= 1 && !s.candidates.is_empty());
            // The covariance is the floor plus a positive noise term.
            let floor_y = DEFAULT_POSITION_FLOOR_MM[1] / SPACING[1];
            assert!(t.covariance_px[(0, 0)] > 0.0);
            assert!(t.covariance_px[(1, 1)] > floor_y * floor_y);
        }
    }

    #[test]
    fn front_surface_correction_shifts_by_the_radius() {
        let mut img = background();
        add_spot(&mut img, 50.0, 30.0, 200.0);
        let img = bytes(&img);
        let plain = segment(&img, &PointTargetConfig::default());
        let corrected = segment(
            &img,
            &PointTargetConfig {
                front_surface_radius_mm: Some(1.25),
                ..Default::default()
            },
        );
        let (p, c) = (plain.outcome.unwrap(), corrected.outcome.unwrap());
        assert_eq!(c.echo_px, p.echo_px);
        assert!((c.front_surface_shift_px - 12.5).abs() < 1e-12);
        assert!((c.px.y - p.px.y - 12.5).abs() < 1e-12 && c.px.x == p.px.x);
    }

    #[test]
    fn blank_ambiguous_cut_and_regions() {
        // Flat.
        let flat = vec![40u8; W * H];
        let s = segment(&flat, &PointTargetConfig::default());
        assert_eq!(s.outcome, Err(PointTargetFailure::Flat));
        // Two equal spots: ambiguous; a search region around one of them finds it.
        let mut img = background();
        add_spot(&mut img, 30.0, 40.0, 200.0);
        add_spot(&mut img, 90.0, 40.0, 190.0);
        let img = bytes(&img);
        let s = segment(&img, &PointTargetConfig::default());
        match s.outcome {
            Err(PointTargetFailure::Ambiguous { ratio }) => assert!(ratio > 0.8, "{ratio}"),
            other => panic!("{other:?}"),
        }
        assert_eq!(s.candidates.len(), 2);
        let region = PixelRect {
            x0: 60,
            y0: 20,
            x1: 120,
            y1: 70,
        };
        let s = segment(
            &img,
            &PointTargetConfig {
                search_region: Some(region),
                ..Default::default()
            },
        );
        let t = s.outcome.unwrap();
        assert!((t.px.x - 90.0).abs() < 0.2, "{}", t.px);
        assert_eq!(s.region, region);
        // Accepting any runner-up takes the stronger spot.
        let s = segment(
            &img,
            &PointTargetConfig {
                max_runner_up_ratio: 1.0,
                ..Default::default()
            },
        );
        assert!((s.outcome.unwrap().px.x - 30.0).abs() < 0.2);
        // A region cutting through the spot.
        let s = segment(
            &img,
            &PointTargetConfig {
                search_region: Some(PixelRect {
                    x0: 0,
                    y0: 0,
                    x1: 32,
                    y1: 90,
                }),
                ..Default::default()
            },
        );
        assert_eq!(s.outcome, Err(PointTargetFailure::AtRegionEdge));
        // A region outside the frame.
        let s = segment(
            &img,
            &PointTargetConfig {
                search_region: Some(PixelRect {
                    x0: 500,
                    y0: 0,
                    x1: 600,
                    y1: 90,
                }),
                ..Default::default()
            },
        );
        assert_eq!(s.outcome, Err(PointTargetFailure::EmptyRegion));
        // A smallest area larger than the spot: no blob, and the largest one is named.
        let s = segment(
            &img,
            &PointTargetConfig {
                min_blob_area_mm2: 50.0,
                ..Default::default()
            },
        );
        match s.outcome {
            Err(PointTargetFailure::NoBlob { largest_area_mm2 }) => {
                assert!(
                    largest_area_mm2 > 0.2 && largest_area_mm2 < 50.0,
                    "{largest_area_mm2}"
                )
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn settings_change_the_result() {
        // An asymmetric echo (a bright top with a weaker tail below it): the centroid lies deeper than the peak,
        // and a lower threshold takes more of the tail.
        let mut img = background();
        add_spot(&mut img, 60.0, 40.0, 200.0);
        add_spot(&mut img, 60.0, 43.0, 90.0);
        let img = bytes(&img);
        let run = |config: PointTargetConfig| segment(&img, &config).outcome.unwrap();
        let peak = run(PointTargetConfig::default());
        let centroid = run(PointTargetConfig {
            estimator: PositionEstimator::Centroid,
            ..Default::default()
        });
        // Measured: 0.21 px apart; an estimator switch that changed nothing gives 0.
        assert!(
            centroid.px.y > peak.px.y + 0.1,
            "{} vs {}",
            centroid.px,
            peak.px
        );
        let low = run(PointTargetConfig {
            estimator: PositionEstimator::Centroid,
            threshold_fraction: 0.2,
            ..Default::default()
        });
        assert!(low.px.y > centroid.px.y && low.blob.pixels > centroid.blob.pixels);
        let wide = run(PointTargetConfig {
            psf_fwhm_mm: [1.2, 0.6],
            ..Default::default()
        });
        assert!(wide.blob.pixels > peak.blob.pixels);
        let floor = run(PointTargetConfig {
            position_floor_mm: [0.3, 0.3],
            ..Default::default()
        });
        assert!(floor.covariance_px[(0, 0)] > 8.9 && floor.covariance_px[(1, 1)] > 8.9);
        let few = segment(
            &img,
            &PointTargetConfig {
                max_candidates: 0,
                ..Default::default()
            },
        );
        assert!(few.candidates.is_empty() && few.outcome.is_ok());
    }

    #[test]
    fn bad_input_is_an_error() {
        let img = vec![0u8; W * H];
        assert!(
            segment_point_target(&img, W, H + 1, SPACING, &PointTargetConfig::default()).is_err()
        );
        assert!(
            segment_point_target(&img, W, H, [0.1, 0.0], &PointTargetConfig::default()).is_err()
        );
        for config in [
            PointTargetConfig {
                threshold_fraction: 1.0,
                ..Default::default()
            },
            PointTargetConfig {
                psf_fwhm_mm: [f64::NAN, 0.3],
                ..Default::default()
            },
            PointTargetConfig {
                max_runner_up_ratio: 0.0,
                ..Default::default()
            },
            PointTargetConfig {
                front_surface_radius_mm: Some(-1.0),
                ..Default::default()
            },
            PointTargetConfig {
                position_floor_mm: [0.0, -0.1],
                ..Default::default()
            },
        ] {
            let e = segment_point_target(&img, W, H, SPACING, &config).unwrap_err();
            assert!(e.to_string().starts_with("point target: "), "{e}");
        }
    }
}
