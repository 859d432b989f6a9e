//! Bad input to the wire segmentation: wrong buffers, missing or invalid parameters, unusable phantoms, and random
//! images (no panic, consistent results).

use std::path::Path;

use lusar_ultrasound::UltrasoundError;
use lusar_ultrasound::config::{PhantomDefinition, SegmentationParameters, parse_device_set};
use lusar_ultrasound::segmentation::{
    SegmentationConfig, SegmentationFailure, Segmenter, segment_frame,
};
use proptest::prelude::*;

/// The fCal 1.2 device set's `Segmentation` and `PhantomDefinition`, with `segmentation_attrs` as the attributes.
fn device_xml(segmentation_attrs: &str) -> String {
    format!(
        r#"<PlusConfiguration version="2.1">
  <Segmentation {segmentation_attrs} />
  <PhantomDefinition>
    <Description Name="fCAL" Type="Multi-N" Version="1.2" />
    <Geometry>
      <Pattern Type="NWire">
        <Wire Name="1:E2_e2" EndPointFront="20.0 0.0 10.0" EndPointBack="20.0 40.0 10.0" />
        <Wire Name="2:I2_f2" EndPointFront="40.0 0.0 10.0" EndPointBack="25.0 40.0 10.0" />
        <Wire Name="3:J2_j2" EndPointFront="45.0 0.0 10.0" EndPointBack="45.0 40.0 10.0" />
      </Pattern>
      <Pattern Type="NWire">
        <Wire Name="4:E3_e3" EndPointFront="20.0 0.0 5.0" EndPointBack="20.0 40.0 5.0" />
        <Wire Name="5:F3_j3" EndPointFront="25.0 0.0 5.0" EndPointBack="45.0 40.0 5.0" />
        <Wire Name="6:K3_k3" EndPointFront="50.0 0.0 5.0" EndPointBack="50.0 40.0 5.0" />
      </Pattern>
    </Geometry>
  </PhantomDefinition>
</PlusConfiguration>"#
    )
}

/// fCal 1.2's `Segmentation` attributes.
const ATTRIBUTES: &[(&str, &str)] = &[
    ("ApproximateSpacingMmPerPixel", "0.078"),
    ("MorphologicalOpeningCircleRadiusMm", "0.27"),
    ("MorphologicalOpeningBarSizeMm", "2.0"),
    ("ClipRectangleOrigin", "27 27"),
    ("ClipRectangleSize", "766 562"),
    ("MaxLinePairDistanceErrorPercent", "10"),
    ("AngleToleranceDegrees", "10"),
    ("MaxAngleDifferenceDegrees", "10"),
    ("MinThetaDegrees", "-70"),
    ("MaxThetaDegrees", "70"),
    ("MaxLineShiftMm", "10.0"),
    ("ThresholdImagePercent", "10"),
    ("CollinearPointsMaxDistanceFromLineMm", "0.6"),
    ("UseOriginalImageIntensityForDotIntensityScore", "FALSE"),
    ("NumberOfMaximumFiducialPointCandidates", "20"),
];

