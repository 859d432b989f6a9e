//! Seed inputs: small valid files of every format, from which the mutator starts.
//!
//! Three sources: files lusar itself wrote, committed under `crates/lusar-fuzz/seeds/` (made by the CLI on the
//! virtual lab, see `seeds/README.md`); files made here by lusar's own writers (sequences, OpenIGTLink messages,
//! PNG and JPEG images); and, when `LUSAR_DATA` names the shared data folder, the real files recorded by others
//! (PLUS configurations, OpenCV's calibration YAML and corner files, its JPEG images). Seeds that cannot be made are
//! left out; every target keeps at least its committed or generated seeds.

use std::path::PathBuf;

use lusar_ar::igtl::crc::crc64;
use lusar_ar::igtl::header::HEADER_SIZE;
use lusar_ar::igtl::{Content, Image, Message, ScalarType, Status, Timestamp, Transform};
use lusar_camera::formats::PointViews;
use lusar_ultrasound::sequence::FrameFields;
use lusar_ultrasound::{
    FrameTransform, HomogeneousMatrix, ImageStatus, PixelType, Sequence, TransformStatus,
    WriteOptions, write_sequence,
};
use lusar_vision::GreyImage;

/// Largest real data file taken as a seed (bytes): larger ones make every execution slow.
const MAX_SEED_BYTES: u64 = 64 * 1024;

/// Files under `$LUSAR_DATA` whose name ends with one of `suffixes`, in `folders`, up to `limit` of them.
fn shared_files(folders: &[&str], suffixes: &[&str], limit: usize) -> Vec<Vec<u8>> {
    let Some(root) = std::env::var_os("LUSAR_DATA").map(PathBuf::from) else {
        return Vec::new();
    };
    let mut paths = Vec::new();
    for folder in folders {
        let Ok(entries) = std::fs::read_dir(root.join(folder)) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            let small = e.metadata().is_ok_and(|m| m.len() <= MAX_SEED_BYTES);
            if small && suffixes.iter().any(|s| name.ends_with(s)) {
                paths.push(p);
            }
        }
    }
    paths.sort();
    paths
        .into_iter()
        .take(limit)
        .filter_map(|p| std::fs::read(p).ok())
        .collect()
}

fn sequence(frames: usize, pixel_type: PixelType) -> Option<Sequence> {
    let (w, h) = (8, 6);
    let mut seq = Sequence::new(w, h, pixel_type);
    for i in 0..frames {
        let image: Vec<u8> = (0..w * h * pixel_type.bytes())
            .map(|p| (p * 7 + i * 13) as u8)
            .collect();
        let mut fields = FrameFields {
            timestamp: Some(1.5 + i as f64),
            ..FrameFields::default()
        };
        fields.image_status = Some(ImageStatus::Ok);
        fields.transforms.insert(
            "ProbeToTracker".into(),
            FrameTransform {
                matrix: HomogeneousMatrix::IDENTITY,
                status: if i == 1 {
                    TransformStatus::NotOk("INVALID".into())
                } else {
                    TransformStatus::Ok
                },
            },
        );
        seq.push_frame(&image, fields).ok()?;
    }
    Some(seq)
}

