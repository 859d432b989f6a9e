//! Diagnostic drawing: detected corners marked on a copy of the image.
//!
//! Each corner gets a small cross (white on dark surroundings, black on bright); corner 0 gets a larger one so the
//! order can be checked by eye. Positions follow the crate's pixel convention (`(0, 0)` centre of the top-left pixel).

use crate::detector::BoardDetection;
use crate::image::GreyImage;

/// Arm length of a corner's cross (pixels).
const CROSS_PX: i64 = 3;
/// Arm length of corner 0's cross (pixels).
const FIRST_CROSS_PX: i64 = 8;

/// A copy of `image` with the detection's corners drawn as crosses.
pub fn draw_detection(image: &GreyImage, detection: &BoardDetection) -> GreyImage {
    let (w, h) = (image.width() as i64, image.height() as i64);
    let mut data = image.data().to_vec();
    for (k, c) in detection.corners.iter().enumerate() {
        let (x, y) = (c.xy[0].round() as i64, c.xy[1].round() as i64);
        let arm = if k == 0 && c.id == 0 {
            FIRST_CROSS_PX
        } else {
            CROSS_PX
        };
        let value = if image.get_clamped(x, y) > 127 {
            0
        } else {
            255
        };
        for d in -arm..=arm {
            for (px, py) in [(x + d, y), (x, y + d)] {
                if px >= 0 && py >= 0 && px < w && py < h {
                    data[(py * w + px) as usize] = value;
                }
            }
        }
    }
    GreyImage::from_raw(image.width(), image.height(), data).unwrap_or_else(|_| image.clone())
}
