//! A diagnostic picture of one frame's segmentation, for the moment someone asks why a frame failed.
//!
//! Drawn over the grey frame (RGB, 8 bits per channel):
//! - a 2-pixel frame border: green when every pattern was found, red when not;
//! - the searched region (clip rectangle less the morphology margins): blue outline;
//! - every candidate line: a dim yellow segment from start to end point;
//! - every candidate: an orange cross with its rank (0 = brightest) in small digits beside it;
//! - the labelled echoes: circles, red for wire 1, green for wire 2, magenta for wire 3, joined by a white line per
//!   pattern.
//!
//! [`write_diagnostic_png`] saves it as a PNG (encoded here on `flate2`, no image library needed). The failure
//! reason is in [`FrameSegmentation::failure`]; print it beside the file name.

use std::path::Path;

use super::check_image;
use super::result::FrameSegmentation;
use crate::error::{Result, io_error};

/// An RGB picture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DiagnosticImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `width * height * 3` bytes, row-major, R G B.
    pub rgb: Vec<u8>,
}

type Rgb = [u8; 3];
const BORDER_OK: Rgb = [0, 200, 0];
const BORDER_FAILED: Rgb = [230, 0, 0];
const REGION: Rgb = [0, 128, 255];
const LINE: Rgb = [150, 150, 0];
const CANDIDATE: Rgb = [255, 140, 0];
const WIRE: [Rgb; 3] = [[255, 0, 0], [0, 255, 0], [255, 0, 255]];
const PATTERN_LINE: Rgb = [255, 255, 255];
/// Half-size (pixels) of a candidate's cross.
const CROSS_HALF_PX: i64 = 3;
/// Radius (pixels) of a labelled echo's circle.
const CIRCLE_RADIUS_PX: f64 = 6.0;

/// 3x5 digits, one row per entry, bit 2 = left column.
const DIGITS: [[u8; 5]; 10] = [
    [7, 5, 5, 5, 7],
    [2, 6, 2, 2, 7],
    [7, 1, 7, 4, 7],
    [7, 1, 7, 1, 7],
    [5, 5, 7, 1, 1],
    [7, 4, 7, 1, 7],
    [7, 4, 7, 5, 7],
    [7, 1, 1, 1, 1],
    [7, 5, 7, 5, 7],
    [7, 5, 7, 1, 7],
];

impl DiagnosticImage {
    fn put(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = (y as usize * self.width + x as usize) * 3;
            self.rgb[i..i + 3].copy_from_slice(&c);
        }
    }

    fn segment(&mut self, a: [f64; 2], b: [f64; 2], c: Rgb) {
        let steps = (b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil().max(1.0);
        if !steps.is_finite() {
            return;
        }
        let n = steps as i64;
        for k in 0..=n {
            let t = k as f64 / steps;
            let x = a[0] + (b[0] - a[0]) * t;
            let y = a[1] + (b[1] - a[1]) * t;
            self.put(x.round() as i64, y.round() as i64, c);
        }
    }

    fn circle(&mut self, p: [f64; 2], r: f64, c: Rgb) {
        let n = (2.0 * std::f64::consts::PI * r * 2.0).ceil() as usize;
        for k in 0..n {
            let t = k as f64 / n as f64 * 2.0 * std::f64::consts::PI;
            self.put(
                (p[0] + r * t.cos()).round() as i64,
                (p[1] + r * t.sin()).round() as i64,
                c,
            );
        }
    }

    fn number(&mut self, x: i64, y: i64, value: usize, c: Rgb) {
        let text = value.to_string();
        for (k, ch) in text.bytes().enumerate() {
            let glyph = DIGITS[usize::from(ch - b'0')];
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..3 {
                    if bits & (4 >> col) != 0 {
                        self.put(x + k as i64 * 4 + col, y + row as i64, c);
                    }
                }
            }
        }
    }
}

