//! Decoding PNG and JPEG files as 8-bit grey, strictly and within a size limit.
//!
//! - **Size first.** The header's width and height are read before any pixel buffer is allocated; an image with a
//!   side over [`MAX_IMAGE_SIDE`] or more than [`MAX_IMAGE_PIXELS`] pixels is refused ([`VisionError::TooLarge`]),
//!   so a 60000x60000 header over a few bytes of data costs nothing.
//! - **JPEG strictly.** The `image` crate runs its JPEG decoder (zune-jpeg) in lenient mode, which fills whatever the
//!   data does not cover with grey: a truncated file, or a header that claims more pixels than the data holds, is
//!   then "decoded". Here zune-jpeg runs in strict mode, so a premature end of the data is an error. The output
//!   colour space is the one `image` asks for (luma stays luma, everything else becomes RGB) and the conversion to
//!   grey is `image`'s (Rec. 709 weights), so a valid file gives the same pixels as `image::load_from_memory`.
//!   Strict mode does not see a header that claims more pixels than the data codes when the data still ends with
//!   its end-of-image marker (the decoder then pads with zeros): every 8x8 block of the full-resolution component
//!   costs at least one bit of entropy-coded data (its DC code, in sequential and progressive files alike), so a file
//!   whose coded data has fewer bits than the header's block count is refused ([`MIN_CODED_BITS_PER_BLOCK`]). A
//!   header that lies by less than that bound is not caught.
//! - **PNG** through `image` (its decoder already refuses truncated data), with the same limits.

use std::io::Cursor;

use image::error::{DecodingError, ImageFormatHint};
use image::{DynamicImage, ImageBuffer, ImageError, ImageFormat, ImageReader, Limits};
use zune_core::bytestream::ZCursor;
use zune_core::colorspace::ColorSpace;
use zune_core::options::DecoderOptions;

use crate::error::{Result, VisionError};

/// Longest image side decoded (pixels): 16384 covers every camera sensor and ultrasound frame in use (the virtual
/// lab's rigs are limited to the same), and keeps a lying header from asking for a huge buffer.
pub const MAX_IMAGE_SIDE: u32 = 16_384;

/// Most pixels decoded (64 Mpx: a 8192 x 8192 frame, or a 100-megapixel sensor's 2x2-binned image). Decoding
/// holds the grey image and, for colour files, an RGB copy: at most 256 MiB.
pub const MAX_IMAGE_PIXELS: u64 = 64 * 1024 * 1024;

/// Bytes the `image` crate may allocate while decoding a PNG within the limits above (RGBA at 16 bits per channel
/// would be 8 bytes per pixel; an 8-bit RGB or grey file of the largest size needs at most 3 bytes per pixel, plus
/// the grey result).
const MAX_DECODE_ALLOC_BYTES: u64 = 4 * MAX_IMAGE_PIXELS;

/// Fewest entropy-coded bits any 8x8 block of the full-resolution component costs: one Huffman code for its DC
/// coefficient (codes are at least one bit long). Real files spend tens of bits per block.
pub const MIN_CODED_BITS_PER_BLOCK: u64 = 1;

/// Bytes of entropy-coded data in a JPEG file (every scan's, stuffed zero bytes and restart markers left out), or
/// `None` if the marker structure cannot be followed (the decoder then says what is wrong).
fn entropy_coded_bytes(bytes: &[u8]) -> Option<u64> {
    let mut i = 2; // after SOI
    let mut coded = 0u64;
    while i + 4 <= bytes.len() {
        if bytes[i] != 0xFF {
            return None;
        }
        let marker = bytes[i + 1];
        match marker {
            0xFF => {
                i += 1; // fill byte
                continue;
            }
            0xD9 => return Some(coded), // EOI
            0xD0..=0xD7 | 0x01 => {
                i += 2;
                continue;
            }
            _ => {}
        }
        let len = usize::from(u16::from_be_bytes([bytes[i + 2], bytes[i + 3]]));
        i += 2 + len;
        if marker == 0xDA {
            // SOS: entropy-coded data follows until a marker other than a restart or a stuffed zero.
            while i < bytes.len() {
                if bytes[i] == 0xFF && i + 1 < bytes.len() {
                    match bytes[i + 1] {
                        0x00 => {
                            coded += 1;
                            i += 2;
                        }
                        0xD0..=0xD7 | 0xFF => i += 1 + usize::from(bytes[i + 1] != 0xFF),
                        _ => break,
                    }
                } else {
                    coded += 1;
                    i += 1;
                }
            }
        }
    }
    Some(coded)
}

fn decode_error(
    format: ImageFormat,
    e: impl Into<Box<dyn std::error::Error + Send + Sync>>,
) -> VisionError {
    VisionError::Decode {
        path: Default::default(),
        source: ImageError::Decoding(DecodingError::new(ImageFormatHint::Exact(format), e)),
    }
}

