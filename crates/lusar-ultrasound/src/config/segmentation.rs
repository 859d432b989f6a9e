//! PLUS's wire-segmentation parameters: the `Segmentation` element of a device set.
//!
//! # Format
//! One element whose attributes are the parameters, e.g.
//! `<Segmentation ApproximateSpacingMmPerPixel="0.078" ClipRectangleOrigin="27 27" ClipRectangleSize="766 562"
//! ... />`. Lengths are in mm, angles in degrees (kept in degrees here, `_deg` in the name: these values are read
//! at the edge and are PLUS's own), pixel positions and sizes in pixels (x, y) from the top-left pixel. The
//! meanings below are those of PLUS's fiducial segmentation (`FidSegmentation`, `FidLineFinder`,
//! `FidLabeling`); a parameter absent from the file is `None` (PLUS then uses its built-in default).
//! Attributes not known here are kept in [`SegmentationParameters::other`].

use std::collections::BTreeMap;

use roxmltree::Node;

use super::xml::Xml;
use crate::error::Result;

/// The attributes read into typed fields.
pub(crate) const KNOWN_ATTRIBUTES: &[&str] = &[
    "ApproximateSpacingMmPerPixel",
    "MorphologicalOpeningCircleRadiusMm",
    "MorphologicalOpeningBarSizeMm",
    "ClipRectangleOrigin",
    "ClipRectangleSize",
    "MaxLinePairDistanceErrorPercent",
    "AngleToleranceDegrees",
    "MaxAngleDifferenceDegrees",
    "MinThetaDegrees",
    "MaxThetaDegrees",
    "MaxLineShiftMm",
    "ThresholdImagePercent",
    "CollinearPointsMaxDistanceFromLineMm",
    "UseOriginalImageIntensityForDotIntensityScore",
    "NumberOfMaximumFiducialPointCandidates",
];

/// Parameters of PLUS's wire (fiducial) segmentation.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SegmentationParameters {
    /// Approximate pixel size (mm/pixel), used to turn the millimetre parameters into pixels.
    pub approximate_spacing_mm_per_pixel: Option<f64>,
    /// Radius (mm) of the disc used in the morphological opening that keeps dot-like wire echoes.
    pub morphological_opening_circle_radius_mm: Option<f64>,
    /// Length (mm) of the bar used in the morphological opening that removes elongated structures.
    pub morphological_opening_bar_size_mm: Option<f64>,
    /// Top-left corner (x, y) of the region searched, in pixels.
    pub clip_rectangle_origin: Option<[u32; 2]>,
    /// Size (width, height) of the region searched, in pixels.
    pub clip_rectangle_size: Option<[u32; 2]>,
    /// Allowed error (%) of the distance between the lines of a pattern, relative to the phantom definition.
    pub max_line_pair_distance_error_percent: Option<f64>,
    /// Allowed difference (degrees) between a candidate line's angle and the expected one.
    pub angle_tolerance_deg: Option<f64>,
    /// Largest angle difference (degrees) between the lines of one pattern.
    pub max_angle_difference_deg: Option<f64>,
    /// Smallest line angle (degrees) searched, from the image x axis.
    pub min_theta_deg: Option<f64>,
    /// Largest line angle (degrees) searched, from the image x axis.
    pub max_theta_deg: Option<f64>,
    /// Largest shift (mm) between the lines of a pattern along their normal, used by PLUS's line-pair search.
    pub max_line_shift_mm: Option<f64>,
    /// Intensity threshold, in percent of the image's range, applied after the opening.
    pub threshold_image_percent: Option<f64>,
    /// Largest distance (mm) of a dot from a fitted line for it to count as on the line.
    pub collinear_points_max_distance_from_line_mm: Option<f64>,
    /// Score dot candidates on the original image rather than on the processed one.
    pub use_original_image_intensity_for_dot_intensity_score: Option<bool>,
    /// Most dot candidates kept per frame.
    pub number_of_maximum_fiducial_point_candidates: Option<u32>,
    /// Every other attribute, by name, as written.
    pub other: BTreeMap<String, String>,
}

/// Reads a `Segmentation` element.
pub(crate) fn parse_segmentation(
    xml: &Xml<'_, '_>,
    node: Node<'_, '_>,
) -> Result<SegmentationParameters> {
    let n = |k: &str| xml.number(node, k);
    Ok(SegmentationParameters {
        approximate_spacing_mm_per_pixel: n("ApproximateSpacingMmPerPixel")?,
        morphological_opening_circle_radius_mm: n("MorphologicalOpeningCircleRadiusMm")?,
        morphological_opening_bar_size_mm: n("MorphologicalOpeningBarSizeMm")?,
        clip_rectangle_origin: xml.integer_pair(node, "ClipRectangleOrigin")?,
        clip_rectangle_size: xml.integer_pair(node, "ClipRectangleSize")?,
        max_line_pair_distance_error_percent: n("MaxLinePairDistanceErrorPercent")?,
        angle_tolerance_deg: n("AngleToleranceDegrees")?,
        max_angle_difference_deg: n("MaxAngleDifferenceDegrees")?,
        min_theta_deg: n("MinThetaDegrees")?,
        max_theta_deg: n("MaxThetaDegrees")?,
        max_line_shift_mm: n("MaxLineShiftMm")?,
        threshold_image_percent: n("ThresholdImagePercent")?,
        collinear_points_max_distance_from_line_mm: n("CollinearPointsMaxDistanceFromLineMm")?,
        use_original_image_intensity_for_dot_intensity_score: xml
            .boolean(node, "UseOriginalImageIntensityForDotIntensityScore")?,
        number_of_maximum_fiducial_point_candidates: xml
            .integer(node, "NumberOfMaximumFiducialPointCandidates")?,
        other: node
            .attributes()
            .filter(|a| !KNOWN_ATTRIBUTES.contains(&a.name()))
            .map(|a| (a.name().to_string(), a.value().to_string()))
            .collect(),
    })
}
