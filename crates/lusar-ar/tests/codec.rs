//! Codec: round trips in both header versions, the wire layout against the spec, and garbage, oversized and
//! truncated input as typed errors (never a panic).

use lusar_ar::igtl::codec::{Limits, read_raw};
use lusar_ar::igtl::header::HEADER_SIZE;
use lusar_ar::igtl::message::{ScalarType, status_code};
use lusar_ar::igtl::{
    CodecError, Content, HEADER_VERSION_1, HEADER_VERSION_2, Image, Message, Status, Timestamp,
    Transform, read_message,
};
use nalgebra::{Matrix4, Rotation3, Translation3, Vector3};
use proptest::prelude::*;

fn pose() -> Matrix4<f64> {
    (Translation3::new(12.5, -30.25, 140.0)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), 0.3)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), -0.2))
    .to_homogeneous()
}

fn round_trip(m: &Message) -> Message {
    let bytes = m.encode().unwrap();
    read_message(&mut bytes.as_slice(), &Limits::default()).unwrap()
}

#[test]
fn transform_wire_layout_is_the_specs() {
    let m = pose();
    let msg = Message::new(
        "ProbeToReference",
        Timestamp(0),
        Content::Transform(Transform::from_matrix(&m)),
    );
    let bytes = msg.encode().unwrap();
    assert_eq!(bytes.len(), HEADER_SIZE + 48);
    assert_eq!(&bytes[42..50], &48u64.to_be_bytes());
    let f = |i: usize| {
        let o = HEADER_SIZE + 4 * i;
        f32::from_be_bytes(bytes[o..o + 4].try_into().unwrap())
    };
    // R11 R21 R31 (first column), ..., then TX TY TZ.
    assert_eq!(f(0), m[(0, 0)] as f32);
    assert_eq!(f(1), m[(1, 0)] as f32);
    assert_eq!(f(3), m[(0, 1)] as f32);
    assert_eq!(f(9), 12.5);
    assert_eq!(f(10), -30.25);
    assert_eq!(f(11), 140.0);
    let back = round_trip(&msg);
    let Content::Transform(t) = back.content else {
        panic!("{back:?}")
    };
    assert!((t.matrix() - m).abs().max() < 1e-4);
}

#[test]
fn image_round_trip_keeps_pixels_and_placement() {
    let ijk_to_world =
        pose() * Matrix4::from_diagonal(&nalgebra::Vector4::new(0.2, 0.25, 0.225, 1.0));
    let pixels: Vec<u8> = (0..7 * 5).map(|i| i as u8).collect();
    let img = Image::from_ijk_to_world(7, 5, ScalarType::U8, pixels.clone(), &ijk_to_world);
    // The centre sent is pixel ((7 - 1) / 2, (5 - 1) / 2, 0).
    let centre = ijk_to_world * nalgebra::Vector4::new(3.0, 2.0, 0.0, 1.0);
    assert!((f64::from(img.matrix[9]) - centre.x).abs() < 1e-4);
    for version in [HEADER_VERSION_1, HEADER_VERSION_2] {
        let mut msg = Message::new("Image", Timestamp(7 << 32), Content::Image(img.clone()));
        msg.version = version;
        let bytes = msg.encode().unwrap();
        let extra = if version == HEADER_VERSION_2 {
            12 + 2
        } else {
            0
        };
        assert_eq!(bytes.len(), HEADER_SIZE + 72 + 35 + extra);
        let back = round_trip(&msg);
        assert_eq!(back.version, version);
        let Content::Image(got) = &back.content else {
            panic!("{back:?}")
        };
        assert_eq!(got.pixels, pixels);
        assert_eq!(got.size, [7, 5, 1]);
        assert!((got.ijk_to_world() - ijk_to_world).abs().max() < 1e-3);
    }
}

#[test]
fn v3_metadata_and_message_id_round_trip() {
    let mut msg = Message::new(
        "Dev",
        Timestamp::from_secs_f64(1.5),
        Content::Status(Status {
            code: status_code::OK,
            subcode: -3,
            error_name: "E".into(),
            message: "fine".into(),
        }),
    );
    msg.version = HEADER_VERSION_2;
    msg.message_id = 42;
    msg.metadata = vec![
        ("TransformStatus".into(), "OK".into()),
        ("Unit".into(), "millimètre".into()),
    ];
    assert_eq!(round_trip(&msg), msg);
    // Version 1 carries no metadata.
    msg.version = HEADER_VERSION_1;
    let back = round_trip(&msg);
    assert!(back.metadata.is_empty() && back.message_id == 0);
    assert_eq!(back.content, msg.content);
}

#[test]
fn queries_round_trip_by_their_prefix() {
    for content in [
        Content::Get("TRANS".into()),
        Content::Start("TDATA".into(), vec![0, 0, 0, 50]),
        Content::Stop("IMAGE".into()),
        Content::Rts("IMAGE".into(), vec![0]),
        Content::Other("POINT".into(), vec![1, 2, 3]),
    ] {
        let msg = Message::new("", Timestamp(0), content);
        assert_eq!(round_trip(&msg), msg);
    }
}

