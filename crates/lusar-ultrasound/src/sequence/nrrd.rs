//! NRRD (`.nrrd`, `.seq.nrrd`, `.igs.nrrd`, `.nhdr`) sequence files as PLUS writes them.
//!
//! # Format
//! The magic line `NRRD000N`, then lines that are comments (`# ...`), fields (`name: value`) or key/value pairs
//! (`key:=value`), then a blank line after which the data follows (unless `data file:` names a separate file,
//! relative to the header's directory). Fields used: `type` (`uint8`/`uchar`/`unsigned char`/`uint8_t`,
//! `uint16`/`ushort`/`unsigned short`/...), `dimension` (2, 3, or 4 with a third size of 1), `sizes` (`W H N`),
//! `kinds` (`domain domain list`), `endian`, `encoding` (`raw`, `gzip`/`gz`), `spacings` or `space directions`
//! (pixel spacing), `byte skip`/`line skip` (0 only). PLUS writes per-frame fields as key/value pairs
//! `Seq_FrameNNNN_<Name>:=<value>`, its image status as `Seq_FrameNNNN_Status` (read also as `ImageStatus`), and
//! the orientation as `ultrasound image orientation:=MFA`. Other fields and key/values are kept in
//! [`super::SequenceHeader::fields`]; `ultrasound image type` is kept as `UltrasoundImageType`, so that a file
//! converted from MetaImage and back keeps PLUS's names.
//!
//! The writer writes `spacings: sx sy nan` rather than `space directions`, so the space fields (`space`,
//! `space dimension`, `space origin`, `space directions`, `space units`, `measurement frame`) of a file read are
//! kept as custom fields but not written again.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use flate2::Compression;
use flate2::write::GzEncoder;

use super::frame::{IMAGE_STATUS_FIELD, NRRD_IMAGE_STATUS_FIELD};
use super::header::{
    DataLocation, FRAME_FIELD_PREFIX, FrameFieldCollector, LineReader, MAX_FRAMES, ParsedHeader,
    PixelEncoding, check_writable, parse_list,
};
use super::metaimage::{clip_line, write_frame_fields};
use super::{PixelType, ReadOptions, Sequence};
use crate::error::{Location, Result, UltrasoundError};

/// NRRD fields that describe the data layout: read into the header's typed fields, written by the writer.
pub(crate) const LAYOUT_FIELDS: &[&str] = &[
    "type",
    "dimension",
    "sizes",
    "kinds",
    "endian",
    "encoding",
    "data file",
    "datafile",
    "spacings",
    "byte skip",
    "byteskip",
    "line skip",
    "lineskip",
];

/// NRRD space fields: kept as custom fields on reading, not written (the writer writes `spacings`).
pub(crate) const SPACE_FIELDS: &[&str] = &[
    "space",
    "space dimension",
    "space origin",
    "space directions",
    "space units",
    "measurement frame",
];

/// The key/value PLUS uses for the image orientation in NRRD.
const ORIENTATION_KEY: &str = "ultrasound image orientation";
/// The key/value PLUS uses for the image type in NRRD, and the MetaImage field name it is kept as.
const IMAGE_TYPE_KEY: (&str, &str) = ("ultrasound image type", "UltrasoundImageType");

