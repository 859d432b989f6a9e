//! The fuzz targets: one per input format lusar reads, each calling the parsers the CLI calls on that format's
//! bytes.
//!
//! A target's `run` must never panic, hang or allocate without bound, whatever the bytes: every failure is an
//! `Err` the CLI turns into a one-line message. Parsers that take text get the bytes decoded as lossy UTF-8 (the CLI
//! refuses non-UTF-8 text files before parsing; lossy decoding gets more of the fuzzer's inputs past that door).
//! Where a parse succeeds and the record has a writer, the record is written again: the writer must not panic on
//! anything the reader accepts.

use std::io::Cursor;
use std::path::Path;

use lusar_ar::igtl::{Header, Limits, Message, read_message};
use lusar_camera::formats::{BoardSpec, PointViews};
use lusar_camera::{CalibratedCamera, CalibratedRig, CameraModel, RosCameraInfo, StereoRig};
use lusar_experiments::StudyConfig;
use lusar_sim::Apparatus;
use lusar_tracking::{PhantomRegistration, TrackedSequence};
use lusar_ultrasound::point_target::ReconstructionRecord;
use lusar_ultrasound::{ReadOptions, SequenceFormat, UsCalibrationRecord, read_sequence_bytes};
use lusar_vision::GreyImage;

use crate::seeds;

/// The name parsers put in their errors for the fuzzer's inputs.
const SOURCE: &str = "fuzz-input";

/// One fuzz target.
#[derive(Debug, Clone, Copy)]
pub struct Target {
    /// Its name on the command line.
    pub name: &'static str,
    /// What it exercises.
    pub about: &'static str,
    /// Tokens of the format the mutator inserts.
    pub dictionary: &'static [&'static [u8]],
    /// Repairs a checksum after mutation (applied to half the inputs), so the parser behind it is reached.
    pub fix_up: Option<fn(&mut [u8])>,
    /// The seed inputs.
    pub seeds: fn() -> Vec<Vec<u8>>,
    /// Runs the parsers on one input: true when one of them accepted it. A panic is a finding.
    pub run: fn(&[u8]) -> bool,
}

