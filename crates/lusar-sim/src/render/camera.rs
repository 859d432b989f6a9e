//! The camera renderer: planar patterns, convex bodies and spheres seen through a distorted camera.
//!
//! ## Image formation
//! Rays come from the camera's [`RayMap`] (computed once per camera); the nearest surface a ray meets gives its
//! value (so the probe's body hides what is behind it). A patterned surface (board, marker face) is not
//! point-sampled but box-filtered exactly ([`PlanarPattern::box_mean`]) over the ray's footprint on it: the
//! pixel's (or sub-pixel's) area plus the defocus blur, mapped onto the plane through the ray's Jacobian. A pixel
//! whose four corners meet the same surface takes one such value over its whole area (variance `1/12` px² per
//! axis); a pixel crossed by a silhouette is the mean of `n x n` sub-pixel rays (variance `1/(12 n²)` each)
//! ([`super::radiance`]). Defocus follows the thin lens: the circle of confusion has diameter
//! `b = aperture · fx · |1/z − 1/z_focus|` pixels at depth `z`, a disc whose per-axis variance is `b²/16`.
//! Brightness is `white_dn · ρ · |cos θ| · (d_ref / d)^falloff` for reflectance `ρ`, angle `θ` between the ray
//! and the surface normal (the light is at the camera, as a laparoscope's), distance `d`; the background is
//! `background_dn`. Then ([`super::sensor`]) vignetting `1 − v ρ_r²` (`ρ_r` the distance from the principal
//! point over the half diagonal), the in-focus point-spread function (a Gaussian of `optical_blur_px`), shot and
//! read noise (Gaussian with variance `S/g + (read/g)²` grey levels², `g = full_well / 255` electrons per grey
//! level, seeded per row so the result does not depend on the number of threads), and rounding to 8 bits.
//!
//! ## Conventions
//! Everything is given in the camera frame (x right, y down, z forward; mm). Pixel (0, 0) is the centre of the
//! top-left pixel.

use lusar_camera::CameraModel;
use nalgebra::{Isometry3, Point3, Vector3};

use crate::error::Result;
use crate::frame::GreyFrame;
use crate::render::cast::Caster;
use crate::render::pattern::PlanarPattern;
use crate::render::radiance::radiance;
use crate::render::rays::RayMap;
use crate::render::sensor::expose;

/// Pixels added around the projected bounds of the scene's objects (blur and the bowing of edges by distortion).
pub const BOUNDS_MARGIN_PX: f64 = 6.0;

/// A finite patterned plane (a board): its frame's z axis is the plane's normal (into the board).
#[derive(Clone, Debug)]
pub struct PlaneObject {
    /// Maps plane coordinates `(x, y, 0)` to the camera frame.
    pub camera_from_plane: Isometry3<f64>,
    /// The pattern (reflectances). Its `outside` is ignored: beyond `extent` the plane does not exist.
    pub pattern: PlanarPattern,
    /// The plane's extent `[x0, x1, y0, y1]` (mm); near its edge the box mean blends with the background.
    pub extent: [f64; 4],
    /// Its bow, if it is not flat.
    pub bow: Option<Bow>,
}

/// A plane's small bow: the surface `z = k ((x − x_c)² + (y − y_c)²)` in the plane's frame. The renderer meets it
/// exactly (Newton's method from the flat plane's hit) and reads the pattern at the hit's `(x, y)`; the shading and
/// the pixel footprint keep the flat plane's normal, a relative error of the order of the squared slope
/// (`(2 k ρ)²`, 1.6e-3 at the largest bow the apparatus allows).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bow {
    /// `(x_c, y_c)` (mm, plane frame).
    pub centre: [f64; 2],
    /// `k` (1/mm).
    pub curvature: f64,
}

impl Bow {
    /// The surface's `z` at `(x, y)`.
    pub fn z(&self, x: f64, y: f64) -> f64 {
        let (dx, dy) = (x - self.centre[0], y - self.centre[1]);
        self.curvature * (dx * dx + dy * dy)
    }
}

