//! Self-tuning of the segmentation parameters: the phantom's known geometry tells, from a sample of the
//! recording's own frames, what the pixel spacing, the morphology sizes and the pattern tolerances should be. The
//! device set's values are the starting hints; a hint the data do not reject is kept exactly.
//!
//! # Why the data can tell
//! The labelling accepts a frame only when three lines of echoes are as long as the phantom's N patterns are wide
//! and lie as far apart as its N planes, all converted to pixels with `ApproximateSpacingMmPerPixel`. A wrong
//! spacing scales every expected length, and beyond the tolerances (4 mm on a 25-30 mm N: about 15 %) no frame
//! passes: the fCal 1.2 recording labels no frame at 0.06 or 0.10 mm/pixel for its true 0.078. Scanning the
//! spacing over the sample and counting the labelled frames gives a plateau of spacings at which the echoes fit
//! the phantom; its geometric centre estimates the spacing from the echoes alone, without the tracking. The
//! calibration that follows estimates it exactly (`sx`, `sy`), which the report gives as the value to write back.
//!
//! # The procedure ([`tune_segmentation`])
//! 1. **Sample:** [`TUNING_SAMPLE_FRAMES`] frames evenly spread over the recording.
//! 2. **Spacing:** with the device set's morphology, the spacing is scanned over the powers of
//!    [`SPACING_SCAN_STEP`] between [`SPACING_SCAN_RANGE`]`.0` and `.1` times the hint (the same grid whatever the
//!    hint), re-running only the line search and the labelling on the frames' dots. The plateau is the longest run
//!    of spacings labelling at least [`PLATEAU_FRACTION`] of the best count. The hint is kept when it labels that
//!    many itself; otherwise the plateau's geometric centre replaces it and the dots are recomputed (their pixel
//!    sizes follow the spacing), twice at most.
//! 3. **Morphology:** the echoes of [`ECHO_SAMPLE_FRAMES`] sample frames are measured with the smallest disc
//!    ([`ECHO_PROBE_DISC_PX`]): the median minor semi-axis `a` of the labelled echoes. The disc becomes `round(`[`DISC_FRACTION`]` a)` pixels; the bar is
//!    kept unless shorter than [`BAR_MIN_FRACTION`]` a`, then `round(`[`BAR_FRACTION`]` a)`. When that differs from
//!    the current pixel sizes the spacing is fitted again with the new sizes held in pixels, and the result
//!    replaces the current one unless it labels [`min_gain`] fewer sample frames. A morphology equal in pixels to
//!    the device set's keeps its millimetres exactly. When no echo is labelled at all, the variants of
//!    [`MORPHOLOGY_VARIANTS`] are tried instead, each with its own spacing fit. (A disc larger than the echoes
//!    erases them: the fCal recording keeps 4 of 188 frames with the disc doubled to 0.54 mm.)
//! 4. **Tolerances:** while sample frames are still not labelled, the angle, line-distance, line-shift and
//!    collinearity tolerances are relaxed by [`RELAX_FACTOR`]; when that labels [`min_gain`] more frames, each
//!    tolerance becomes the largest value the accepted frames need, times [`TOLERANCE_MARGIN`] (never below the
//!    hint, never above the relaxed value). When a tolerance so set reaches the relaxed value (the frames may need
//!    more than it allows), the relaxation is doubled again, [`MAX_RELAX_ROUNDS`] times at most.
//!
//! The result says which values changed and why ([`TunedValue`]), so that a user can write them back into the
//! PLUS config.

use super::labelling::{pair_angle, pair_distance, pair_shift};
use super::params::PixelSettings;
use super::result::{CandidateLine, DotCandidate, LabelledPattern};
use super::{SegmentationConfig, Segmenter};
use crate::config::PhantomDefinition;
use crate::error::Result;

/// Frames sampled from the recording for tuning. Enough that one odd frame cannot decide (each frame is 6 % of
/// the count), few enough that tuning costs a few percent of a calibration (16 segmentations per morphology tried,
/// against one per frame of both sequences, and again for the handedness check).
pub const TUNING_SAMPLE_FRAMES: usize = 16;

/// The spacing scan's range, as factors of the hint: a hint 2.5 times off either way is still found (the issue's
/// worst case is 0.05 and 0.12 for a true 0.078: factors 0.64 and 1.54).
pub const SPACING_SCAN_RANGE: (f64, f64) = (0.4, 2.5);

