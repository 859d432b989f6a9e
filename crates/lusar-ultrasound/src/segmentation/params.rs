//! Segmentation settings: PLUS's `Segmentation` parameters resolved to concrete values, the quantities the phantom
//! definition implies for the line search, and both converted to pixels.
//!
//! PLUS turns every millimetre parameter into pixels with `floor(mm / ApproximateSpacingMmPerPixel + 0.5)` (a
//! rounded integer; `PlusFidSegmentation::UpdateParameters`, `PlusFidLineFinder`, `PlusFidLabeling::FindPattern`);
//! [`PixelSettings`] does the same, so that the thresholds are PLUS's to the pixel. The one exception, as in PLUS,
//! is the collinearity distance, which stays fractional.

use nalgebra::Vector3;

use crate::config::{PhantomDefinition, SegmentationParameters};
use crate::error::{Result, UltrasoundError};

/// Tolerance (mm) on the distance between the echoes of wires 1 and 3 of a pattern (the length of its line in the
/// image). PLUS's `m_MaxLineLengthToleranceMm = 4` (`PlusFidPatternRecognition::ReadPhantomDefinition`); it absorbs
/// the lengthening of the line when the image plane is not perpendicular to the wires.
pub const LINE_LENGTH_TOLERANCE_MM: f64 = 4.0;

/// Tolerance (mm) on the distance from the wire-1 echo to the wire-2 echo. PLUS's value (15 mm, same source): the
/// diagonal's echo moves along the whole N as the image plane slides along the wires, so only a loose bound holds.
pub const MIDDLE_WIRE_DISTANCE_TOLERANCE_MM: f64 = 15.0;

/// Margin (pixels) inside the clip rectangle in which a dot's centroid must lie (PLUS's `MIN_WINDOW_DIST`): dots cut
/// by the rectangle's edge have biased centroids.
pub const DOT_EDGE_MARGIN_PX: f64 = 8.0;

/// Radius (pixels) around a dot's centroid over which the original image is summed when
/// [`SegmentationConfig::use_original_intensity`] is set (PLUS's `dotRadius2 = 3.0 * 3.0`).
pub const ORIGINAL_INTENSITY_RADIUS_PX: f64 = 3.0;

/// Largest half-length (pixels) of the morphological bar accepted. The fCal setting is 26 px; a bar of thousands of
/// pixels means a spacing typed in the wrong unit, and would make the clip margins swallow any real frame.
pub(crate) const MAX_BAR_HALF_LENGTH_PX: usize = 1024;

/// Largest radius (pixels) of the morphological disc accepted (the fCal and iCAL settings are 2-3 px). The disc
/// opening costs O(radius) per pixel; beyond this the parameters are wrong, not the image unusual.
pub(crate) const MAX_DISC_RADIUS_PX: usize = 64;

/// Largest number of dot candidates accepted: the labelling is combinatorial in the number of lines the
/// candidates make; PLUS's configurations use 20-50.
pub const MAX_CANDIDATES: usize = 1000;

/// Two N planes whose normals are within this angle (radians) are parallel; their distance is then defined.
const PARALLEL_PLANES_RAD: f64 = 1e-6;