/// Every target, in the order a campaign runs them.
pub const TARGETS: &[Target] = &[
    Target {
        name: "metaimage",
        about: "PLUS MetaImage sequences (.mha, inline data, raw and zlib)",
        dictionary: &[
            b"ObjectType = Image\n",
            b"NDims = 3\n",
            b"DimSize = ",
            b"ElementType = MET_UCHAR\n",
            b"ElementType = MET_SHORT\n",
            b"ElementNumberOfChannels = 3\n",
            b"CompressedData = True\n",
            b"CompressedDataSize = ",
            b"BinaryDataByteOrderMSB = True\n",
            b"ElementDataFile = LOCAL\n",
            b"UltrasoundImageOrientation = MF\n",
            b"Seq_Frame0000_",
            b"Seq_Frame9999_ImageStatus = OK\n",
            b"TransformStatus = INVALID\n",
            b"Transform = 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n",
            b"Timestamp = ",
        ],
        fix_up: None,
        seeds: seeds::metaimage,
        run: run_metaimage,
    },
    Target {
        name: "nrrd",
        about: "NRRD sequences (.nrrd, inline data, raw and gzip)",
        dictionary: &[
            b"NRRD0004\n",
            b"NRRD0005\n",
            b"type: unsigned char\n",
            b"type: short\n",
            b"dimension: 3\n",
            b"sizes: ",
            b"encoding: raw\n",
            b"encoding: gzip\n",
            b"endian: big\n",
            b"kinds: domain domain list\n",
            b"space dimension: 3\n",
            b"data file: ",
            b"Seq_Frame0000_",
            b":=",
            b"\n\n",
        ],
        fix_up: None,
        seeds: seeds::nrrd,
        run: run_nrrd,
    },
    Target {
        name: "plus-xml",
        about: "PLUS device-set configurations (phantom definition, segmentation, coordinate definitions)",
        dictionary: &[
            b"<PlusConfiguration>",
            b"</PlusConfiguration>",
            b"<PhantomDefinition>",
            b"<Geometry>",
            b"<Pattern Type=\"NWire\">",
            b"<Wire Name=\"1:E3_e3\" EndPointFront=\"30.0 0.0 20.0\" EndPointBack=\"30.0 40.0 20.0\" />",
            b"<Segmentation ",
            b"ApproximateSpacingMmPerPixel=\"",
            b"<Transform From=\"Phantom\" To=\"Reference\" Matrix=\"1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\" />",
            b"<!--",
            b"-->",
            b"<![CDATA[",
            b"]]>",
            b"&amp;",
            b"&#x",
            b"/>",
            b"=\"",
        ],
        fix_up: None,
        seeds: seeds::plus_xml,
        run: run_plus_xml,
    },
    Target {
        name: "opencv-yaml",
        about: "OpenCV FileStorage YAML cameras and rigs, ROS camera_info YAML",
        dictionary: &[
            b"%YAML:1.0\n---\n",
            b"!!opencv-matrix\n",
            b"   rows: 3\n",
            b"   cols: 3\n",
            b"   dt: d\n",
            b"   data: [ ",
            b"camera_matrix:",
            b"distortion_coefficients:",
            b"image_width: ",
            b"&anchor",
            b"*anchor",
            b"<<: ",
            b"- ",
            b"{ ",
            b" }",
            b"'",
            b"\"",
        ],
        fix_up: None,
        seeds: seeds::opencv_yaml,
        run: run_opencv_yaml,
    },
    Target {
        name: "calibration-json",
        about: "lusar's JSON records: camera and rig calibrations, ultrasound calibration, phantom registration, tracked sequences, reconstructions",
        dictionary: &[
            b"\"format\": ",
            b"\"version\": 1",
            b"\"version\": 2",
            b"null",
            b"true",
            b"[",
            b"]",
            b"{",
            b"}",
            b"\"\\u0000\"",
            b"\"\\ud800\"",
            b"1e999",
            b"-0.0",
        ],
        fix_up: None,
        seeds: seeds::calibration_json,
        run: run_calibration_json,
    },
    Target {
        name: "points",
        about: "point files: lusar JSON and CSV views, OpenCV x y text, picked fiducials (CSV, JSON)",
        dictionary: &[
            b"view,id,board_x,board_y,board_z,u,v\n",
            b"name,left_u,left_v,right_u,right_v\n",
            b"# comment\n",
            b",",
            b",,",
            b"\"",
            b"\r\n",
        ],
        fix_up: None,
        seeds: seeds::points,
        run: run_points,
    },
    Target {
        name: "marker-toml",
        about: "probe marker and phantom fiducial models (TOML)",
        dictionary: &[
            b"[[face]]\n",
            b"[[fiducial]]\n",
            b"cols = ",
            b"rows = ",
            b"square = ",
            b"origin = [",
            b"= [0.0, 0.0, 0.0]\n",
            b"\"\"\"",
            b"'''",
            b"inf",
            b"nan",
        ],
        fix_up: None,
        seeds: seeds::marker_toml,
        run: run_marker_toml,
    },
    Target {
        name: "phantom-toml",
        about: "N-wire phantom definitions (TOML)",
        dictionary: &[
            b"[[wire]]\n",
            b"front = [",
            b"back = [",
            b"name = ",
            b"[[layer]]\n",
            b"inf",
            b"nan",
        ],
        fix_up: None,
        seeds: seeds::phantom_toml,
        run: run_phantom_toml,
    },
    Target {
        name: "apparatus-toml",
        about: "virtual-lab apparatus and study configurations (TOML)",
        dictionary: &[
            b"[board]\n",
            b"views = ",
            b"[rig.narrow]\n",
            b"[protocol]\n",
            b"trials = ",
            b"seed = ",
            b"width = ",
            b"height = ",
            b"k1 = ",
            b"inf",
            b"nan",
        ],
        fix_up: None,
        seeds: seeds::apparatus_toml,
        run: run_apparatus_toml,
    },
    Target {
        name: "igtl",
        about: "OpenIGTLink messages (v1, v2/v3 with metadata): header, TRANSFORM, IMAGE, STATUS, queries",
        dictionary: &[
            b"TRANSFORM\0\0\0",
            b"IMAGE\0\0\0\0\0\0\0",
            b"STATUS\0\0\0\0\0\0",
            b"GET_IMAGE\0\0\0",
            b"STT_TDATA\0\0\0",
            b"\0\x01",
            b"\0\x02",
            b"\0\x03",
        ],
        fix_up: Some(seeds::fix_igtl),
        seeds: seeds::igtl,
        run: run_igtl,
    },
    Target {
        name: "image-png",
        about: "PNG images as the CLI decodes them (grey, RGB, palette, 16-bit)",
        dictionary: &[b"IHDR", b"IDAT", b"PLTE", b"tRNS", b"IEND", b"acTL"],
        fix_up: Some(seeds::fix_png),
        seeds: seeds::png,
        run: run_image,
    },
    Target {
        name: "image-jpeg",
        about: "JPEG images as the CLI decodes them (strict: a truncated or lying file is an error)",
        dictionary: &[
            b"\xff\xd8",
            b"\xff\xc0",
            b"\xff\xc2",
            b"\xff\xc4",
            b"\xff\xdb",
            b"\xff\xda",
            b"\xff\xdd",
            b"\xff\xd9",
            b"\xff\x00",
        ],
        fix_up: None,
        seeds: seeds::jpeg,
        run: run_image,
    },
];

/// The target called `name`.
pub fn find(name: &str) -> Option<&'static Target> {
    TARGETS.iter().find(|t| t.name == name)
}

