//! PLUS's ultrasound image orientation (`UltrasoundImageOrientation`) and the reorientation of frames to MF.
//!
//! # Definitions (PLUS's image model)
//! The two letters say which transducer direction the image's +x (columns) and +y (rows) axes point to:
//! - first letter, +x: `M` towards the **marked** side of the transducer, `U` towards the **unmarked** side;
//! - second letter, +y: `F` **far** from the transducer (depth grows down the rows), `N` towards the transducer
//!   (**near**).
//!
//! A third letter (`A`, `D`, `N`) describes the third axis of a 3-D volume; 2-D frames have none, so it changes
//! nothing here and is kept as written. `MF` is PLUS's reference orientation and the one the segmentation and the
//! calibration assume ([`crate::segmentation`]): the wire labels (which echo is wire 1 of an N) depend on it.
//!
//! # Reorientation
//! Going from any orientation to MF is a set of flips of the stored pixels, each its own inverse:
//! - `UF`: flip x, `x_mf = (W - 1) - x`, `y_mf = y`;
//! - `MN`: flip y, `x_mf = x`, `y_mf = (H - 1) - y`;
//! - `UN`: both.
//!
//! with (0, 0) the centre of the top-left pixel, `W`, `H` the frame size. [`Reorientation`] records which flips
//! were applied, so that a result in MF pixels maps back to the stored pixels: a calibration `probe_from_image`
//! found on the MF frames (what `lusar calibrate ultrasound` reports, as PLUS's `ImageToProbe` is for MF images)
//! gives, for the stored UF pixels, `probe_from_stored = probe_from_image * mf_from_stored` with
//! `mf_from_stored` = [[-1, 0, 0, W-1], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
//! ([`Reorientation::mf_from_stored`]).

use nalgebra::Matrix4;

use super::Sequence;
use crate::error::{Location, Result, UltrasoundError};

/// The orientation of a 2-D ultrasound frame: where the image's +x and +y axes point on the transducer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageOrientation {
    /// +x towards the marked side, +y far from the transducer: PLUS's reference orientation.
    Mf,
    /// +x towards the unmarked side, +y far from the transducer (MF mirrored left-right).
    Uf,
    /// +x towards the marked side, +y towards the transducer (MF upside down).
    Mn,
    /// +x towards the unmarked side, +y towards the transducer (MF turned by 180°).
    Un,
}

impl ImageOrientation {
    /// Parses PLUS's `UltrasoundImageOrientation` (`MF`, `UFA`, `mnd`, ...: two letters and an optional third
    /// `A`, `D` or `N`, any case, surrounding blanks ignored). `None` for anything else.
    pub fn parse(text: &str) -> Option<Self> {
        let t = text.trim().to_ascii_uppercase();
        let (two, third) = match t.len() {
            2 => (t.as_str(), None),
            3 => (t.get(..2)?, t.get(2..)),
            _ => return None,
        };
        if !matches!(third, None | Some("A" | "D" | "N")) {
            return None;
        }
        match two {
            "MF" => Some(Self::Mf),
            "UF" => Some(Self::Uf),
            "MN" => Some(Self::Mn),
            "UN" => Some(Self::Un),
            _ => None,
        }
    }

    /// The two-letter code (`MF`, `UF`, `MN`, `UN`).
    pub fn code(self) -> &'static str {
        match self {
            Self::Mf => "MF",
            Self::Uf => "UF",
            Self::Mn => "MN",
            Self::Un => "UN",
        }
    }

    /// The flips (x, y) that bring a frame of this orientation to MF.
    pub fn flips_to_mf(self) -> (bool, bool) {
        match self {
            Self::Mf => (false, false),
            Self::Uf => (true, false),
            Self::Mn => (false, true),
            Self::Un => (true, true),
        }
    }
}

