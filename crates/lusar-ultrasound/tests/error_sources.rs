//! Errors keep their cause: an error built from another one (the XML parser's, a geometric refusal, a decoder's, a
//! group's calibration) has it as `std::error::Error::source()`, of its original type, while the one-line message
//! still names the place and ends with the cause's text.

use std::error::Error as _;
use std::path::Path;

use lusar_geometry::GeometryError;
use lusar_ultrasound::calibration::{WirePoint, reproducibility};
use lusar_ultrasound::config::parse_device_set;
use lusar_ultrasound::sequence::{FrameFields, PixelType};
use lusar_ultrasound::{
    FrameTransform, HomogeneousMatrix, Sequence, TransformStatus, UltrasoundError, WriteOptions,
    read_sequence, write_sequence,
};
use nalgebra::{Point2, Point3};

/// A matrix that is not rigid: it scales by 2.
const SCALED: HomogeneousMatrix = HomogeneousMatrix {
    rows: [
        [2.0, 0.0, 0.0, 1.0],
        [0.0, 2.0, 0.0, 2.0],
        [0.0, 0.0, 2.0, 3.0],
        [0.0, 0.0, 0.0, 1.0],
    ],
};

/// The error's source, which must exist and be a `T`; the message must end with the source's text.
fn cause<T: std::error::Error + 'static>(err: &UltrasoundError) -> &T {
    let source = err
        .source()
        .unwrap_or_else(|| panic!("no source kept: {err}"));
    assert!(
        err.to_string().ends_with(&source.to_string()),
        "message {err:?} does not show its cause {source}"
    );
    source
        .downcast_ref::<T>()
        .unwrap_or_else(|| panic!("source of {err} is not a {}", std::any::type_name::<T>()))
}

#[test]
fn xml_syntax_error_keeps_the_parser_error() {
    let err = parse_device_set(
        "<PlusConfiguration>\n<Segmentation\n</PlusConfiguration>",
        Path::new("q.xml"),
    )
    .unwrap_err();
    assert!(matches!(err, UltrasoundError::Config { .. }), "{err}");
    assert!(
        err.to_string()
            .starts_with("q.xml:3: not well-formed XML: "),
        "{err}"
    );
    let xml: &roxmltree::Error = cause(&err);
    assert_eq!(xml.pos().row, 3);
}

#[test]
fn config_transform_not_rigid_keeps_the_geometry_error() {
    let rows: Vec<String> = SCALED
        .rows
        .iter()
        .flatten()
        .map(|v| v.to_string())
        .collect();
    let text = format!(
        "<PlusConfiguration><CoordinateDefinitions>\n<Transform From=\"Image\" To=\"Probe\" Matrix=\"{}\" />\n\
         </CoordinateDefinitions></PlusConfiguration>",
        rows.join(" ")
    );
    let path = Path::new("c.xml");
    let ds = parse_device_set(&text, path).unwrap();
    let err = ds.coordinates.rigid("probe_from_image", path).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("c.xml:2: transform ImageToProbe: not rigid: "),
        "{err}"
    );
    let _: &GeometryError = cause(&err);
}

#[test]
fn frame_transform_not_rigid_keeps_the_geometry_error() {
    let mut seq = Sequence::new(2, 2, PixelType::U8);
    let mut fields = FrameFields::default();
    fields.transforms.insert(
        "ProbeToTracker".into(),
        FrameTransform {
            matrix: SCALED,
            status: TransformStatus::Ok,
        },
    );
    seq.push_frame(&[0, 1, 2, 3], fields).unwrap();
    let err = seq
        .frame(0)
        .unwrap()
        .rigid_transform("ProbeToTracker")
        .unwrap_err();
    assert!(
        matches!(err, UltrasoundError::TransformNotRigid { frame: 0, .. }),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("frame 0: transform `ProbeToTracker`: not a rigid transform: "),
        "{err}"
    );
    let _: &GeometryError = cause(&err);

    // A refusal with no underlying error (the status) is a `Transform` with no source.
    let mut seq = Sequence::new(2, 2, PixelType::U8);
    let mut fields = FrameFields::default();
    fields.transforms.insert(
        "ProbeToTracker".into(),
        FrameTransform {
            matrix: HomogeneousMatrix::IDENTITY,
            status: TransformStatus::Unrecorded,
        },
    );
    seq.push_frame(&[0, 1, 2, 3], fields).unwrap();
    let err = seq
        .frame(0)
        .unwrap()
        .rigid_transform("ProbeToTracker")
        .unwrap_err();
    assert!(matches!(err, UltrasoundError::Transform { .. }), "{err}");
    assert!(err.source().is_none(), "{err}");
}

#[test]
fn corrupt_stream_keeps_the_decoder_error() {
    let mut seq = Sequence::new(8, 6, PixelType::U8);
    let image: Vec<u8> = (0..48).map(|p| (p * 7) as u8).collect();
    seq.push_frame(&image, FrameFields::default()).unwrap();
    let path = lusar_testdata::scratch("error-sources-corrupt").join("c.mha");
    write_sequence(
        &path,
        &seq,
        &WriteOptions {
            compress: true,
            overwrite: false,
        },
    )
    .unwrap();
    // The last byte is the end of the zlib checksum: flipping it leaves the deflate data valid but the stream wrong.
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    bytes[n - 1] ^= 0xff;
    std::fs::write(&path, bytes).unwrap();
    let err = read_sequence(&path).unwrap_err();
    assert!(matches!(err, UltrasoundError::Corrupt { .. }), "{err}");
    assert!(
        err.to_string()
            .contains("corrupt compressed pixel data: zlib stream: "),
        "{err}"
    );
    let io: &std::io::Error = cause(&err);
    assert!(
        matches!(
            io.kind(),
            std::io::ErrorKind::InvalidData | std::io::ErrorKind::InvalidInput
        ),
        "{io}"
    );
}

#[test]
fn failed_group_keeps_the_calibration_error() {
    let points: Vec<WirePoint> = (0..4)
        .map(|frame| WirePoint {
            frame,
            pattern: 0,
            image_px: Point2::new(1.0, 2.0),
            probe_mm: Point3::new(1.0, 2.0, 3.0),
        })
        .collect();
    let err = reproducibility(&points, 2, 10.0, 10.0, |_| {
        Err(UltrasoundError::Calibration("too few points".into()))
    })
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "ultrasound calibration: group 0 of 2: ultrasound calibration: too few points"
    );
    let inner: &UltrasoundError = cause(&err);
    assert!(
        matches!(inner, UltrasoundError::Calibration(m) if m == "too few points"),
        "{inner}"
    );
}
