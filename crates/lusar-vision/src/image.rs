//! A light 8-bit grey image ([`GreyImage`]), loading from PNG/JPEG, and the float sampling the detector needs.
//!
//! ## Conventions
//! Row-major, one byte per pixel, no padding: pixel `(x, y)` is `data[y * width + x]`. Pixel `(0, 0)` is the centre
//! of the top-left pixel, x to the right, y down (OpenCV's convention): the pixel `(x, y)` covers the square
//! `[x - 0.5, x + 0.5] x [y - 0.5, y + 0.5]`, and `GreyImage::bilinear` at integer coordinates returns the pixel's
//! value exactly. Colour files are converted to luma by the `image` crate (Rec. 709 weights).

use std::path::Path;

use crate::error::{Result, VisionError};

/// An 8-bit grey image with at least one pixel.
#[derive(Clone, PartialEq, Eq)]
pub struct GreyImage {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl std::fmt::Debug for GreyImage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "GreyImage({}x{})", self.width, self.height)
    }
}

impl GreyImage {
    /// An image from its row-major pixels; errors if a dimension is zero or the buffer has the wrong length.
    pub fn from_raw(width: u32, height: u32, data: Vec<u8>) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(VisionError::EmptyImage { width, height });
        }
        let expected = width as usize * height as usize;
        if data.len() != expected {
            return Err(VisionError::BufferSize {
                width,
                height,
                len: data.len(),
                expected,
            });
        }
        Ok(GreyImage {
            width,
            height,
            data,
        })
    }

    /// A uniform image of value `value`.
    pub fn filled(width: u32, height: u32, value: u8) -> Result<Self> {
        Self::from_raw(width, height, vec![value; width as usize * height as usize])
    }

    /// Loads a PNG or JPEG file (any bit depth or colour type) as 8-bit grey.
    ///
    /// Errors: [`VisionError::Io`] if the file cannot be read, [`VisionError::Decode`] if it is not a decodable image,
    /// [`VisionError::TooLarge`] if its header claims more pixels than lusar decodes, [`VisionError::EmptyImage`] if
    /// it has no pixels.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| VisionError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::decode(&bytes).map_err(|e| match e {
            VisionError::Decode { source, .. } => VisionError::Decode {
                path: path.to_path_buf(),
                source,
            },
            VisionError::TooLarge { width, height, .. } => VisionError::TooLarge {
                path: path.to_path_buf(),
                width,
                height,
            },
            other => other,
        })
    }

    /// Decodes an in-memory PNG or JPEG file as 8-bit grey (errors as [`GreyImage::load`], with an empty path).
    /// Strict: a truncated file, or one whose header claims more pixels than its data holds, is an error, and a
    /// header over [`crate::decode::MAX_IMAGE_SIDE`] or [`crate::decode::MAX_IMAGE_PIXELS`] is refused before any
    /// pixel is decoded (see [`crate::decode`]).
    pub fn decode(bytes: &[u8]) -> Result<Self> {
        let (width, height, data) = crate::decode::decode_grey(bytes)?;
        Self::from_raw(width, height, data)
    }

    /// The image as the bytes of an 8-bit grey PNG file (for an atomic write by the caller).
    pub fn encode_png(&self) -> Result<Vec<u8>> {
        use image::ImageEncoder;
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(
                &self.data,
                self.width,
                self.height,
                image::ExtendedColorType::L8,
            )
            .map_err(|source| VisionError::Encode {
                path: Default::default(),
                source,
            })?;
        Ok(out)
    }

    /// Writes the image as an 8-bit grey PNG.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        image::save_buffer_with_format(
            path,
            &self.data,
            self.width,
            self.height,
            image::ExtendedColorType::L8,
            image::ImageFormat::Png,
        )
        .map_err(|source| VisionError::Encode {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Width in pixels (at least 1).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels (at least 1).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The row-major pixels.
    pub fn data(&self) -> &[u8] {
        &self.data
    }

    /// The row-major pixels, writable (the size cannot change).
    pub fn data_mut(&mut self) -> &mut [u8] {
        &mut self.data
    }

    /// The pixel at `(x, y)`, or `None` outside the image.
    pub fn get(&self, x: u32, y: u32) -> Option<u8> {
        if x < self.width && y < self.height {
            Some(self.data[y as usize * self.width as usize + x as usize])
        } else {
            None
        }
    }

    /// The pixel at `(x, y)` with coordinates clamped into the image (edge pixels repeat outwards).
    #[inline]
    pub(crate) fn get_clamped(&self, x: i64, y: i64) -> u8 {
        let xi = x.clamp(0, self.width as i64 - 1) as usize;
        let yi = y.clamp(0, self.height as i64 - 1) as usize;
        self.data[yi * self.width as usize + xi]
    }

    /// Bilinear interpolation at `(x, y)` (pixel centres at integers), edge pixels repeated outwards; `NaN` input
    /// gives the top-left pixel's neighbourhood rather than a panic.
    #[inline]
    pub(crate) fn bilinear(&self, x: f32, y: f32) -> f32 {
        let x = if x.is_finite() { x } else { 0.0 };
        let y = if y.is_finite() { y } else { 0.0 };
        // Floor without a libm call (the x86-64 baseline has no rounding instruction); huge values saturate.
        let floor = |v: f32| {
            let t = v as i64;
            t - (v < t as f32) as i64
        };
        let (xi, yi) = (floor(x), floor(y));
        let fx = x - xi as f32;
        let fy = y - yi as f32;
        let (w, h) = (self.width as i64, self.height as i64);
        let (p00, p10, p01, p11) = if xi >= 0 && yi >= 0 && xi + 1 < w && yi + 1 < h {
            let o = (yi * w + xi) as usize;
            let wu = w as usize;
            let d = &self.data;
            (
                d[o] as f32,
                d[o + 1] as f32,
                d[o + wu] as f32,
                d[o + wu + 1] as f32,
            )
        } else {
            self.corners_clamped(xi, yi)
        };
        let top = p00 + fx * (p10 - p00);
        let bottom = p01 + fx * (p11 - p01);
        top + fy * (bottom - top)
    }

    /// The four pixels `(xi, yi)`, `(xi + 1, yi)`, `(xi, yi + 1)`, `(xi + 1, yi + 1)` with coordinates clamped into
    /// the image: [`GreyImage::bilinear`]'s rare path near the border, kept out of its inlined body.
    #[cold]
    #[inline(never)]
    fn corners_clamped(&self, xi: i64, yi: i64) -> (f32, f32, f32, f32) {
        (
            self.get_clamped(xi, yi) as f32,
            self.get_clamped(xi + 1, yi) as f32,
            self.get_clamped(xi, yi + 1) as f32,
            self.get_clamped(xi + 1, yi + 1) as f32,
        )
    }

    /// The image at half resolution: each pixel the mean of a 2x2 block (a trailing odd row or column is dropped);
    /// `None` if either side would be empty. Pixel `(x, y)` of the result is centred at `(2x + 0.5, 2y + 0.5)` of
    /// this image.
    pub fn half(&self) -> Option<GreyImage> {
        let (w, h) = (self.width as usize / 2, self.height as usize / 2);
        if w == 0 || h == 0 {
            return None;
        }
        let sw = self.width as usize;
        let mut data = vec![0u8; w * h];
        // Vertical pair sums first (a plain zipped loop, which vectorises), then horizontal pairs.
        let mut col = vec![0u16; 2 * w];
        for (y, out) in data.chunks_exact_mut(w).enumerate() {
            let r0 = &self.data[2 * y * sw..2 * y * sw + 2 * w];
            let r1 = &self.data[(2 * y + 1) * sw..(2 * y + 1) * sw + 2 * w];
            for ((c, &a), &b) in col.iter_mut().zip(r0).zip(r1) {
                *c = a as u16 + b as u16;
            }
            for (o, pair) in out.iter_mut().zip(col.chunks_exact(2)) {
                *o = ((pair[0] + pair[1] + 2) >> 2) as u8;
            }
        }
        GreyImage::from_raw(w as u32, h as u32, data).ok()
    }

    /// A copy of the pixels in `roi` (clipped to the image); `None` if nothing of it is inside.
    pub(crate) fn crop(&self, roi: Roi) -> Option<GreyImage> {
        let r = roi.clipped(self.width, self.height)?;
        let (x0, w) = (r.x as usize, r.width as usize);
        let sw = self.width as usize;
        let mut data = Vec::with_capacity(r.area());
        for y in r.y as usize..(r.y + r.height) as usize {
            data.extend_from_slice(&self.data[y * sw + x0..y * sw + x0 + w]);
        }
        GreyImage::from_raw(r.width, r.height, data).ok()
    }

    /// Whether `(x, y)` lies at least `margin` pixels inside the image's pixel centres.
    #[inline]
    pub(crate) fn contains(&self, x: f32, y: f32, margin: f32) -> bool {
        x >= margin
            && y >= margin
            && x <= self.width as f32 - 1.0 - margin
            && y <= self.height as f32 - 1.0 - margin
    }
}

/// A rectangle of pixels: columns `x..x + width`, rows `y..y + height` (pixel indices, so pixel `(x, y)` is the
/// rectangle's top-left pixel).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Roi {
    /// First column.
    pub x: u32,
    /// First row.
    pub y: u32,
    /// Columns (at least 1 in a clipped region).
    pub width: u32,
    /// Rows (at least 1 in a clipped region).
    pub height: u32,
}

