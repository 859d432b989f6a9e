//! Bad sequence files give typed errors naming the file, line and frame; never a panic, never unbounded memory.

use std::path::{Path, PathBuf};

use lusar_ultrasound::sequence::{FrameFields, PixelType};
use lusar_ultrasound::{
    ReadOptions, Sequence, SequenceFormat, UltrasoundError, WriteOptions, read_sequence,
    read_sequence_bytes, write_sequence,
};
use proptest::prelude::*;

// ---- Helpers ----

fn small_sequence(frames: usize) -> Sequence {
    let mut seq = Sequence::new(8, 6, PixelType::U8);
    for i in 0..frames {
        let image: Vec<u8> = (0..48).map(|p| (p * 7 + i * 13) as u8).collect();
        let mut fields = FrameFields {
            timestamp: Some(1.5 + i as f64),
            ..FrameFields::default()
        };
        fields.image_status = Some(lusar_ultrasound::ImageStatus::Ok);
        fields.transforms.insert(
            "ProbeToTracker".into(),
            lusar_ultrasound::FrameTransform {
                matrix: lusar_ultrasound::HomogeneousMatrix::IDENTITY,
                status: lusar_ultrasound::TransformStatus::Ok,
            },
        );
        seq.push_frame(&image, fields).unwrap();
    }
    seq
}

/// Header text and data bytes of `seq` written as `.mha`.
fn mha_parts(seq: &Sequence, compress: bool) -> (String, Vec<u8>) {
    let dir = lusar_testdata::scratch(&format!("parts-{compress}-{}", seq.frame_count()));
    let p = dir.join("s.mha");
    write_sequence(
        &p,
        seq,
        &WriteOptions {
            compress,
            overwrite: false,
        },
    )
    .unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let marker = b"ElementDataFile = LOCAL\n";
    let at = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .unwrap()
        + marker.len();
    (
        String::from_utf8(bytes[..at].to_vec()).unwrap(),
        bytes[at..].to_vec(),
    )
}

