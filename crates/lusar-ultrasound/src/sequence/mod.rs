//! PLUS sequence files: tracked ultrasound frames with per-frame transforms, in MetaImage or NRRD.
//!
//! # Formats read
//! - **MetaImage** `.mha` (header, then the data after `ElementDataFile = LOCAL`) and `.mhd` (data in the file named
//!   by `ElementDataFile`, e.g. `.raw` / `.zraw`), with `CompressedData = True` (one zlib stream, optionally sized by
//!   `CompressedDataSize`) or raw. See [`metaimage`].
//! - **NRRD** `.nrrd` / `.seq.nrrd` / `.igs.nrrd` (data after the blank line ending the header) and `.nhdr`
//!   (data in `data file:`), `encoding: raw` or `gzip`. PLUS writes its per-frame fields as key/value pairs
//!   `Seq_FrameNNNN_<Name>:=<value>`. See [`nrrd`].
//!
//! Pixels are `uint8` (`MET_UCHAR`) or `uint16` (`MET_USHORT`), one channel; MetaImage `uint8` frames of 3 (RGB)
//! or 4 (RGBA) channels (`ElementNumberOfChannels`) are converted to brightness on read, BT.601 luma
//! `Y = 0.299 R + 0.587 G + 0.114 B` ([`colour`]; [`SequenceHeader::source_channels`] says so); frames are 2-D
//! (`DimSize = W H N`, `Kinds = domain domain list`). 3-D frames and other pixel types are refused with
//! [`UltrasoundError::Unsupported`].
//!
//! # Conventions
//! - Pixel `(x, y)` is column `x`, row `y` from the top-left pixel of the image as stored; the stored orientation is
//!   [`SequenceHeader::image_orientation`] (PLUS's `UltrasoundImageOrientation`, e.g. `MFA`). [`read_sequence`]
//!   keeps the pixels as stored; [`read_sequence_mf`] (what the calibration reads) flips them to MF, PLUS's
//!   reference orientation, and returns the flips applied ([`orientation`]).
//! - Transforms keep PLUS's names (`ProbeToTracker`) in the data; PLUS `AToB` is lusar's `b_from_a`
//!   ([`crate::naming`]). [`Frame::rigid_transform`] gives an `Isometry3` for tracker transforms.
//! - `ElementSpacing` / `spacings` gives [`SequenceHeader::spacing_mm`] (x, y) in mm per pixel; PLUS usually writes
//!   `1 1 1` and keeps the real spacing in the calibration (`ImageToProbe`).
//!
//! # Bounded memory
//! Sizes are checked before anything is allocated ([`pixels`]): a header cannot make the reader allocate more than
//! the data it declares, the declared data is limited ([`MAX_PIXEL_DATA_BYTES`]), and compressed data is
//! decompressed frame by frame and never past the declared size. [`SequenceReader`] reads one frame at a time.
//!
//! # Writing
//! [`write_sequence`] writes `.mha` (zlib or raw) and `.nrrd` (gzip or raw) atomically (temporary file, then
//! rename), and never replaces an existing file unless [`WriteOptions::overwrite`] is set.

pub mod atomic;
pub mod colour;
pub mod frame;
pub mod header;
pub mod metaimage;
pub mod nrrd;
pub mod orientation;
pub mod pixels;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

pub use frame::{Frame, FrameFields, FrameTransform, ImageStatus, TransformStatus};
pub(crate) use header::MAX_FRAMES;
pub use orientation::{ImageOrientation, Reorientation, reorient_to_mf};
pub use pixels::MAX_PIXEL_DATA_BYTES;

use crate::error::{Location, Result, UltrasoundError, io_error};
use header::{DataLocation, LineReader, ParsedHeader};
use pixels::FrameStream;

/// Label used as the "file" of sequences that were built in memory or parsed from bytes.
pub const MEMORY_SOURCE: &str = "<memory>";

/// The pixel type of a sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelType {
    /// Unsigned 8-bit (`MET_UCHAR`, NRRD `uint8`): B-mode images.
    U8,
    /// Unsigned 16-bit (`MET_USHORT`, NRRD `uint16`), stored little-endian in memory.
    U16,
}

