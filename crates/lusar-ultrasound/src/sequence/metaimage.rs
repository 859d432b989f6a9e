//! MetaImage (`.mha`, `.mhd`) sequence files as PLUS writes them.
//!
//! # Format
//! A text header of `Key = Value` lines, ending with `ElementDataFile = LOCAL` (the data follows the line's
//! newline) or `ElementDataFile = <file>` (the data is that file, relative to the header's directory). Fields used:
//! `NDims` (2, 3, or 4 with a third size of 1), `DimSize = W H N`, `ElementType` (`MET_UCHAR`, `MET_USHORT`),
//! `ElementSpacing`, `CompressedData` (`True`: one zlib stream), `CompressedDataSize` (bytes of that stream;
//! optional), `BinaryDataByteOrderMSB` / `ElementByteOrderMSB`, `ElementNumberOfChannels` (1, or 3 / 4 with
//! `MET_UCHAR`: RGB / RGBA, converted to BT.601 luma on read), `UltrasoundImageOrientation`, and the per-frame
//! fields `Seq_FrameNNNN_<Name> = <value>`. Values may carry trailing padding spaces (PLUS pads `DimSize` and `CompressedDataSize` so it can rewrite them in place).
//! Every other `Key = Value` is kept in [`super::SequenceHeader::fields`].

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use flate2::Compression;
use flate2::write::ZlibEncoder;

use super::frame::{FrameFields, IMAGE_STATUS_FIELD, NRRD_IMAGE_STATUS_FIELD, TIMESTAMP_FIELD};
use super::header::{
    DataLocation, FRAME_FIELD_PREFIX, FrameFieldCollector, LineReader, MAX_FRAMES, ParsedHeader,
    PixelEncoding, check_writable, parse_bool, parse_list,
};
use super::{PixelType, ReadOptions, Sequence};
use crate::error::{Location, Result, UltrasoundError};

/// Header fields that describe the data layout: read into the header's typed fields and written by the writer,
/// never kept as custom fields.
pub(crate) const LAYOUT_FIELDS: &[&str] = &[
    "ObjectType",
    "NDims",
    "DimSize",
    "ElementType",
    "ElementSpacing",
    "BinaryData",
    "BinaryDataByteOrderMSB",
    "ElementByteOrderMSB",
    "CompressedData",
    "CompressedDataSize",
    "ElementNumberOfChannels",
    "Kinds",
    "HeaderSize",
    "UltrasoundImageOrientation",
    "ElementDataFile",
];