/// Draws `segmentation` over `image` (the frame it came from: 8-bit, `width * height`).
pub fn render_diagnostic(
    image: &[u8],
    width: usize,
    height: usize,
    segmentation: &FrameSegmentation,
) -> Result<DiagnosticImage> {
    check_image(image, width, height)?;
    let mut out = DiagnosticImage {
        width,
        height,
        rgb: image.iter().flat_map(|&v| [v, v, v]).collect(),
    };
    let border = if segmentation.is_success() {
        BORDER_OK
    } else {
        BORDER_FAILED
    };
    let (w, h) = (width as f64 - 1.0, height as f64 - 1.0);
    for inset in [0.0, 1.0] {
        let (x0, y0, x1, y1) = (inset, inset, w - inset, h - inset);
        out.segment([x0, y0], [x1, y0], border);
        out.segment([x1, y0], [x1, y1], border);
        out.segment([x1, y1], [x0, y1], border);
        out.segment([x0, y1], [x0, y0], border);
    }
    let r = segmentation.region;
    if !r.is_empty() {
        let (x0, y0, x1, y1) = (
            r.x0 as f64,
            r.y0 as f64,
            r.x1 as f64 - 1.0,
            r.y1 as f64 - 1.0,
        );
        out.segment([x0, y0], [x1, y0], REGION);
        out.segment([x1, y0], [x1, y1], REGION);
        out.segment([x1, y1], [x0, y1], REGION);
        out.segment([x0, y1], [x0, y0], REGION);
    }
    let pos = |i: usize| segmentation.candidates[i].position_px;
    for line in &segmentation.lines {
        out.segment(pos(line.start), pos(line.end), LINE);
    }
    for (rank, c) in segmentation.candidates.iter().enumerate() {
        let (x, y) = (
            c.position_px[0].round() as i64,
            c.position_px[1].round() as i64,
        );
        for d in -CROSS_HALF_PX..=CROSS_HALF_PX {
            out.put(x + d, y, CANDIDATE);
            out.put(x, y + d, CANDIDATE);
        }
        out.number(
            x + CROSS_HALF_PX + 2,
            y + CROSS_HALF_PX + 1,
            rank,
            CANDIDATE,
        );
    }
    for pattern in segmentation.patterns() {
        let [p1, p2, p3] = pattern.points_px;
        out.segment(p1, p2, PATTERN_LINE);
        out.segment(p2, p3, PATTERN_LINE);
        for (p, c) in pattern.points_px.iter().zip(WIRE) {
            out.circle(*p, CIRCLE_RADIUS_PX, c);
        }
    }
    Ok(out)
}

/// Draws `segmentation` over `image` and writes it as a PNG file.
pub fn write_diagnostic_png(
    path: impl AsRef<Path>,
    image: &[u8],
    width: usize,
    height: usize,
    segmentation: &FrameSegmentation,
) -> Result<()> {
    let path = path.as_ref();
    let picture = render_diagnostic(image, width, height, segmentation)?;
    let bytes = encode_png_rgb(&picture).map_err(|e| io_error(path, e))?;
    std::fs::write(path, bytes).map_err(|e| io_error(path, e))
}

/// Encodes an RGB picture as a PNG (8-bit truecolour, no filtering, zlib level 6).
pub fn encode_png_rgb(picture: &DiagnosticImage) -> std::io::Result<Vec<u8>> {
    use std::io::Write;
    let too_large = || std::io::Error::other("image too large for PNG");
    let width = u32::try_from(picture.width).map_err(|_| too_large())?;
    let height = u32::try_from(picture.height).map_err(|_| too_large())?;
    let row = picture.width * 3;
    let mut raw = Vec::with_capacity((row + 1) * picture.height);
    for r in picture.rgb.chunks_exact(row.max(1)) {
        raw.push(0); // filter type None
        raw.extend_from_slice(r);
    }
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::new(6));
    z.write_all(&raw)?;
    let idat = z.finish()?;
    let mut png = Vec::with_capacity(idat.len() + 64);
    png.extend_from_slice(b"\x89PNG\r\n\x1a\n");
    let mut ihdr = Vec::with_capacity(13);
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]); // 8-bit, truecolour, deflate, adaptive filtering, no interlace
    for (kind, data) in [
        (b"IHDR", &ihdr[..]),
        (b"IDAT", &idat[..]),
        (b"IEND", &[][..]),
    ] {
        let len = u32::try_from(data.len()).map_err(|_| too_large())?;
        png.extend_from_slice(&len.to_be_bytes());
        let mut crc = flate2::Crc::new();
        crc.update(kind);
        crc.update(data);
        png.extend_from_slice(kind);
        png.extend_from_slice(data);
        png.extend_from_slice(&crc.sum().to_be_bytes());
    }
    Ok(png)
}
