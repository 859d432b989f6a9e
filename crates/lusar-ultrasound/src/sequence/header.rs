//! What the MetaImage and NRRD readers share: bounded reading of text header lines, the per-frame field prefix
//! `Seq_FrameNNNN_<Name>`, typing the per-frame fields, and checking that every frame records the same fields.

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};

use super::frame::{
    FrameFields, FrameTransform, ImageStatus, TIMESTAMP_FIELD, TRANSFORM_STATUS_SUFFIX,
    TRANSFORM_SUFFIX, TransformStatus,
};
use super::{PixelType, ReadOptions};
use crate::error::{Location, Result, UltrasoundError, io_error};
use crate::homogeneous::HomogeneousMatrix;

/// Prefix of every per-frame field in PLUS sequence headers.
pub(crate) const FRAME_FIELD_PREFIX: &str = "Seq_Frame";

/// Longest header line read (bytes). A PLUS transform line is about 200 bytes; 64 KiB admits any plausible custom
/// field while keeping a file without newlines from being read as one huge line.
pub(crate) const MAX_HEADER_LINE_BYTES: usize = 64 * 1024;

/// Largest text header read (bytes). PLUS writes about 8 lines of ~100 bytes per frame, so 256 MiB covers more than
/// 300 000 frames; a binary file mistaken for a header stops here rather than filling memory.
pub(crate) const MAX_HEADER_BYTES: u64 = 256 * 1024 * 1024;

/// Most frames accepted in one sequence. A 30 Hz acquisition of 9 hours has ~1 million frames; PLUS recordings
/// have thousands. Bounds the per-frame bookkeeping of files whose frames hold no pixels (`DimSize = 0 0 N`).
pub(crate) const MAX_FRAMES: usize = 1_000_000;

/// How the pixel data is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PixelEncoding {
    /// Uncompressed bytes.
    Raw,
    /// One zlib stream (MetaImage `CompressedData = True`).
    Zlib,
    /// gzip (NRRD `encoding: gzip`); several members are read as one stream.
    Gzip,
}

/// Where the pixel data is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum DataLocation {
    /// In the header file, right after the header.
    Inline,
    /// In a separate file (resolved against the header's directory).
    File(PathBuf),
}

/// A header as read, before the pixel data.
#[derive(Debug, Clone)]
pub(crate) struct ParsedHeader {
    pub width: usize,
    pub height: usize,
    pub frame_count: usize,
    pub pixel_type: PixelType,
    /// Channels per pixel in the file: 1, or 3 / 4 (RGB / RGBA, 8-bit only), converted to brightness on read.
    pub channels: usize,
    pub big_endian: bool,
    pub spacing_mm: [f64; 2],
    pub image_orientation: Option<String>,
    pub fields: BTreeMap<String, String>,
    pub frames: Vec<FrameFields>,
    pub encoding: PixelEncoding,
    pub compressed_size: Option<u64>,
    pub data: DataLocation,
}

/// Reads header lines with a bound on line length and on the total, counting lines and bytes.
pub(crate) struct LineReader<'p, R> {
    reader: R,
    path: &'p Path,
    /// Number of the line returned last (1-based).
    pub line: usize,
    /// Bytes consumed so far (the offset of the next byte in the file).
    pub offset: u64,
    buf: Vec<u8>,
}

impl<'p, R: BufRead> LineReader<'p, R> {
    pub fn new(reader: R, path: &'p Path) -> Self {
        Self {
            reader,
            path,
            line: 0,
            offset: 0,
            buf: Vec::new(),
        }
    }

    /// The next line without its line ending (`\n` or `\r\n`), or `None` at end of file.
    pub fn next_line(&mut self) -> Result<Option<String>> {
        self.buf.clear();
        let limit = (MAX_HEADER_LINE_BYTES + 2) as u64;
        let n = self
            .reader
            .by_ref()
            .take(limit)
            .read_until(b'\n', &mut self.buf)
            .map_err(|e| io_error(self.path, e))?;
        if n == 0 {
            return Ok(None);
        }
        self.line += 1;
        self.offset += n as u64;
        if self.offset > MAX_HEADER_BYTES {
            return Err(self.error(format!(
                "header is longer than {MAX_HEADER_BYTES} bytes (MAX_HEADER_BYTES); not a sequence header?"
            )));
        }
        if self.buf.last() == Some(&b'\n') {
            self.buf.pop();
            if self.buf.last() == Some(&b'\r') {
                self.buf.pop();
            }
        } else if self.buf.len() > MAX_HEADER_LINE_BYTES {
            return Err(self.error(format!(
                "line is longer than {MAX_HEADER_LINE_BYTES} bytes (MAX_HEADER_LINE_BYTES)"
            )));
        }
        match std::str::from_utf8(&self.buf) {
            Ok(s) => Ok(Some(s.to_string())),
            Err(_) => Err(self.error("header line is not UTF-8 text".to_string())),
        }
    }

