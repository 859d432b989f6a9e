//! A light 8-bit grey image ([`GreyImage`]), loading from PNG/JPEG, and the float sampling the detector needs.
//!
//! ## Conventions
//! Row-major, one byte per pixel, no padding: pixel `(x, y)` is `data[y * width + x]`. Pixel `(0, 0)` is the centre
//! of the top-left pixel, x to the right, y down (OpenCV's convention): the pixel `(x, y)` covers the square
//! `[x - 0.5, x + 0.5] x [y - 0.5, y + 0.5]`, and [`GreyImage::bilinear`] at integer coordinates returns the pixel's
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
    /// [`VisionError::EmptyImage`] if it has no pixels.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| VisionError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::decode(&bytes).map_err(|e| match e {
            VisionError::Decode { reason, .. } => VisionError::Decode {
                path: path.to_path_buf(),
                reason,
            },
            other => other,
        })
    }

    /// Decodes an in-memory PNG or JPEG file as 8-bit grey (errors as [`GreyImage::load`], with an empty path).
    pub fn decode(bytes: &[u8]) -> Result<Self> {
        let decoded = image::load_from_memory(bytes).map_err(|e| VisionError::Decode {
            path: Default::default(),
            reason: e.to_string(),
        })?;
        let luma = decoded.into_luma8();
        let (width, height) = luma.dimensions();
        Self::from_raw(width, height, luma.into_raw())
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
        .map_err(|e| VisionError::Encode {
            path: path.to_path_buf(),
            reason: e.to_string(),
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
    pub fn get_clamped(&self, x: i64, y: i64) -> u8 {
        let xi = x.clamp(0, self.width as i64 - 1) as usize;
        let yi = y.clamp(0, self.height as i64 - 1) as usize;
        self.data[yi * self.width as usize + xi]
    }

    /// Bilinear interpolation at `(x, y)` (pixel centres at integers), edge pixels repeated outwards; `NaN` input
    /// gives the top-left pixel's neighbourhood rather than a panic.
    #[inline]
    pub fn bilinear(&self, x: f32, y: f32) -> f32 {
        let x = if x.is_finite() { x } else { 0.0 };
        let y = if y.is_finite() { y } else { 0.0 };
        let x0 = x.floor();
        let y0 = y.floor();
        let fx = x - x0;
        let fy = y - y0;
        let (xi, yi) = (x0 as i64, y0 as i64);
        let p00 = self.get_clamped(xi, yi) as f32;
        let p10 = self.get_clamped(xi + 1, yi) as f32;
        let p01 = self.get_clamped(xi, yi + 1) as f32;
        let p11 = self.get_clamped(xi + 1, yi + 1) as f32;
        let top = p00 + fx * (p10 - p00);
        let bottom = p01 + fx * (p11 - p01);
        top + fy * (bottom - top)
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
        for (y, out) in data.chunks_exact_mut(w).enumerate() {
            let r0 = &self.data[2 * y * sw..2 * y * sw + 2 * w];
            let r1 = &self.data[(2 * y + 1) * sw..(2 * y + 1) * sw + 2 * w];
            for (x, o) in out.iter_mut().enumerate() {
                let s = r0[2 * x] as u16
                    + r0[2 * x + 1] as u16
                    + r1[2 * x] as u16
                    + r1[2 * x + 1] as u16;
                *o = ((s + 2) >> 2) as u8;
            }
        }
        GreyImage::from_raw(w as u32, h as u32, data).ok()
    }

    /// Whether `(x, y)` lies at least `margin` pixels inside the image's pixel centres.
    #[inline]
    pub fn contains(&self, x: f32, y: f32, margin: f32) -> bool {
        x >= margin
            && y >= margin
            && x <= self.width as f32 - 1.0 - margin
            && y <= self.height as f32 - 1.0 - margin
    }
}