fn text(data: &[u8]) -> std::borrow::Cow<'_, str> {
    String::from_utf8_lossy(data)
}

fn source() -> &'static Path {
    Path::new(SOURCE)
}

fn run_metaimage(data: &[u8]) -> bool {
    read_sequence_bytes(data, SequenceFormat::MetaImage, &ReadOptions::default()).is_ok()
}

fn run_nrrd(data: &[u8]) -> bool {
    read_sequence_bytes(data, SequenceFormat::Nrrd, &ReadOptions::default()).is_ok()
}

fn run_plus_xml(data: &[u8]) -> bool {
    lusar_ultrasound::config::parse_device_set(&text(data), source()).is_ok()
}

fn run_opencv_yaml(data: &[u8]) -> bool {
    let t = text(data);
    let mut accepted = false;
    if let Ok(c) = CalibratedCamera::from_opencv_yaml_str(&t, source()) {
        let _ = c.to_opencv_yaml_string();
        accepted = true;
    }
    if let Ok(r) = CalibratedRig::from_opencv_yaml_str(&t, source()) {
        let _ = r.to_opencv_yaml_string();
        accepted = true;
    }
    accepted |= CameraModel::from_opencv_yaml_str(&t, source()).is_ok();
    accepted |= StereoRig::from_opencv_yaml_str(&t, source()).is_ok();
    accepted | RosCameraInfo::from_yaml_str(&t, source()).is_ok()
}

fn run_calibration_json(data: &[u8]) -> bool {
    let t = text(data);
    let mut accepted = false;
    if let Ok(c) = CalibratedCamera::from_json_str(&t, source()) {
        let _ = c.to_json_string();
        accepted = true;
    }
    if let Ok(r) = CalibratedRig::from_json_str(&t, source()) {
        let _ = r.to_json_string();
        accepted = true;
    }
    if let Ok(r) = UsCalibrationRecord::from_json_str(&t, source()) {
        let _ = r.to_json_string();
        accepted = true;
    }
    if let Ok(r) = PhantomRegistration::from_json_str(&t, source()) {
        let _ = r.to_json_string();
        accepted = true;
    }
    if let Ok(r) = TrackedSequence::from_json_str(&t, source()) {
        let _ = r.to_json_string();
        accepted = true;
    }
    if let Ok(r) = ReconstructionRecord::from_json_str(&t, source()) {
        let _ = r.to_json_string();
        accepted = true;
    }
    accepted
}

fn run_points(data: &[u8]) -> bool {
    let t = text(data);
    let mut accepted = false;
    if let Ok(p) = PointViews::from_json_str(&t, source()) {
        let _ = p.to_csv_string();
        accepted = true;
    }
    if let Ok(p) = PointViews::from_csv_str(&t, source()) {
        let _ = p.to_json_string();
        accepted = true;
    }
    for (cols, rows) in [(9, 6), (7, 9)] {
        if let Ok(board) = BoardSpec::new(cols, rows) {
            accepted |= PointViews::view_from_opencv_txt_str(&t, source(), "v", &board).is_ok();
        }
    }
    accepted |= lusar_tracking::phantom_registration::parse_picked_csv(&t, source()).is_ok();
    accepted | lusar_tracking::phantom_registration::parse_picked_json(&t, source()).is_ok()
}

fn run_marker_toml(data: &[u8]) -> bool {
    let t = text(data);
    let probe = lusar_models::marker_toml::parse_probe_marker(&t, source()).is_ok();
    probe | lusar_models::marker_toml::parse_phantom_fiducials(&t, source()).is_ok()
}

fn run_phantom_toml(data: &[u8]) -> bool {
    lusar_ultrasound::config::phantom_toml::parse_phantom_toml(&text(data), source()).is_ok()
}

fn run_apparatus_toml(data: &[u8]) -> bool {
    let t = text(data);
    let apparatus = Apparatus::from_toml_str(&t, source()).is_ok();
    apparatus | StudyConfig::from_toml_str(&t, source()).is_ok()
}

fn run_igtl(data: &[u8]) -> bool {
    use lusar_ar::igtl::header::HEADER_SIZE;
    let mut accepted = false;
    // As the server and client read a stream: a header, then the body it announces (capped).
    let mut cursor = Cursor::new(data);
    while let Ok(m) = read_message(&mut cursor, &Limits::default()) {
        let _ = m.encode();
        accepted = true;
    }
    // As a caller holding one whole message.
    if let Some(head) = data.get(..HEADER_SIZE)
        && let Ok(head) = <&[u8; HEADER_SIZE]>::try_from(head)
        && let Ok(h) = Header::decode(head)
    {
        accepted |= Message::decode(&h, &data[HEADER_SIZE..]).is_ok();
    }
    accepted
}

fn run_image(data: &[u8]) -> bool {
    GreyImage::decode(data).is_ok()
}