/// Reads an NRRD header up to the blank line (or the end of a detached header).
pub(crate) fn parse_header<R: BufRead>(
    lines: &mut LineReader<'_, R>,
    path: &Path,
    options: &ReadOptions,
) -> Result<ParsedHeader> {
    let magic = lines.next_line()?.unwrap_or_default();
    if !magic.starts_with("NRRD000") {
        return Err(lines.error(format!(
            "not an NRRD file: the first line is `{}`, not NRRD000N",
            clip_line(&magic)
        )));
    }
    // field name (lower case) -> (line, value)
    let mut layout: BTreeMap<String, (usize, String)> = BTreeMap::new();
    let mut fields: BTreeMap<String, String> = BTreeMap::new();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut collector = FrameFieldCollector::default();
    let mut ended_by_blank = false;
    while let Some(line) = lines.next_line()? {
        if line.is_empty() {
            ended_by_blank = true;
            break;
        }
        if line.starts_with('#') {
            continue;
        }
        let (key, value, is_key_value) = if let Some((k, v)) = line.split_once(":=") {
            (k.trim(), v.trim(), true)
        } else if let Some((k, v)) = line.split_once(": ") {
            (k.trim(), v.trim(), false)
        } else if let Some(k) = line.strip_suffix(':') {
            (k.trim(), "", false)
        } else {
            return Err(lines.error(format!(
                "expected `field: value` or `key:=value`, got `{}`",
                clip_line(&line)
            )));
        };
        if key.is_empty() {
            return Err(lines.error("empty field name".to_string()));
        }
        if is_key_value && collector.offer(key, value, lines.line, path)? {
            continue;
        }
        let name = if is_key_value {
            key.to_string()
        } else {
            key.to_ascii_lowercase()
        };
        if let Some(first) = seen.insert(name.clone(), lines.line) {
            return Err(lines.error(format!("`{key}` is repeated (first on line {first})")));
        }
        let is_layout = if is_key_value {
            name == ORIENTATION_KEY
        } else {
            LAYOUT_FIELDS.contains(&name.as_str())
        };
        if is_layout {
            layout.insert(name, (lines.line, value.to_string()));
        } else if is_key_value && name == IMAGE_TYPE_KEY.0 {
            fields.insert(IMAGE_TYPE_KEY.1.to_string(), value.to_string());
        } else {
            fields.insert(key.to_string(), value.to_string());
        }
    }

    let err = |line: usize, message: String| UltrasoundError::Header {
        at: Location::line(path, line),
        message,
    };
    let unsupported = |line: usize, what: String| UltrasoundError::Unsupported {
        at: Location::line(path, line),
        what,
    };
    let missing = |field: &str| UltrasoundError::MissingField {
        at: Location::file(path),
        field: field.to_string(),
    };
    let get = |k: &str| layout.get(k).map(|(l, v)| (*l, v.as_str()));

    let (type_line, type_text) = get("type").ok_or_else(|| missing("type"))?;
    let pixel_type = match type_text.to_ascii_lowercase().as_str() {
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => PixelType::U8,
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => {
            PixelType::U16
        }
        other => {
            return Err(unsupported(
                type_line,
                format!("type: {other} (only uint8 and uint16)"),
            ));
        }
    };
    let (dim_line, dim_text) = get("dimension").ok_or_else(|| missing("dimension"))?;
    let ndims: usize = dim_text
        .parse()
        .map_err(|_| err(dim_line, format!("dimension `{dim_text}` is not a number")))?;
    let (sizes_line, sizes_text) = get("sizes").ok_or_else(|| missing("sizes"))?;
    let sizes: Vec<usize> = parse_list(sizes_text).ok_or_else(|| {
        err(
            sizes_line,
            format!("sizes `{sizes_text}` is not a list of sizes"),
        )
    })?;
    if sizes.len() != ndims {
        return Err(err(
            sizes_line,
            format!("sizes has {} entries but dimension is {ndims}", sizes.len()),
        ));
    }
    let kinds: Vec<String> = get("kinds")
        .map(|(_, v)| v.split_whitespace().map(str::to_ascii_lowercase).collect())
        .unwrap_or_default();
    if let Some((l, _)) = get("kinds")
        && kinds.len() != ndims
    {
        return Err(err(
            l,
            format!("kinds has {} entries but dimension is {ndims}", kinds.len()),
        ));
    }
    let spatial = |k: Option<&String>| k.is_some_and(|k| k == "domain" || k == "space");
    let (width, height, frame_count) = match ndims {
        2 => (sizes[0], sizes[1], 1),
        3 if !spatial(kinds.get(2)) => (sizes[0], sizes[1], sizes[2]),
        4 if sizes[2] == 1 => (sizes[0], sizes[1], sizes[3]),
        _ => {
            return Err(unsupported(
                sizes_line,
                format!(
                    "dimension {ndims} with sizes `{sizes_text}` and kinds {kinds:?} (only 2-D frames)"
                ),
            ));
        }
    };
    if kinds
        .first()
        .is_some_and(|k| k == "vector" || k.contains("rgb"))
    {
        return Err(unsupported(
            sizes_line,
            "multi-component pixels".to_string(),
        ));
    }
    if frame_count > MAX_FRAMES {
        return Err(err(
            sizes_line,
            format!("{frame_count} frames is more than MAX_FRAMES ({MAX_FRAMES})"),
        ));
    }

    let encoding = match get("encoding") {
        Some((l, v)) => match v.to_ascii_lowercase().as_str() {
            "raw" => PixelEncoding::Raw,
            "gzip" | "gz" => PixelEncoding::Gzip,
            other => {
                return Err(unsupported(
                    l,
                    format!("encoding: {other} (only raw and gzip)"),
                ));
            }
        },
        None => return Err(missing("encoding")),
    };
    let big_endian = match get("endian") {
        Some((l, v)) => match v.to_ascii_lowercase().as_str() {
            "little" => false,
            "big" => true,
            other => {
                return Err(err(
                    l,
                    format!("endian `{other}` is neither little nor big"),
                ));
            }
        },
        None if pixel_type.bytes() > 1 => return Err(missing("endian")),
        None => false,
    };
    for key in ["byte skip", "byteskip", "line skip", "lineskip"] {
        if let Some((l, v)) = get(key)
            && v != "0"
        {
            return Err(unsupported(l, format!("{key}: {v} (only 0)")));
        }
    }

    let spacing_mm = if let Some((l, v)) = get("spacings") {
        let s: Vec<&str> = v.split_whitespace().collect();
        let xy: Option<Vec<f64>> = s.iter().take(2).map(|t| t.parse().ok()).collect();
        match xy {
            Some(xy) if xy.len() == 2 && xy.iter().all(|x| x.is_finite() && *x > 0.0) => {
                [xy[0], xy[1]]
            }
            _ => {
                return Err(err(
                    l,
                    format!("spacings `{v}` needs 2 finite positive numbers first"),
                ));
            }
        }
    } else if let Some(v) = fields.get("space directions") {
        spacing_from_directions(v).ok_or_else(|| {
            err(
                seen.get("space directions").copied().unwrap_or(0),
                format!("space directions `{v}` are not vectors"),
            )
        })?
    } else {
        [1.0, 1.0]
    };

    let data = match get("data file").or_else(|| get("datafile")) {
        Some((l, v)) => {
            if v.is_empty() || v.eq_ignore_ascii_case("LIST") || v.contains('%') || v.contains(' ')
            {
                return Err(unsupported(
                    l,
                    format!("data file: `{v}` (only one file name)"),
                ));
            }
            DataLocation::File(PathBuf::from(v))
        }
        None if ended_by_blank => DataLocation::Inline,
        None => {
            return Err(UltrasoundError::MissingField {
                at: Location::file(path),
                field: "data file (or the blank line before inline data)".to_string(),
            });
        }
    };

    let frames = collector.finish(
        frame_count,
        &[NRRD_IMAGE_STATUS_FIELD, IMAGE_STATUS_FIELD],
        path,
        options,
    )?;
    Ok(ParsedHeader {
        width,
        height,
        frame_count,
        pixel_type,
        channels: 1,
        big_endian,
        spacing_mm,
        image_orientation: get(ORIENTATION_KEY).map(|(_, v)| v.to_string()),
        fields,
        frames,
        encoding,
        compressed_size: None,
        data,
    })
}