/// Reads a MetaImage header up to and including the `ElementDataFile` line.
pub(crate) fn parse_header<R: BufRead>(
    lines: &mut LineReader<'_, R>,
    path: &Path,
    options: &ReadOptions,
) -> Result<ParsedHeader> {
    let mut layout: BTreeMap<&'static str, (usize, String)> = BTreeMap::new();
    let mut fields: BTreeMap<String, String> = BTreeMap::new();
    let mut field_lines: BTreeMap<String, usize> = BTreeMap::new();
    let mut collector = FrameFieldCollector::default();
    let data_file = loop {
        let Some(line) = lines.next_line()? else {
            return Err(UltrasoundError::MissingField {
                at: Location::file(path),
                field: "ElementDataFile (the header ends without it)".to_string(),
            });
        };
        if line.trim().is_empty() {
            continue;
        }
        let Some((key, value)) = line.split_once('=') else {
            return Err(lines.error(format!("expected `Key = Value`, got `{}`", clip(&line))));
        };
        let (key, value) = (key.trim(), value.trim());
        if key.is_empty() {
            return Err(lines.error("empty field name before `=`".to_string()));
        }
        if collector.offer(key, value, lines.line, path)? {
            continue;
        }
        if let Some(first) = field_lines.insert(key.to_string(), lines.line) {
            return Err(lines.error(format!("field `{key}` is repeated (first on line {first})")));
        }
        if key == "ElementDataFile" {
            break (lines.line, value.to_string());
        }
        match LAYOUT_FIELDS.iter().find(|k| **k == key) {
            Some(k) => {
                layout.insert(k, (lines.line, value.to_string()));
            }
            None => {
                fields.insert(key.to_string(), value.to_string());
            }
        }
    };

    let err = |line: usize, message: String| UltrasoundError::Header {
        at: Location::line(path, line),
        message,
    };
    let unsupported = |line: usize, what: String| UltrasoundError::Unsupported {
        at: Location::line(path, line),
        what,
    };
    let get = |k: &str| layout.get(k).map(|(l, v)| (*l, v.as_str()));

    if let Some((l, v)) = get("ObjectType")
        && !v.eq_ignore_ascii_case("Image")
    {
        return Err(unsupported(l, format!("ObjectType = {v} (only Image)")));
    }
    if let Some((l, v)) = get("BinaryData")
        && parse_bool(v) != Some(true)
    {
        return Err(unsupported(l, format!("BinaryData = {v} (only True)")));
    }
    if let Some((l, v)) = get("HeaderSize")
        && v != "0"
    {
        return Err(unsupported(l, format!("HeaderSize = {v}")));
    }
    let channels = match get("ElementNumberOfChannels") {
        None | Some((_, "1")) => 1,
        Some((_, "3")) => 3,
        Some((_, "4")) => 4,
        Some((l, v)) => {
            return Err(unsupported(
                l,
                format!("ElementNumberOfChannels = {v} (only 1, 3 (RGB) or 4 (RGBA))"),
            ));
        }
    };

    let (dim_line, dim_text) = get("DimSize").ok_or_else(|| UltrasoundError::MissingField {
        at: Location::file(path),
        field: "DimSize".to_string(),
    })?;
    let dims: Vec<usize> = parse_list(dim_text).ok_or_else(|| {
        err(
            dim_line,
            format!("DimSize `{dim_text}` is not a list of sizes"),
        )
    })?;
    let ndims = match get("NDims") {
        Some((l, v)) => v
            .parse::<usize>()
            .map_err(|_| err(l, format!("NDims `{v}` is not a number")))?,
        None => dims.len(),
    };
    if dims.len() != ndims {
        return Err(err(
            dim_line,
            format!("DimSize has {} sizes but NDims is {ndims}", dims.len()),
        ));
    }
    let kinds: Vec<String> = get("Kinds")
        .map(|(_, v)| v.split_whitespace().map(str::to_ascii_lowercase).collect())
        .unwrap_or_default();
    let (width, height, frame_count) = match ndims {
        2 => (dims[0], dims[1], 1),
        3 => {
            if kinds.get(2).is_some_and(|k| k == "domain" || k == "space") {
                return Err(unsupported(
                    dim_line,
                    "a 3-D volume (Kinds has three domains); PLUS sequences are `domain domain list`"
                        .to_string(),
                ));
            }
            (dims[0], dims[1], dims[2])
        }
        4 if dims[2] == 1 => (dims[0], dims[1], dims[3]),
        _ => {
            return Err(unsupported(
                dim_line,
                format!("NDims = {ndims} with DimSize `{dim_text}` (only 2-D frames)"),
            ));
        }
    };
    if frame_count > MAX_FRAMES {
        return Err(err(
            dim_line,
            format!("{frame_count} frames is more than MAX_FRAMES ({MAX_FRAMES})"),
        ));
    }

    let (type_line, type_text) =
        get("ElementType").ok_or_else(|| UltrasoundError::MissingField {
            at: Location::file(path),
            field: "ElementType".to_string(),
        })?;
    let pixel_type = match type_text {
        "MET_UCHAR" => PixelType::U8,
        "MET_USHORT" => PixelType::U16,
        other => {
            return Err(unsupported(
                type_line,
                format!("ElementType = {other} (only MET_UCHAR and MET_USHORT)"),
            ));
        }
    };
    if channels > 1 && pixel_type != PixelType::U8 {
        return Err(unsupported(
            type_line,
            format!(
                "ElementType = {type_text} with {channels} channels (colour frames must be MET_UCHAR)"
            ),
        ));
    }

    let spacing_mm = match get("ElementSpacing") {
        Some((l, v)) => {
            let s: Vec<f64> = parse_list(v)
                .ok_or_else(|| err(l, format!("ElementSpacing `{v}` is not a list of numbers")))?;
            if s.len() < 2 || s.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(err(
                    l,
                    format!("ElementSpacing `{v}` needs at least 2 finite positive numbers"),
                ));
            }
            [s[0], s[1]]
        }
        None => [1.0, 1.0],
    };

    let mut big_endian = false;
    for key in ["BinaryDataByteOrderMSB", "ElementByteOrderMSB"] {
        if let Some((l, v)) = get(key) {
            big_endian =
                parse_bool(v).ok_or_else(|| err(l, format!("{key} `{v}` is not True/False")))?;
        }
    }
    let compressed = match get("CompressedData") {
        Some((l, v)) => parse_bool(v)
            .ok_or_else(|| err(l, format!("CompressedData `{v}` is not True/False")))?,
        None => false,
    };
    let compressed_size = match get("CompressedDataSize") {
        Some((l, v)) => Some(
            v.parse::<u64>()
                .map_err(|_| err(l, format!("CompressedDataSize `{v}` is not a byte count")))?,
        ),
        None => None,
    };

    let (data_line, data_text) = data_file;
    let data = if data_text.eq_ignore_ascii_case("LOCAL") {
        DataLocation::Inline
    } else if data_text.is_empty()
        || data_text.eq_ignore_ascii_case("LIST")
        || data_text.contains('%')
    {
        return Err(unsupported(
            data_line,
            format!("ElementDataFile = `{data_text}` (only LOCAL or one file name)"),
        ));
    } else {
        DataLocation::File(PathBuf::from(data_text))
    };

    let frames = collector.finish(frame_count, &[IMAGE_STATUS_FIELD], path, options)?;
    Ok(ParsedHeader {
        width,
        height,
        frame_count,
        pixel_type,
        channels,
        big_endian,
        spacing_mm,
        image_orientation: get("UltrasoundImageOrientation").map(|(_, v)| v.to_string()),
        fields,
        frames,
        encoding: if compressed {
            PixelEncoding::Zlib
        } else {
            PixelEncoding::Raw
        },
        compressed_size: if compressed { compressed_size } else { None },
        data,
    })
}

