//! Reading pixel data one frame at a time, with bounded memory.
//!
//! Before anything is allocated the declared size `width * height * frames * bytes_per_pixel` is computed with
//! overflow checks and compared with [`MAX_PIXEL_DATA_BYTES`] (or the caller's limit), with the bytes actually in
//! the file (raw data), and with the most that the compressed bytes could expand to (`DEFLATE_MAX_RATIO`).
//! Decompression then produces one frame at a time and stops one byte past the declared size, so a stream that
//! expands further is reported without ever holding more than the declared size plus one byte.

use std::io::{ErrorKind, Read};
use std::path::{Path, PathBuf};

use flate2::read::{MultiGzDecoder, ZlibDecoder};

use super::header::PixelEncoding;
use crate::error::{Location, Result, UltrasoundError, io_error};

/// Default limit on the declared pixel data of one sequence (4 GiB). The fCal calibration sequence is 95 MB
/// (188 frames of 820x616); an hour of 640x480 frames at 10 Hz is 11 GB and would be read with a raised limit
/// ([`super::ReadOptions::max_pixel_bytes`]) or frame by frame ([`super::SequenceReader`]).
pub const MAX_PIXEL_DATA_BYTES: u64 = 4 << 30;

/// Deflate (zlib, gzip) cannot expand its input more than 1032:1: the longest match (258 bytes) costs at least
/// two bits (zlib's technical notes, "Maximum compression factor"). A header whose declared size is more than this
/// times the compressed size plus [`DEFLATE_SLACK_BYTES`] cannot be right, and is refused before decompressing.
pub(crate) const DEFLATE_MAX_RATIO: u64 = 1032;

/// Allowance for stream headers and block overhead in the [`DEFLATE_MAX_RATIO`] check (bytes), so that tiny
/// streams (a few bytes expanding to a few hundred) are not refused.
pub(crate) const DEFLATE_SLACK_BYTES: u64 = 4096;

/// Computes `width * height * frames * bytes_per_pixel`, refusing overflow and sizes above `limit`.
pub(crate) fn declared_size(
    dims: [usize; 3],
    bytes_per_pixel: usize,
    limit: u64,
    path: &Path,
) -> Result<u64> {
    let total = [dims[0], dims[1], dims[2], bytes_per_pixel]
        .iter()
        .try_fold(1u64, |acc, &d| acc.checked_mul(d as u64));
    match total {
        Some(t) if t <= limit => Ok(t),
        Some(t) => Err(UltrasoundError::TooLarge {
            at: Location::file(path),
            bytes: t,
            limit,
        }),
        None => Err(UltrasoundError::TooLarge {
            at: Location::file(path),
            bytes: u64::MAX,
            limit,
        }),
    }
}

/// Checks that `available` bytes of the given encoding can hold `expected` bytes of pixels, and returns how many
/// bytes of the file to hand to the decoder.
pub(crate) fn check_stored_size(
    encoding: PixelEncoding,
    expected: u64,
    available: u64,
    compressed_size: Option<u64>,
    path: &Path,
) -> Result<u64> {
    let at = || Location::file(path);
    match encoding {
        PixelEncoding::Raw => {
            if available < expected {
                return Err(UltrasoundError::Truncated {
                    at: at(),
                    what: "uncompressed pixel data".to_string(),
                    expected,
                    available,
                });
            }
            if available > expected {
                return Err(UltrasoundError::DataSizeMismatch {
                    at: at(),
                    expected,
                    found: format!("{available} bytes of uncompressed data"),
                });
            }
            Ok(expected)
        }
        PixelEncoding::Zlib | PixelEncoding::Gzip => {
            let stored = match compressed_size {
                Some(c) if c > available => {
                    return Err(UltrasoundError::Truncated {
                        at: at(),
                        what: "compressed pixel data (CompressedDataSize)".to_string(),
                        expected: c,
                        available,
                    });
                }
                Some(c) => c,
                None => available,
            };
            let most = stored
                .saturating_mul(DEFLATE_MAX_RATIO)
                .saturating_add(DEFLATE_SLACK_BYTES);
            if expected > most {
                return Err(UltrasoundError::DataSizeMismatch {
                    at: at(),
                    expected,
                    found: format!(
                        "only {stored} compressed bytes, which expand to at most {most} bytes"
                    ),
                });
            }
            Ok(stored)
        }
    }
}