impl PixelType {
    /// Bytes per pixel.
    pub fn bytes(self) -> usize {
        match self {
            Self::U8 => 1,
            Self::U16 => 2,
        }
    }
}

/// The file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceFormat {
    /// MetaImage (`.mha`, `.mhd`).
    MetaImage,
    /// NRRD (`.nrrd`, `.nhdr`).
    Nrrd,
}

impl SequenceFormat {
    /// The format a file name says (`.mha`, `.mhd`, `.nrrd`, `.nhdr`, any case; `x.igs.mha` is MetaImage).
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "mha" | "mhd" => Some(Self::MetaImage),
            "nrrd" | "nhdr" => Some(Self::Nrrd),
            _ => None,
        }
    }
}

/// Options for reading.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadOptions {
    /// Largest declared pixel data accepted (bytes). Default [`MAX_PIXEL_DATA_BYTES`].
    pub max_pixel_bytes: u64,
    /// Require every frame to record the same per-frame fields (a frame lacking e.g. a `TransformStatus` that the
    /// others have is an error). Default `true`: PLUS writes the same fields for every frame.
    pub require_same_fields: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            max_pixel_bytes: MAX_PIXEL_DATA_BYTES,
            require_same_fields: true,
        }
    }
}

/// Options for writing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriteOptions {
    /// Compress the pixels (zlib for MetaImage, gzip for NRRD). Default `true`.
    pub compress: bool,
    /// Replace an existing file. Default `false`: writing onto an existing file is [`UltrasoundError::Exists`].
    pub overwrite: bool,
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self {
            compress: true,
            overwrite: false,
        }
    }
}

/// Everything about a sequence except its pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceHeader {
    /// Frame width in pixels (`DimSize[0]`).
    pub width: usize,
    /// Frame height in pixels (`DimSize[1]`).
    pub height: usize,
    /// Pixel type.
    pub pixel_type: PixelType,
    /// Channels per pixel in the file: 1, or 3 (RGB) / 4 (RGBA) converted on read to one brightness channel
    /// ([`colour`]). The pixels held are always one channel; the writer writes one.
    pub source_channels: usize,
    /// Pixel spacing (x, y) in mm per pixel (`ElementSpacing`; default `[1, 1]`).
    pub spacing_mm: [f64; 2],
    /// PLUS's `UltrasoundImageOrientation` (`MFA`, `UFA`, ...), when recorded.
    pub image_orientation: Option<String>,
    /// Every other global header field, by name, as written (`AnatomicalOrientation`, `UltrasoundImageType`,
    /// `DefaultFrameTransformName`, ...). Fields that describe the data layout (`DimSize`, `ElementType`,
    /// `CompressedData`, NRRD `sizes`, ...) are not kept: the writer produces them.
    pub fields: BTreeMap<String, String>,
    /// The per-frame fields, one entry per frame.
    pub frames: Vec<FrameFields>,
}

impl SequenceHeader {
    /// Bytes of one frame's image.
    pub fn frame_bytes(&self) -> usize {
        self.width
            .saturating_mul(self.height)
            .saturating_mul(self.pixel_type.bytes())
    }

    fn from_parsed(p: ParsedHeader) -> Self {
        Self {
            width: p.width,
            height: p.height,
            pixel_type: p.pixel_type,
            source_channels: p.channels,
            spacing_mm: p.spacing_mm,
            image_orientation: p.image_orientation,
            fields: p.fields,
            frames: p.frames,
        }
    }
}

/// A sequence of tracked ultrasound frames held in memory: the header and all frames' pixels in one buffer.
#[derive(Debug, Clone)]
pub struct Sequence {
    header: SequenceHeader,
    pixels: Vec<u8>,
    source: PathBuf,
}

/// Equal when headers and pixels are equal (the file they came from does not matter).
impl PartialEq for Sequence {
    fn eq(&self, other: &Self) -> bool {
        self.header == other.header && self.pixels == other.pixels
    }
}

impl Sequence {
    /// An empty sequence of `width` x `height` frames.
    pub fn new(width: usize, height: usize, pixel_type: PixelType) -> Self {
        Self {
            header: SequenceHeader {
                width,
                height,
                pixel_type,
                source_channels: 1,
                spacing_mm: [1.0, 1.0],
                image_orientation: None,
                fields: BTreeMap::new(),
                frames: Vec::new(),
            },
            pixels: Vec::new(),
            source: PathBuf::from(MEMORY_SOURCE),
        }
    }