/// One bounding plane of a convex body: points `p` inside satisfy `normal · p <= offset` (camera frame).
#[derive(Clone, Debug)]
pub struct BodyPlane {
    /// Outward unit normal.
    pub normal: Vector3<f64>,
    /// `normal · p` on the plane.
    pub offset: f64,
    /// A pattern on this side (reflectances) in the frame `camera_from_plane`, whose z is `−normal`.
    pub pattern: Option<(Isometry3<f64>, PlanarPattern)>,
}

/// A convex body: the intersection of half-spaces.
#[derive(Clone, Debug)]
pub struct ConvexBody {
    /// The bounding planes.
    pub planes: Vec<BodyPlane>,
    /// Reflectance of the sides without a pattern.
    pub reflectance: f64,
}

/// A diffuse sphere.
#[derive(Clone, Debug)]
pub struct Sphere {
    /// Centre (camera frame, mm).
    pub centre: Point3<f64>,
    /// Radius (mm).
    pub radius: f64,
    /// Reflectance.
    pub reflectance: f64,
}

/// Everything in front of one camera.
#[derive(Clone, Debug, Default)]
pub struct CameraScene {
    /// Patterned planes.
    pub planes: Vec<PlaneObject>,
    /// Convex bodies.
    pub bodies: Vec<ConvexBody>,
    /// Spheres.
    pub spheres: Vec<Sphere>,
    /// Points (camera frame) whose projections bound what is drawn; empty: the whole image is ray-cast.
    pub bounds: Vec<Point3<f64>>,
}

/// Optics, lighting and sensor of one render.
#[derive(Clone, Debug, PartialEq)]
pub struct Exposure {
    /// Grey level of a white surface facing the camera at `reference_mm`.
    pub white_dn: f64,
    /// Exponent of the light fall-off with distance.
    pub falloff: f64,
    /// Distance (mm) at which `white_dn` holds.
    pub reference_mm: f64,
    /// Grey level of the background.
    pub background_dn: f64,
    /// Electrons at grey level 255.
    pub full_well_e: f64,
    /// Read noise (electrons).
    pub read_noise_e: f64,
    /// Sub-samples per pixel side.
    pub supersampling: u32,
    /// Entrance-pupil diameter (mm).
    pub aperture_mm: f64,
    /// Distance in focus (mm).
    pub focus_mm: f64,
    /// In-focus blur (Gaussian σ, pixels).
    pub optical_blur_px: f64,
    /// Vignetting at the corners.
    pub vignetting: f64,
    /// Standard deviation (px) of each interlaced field's horizontal offset (sync jitter of analog video; see
    /// [`super::sensor`]); 0 for a progressive sensor.
    pub field_jitter_px: f64,
    /// Add noise (false: the noiseless expected image, for tests).
    pub noise: bool,
}

impl Exposure {
    /// Unit lighting, no blur, noise or vignetting: for what depends on geometry only (which surface a ray meets).
    pub fn geometry_only() -> Self {
        Exposure {
            white_dn: 1.0,
            falloff: 0.0,
            reference_mm: 1.0,
            background_dn: 0.0,
            full_well_e: 1.0,
            read_noise_e: 0.0,
            supersampling: 1,
            aperture_mm: 0.0,
            focus_mm: 1.0,
            optical_blur_px: 0.0,
            vignetting: 0.0,
            field_jitter_px: 0.0,
            noise: false,
        }
    }
}

/// Renders the scene (see the module doc): [`radiance`] then [`expose`]; `seed` drives the noise.
pub fn render(
    scene: &CameraScene,
    camera: &CameraModel,
    rays: &RayMap,
    exposure: &Exposure,
    seed: u64,
) -> Result<GreyFrame> {
    let r = radiance(scene, camera, rays, exposure)?;
    expose(&r, camera, exposure, seed)
}

/// The distance parameter `t` (ray `t · r`) of the nearest surface along `r`, if any: for visibility tests.
pub(crate) fn first_hit(scene: &CameraScene, r: &Vector3<f64>) -> Option<f64> {
    let e = Exposure::geometry_only();
    Caster::new(scene, &e, 1.0).nearest(r).map(|(t, _)| t)
}