    /// A header error at the current line.
    pub fn error(&self, message: String) -> UltrasoundError {
        UltrasoundError::Header {
            at: Location::line(self.path, self.line),
            message,
        }
    }

    /// The underlying reader, positioned right after the last line read.
    pub fn into_inner(self) -> R {
        self.reader
    }
}

/// Collects `Seq_FrameNNNN_<Name>` fields, then types them.
#[derive(Debug, Default)]
pub(crate) struct FrameFieldCollector {
    /// frame index -> field name -> (line, value)
    raw: BTreeMap<usize, BTreeMap<String, (usize, String)>>,
}

impl FrameFieldCollector {
    /// If `key` is a per-frame field, records it and returns `true`; a malformed prefix is a header error.
    pub fn offer(&mut self, key: &str, value: &str, line: usize, path: &Path) -> Result<bool> {
        let Some(rest) = key.strip_prefix(FRAME_FIELD_PREFIX) else {
            return Ok(false);
        };
        let header_error = |message: String| UltrasoundError::Header {
            at: Location::line(path, line),
            message,
        };
        let (digits, name) = rest.split_once('_').ok_or_else(|| {
            header_error(format!(
                "frame field `{key}` has no `_` after the frame number"
            ))
        })?;
        if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) || digits.len() > 9 {
            return Err(header_error(format!(
                "frame field `{key}`: `{digits}` is not a frame number"
            )));
        }
        let frame: usize = digits
            .parse()
            .map_err(|_| header_error(format!("frame field `{key}`: bad frame number")))?;
        if frame >= MAX_FRAMES {
            return Err(header_error(format!(
                "frame field `{key}`: frame number {frame} is beyond MAX_FRAMES ({MAX_FRAMES})"
            )));
        }
        if name.is_empty() {
            return Err(header_error(format!("frame field `{key}` has no name")));
        }
        let fields = self.raw.entry(frame).or_default();
        if let Some((first, _)) = fields.get(name) {
            return Err(header_error(format!(
                "frame field `{key}` is repeated (first on line {first})"
            )));
        }
        fields.insert(name.to_string(), (line, value.to_string()));
        Ok(true)
    }

    /// Types the collected fields for `frame_count` frames. `image_status_names` are the field names that hold the
    /// image status in this format.
    pub fn finish(
        self,
        frame_count: usize,
        image_status_names: &[&str],
        path: &Path,
        options: &ReadOptions,
    ) -> Result<Vec<FrameFields>> {
        if let Some((&last, fields)) = self.raw.last_key_value()
            && last >= frame_count
        {
            let line = fields.values().map(|(l, _)| *l).min().unwrap_or(0);
            return Err(UltrasoundError::Header {
                at: Location::line(path, line),
                message: format!(
                    "frame field for frame {last}, but the header declares {frame_count} frames"
                ),
            });
        }
        let mut frames = vec![FrameFields::default(); frame_count];
        for (index, raw) in self.raw {
            frames[index] = type_frame_fields(index, raw, image_status_names, path)?;
        }
        if options.require_same_fields {
            check_same_fields(&frames, path)?;
        }
        Ok(frames)
    }
}

