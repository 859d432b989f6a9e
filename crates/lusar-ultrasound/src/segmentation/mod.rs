//! Wire-echo segmentation of N-wire phantom frames: dot candidates, candidate lines, and the labelling of each N
//! pattern's three echoes, driven by PLUS's `Segmentation` parameters.
//!
//! The method is PLUS's fiducial segmentation (`PlusFidSegmentation`, `PlusFidLineFinder`, `PlusFidLabeling` in
//! PlusLib `src/PlusCalibration/PatternLocAlgo/`), re-implemented from its description and behaviour:
//!
//! 1. [`morphology`](self): four bar top-hats (0°, 45°, 90°, 135°) remove elongated structures, a disc opening
//!    removes specks, all within the clip rectangle.
//! 2. [`dots`](self): threshold relative to the frame's intensity range (`ThresholdImagePercent`), 8-connected
//!    components, intensity-weighted centroids; the brightest `NumberOfMaximumFiducialPointCandidates` kept.
//! 3. [`lines`](self): three candidates on a line, spaced as a pattern's echoes.
//! 4. [`labelling`](self): as many lines as patterns, parallel and spaced as the phantom's N planes; patterns top
//!    to bottom, wires right to left.
//!
//! Use [`Segmenter`] for sequences (it keeps its buffers between frames) or [`segment_frame`] for one frame;
//! [`diagnostic`] draws the result over the frame.
//!
//! # Conventions
//! - **Pixels:** x = column, y = row, from the top-left pixel as stored; (0, 0) is the centre of that pixel. PLUS's
//!   baselines use the same convention: its centroids are pixel-index averages, and lusar's centroids match
//!   PLUS's segmented points with no 0.5 offset (median difference about 10⁻³ px on the fCal and VLCUS
//!   baselines, see `tests/segmentation_*.rs`).
//! - **Images:** 8-bit grey, row-major, `width * height` bytes, in PLUS's MF orientation (the orientation PLUS's
//!   pattern recognition requires; `MFA` sequence files are stored that way).
//! - **Millimetres to pixels:** `floor(mm / ApproximateSpacingMmPerPixel + 0.5)`, as PLUS.
//! - **Order of results:** patterns in the phantom definition's order, each pattern's wires 1, 2, 3 (PLUS's
//!   `SegmentationPoints` order).
//!
//! # Where this differs from PLUS (none of it changes a result on PLUS's test data)
//! - A line's start point is its end with the larger x, compared exactly (PLUS truncates to integers first).
//! - Angle ranges are tested for both orientations of a line alike; PLUS's rule differs only for ranges that do
//!   not contain 0°.
//! - The lines of one pattern set must not share a candidate; the angle between two lines is clamped before
//!   `acos` (PLUS can take `acos` of 1 + ε, whose NaN passes every test).
//! - PLUS's cap of 16384 pixels per component is not applied (a component that large cannot survive the bar
//!   top-hats); the region also keeps the disc radius from the frame's edge when the disc is larger than the bar.
//! - Equal intensities keep their scan order (PLUS's sort is not stable).

pub mod diagnosis;
pub mod diagnostic;
pub(crate) mod dots;
pub mod labelling;
pub(crate) mod lines;
pub(crate) mod morphology;
pub mod params;
pub mod result;
pub mod tuning;

pub use diagnostic::{render_diagnostic, write_diagnostic_png};
pub use params::{PatternModel, PhantomModel, PixelRect, PixelSettings, SegmentationConfig};
pub use result::{
    CandidateLine, DotCandidate, FrameSegmentation, LabelledPattern, SegmentationFailure,
};

use crate::config::{PhantomDefinition, SegmentationParameters};
use crate::error::{Result, UltrasoundError};

use dots::DotFinder;
use lines::LineFinder;
use morphology::Morphology;

/// Checks that `image` holds `width * height` pixels and that neither is 0.
pub(crate) fn check_image(image: &[u8], width: usize, height: usize) -> Result<()> {
    let fail = |message: String| UltrasoundError::ImageBuffer {
        width,
        height,
        message,
    };
    if width == 0 || height == 0 {
        return Err(fail("zero size".to_string()));
    }
    let expected = width
        .checked_mul(height)
        .ok_or_else(|| fail("width * height overflows".to_string()))?;
    if image.len() != expected {
        return Err(fail(format!(
            "the buffer has {} bytes, expected {expected} (one byte per pixel)",
            image.len()
        )));
    }
    Ok(())
}

/// Buffers for one frame size.
#[derive(Debug, Clone)]
struct FrameBuffers {
    width: usize,
    height: usize,
    region: PixelRect,
    morphology: Morphology,
    working: Vec<u8>,
    processed: Vec<u8>,
}

/// A wire-echo segmenter for one phantom and one set of parameters, with buffers kept between frames of the same
/// size (a new size reallocates them).
#[derive(Debug, Clone)]
pub struct Segmenter {
    config: SegmentationConfig,
    phantom: PhantomModel,
    px: PixelSettings,
    buffers: Option<FrameBuffers>,
    dots: DotFinder,
    lines: LineFinder,
}

