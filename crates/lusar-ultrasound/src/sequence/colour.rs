//! Colour frames (RGB, RGBA: what frame grabbers give) converted to the brightness the segmentation works on.
//!
//! # Conversion
//! BT.601 luma, the weights of ITU-R BT.601 for R, G, B on their stored 8-bit values (no gamma handling):
//! `Y = 0.299 R + 0.587 G + 0.114 B`, rounded to the nearest integer (the weights sum to 1, so `Y` stays in
//! 0..=255). An alpha channel is ignored. A grey frame stored as RGB (R = G = B) converts to itself exactly.

/// BT.601 weight of red.
pub const LUMA_R: f64 = 0.299;
/// BT.601 weight of green.
pub const LUMA_G: f64 = 0.587;
/// BT.601 weight of blue.
pub const LUMA_B: f64 = 0.114;

/// Converts `colour` (pixels of `channels` = 3 (RGB) or 4 (RGBA) bytes) into `grey` (one byte per pixel; resized).
pub fn luma_into(colour: &[u8], channels: usize, grey: &mut Vec<u8>) {
    grey.clear();
    if channels == 0 {
        return;
    }
    grey.extend(colour.chunks_exact(channels).map(|p| {
        let (r, g, b) = (
            f64::from(p[0]),
            f64::from(p.get(1).copied().unwrap_or(p[0])),
            f64::from(p.get(2).copied().unwrap_or(p[0])),
        );
        (LUMA_R * r + LUMA_G * g + LUMA_B * b)
            .round()
            .clamp(0.0, 255.0) as u8
    }));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_is_kept_and_weights_apply() {
        let mut g = Vec::new();
        luma_into(&[0, 0, 0, 7, 7, 7, 255, 255, 255], 3, &mut g);
        assert_eq!(g, [0, 7, 255]);
        luma_into(&[255, 0, 0, 9, 0, 255, 0, 1, 0, 0, 255, 0], 4, &mut g);
        // 0.299 * 255 = 76.2; 0.587 * 255 = 149.7 (the alpha bytes 9 and 0 are ignored)
        assert_eq!(g, [76, 150, 29]);
    }
}