/// Ratio between neighbouring spacings of the scan: 3 %, a fifth of the line-length tolerance's relative width, so
/// that the plateau's edges are resolved to a few percent.
pub const SPACING_SCAN_STEP: f64 = 1.03;

/// Share of the best labelled count that a spacing must reach to be on the plateau (and that the current spacing
/// must reach to be kept): one frame in ten of slack, so that a spacing at the plateau's edge that loses a single
/// marginal frame is not called wrong.
pub const PLATEAU_FRACTION: f64 = 0.9;

/// Factor by which the tolerances are relaxed to see whether they, rather than the spacing or the morphology, are
/// what rejects frames.
pub const RELAX_FACTOR: f64 = 2.0;

/// Margin on the largest tolerance value the accepted sample frames need: a tuned tolerance is that value times
/// 1.5. The sample's 16 frames rarely hold the recording's most extreme frame: on fCal 1.2 with a 0.5° angle
/// tolerance the sample needs 0.92°, the whole calibration recording 1.10° and its validation recording 1.24°
/// (1.35 times the sample's); with 1.25 five validation frames were still rejected.
pub const TOLERANCE_MARGIN: f64 = 1.5;

/// The morphology variants tried after the hint: (disc radius factor, bar half-length factor).
pub const MORPHOLOGY_VARIANTS: [(f64, f64); 5] =
    [(0.5, 1.0), (0.25, 1.0), (1.0, 0.5), (1.0, 2.0), (0.5, 2.0)];

/// The disc radius (pixels) with which the echoes are measured: an opening by it removes single-pixel specks only,
/// so it leaves every echo its full size.
pub const ECHO_PROBE_DISC_PX: f64 = 1.0;

/// Sample frames on which the echoes are measured (evenly among the sample's): 8 frames of 9 echoes, 72 sizes for
/// a median, at half the cost of the whole sample.
pub const ECHO_SAMPLE_FRAMES: usize = 8;

/// The disc radius as a fraction of the echoes' median minor semi-axis. An opening keeps a blob that contains the
/// disc, so half the echo's semi-axis keeps every echo with room to spare and removes specks less than half an
/// echo across. PLUS's own fCal 1.2 setting is this fraction of its echoes (0.27 mm = 3.46 pixels against a
/// 6.6-pixel semi-axis: 0.52). The calibration is sensitive to it: on that recording a disc of 2 or 4 pixels
/// instead of 3 moves `ImageToProbe` by 0.3 mm and 0.5° (its own standard deviation), so the disc is always taken
/// from the echoes, never left to the device set's millimetres and spacing.
pub const DISC_FRACTION: f64 = 0.5;

/// A bar shorter than this many echo semi-axes (half-length against the minor semi-axis) cuts into the laterally
/// elongated echoes (the bar top-hat removes what is longer than the bar); it is then set to [`BAR_FRACTION`]
/// semi-axes. Longer bars are kept: their effect saturates (on fCal 1.2, doubling PLUS's 2 mm bar moves
/// `ImageToProbe` by 0.001 mm, halving it by 0.33 mm).
pub const BAR_MIN_FRACTION: f64 = 3.0;

/// The bar half-length set when the device set's is too short, in echo semi-axes: PLUS's fCal 1.2 setting (26
/// pixels against 6.6: 3.9).
pub const BAR_FRACTION: f64 = 4.0;

/// Relaxation rounds at most: the tolerances go up to `RELAX_FACTOR^3` = 8 times the hint's, enough for a
/// tolerance set an order of magnitude too tight.
pub const MAX_RELAX_ROUNDS: usize = 3;

/// Largest angle tolerance the relaxation goes to (degrees): beyond 45° "parallel" means nothing.
const MAX_RELAXED_ANGLE_DEG: f64 = 45.0;

/// Largest line-pair distance error the relaxation goes to (percent): the validation range is [0, 100).
const MAX_RELAXED_DISTANCE_PERCENT: f64 = 50.0;

/// How many more sample frames (out of `sample`) a change must label to replace a hint: two frames, or a tenth of
/// the sample when that is more. Below that, the difference is noise and the hint stays.
pub fn min_gain(sample: usize) -> usize {
    (sample / 10).max(2)
}

