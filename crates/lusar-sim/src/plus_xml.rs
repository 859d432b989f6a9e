//! The PLUS device set written beside the ultrasound sequences (`plus-config.xml`), so that
//! `lusar calibrate ultrasound` (and PLUS's fCal) segment and calibrate them as recorded.
//!
//! It holds the phantom definition, segmentation parameters suited to the rendered images (pixel spacing, echo
//! size; see [`segmentation_parameters`]), and `PhantomToReference` = identity: the sequences' `ReferenceToTracker`
//! is `camera_from_phantom` itself (the tracker is the left camera, the phantom is its own reference).

use lusar_ultrasound::config::{PhantomDefinition, SegmentationParameters};

use crate::apparatus::Transducer;

/// Radius of the morphological disc (mm): removes specks smaller than a wire echo (0.3 x 0.6 mm).
pub(crate) const DISC_RADIUS_MM: f64 = 0.2;
/// Half-length of the morphological bars (mm): longer than a wire echo's lateral extent (~1 mm at -20 dB), so
/// that echoes survive the top-hats and longer structures do not.
pub(crate) const BAR_SIZE_MM: f64 = 1.0;
/// Threshold after the morphology (% of the range): speckle grains survive the top-hats about 25 dB below a wire.
pub(crate) const THRESHOLD_PERCENT: f64 = 40.0;
/// Dot candidates kept per frame: 9 wires and room for bright speckle.
pub const MAX_CANDIDATES: u32 = 30;

/// The segmentation parameters written for a transducer.
pub fn segmentation_parameters(t: &Transducer) -> SegmentationParameters {
    let [w, h] = t.image_size();
    SegmentationParameters {
        approximate_spacing_mm_per_pixel: Some(t.spacing_mm[0]),
        morphological_opening_circle_radius_mm: Some(DISC_RADIUS_MM),
        morphological_opening_bar_size_mm: Some(BAR_SIZE_MM),
        clip_rectangle_origin: Some([0, 0]),
        clip_rectangle_size: Some([w as u32, h as u32]),
        max_line_pair_distance_error_percent: Some(10.0),
        angle_tolerance_deg: Some(10.0),
        max_angle_difference_deg: Some(10.0),
        min_theta_deg: Some(-70.0),
        max_theta_deg: Some(70.0),
        max_line_shift_mm: Some(10.0),
        threshold_image_percent: Some(THRESHOLD_PERCENT),
        collinear_points_max_distance_from_line_mm: Some(0.6),
        use_original_image_intensity_for_dot_intensity_score: Some(false),
        number_of_maximum_fiducial_point_candidates: Some(MAX_CANDIDATES),
        other: Default::default(),
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn num(v: f64) -> String {
    format!("{v:?}")
}

/// The device-set XML.
pub fn device_set_xml(phantom: &PhantomDefinition, s: &SegmentationParameters) -> String {
    let mut o = String::new();
    o.push_str("<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<PlusConfiguration version=\"2.1\">\n");
    o.push_str(
        "  <DataCollection StartupDelaySec=\"1.0\">\n    <DeviceSet Name=\"lusar virtual lab: stereo-tracked \
         LUS probe over a triple N-wire phantom\" Description=\"Written by lusar-sim\" />\n  </DataCollection>\n",
    );
    o.push_str(
        "  <CoordinateDefinitions>\n    <Transform From=\"Phantom\" To=\"Reference\" Matrix=\"1 0 0 0 0 1 0 0 0 0 1 \
         0 0 0 0 1\" />\n  </CoordinateDefinitions>\n",
    );
    let opt = |v: Option<f64>| v.map(num).unwrap_or_default();
    let pair = |v: Option<[u32; 2]>| v.map(|[a, b]| format!("{a} {b}")).unwrap_or_default();
    o.push_str(&format!(
        "  <Segmentation\n    ApproximateSpacingMmPerPixel=\"{}\"\n    MorphologicalOpeningCircleRadiusMm=\"{}\"\n    \
         MorphologicalOpeningBarSizeMm=\"{}\"\n    ClipRectangleOrigin=\"{}\"\n    ClipRectangleSize=\"{}\"\n    \
         MaxLinePairDistanceErrorPercent=\"{}\"\n    AngleToleranceDegrees=\"{}\"\n    MaxAngleDifferenceDegrees=\"{}\"\n    \
         MinThetaDegrees=\"{}\"\n    MaxThetaDegrees=\"{}\"\n    MaxLineShiftMm=\"{}\"\n    ThresholdImagePercent=\"{}\"\n    \
         CollinearPointsMaxDistanceFromLineMm=\"{}\"\n    UseOriginalImageIntensityForDotIntensityScore=\"{}\"\n    \
         NumberOfMaximumFiducialPointCandidates=\"{}\" />\n",
        opt(s.approximate_spacing_mm_per_pixel),
        opt(s.morphological_opening_circle_radius_mm),
        opt(s.morphological_opening_bar_size_mm),
        pair(s.clip_rectangle_origin),
        pair(s.clip_rectangle_size),
        opt(s.max_line_pair_distance_error_percent),
        opt(s.angle_tolerance_deg),
        opt(s.max_angle_difference_deg),
        opt(s.min_theta_deg),
        opt(s.max_theta_deg),
        opt(s.max_line_shift_mm),
        opt(s.threshold_image_percent),
        opt(s.collinear_points_max_distance_from_line_mm),
        if s.use_original_image_intensity_for_dot_intensity_score == Some(true) {
            "TRUE"
        } else {
            "FALSE"
        },
        s.number_of_maximum_fiducial_point_candidates.unwrap_or(20),
    ));
    let d = &phantom.description;
    let attr = |k: &str, v: &Option<String>| {
        v.as_ref()
            .map(|v| format!(" {k}=\"{}\"", esc(v)))
            .unwrap_or_default()
    };
    o.push_str(&format!(
        "  <PhantomDefinition>\n    <Description{}{}{}{}{} />\n    <Geometry>\n",
        attr("Name", &d.name),
        attr("Type", &d.kind),
        attr("Version", &d.version),
        attr("WiringVersion", &d.wiring_version),
        attr("Institution", &d.institution)
    ));
    let p3 = |p: &nalgebra::Point3<f64>| format!("{} {} {}", num(p.x), num(p.y), num(p.z));
    for p in &phantom.patterns {
        o.push_str("      <Pattern Type=\"NWire\">\n");
        for w in &p.wires {
            let id = w.id.map(|i| format!(" Id=\"{i}\"")).unwrap_or_default();
            o.push_str(&format!(
                "        <Wire{id} Name=\"{}\" EndPointFront=\"{}\" EndPointBack=\"{}\" />\n",
                esc(&w.name),
                p3(&w.front),
                p3(&w.back)
            ));
        }
        o.push_str("      </Pattern>\n");
    }
    if !phantom.landmarks.is_empty() {
        o.push_str("      <Landmarks>\n");
        for l in &phantom.landmarks {
            o.push_str(&format!(
                "        <Landmark Name=\"{}\" Position=\"{}\" />\n",
                esc(&l.name),
                p3(&l.position)
            ));
        }
        o.push_str("      </Landmarks>\n");
    }
    o.push_str("    </Geometry>\n  </PhantomDefinition>\n</PlusConfiguration>\n");
    o
}