/// Produces the frames of a pixel stream one at a time.
pub(crate) struct FrameStream<'r> {
    reader: Box<dyn Read + 'r>,
    encoding: PixelEncoding,
    frame_bytes: usize,
    frames_left: usize,
    read_so_far: u64,
    expected: u64,
    swap16: bool,
    path: PathBuf,
}

impl std::fmt::Debug for FrameStream<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameStream")
            .field("encoding", &self.encoding)
            .field("frame_bytes", &self.frame_bytes)
            .field("frames_left", &self.frames_left)
            .finish_non_exhaustive()
    }
}

impl<'r> FrameStream<'r> {
    /// `stored` bytes of `source` hold `frames` frames of `frame_bytes` each in `encoding`. `swap16` swaps the
    /// bytes of 16-bit pixels (big-endian files) so that frames come out little-endian.
    pub fn new<R: Read + 'r>(
        source: R,
        stored: u64,
        encoding: PixelEncoding,
        frame_bytes: usize,
        frames: usize,
        swap16: bool,
        path: &Path,
    ) -> Self {
        let limited = source.take(stored);
        let reader: Box<dyn Read + 'r> = match encoding {
            PixelEncoding::Raw => Box::new(limited),
            PixelEncoding::Zlib => Box::new(ZlibDecoder::new(limited)),
            PixelEncoding::Gzip => Box::new(MultiGzDecoder::new(limited)),
        };
        Self {
            reader,
            encoding,
            frame_bytes,
            frames_left: if frame_bytes == 0 { 0 } else { frames },
            read_so_far: 0,
            expected: frame_bytes as u64 * frames as u64,
            swap16,
            path: path.to_path_buf(),
        }
    }

    /// Reads the next frame into `out` (which must hold exactly one frame); `false` when there are no more frames.
    /// After the last frame, checks that the stream holds nothing more.
    pub fn next_into(&mut self, out: &mut [u8]) -> Result<bool> {
        if self.frames_left == 0 {
            return Ok(false);
        }
        debug_assert_eq!(out.len(), self.frame_bytes);
        let got = self.fill(out)?;
        self.read_so_far += got as u64;
        if got < out.len() {
            return Err(UltrasoundError::DataSizeMismatch {
                at: Location::file(&self.path),
                expected: self.expected,
                found: format!(
                    "the {} data ends after {} bytes",
                    self.encoding_name(),
                    self.read_so_far
                ),
            });
        }
        if self.swap16 {
            for pair in out.chunks_exact_mut(2) {
                pair.swap(0, 1);
            }
        }
        self.frames_left -= 1;
        if self.frames_left == 0 && self.encoding != PixelEncoding::Raw {
            let mut one = [0u8; 1];
            if self.fill(&mut one)? > 0 {
                return Err(UltrasoundError::DataSizeMismatch {
                    at: Location::file(&self.path),
                    expected: self.expected,
                    found: format!(
                        "the {} data expands to more than that; decompression stopped",
                        self.encoding_name()
                    ),
                });
            }
        }
        Ok(true)
    }

    fn encoding_name(&self) -> &'static str {
        match self.encoding {
            PixelEncoding::Raw => "uncompressed",
            PixelEncoding::Zlib => "zlib",
            PixelEncoding::Gzip => "gzip",
        }
    }

    /// Reads until `buf` is full or the stream ends; returns the bytes read.
    fn fill(&mut self, buf: &mut [u8]) -> Result<usize> {
        let mut filled = 0;
        while filled < buf.len() {
            match self.reader.read(&mut buf[filled..]) {
                Ok(0) => break,
                Ok(n) => filled += n,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) if e.kind() == ErrorKind::UnexpectedEof => break,
                Err(source)
                    if matches!(
                        source.kind(),
                        ErrorKind::InvalidData | ErrorKind::InvalidInput
                    ) && self.encoding != PixelEncoding::Raw =>
                {
                    return Err(UltrasoundError::Corrupt {
                        at: Location::file(&self.path),
                        stream: self.encoding_name(),
                        source,
                    });
                }
                Err(e) => return Err(io_error(&self.path, e)),
            }
        }
        Ok(filled)
    }
}