/// The header text and the pixel bytes of an `.mha` file with inline data.
pub(crate) fn encode(sequence: &Sequence, compress: bool) -> Result<(String, Cow<'_, [u8]>)> {
    let h = sequence.header();
    let data: Cow<'_, [u8]> = if compress {
        let mut enc = ZlibEncoder::new(Vec::new(), Compression::default());
        enc.write_all(sequence.pixels())
            .and_then(|_| enc.finish())
            .map(Cow::Owned)
            .map_err(|source| UltrasoundError::Compression {
                stream: "zlib",
                source,
            })?
    } else {
        Cow::Borrowed(sequence.pixels())
    };
    let element_type = match h.pixel_type {
        PixelType::U8 => "MET_UCHAR",
        PixelType::U16 => "MET_USHORT",
    };
    let mut out = String::new();
    let mut line = |k: &str, v: &str| {
        out.push_str(k);
        out.push_str(" = ");
        out.push_str(v);
        out.push('\n');
    };
    line("ObjectType", "Image");
    line("NDims", "3");
    line("BinaryData", "True");
    line("BinaryDataByteOrderMSB", "False");
    line("CompressedData", if compress { "True" } else { "False" });
    if compress {
        line("CompressedDataSize", &data.len().to_string());
    }
    line(
        "DimSize",
        &format!("{} {} {}", h.width, h.height, h.frames.len()),
    );
    line(
        "ElementSpacing",
        &format!("{} {} 1", h.spacing_mm[0], h.spacing_mm[1]),
    );
    line("ElementType", element_type);
    line("Kinds", "domain domain list");
    if let Some(o) = &h.image_orientation {
        check_writable("UltrasoundImageOrientation", o, "field")?;
        line("UltrasoundImageOrientation", o);
    }
    for (k, v) in &h.fields {
        check_writable(k, v, "field")?;
        if LAYOUT_FIELDS.contains(&k.as_str()) || k.starts_with(FRAME_FIELD_PREFIX) {
            return Err(UltrasoundError::InvalidSequence(format!(
                "field `{k}` is written by the writer itself and cannot be a custom field"
            )));
        }
        line(k, v);
    }
    for (i, f) in h.frames.iter().enumerate() {
        write_frame_fields(&mut line, i, f, IMAGE_STATUS_FIELD)?;
    }
    line("ElementDataFile", "LOCAL");
    Ok((out, data))
}

/// Writes one frame's fields through `line(key, value)`; shared with the NRRD writer.
pub(crate) fn write_frame_fields(
    line: &mut impl FnMut(&str, &str),
    index: usize,
    f: &FrameFields,
    image_status_field: &str,
) -> Result<()> {
    let prefix = format!("{FRAME_FIELD_PREFIX}{index:04}_");
    let bad = |m: String| UltrasoundError::InvalidSequence(format!("frame {index}: {m}"));
    for (name, t) in &f.transforms {
        let key = format!("{name}Transform");
        check_writable(&key, "", "transform")?;
        if !t.matrix.is_finite() {
            return Err(bad(format!("transform {name} is not finite")));
        }
        line(&format!("{prefix}{key}"), &t.matrix.to_string());
        if let Some(word) = t.status.as_word() {
            if word.is_empty() || word.contains(char::is_whitespace) {
                return Err(bad(format!(
                    "transform {name}: status `{word}` is not a word"
                )));
            }
            line(&format!("{prefix}{key}Status"), word);
        }
    }
    for (k, v) in &f.other {
        check_writable(k, v, "frame field")?;
        let reserved = [TIMESTAMP_FIELD, IMAGE_STATUS_FIELD, NRRD_IMAGE_STATUS_FIELD];
        if reserved.contains(&k.as_str())
            || k.ends_with("Transform")
            || k.ends_with("TransformStatus")
        {
            return Err(bad(format!(
                "field `{k}` would be read back as a typed field; use timestamp/image_status/transforms"
            )));
        }
        line(&format!("{prefix}{k}"), v);
    }
    if let Some(t) = f.timestamp {
        if !t.is_finite() {
            return Err(bad(format!("timestamp {t} is not finite")));
        }
        line(&format!("{prefix}{TIMESTAMP_FIELD}"), &t.to_string());
    }
    if let Some(s) = f.image_status {
        line(&format!("{prefix}{image_status_field}"), s.as_word());
    }
    Ok(())
}

fn clip(line: &str) -> String {
    const SHOWN: usize = 80;
    if line.chars().count() <= SHOWN {
        line.to_string()
    } else {
        line.chars().take(SHOWN).collect::<String>() + "..."
    }
}

/// Shortens a header line for an error message (shared with the NRRD reader).
pub(crate) fn clip_line(line: &str) -> String {
    clip(line)
}
