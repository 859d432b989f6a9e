//! An 8-bit grey image as the simulator writes it, and its PNG encoding.

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

use crate::error::{Result, SimError};

/// An 8-bit grey image, row-major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GreyFrame {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl GreyFrame {
    /// An image from its pixels (`width * height` bytes).
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Result<Self> {
        if data.len() != width as usize * height as usize || width == 0 || height == 0 {
            return Err(SimError::Encode {
                what: "image".into(),
                message: format!("{} bytes for a {width}x{height} image", data.len()),
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Width (pixels).
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height (pixels).
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixels, row-major.
    pub fn data(&self) -> &[u8] {
        &self.data
    }

    /// The image as PNG bytes (fast deflate, adaptive filters: deterministic for the same pixels).
    pub fn to_png(&self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
            .write_image(
                &self.data,
                self.width,
                self.height,
                image::ExtendedColorType::L8,
            )
            .map_err(|source| SimError::Png { source })?;
        Ok(out)
    }
}