    /// The header: size, pixel type, spacing, orientation, global and per-frame fields.
    pub fn header(&self) -> &SequenceHeader {
        &self.header
    }

    /// Frame width in pixels.
    pub fn width(&self) -> usize {
        self.header.width
    }

    /// Frame height in pixels.
    pub fn height(&self) -> usize {
        self.header.height
    }

    /// Pixel type.
    pub fn pixel_type(&self) -> PixelType {
        self.header.pixel_type
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.header.frames.len()
    }

    /// The file this sequence was read from (or [`MEMORY_SOURCE`]).
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// Sets the pixel spacing (x, y) in mm per pixel; it must be finite and positive.
    pub fn set_spacing_mm(&mut self, spacing_mm: [f64; 2]) -> Result<()> {
        if spacing_mm.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(UltrasoundError::InvalidSequence(format!(
                "spacing must be finite and positive, got {spacing_mm:?}"
            )));
        }
        self.header.spacing_mm = spacing_mm;
        Ok(())
    }

    /// Sets PLUS's `UltrasoundImageOrientation` (e.g. `MFA`).
    pub fn set_image_orientation(&mut self, orientation: Option<String>) {
        self.header.image_orientation = orientation;
    }

    /// The global custom fields, for editing (the writer checks the names).
    pub fn fields_mut(&mut self) -> &mut BTreeMap<String, String> {
        &mut self.header.fields
    }

    /// The per-frame fields of frame `index`, for editing.
    pub fn frame_fields_mut(&mut self, index: usize) -> Option<&mut FrameFields> {
        self.header.frames.get_mut(index)
    }

    /// Appends a frame; `image` must hold exactly `width * height` pixels (16-bit pixels little-endian).
    pub fn push_frame(&mut self, image: &[u8], fields: FrameFields) -> Result<()> {
        if image.len() != self.header.frame_bytes() {
            return Err(UltrasoundError::InvalidSequence(format!(
                "frame {} has {} bytes, a {}x{} {:?} frame has {}",
                self.frame_count(),
                image.len(),
                self.header.width,
                self.header.height,
                self.header.pixel_type,
                self.header.frame_bytes()
            )));
        }
        if self.frame_count() >= MAX_FRAMES {
            return Err(UltrasoundError::InvalidSequence(format!(
                "more than MAX_FRAMES ({MAX_FRAMES}) frames"
            )));
        }
        self.pixels.extend_from_slice(image);
        self.header.frames.push(fields);
        Ok(())
    }

    /// Frame `index`, or `None` past the end.
    pub fn frame(&self, index: usize) -> Option<Frame<'_>> {
        let fields = self.header.frames.get(index)?;
        let n = self.header.frame_bytes();
        let image = self.pixels.get(index * n..(index + 1) * n)?;
        Some(Frame {
            index,
            image,
            fields,
            source: &self.source,
        })
    }

    /// All frames in order.
    pub fn frames(&self) -> impl ExactSizeIterator<Item = Frame<'_>> + '_ {
        let n = self.header.frame_bytes();
        self.header
            .frames
            .iter()
            .enumerate()
            .map(move |(index, fields)| Frame {
                index,
                image: self.pixels.get(index * n..(index + 1) * n).unwrap_or(&[]),
                fields,
                source: &self.source,
            })
    }

    /// All frames' pixels, frame after frame.
    pub fn pixels(&self) -> &[u8] {
        &self.pixels
    }
}

/// Reads a sequence file (format from the extension) with default [`ReadOptions`].
pub fn read_sequence(path: impl AsRef<Path>) -> Result<Sequence> {
    read_sequence_with(path, &ReadOptions::default())
}

/// Reads a sequence file and brings its frames to MF as its `UltrasoundImageOrientation` says
/// ([`reorient_to_mf`]); returns the flips applied with it, so that a result in MF pixels can be mapped back to the
/// stored pixels ([`Reorientation::mf_from_stored`]).
pub fn read_sequence_mf(
    path: impl AsRef<Path>,
    options: &ReadOptions,
) -> Result<(Sequence, Reorientation)> {
    let mut sequence = read_sequence_with(path, options)?;
    let reorientation = reorient_to_mf(&mut sequence)?;
    Ok((sequence, reorientation))
}