/// One value the tuning changed.
#[derive(Debug, Clone, PartialEq)]
pub struct TunedValue {
    /// PLUS's attribute name (`ApproximateSpacingMmPerPixel`, ...).
    pub parameter: &'static str,
    /// The device set's value.
    pub hint: f64,
    /// The value used.
    pub tuned: f64,
    /// Why, with the figures.
    pub reason: String,
}

/// What [`tune_segmentation`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentationTuning {
    /// The device set's settings.
    pub hint: SegmentationConfig,
    /// The settings to use.
    pub tuned: SegmentationConfig,
    /// The values that changed, in the order they were tuned.
    pub changes: Vec<TunedValue>,
    /// Indices (into the frames given) of the sample.
    pub sample: Vec<usize>,
    /// Sample frames labelled with the hint's settings.
    pub labelled_with_hint: usize,
    /// Sample frames labelled with the tuned settings.
    pub labelled_tuned: usize,
    /// The plateau of spacings (mm/pixel) at which the sample's echoes fit the phantom with the tuned morphology;
    /// `None` when no spacing labelled any sample frame, or when no scan was needed (the spacing labelled every
    /// sample frame).
    pub spacing_plateau_mm: Option<[f64; 2]>,
    /// Median minor semi-axis (pixels) of the sample's labelled echoes, measured with the smallest disc
    /// ([`ECHO_PROBE_DISC_PX`]); `None` when no echo was labelled.
    pub echo_semi_axis_px: Option<f64>,
}

impl SegmentationTuning {
    /// `true` when some value differs from the hint.
    pub fn changed(&self) -> bool {
        !self.changes.is_empty()
    }
}

/// The sample frames and one segmenter per morphology.
struct Sample<'a> {
    frames: Vec<&'a [u8]>,
    width: usize,
    height: usize,
    phantom: &'a PhantomDefinition,
}

/// A morphology's dots on every sample frame.
struct Dots {
    segmenter: Segmenter,
    per_frame: Vec<Vec<DotCandidate>>,
}

impl Sample<'_> {
    fn dots(&self, config: &SegmentationConfig) -> Result<Dots> {
        let mut segmenter = Segmenter::with_config(config.clone(), self.phantom)?;
        let mut per_frame = Vec::with_capacity(self.frames.len());
        for image in &self.frames {
            per_frame.push(
                segmenter
                    .segment(image, self.width, self.height)?
                    .candidates,
            );
        }
        Ok(Dots {
            segmenter,
            per_frame,
        })
    }
}

impl Dots {
    /// Per sample frame, the labelled patterns and the lines under `config`'s line and labelling settings.
    fn label(
        &mut self,
        config: &SegmentationConfig,
    ) -> Vec<Option<(Vec<LabelledPattern>, Vec<CandidateLine>)>> {
        let px = PixelSettings::new(config, self.segmenter.phantom_model());
        let mut out = Vec::with_capacity(self.per_frame.len());
        for dots in &self.per_frame {
            let mut lines = Vec::new();
            out.push(
                self.segmenter
                    .relabel(dots, &px, &mut lines)
                    .ok()
                    .map(|p| (p, lines)),
            );
        }
        out
    }

    fn count(&mut self, config: &SegmentationConfig) -> usize {
        self.label(config).iter().filter(|l| l.is_some()).count()
    }

    /// Labelled counts over the spacing scan.
    fn scan(&mut self, config: &SegmentationConfig) -> Vec<(f64, usize)> {
        let mut out = Vec::new();
        let mut c = config.clone();
        // Powers of the step (in mm/pixel): the same grid whatever the hint, so that hints that share the plateau
        // find the same centre.
        let step = SPACING_SCAN_STEP.ln();
        let lo = ((config.spacing_mm_per_px * SPACING_SCAN_RANGE.0).ln() / step).ceil() as i32;
        let hi = ((config.spacing_mm_per_px * SPACING_SCAN_RANGE.1).ln() / step).floor() as i32;
        for k in lo..=hi {
            let s = (f64::from(k) * step).exp();
            c.spacing_mm_per_px = s;
            out.push((s, self.count(&c)));
        }
        out
    }
}

