//! Write → read gives the same sequence, byte for byte and field for field, in all four encodings.

use std::collections::BTreeMap;

use lusar_ultrasound::sequence::{
    FrameFields, FrameTransform, ImageStatus, PixelType, TransformStatus,
};
use lusar_ultrasound::{
    HomogeneousMatrix, ReadOptions, Sequence, SequenceFormat, UltrasoundError, WriteOptions,
    read_sequence, read_sequence_bytes, write_sequence,
};

/// A small sequence exercising every kind of field: transforms with OK / INVALID / unrecorded status, odd
/// floating-point values, timestamps, image status, other frame fields and global fields.
pub fn synthetic(pixel_type: PixelType, frames: usize) -> Sequence {
    let (w, h) = (13, 7);
    let mut seq = Sequence::new(w, h, pixel_type);
    seq.set_spacing_mm([0.078, 0.0781234567891]).unwrap();
    seq.set_image_orientation(Some("MFA".to_string()));
    seq.fields_mut()
        .insert("AnatomicalOrientation".into(), "RAI".into());
    seq.fields_mut()
        .insert("UltrasoundImageType".into(), "BRIGHTNESS".into());
    seq.fields_mut().insert("Offset".into(), "0 0 0".into());
    let mut state = 12345u64;
    for i in 0..frames {
        let mut image = vec![0u8; w * h * pixel_type.bytes()];
        for b in &mut image {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *b = (state >> 56) as u8;
        }
        let mut m = HomogeneousMatrix::IDENTITY;
        m.rows[0][3] = 264.765 + i as f64 * 0.1;
        m.rows[1][2] = 1.0 / 3.0;
        m.rows[2][0] = -1e-7 * i as f64;
        let mut transforms = BTreeMap::new();
        transforms.insert(
            "ProbeToTracker".to_string(),
            FrameTransform {
                matrix: m,
                status: TransformStatus::Ok,
            },
        );
        transforms.insert(
            "StylusToTracker".to_string(),
            FrameTransform {
                matrix: HomogeneousMatrix::IDENTITY,
                status: TransformStatus::NotOk("INVALID".into()),
            },
        );
        transforms.insert(
            "ToolToTracker".to_string(),
            FrameTransform {
                matrix: m,
                status: TransformStatus::Unrecorded,
            },
        );
        let mut other = BTreeMap::new();
        other.insert("FrameNumber".to_string(), format!("{}", 1000 + i));
        other.insert("UnfilteredTimestamp".to_string(), format!("{}.25", 400 + i));
        let fields = FrameFields {
            timestamp: Some(425.398686 + i as f64 * 0.078123),
            image_status: Some(if i == 1 {
                ImageStatus::Invalid
            } else {
                ImageStatus::Ok
            }),
            transforms,
            other,
        };
        seq.push_frame(&image, fields).unwrap();
    }
    seq
}

fn round_trip(seq: &Sequence, name: &str, compress: bool) -> Sequence {
    let dir = lusar_testdata::scratch(&format!("rt-{name}-{compress}"));
    let path = dir.join(name);
    write_sequence(
        &path,
        seq,
        &WriteOptions {
            compress,
            overwrite: false,
        },
    )
    .unwrap();
    let back = read_sequence(&path).unwrap();
    assert_eq!(back.source(), path.as_path());
    back
}

#[test]
fn all_four_encodings_round_trip_u8_and_u16() {
    for pixel_type in [PixelType::U8, PixelType::U16] {
        let seq = synthetic(pixel_type, 5);
        for (name, compress) in [
            ("a.mha", true),
            ("a.mha", false),
            ("a.igs.nrrd", true),
            ("a.nrrd", false),
        ] {
            let back = round_trip(&seq, name, compress);
            assert_eq!(back.pixels(), seq.pixels(), "{name} compress={compress}");
            assert_eq!(back.header(), seq.header(), "{name} compress={compress}");
            assert_eq!(back, seq);
        }
    }
}

#[test]
fn zero_and_one_frame_sequences_round_trip() {
    for frames in [0, 1] {
        let seq = synthetic(PixelType::U8, frames);
        for (name, compress) in [
            ("z.mha", true),
            ("z.nrrd", true),
            ("z.mha", false),
            ("z.nrrd", false),
        ] {
            assert_eq!(
                round_trip(&seq, name, compress),
                seq,
                "{frames} frames, {name}"
            );
        }
    }
}

#[test]
fn real_sequence_round_trips_through_both_formats() {
    let Some(path) =
        lusar_testdata::data_file("plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha")
    else {
        return;
    };
    let seq = read_sequence(&path).unwrap();
    for name in ["v.mha", "v.seq.nrrd"] {
        let back = round_trip(&seq, name, true);
        assert_eq!(back, seq, "{name}");
    }
}