/// Reads a sequence file (format from the extension).
pub fn read_sequence_with(path: impl AsRef<Path>, options: &ReadOptions) -> Result<Sequence> {
    SequenceReader::open(path.as_ref(), options)?.read_all()
}

/// Reads a sequence from bytes holding a whole `.mha` or `.nrrd` file (data inline). Errors name
/// [`MEMORY_SOURCE`].
pub fn read_sequence_bytes(
    bytes: &[u8],
    format: SequenceFormat,
    options: &ReadOptions,
) -> Result<Sequence> {
    SequenceReader::from_bytes(bytes, format, options)?.read_all()
}

/// Writes a sequence: `.mha` (MetaImage with inline data) or `.nrrd` (NRRD with inline data), compressed or not,
/// atomically. Detached formats (`.mhd`, `.nhdr`) are read but not written.
pub fn write_sequence(
    path: impl AsRef<Path>,
    sequence: &Sequence,
    options: &WriteOptions,
) -> Result<()> {
    let path = path.as_ref();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let (head, data) = match ext.as_deref() {
        Some("mha") => metaimage::encode(sequence, options.compress)?,
        Some("nrrd") => nrrd::encode(sequence, options.compress)?,
        _ => {
            return Err(UltrasoundError::Unsupported {
                at: Location::file(path),
                what: "writing needs a .mha or .nrrd file name".to_string(),
            });
        }
    };
    atomic::write_atomically(path, options.overwrite, |w| {
        use std::io::Write;
        w.write_all(head.as_bytes())?;
        w.write_all(&data)
    })
}

/// Reads a sequence frame by frame: the header first, then one frame's pixels per call, so that memory stays at
/// one frame whatever the file's length.
#[derive(Debug)]
pub struct SequenceReader<'r> {
    header: SequenceHeader,
    stream: FrameStream<'r>,
    next: usize,
    source: PathBuf,
    /// One stored colour frame, converted into the caller's buffer (empty for one-channel files).
    colour: Vec<u8>,
}

impl SequenceReader<'static> {
    /// Opens a sequence file (format from the extension) and reads its header.
    pub fn open(path: &Path, options: &ReadOptions) -> Result<Self> {
        let format =
            SequenceFormat::from_path(path).ok_or_else(|| UltrasoundError::Unsupported {
                at: Location::file(path),
                what: "unknown extension (expected .mha, .mhd, .nrrd or .nhdr)".to_string(),
            })?;
        let file = File::open(path).map_err(|e| io_error(path, e))?;
        let len = file.metadata().map_err(|e| io_error(path, e))?.len();
        let open_detached = |name: &Path| -> Result<(Box<dyn Read>, u64, PathBuf)> {
            let data_path = path.parent().unwrap_or(Path::new(".")).join(name);
            let f = File::open(&data_path).map_err(|e| io_error(&data_path, e))?;
            let n = f.metadata().map_err(|e| io_error(&data_path, e))?.len();
            Ok((Box::new(BufReader::new(f)), n, data_path))
        };
        Self::build(
            BufReader::new(file),
            len,
            path,
            format,
            options,
            open_detached,
        )
    }
}

impl<'r> SequenceReader<'r> {
    /// Reads the header of a whole `.mha` / `.nrrd` file held in memory (data inline).
    pub fn from_bytes(
        bytes: &'r [u8],
        format: SequenceFormat,
        options: &ReadOptions,
    ) -> Result<Self> {
        let path = Path::new(MEMORY_SOURCE);
        let no_detached = |name: &Path| -> Result<(Box<dyn Read + 'r>, u64, PathBuf)> {
            Err(UltrasoundError::Unsupported {
                at: Location::file(path),
                what: format!(
                    "detached data file {} when reading from memory",
                    name.display()
                ),
            })
        };
        Self::build(
            bytes,
            bytes.len() as u64,
            path,
            format,
            options,
            no_detached,
        )
    }

