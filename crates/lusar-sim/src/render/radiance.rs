//! The first stage of a camera render: the noiseless image of the scene before vignetting, blur and the sensor.
//!
//! ## Sampling
//! Only the pixels inside the projected bounds of the scene's objects (plus [`BOUNDS_MARGIN_PX`]) are cast; the
//! rest is the background. For each pixel the rays through its four corners are cast first (on a grid shared
//! with the neighbours, `(w + 1)(h + 1)` rays for `w x h` pixels, from each pixel's ray and Jacobian to second
//! order). When all four meet the same surface, the pixel's footprint lies on that surface (the surfaces are
//! planes and convex bodies; a feature smaller than a pixel between the corners is not expected in these scenes)
//! and one ray through the centre gives the exact area-sampled value: the box mean of the pattern over the
//! pixel's footprint (variance `1/12` px² per axis, plus defocus), or the plain surface's shading. When the
//! corners disagree (a silhouette crosses the pixel), the pixel is the mean of `n x n` rays through its sub-pixel
//! centres, each box-filtered over its sub-pixel (variance `1/(12 n²)`), as in [`super::camera`].
//!
//! Rows run in parallel; nothing here is random.

use lusar_camera::CameraModel;
use nalgebra::Vector3;

use crate::error::Result;
use crate::render::camera::{BOUNDS_MARGIN_PX, CameraScene, Exposure};
use crate::render::cast::{Caster, NO_HIT, SurfaceId};
use crate::render::rays::RayMap;
use crate::render::threads::for_each_row_chunk;

/// Per-axis variance (px²) of a uniform pixel footprint: `1/12`.
const PIXEL_VARIANCE_PX2: f64 = 1.0 / 12.0;

/// The noiseless image of a scene inside the cast region; the background elsewhere.
#[derive(Clone, Debug, PartialEq)]
pub struct Radiance {
    width: usize,
    height: usize,
    region: [usize; 4],
    background: f32,
    data: Vec<f32>,
}

impl Radiance {
    /// Image width (pixels).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height (pixels).
    pub fn height(&self) -> usize {
        self.height
    }

    /// The cast region `[u0, u1, v0, v1]` (pixels `u0 <= u < u1`, `v0 <= v < v1`; empty when nothing is seen).
    pub fn region(&self) -> [usize; 4] {
        self.region
    }

    /// The value beyond the region (grey levels).
    pub fn background(&self) -> f32 {
        self.background
    }

    /// The value of pixel `(u, v)` (grey levels, before vignetting); the background outside the image.
    #[inline]
    pub fn at(&self, u: usize, v: usize) -> f32 {
        let [u0, u1, v0, v1] = self.region;
        if u >= u0 && u < u1 && v >= v0 && v < v1 {
            self.data[(v - v0) * (u1 - u0) + (u - u0)]
        } else {
            self.background
        }
    }

    /// The region's row `v` (`u0..u1`), if `v` is inside the region.
    #[inline]
    pub fn region_row(&self, v: usize) -> Option<&[f32]> {
        let [u0, u1, v0, v1] = self.region;
        (v >= v0 && v < v1).then(|| &self.data[(v - v0) * (u1 - u0)..(v - v0 + 1) * (u1 - u0)])
    }
}

/// The pixel rectangle `[u0, u1, v0, v1]` the scene's bounds project into (the whole image when a bound point
/// cannot be projected).
pub(crate) fn pixel_bounds(scene: &CameraScene, camera: &CameraModel) -> [usize; 4] {
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let full = [0, w, 0, h];
    if scene.bounds.is_empty() {
        return full;
    }
    let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in &scene.bounds {
        // Points beyond the distortion's valid field would fold back: draw everything then.
        let r2 = (p.x * p.x + p.y * p.y) / (p.z * p.z);
        if !(p.z > 0.0 && r2 < camera.radial_limit_sq()) {
            return full;
        }
        let Ok(q) = camera.project(p) else {
            return full;
        };
        u0 = u0.min(q.x);
        u1 = u1.max(q.x);
        v0 = v0.min(q.y);
        v1 = v1.max(q.y);
    }
    let m = BOUNDS_MARGIN_PX;
    let clamp = |x: f64, hi: usize| x.max(0.0).min(hi as f64) as usize;
    let (a, b) = (clamp((u0 - m).floor(), w), clamp((u1 + m).ceil() + 1.0, w));
    let (c, d) = (clamp((v0 - m).floor(), h), clamp((v1 + m).ceil() + 1.0, h));
    if a >= b || c >= d {
        return [0, 0, 0, 0];
    }
    [a, b, c, d]
}