/// Sequences written by lusar's writer to a scratch file and read back.
fn written_sequences(extension: &str) -> Vec<Vec<u8>> {
    let dir = std::env::temp_dir().join(format!("lusar-fuzz-seeds-{}", std::process::id()));
    if std::fs::create_dir_all(&dir).is_err() {
        return Vec::new();
    }
    let mut out = Vec::new();
    for (n, (frames, pixel_type, compress)) in [
        (3, PixelType::U8, false),
        (3, PixelType::U8, true),
        (2, PixelType::U16, false),
        (1, PixelType::U8, true),
    ]
    .into_iter()
    .enumerate()
    {
        let path = dir.join(format!("s{n}.{extension}"));
        let written = sequence(frames, pixel_type).is_some_and(|seq| {
            write_sequence(
                &path,
                &seq,
                &WriteOptions {
                    compress,
                    overwrite: true,
                },
            )
            .is_ok()
        });
        if written && let Ok(bytes) = std::fs::read(&path) {
            out.push(bytes);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    out
}

/// MetaImage seeds.
pub fn metaimage() -> Vec<Vec<u8>> {
    written_sequences("mha")
}

/// NRRD seeds.
pub fn nrrd() -> Vec<Vec<u8>> {
    written_sequences("nrrd")
}

/// PLUS configuration seeds.
pub fn plus_xml() -> Vec<Vec<u8>> {
    let mut s = vec![include_bytes!("../seeds/plus-xml/plus-config.xml").to_vec()];
    s.extend(shared_files(
        &["plus-fcal-1.2", "plus-segmentation"],
        &[
            "DeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
            "_FrameGrabber.xml",
        ],
        4,
    ));
    s
}

/// OpenCV and ROS YAML seeds.
pub fn opencv_yaml() -> Vec<Vec<u8>> {
    let mut s = vec![
        include_bytes!("../seeds/opencv-yaml/camera.yml").to_vec(),
        include_bytes!("../seeds/opencv-yaml/rig.yaml").to_vec(),
        include_bytes!("../seeds/opencv-yaml/ros_left.yaml").to_vec(),
    ];
    s.extend(shared_files(
        &["opencv-stereo/opencv-4.10-reference"],
        &[".yml"],
        2,
    ));
    s
}

/// lusar JSON record seeds.
pub fn calibration_json() -> Vec<Vec<u8>> {
    vec![
        include_bytes!("../seeds/calibration-json/camera.json").to_vec(),
        include_bytes!("../seeds/calibration-json/rig.json").to_vec(),
        include_bytes!("../seeds/calibration-json/us-calibration.json").to_vec(),
        include_bytes!("../seeds/calibration-json/phantom-registration.json").to_vec(),
        include_bytes!("../seeds/calibration-json/track.json").to_vec(),
        include_bytes!("../seeds/calibration-json/reconstruction.json").to_vec(),
    ]
}

/// Point file seeds: CSV views, the same as JSON, one view as OpenCV `x y` text, picked fiducials.
pub fn points() -> Vec<Vec<u8>> {
    let csv = include_bytes!("../seeds/points/two-views.csv").to_vec();
    let mut s = vec![
        csv.clone(),
        include_bytes!("../seeds/points/picked.csv").to_vec(),
    ];
    if let Ok(views) = PointViews::from_csv_str(&String::from_utf8_lossy(&csv), "seed.csv") {
        if let Ok(json) = views.to_json_string() {
            s.push(json.into_bytes());
        }
        if let Some(first) = views.views.first() {
            let txt: String = first
                .points
                .iter()
                .map(|p| format!("{:.6} {:.6}\n", p.image[0], p.image[1]))
                .collect();
            s.push(txt.into_bytes());
        }
    }
    s.push(
        b"{\"fiducials\": [{\"name\": \"F1\", \"left\": [248.5, 159.2], \"right\": [236.9, 158.2]}]}\n"
            .to_vec(),
    );
    s.extend(shared_files(
        &["opencv-stereo/opencv-4.10-reference/corners_left"],
        &[".txt"],
        2,
    ));
    s
}

/// Probe marker and fiducial TOML seeds.
pub fn marker_toml() -> Vec<Vec<u8>> {
    vec![
        include_bytes!("../seeds/marker-toml/probe.toml").to_vec(),
        include_bytes!("../seeds/marker-toml/fiducials.toml").to_vec(),
    ]
}

/// Phantom TOML seeds.
pub fn phantom_toml() -> Vec<Vec<u8>> {
    vec![include_bytes!("../seeds/phantom-toml/phantom.toml").to_vec()]
}

/// Apparatus and study TOML seeds.
pub fn apparatus_toml() -> Vec<Vec<u8>> {
    vec![
        include_bytes!("../seeds/apparatus-toml/apparatus.toml").to_vec(),
        include_bytes!("../seeds/apparatus-toml/study-split-b.toml").to_vec(),
    ]
}

/// OpenIGTLink seeds: every message kind lusar sends or answers, in header versions 1 and 2 (with metadata).
pub fn igtl() -> Vec<Vec<u8>> {
    let pose = nalgebra::Matrix4::new(
        0.0, -1.0, 0.0, 10.5, 1.0, 0.0, 0.0, -3.25, 0.0, 0.0, 1.0, 120.0, 0.0, 0.0, 0.0, 1.0,
    );
    let pixels: Vec<u8> = (0..6 * 4).map(|i| (i * 11) as u8).collect();
    let contents = vec![
        Content::Transform(Transform::from_matrix(&pose)),
        Content::Image(Image::from_ijk_to_world(
            6,
            4,
            ScalarType::U8,
            pixels,
            &pose,
        )),
        Content::Status(Status {
            code: 1,
            subcode: 0,
            error_name: String::new(),
            message: "tracking".into(),
        }),
        Content::Get("IMAGE".into()),
        Content::Start("TDATA".into(), vec![0, 0, 0, 50]),
        Content::Stop("TDATA".into()),
        Content::Rts("TDATA".into(), vec![0]),
    ];
    let mut out = Vec::new();
    for content in contents {
        for version in [
            lusar_ar::igtl::HEADER_VERSION_1,
            lusar_ar::igtl::HEADER_VERSION_2,
        ] {
            let mut m = Message::new(
                "ProbeToReference",
                Timestamp::from_secs_f64(12.5),
                content.clone(),
            );
            m.version = version;
            if version == lusar_ar::igtl::HEADER_VERSION_2 {
                m.message_id = 7;
                m.metadata = vec![("TransformStatus".into(), "OK".into())];
            }
            if let Ok(bytes) = m.encode() {
                out.push(bytes);
            }
        }
    }
    // Two messages back to back, as on a stream.
    if out.len() >= 2 {
        let two = [out[0].clone(), out[1].clone()].concat();
        out.push(two);
    }
    out
}

/// Rewrites an OpenIGTLink message's `BODY_SIZE` and CRC-64 to match the bytes after its header.
pub fn fix_igtl(data: &mut [u8]) {
    if data.len() < HEADER_SIZE {
        return;
    }
    let body_len = (data.len() - HEADER_SIZE) as u64;
    let crc = crc64(&data[HEADER_SIZE..]);
    data[42..50].copy_from_slice(&body_len.to_be_bytes());
    data[50..58].copy_from_slice(&crc.to_be_bytes());
}

/// CRC-32 (ISO-HDLC, PNG's), bitwise.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            let mask = (crc & 1).wrapping_neg();
            crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
        }
    }
    !crc
}