impl Roi {
    /// The whole of `image`.
    pub(crate) fn full(image: &GreyImage) -> Self {
        Roi {
            x: 0,
            y: 0,
            width: image.width(),
            height: image.height(),
        }
    }

    /// The part inside a `width x height` image, `None` if nothing is left.
    pub(crate) fn clipped(&self, width: u32, height: u32) -> Option<Roi> {
        let x1 = self.x.saturating_add(self.width).min(width);
        let y1 = self.y.saturating_add(self.height).min(height);
        (self.x < x1 && self.y < y1).then(|| Roi {
            x: self.x,
            y: self.y,
            width: x1 - self.x,
            height: y1 - self.y,
        })
    }

    /// The pixels within `margin` of the box `[x0, x1] x [y0, y1]` (pixel positions), clipped to a `width x height`
    /// image; `None` if that is empty or a bound is not finite.
    pub(crate) fn around(
        [x0, y0, x1, y1]: [f32; 4],
        margin: f32,
        width: u32,
        height: u32,
    ) -> Option<Roi> {
        if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
            return None;
        }
        let lo = |v: f32| (v - margin).floor().max(0.0) as u32;
        let hi = |v: f32, n: u32| ((v + margin).ceil().max(-1.0) + 1.0).min(n as f32) as u32;
        let (ax, ay, bx, by) = (lo(x0), lo(y0), hi(x1, width), hi(y1, height));
        (ax < bx && ay < by)
            .then(|| Roi {
                x: ax,
                y: ay,
                width: bx - ax,
                height: by - ay,
            })
            .and_then(|r| r.clipped(width, height))
    }

    /// The region at half resolution ([`GreyImage::half`]): every half pixel whose 2x2 block meets this one.
    pub fn half(&self) -> Roi {
        let (x0, y0) = (self.x / 2, self.y / 2);
        let x1 = (self.x + self.width).div_ceil(2);
        let y1 = (self.y + self.height).div_ceil(2);
        Roi {
            x: x0,
            y: y0,
            width: (x1 - x0).max(1),
            height: (y1 - y0).max(1),
        }
    }

    /// Number of pixels.
    pub(crate) fn area(&self) -> usize {
        self.width as usize * self.height as usize
    }
}