/// PLUS's segmentation parameters with every value present.
///
/// [`Default`] gives PLUS's built-in defaults (`PlusFidSegmentation::DEFAULT_*`), which PLUS writes into a device
/// set that has no `Segmentation` element; they are the fCal 1.2 phantom's settings (0.078 mm/pixel, Ultrasonix
/// L14-5). [`SegmentationConfig::from_parameters`] takes the values of a device set instead.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentationConfig {
    /// `ApproximateSpacingMmPerPixel` (mm/pixel). Required in a device set; PLUS default 0.078.
    pub spacing_mm_per_px: f64,
    /// `MorphologicalOpeningCircleRadiusMm`: radius of the disc whose opening removes specks smaller than a wire
    /// echo. Required; PLUS default 0.27.
    pub disc_radius_mm: f64,
    /// `MorphologicalOpeningBarSizeMm`: half-length of the bars (0°, 45°, 90°, 135°) whose openings, subtracted,
    /// remove structures longer than a wire echo (PLUS uses it as the half-length: the bar spans
    /// `2 * round(size / spacing) + 1` pixels). Required; PLUS default 2.0.
    pub bar_size_mm: f64,
    /// `ClipRectangleOrigin` (x, y) pixels. Optional: without it (or without the size) the whole frame inside the
    /// morphology's margins is searched, as in PLUS. PLUS default (27, 27) when no `Segmentation` element exists.
    pub clip_origin: Option<[u32; 2]>,
    /// `ClipRectangleSize` (width, height) pixels. See [`Self::clip_origin`]; PLUS default (766, 562).
    pub clip_size: Option<[u32; 2]>,
    /// `ThresholdImagePercent`: after the opening, pixels below `min + round((max - min) * percent / 100)` are
    /// cleared. Required; PLUS default 10.
    pub threshold_percent: f64,
    /// `CollinearPointsMaxDistanceFromLineMm`: how far (mm) a third dot may lie from the line of two others.
    /// Required; PLUS default 0.6.
    pub collinear_max_distance_mm: f64,
    /// `MaxLinePairDistanceErrorPercent`: allowed error (%) of the distance between two patterns' lines relative to
    /// the phantom's N-plane distances. Required; PLUS default 10.
    pub line_pair_distance_error_percent: f64,
    /// `AngleToleranceDegrees`: lines closer than this in angle count as parallel. Required; PLUS default 10.
    pub angle_tolerance_deg: f64,
    /// `MinThetaDegrees`: smallest line angle from the image x axis searched. Required; PLUS default -70.
    pub min_theta_deg: f64,
    /// `MaxThetaDegrees`: largest line angle searched. Required; PLUS default 70.
    pub max_theta_deg: f64,
    /// `MaxLineShiftMm`: largest shift (mm) along the lines between the middles of two patterns' lines. Optional:
    /// PLUS's default 10 (`PlusFidLabeling`'s constructor, also its `DEFAULT_MAX_LINE_SHIFT_MM`).
    pub max_line_shift_mm: f64,
    /// `UseOriginalImageIntensityForDotIntensityScore`: score dots on the original image (within
    /// [`ORIGINAL_INTENSITY_RADIUS_PX`] of the centroid) instead of the processed one. Optional; PLUS default FALSE.
    pub use_original_intensity: bool,
    /// `NumberOfMaximumFiducialPointCandidates`: the brightest this many dots are kept; more are reported as
    /// truncated. Optional; PLUS default 20.
    pub max_candidates: usize,
}

impl Default for SegmentationConfig {
    fn default() -> Self {
        Self {
            spacing_mm_per_px: 0.078,
            disc_radius_mm: 0.27,
            bar_size_mm: 2.0,
            clip_origin: Some([27, 27]),
            clip_size: Some([766, 562]),
            threshold_percent: 10.0,
            collinear_max_distance_mm: 0.6,
            line_pair_distance_error_percent: 10.0,
            angle_tolerance_deg: 10.0,
            min_theta_deg: -70.0,
            max_theta_deg: 70.0,
            max_line_shift_mm: 10.0,
            use_original_intensity: false,
            max_candidates: 20,
        }
    }
}

fn param_error(name: &str, message: impl Into<String>) -> UltrasoundError {
    UltrasoundError::SegmentationParameter {
        name: name.to_string(),
        message: message.into(),
    }
}

fn required(value: Option<f64>, name: &str) -> Result<f64> {
    value.ok_or_else(|| {
        param_error(
            name,
            "missing (required: PLUS has no usable value without it)",
        )
    })
}