/// The ray through `(u + du, v + dv)` from pixel `(u, v)`'s ray and Jacobian.
#[inline]
fn ray(rays: &RayMap, u: usize, v: usize, du: f64, dv: f64) -> Vector3<f64> {
    let (xy, j) = rays.at(u, v);
    Vector3::new(
        xy[0] + j[0] * du + j[1] * dv,
        xy[1] + j[2] * du + j[3] * dv,
        1.0,
    )
}

/// Renders the noiseless radiance of `scene` (see the module doc).
pub fn radiance(
    scene: &CameraScene,
    camera: &CameraModel,
    rays: &RayMap,
    exposure: &Exposure,
) -> Result<Radiance> {
    let (w, h) = (rays.width(), rays.height());
    let background = exposure.background_dn as f32;
    let region = pixel_bounds(scene, camera);
    let [u0, u1, v0, v1] = region;
    let (rw, rh) = (u1 - u0, v1 - v0);
    let mut out = Radiance {
        width: w,
        height: h,
        region,
        background,
        data: vec![background; rw * rh],
    };
    if rw == 0 || rh == 0 {
        return Ok(out);
    }
    let caster = Caster::new(scene, exposure, camera.fx());
    // The corner grid: corner (i, j) is the top-left corner of pixel (u0 + i, v0 + j); the last column and row
    // are the right and bottom corners of the region's last pixels.
    let cw = rw + 1;
    let mut corners: Vec<SurfaceId> = vec![NO_HIT; cw * (rh + 1)];
    {
        let mut rows: Vec<&mut [SurfaceId]> = corners.chunks_mut(cw).collect();
        for_each_row_chunk(&mut rows, |j, row| {
            let (v, dv) = if j < rh {
                (v0 + j, -0.5)
            } else {
                (v1 - 1, 0.5)
            };
            for (i, c) in row.iter_mut().enumerate() {
                let (u, du) = if i < rw {
                    (u0 + i, -0.5)
                } else {
                    (u1 - 1, 0.5)
                };
                *c = caster.hit_id(&ray(rays, u, v, du, dv));
            }
            Ok(())
        })?;
    }
    let n = exposure.supersampling.max(1) as usize;
    let sub_var = PIXEL_VARIANCE_PX2 / (n * n) as f64;
    let offsets: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) / n as f64 - 0.5).collect();
    let corners = &corners;
    let mut rows: Vec<&mut [f32]> = out.data.chunks_mut(rw).collect();
    for_each_row_chunk(&mut rows, |j, row| {
        let v = v0 + j;
        let top = &corners[j * cw..(j + 1) * cw];
        let bottom = &corners[(j + 1) * cw..(j + 2) * cw];
        for (i, o) in row.iter_mut().enumerate() {
            let id = top[i];
            let uniform = id == top[i + 1] && id == bottom[i] && id == bottom[i + 1];
            if uniform && id == NO_HIT {
                continue;
            }
            let u = u0 + i;
            let (xy, jac) = rays.at(u, v);
            let ru = Vector3::new(jac[0], jac[2], 0.0);
            let rv = Vector3::new(jac[1], jac[3], 0.0);
            if uniform {
                let r = Vector3::new(xy[0], xy[1], 1.0);
                let hit = caster
                    .t_on(id, &r)
                    .map(|t| (t, id))
                    .or_else(|| caster.nearest(&r));
                *o = hit.map_or(background, |(t, id)| {
                    caster.value(id, t, &r, &ru, &rv, PIXEL_VARIANCE_PX2) as f32
                });
                continue;
            }
            let mut acc = 0.0;
            for dv in &offsets {
                for du in &offsets {
                    let r = ray(rays, u, v, *du, *dv);
                    acc += match caster.nearest(&r) {
                        Some((t, id)) => caster.value(id, t, &r, &ru, &rv, sub_var),
                        None => exposure.background_dn,
                    };
                }
            }
            *o = (acc / (n * n) as f64) as f32;
        }
        Ok(())
    })?;
    Ok(out)
}