fn image_error(source: ImageError) -> VisionError {
    VisionError::Decode {
        path: Default::default(),
        source,
    }
}

/// Refuses a size over the limits (see the module documentation).
fn check_size(width: u64, height: u64) -> Result<()> {
    if width > u64::from(MAX_IMAGE_SIDE)
        || height > u64::from(MAX_IMAGE_SIDE)
        || width * height > MAX_IMAGE_PIXELS
    {
        return Err(VisionError::TooLarge {
            path: Default::default(),
            width,
            height,
        });
    }
    Ok(())
}

/// Decodes an in-memory PNG or JPEG file as 8-bit grey: `(width, height, row-major pixels)`. Errors carry an
/// empty path (the caller names the file).
pub(crate) fn decode_grey(bytes: &[u8]) -> Result<(u32, u32, Vec<u8>)> {
    let format = image::guess_format(bytes).map_err(image_error)?;
    let decoded = match format {
        ImageFormat::Jpeg => decode_jpeg(bytes)?,
        _ => decode_other(bytes, format)?,
    };
    let luma = decoded.into_luma8();
    let (width, height) = luma.dimensions();
    Ok((width, height, luma.into_raw()))
}

/// PNG (or any other format `image` was built with) through `image`, its size checked before decoding.
fn decode_other(bytes: &[u8], format: ImageFormat) -> Result<DynamicImage> {
    let reader = || ImageReader::with_format(Cursor::new(bytes), format);
    let (w, h) = reader().into_dimensions().map_err(image_error)?;
    check_size(u64::from(w), u64::from(h))?;
    let mut limits = Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(MAX_DECODE_ALLOC_BYTES);
    let mut r = reader();
    r.limits(limits);
    r.decode().map_err(image_error)
}