impl SegmentationConfig {
    /// The values of a device set's `Segmentation` element. `ApproximateSpacingMmPerPixel`,
    /// `MorphologicalOpeningCircleRadiusMm`, `MorphologicalOpeningBarSizeMm`, `ThresholdImagePercent`,
    /// `CollinearPointsMaxDistanceFromLineMm`, `MaxLinePairDistanceErrorPercent`, `AngleToleranceDegrees`,
    /// `MinThetaDegrees` and `MaxThetaDegrees` are required (PLUS reads them with a warning and, when absent,
    /// runs on its placeholder -1); the others default as documented on each field. The result is validated.
    pub fn from_parameters(p: &SegmentationParameters) -> Result<Self> {
        let defaults = Self::default();
        let config = Self {
            spacing_mm_per_px: required(
                p.approximate_spacing_mm_per_pixel,
                "ApproximateSpacingMmPerPixel",
            )?,
            disc_radius_mm: required(
                p.morphological_opening_circle_radius_mm,
                "MorphologicalOpeningCircleRadiusMm",
            )?,
            bar_size_mm: required(
                p.morphological_opening_bar_size_mm,
                "MorphologicalOpeningBarSizeMm",
            )?,
            clip_origin: p.clip_rectangle_origin,
            clip_size: p.clip_rectangle_size,
            threshold_percent: required(p.threshold_image_percent, "ThresholdImagePercent")?,
            collinear_max_distance_mm: required(
                p.collinear_points_max_distance_from_line_mm,
                "CollinearPointsMaxDistanceFromLineMm",
            )?,
            line_pair_distance_error_percent: required(
                p.max_line_pair_distance_error_percent,
                "MaxLinePairDistanceErrorPercent",
            )?,
            angle_tolerance_deg: required(p.angle_tolerance_deg, "AngleToleranceDegrees")?,
            min_theta_deg: required(p.min_theta_deg, "MinThetaDegrees")?,
            max_theta_deg: required(p.max_theta_deg, "MaxThetaDegrees")?,
            max_line_shift_mm: p.max_line_shift_mm.unwrap_or(defaults.max_line_shift_mm),
            use_original_intensity: p
                .use_original_image_intensity_for_dot_intensity_score
                .unwrap_or(defaults.use_original_intensity),
            max_candidates: p
                .number_of_maximum_fiducial_point_candidates
                .map_or(defaults.max_candidates, |n| n as usize),
        };
        config.validate()?;
        Ok(config)
    }

    /// Checks every value's range; the error names PLUS's attribute.
    pub fn validate(&self) -> Result<()> {
        let positive = |v: f64, name: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(param_error(name, format!("{v} is not a positive number")))
            }
        };
        let non_negative = |v: f64, name: &str| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(param_error(name, format!("{v} is not a number >= 0")))
            }
        };
        positive(self.spacing_mm_per_px, "ApproximateSpacingMmPerPixel")?;
        non_negative(self.disc_radius_mm, "MorphologicalOpeningCircleRadiusMm")?;
        non_negative(self.bar_size_mm, "MorphologicalOpeningBarSizeMm")?;
        if !(self.threshold_percent.is_finite() && (0.0..=100.0).contains(&self.threshold_percent))
        {
            return Err(param_error(
                "ThresholdImagePercent",
                format!("{} is not in [0, 100]", self.threshold_percent),
            ));
        }
        positive(
            self.collinear_max_distance_mm,
            "CollinearPointsMaxDistanceFromLineMm",
        )?;
        if !(self.line_pair_distance_error_percent.is_finite()
            && (0.0..100.0).contains(&self.line_pair_distance_error_percent))
        {
            return Err(param_error(
                "MaxLinePairDistanceErrorPercent",
                format!(
                    "{} is not in [0, 100)",
                    self.line_pair_distance_error_percent
                ),
            ));
        }
        if !(self.angle_tolerance_deg.is_finite()
            && self.angle_tolerance_deg > 0.0
            && self.angle_tolerance_deg < 90.0)
        {
            return Err(param_error(
                "AngleToleranceDegrees",
                format!("{} is not in (0, 90)", self.angle_tolerance_deg),
            ));
        }
        for (v, name) in [
            (self.min_theta_deg, "MinThetaDegrees"),
            (self.max_theta_deg, "MaxThetaDegrees"),
        ] {
            if !(v.is_finite() && (-180.0..=180.0).contains(&v)) {
                return Err(param_error(name, format!("{v} is not in [-180, 180]")));
            }
        }
        if !(self.min_theta_deg < self.max_theta_deg) {
            return Err(param_error(
                "MinThetaDegrees",
                format!(
                    "{} is not below MaxThetaDegrees {}",
                    self.min_theta_deg, self.max_theta_deg
                ),
            ));
        }
        non_negative(self.max_line_shift_mm, "MaxLineShiftMm")?;
        if self.max_candidates == 0 || self.max_candidates > MAX_CANDIDATES {
            return Err(param_error(
                "NumberOfMaximumFiducialPointCandidates",
                format!("{} is not in [1, {MAX_CANDIDATES}]", self.max_candidates),
            ));
        }
        let bar = self.bar_size_mm / self.spacing_mm_per_px;
        if !(bar.round() <= MAX_BAR_HALF_LENGTH_PX as f64) {
            return Err(param_error(
                "MorphologicalOpeningBarSizeMm",
                format!(
                    "{} mm at {} mm/pixel is {bar:.0} pixels, more than {MAX_BAR_HALF_LENGTH_PX}",
                    self.bar_size_mm, self.spacing_mm_per_px
                ),
            ));
        }
        let disc = self.disc_radius_mm / self.spacing_mm_per_px;
        if !(disc.round() <= MAX_DISC_RADIUS_PX as f64) {
            return Err(param_error(
                "MorphologicalOpeningCircleRadiusMm",
                format!(
                    "{} mm at {} mm/pixel is {disc:.0} pixels, more than {MAX_DISC_RADIUS_PX}",
                    self.disc_radius_mm, self.spacing_mm_per_px
                ),
            ));
        }
        Ok(())
    }

    /// `floor(mm / spacing + 0.5)`: PLUS's conversion of a length to whole pixels.
    pub fn round_px(&self, mm: f64) -> f64 {
        (mm / self.spacing_mm_per_px + 0.5).floor()
    }
}