#[test]
fn bad_crc_is_typed_and_leaves_the_stream_in_step() {
    let a = Message::new("A", Timestamp(0), Content::Get("STATUS".into()));
    let b = Message::new(
        "B",
        Timestamp(0),
        Content::Transform(Transform::from_matrix(&pose())),
    );
    let mut bytes = b.encode().unwrap();
    bytes[HEADER_SIZE + 5] ^= 0x10;
    bytes.extend(a.encode().unwrap());
    let mut r = bytes.as_slice();
    let e = read_message(&mut r, &Limits::default()).unwrap_err();
    assert!(matches!(e, CodecError::CrcMismatch { .. }), "{e}");
    assert!(e.stream_in_step());
    assert_eq!(read_message(&mut r, &Limits::default()).unwrap(), a);
    assert!(matches!(
        read_message(&mut r, &Limits::default()),
        Err(CodecError::Closed)
    ));
}

#[test]
fn oversized_truncated_and_garbage_inputs_are_typed_errors() {
    let img = Image::from_ijk_to_world(
        100,
        100,
        ScalarType::U8,
        vec![0; 10_000],
        &Matrix4::identity(),
    );
    let bytes = Message::new("Image", Timestamp(0), Content::Image(img))
        .encode()
        .unwrap();
    let small = Limits {
        max_body_bytes: 1000,
    };
    assert!(matches!(
        read_raw(&mut bytes.as_slice(), &small),
        Err(CodecError::TooLarge {
            size: 10_072,
            max: 1000
        })
    ));
    // A header claiming 2^63 bytes is refused before anything is allocated.
    let mut huge = bytes[..HEADER_SIZE].to_vec();
    huge[42..50].copy_from_slice(&(1u64 << 63).to_be_bytes());
    assert!(matches!(
        read_raw(&mut huge.as_slice(), &Limits::default()),
        Err(CodecError::TooLarge { .. })
    ));
    for cut in [1, 30, HEADER_SIZE - 1] {
        let e = read_raw(&mut &bytes[..cut], &Limits::default()).unwrap_err();
        assert!(
            matches!(e, CodecError::Truncated { part: "header", .. }),
            "{e}"
        );
        assert!(!e.stream_in_step());
    }
    let e = read_raw(&mut &bytes[..HEADER_SIZE + 500], &Limits::default()).unwrap_err();
    assert!(
        matches!(
            e,
            CodecError::Truncated {
                part: "body",
                got: 500,
                ..
            }
        ),
        "{e}"
    );
    let garbage = b"GET / HTTP/1.1\r\nHost: localhost\r\n\r\nxxxxxxxxxxxxxxxxxxxxxxxxxxxx";
    let e = read_raw(&mut garbage.as_slice(), &Limits::default()).unwrap_err();
    assert!(matches!(e, CodecError::UnsupportedVersion(_)), "{e}");
    // A well-framed TRANSFORM of the wrong size and an IMAGE whose pixel count disagrees with its header.
    let short = Message::new(
        "T",
        Timestamp(0),
        Content::Other("TRANSFORM".into(), vec![0; 40]),
    );
    let e = read_message(&mut short.encode().unwrap().as_slice(), &Limits::default()).unwrap_err();
    assert!(
        matches!(e, CodecError::BadContent { .. }) && e.stream_in_step(),
        "{e}"
    );
    let mut body = bytes[HEADER_SIZE..].to_vec();
    body.truncate(body.len() - 1);
    let lying = Message::new("I", Timestamp(0), Content::Other("IMAGE".into(), body));
    let e = read_message(&mut lying.encode().unwrap().as_slice(), &Limits::default()).unwrap_err();
    assert!(matches!(e, CodecError::BadContent { .. }), "{e}");
}

#[test]
fn v3_extended_header_that_lies_is_typed() {
    let mut msg = Message::new("D", Timestamp(0), Content::Get("STATUS".into()));
    msg.version = HEADER_VERSION_2;
    msg.metadata = vec![("k".into(), "v".into())];
    let good = msg.encode().unwrap();
    // METADATA_SIZE larger than the body.
    let mut body = good[HEADER_SIZE..].to_vec();
    body[4..8].copy_from_slice(&1000u32.to_be_bytes());
    let mut lie = Message::new("D", Timestamp(0), Content::Other("GET_STATUS".into(), body));
    lie.version = HEADER_VERSION_1;
    let mut bytes = lie.encode().unwrap();
    bytes[1] = 2; // claim header version 2 (the CRC covers the body only)
    let e = read_message(&mut bytes.as_slice(), &Limits::default()).unwrap_err();
    assert!(matches!(e, CodecError::BadExtended(_)), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Any bytes: a typed error or a message, never a panic.
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let _ = read_message(&mut bytes.as_slice(), &Limits { max_body_bytes: 4096 });
    }

    /// A valid header over a random body: decoding the body never panics, whatever the type.
    #[test]
    fn random_bodies_never_panic(
        body in proptest::collection::vec(any::<u8>(), 0..200),
        type_index in 0usize..6,
        v2 in any::<bool>(),
    ) {
        let type_name = ["TRANSFORM", "IMAGE", "STATUS", "GET_IMAGE", "STT_TDATA", "XYZ"][type_index];
        let mut m = Message::new("d", Timestamp(0), Content::Other(type_name.into(), body));
        m.version = HEADER_VERSION_1;
        let mut bytes = m.encode().unwrap();
        if v2 {
            bytes[1] = 2;
        }
        let _ = read_message(&mut bytes.as_slice(), &Limits::default());
    }

    /// Transforms round-trip to f32 precision in both versions.
    #[test]
    fn transforms_round_trip(values in proptest::array::uniform12(-1e4f32..1e4), v2 in any::<bool>()) {
        let mut m = Message::new("X", Timestamp(5), Content::Transform(Transform { values }));
        m.version = if v2 { HEADER_VERSION_2 } else { HEADER_VERSION_1 };
        prop_assert_eq!(round_trip(&m), m);
    }
}
