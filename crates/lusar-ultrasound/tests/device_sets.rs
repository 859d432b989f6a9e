//! PLUS device-set XML: the two data configs, and invalid phantoms.

use std::path::Path;

use approx::assert_relative_eq;
use lusar_ultrasound::UltrasoundError;
use lusar_ultrasound::config::{parse_device_set, read_device_set};

#[test]
fn fcal_device_set() {
    let Some(path) = lusar_testdata::data_file(
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
    ) else {
        return;
    };
    let ds = read_device_set(&path).unwrap();
    assert_eq!(ds.version.as_deref(), Some("2.1"));
    let phantom = ds.phantom.as_ref().unwrap();
    assert_eq!(phantom.description.name.as_deref(), Some("fCAL"));
    assert_eq!(phantom.description.version.as_deref(), Some("1.2"));
    assert_eq!(phantom.patterns.len(), 3);
    assert_eq!(phantom.wires().count(), 9);
    // Layers at z = 10, 5, 0 (SOURCE.md), every wire 40 mm long along y.
    for (pattern, z) in phantom.patterns.iter().zip([10.0, 5.0, 0.0]) {
        for w in &pattern.wires {
            assert_eq!((w.front.z, w.back.z), (z, z), "{}", w.name);
            assert_eq!((w.front.y, w.back.y), (0.0, 40.0), "{}", w.name);
        }
    }
    let w5 = &phantom.patterns[1].wires[1];
    assert_eq!(w5.name, "5:F3_j3");
    assert_eq!((w5.front.x, w5.back.x), (25.0, 45.0));
    assert_eq!(phantom.landmarks.len(), 8);
    assert_eq!(phantom.landmarks[5].name, "#6");
    assert_eq!(
        phantom.landmarks[5].position.coords.as_slice(),
        &[-25.0, 0.0, 10.0]
    );

    let seg = ds.segmentation.as_ref().unwrap();
    assert_eq!(seg.approximate_spacing_mm_per_pixel, Some(0.078));
    assert_eq!(seg.clip_rectangle_origin, Some([27, 27]));
    assert_eq!(seg.clip_rectangle_size, Some([766, 562]));
    assert_eq!(seg.morphological_opening_circle_radius_mm, Some(0.27));
    assert_eq!(seg.morphological_opening_bar_size_mm, Some(2.0));
    assert_eq!(seg.max_line_pair_distance_error_percent, Some(10.0));
    assert_eq!(seg.angle_tolerance_deg, Some(10.0));
    assert_eq!(seg.max_angle_difference_deg, Some(10.0));
    assert_eq!(
        (seg.min_theta_deg, seg.max_theta_deg),
        (Some(-70.0), Some(70.0))
    );
    assert_eq!(seg.max_line_shift_mm, Some(10.0));
    assert_eq!(seg.threshold_image_percent, Some(10.0));
    assert_eq!(seg.collinear_points_max_distance_from_line_mm, Some(0.6));
    assert_eq!(
        seg.use_original_image_intensity_for_dot_intensity_score,
        Some(false)
    );
    assert_eq!(seg.number_of_maximum_fiducial_point_candidates, Some(20));
    assert!(seg.other.is_empty(), "{:?}", seg.other);

    let c = &ds.coordinates;
    assert_eq!(c.transforms.len(), 3);
    let pr = c.by_lusar_name("reference_from_phantom").unwrap();
    assert_eq!((pr.from.as_str(), pr.to.as_str()), ("Phantom", "Reference"));
    assert_eq!(
        pr.matrix.rows[0],
        [0.00898765, -0.0136951, -0.999866, 9.59137]
    );
    assert_eq!(pr.matrix.rows[2][3], 87.8909);
    assert_eq!(pr.error, Some(0.404711));
    assert_eq!(pr.date.as_deref(), Some("012712_152104"));
    let reference_from_phantom = c.rigid("reference_from_phantom", &path).unwrap();
    assert_relative_eq!(
        reference_from_phantom.translation.vector.y,
        36.0012,
        epsilon = 1e-12
    );
    let pixel = c.get("Image", "TransducerOriginPixel").unwrap();
    assert_eq!(
        pixel.lusar_name().as_deref(),
        Some("transducer_origin_pixel_from_image")
    );
    assert_eq!(pixel.matrix.rows[0][3], -410.0);
    assert!(c.rigid("probe_from_image", &path).is_err());
}