/// Which flips were applied to a sequence's frames to bring them to MF.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reorientation {
    /// The orientation the file declared, as written (`None` when it declared none: MF is then assumed).
    pub declared: Option<String>,
    /// The orientation the frames were in.
    pub from: ImageOrientation,
    /// Columns were reversed: `x_mf = (W - 1) - x`.
    pub flip_x: bool,
    /// Rows were reversed: `y_mf = (H - 1) - y`.
    pub flip_y: bool,
    /// Frame width `W` in pixels.
    pub width: usize,
    /// Frame height `H` in pixels.
    pub height: usize,
}

impl Reorientation {
    /// `true` when no flip was applied.
    pub fn is_identity(&self) -> bool {
        !self.flip_x && !self.flip_y
    }

    /// A stored pixel `(x, y)` in MF pixels (the same formula maps MF pixels back: each flip is its own inverse).
    pub fn mf_from_stored_px(&self, p: [f64; 2]) -> [f64; 2] {
        let m = self.mf_from_stored();
        [m[(0, 0)] * p[0] + m[(0, 3)], m[(1, 1)] * p[1] + m[(1, 3)]]
    }

    /// The homogeneous map from stored pixels `(x, y, 0, 1)` to MF pixels (its own inverse). A calibration
    /// `probe_from_image` of the MF frames is `probe_from_image * mf_from_stored` for the stored frames.
    pub fn mf_from_stored(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        if self.flip_x {
            m[(0, 0)] = -1.0;
            m[(0, 3)] = self.width.saturating_sub(1) as f64;
        }
        if self.flip_y {
            m[(1, 1)] = -1.0;
            m[(1, 3)] = self.height.saturating_sub(1) as f64;
        }
        m
    }

    /// A one-line description, e.g. `UFA -> MF: columns reversed (x_mf = 819 - x)`.
    pub fn describe(&self) -> String {
        let declared = self
            .declared
            .as_deref()
            .unwrap_or("no orientation (MF assumed)");
        if self.is_identity() {
            return format!("{declared}: no reorientation");
        }
        let mut parts = Vec::new();
        if self.flip_x {
            parts.push(format!(
                "columns reversed (x_mf = {} - x)",
                self.width.saturating_sub(1)
            ));
        }
        if self.flip_y {
            parts.push(format!(
                "rows reversed (y_mf = {} - y)",
                self.height.saturating_sub(1)
            ));
        }
        format!("{declared} -> MF: {}", parts.join(", "))
    }
}

/// Reverses the columns (`flip_x`) and/or rows (`flip_y`) of every frame, in place. The header's orientation is
/// left as it was: [`reorient_to_mf`] is the function that also relabels.
pub fn flip_frames(sequence: &mut Sequence, flip_x: bool, flip_y: bool) {
    let bpp = sequence.header.pixel_type.bytes();
    let (w, h) = (sequence.header.width, sequence.header.height);
    let row_bytes = w * bpp;
    let frame_bytes = sequence.header.frame_bytes();
    if frame_bytes == 0 {
        return;
    }
    for frame in sequence.pixels.chunks_exact_mut(frame_bytes) {
        if flip_x {
            for row in frame.chunks_exact_mut(row_bytes) {
                for x in 0..w / 2 {
                    for b in 0..bpp {
                        row.swap(x * bpp + b, (w - 1 - x) * bpp + b);
                    }
                }
            }
        }
        if flip_y {
            for y in 0..h / 2 {
                let (top, bottom) = frame.split_at_mut((h - 1 - y) * row_bytes);
                top[y * row_bytes..(y + 1) * row_bytes].swap_with_slice(&mut bottom[..row_bytes]);
            }
        }
    }
}

/// Brings a sequence's frames to MF as its `UltrasoundImageOrientation` says, relabels the header `MF` (keeping
/// a third letter), and returns the flips applied. A sequence without an orientation is taken as MF (PLUS's
/// default) and left alone. An orientation that is not one of PLUS's is [`UltrasoundError::Unsupported`].
pub fn reorient_to_mf(sequence: &mut Sequence) -> Result<Reorientation> {
    let declared = sequence.header.image_orientation.clone();
    let from = match &declared {
        None => ImageOrientation::Mf,
        Some(text) => {
            ImageOrientation::parse(text).ok_or_else(|| UltrasoundError::Unsupported {
                at: Location::file(&sequence.source),
                what: format!(
                    "UltrasoundImageOrientation {text:?} (expected MF, UF, MN or UN, optionally followed by A, D \
                     or N)"
                ),
            })?
        }
    };
    let (flip_x, flip_y) = from.flips_to_mf();
    flip_frames(sequence, flip_x, flip_y);
    if let Some(text) = &declared {
        let third = text.trim().get(2..).unwrap_or("").to_ascii_uppercase();
        sequence.header.image_orientation = Some(format!("MF{third}"));
    }
    Ok(Reorientation {
        declared,
        from,
        flip_x,
        flip_y,
        width: sequence.header.width,
        height: sequence.header.height,
    })
}