fn type_frame_fields(
    frame: usize,
    raw: BTreeMap<String, (usize, String)>,
    image_status_names: &[&str],
    path: &Path,
) -> Result<FrameFields> {
    let field_error = |name: &str, line: usize, message: String| UltrasoundError::FrameField {
        at: Location::line(path, line),
        frame,
        field: name.to_string(),
        message,
    };
    let mut out = FrameFields::default();
    let mut image_status_line: Option<usize> = None;
    for (name, (line, value)) in &raw {
        if name == TIMESTAMP_FIELD {
            let t: f64 = value
                .parse()
                .map_err(|_| field_error(name, *line, format!("`{value}` is not a number")))?;
            if !t.is_finite() {
                return Err(field_error(name, *line, format!("`{value}` is not finite")));
            }
            out.timestamp = Some(t);
        } else if image_status_names.contains(&name.as_str()) {
            if let Some(first) = image_status_line {
                return Err(field_error(
                    name,
                    *line,
                    format!("image status recorded twice (also on line {first})"),
                ));
            }
            image_status_line = Some(*line);
            let status = ImageStatus::parse(value).ok_or_else(|| {
                field_error(name, *line, format!("`{value}` is neither OK nor INVALID"))
            })?;
            out.image_status = Some(status);
        } else if let Some(base) = name.strip_suffix(TRANSFORM_STATUS_SUFFIX)
            && !base.is_empty()
            && raw.contains_key(&format!("{base}{TRANSFORM_SUFFIX}"))
        {
            // Handled with its transform.
        } else if let Some(base) = name.strip_suffix(TRANSFORM_SUFFIX)
            && !base.is_empty()
        {
            let matrix = HomogeneousMatrix::parse(value)
                .map_err(|m| field_error(name, *line, format!("malformed transform: {m}")))?;
            let status = match raw.get(&format!("{name}Status")) {
                Some((status_line, word)) => {
                    if word.is_empty() || word.contains(char::is_whitespace) {
                        return Err(field_error(
                            &format!("{name}Status"),
                            *status_line,
                            format!("`{word}` is not a status word"),
                        ));
                    }
                    TransformStatus::parse(word)
                }
                None => TransformStatus::Unrecorded,
            };
            out.transforms
                .insert(base.to_string(), FrameTransform { matrix, status });
        } else {
            out.other.insert(name.clone(), value.clone());
        }
    }
    Ok(out)
}

/// Every frame must record the same per-frame fields: a field that some frames have and frame `i` lacks is a
/// [`UltrasoundError::MissingFrameField`] naming frame `i` and a frame that has it.
pub(crate) fn check_same_fields(frames: &[FrameFields], path: &Path) -> Result<()> {
    let names: Vec<Vec<String>> = frames.iter().map(FrameFields::field_names).collect();
    let mut witness: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, frame_names) in names.iter().enumerate() {
        for n in frame_names {
            witness.entry(n.as_str()).or_insert(i);
        }
    }
    for (i, frame_names) in names.iter().enumerate() {
        if frame_names.len() == witness.len() {
            continue;
        }
        let have: BTreeSet<&str> = frame_names.iter().map(String::as_str).collect();
        if let Some((field, w)) = witness.iter().find(|(n, _)| !have.contains(*n)) {
            return Err(UltrasoundError::MissingFrameField {
                at: Location::file(path),
                frame: i,
                field: (*field).to_string(),
                witness: Some(*w),
            });
        }
    }
    Ok(())
}

/// Checks a field name or value before it is written into a header, so that the file reads back the same.
pub(crate) fn check_writable(key: &str, value: &str, what: &str) -> Result<()> {
    let bad = |m: String| {
        Err(UltrasoundError::InvalidSequence(format!(
            "{what} `{key}`: {m}"
        )))
    };
    if key.is_empty() || key.trim() != key {
        return bad("name is empty or has surrounding whitespace".to_string());
    }
    if key.contains(['=', ':', '\n', '\r', '#']) {
        return bad("name contains `=`, `:`, `#` or a line break".to_string());
    }
    if value.contains(['\n', '\r']) || value.trim() != value {
        return bad("value contains a line break or surrounding whitespace".to_string());
    }
    Ok(())
}

/// Parses a list of whitespace-separated values of one type, for a header line.
pub(crate) fn parse_list<T: std::str::FromStr>(value: &str) -> Option<Vec<T>> {
    value.split_whitespace().map(|t| t.parse().ok()).collect()
}

/// Parses `True`/`False` (any case; also `1`/`0`).
pub(crate) fn parse_bool(value: &str) -> Option<bool> {
    if value.eq_ignore_ascii_case("true") || value == "1" {
        Some(true)
    } else if value.eq_ignore_ascii_case("false") || value == "0" {
        Some(false)
    } else {
        None
    }
}