/// Rewrites every complete PNG chunk's CRC-32 so that mutated chunks reach the decoder behind the checksum test.
pub fn fix_png(data: &mut [u8]) {
    let mut at = 8;
    while at + 12 <= data.len() {
        let len = u32::from_be_bytes([data[at], data[at + 1], data[at + 2], data[at + 3]]) as usize;
        let Some(end) = (at + 8).checked_add(len) else {
            return;
        };
        if end + 4 > data.len() {
            return;
        }
        let crc = crc32(&data[at + 4..end]);
        data[end..end + 4].copy_from_slice(&crc.to_be_bytes());
        at = end + 4;
    }
}

/// A small checkerboard with a gradient (grey).
fn board_pixels(w: u32, h: u32) -> Vec<u8> {
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let dark = ((x / 6) + (y / 6)) % 2 == 0;
            if dark {
                30 + (x % 7) as u8
            } else {
                200 - (y % 9) as u8
            }
        })
        .collect()
}

/// PNG seeds: grey (lusar's writer), RGB and 16-bit grey (the `image` crate's encoder).
pub fn png() -> Vec<Vec<u8>> {
    use image::ImageEncoder;
    let (w, h) = (30, 24);
    let grey = board_pixels(w, h);
    let mut s = Vec::new();
    if let Ok(img) = GreyImage::from_raw(w, h, grey.clone())
        && let Ok(bytes) = img.encode_png()
    {
        s.push(bytes);
    }
    let rgb: Vec<u8> = grey.iter().flat_map(|&g| [g, g / 2, 255 - g]).collect();
    let mut out = Vec::new();
    if image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&rgb, w, h, image::ExtendedColorType::Rgb8)
        .is_ok()
    {
        s.push(out);
    }
    let wide: Vec<u8> = grey.iter().flat_map(|&g| [g, 0x5a]).collect();
    let mut out = Vec::new();
    if image::codecs::png::PngEncoder::new(&mut out)
        .write_image(&wide, w, h, image::ExtendedColorType::L16)
        .is_ok()
    {
        s.push(out);
    }
    s
}

/// JPEG seeds: grey and colour baseline files from the `image` crate's encoder, and OpenCV's sample images.
pub fn jpeg() -> Vec<Vec<u8>> {
    let (w, h) = (32, 24);
    let grey = board_pixels(w, h);
    let rgb: Vec<u8> = grey.iter().flat_map(|&g| [g, g / 2, 255 - g]).collect();
    let mut s = Vec::new();
    for (pixels, kind) in [
        (&grey, image::ExtendedColorType::L8),
        (&rgb, image::ExtendedColorType::Rgb8),
    ] {
        let mut out = Vec::new();
        let mut enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 80);
        if enc.encode(pixels, w, h, kind).is_ok() {
            s.push(out);
        }
    }
    s.extend(shared_files(&["opencv-stereo"], &["left01.jpg"], 1));
    s
}