/// `true` when a header's orientation is MF (or absent, PLUS's default): the frames can be segmented as they are.
pub fn is_mf(orientation: Option<&str>) -> bool {
    orientation.is_none_or(|o| ImageOrientation::parse(o) == Some(ImageOrientation::Mf))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sequence::{FrameFields, PixelType};

    #[test]
    fn parses_plus_codes() {
        assert_eq!(ImageOrientation::parse("MFA"), Some(ImageOrientation::Mf));
        assert_eq!(ImageOrientation::parse(" ufa "), Some(ImageOrientation::Uf));
        assert_eq!(ImageOrientation::parse("MN"), Some(ImageOrientation::Mn));
        assert_eq!(ImageOrientation::parse("UND"), Some(ImageOrientation::Un));
        assert_eq!(ImageOrientation::parse("MFX"), None);
        assert_eq!(ImageOrientation::parse("FM"), None);
        assert_eq!(ImageOrientation::parse(""), None);
    }

    fn sequence(orientation: &str, pixel_type: PixelType) -> Sequence {
        let mut s = Sequence::new(3, 2, pixel_type);
        let n = 6 * pixel_type.bytes();
        let image: Vec<u8> = (0..n as u8).collect();
        s.push_frame(&image, FrameFields::default()).unwrap();
        s.set_image_orientation(Some(orientation.to_string()));
        s
    }

    #[test]
    fn flips_pixels_and_relabels() {
        let mut s = sequence("UFA", PixelType::U8);
        let r = reorient_to_mf(&mut s).unwrap();
        assert!(r.flip_x && !r.flip_y);
        assert_eq!(s.pixels(), &[2, 1, 0, 5, 4, 3]);
        assert_eq!(s.header().image_orientation.as_deref(), Some("MFA"));
        assert_eq!(r.mf_from_stored_px([0.0, 1.0]), [2.0, 1.0]);

        let mut s = sequence("MN", PixelType::U8);
        let r = reorient_to_mf(&mut s).unwrap();
        assert!(!r.flip_x && r.flip_y);
        assert_eq!(s.pixels(), &[3, 4, 5, 0, 1, 2]);

        let mut s = sequence("UN", PixelType::U16);
        reorient_to_mf(&mut s).unwrap();
        // 16-bit pixels move as pairs of bytes: pixel k was bytes (2k, 2k+1).
        assert_eq!(s.pixels(), &[10, 11, 8, 9, 6, 7, 4, 5, 2, 3, 0, 1]);
    }

    #[test]
    fn mf_is_left_alone_and_unknown_is_refused() {
        let mut s = sequence("MFA", PixelType::U8);
        let r = reorient_to_mf(&mut s).unwrap();
        assert!(r.is_identity());
        assert_eq!(s.pixels(), &[0, 1, 2, 3, 4, 5]);
        let mut s = sequence("XYZ", PixelType::U8);
        let e = reorient_to_mf(&mut s).unwrap_err().to_string();
        assert!(e.contains("XYZ"), "{e}");
    }

    #[test]
    fn matrix_is_an_involution() {
        let mut s = sequence("UN", PixelType::U8);
        let r = reorient_to_mf(&mut s).unwrap();
        let m = r.mf_from_stored();
        assert_eq!(m * m, Matrix4::identity());
        assert_eq!(r.mf_from_stored_px([0.0, 0.0]), [2.0, 1.0]);
    }
}