/// What the line search needs to know of one N pattern (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatternModel {
    /// Distance between the parallel wires 1 and 3: the length of the pattern's line in the image when the image
    /// plane is perpendicular to the wires. (PLUS takes the x-y distance of the wires' back end points, which is the
    /// same for phantoms whose wires are parallel to a coordinate plane, as fCal's and iCAL's are.)
    pub line_length_mm: f64,
    /// Distance from wire 1 to the middle of wire 2, measured across the wires (PLUS: the projection of the middle
    /// of wire 2 on the direction from wire 1's front end to wire 3's front end).
    pub middle_offset_mm: f64,
}

/// The phantom's N patterns as the line search and the labelling use them.
#[derive(Debug, Clone, PartialEq)]
pub struct PhantomModel {
    /// One per pattern, in the definition's order.
    pub patterns: Vec<PatternModel>,
    /// Smallest distance between two patterns' planes (mm; infinite with one pattern or no parallel pair).
    pub min_plane_distance_mm: f64,
    /// Largest distance between two patterns' parallel planes (mm; 0 when there is none).
    pub max_plane_distance_mm: f64,
    /// Smallest angle between two patterns' planes (radians, in [0, pi/2]).
    pub min_plane_angle_rad: f64,
    /// Largest angle between two patterns' planes (radians).
    pub max_plane_angle_rad: f64,
}

impl PhantomModel {
    /// The error (percent) of a distance `d_mm` between two patterns' lines against the nearer end of the N planes'
    /// distances, the unit of `MaxLinePairDistanceErrorPercent` (0 inside them, and 0 without two parallel planes).
    pub fn plane_distance_error_percent(&self, d_mm: f64) -> f64 {
        if !(self.max_plane_distance_mm > 0.0 && self.min_plane_distance_mm.is_finite()) {
            return 0.0;
        }
        let low = 1.0 - d_mm / self.min_plane_distance_mm;
        let high = d_mm / self.max_plane_distance_mm - 1.0;
        100.0 * low.max(high).max(0.0)
    }

