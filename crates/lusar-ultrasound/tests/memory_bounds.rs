//! Decompression bombs: a header cannot make the reader allocate more than the data it declares, and data that
//! expands past the declared size is stopped. Memory is measured as the process's peak resident set (Linux),
//! reset before each read, so this binary holds a single test.

use std::io::Write;
use std::path::{Path, PathBuf};

use flate2::Compression;
use flate2::write::ZlibEncoder;
use lusar_ultrasound::sequence::{FrameFields, PixelType};
use lusar_ultrasound::{
    ReadOptions, Sequence, UltrasoundError, WriteOptions, read_sequence_with, write_sequence,
};

/// Peak resident set (bytes) since the last reset, or `None` off Linux.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resets the peak resident set to the current one (Linux ≥ 4.0); `false` if that is not possible.
fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// How much the peak resident set grew while `f` ran (`None` if it cannot be measured here). On Linux the
/// measurement is required: a kernel or sandbox that refuses it fails the test rather than skipping its memory half.
fn rss_growth<T>(f: impl FnOnce() -> T) -> (T, Option<u64>) {
    let reset = reset_peak();
    let before = if reset { peak_rss() } else { None };
    let out = f();
    let after = peak_rss();
    let growth = before.zip(after).map(|(b, a)| a.saturating_sub(b));
    if cfg!(target_os = "linux") {
        assert!(
            reset && growth.is_some(),
            "peak RSS cannot be measured (/proc/self/clear_refs writable: {reset}, VmHWM readable: {})",
            after.is_some()
        );
    }
    (out, growth)
}

fn one_frame_mha(dir: &Path) -> (String, Vec<u8>) {
    let mut seq = Sequence::new(8, 6, PixelType::U8);
    seq.push_frame(&[7u8; 48], FrameFields::default()).unwrap();
    let p = dir.join("one.mha");
    write_sequence(&p, &seq, &WriteOptions::default()).unwrap();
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

fn write(dir: &Path, name: &str, header: &str, data: &[u8]) -> PathBuf {
    let p = dir.join(name);
    let mut b = header.as_bytes().to_vec();
    b.extend_from_slice(data);
    std::fs::write(&p, b).unwrap();
    p
}

const MIB: u64 = 1 << 20;

#[test]
fn decompression_bombs_are_refused_with_bounded_memory() {
    let dir = lusar_testdata::scratch("bombs");
    let (header, data) = one_frame_mha(&dir);
    let opts = ReadOptions::default();

    // The control: the measurement sees a 64 MiB buffer that is written (so that it is resident), so the bounds
    // below measure something.
    let ((), control) = rss_growth(|| {
        let buf = vec![1u8; 64 * MIB as usize];
        std::hint::black_box(&buf);
    });
    println!("64 MiB control: peak RSS grew {control:?} bytes");
    if cfg!(target_os = "linux") {
        assert!(
            control.is_some_and(|g| g >= 60 * MIB),
            "control grew {control:?}"
        );
    }

    // A tiny file claiming 4e15 bytes: over the limit, refused before allocating.
    let h = header.replace("DimSize = 8 6 1", "DimSize = 200000 200000 100000");
    let p = write(&dir, "huge.mha", &h, &data);
    let (res, growth) = rss_growth(|| read_sequence_with(&p, &opts));
    let err = res.unwrap_err();
    assert!(matches!(err, UltrasoundError::TooLarge { .. }), "{err}");
    assert!(err.to_string().contains("huge.mha"), "{err}");
    println!("huge DimSize: peak RSS grew {growth:?} bytes");
    assert!(growth.is_none_or(|g| g < 16 * MIB));

    // 1 GB, under the limit, but ~60 compressed bytes cannot expand to it (deflate's 1032:1 bound).
    let h = header.replace("DimSize = 8 6 1", "DimSize = 10000 10000 10");
    let p = write(&dir, "big.mha", &h, &data);
    let err = read_sequence_with(&p, &opts).unwrap_err();
    assert!(
        matches!(err, UltrasoundError::DataSizeMismatch { .. }),
        "{err}"
    );
    assert!(err.to_string().contains("expand to at most"), "{err}");

    // Dimensions whose product overflows u64.
    let h = header.replace("DimSize = 8 6 1", "DimSize = 18446744073709551615 2 1");
    let p = write(&dir, "overflow.mha", &h, &data);
    let err = read_sequence_with(&p, &opts).unwrap_err();
    assert!(
        matches!(
            err,
            UltrasoundError::TooLarge {
                bytes: u64::MAX,
                ..
            }
        ),
        "{err}"
    );

    // A zlib stream of 256 MiB of zeros (~250 KiB compressed) under a header declaring one 8x6 frame:
    // decompression stops one byte past the 48 declared bytes.
    let mut enc = ZlibEncoder::new(Vec::new(), Compression::default());
    let zeros = vec![0u8; 1 << 16];
    for _ in 0..4096 {
        enc.write_all(&zeros).unwrap();
    }
    let bomb = enc.finish().unwrap();
    let h: String = header
        .lines()
        .map(|l| {
            if l.starts_with("CompressedDataSize") {
                format!("CompressedDataSize = {}\n", bomb.len())
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let p = write(&dir, "expand.mha", &h, &bomb);
    let (res, growth) = rss_growth(|| read_sequence_with(&p, &opts));
    let err = res.unwrap_err();
    assert!(
        matches!(err, UltrasoundError::DataSizeMismatch { .. }),
        "{err}"
    );
    assert!(err.to_string().contains("expands to more"), "{err}");
    println!("256 MiB zlib bomb: peak RSS grew {growth:?} bytes");
    assert!(
        growth.is_none_or(|g| g < 16 * MIB),
        "peak RSS grew {growth:?}"
    );
}