#[test]
fn segmentation_device_sets() {
    for (file, spacing, origin, size, collinear) in [
        (
            "plus-segmentation/PlusDeviceSet_iCal_CalibrationOnly_VLCUS_FrameGrabber.xml",
            0.21,
            [68, 145],
            [390, 300],
            1.11,
        ),
        (
            "plus-segmentation/PlusDeviceSet_iCal_CalibrationOnly_BKMedical_FrameGrabber.xml",
            0.23,
            [215, 230],
            [320, 180],
            1.22,
        ),
    ] {
        let Some(path) = lusar_testdata::data_file(file) else {
            return;
        };
        let ds = read_device_set(&path).unwrap();
        let seg = ds.segmentation.unwrap();
        assert_eq!(seg.approximate_spacing_mm_per_pixel, Some(spacing));
        assert_eq!(seg.clip_rectangle_origin, Some(origin));
        assert_eq!(seg.clip_rectangle_size, Some(size));
        assert_eq!(
            seg.collinear_points_max_distance_from_line_mm,
            Some(collinear)
        );
        assert_eq!(seg.number_of_maximum_fiducial_point_candidates, Some(50));
        let phantom = ds.phantom.unwrap();
        assert_eq!(phantom.description.name.as_deref(), Some("iCAL"));
        assert_eq!(phantom.patterns.len(), 2);
        assert_eq!(phantom.patterns[1].wires[0].id, Some(4));
        assert_eq!(
            phantom.patterns[0].wires[1].back.coords.as_slice(),
            &[19.86, 54.385, 142.05]
        );
        let t = ds.coordinates.get("TemplateHolder", "Phantom").unwrap();
        assert_eq!(t.matrix.rows[1][3], 63.5);
        assert_eq!(t.error, Some(0.0));
    }
}

const WIRES_OK: &str = r#"
        <Wire Name="1" EndPointFront="20.0 0.0 10.0" EndPointBack="20.0 40.0 10.0" />
        <Wire Name="2" EndPointFront="40.0 0.0 10.0" EndPointBack="25.0 40.0 10.0" />
        <Wire Name="3" EndPointFront="45.0 0.0 10.0" EndPointBack="45.0 40.0 10.0" />"#;

fn phantom_xml(second_pattern_wires: &str) -> String {
    format!(
        r#"<PlusConfiguration version="2.1">
  <PhantomDefinition>
    <Description Name="test" />
    <Geometry>
      <Pattern Type="NWire">{WIRES_OK}
      </Pattern>
      <Pattern Type="NWire">{second_pattern_wires}
      </Pattern>
    </Geometry>
  </PhantomDefinition>
</PlusConfiguration>"#
    )
}

fn phantom_error(wires: &str) -> UltrasoundError {
    parse_device_set(&phantom_xml(wires), Path::new("test.xml")).unwrap_err()
}

#[test]
fn valid_test_phantom_parses() {
    let ds = parse_device_set(&phantom_xml(WIRES_OK), Path::new("test.xml")).unwrap();
    assert_eq!(ds.phantom.unwrap().patterns.len(), 2);
}