#[test]
fn in_memory_bytes_read_like_files() {
    let seq = synthetic(PixelType::U8, 3);
    let dir = lusar_testdata::scratch("bytes");
    for (name, format) in [
        ("b.mha", SequenceFormat::MetaImage),
        ("b.nrrd", SequenceFormat::Nrrd),
    ] {
        let p = dir.join(name);
        write_sequence(&p, &seq, &WriteOptions::default()).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(
            read_sequence_bytes(&bytes, format, &ReadOptions::default()).unwrap(),
            seq
        );
    }
}

#[test]
fn never_overwrites_unless_asked() {
    let seq = synthetic(PixelType::U8, 2);
    let dir = lusar_testdata::scratch("overwrite");
    let path = dir.join("o.mha");
    std::fs::write(&path, b"precious").unwrap();
    let err = write_sequence(&path, &seq, &WriteOptions::default()).unwrap_err();
    assert!(matches!(err, UltrasoundError::Exists { .. }), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), b"precious");
    write_sequence(
        &path,
        &seq,
        &WriteOptions {
            compress: true,
            overwrite: true,
        },
    )
    .unwrap();
    assert_eq!(read_sequence(&path).unwrap(), seq);
    // No temporary files are left behind.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn detached_data_files_are_read() {
    let seq = synthetic(PixelType::U16, 3);
    let dir = lusar_testdata::scratch("detached");
    // .mhd + .zraw, made from an .mha written by the writer.
    let mha = dir.join("s.mha");
    write_sequence(&mha, &seq, &WriteOptions::default()).unwrap();
    let bytes = std::fs::read(&mha).unwrap();
    let marker = b"ElementDataFile = LOCAL\n";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .unwrap();
    let mut header = bytes[..at].to_vec();
    header.extend_from_slice(b"ElementDataFile = s.zraw\n");
    std::fs::write(dir.join("s.mhd"), &header).unwrap();
    std::fs::write(dir.join("s.zraw"), &bytes[at + marker.len()..]).unwrap();
    assert_eq!(read_sequence(dir.join("s.mhd")).unwrap(), seq);

    // .nhdr + .raw, big-endian 16-bit, written by hand.
    let nrrd = dir.join("s.nrrd");
    write_sequence(
        &nrrd,
        &seq,
        &WriteOptions {
            compress: false,
            overwrite: false,
        },
    )
    .unwrap();
    let bytes = std::fs::read(&nrrd).unwrap();
    let end = bytes.windows(2).position(|w| w == b"\n\n").unwrap();
    let text = String::from_utf8(bytes[..end + 1].to_vec()).unwrap();
    let text = text.replace("endian: little", "endian: big") + "data file: s.raw\n";
    std::fs::write(dir.join("s.nhdr"), text).unwrap();
    let mut data = bytes[end + 2..].to_vec();
    for pair in data.chunks_exact_mut(2) {
        pair.swap(0, 1);
    }
    std::fs::write(dir.join("s.raw"), data).unwrap();
    assert_eq!(read_sequence(dir.join("s.nhdr")).unwrap(), seq);
}

#[test]
fn writer_refuses_fields_that_would_not_read_back() {
    let dir = lusar_testdata::scratch("refuse");
    let mut seq = synthetic(PixelType::U8, 1);
    seq.fields_mut().insert("DimSize".into(), "1 2 3".into());
    assert!(matches!(
        write_sequence(dir.join("x.mha"), &seq, &WriteOptions::default()),
        Err(UltrasoundError::InvalidSequence(_))
    ));
    let mut seq = synthetic(PixelType::U8, 1);
    seq.fields_mut().insert("Bad\nKey".into(), "v".into());
    assert!(write_sequence(dir.join("y.nrrd"), &seq, &WriteOptions::default()).is_err());
    let mut seq = synthetic(PixelType::U8, 1);
    seq.frame_fields_mut(0)
        .unwrap()
        .other
        .insert("Timestamp".into(), "1".into());
    assert!(write_sequence(dir.join("z.mha"), &seq, &WriteOptions::default()).is_err());
    let mut seq = Sequence::new(2, 2, PixelType::U8);
    assert!(seq.push_frame(&[0u8; 3], FrameFields::default()).is_err());
    assert!(write_sequence(dir.join("w.png"), &seq, &WriteOptions::default()).is_err());
    assert!(!dir.join("x.mha").exists() && !dir.join("z.mha").exists());
}