    fn build<R: BufRead + 'r>(
        reader: R,
        total_len: u64,
        path: &Path,
        format: SequenceFormat,
        options: &ReadOptions,
        open_detached: impl FnOnce(&Path) -> Result<(Box<dyn Read + 'r>, u64, PathBuf)>,
    ) -> Result<Self> {
        let mut lines = LineReader::new(reader, path);
        let parsed = match format {
            SequenceFormat::MetaImage => metaimage::parse_header(&mut lines, path, options)?,
            SequenceFormat::Nrrd => nrrd::parse_header(&mut lines, path, options)?,
        };
        let offset = lines.offset;
        let bpp = parsed.pixel_type.bytes();
        let channels = parsed.channels.max(1);
        let dims = [parsed.width, parsed.height, parsed.frame_count];
        let expected = pixels::declared_size(dims, bpp * channels, options.max_pixel_bytes, path)?;
        let (source, available, data_path): (Box<dyn Read + 'r>, u64, PathBuf) = match &parsed.data
        {
            DataLocation::Inline => (
                Box::new(lines.into_inner()),
                total_len.saturating_sub(offset),
                path.to_path_buf(),
            ),
            DataLocation::File(name) => open_detached(name)?,
        };
        let stored = pixels::check_stored_size(
            parsed.encoding,
            expected,
            available,
            parsed.compressed_size,
            &data_path,
        )?;
        let frame_bytes = parsed.width * parsed.height * bpp * channels;
        let stream = FrameStream::new(
            source,
            stored,
            parsed.encoding,
            frame_bytes,
            parsed.frame_count,
            parsed.big_endian && bpp == 2,
            &data_path,
        );
        Ok(Self {
            header: SequenceHeader::from_parsed(parsed),
            stream,
            next: 0,
            source: path.to_path_buf(),
            colour: Vec::new(),
        })
    }

    /// The header (all per-frame fields are known before any pixel is read).
    pub fn header(&self) -> &SequenceHeader {
        &self.header
    }

    /// Reads the next frame's image into `image` (resized to one frame) and returns its index, or `None` after the
    /// last frame.
    pub fn read_next(&mut self, image: &mut Vec<u8>) -> Result<Option<usize>> {
        if self.next >= self.header.frames.len() {
            return Ok(None);
        }
        if !self.next_frame(image)? {
            return Ok(None);
        }
        self.next += 1;
        Ok(Some(self.next - 1))
    }

    /// Reads the next stored frame into `image` (one channel, resized to one frame), converting colour; `false`
    /// after the last frame.
    fn next_frame(&mut self, image: &mut Vec<u8>) -> Result<bool> {
        let n = self.header.frame_bytes();
        if n == 0 {
            image.clear();
            return Ok(true);
        }
        let channels = self.header.source_channels;
        if channels <= 1 {
            image.resize(n, 0);
            return self.stream.next_into(image);
        }
        self.colour.resize(n * channels, 0);
        if !self.stream.next_into(&mut self.colour)? {
            return Ok(false);
        }
        colour::luma_into(&self.colour, channels, image);
        Ok(true)
    }

    /// Reads every frame into a [`Sequence`] (one allocation of the declared size). Call it on a fresh reader:
    /// after [`SequenceReader::read_next`] it is an [`UltrasoundError::InvalidSequence`].
    pub fn read_all(mut self) -> Result<Sequence> {
        if self.next != 0 {
            return Err(UltrasoundError::InvalidSequence(format!(
                "read_all after {} frames were read with read_next",
                self.next
            )));
        }
        let n = self.header.frame_bytes();
        let frames = self.header.frames.len();
        let mut pixels = vec![0u8; n * frames];
        if n > 0 {
            let mut grey = Vec::new();
            for chunk in pixels.chunks_exact_mut(n) {
                if self.header.source_channels > 1 {
                    if !self.next_frame(&mut grey)? || grey.len() != n {
                        return Err(UltrasoundError::InvalidSequence(format!(
                            "{}: the colour pixel data ended before the last frame",
                            self.source.display()
                        )));
                    }
                    chunk.copy_from_slice(&grey);
                } else {
                    self.stream.next_into(chunk)?;
                }
            }
        }
        Ok(Sequence {
            header: self.header,
            pixels,
            source: self.source,
        })
    }
}