impl Segmenter {
    /// A segmenter for a device set's `Segmentation` parameters and phantom: errors name a missing or invalid
    /// parameter ([`SegmentationConfig::from_parameters`]) or an unusable phantom ([`PhantomModel::new`]).
    pub fn new(parameters: &SegmentationParameters, phantom: &PhantomDefinition) -> Result<Self> {
        Self::with_config(SegmentationConfig::from_parameters(parameters)?, phantom)
    }

    /// A segmenter for explicit settings.
    pub fn with_config(config: SegmentationConfig, phantom: &PhantomDefinition) -> Result<Self> {
        config.validate()?;
        let phantom = PhantomModel::new(phantom)?;
        let px = PixelSettings::new(&config, &phantom);
        Ok(Self {
            config,
            phantom,
            px,
            buffers: None,
            dots: DotFinder::default(),
            lines: LineFinder::default(),
        })
    }

    /// The settings in use.
    pub fn config(&self) -> &SegmentationConfig {
        &self.config
    }

    /// The phantom as the search uses it.
    pub fn phantom_model(&self) -> &PhantomModel {
        &self.phantom
    }

    /// The settings in pixels.
    pub fn pixel_settings(&self) -> &PixelSettings {
        &self.px
    }

    /// Segments one frame (8-bit, row-major, `width * height` bytes). An error only for a buffer that does not
    /// match its size; a frame without the pattern is an `Ok` result whose `outcome` says why.
    pub fn segment(
        &mut self,
        image: &[u8],
        width: usize,
        height: usize,
    ) -> Result<FrameSegmentation> {
        check_image(image, width, height)?;
        let reuse = matches!(&self.buffers, Some(b) if b.width == width && b.height == height);
        if !reuse {
            let region = self.px.region(&self.config, width, height);
            self.buffers = Some(FrameBuffers {
                width,
                height,
                region,
                morphology: Morphology::new(
                    width,
                    height,
                    region,
                    self.px.bar_half,
                    self.px.disc_radius,
                ),
                working: vec![0; width * height],
                processed: vec![0; width * height],
            });
        }
        let Some(b) = self.buffers.as_mut() else {
            // Unreachable: the buffers were just set.
            return Err(UltrasoundError::ImageBuffer {
                width,
                height,
                message: "internal: no buffers".to_string(),
            });
        };
        let region = b.region;
        let mut result = FrameSegmentation {
            region,
            threshold: 0,
            candidates_found: 0,
            candidates: Vec::new(),
            lines: Vec::new(),
            outcome: Err(SegmentationFailure::EmptyRegion),
        };
        if region.is_empty() {
            return Ok(result);
        }
        b.working.copy_from_slice(image);
        b.morphology.run(&mut b.working, &mut b.processed);
        let threshold =
            dots::threshold_value(&b.processed, width, region, self.config.threshold_percent);
        dots::apply_threshold(&mut b.processed, width, region, threshold);
        result.threshold = threshold;
        self.dots.find(
            &mut b.processed,
            image,
            width,
            region,
            self.config.use_original_intensity,
            &mut result.candidates,
        );
        result.candidates_found = dots::rank(&mut result.candidates, self.config.max_candidates);
        if result.candidates.is_empty() {
            result.outcome = Err(SegmentationFailure::NoCandidates);
            return Ok(result);
        }
        self.lines
            .find(&result.candidates, &self.px, &mut result.lines);
        result.outcome = labelling::label(
            &result.candidates,
            &result.lines,
            self.phantom.patterns.len(),
            &self.px,
        );
        Ok(result)
    }
}

impl Segmenter {
    /// The line search and the labelling of `candidates` (a frame's dots, as [`Self::segment`] found them) under
    /// other pixel settings `px`: what a different spacing or tolerance would have made of the same dots, without
    /// running the morphology again. `lines` receives the candidate lines.
    pub(crate) fn relabel(
        &mut self,
        candidates: &[DotCandidate],
        px: &PixelSettings,
        lines: &mut Vec<CandidateLine>,
    ) -> std::result::Result<Vec<LabelledPattern>, SegmentationFailure> {
        if candidates.is_empty() {
            lines.clear();
            return Err(SegmentationFailure::NoCandidates);
        }
        self.lines.find(candidates, px, lines);
        labelling::label(candidates, lines, self.phantom.patterns.len(), px)
    }
}

/// Segments one frame with a device set's parameters and phantom (builds a [`Segmenter`]; use one directly for
/// sequences).
pub fn segment_frame(
    image: &[u8],
    width: usize,
    height: usize,
    parameters: &SegmentationParameters,
    phantom: &PhantomDefinition,
) -> Result<FrameSegmentation> {
    check_image(image, width, height)?;
    Segmenter::new(parameters, phantom)?.segment(image, width, height)
}