    /// Derives the model from a phantom definition (PLUS: `PlusFidPatternRecognition::ReadPhantomDefinition` and
    /// `PlusFidLabeling::UpdateParameters`). An error when it has no pattern or a degenerate one.
    pub fn new(phantom: &PhantomDefinition) -> Result<Self> {
        if phantom.patterns.is_empty() {
            return Err(UltrasoundError::SegmentationPhantom(
                "no N-wire pattern".to_string(),
            ));
        }
        let mut patterns = Vec::with_capacity(phantom.patterns.len());
        let mut planes = Vec::with_capacity(phantom.patterns.len());
        for (k, pattern) in phantom.patterns.iter().enumerate() {
            let [w1, w2, w3] = &pattern.wires;
            let along = w1.direction();
            let across = w3.front - w1.front;
            let normal = along.cross(&across);
            let (Some(along_unit), Some(normal_unit)) =
                (along.try_normalize(0.0), normal.try_normalize(0.0))
            else {
                return Err(UltrasoundError::SegmentationPhantom(format!(
                    "pattern {k}: wires 1 and 3 do not span a plane"
                )));
            };
            // Perpendicular from wire 1 to wire 3, within the pattern's plane.
            let perpendicular = across - along_unit * along_unit.dot(&across);
            let line_length_mm = perpendicular.norm();
            let Some(across_unit) = across.try_normalize(0.0) else {
                return Err(UltrasoundError::SegmentationPhantom(format!(
                    "pattern {k}: wires 1 and 3 start at the same point"
                )));
            };
            let middle = (w2.front.coords + w2.back.coords) * 0.5 - w1.front.coords;
            let middle_offset_mm = middle.dot(&across_unit).abs();
            if !(line_length_mm.is_finite() && line_length_mm > 0.0 && middle_offset_mm.is_finite())
            {
                return Err(UltrasoundError::SegmentationPhantom(format!(
                    "pattern {k}: wires 1 and 3 coincide"
                )));
            }
            patterns.push(PatternModel {
                line_length_mm,
                middle_offset_mm,
            });
            planes.push((w1.front.coords, normal_unit));
        }
        let mut min_plane_distance_mm = f64::INFINITY;
        let mut max_plane_distance_mm: f64 = 0.0;
        let mut min_plane_angle_rad = std::f64::consts::FRAC_PI_2;
        let mut max_plane_angle_rad: f64 = 0.0;
        for i in 0..planes.len() {
            for j in 0..i {
                let (origin_i, normal_i): (Vector3<f64>, Vector3<f64>) = planes[i];
                let (origin_j, normal_j) = planes[j];
                let angle = normal_i.dot(&normal_j).abs().min(1.0).acos();
                min_plane_angle_rad = min_plane_angle_rad.min(angle);
                max_plane_angle_rad = max_plane_angle_rad.max(angle);
                if angle < PARALLEL_PLANES_RAD {
                    let distance = normal_i.dot(&(origin_j - origin_i)).abs();
                    min_plane_distance_mm = min_plane_distance_mm.min(distance);
                    max_plane_distance_mm = max_plane_distance_mm.max(distance);
                }
            }
        }
        Ok(Self {
            patterns,
            min_plane_distance_mm,
            max_plane_distance_mm,
            min_plane_angle_rad,
            max_plane_angle_rad,
        })
    }
}

/// A pixel rectangle `[x0, x1) x [y0, y1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelRect {
    /// First column.
    pub x0: usize,
    /// First row.
    pub y0: usize,
    /// One past the last column.
    pub x1: usize,
    /// One past the last row.
    pub y1: usize,
}

impl PixelRect {
    /// No pixel inside.
    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.x1.saturating_sub(self.x0)
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.y1.saturating_sub(self.y0)
    }
}