fn write_file(tag: &str, name: &str, header: &str, data: &[u8]) -> PathBuf {
    let p = lusar_testdata::scratch(tag).join(name);
    let mut bytes = header.as_bytes().to_vec();
    bytes.extend_from_slice(data);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn assert_names_file(err: &UltrasoundError, path: &Path) {
    let msg = err.to_string();
    assert!(
        msg.contains(&path.display().to_string()),
        "message does not name the file: {msg}"
    );
}

// ---- Truncation and corruption ----

#[test]
fn truncated_compressed_file() {
    let (header, data) = mha_parts(&small_sequence(3), true);
    let p = write_file("trunc", "t.mha", &header, &data[..data.len() / 2]);
    let err = read_sequence(&p).unwrap_err();
    assert!(matches!(err, UltrasoundError::Truncated { .. }), "{err}");
    assert_names_file(&err, &p);
}

#[test]
fn truncated_raw_file() {
    let (header, data) = mha_parts(&small_sequence(3), false);
    let p = write_file("trunc-raw", "t.mha", &header, &data[..data.len() - 1]);
    let err = read_sequence(&p).unwrap_err();
    assert!(
        matches!(
            err,
            UltrasoundError::Truncated {
                expected: 144,
                available: 143,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn truncated_header() {
    let (header, _) = mha_parts(&small_sequence(3), true);
    let p = write_file("trunc-h", "t.mha", &header[..header.len() / 2], b"");
    let err = read_sequence(&p).unwrap_err();
    assert!(
        matches!(
            err,
            UltrasoundError::MissingField { .. } | UltrasoundError::Header { .. }
        ),
        "{err}"
    );
    assert_names_file(&err, &p);
}

#[test]
fn corrupted_zlib_stream() {
    let seq = small_sequence(3);
    let (header, mut data) = mha_parts(&seq, true);
    // Past the 2-byte zlib header: break the deflate data itself.
    for b in &mut data[2..] {
        *b ^= 0x5a;
    }
    let p = write_file("corrupt", "c.mha", &header, &data);
    let err = read_sequence(&p).unwrap_err();
    assert!(
        matches!(
            err,
            UltrasoundError::Corrupt { .. } | UltrasoundError::DataSizeMismatch { .. }
        ),
        "{err}"
    );
    assert_names_file(&err, &p);
    // A wrong checksum alone is also caught.
    let (header, mut data) = mha_parts(&seq, true);
    let n = data.len();
    data[n - 1] ^= 0xff;
    let p = write_file("corrupt-adler", "c.mha", &header, &data);
    let err = read_sequence(&p).unwrap_err();
    assert!(matches!(err, UltrasoundError::Corrupt { .. }), "{err}");
}

// ---- Sizes that disagree ----

#[test]
fn dimsize_disagreeing_with_the_data() {
    for compress in [true, false] {
        let (header, data) = mha_parts(&small_sequence(3), compress);
        for (claimed, tag) in [("8 6 4", "more"), ("8 6 2", "fewer")] {
            // Frame 2's fields go too, so that only the pixel data disagrees.
            let h: String = header
                .replace("DimSize = 8 6 3", &format!("DimSize = {claimed}"))
                .lines()
                .filter(|l| tag == "more" || !l.starts_with("Seq_Frame0002_"))
                .map(|l| format!("{l}\n"))
                .collect();
            let p = write_file(&format!("dims-{tag}-{compress}"), "d.mha", &h, &data);
            let err = read_sequence_with_same_fields_off(&p);
            assert!(
                matches!(
                    err,
                    UltrasoundError::DataSizeMismatch { .. } | UltrasoundError::Truncated { .. }
                ),
                "{claimed} compress={compress}: {err}"
            );
            assert_names_file(&err, &p);
        }
    }
}

fn read_sequence_with_same_fields_off(p: &Path) -> UltrasoundError {
    let opts = ReadOptions {
        require_same_fields: false,
        ..ReadOptions::default()
    };
    lusar_ultrasound::read_sequence_with(p, &opts).unwrap_err()
}

#[test]
fn frame_fields_beyond_dimsize() {
    let (header, data) = mha_parts(&small_sequence(3), false);
    let h = header.replace("DimSize = 8 6 3", "DimSize = 8 6 2");
    let p = write_file("beyond", "b.mha", &h, &data[..96]);
    let err = read_sequence(&p).unwrap_err();
    assert!(matches!(err, UltrasoundError::Header { .. }), "{err}");
    assert!(err.to_string().contains("frame 2"), "{err}");
}

#[test]
fn read_limit_is_honoured() {
    let (header, data) = mha_parts(&small_sequence(3), true);
    let p = write_file("limit", "l.mha", &header, &data);
    let opts = ReadOptions {
        max_pixel_bytes: 100,
        ..ReadOptions::default()
    };
    let err = lusar_ultrasound::read_sequence_with(&p, &opts).unwrap_err();
    assert!(
        matches!(
            err,
            UltrasoundError::TooLarge {
                bytes: 144,
                limit: 100,
                ..
            }
        ),
        "{err}"
    );
}

// ---- Malformed fields ----

fn line_of(header: &str, needle: &str) -> usize {
    header.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn missing_transform_status_in_one_frame() {
    let (header, data) = mha_parts(&small_sequence(4), true);
    let h: String = header
        .lines()
        .filter(|l| !l.starts_with("Seq_Frame0002_ProbeToTrackerTransformStatus"))
        .map(|l| format!("{l}\n"))
        .collect();
    let p = write_file("no-status", "m.mha", &h, &data);
    let err = read_sequence(&p).unwrap_err();
    match &err {
        UltrasoundError::MissingFrameField { frame, field, .. } => {
            assert_eq!(*frame, 2);
            assert_eq!(field, "ProbeToTrackerTransformStatus");
        }
        other => panic!("wrong error {other}"),
    }
    assert!(err.to_string().contains("frame 2"), "{err}");
    assert_names_file(&err, &p);
}

#[test]
fn missing_timestamp_in_one_frame() {
    let (header, data) = mha_parts(&small_sequence(4), true);
    let h: String = header
        .lines()
        .filter(|l| !l.starts_with("Seq_Frame0003_Timestamp"))
        .map(|l| format!("{l}\n"))
        .collect();
    let p = write_file("no-ts", "m.mha", &h, &data);
    let err = read_sequence(&p).unwrap_err();
    assert!(
        matches!(err, UltrasoundError::MissingFrameField { frame: 3, .. }),
        "{err}"
    );
}

#[test]
fn nan_and_short_transforms() {
    let (header, data) = mha_parts(&small_sequence(3), true);
    let key = "Seq_Frame0001_ProbeToTrackerTransform =";
    for (bad, needle) in [
        ("1 0 0 0 0 1 0 0 0 0 1 0 0 0 nan 1", "not finite"),
        ("1 0 0 0 0 1 0 0 0 0 1 0 0 0 1", "16 numbers"),
    ] {
        let h: String = header
            .lines()
            .map(|l| {
                if l.starts_with(key) {
                    format!("{key} {bad}\n")
                } else {
                    format!("{l}\n")
                }
            })
            .collect();
        let p = write_file("nan", "n.mha", &h, &data);
        let err = read_sequence(&p).unwrap_err();
        let line = line_of(&h, key);
        match &err {
            UltrasoundError::FrameField {
                at,
                frame,
                field,
                message,
            } => {
                assert_eq!(*frame, 1);
                assert_eq!(field, "ProbeToTrackerTransform");
                assert_eq!(at.line, Some(line));
                assert!(message.contains(needle), "{message}");
            }
            other => panic!("wrong error {other}"),
        }
        let msg = err.to_string();
        assert!(
            msg.contains(&format!("n.mha:{line}")) && msg.contains("frame 1"),
            "{msg}"
        );
    }
}

#[test]
fn malformed_header_lines() {
    let (header, data) = mha_parts(&small_sequence(2), true);
    for (from, to, want_line_of) in [
        (
            "NDims = 3\n",
            "NDims = 3\nthis line has no equals sign\n",
            "this line",
        ),
        (
            "ElementType = MET_UCHAR",
            "ElementType = MET_FLOAT",
            "MET_FLOAT",
        ),
        (
            "Seq_Frame0001_Timestamp = 2.5",
            "Seq_Frame0001_Timestamp = soon",
            "soon",
        ),
        (
            "Seq_Frame0001_ImageStatus = OK",
            "Seq_Frame0001_ImageStatus = MAYBE",
            "MAYBE",
        ),
        (
            "Seq_Frame0001_Timestamp",
            "Seq_FrameX1_Timestamp",
            "Seq_FrameX1",
        ),
        ("DimSize = 8 6 2", "DimSize = 8 six 2", "six"),
        ("NDims = 3", "NDims = 3\nNDims = 3", "NDims = 3\nNDims"),
    ] {
        assert!(header.contains(from), "{from}");
        let h = header.replacen(from, to, 1);
        let p = write_file("malformed", "h.mha", &h, &data);
        let err = read_sequence(&p).unwrap_err();
        let line = line_of(&h, want_line_of.lines().last().unwrap())
            + usize::from(want_line_of.contains('\n') && want_line_of.starts_with("NDims"));
        let msg = err.to_string();
        assert!(msg.contains(&format!("h.mha:{line}")), "{to}: {msg}");
    }
}

#[test]
fn nrrd_specific_errors() {
    let seq = small_sequence(2);
    let dir = lusar_testdata::scratch("nrrd-bad");
    let p = dir.join("s.nrrd");
    write_sequence(
        &p,
        &seq,
        &WriteOptions {
            compress: false,
            overwrite: false,
        },
    )
    .unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let opts = ReadOptions::default();
    let read = |b: &[u8]| read_sequence_bytes(b, SequenceFormat::Nrrd, &opts);
    // Not NRRD.
    let err = read(b"MRRD0004\n").unwrap_err();
    assert!(
        matches!(err, UltrasoundError::Header { .. }) && err.to_string().contains("<memory>:1"),
        "{err}"
    );
    // Unknown encoding, pixel type.
    let end = bytes.windows(2).position(|w| w == b"\n\n").unwrap();
    let (head, data) = (
        String::from_utf8(bytes[..end + 2].to_vec()).unwrap(),
        &bytes[end + 2..],
    );
    let with = |from: &str, to: &str| [head.replace(from, to).as_bytes(), data].concat();
    let err = read(&with("encoding: raw", "encoding: bzip2")).unwrap_err();
    assert!(matches!(err, UltrasoundError::Unsupported { .. }), "{err}");
    let err = read(&with("type: uint8", "type: float")).unwrap_err();
    assert!(matches!(err, UltrasoundError::Unsupported { .. }), "{err}");
    // A 3-D volume.
    let err = read(&with(
        "kinds: domain domain list",
        "kinds: domain domain domain",
    ))
    .unwrap_err();
    assert!(matches!(err, UltrasoundError::Unsupported { .. }), "{err}");
    // Sizes disagreeing with the data.
    let lenient = ReadOptions {
        require_same_fields: false,
        ..ReadOptions::default()
    };
    let err = read_sequence_bytes(
        &with("sizes: 8 6 2", "sizes: 8 6 3"),
        SequenceFormat::Nrrd,
        &lenient,
    )
    .unwrap_err();
    assert!(matches!(err, UltrasoundError::Truncated { .. }), "{err}");
    // Header without the blank line.
    let err = read(&bytes[..end + 1]).unwrap_err();
    assert!(matches!(err, UltrasoundError::MissingField { .. }), "{err}");
}

// ---- Random damage never panics ----

/// The four encodings of `small_sequence(3)` as bytes, written once per test binary.
fn valid_files() -> &'static [(Vec<u8>, SequenceFormat)] {
    static FILES: std::sync::OnceLock<Vec<(Vec<u8>, SequenceFormat)>> = std::sync::OnceLock::new();
    FILES.get_or_init(write_valid_files)
}

fn write_valid_files() -> Vec<(Vec<u8>, SequenceFormat)> {
    let seq = small_sequence(3);
    let dir = lusar_testdata::scratch("fuzz-src");
    let mut out = Vec::new();
    for (name, compress, format) in [
        ("a.mha", true, SequenceFormat::MetaImage),
        ("b.mha", false, SequenceFormat::MetaImage),
        ("c.nrrd", true, SequenceFormat::Nrrd),
        ("d.nrrd", false, SequenceFormat::Nrrd),
    ] {
        let p = dir.join(name);
        write_sequence(
            &p,
            &seq,
            &WriteOptions {
                compress,
                overwrite: false,
            },
        )
        .unwrap();
        out.push((std::fs::read(&p).unwrap(), format));
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_mutations_never_panic(
        which in 0usize..4,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in proptest::option::of(any::<prop::sample::Index>()),
    ) {
        let (original, format) = &valid_files()[which];
        let mut bytes = original.clone();
        for (i, b) in edits {
            let at = i.index(bytes.len());
            bytes[at] = b;
        }
        if let Some(c) = cut {
            bytes.truncate(c.index(bytes.len()));
        }
        let res = read_sequence_bytes(&bytes, *format, &ReadOptions::default());
        // An edit may write the byte that was there: then the file is the valid one and must read.
        if bytes == *original {
            prop_assert!(res.is_ok(), "the unmutated file was refused: {:?}", res.err());
        }
        if let Ok(seq) = res {
            prop_assert_eq!(seq.pixels().len(), seq.frame_count() * seq.width() * seq.height() * seq.pixel_type().bytes());
        }
    }
}

/// The control of `random_mutations_never_panic`: each of its four files, unmutated, reads back to the sequence it
/// was written from (a reader that refused everything would pass the fuzz test alone).
#[test]
fn unmutated_fuzz_sources_read_back() {
    let seq = small_sequence(3);
    for (bytes, format) in valid_files() {
        let back = read_sequence_bytes(bytes, *format, &ReadOptions::default())
            .unwrap_or_else(|e| panic!("{format:?}: {e}"));
        assert_eq!(back.frame_count(), 3, "{format:?}");
        assert_eq!((back.width(), back.height()), (8, 6), "{format:?}");
        assert_eq!(back.pixels(), seq.pixels(), "{format:?}");
        for i in 0..3 {
            assert_eq!(
                back.frame(i).unwrap().fields,
                seq.frame(i).unwrap().fields,
                "{format:?} frame {i}"
            );
        }
    }
}