/// JPEG through zune-jpeg in strict mode (see the module documentation).
fn decode_jpeg(bytes: &[u8]) -> Result<DynamicImage> {
    let jpeg = |e| decode_error(ImageFormat::Jpeg, e);
    let options = DecoderOptions::default()
        .set_strict_mode(true)
        // The size is checked below with this module's own message; JPEG sizes are at most 65535 a side.
        .set_max_width(usize::from(u16::MAX))
        .set_max_height(usize::from(u16::MAX));
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    decoder.decode_headers().map_err(jpeg)?;
    let (w, h) = decoder
        .dimensions()
        .ok_or_else(|| decode_error(ImageFormat::Jpeg, "no frame header"))?;
    check_size(w as u64, h as u64)?;
    let blocks = (w as u64).div_ceil(8) * (h as u64).div_ceil(8);
    if let Some(coded) = entropy_coded_bytes(bytes)
        && coded * 8 < blocks * MIN_CODED_BITS_PER_BLOCK
    {
        return Err(decode_error(
            ImageFormat::Jpeg,
            format!(
                "the header claims {w}x{h} pixels ({blocks} blocks), but the file codes at most {} blocks \
                 ({coded} bytes of image data)",
                coded * 8 / MIN_CODED_BITS_PER_BLOCK
            ),
        ));
    }
    let input = decoder
        .input_colorspace()
        .ok_or_else(|| decode_error(ImageFormat::Jpeg, "no frame header"))?;
    // As `image` does: grey and RGB(A) files are decoded as they are, everything else (YCbCr, CMYK, ...) as RGB.
    let output = match input {
        ColorSpace::RGB | ColorSpace::RGBA | ColorSpace::Luma | ColorSpace::LumaA => input,
        _ => ColorSpace::RGB,
    };
    decoder.set_options(decoder.options().jpeg_set_out_colorspace(output));
    let data = decoder.decode().map_err(jpeg)?;
    let (w, h) = (w as u32, h as u32);
    let short = || {
        decode_error(
            ImageFormat::Jpeg,
            "decoded buffer does not match the frame size",
        )
    };
    Ok(match output {
        ColorSpace::Luma => {
            DynamicImage::ImageLuma8(ImageBuffer::from_raw(w, h, data).ok_or_else(short)?)
        }
        ColorSpace::LumaA => {
            DynamicImage::ImageLumaA8(ImageBuffer::from_raw(w, h, data).ok_or_else(short)?)
        }
        ColorSpace::RGBA => {
            DynamicImage::ImageRgba8(ImageBuffer::from_raw(w, h, data).ok_or_else(short)?)
        }
        _ => DynamicImage::ImageRgb8(ImageBuffer::from_raw(w, h, data).ok_or_else(short)?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small grey JPEG and PNG of a gradient, encoded by `image`.
    fn encoded(format: ImageFormat, w: u32, h: u32) -> Vec<u8> {
        let img =
            image::GrayImage::from_fn(w, h, |x, y| image::Luma([((x * 7 + y * 3) % 256) as u8]));
        let mut out = Cursor::new(Vec::new());
        DynamicImage::ImageLuma8(img)
            .write_to(&mut out, format)
            .unwrap();
        out.into_inner()
    }

    /// Offset of the JPEG frame header's height field (SOF0: FF C0, length, precision, then height and width).
    fn sof_size_offset(jpeg: &[u8]) -> usize {
        let i = jpeg.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
        i + 5
    }

    #[test]
    fn valid_files_decode_as_image_does() {
        for format in [ImageFormat::Jpeg, ImageFormat::Png] {
            let bytes = encoded(format, 64, 40);
            let (w, h, grey) = decode_grey(&bytes).unwrap();
            let reference = image::load_from_memory(&bytes).unwrap().into_luma8();
            assert_eq!((w, h), reference.dimensions());
            assert_eq!(grey, reference.into_raw(), "{format:?}");
        }
    }

    #[test]
    fn real_camera_jpegs_decode_to_the_same_pixels_as_image_does() {
        // OpenCV's stereo sample (26 JPEGs): the strict decoder must not change a single pixel of a valid file.
        let Some(first) = lusar_testdata::data_file("opencv-stereo/left01.jpg") else {
            return;
        };
        let dir = first.parent().unwrap();
        let mut n = 0;
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "jpg") {
                continue;
            }
            let bytes = std::fs::read(&path).unwrap();
            let (_, _, grey) = decode_grey(&bytes).unwrap();
            let reference = image::load_from_memory(&bytes)
                .unwrap()
                .into_luma8()
                .into_raw();
            assert!(grey == reference, "{} decodes differently", path.display());
            n += 1;
        }
        assert!(n >= 26, "only {n} images");
    }

    #[test]
    fn truncated_or_lying_files_are_errors_not_grey_fill() {
        let jpeg = encoded(ImageFormat::Jpeg, 256, 256);
        let cut = &jpeg[..jpeg.len() / 2];
        assert!(
            image::load_from_memory(cut).is_ok(),
            "image's lenient decoder accepts it (the reason for this)"
        );
        let refused = |bytes: &[u8]| match decode_grey(bytes) {
            Err(VisionError::Decode { source, .. }) => source.to_string(),
            Err(e) => panic!("refused, but not as undecodable: {e}"),
            Ok((w, h, _)) => panic!("decoded as {w}x{h}"),
        };
        let e = refused(cut);
        assert!(
            e.contains("Exhausted data") || e.contains("Premature end"),
            "{e}"
        );

        // The header claims 4096x4096 over 256x256 pixels of data (the data still ends with its EOI marker).
        let mut lying = jpeg.clone();
        let at = sof_size_offset(&lying);
        lying[at..at + 4].copy_from_slice(&[0x10, 0x00, 0x10, 0x00]);
        assert!(
            image::load_from_memory(&lying).is_ok(),
            "image pads it with grey"
        );
        let e = refused(&lying);
        assert!(e.contains("claims 4096x4096"), "{e}");
        assert!(entropy_coded_bytes(&jpeg).is_some_and(|n| n > 0 && n < jpeg.len() as u64));

        let png = encoded(ImageFormat::Png, 256, 256);
        refused(&png[..png.len() / 2]);
    }

    #[test]
    fn huge_headers_are_refused_before_decoding() {
        let mut jpeg = encoded(ImageFormat::Jpeg, 16, 16);
        let at = sof_size_offset(&jpeg);
        jpeg[at..at + 4].copy_from_slice(&60000u16.to_be_bytes().repeat(2));
        let e = decode_grey(&jpeg).map(|_| ()).unwrap_err();
        assert!(
            matches!(
                e,
                VisionError::TooLarge {
                    width: 60000,
                    height: 60000,
                    ..
                }
            ),
            "{e}"
        );

        // PNG: the IHDR's width and height (bytes 16..24), its CRC left wrong: the size is read first.
        let mut png = encoded(ImageFormat::Png, 16, 16);
        png[16..24].copy_from_slice(&[0, 0, 0xEA, 0x60, 0, 0, 0xEA, 0x60]);
        let e = decode_grey(&png).map(|_| ()).unwrap_err();
        assert!(
            matches!(
                e,
                VisionError::TooLarge {
                    width: 60000,
                    height: 60000,
                    ..
                }
            ) || matches!(e, VisionError::Decode { .. }),
            "{e}"
        );
        assert!(check_size(8192, 8192).is_ok() && check_size(8193, 8192).is_err());
        assert!(check_size(u64::from(MAX_IMAGE_SIDE) + 1, 1).is_err());
    }
}