#[test]
fn two_wires_in_an_n() {
    let two = r#"
        <Wire Name="1" EndPointFront="20.0 0.0 5.0" EndPointBack="20.0 40.0 5.0" />
        <Wire Name="2" EndPointFront="40.0 0.0 5.0" EndPointBack="25.0 40.0 5.0" />"#;
    let err = phantom_error(two);
    match &err {
        UltrasoundError::InvalidPhantom {
            at,
            pattern,
            message,
        } => {
            assert_eq!(*pattern, 1);
            assert_eq!(at.line, Some(10));
            assert!(
                message.contains("3 wires") && message.contains("has 2"),
                "{message}"
            );
        }
        other => panic!("wrong error {other}"),
    }
    assert!(
        err.to_string()
            .starts_with("test.xml:10: phantom pattern 1"),
        "{err}"
    );
}

#[test]
fn non_parallel_outer_wires() {
    // Wire 3 tilted by atan(1/40) = 1.4°.
    let tilted = r#"
        <Wire Name="a" EndPointFront="20.0 0.0 5.0" EndPointBack="20.0 40.0 5.0" />
        <Wire Name="b" EndPointFront="40.0 0.0 5.0" EndPointBack="25.0 40.0 5.0" />
        <Wire Name="c" EndPointFront="45.0 0.0 5.0" EndPointBack="46.0 40.0 5.0" />"#;
    let err = phantom_error(tilted);
    assert!(
        matches!(err, UltrasoundError::InvalidPhantom { pattern: 1, .. }),
        "{err}"
    );
    assert!(
        err.to_string().contains("not parallel") && err.to_string().contains("1.43"),
        "{err}"
    );
}

#[test]
fn diagonal_out_of_plane_and_other_rules() {
    for (wires, needle) in [
        (
            r#"<Wire Name="a" EndPointFront="20 0 5" EndPointBack="20 40 5" />
               <Wire Name="b" EndPointFront="40 0 5" EndPointBack="25 40 6" />
               <Wire Name="c" EndPointFront="45 0 5" EndPointBack="45 40 5" />"#,
            "not in the plane",
        ),
        (
            r#"<Wire Name="a" EndPointFront="20 0 5" EndPointBack="20 40 5" />
               <Wire Name="b" EndPointFront="30 0 5" EndPointBack="30.5 40 5" />
               <Wire Name="c" EndPointFront="45 0 5" EndPointBack="45 40 5" />"#,
            "nearly parallel",
        ),
        (
            r#"<Wire Name="a" EndPointFront="20 0 5" EndPointBack="20 40 5" />
               <Wire Name="b" EndPointFront="40 0 5" EndPointBack="25 40 5" />
               <Wire Name="c" EndPointFront="20 0 5" EndPointBack="20 40 5" />"#,
            "mm apart",
        ),
        (
            r#"<Wire Name="a" EndPointFront="20 0 5" EndPointBack="20 0 5" />
               <Wire Name="b" EndPointFront="40 0 5" EndPointBack="25 40 5" />
               <Wire Name="c" EndPointFront="45 0 5" EndPointBack="45 40 5" />"#,
            "long",
        ),
    ] {
        let err = phantom_error(wires);
        assert!(
            matches!(err, UltrasoundError::InvalidPhantom { pattern: 1, .. }),
            "{err}"
        );
        assert!(err.to_string().contains(needle), "{needle}: {err}");
    }
}

