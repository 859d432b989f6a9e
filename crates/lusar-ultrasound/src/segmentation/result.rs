//! What the segmentation of one frame gives: candidates, lines, and the labelled wire echoes or why there are none.

use std::fmt;

use super::params::PixelRect;

/// A dot candidate: one connected blob left by the morphology and the threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DotCandidate {
    /// Intensity-weighted centroid (x = column, y = row; (0, 0) is the centre of the top-left pixel).
    pub position_px: [f64; 2],
    /// PLUS's score: the sum of the blob's processed pixel values / 255 (or of the original image's, see
    /// [`super::SegmentationConfig::use_original_intensity`]).
    pub intensity: f64,
    /// Number of pixels in the blob.
    pub area_px: usize,
    /// The blob's minor semi-axis (pixels): that of the uniform ellipse with the blob's second moments, at least
    /// half a pixel. The echo size the tuning compares the morphology's disc with.
    pub minor_semi_axis_px: f64,
}

/// Three candidates on one line, spaced as an N pattern's echoes can be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CandidateLine {
    /// The candidates (indices into [`FrameSegmentation::candidates`]), ascending.
    pub candidates: [usize; 3],
    /// The end point with the larger x (PLUS's start point: the marked side of the probe in MF orientation).
    pub start: usize,
    /// The other end point.
    pub end: usize,
    /// Unit direction of the total-least-squares line through the three centroids, with x >= 0.
    pub direction: [f64; 2],
    /// Sum of the candidates' intensities.
    pub intensity: f64,
}

/// One N pattern found in the frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelledPattern {
    /// Index of the pattern in the phantom definition.
    pub pattern: usize,
    /// Index of its line in [`FrameSegmentation::lines`].
    pub line: usize,
    /// The candidates of wires 1, 2 and 3 (indices into [`FrameSegmentation::candidates`]).
    pub candidates: [usize; 3],
    /// The echoes of wires 1, 2 and 3 (pixels).
    pub points_px: [[f64; 2]; 3],
}

/// Why a frame has no labelled pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentationFailure {
    /// The clip rectangle, once the morphology's margins are taken off, holds no pixel.
    EmptyRegion,
    /// No blob survived the morphology and the threshold.
    NoCandidates,
    /// No three candidates lie on a line with the spacing of an N pattern's echoes.
    NoLines {
        /// Candidates searched.
        candidates: usize,
    },
    /// Fewer lines than the phantom has patterns.
    TooFewLines {
        /// Lines found.
        lines: usize,
        /// Patterns in the phantom.
        needed: usize,
    },
    /// No set of lines is parallel and spaced as the phantom's N planes, within the tolerances.
    NoMatchingLines {
        /// Lines searched.
        lines: usize,
    },
    /// The line combinations searched exceeded [`super::labelling::MAX_PAIR_CHECKS`] before a match.
    SearchLimit {
        /// Lines searched.
        lines: usize,
    },
}

impl fmt::Display for SegmentationFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::EmptyRegion => write!(f, "the clip rectangle holds no pixel inside the margins"),
            Self::NoCandidates => write!(f, "no dot candidate"),
            Self::NoLines { candidates } => write!(
                f,
                "no three of the {candidates} candidates lie on a line with an N pattern's spacing"
            ),
            Self::TooFewLines { lines, needed } => {
                write!(
                    f,
                    "{lines} candidate lines, the phantom has {needed} patterns"
                )
            }
            Self::NoMatchingLines { lines } => write!(
                f,
                "no set of the {lines} candidate lines is parallel and spaced as the phantom's N planes"
            ),
            Self::SearchLimit { lines } => {
                write!(f, "search limit reached among {lines} candidate lines")
            }
        }
    }
}

/// The segmentation of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSegmentation {
    /// The region searched (the clip rectangle less the morphology's margins).
    pub region: PixelRect,
    /// The threshold applied after the morphology (0-255).
    pub threshold: u8,
    /// Candidates found before keeping the brightest [`super::SegmentationConfig::max_candidates`].
    pub candidates_found: usize,
    /// The candidates kept, brightest first.
    pub candidates: Vec<DotCandidate>,
    /// The three-candidate lines, brightest first.
    pub lines: Vec<CandidateLine>,
    /// The patterns in the phantom definition's order, or why they were not found.
    pub outcome: Result<Vec<LabelledPattern>, SegmentationFailure>,
}

impl FrameSegmentation {
    /// Every pattern was found.
    pub fn is_success(&self) -> bool {
        self.outcome.is_ok()
    }

    /// The labelled patterns (empty on failure).
    pub fn patterns(&self) -> &[LabelledPattern] {
        match &self.outcome {
            Ok(p) => p,
            Err(_) => &[],
        }
    }

    /// The failure, if any.
    pub fn failure(&self) -> Option<SegmentationFailure> {
        self.outcome.as_ref().err().copied()
    }

    /// The wire echoes pattern after pattern, wire 1 to 3 (PLUS's `SegmentationPoints` order: the phantom
    /// definition's wire order); empty on failure.
    pub fn wire_points_px(&self) -> Vec<[f64; 2]> {
        self.patterns().iter().flat_map(|p| p.points_px).collect()
    }

    /// More candidates were found than kept.
    pub fn candidates_truncated(&self) -> bool {
        self.candidates_found > self.candidates.len()
    }
}
