//! Images whose pixels are not square: one field of an interlaced frame (every other line of a 1920x1080 frame,
//! stored as 1920x540, each pixel twice as tall as wide).
//!
//! A board in such an image is squashed: its squares are half as tall as wide, which no checkerboard detector
//! expects. [`AspectDetector`] stretches the image to square pixels, detects there, and gives the corners back in the
//! field's own pixel coordinates, as scikit-surgery's `scale=(1, 2)` does.
//!
//! ## Conventions
//! `aspect` is a pixel's height over its width (2 for a field). Pixel centres are integers, `(0, 0)` the centre of
//! the first pixel, in both images. Row `k` of the stretched image (height `round(aspect * h)`) samples field row
//! `y = (k + 0.5) / aspect - 0.5` (linear interpolation between the two nearest rows, clamped at the borders): the
//! stretched image covers the same extent `[-0.5, h - 0.5]` as the field. A corner found at `(x, y_s)` is at
//! `(x, (y_s + 0.5) / aspect - 0.5)` in the field.

use crate::board::BoardSpec;
use crate::detector::{BoardDetection, BoardDetector};
use crate::error::{Result, VisionError};
use crate::image::GreyImage;

/// The pixel aspect assumed for an image whose width is at least this many times its height when none is given:
/// a field of a 16:9 or 4:3 frame (1920x540: 3.6, 720x243 or 720x288: 3.0 or 2.5), where a frame of square pixels
/// is at most 2.4:1 (the widest cinema format).
pub const FIELD_WIDTH_OVER_HEIGHT: f64 = 2.5;

/// Largest pixel aspect accepted (either way): beyond, the stretched image is mostly interpolation.
pub const MAX_PIXEL_ASPECT: f64 = 8.0;

/// The pixel aspect to use for a `width x height` image: `given` if any, else 2 when the image is shaped like one
/// field of an interlaced frame (width at least [`FIELD_WIDTH_OVER_HEIGHT`] times the height), else 1. The second
/// value is true when the aspect was guessed from the size (callers say so).
pub fn pixel_aspect_for(width: u32, height: u32, given: Option<f64>) -> (f64, bool) {
    match given {
        Some(a) => (a, false),
        None if height > 0 && f64::from(width) >= FIELD_WIDTH_OVER_HEIGHT * f64::from(height) => {
            (2.0, true)
        }
        None => (1.0, false),
    }
}

/// Checks a pixel aspect: finite, in `[1 / MAX_PIXEL_ASPECT, MAX_PIXEL_ASPECT]`.
pub fn check_pixel_aspect(aspect: f64) -> Result<()> {
    if aspect.is_finite() && (1.0 / MAX_PIXEL_ASPECT..=MAX_PIXEL_ASPECT).contains(&aspect) {
        Ok(())
    } else {
        Err(VisionError::InvalidConfig {
            field: "pixel_aspect",
            value: aspect,
            reason: "must be a pixel's height over its width, from 1/8 to 8 (2 for one field of an interlaced frame)",
        })
    }
}

/// `image` resampled to square pixels: `round(aspect * height)` rows, each interpolated linearly between the two
/// nearest rows of `image` (see the module documentation).
pub fn to_square_pixels(image: &GreyImage, aspect: f64) -> Result<GreyImage> {
    check_pixel_aspect(aspect)?;
    let (w, h) = (image.width() as usize, image.height() as usize);
    let rows = ((aspect * h as f64).round() as usize).max(1);
    let src = image.data();
    let mut out = vec![0u8; w * rows];
    for (k, row) in out.chunks_exact_mut(w.max(1)).enumerate() {
        let y = ((k as f64 + 0.5) / aspect - 0.5).clamp(0.0, (h.max(1) - 1) as f64);
        let y0 = y.floor() as usize;
        let y1 = (y0 + 1).min(h.max(1) - 1);
        let t = (y - y0 as f64) as f32;
        let (a, b) = (&src[y0 * w..(y0 + 1) * w], &src[y1 * w..(y1 + 1) * w]);
        for ((o, &p), &q) in row.iter_mut().zip(a).zip(b) {
            *o = (f32::from(p) * (1.0 - t) + f32::from(q) * t).round() as u8;
        }
    }
    GreyImage::from_raw(image.width(), rows as u32, out)
}

/// A point of the square-pixel image in the original image's pixels.
pub fn from_square_pixels(xy: [f64; 2], aspect: f64) -> [f64; 2] {
    [xy[0], (xy[1] + 0.5) / aspect - 0.5]
}

/// Detects in images of non-square pixels with another detector (see the module documentation).
#[derive(Debug, Clone)]
pub struct AspectDetector<D> {
    /// The detector run on the square-pixel image.
    pub inner: D,
    /// A pixel's height over its width; `None`: from each image's size ([`pixel_aspect_for`]).
    pub aspect: Option<f64>,
}

impl<D: BoardDetector> BoardDetector for AspectDetector<D> {
    fn detect(&self, image: &GreyImage, board: &BoardSpec) -> Result<Option<BoardDetection>> {
        let (aspect, _) = pixel_aspect_for(image.width(), image.height(), self.aspect);
        if aspect == 1.0 {
            return self.inner.detect(image, board);
        }
        let square = to_square_pixels(image, aspect)?;
        let Some(mut d) = self.inner.detect(&square, board)? else {
            return Ok(None);
        };
        for c in &mut d.corners {
            c.xy = from_square_pixels(c.xy, aspect);
        }
        Ok(Some(d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_field_is_guessed_from_its_shape_only() {
        assert_eq!(pixel_aspect_for(1920, 540, None), (2.0, true));
        assert_eq!(pixel_aspect_for(720, 243, None), (2.0, true));
        assert_eq!(pixel_aspect_for(1920, 1080, None), (1.0, false));
        assert_eq!(pixel_aspect_for(640, 480, None), (1.0, false));
        assert_eq!(pixel_aspect_for(1920, 540, Some(1.0)), (1.0, false));
    }

    #[test]
    fn stretching_keeps_the_extent_and_maps_back_exactly() {
        // A vertical ramp: value = 10 * row + 5.
        let (w, h) = (4u32, 6u32);
        let data: Vec<u8> = (0..w * h).map(|i| (10 * (i / w) + 5) as u8).collect();
        let field = GreyImage::from_raw(w, h, data).unwrap();
        let sq = to_square_pixels(&field, 2.0).unwrap();
        assert_eq!((sq.width(), sq.height()), (4, 12));
        // Square row k samples field row (k + 0.5) / 2 - 0.5: rows 1..=10 interpolate the ramp exactly.
        for k in 1..11u32 {
            let y = (f64::from(k) + 0.5) / 2.0 - 0.5;
            let expected = (10.0 * y + 5.0).round() as u8;
            assert_eq!(sq.get(0, k), Some(expected), "row {k}");
        }
        assert_eq!(from_square_pixels([1.0, 3.5], 2.0), [1.0, 1.5]);
        assert!(check_pixel_aspect(0.0).is_err() && check_pixel_aspect(f64::NAN).is_err());
        assert!(check_pixel_aspect(2.0).is_ok());
    }
}