#[test]
fn malformed_xml_and_values_name_the_line() {
    let bad_number = phantom_xml(&WIRES_OK.replace("25.0 40.0 10.0", "25.0 forty 10.0"));
    let err = parse_device_set(&bad_number, Path::new("p.xml")).unwrap_err();
    assert!(matches!(err, UltrasoundError::Config { .. }), "{err}");
    assert!(
        err.to_string().starts_with("p.xml:12:") && err.to_string().contains("EndPointBack"),
        "{err}"
    );

    let err = parse_device_set(
        "<PlusConfiguration>\n<Segmentation\n</PlusConfiguration>",
        Path::new("q.xml"),
    )
    .unwrap_err();
    assert!(
        matches!(err, UltrasoundError::Config { .. }) && err.to_string().starts_with("q.xml:3"),
        "{err}"
    );

    let err = parse_device_set("<Other/>", Path::new("r.xml")).unwrap_err();
    assert!(err.to_string().contains("PlusConfiguration"), "{err}");

    let seg = r#"<PlusConfiguration>
<Segmentation ApproximateSpacingMmPerPixel="0.1" ClipRectangleOrigin="27" />
</PlusConfiguration>"#;
    let err = parse_device_set(seg, Path::new("s.xml")).unwrap_err();
    assert!(
        err.to_string().starts_with("s.xml:2:") && err.to_string().contains("ClipRectangleOrigin"),
        "{err}"
    );

    let matrix = r#"<PlusConfiguration><CoordinateDefinitions>
<Transform From="A" To="B" Matrix="1 0 0 0 1 0 0 0 1" />
</CoordinateDefinitions></PlusConfiguration>"#;
    let err = parse_device_set(matrix, Path::new("t.xml")).unwrap_err();
    assert!(
        err.to_string().starts_with("t.xml:2:") && err.to_string().contains("16 numbers"),
        "{err}"
    );

    let pattern_type = phantom_xml(WIRES_OK).replacen(r#"Type="NWire""#, r#"Type="ZWire""#, 1);
    let err = parse_device_set(&pattern_type, Path::new("u.xml")).unwrap_err();
    assert!(matches!(err, UltrasoundError::Unsupported { .. }), "{err}");
}

/// PLUS's older layout (fCal 1.0 configs): `<NWire>` directly under `<Geometry>`, wires with `Id` and an optional
/// `Name`. The fCal 1.2 phantom rewritten that way reads as the same patterns, and its phantom TOML round-trips.
#[test]
fn older_nwire_layout_reads_as_the_same_phantom() {
    let Some(path) = lusar_testdata::data_file(
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
    ) else {
        return;
    };
    let text = std::fs::read_to_string(&path).unwrap();
    let current = parse_device_set(&text, &path).unwrap().phantom.unwrap();
    assert_eq!(text.matches("<Pattern Type=\"NWire\">").count(), 3);
    let mut id = 0;
    let older: String = text
        .replace("<Pattern Type=\"NWire\">", "<NWire>")
        .replace("</Pattern>", "</NWire>")
        .split("<Wire Name=")
        .enumerate()
        .map(|(i, part)| {
            if i == 0 {
                part.to_string()
            } else {
                id += 1;
                // every other wire without a Name, as the older configs allow
                if id % 2 == 0 {
                    let rest = &part[part[1..].find('"').unwrap() + 2..];
                    format!("<Wire Id=\"{id}\"{rest}")
                } else {
                    format!("<Wire Id=\"{id}\" Name={part}")
                }
            }
        })
        .collect();
    assert!(older.contains("<NWire>") && !older.contains("<Pattern"));
    let read = parse_device_set(&older, Path::new("older.xml"))
        .unwrap()
        .phantom
        .unwrap();
    assert_eq!(read.patterns.len(), current.patterns.len());
    for (a, b) in read.wires().zip(current.wires()) {
        assert_eq!((a.front, a.back), (b.front, b.back));
    }
    assert_eq!(read.patterns[0].wires[1].name, "wire 2");
    assert_eq!(
        read.patterns[0].wires[0].name,
        current.patterns[0].wires[0].name
    );
    let toml = lusar_ultrasound::config::phantom_toml::phantom_to_toml(&read);
    let again =
        lusar_ultrasound::config::phantom_toml::parse_phantom_toml(&toml, Path::new("older.toml"))
            .unwrap();
    // The TOML keeps names and end points (PLUS's wire ids are not part of it).
    let key = |p: &lusar_ultrasound::config::PhantomDefinition| {
        p.wires()
            .map(|w| (w.name.clone(), w.front, w.back))
            .collect::<Vec<_>>()
    };
    assert_eq!(key(&again), key(&read));
}
