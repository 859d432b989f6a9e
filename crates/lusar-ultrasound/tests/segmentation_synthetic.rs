//! Synthetic fCal-like frames with echoes at known positions: the pixel convention, the labelling order, and the
//! diagnostic picture.

use std::path::Path;

use lusar_ultrasound::config::parse_device_set;
use lusar_ultrasound::segmentation::diagnostic::{encode_png_rgb, render_diagnostic};
use lusar_ultrasound::segmentation::{SegmentationConfig, Segmenter, write_diagnostic_png};

const W: usize = 820;
const H: usize = 616;

/// The fCal 1.2 phantom (3 N patterns, planes 5 mm apart).
fn phantom() -> lusar_ultrasound::config::PhantomDefinition {
    let xml = r#"<PlusConfiguration version="2.1"><PhantomDefinition><Geometry>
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
      <Pattern Type="NWire">
        <Wire Name="7:E4_e4" EndPointFront="20.0 0.0 0.0" EndPointBack="20.0 40.0 0.0" />
        <Wire Name="8:J4_f4" EndPointFront="45.0 0.0 0.0" EndPointBack="25.0 40.0 0.0" />
        <Wire Name="9:K4_k4" EndPointFront="50.0 0.0 0.0" EndPointBack="50.0 40.0 0.0" />
      </Pattern>
    </Geometry></PhantomDefinition></PlusConfiguration>"#;
    parse_device_set(xml, Path::new("<test>"))
        .unwrap()
        .phantom
        .unwrap()
}

/// Adds a Gaussian blob (sigma 2.5 px, peak 220, cut at 9 px) centred at `c`; symmetric about `c` when `c` is a
/// pixel centre or lies half-way between pixel centres.
fn blob(image: &mut [u8], c: [f64; 2]) {
    let (x0, y0) = (c[0].floor() as i64, c[1].floor() as i64);
    for y in y0 - 10..=y0 + 11 {
        for x in x0 - 10..=x0 + 11 {
            let (dx, dy) = (x as f64 - c[0], y as f64 - c[1]);
            let r2 = dx * dx + dy * dy;
            if r2 <= 81.0 {
                let v = (220.0 * (-r2 / (2.0 * 2.5 * 2.5)).exp()).round() as u8;
                let p = &mut image[y as usize * W + x as usize];
                *p = (*p).max(v);
            }
        }
    }
}

/// Echo positions of the three patterns, listed top to bottom, each right to left (wires 1, 2, 3); the
/// wire-1-to-wire-3 lengths are 25 and 30 mm at 0.078 mm/px, the lines 5 mm (64 px) apart.
fn truth() -> [[[f64; 2]; 3]; 3] {
    [
        [[590.0, 250.0], [450.5, 247.0], [270.0, 243.5]],
        [[600.0, 314.0], [400.0, 310.0], [215.5, 306.0]],
        [[598.0, 378.5], [420.0, 375.0], [213.0, 371.0]],
    ]
}

#[test]
fn echoes_are_found_at_their_centres_and_labelled_in_plus_order() {
    let mut image = vec![0u8; W * H];
    // Shuffled drawing order: the labels must come from the geometry, not the order of appearance.
    let t = truth();
    for &(p, w) in &[
        (2, 1),
        (0, 2),
        (1, 0),
        (0, 0),
        (2, 2),
        (1, 2),
        (0, 1),
        (2, 0),
        (1, 1),
    ] {
        blob(&mut image, t[p][w]);
    }
    // A speck (removed by the disc opening) and a streak (removed by the 0° bar top-hat).
    image[200 * W + 400] = 255;
    for x in 100..300 {
        image[500 * W + x] = 180;
        image[501 * W + x] = 180;
    }
    let mut s = Segmenter::with_config(SegmentationConfig::default(), &phantom()).unwrap();
    let r = s.segment(&image, W, H).unwrap();
    assert_eq!(r.candidates.len(), 9, "{:?}", r.candidates);
    let patterns = r.outcome.as_ref().unwrap();
    assert_eq!(patterns.len(), 3);
    for (k, pattern) in patterns.iter().enumerate() {
        assert_eq!(pattern.pattern, k);
        for (got, want) in pattern.points_px.iter().zip(&t[k]) {
            // Symmetric blobs: the intensity-weighted centroid is the centre, in the pixel-centre convention.
            assert!(
                (got[0] - want[0]).abs() < 1e-9 && (got[1] - want[1]).abs() < 1e-9,
                "{got:?} vs {want:?}"
            );
        }
    }
    assert_eq!(r.wire_points_px().len(), 9);

    // The diagnostic picture: frame-sized PNG, wire-1 circles red.
    let picture = render_diagnostic(&image, W, H, &r).unwrap();
    assert_eq!(
        (picture.width, picture.height, picture.rgb.len()),
        (W, H, W * H * 3)
    );
    let at = |x: usize, y: usize| {
        let i = (y * W + x) * 3;
        [picture.rgb[i], picture.rgb[i + 1], picture.rgb[i + 2]]
    };
    assert_eq!(at(590 + 6, 250), [255, 0, 0]); // wire 1 of pattern 1, circle of radius 6
    assert_eq!(at(400 + 6, 310), [0, 255, 0]); // wire 2 of pattern 2
    assert_eq!(at(0, 0), [0, 200, 0]); // success border
    let png = encode_png_rgb(&picture).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&png[12..16], b"IHDR");
    assert_eq!(
        u32::from_be_bytes([png[16], png[17], png[18], png[19]]),
        W as u32
    );
    assert_eq!(
        u32::from_be_bytes([png[20], png[21], png[22], png[23]]),
        H as u32
    );
    assert_eq!(&png[png.len() - 8..png.len() - 4], b"IEND");
    let dir = lusar_testdata::scratch("diagnostic");
    let path = dir.join("frame.png");
    write_diagnostic_png(&path, &image, W, H, &r).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), png);
}

#[test]
fn a_missing_echo_fails_with_a_reason_and_a_red_border() {
    let mut image = vec![0u8; W * H];
    let t = truth();
    for (p, pattern) in t.iter().enumerate() {
        for (w, &c) in pattern.iter().enumerate() {
            if (p, w) != (1, 1) {
                blob(&mut image, c);
            }
        }
    }
    let mut s = Segmenter::with_config(SegmentationConfig::default(), &phantom()).unwrap();
    let r = s.segment(&image, W, H).unwrap();
    assert_eq!(r.candidates.len(), 8);
    let failure = r.failure().unwrap();
    assert_eq!(r.lines.len(), 2);
    assert!(
        failure
            .to_string()
            .contains("2 candidate lines, the phantom has 3 patterns"),
        "{failure}"
    );
    let picture = render_diagnostic(&image, W, H, &r).unwrap();
    assert_eq!(&picture.rgb[..3], &[230, 0, 0]);
}