/// The plateau of a scan: the longest run of spacings labelling at least [`PLATEAU_FRACTION`] of the best count,
/// with that count's threshold. `None` when nothing was labelled.
fn plateau(scan: &[(f64, usize)]) -> Option<([f64; 2], usize)> {
    let best = scan.iter().map(|s| s.1).max()?;
    if best == 0 {
        return None;
    }
    let needed = (best as f64 * PLATEAU_FRACTION).ceil() as usize;
    let mut longest: Option<(usize, usize)> = None;
    let mut start = None;
    for (i, &(_, n)) in scan.iter().enumerate() {
        match (n >= needed, start) {
            (true, None) => start = Some(i),
            (false, Some(a)) => {
                if longest.is_none_or(|(x, y)| i - a > y - x) {
                    longest = Some((a, i));
                }
                start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start
        && longest.is_none_or(|(x, y)| scan.len() - a > y - x)
    {
        longest = Some((a, scan.len()));
    }
    let (a, b) = longest?;
    Some(([scan[a].0, scan[b - 1].0], needed))
}

/// The best morphology and spacing found from `config`: (config, dots, labelled count, plateau).
type Fit = (SegmentationConfig, Dots, usize, Option<[f64; 2]>);

/// Scans the spacing for `config`'s morphology, moves to the plateau's centre when the current spacing is off it
/// and recomputes the dots, twice at most; `dots` are `config`'s when already computed. No scan is made when
/// `config` labels every sample frame. With `keep_px` the morphology keeps its pixel sizes (its millimetres
/// scale with the spacing); without, its millimetres stay and its pixel sizes follow the spacing.
fn fit_spacing(
    sample: &Sample<'_>,
    mut config: SegmentationConfig,
    keep_px: bool,
    dots: Option<Dots>,
) -> Result<Fit> {
    let mut dots = match dots {
        Some(d) => d,
        None => sample.dots(&config)?,
    };
    let mut plateau_mm = None;
    for _ in 0..2 {
        // A spacing that labels every sample frame is on the plateau whatever the scan would show.
        if dots.count(&config) == dots.per_frame.len() {
            break;
        }
        let scan = dots.scan(&config);
        let Some((range, needed)) = plateau(&scan) else {
            break;
        };
        plateau_mm = Some(range);
        if dots.count(&config) >= needed {
            break;
        }
        let spacing = (range[0] * range[1]).sqrt();
        if keep_px {
            let k = spacing / config.spacing_mm_per_px;
            config.disc_radius_mm *= k;
            config.bar_size_mm *= k;
        }
        config.spacing_mm_per_px = spacing;
        dots = sample.dots(&config)?;
    }
    let labelled = dots.count(&config);
    Ok((config, dots, labelled, plateau_mm))
}

/// The largest value each tolerance needs on the frames `labels` accepted: (angle between lines °, line-pair
/// distance error %, line shift mm, distance of the middle echo from its line mm).
fn needed_tolerances(
    labels: &[Option<(Vec<LabelledPattern>, Vec<CandidateLine>)>],
    dots: &Dots,
    config: &SegmentationConfig,
) -> [f64; 4] {
    let model = dots.segmenter.phantom_model();
    let s = config.spacing_mm_per_px;
    let mut need = [0.0f64; 4];
    for (frame, label) in labels.iter().enumerate() {
        let Some((patterns, lines)) = label else {
            continue;
        };
        let pos = |i: usize| dots.per_frame[frame][i].position_px;
        let chosen: Vec<&CandidateLine> =
            patterns.iter().filter_map(|p| lines.get(p.line)).collect();
        for l in &chosen {
            let (a, b) = (pos(l.start), pos(l.end));
            for &c in &l.candidates {
                need[3] = need[3].max(super::lines::distance_to_line(pos(c), a, b) * s);
            }
        }
        for i in 0..chosen.len() {
            for j in 0..i {
                let frame_dots = &dots.per_frame[frame];
                let (later, earlier) = (chosen[i], chosen[j]);
                need[0] = need[0].max(pair_angle(earlier, later).to_degrees());
                let d = pair_distance(frame_dots, earlier, later) * s;
                need[1] = need[1].max(model.plane_distance_error_percent(d));
                need[2] = need[2].max(pair_shift(frame_dots, earlier, later).abs() * s);
            }
        }
    }
    need
}

/// The median minor semi-axis of the echoes `config` labels in [`ECHO_SAMPLE_FRAMES`] of the sample's frames when
/// its disc is the smallest,
/// [`ECHO_PROBE_DISC_PX`] (the other settings as `config`).
fn echo_semi_axis(sample: &Sample<'_>, config: &SegmentationConfig) -> Result<Option<f64>> {
    let mut probe = config.clone();
    probe.disc_radius_mm = ECHO_PROBE_DISC_PX * config.spacing_mm_per_px;
    let step = sample.frames.len().div_ceil(ECHO_SAMPLE_FRAMES).max(1);
    let every_other = Sample {
        frames: sample.frames.iter().step_by(step).copied().collect(),
        width: sample.width,
        height: sample.height,
        phantom: sample.phantom,
    };
    let mut dots = every_other.dots(&probe)?;
    let labels = dots.label(&probe);
    let axes: Vec<f64> = labels
        .iter()
        .enumerate()
        .filter_map(|(f, l)| l.as_ref().map(|(p, _)| (f, p)))
        .flat_map(|(f, patterns)| {
            let per_frame = &dots.per_frame[f];
            patterns
                .iter()
                .flat_map(move |p| p.candidates.map(|c| per_frame[c].minor_semi_axis_px))
        })
        .collect();
    Ok(median(axes))
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// A tolerance change proposed by [`relax_tolerances`]: (parameter, current, tuned, needed).
type Proposal = (&'static str, f64, f64, f64);

/// Relaxes `config`'s pattern tolerances by `factor` (within their limits) and, when that labels at least `needed`
/// sample frames, sets each tolerance to what the accepted frames need times [`TOLERANCE_MARGIN`] (between the
/// current and the relaxed value). Returns the tuned config, the changes, its labelled count and whether some
/// tuned value reached the relaxed value (the frames may need more); `None` when relaxing does not gain enough.
fn relax_tolerances(
    dots: &mut Dots,
    config: &SegmentationConfig,
    factor: f64,
    needed: usize,
) -> Option<(SegmentationConfig, Vec<Proposal>, usize, bool)> {
    let mut relaxed = config.clone();
    relaxed.angle_tolerance_deg = (config.angle_tolerance_deg * factor).min(MAX_RELAXED_ANGLE_DEG);
    relaxed.line_pair_distance_error_percent =
        (config.line_pair_distance_error_percent * factor).min(MAX_RELAXED_DISTANCE_PERCENT);
    relaxed.max_line_shift_mm = config.max_line_shift_mm * factor;
    relaxed.collinear_max_distance_mm = config.collinear_max_distance_mm * factor;
    let labels = dots.label(&relaxed);
    if labels.iter().filter(|l| l.is_some()).count() < needed {
        return None;
    }
    let need = needed_tolerances(&labels, dots, &relaxed);
    let mut tuned = config.clone();
    let fields: [(&'static str, f64, f64, &mut f64); 4] = [
        (
            "AngleToleranceDegrees",
            config.angle_tolerance_deg,
            relaxed.angle_tolerance_deg,
            &mut tuned.angle_tolerance_deg,
        ),
        (
            "MaxLinePairDistanceErrorPercent",
            config.line_pair_distance_error_percent,
            relaxed.line_pair_distance_error_percent,
            &mut tuned.line_pair_distance_error_percent,
        ),
        (
            "MaxLineShiftMm",
            config.max_line_shift_mm,
            relaxed.max_line_shift_mm,
            &mut tuned.max_line_shift_mm,
        ),
        (
            "CollinearPointsMaxDistanceFromLineMm",
            config.collinear_max_distance_mm,
            relaxed.collinear_max_distance_mm,
            &mut tuned.collinear_max_distance_mm,
        ),
    ];
    let mut proposed = Vec::new();
    let mut saturated = false;
    for ((parameter, current, most, slot), n) in fields.into_iter().zip(need) {
        if n >= current {
            let wanted = n * TOLERANCE_MARGIN;
            saturated |= wanted > most;
            let value = wanted.clamp(current, most);
            *slot = value;
            proposed.push((parameter, current, value, n));
        }
    }
    let count = dots.count(&tuned);
    (count >= needed).then_some((tuned, proposed, count, saturated))
}

/// The labelled count of the device set's morphology at `at_spacing`, fitted once and kept in `base`.
fn base_count(
    sample: &Sample<'_>,
    at_spacing: &SegmentationConfig,
    base: &mut Option<Fit>,
) -> Result<usize> {
    if base.is_none() {
        *base = Some(fit_spacing(sample, at_spacing.clone(), false, None)?);
    }
    Ok(base.as_ref().map_or(0, |b| b.2))
}

/// The device set's morphology at `at_spacing`: the fit kept in `base`, or made now.
fn take_base(
    sample: &Sample<'_>,
    at_spacing: &SegmentationConfig,
    base: Option<Fit>,
) -> Result<Fit> {
    match base {
        Some(b) => Ok(b),
        None => fit_spacing(sample, at_spacing.clone(), false, None),
    }
}

/// Tunes `hint` on `frames` (8-bit, `width x height`, MF orientation; the sample is taken from them). See the
/// module docs. Errors only for unusable settings or buffers (as [`Segmenter::segment`]).
pub fn tune_segmentation(
    frames: &[&[u8]],
    width: usize,
    height: usize,
    hint: &SegmentationConfig,
    phantom: &PhantomDefinition,
) -> Result<SegmentationTuning> {
    hint.validate()?;
    let n = frames.len();
    let take = n.min(TUNING_SAMPLE_FRAMES);
    let indices: Vec<usize> = (0..take).map(|k| (2 * k + 1) * n / (2 * take)).collect();
    let sample = Sample {
        frames: indices.iter().map(|&i| frames[i]).collect(),
        width,
        height,
        phantom,
    };
    let gain = min_gain(take);
    let mut changes = Vec::new();

    // Spacing from the device set's dots (no new segmentation), then the morphology from the echoes' size at that
    // spacing, then the spacing again with the morphology held in pixels. The device set's morphology at the new
    // spacing is segmented only when it is needed as the comparison.
    let mut hint_dots = sample.dots(hint)?;
    let labelled_with_hint = hint_dots.count(hint);
    let (spacing, first_plateau) = if labelled_with_hint == take {
        (hint.spacing_mm_per_px, None)
    } else {
        let scan = hint_dots.scan(hint);
        match plateau(&scan) {
            Some((range, needed)) if labelled_with_hint < needed => {
                ((range[0] * range[1]).sqrt(), Some(range))
            }
            Some((range, _)) => (hint.spacing_mm_per_px, Some(range)),
            None => (hint.spacing_mm_per_px, None),
        }
    };
    let mut at_spacing = hint.clone();
    at_spacing.spacing_mm_per_px = spacing;
    let mut base: Option<Fit> = (spacing == hint.spacing_mm_per_px)
        .then(|| (hint.clone(), hint_dots, labelled_with_hint, first_plateau));
    let mut morphology_reason = None;
    let echo = echo_semi_axis(&sample, &at_spacing)?;
    let chosen = match echo {
        Some(a) => {
            let disc_px = at_spacing.round_px(at_spacing.disc_radius_mm);
            let bar_px = at_spacing.round_px(at_spacing.bar_size_mm);
            let disc = (DISC_FRACTION * a).round().max(1.0);
            let bar = if bar_px < BAR_MIN_FRACTION * a {
                (BAR_FRACTION * a).round()
            } else {
                bar_px
            };
            if disc != disc_px || bar != bar_px {
                let mut c = at_spacing.clone();
                c.disc_radius_mm = disc * c.spacing_mm_per_px;
                c.bar_size_mm = bar * c.spacing_mm_per_px;
                let fit = fit_spacing(&sample, c, true, None)?;
                // Labelling every sample frame, nothing can beat it; otherwise compare with the device set's.
                let compared = if fit.2 == take {
                    None
                } else {
                    Some(base_count(&sample, &at_spacing, &mut base)?)
                };
                if compared.is_none_or(|n| fit.2 + gain > n) {
                    morphology_reason = Some(format!(
                        "the echoes' minor semi-axis is {a:.2} pixels (median over the sample): disc {disc} \
                         pixels (x {DISC_FRACTION}), bar {bar} pixels (at least x {BAR_MIN_FRACTION}); {} of \
                         {take} sample frames labelled{}",
                        fit.2,
                        compared.map_or_else(String::new, |n| format!(
                            ", {n} with the device set's {disc_px} and {bar_px} pixels"
                        ))
                    ));
                    fit
                } else {
                    take_base(&sample, &at_spacing, base)?
                }
            } else {
                take_base(&sample, &at_spacing, base)?
            }
        }
        None => {
            let mut best = take_base(&sample, &at_spacing, base)?;
            for (disc_factor, bar_factor) in MORPHOLOGY_VARIANTS {
                if best.2 == take {
                    break;
                }
                let mut c = hint.clone();
                c.disc_radius_mm *= disc_factor;
                c.bar_size_mm *= bar_factor;
                if c.validate().is_err() {
                    continue;
                }
                let fit = fit_spacing(&sample, c, false, None)?;
                if fit.2 >= best.2 + gain {
                    morphology_reason = Some(format!(
                        "no echo was labelled with the device set's morphology; this one labels {} of {take} \
                         sample frames",
                        fit.2
                    ));
                    best = fit;
                }
            }
            best
        }
    };
    let (mut config, mut dots, mut labelled, plateau_mm) = chosen;
    let plateau_mm = plateau_mm.or(first_plateau);
    // A morphology that is the device set's in pixels keeps the device set's millimetres.
    for (tuned, given) in [
        (&mut config.disc_radius_mm, hint.disc_radius_mm),
        (&mut config.bar_size_mm, hint.bar_size_mm),
    ] {
        let px = |mm: f64| (mm / config.spacing_mm_per_px + 0.5).floor();
        if px(*tuned) == px(given) {
            *tuned = given;
        }
    }
    if config.spacing_mm_per_px != hint.spacing_mm_per_px {
        let range = plateau_mm.unwrap_or([f64::NAN; 2]);
        changes.push(TunedValue {
            parameter: "ApproximateSpacingMmPerPixel",
            hint: hint.spacing_mm_per_px,
            tuned: config.spacing_mm_per_px,
            reason: format!(
                "the sample's echoes fit the phantom's N patterns at {:.4}-{:.4} mm/pixel (centre taken)",
                range[0], range[1]
            ),
        });
    }
    if let Some(reason) = morphology_reason {
        for (parameter, h, t) in [
            (
                "MorphologicalOpeningCircleRadiusMm",
                hint.disc_radius_mm,
                config.disc_radius_mm,
            ),
            (
                "MorphologicalOpeningBarSizeMm",
                hint.bar_size_mm,
                config.bar_size_mm,
            ),
        ] {
            if h != t {
                changes.push(TunedValue {
                    parameter,
                    hint: h,
                    tuned: t,
                    reason: reason.clone(),
                });
            }
        }
    }

    // Tolerances: relaxed by RELAX_FACTOR, then again while a tolerance the newly accepted frames need is at the
    // relaxed value itself (the frames may need more than it allows).
    if labelled < take {
        let mut factor = 1.0;
        for _ in 0..MAX_RELAX_ROUNDS {
            factor *= RELAX_FACTOR;
            let Some((tuned, proposed, tuned_count, saturated)) =
                relax_tolerances(&mut dots, &config, factor, labelled + gain)
            else {
                continue;
            };
            if !saturated || factor >= RELAX_FACTOR.powi(MAX_RELAX_ROUNDS as i32) {
                for (parameter, current, value, needed) in proposed {
                    changes.push(TunedValue {
                        parameter,
                        hint: current,
                        tuned: value,
                        reason: format!(
                            "the frames it rejects need {needed:.3} (x {TOLERANCE_MARGIN} margin); \
                             {tuned_count} of {take} sample frames labelled, {labelled} before"
                        ),
                    });
                }
                config = tuned;
                labelled = tuned_count;
                break;
            }
        }
    }

    Ok(SegmentationTuning {
        hint: hint.clone(),
        tuned: config,
        changes,
        sample: indices,
        labelled_with_hint,
        labelled_tuned: labelled,
        spacing_plateau_mm: plateau_mm,
        echo_semi_axis_px: echo,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plateau_is_the_longest_run() {
        let scan: Vec<(f64, usize)> = [0, 3, 9, 10, 10, 9, 2, 10, 0]
            .iter()
            .enumerate()
            .map(|(i, &n)| (i as f64, n))
            .collect();
        let (range, needed) = plateau(&scan).unwrap();
        assert_eq!(needed, 9);
        assert_eq!(range, [2.0, 5.0]);
        assert!(plateau(&[(1.0, 0), (2.0, 0)]).is_none());
        // a run reaching the end of the scan
        let tail: Vec<(f64, usize)> = [0, 5, 5, 5]
            .iter()
            .enumerate()
            .map(|(i, &n)| (i as f64, n))
            .collect();
        assert_eq!(plateau(&tail).unwrap().0, [1.0, 3.0]);
    }

    #[test]
    fn gain_needs_two_frames_or_a_tenth() {
        assert_eq!(min_gain(16), 2);
        assert_eq!(min_gain(40), 4);
    }
}