/// The settings in pixels, with PLUS's rounding.
#[derive(Debug, Clone, PartialEq)]
pub struct PixelSettings {
    /// Half-length of the bars (the bar spans `2 * bar_half + 1` pixels).
    pub bar_half: usize,
    /// Radius of the disc (pixels with `dx² + dy² <= r²` belong to it).
    pub disc_radius: usize,
    /// Collinearity distance (fractional pixels, as in PLUS).
    pub collinear_max_distance: f64,
    /// Expected line length and its tolerance per pattern.
    pub line_length: Vec<(f64, f64)>,
    /// Expected wire-1-to-wire-2 distance and its tolerance per pattern.
    pub middle_offset: Vec<(f64, f64)>,
    /// Allowed distance range between two parallel lines of a pattern set.
    pub line_pair_distance: (f64, f64),
    /// Largest shift between two lines' middles, along the first line.
    pub max_line_shift: f64,
    /// Lines this close in angle (radians) are parallel.
    pub angle_tolerance_rad: f64,
    /// Allowed angle range (radians) between non-parallel lines (from the phantom's plane angles).
    pub line_pair_angle_rad: (f64, f64),
    /// Line angle range (radians) searched.
    pub theta_rad: (f64, f64),
}

impl PixelSettings {
    /// Converts `config` and `phantom` to pixels.
    pub fn new(config: &SegmentationConfig, phantom: &PhantomModel) -> Self {
        let px = |mm: f64| config.round_px(mm);
        let tol = config.line_pair_distance_error_percent / 100.0;
        let angle_tolerance_rad = config.angle_tolerance_deg.to_radians();
        Self {
            bar_half: px(config.bar_size_mm) as usize,
            disc_radius: px(config.disc_radius_mm) as usize,
            collinear_max_distance: config.collinear_max_distance_mm / config.spacing_mm_per_px,
            line_length: phantom
                .patterns
                .iter()
                .map(|p| (px(p.line_length_mm), px(LINE_LENGTH_TOLERANCE_MM)))
                .collect(),
            middle_offset: phantom
                .patterns
                .iter()
                .map(|p| {
                    (
                        px(p.middle_offset_mm),
                        px(MIDDLE_WIRE_DISTANCE_TOLERANCE_MM),
                    )
                })
                .collect(),
            line_pair_distance: (
                px(phantom.min_plane_distance_mm * (1.0 - tol)),
                px(phantom.max_plane_distance_mm * (1.0 + tol)),
            ),
            max_line_shift: px(config.max_line_shift_mm),
            angle_tolerance_rad,
            line_pair_angle_rad: (
                phantom.min_plane_angle_rad - angle_tolerance_rad,
                phantom.max_plane_angle_rad + angle_tolerance_rad,
            ),
            theta_rad: (
                config.min_theta_deg.to_radians(),
                config.max_theta_deg.to_radians(),
            ),
        }
    }

    /// The region processed in a `width x height` frame: the clip rectangle (or the whole frame), shrunk so that
    /// the bars fit inside the frame around every pixel in it (`bar_half + 1` pixels from each edge, PLUS's
    /// `ValidateRegionOfInterest`; the disc radius instead when it is larger, which PLUS does not check). Empty
    /// when the frame is narrower than a bar.
    pub fn region(&self, config: &SegmentationConfig, width: usize, height: usize) -> PixelRect {
        let b = self.bar_half.max(self.disc_radius);
        let empty = PixelRect {
            x0: 0,
            y0: 0,
            x1: 0,
            y1: 0,
        };
        if width < 2 * b + 3 || height < 2 * b + 3 {
            return empty;
        }
        let (x0, y0, x1, y1) = match (config.clip_origin, config.clip_size) {
            (Some([ox, oy]), Some([sx, sy])) => {
                let (ox, oy, sx, sy) = (ox as usize, oy as usize, sx as usize, sy as usize);
                (ox, oy, ox.saturating_add(sx), oy.saturating_add(sy))
            }
            _ => (0, 0, width, height),
        };
        let lo = b + 1;
        let (hi_x, hi_y) = (width - b - 1, height - b - 1);
        let x0 = x0.clamp(lo, hi_x);
        let y0 = y0.clamp(lo, hi_y);
        PixelRect {
            x0,
            y0,
            x1: x1.clamp(x0, hi_x),
            y1: y1.clamp(y0, hi_y),
        }
    }
}