/// The attributes without those named in `drop` and with `set` replacing values.
fn attributes(drop: &[&str], set: &[(&str, &str)]) -> String {
    ATTRIBUTES
        .iter()
        .filter(|(k, _)| !drop.contains(k))
        .map(|&(k, v)| {
            let v = set.iter().find(|(s, _)| *s == k).map_or(v, |(_, v)| *v);
            format!("{k}=\"{v}\"")
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn load(attrs: &str) -> (SegmentationParameters, PhantomDefinition) {
    let set = parse_device_set(&device_xml(attrs), Path::new("<test>")).unwrap();
    (set.segmentation.unwrap(), set.phantom.unwrap())
}

fn parameter_error_name(e: UltrasoundError) -> String {
    match e {
        UltrasoundError::SegmentationParameter { name, .. } => name,
        other => panic!("expected a segmentation parameter error, got {other}"),
    }
}

#[test]
fn the_full_config_builds_a_segmenter_with_the_config_values() {
    let (params, phantom) = load(&attributes(&[], &[]));
    let s = Segmenter::new(&params, &phantom).unwrap();
    assert_eq!(s.config(), &SegmentationConfig::default());
    let px = s.pixel_settings();
    assert_eq!(px.bar_half, 26); // round(2.0 / 0.078) = round(25.6)
    assert_eq!(px.disc_radius, 3); // round(0.27 / 0.078) = round(3.46)
    // Wire 1 to wire 3: 25 mm and 30 mm, tolerance 4 mm.
    assert_eq!(px.line_length, vec![(321.0, 51.0), (385.0, 51.0)]);
    assert_eq!(px.middle_offset[0], (160.0, 192.0)); // 12.5 mm, tolerance 15 mm
    assert_eq!(px.line_pair_distance, (58.0, 71.0)); // 5 mm -10 %, 5 mm +10 % (two patterns)
}

#[test]
fn each_missing_required_parameter_is_named() {
    for name in [
        "ApproximateSpacingMmPerPixel",
        "MorphologicalOpeningCircleRadiusMm",
        "MorphologicalOpeningBarSizeMm",
        "ThresholdImagePercent",
        "CollinearPointsMaxDistanceFromLineMm",
        "MaxLinePairDistanceErrorPercent",
        "AngleToleranceDegrees",
        "MinThetaDegrees",
        "MaxThetaDegrees",
    ] {
        let attrs = attributes(&[name], &[]);
        assert!(!attrs.contains(name));
        let (params, phantom) = load(&attrs);
        let err = Segmenter::new(&params, &phantom).unwrap_err();
        let text = err.to_string();
        assert_eq!(parameter_error_name(err), name);
        assert!(text.contains("missing"), "{text}");
    }
}

#[test]
fn optional_parameters_take_plus_defaults() {
    let attrs = attributes(
        &[
            "MaxLineShiftMm",
            "UseOriginalImageIntensityForDotIntensityScore",
            "NumberOfMaximumFiducialPointCandidates",
            "ClipRectangleOrigin",
            "ClipRectangleSize",
        ],
        &[],
    );
    let (params, phantom) = load(&attrs);
    let s = Segmenter::new(&params, &phantom).unwrap();
    assert_eq!(s.config().max_line_shift_mm, 10.0);
    assert!(!s.config().use_original_intensity);
    assert_eq!(s.config().max_candidates, 20);
    assert_eq!(s.config().clip_origin, None);
}

#[test]
fn invalid_values_are_named() {
    for (name, value) in [
        ("ApproximateSpacingMmPerPixel", "0"),
        ("ThresholdImagePercent", "150"),
        ("MinThetaDegrees", "80"),
        ("AngleToleranceDegrees", "-1"),
        ("NumberOfMaximumFiducialPointCandidates", "0"),
        ("MorphologicalOpeningBarSizeMm", "2000"),
        ("MorphologicalOpeningCircleRadiusMm", "50"),
        ("CollinearPointsMaxDistanceFromLineMm", "0"),
    ] {
        let (params, phantom) = load(&attributes(&[], &[(name, value)]));
        let err = Segmenter::new(&params, &phantom).unwrap_err();
        assert_eq!(parameter_error_name(err), name, "{name}={value}");
    }
}

#[test]
fn a_phantom_without_patterns_is_refused() {
    let (params, mut phantom) = load(&attributes(&[], &[]));
    phantom.patterns.clear();
    let err = Segmenter::new(&params, &phantom).unwrap_err();
    assert!(
        matches!(err, UltrasoundError::SegmentationPhantom(_)),
        "{err}"
    );
    assert!(err.to_string().contains("no N-wire pattern"));
}

#[test]
fn wrong_buffers_are_errors_naming_the_sizes() {
    let (params, phantom) = load(&attributes(&[], &[]));
    let mut s = Segmenter::new(&params, &phantom).unwrap();
    for (len, w, h, what) in [
        (100, 10, 11, "100 bytes, expected 110"),
        (0, 0, 10, "zero size"),
        (0, 10, 0, "zero size"),
        (10, usize::MAX, 2, "overflows"),
    ] {
        let image = vec![0u8; len];
        let err = s.segment(&image, w, h).unwrap_err();
        assert!(matches!(err, UltrasoundError::ImageBuffer { .. }), "{err}");
        assert!(err.to_string().contains(what), "{err}");
        let err = segment_frame(&image, w, h, &params, &phantom).unwrap_err();
        assert!(err.to_string().contains(what), "{err}");
    }
}

#[test]
fn frames_without_content_fail_with_a_reason() {
    let (params, phantom) = load(&attributes(&[], &[]));
    let mut s = Segmenter::new(&params, &phantom).unwrap();
    // Narrower than the bars (2 * 26 + 3 pixels): nothing can be searched.
    let r = s.segment(&vec![255u8; 40 * 40], 40, 40).unwrap();
    assert_eq!(r.failure(), Some(SegmentationFailure::EmptyRegion));
    let r = s.segment(&vec![0u8; 820 * 616], 820, 616).unwrap();
    assert_eq!(r.failure(), Some(SegmentationFailure::NoCandidates));
    assert!(r.wire_points_px().is_empty());
    // A uniform frame: the bar top-hats remove everything.
    let r = s.segment(&vec![200u8; 820 * 616], 820, 616).unwrap();
    assert_eq!(r.failure(), Some(SegmentationFailure::NoCandidates));
}

fn small_config() -> SegmentationConfig {
    SegmentationConfig {
        spacing_mm_per_px: 0.5,
        disc_radius_mm: 0.5,
        bar_size_mm: 2.0,
        clip_origin: None,
        clip_size: None,
        ..SegmentationConfig::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn random_images_never_panic(
        w in 1usize..48,
        h in 1usize..48,
        seed in any::<u64>(),
        density in 1u64..8,
        truncate in any::<bool>(),
    ) {
        let (_, phantom) = load(&attributes(&[], &[]));
        let mut s = Segmenter::with_config(small_config(), &phantom).unwrap();
        let mut state = seed;
        let mut image: Vec<u8> = (0..w * h)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                if (state >> 40) % density == 0 { (state >> 33) as u8 } else { 0 }
            })
            .collect();
        if truncate && !image.is_empty() {
            image.pop();
            prop_assert!(s.segment(&image, w, h).is_err());
            return Ok(());
        }
        let r = s.segment(&image, w, h).unwrap();
        prop_assert!(r.candidates.len() <= s.config().max_candidates);
        prop_assert!(r.candidates.windows(2).all(|p| p[0].intensity >= p[1].intensity));
        for c in &r.candidates {
            let [x, y] = c.position_px;
            prop_assert!(x >= r.region.x0 as f64 && x < r.region.x1 as f64);
            prop_assert!(y >= r.region.y0 as f64 && y < r.region.y1 as f64);
        }
        if let Ok(patterns) = &r.outcome {
            prop_assert_eq!(patterns.len(), 2);
        }
        // The same frame again gives the same result (the buffers are reused).
        let again = s.segment(&image, w, h).unwrap();
        prop_assert_eq!(again, r);
    }
}