/// `(sx, sy)` from `space directions: (a,b,..) (c,d,..) none ...`: the lengths of the first two vectors.
fn spacing_from_directions(text: &str) -> Option<[f64; 2]> {
    let mut norms = Vec::new();
    for token in text.split_whitespace() {
        if token.eq_ignore_ascii_case("none") {
            continue;
        }
        let inner = token.strip_prefix('(')?.strip_suffix(')')?;
        let v: Vec<f64> = inner
            .split(',')
            .map(|c| c.trim().parse().ok())
            .collect::<Option<_>>()?;
        norms.push(v.iter().map(|x| x * x).sum::<f64>().sqrt());
    }
    match norms.as_slice() {
        [sx, sy, ..] if sx.is_finite() && sy.is_finite() && *sx > 0.0 && *sy > 0.0 => {
            Some([*sx, *sy])
        }
        _ => None,
    }
}

/// The header text and the pixel bytes of a `.nrrd` file with inline data.
pub(crate) fn encode(sequence: &Sequence, compress: bool) -> Result<(String, Cow<'_, [u8]>)> {
    let h = sequence.header();
    let data: Cow<'_, [u8]> = if compress {
        let mut enc = GzEncoder::new(Vec::new(), Compression::default());
        enc.write_all(sequence.pixels())
            .and_then(|_| enc.finish())
            .map(Cow::Owned)
            .map_err(|source| UltrasoundError::Compression {
                stream: "gzip",
                source,
            })?
    } else {
        Cow::Borrowed(sequence.pixels())
    };
    let type_name = match h.pixel_type {
        PixelType::U8 => "uint8",
        PixelType::U16 => "uint16",
    };
    let mut out = String::from("NRRD0004\n# PLUS sequence written by lusar-ultrasound\n");
    let mut field = |k: &str, v: &str| {
        out.push_str(k);
        out.push_str(": ");
        out.push_str(v);
        out.push('\n');
    };
    field("type", type_name);
    field("dimension", "3");
    field(
        "sizes",
        &format!("{} {} {}", h.width, h.height, h.frames.len()),
    );
    field("kinds", "domain domain list");
    field("endian", "little");
    field("encoding", if compress { "gzip" } else { "raw" });
    field(
        "spacings",
        &format!("{} {} nan", h.spacing_mm[0], h.spacing_mm[1]),
    );
    let mut kv_lines = String::new();
    let mut kv = |k: &str, v: &str| {
        kv_lines.push_str(k);
        kv_lines.push_str(":=");
        kv_lines.push_str(v);
        kv_lines.push('\n');
    };
    if let Some(o) = &h.image_orientation {
        check_writable("UltrasoundImageOrientation", o, "field")?;
        kv(ORIENTATION_KEY, o);
    }
    for (k, v) in &h.fields {
        check_writable(k, v, "field")?;
        let lower = k.to_ascii_lowercase();
        if SPACE_FIELDS.contains(&lower.as_str()) {
            continue;
        }
        if LAYOUT_FIELDS.contains(&lower.as_str())
            || lower == ORIENTATION_KEY
            || lower == IMAGE_TYPE_KEY.0
            || k.starts_with(FRAME_FIELD_PREFIX)
        {
            return Err(UltrasoundError::InvalidSequence(format!(
                "field `{k}` is written by the writer itself and cannot be a custom field"
            )));
        }
        let key = if k == IMAGE_TYPE_KEY.1 {
            IMAGE_TYPE_KEY.0
        } else {
            k.as_str()
        };
        kv(key, v);
    }
    for (i, f) in h.frames.iter().enumerate() {
        write_frame_fields(&mut kv, i, f, NRRD_IMAGE_STATUS_FIELD)?;
    }
    out.push_str(&kv_lines);
    out.push('\n');
    Ok((out, data))
}
