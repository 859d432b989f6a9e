//! The marker in images whose pixels are not square (one field of an interlaced frame: every other line, pixels
//! twice as tall as wide).
//!
//! The strip detector expects the squares' true shape, so each image is stretched to square pixels
//! (`lusar_vision::pixel_aspect::to_square_pixels`: `round(a h)` rows, row `k` sampling field row
//! `(k + 0.5) / a − 0.5`), the marker is detected there with the rig's cameras stretched alike, and every point is
//! mapped back to the field's own pixels, `y = (y_s + 0.5) / a − 0.5`. The stretched camera of a field camera
//! (`fx, fy, cx, cy, s`, distortion) is `fy' = a fy`, `cy' = a (cy + 0.5) − 0.5`, the rest unchanged: the row
//! coordinate `v = fy y_d + cy` scales with the rows and the distortion acts on normalised coordinates. The pose is
//! then estimated with the field rig, whose corner noise is that of the field's pixels.

use lusar_camera::{CameraModel, StereoRig};
use lusar_vision::GreyImage;
use lusar_vision::pixel_aspect::{check_pixel_aspect, to_square_pixels};
use nalgebra::Point2;

use crate::error::Result;
use crate::observation::{MarkerObservations, Side};

/// `camera` seen through images stretched by `aspect` along their rows (see the module documentation).
fn stretched_camera(camera: &CameraModel, aspect: f64) -> Result<CameraModel> {
    let mut p = camera.to_params();
    p[1] *= aspect;
    p[3] = aspect * (p[3] + 0.5) - 0.5;
    let rows = ((aspect * f64::from(camera.height())).round() as u32).max(1);
    Ok(CameraModel::from_params(camera.width(), rows, &p)?)
}

/// `rig` for images stretched by `aspect`.
pub(crate) fn stretched_rig(rig: &StereoRig, aspect: f64) -> Result<StereoRig> {
    check_pixel_aspect(aspect)?;
    Ok(StereoRig::new(
        stretched_camera(&rig.left, aspect)?,
        stretched_camera(&rig.right, aspect)?,
        rig.right_from_left,
    )?)
}

/// An image stretched to square pixels.
pub(crate) fn stretched_image(img: &GreyImage, aspect: f64) -> Result<GreyImage> {
    Ok(to_square_pixels(img, aspect)?)
}

/// Observations in stretched pixels mapped back to the field's.
pub(crate) fn to_field(obs: &MarkerObservations, aspect: f64) -> MarkerObservations {
    let mut out = MarkerObservations::new();
    for p in obs.points() {
        for side in [Side::Left, Side::Right] {
            if let Some(q) = p.pixel(side) {
                out.set(p.id, side, Point2::new(q.x, (q.y + 0.5) / aspect - 0.5));
            }
        }
    }
    out
}
