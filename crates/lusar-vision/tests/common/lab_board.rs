//! The boards of [`super::render::Scene`] rendered by the virtual lab (`lusar_sim::scene::board_scene`,
//! `lusar_sim::render::camera::render`) instead of the exact renderer of [`super::render`]: for the tests whose
//! checks do not rest on exact area sampling (ids, counts, which configuration field changes what).
//!
//! The scene is the same: a board of `cols x rows` inner corners in units of one square (1 mm to the lab), on a
//! margin of `margin_squares`, against the background, posed so that a square is `square_px` pixels at the board's
//! centre, with the grey levels [`DARK`], [`BRIGHT`] and [`BACKGROUND`]. The lab box-filters the pattern over every
//! pixel's footprint (a variance-matched box where the footprint is sheared; pixels crossed by the board's outline:
//! the mean of 16x16 sub-pixels) and shades it by `|cos θ|` of the viewing angle (light at the camera), then blurs
//! (Gaussian, σ px), adds Gaussian noise (σ grey levels, seeded) and rounds to 8 bits ([`exposure`]). Truth: the
//! inner corners projected through the same camera.
//!
//! The sub-pixel accuracy tests (`tests/ground_truth.rs`) keep the exact renderer: the shading lowers the contrast
//! of tilted boards (by half at 60°) and the box is exact only for an axis-aligned footprint, which moves the
//! errors those tests bound.

use lusar_sim::apparatus::BoardTarget;
use lusar_sim::render::camera::{Exposure, render as lab_render};
use lusar_sim::render::rays::RayMap;
use lusar_sim::scene::board_scene;
use lusar_vision::GreyImage;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use super::render::{BACKGROUND, BRIGHT, DARK, Rendered, Scene};

/// Sub-samples per axis for pixels that straddle the board's outline (as the exact renderer's edge pixels).
const SUPERSAMPLE: u32 = 16;

/// Renders a scene through the virtual lab (see the module documentation).
pub fn render(s: &Scene) -> Rendered {
    let cam = s.camera();
    // One square is 1 mm to the lab.
    let (rot, centre, t) = s.pose();
    let camera_from_board = Isometry3::from_parts(
        Translation3::from(t - rot * centre),
        UnitQuaternion::from_rotation_matrix(&rot),
    );
    let board = BoardTarget {
        squares: [s.cols + 1, s.rows + 1],
        square_mm: 1.0,
        margin_mm: s.margin_squares,
        dark: DARK,
        bright: BRIGHT,
        ..BoardTarget::default()
    };
    let frame = lab_render(
        &board_scene(&board, &camera_from_board),
        &cam,
        &RayMap::new(&cam).unwrap(),
        &exposure(s),
        s.seed,
    )
    .unwrap();
    Rendered {
        image: GreyImage::from_raw(s.width, s.height, frame.data().to_vec()).unwrap(),
        truth: s.truth(&cam),
    }
}

/// Electrons at grey level 255: so many that the shot noise (variance `S / g` grey levels², `g` = this / 255) is
/// below 1e-4 grey levels² and the noise is the read noise alone, Gaussian with the scene's σ.
const FULL_WELL_E: f64 = 1e9;

/// The lab's optics and sensor made plain: unit gain (a reflectance is its grey level), no fall-off with distance,
/// no defocus or vignetting; the scene's blur as the in-focus Gaussian, its noise as the read noise.
fn exposure(s: &Scene) -> Exposure {
    let gain = FULL_WELL_E / 255.0;
    Exposure {
        white_dn: 1.0,
        falloff: 0.0,
        reference_mm: 1.0,
        background_dn: BACKGROUND,
        full_well_e: FULL_WELL_E,
        read_noise_e: s.noise * gain,
        supersampling: SUPERSAMPLE,
        aperture_mm: 0.0,
        focus_mm: 1.0,
        optical_blur_px: s.blur,
        vignetting: 0.0,
        field_jitter_px: 0.0,
        noise: s.noise > 0.0,
    }
}
