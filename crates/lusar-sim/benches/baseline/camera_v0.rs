//! The camera renderer as it was before the speed work (commit 9f02d46), for the benchmarks' ratios: the same
//! code, split into its stages (ray casting, vignetting, blur, noise) so that each can be timed.
#![allow(dead_code, clippy::all, missing_docs)]

use super::threads_v0::for_each_row_chunk;
use lusar_camera::CameraModel;
use lusar_sim::Result;
use lusar_sim::frame::GreyFrame;
use lusar_sim::render::camera::{BOUNDS_MARGIN_PX, CameraScene, Exposure};
use lusar_sim::render::pattern::PlanarPattern;
use lusar_sim::render::rays::RayMap;
use nalgebra::{Isometry3, Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

const GRAZING: f64 = 1e-9;

#[derive(Clone, Copy, PartialEq, Eq)]
enum Hit {
    Plane(usize),
    Body(usize, usize),
    Sphere(usize),
}

/// A plane frame prepared for ray casting: `plane_from_camera`'s rotation, the normal (plane z), the origin.
#[derive(Clone, Copy)]
struct Frame {
    rt: Matrix3<f64>,
    n: Vector3<f64>,
    o: Vector3<f64>,
    no: f64,
}

impl Frame {
    fn new(camera_from_plane: &Isometry3<f64>) -> Self {
        let r = camera_from_plane.rotation.to_rotation_matrix().into_inner();
        let n = r.column(2).into_owned();
        let o = camera_from_plane.translation.vector;
        Self {
            rt: r.transpose(),
            n,
            o,
            no: n.dot(&o),
        }
    }
}

struct Ctx<'a> {
    scene: &'a CameraScene,
    planes: Vec<Frame>,
    faces: Vec<Vec<Option<Frame>>>,
    e: &'a Exposure,
    fx: f64,
    sub_var: f64,
}

impl Ctx<'_> {
    /// Brightness factor for a surface point at distance `d` with `|cos θ| = c`.
    #[inline]
    fn shade(&self, c: f64, d: f64) -> f64 {
        let f = if self.e.falloff == 0.0 {
            1.0
        } else if self.e.falloff == 2.0 {
            let q = self.e.reference_mm / d;
            q * q
        } else {
            (self.e.reference_mm / d).powf(self.e.falloff)
        };
        self.e.white_dn * c * f
    }

    /// Box-filtered pattern value on a plane (`camera_from_plane`) hit at `t`; with `blend_background` the
    /// pattern's outside is the background (a finite board seen against it).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn pattern_value(
        &self,
        f: &Frame,
        pattern: &PlanarPattern,
        t: f64,
        r: &Vector3<f64>,
        ru: &Vector3<f64>,
        rv: &Vector3<f64>,
        blend_background: bool,
    ) -> f64 {
        let nr = f.n.dot(r);
        let p = r * t;
        let q = f.rt * (p - f.o);
        let dpu = (ru - r * (f.n.dot(ru) / nr)) * t;
        let dpv = (rv - r * (f.n.dot(rv) / nr)) * t;
        let qu = f.rt * dpu;
        let qv = f.rt * dpv;
        let b = self.e.aperture_mm * self.fx * (1.0 / t - 1.0 / self.e.focus_mm).abs();
        let var = self.sub_var + b * b / 16.0;
        let hx = (3.0 * var * (qu.x * qu.x + qv.x * qv.x)).sqrt();
        let hy = (3.0 * var * (qu.y * qu.y + qv.y * qv.y)).sqrt();
        let rn = r.norm();
        let k = self.shade((nr / rn).abs(), t * rn);
        let mut pat = *pattern;
        if blend_background {
            pat.outside = if k > 0.0 {
                self.e.background_dn / k
            } else {
                0.0
            };
        }
        k * pat.box_mean(q.x, q.y, hx, hy)
    }

    /// The nearest surface along `r`: its `t` and what it is.
    fn nearest(&self, r: &Vector3<f64>) -> Option<(f64, Hit)> {
        let mut best = f64::INFINITY;
        let mut hit: Option<Hit> = None;
        for (i, (pl, f)) in self.scene.planes.iter().zip(&self.planes).enumerate() {
            let nr = f.n.dot(r);
            if nr.abs() < GRAZING {
                continue;
            }
            let t = f.no / nr;
            if !(t > 0.0 && t < best) {
                continue;
            }
            let q = f.rt * (r * t - f.o);
            // Half a millimetre beyond the extent: the box mean there blends with the background.
            let e = pl.extent;
            let m = 0.5;
            if q.x >= e[0] - m && q.x <= e[1] + m && q.y >= e[2] - m && q.y <= e[3] + m {
                best = t;
                hit = Some(Hit::Plane(i));
            }
        }
        for (bi, body) in self.scene.bodies.iter().enumerate() {
            let (mut t_in, mut t_out, mut entry) = (0.0f64, f64::INFINITY, usize::MAX);
            let mut miss = false;
            for (k, pl) in body.planes.iter().enumerate() {
                let den = pl.normal.dot(r);
                if den.abs() < GRAZING {
                    if pl.offset < 0.0 {
                        miss = true;
                        break;
                    }
                    continue;
                }
                let t = pl.offset / den;
                if den < 0.0 {
                    if t > t_in {
                        t_in = t;
                        entry = k;
                    }
                } else if t < t_out {
                    t_out = t;
                }
            }
            if !miss && entry != usize::MAX && t_in < t_out && t_in > 0.0 && t_in < best {
                best = t_in;
                hit = Some(Hit::Body(bi, entry));
            }
        }
        for (si, s) in self.scene.spheres.iter().enumerate() {
            let c = s.centre.coords;
            let rr = r.norm_squared();
            let rc = r.dot(&c);
            let disc = rc * rc - rr * (c.norm_squared() - s.radius * s.radius);
            if disc < 0.0 {
                continue;
            }
            let t = (rc - disc.sqrt()) / rr;
            if t > 0.0 && t < best {
                best = t;
                hit = Some(Hit::Sphere(si));
            }
        }
        hit.map(|h| (best, h))
    }

    /// The value of one ray `r = (x, y, 1)` with pixel derivatives `ru`, `rv`.
    fn ray_value(
        &self,
        r: &Vector3<f64>,
        ru: &Vector3<f64>,
        rv: &Vector3<f64>,
        nearest: Option<(f64, Hit)>,
    ) -> f64 {
        let (t, hit) = match nearest {
            Some((t, h)) => (t, Some(h)),
            None => (0.0, None),
        };
        match hit {
            None => self.e.background_dn,
            Some(Hit::Plane(i)) => {
                let pl = &self.scene.planes[i];
                self.pattern_value(&self.planes[i], &pl.pattern, t, r, ru, rv, true)
            }
            Some(Hit::Body(b, k)) => {
                let body = &self.scene.bodies[b];
                let pl = &body.planes[k];
                match (&pl.pattern, self.faces[b][k]) {
                    (Some((_, pattern)), Some(f)) => {
                        self.pattern_value(&f, pattern, t, r, ru, rv, false)
                    }
                    _ => {
                        let c = (pl.normal.dot(r) / r.norm()).abs();
                        self.shade(c, t * r.norm()) * body.reflectance
                    }
                }
            }
            Some(Hit::Sphere(i)) => {
                let s = &self.scene.spheres[i];
                let p = r * t;
                let n = (p - s.centre.coords) / s.radius;
                let c = (n.dot(r) / r.norm()).abs();
                self.shade(c, p.norm()) * s.reflectance
            }
        }
    }
}

fn prepare_planes(scene: &CameraScene) -> Vec<Frame> {
    scene
        .planes
        .iter()
        .map(|p| Frame::new(&p.camera_from_plane))
        .collect()
}

fn prepare_faces(scene: &CameraScene) -> Vec<Vec<Option<Frame>>> {
    scene
        .bodies
        .iter()
        .map(|b| {
            b.planes
                .iter()
                .map(|p| p.pattern.as_ref().map(|(f, _)| Frame::new(f)))
                .collect()
        })
        .collect()
}

/// The pixel rectangle `[u0, u1) x [v0, v1)` the scene's bounds project into (the whole image when a bound point
/// cannot be projected).
fn pixel_bounds(scene: &CameraScene, camera: &CameraModel) -> [usize; 4] {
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
    [
        clamp((u0 - m).floor(), w),
        clamp((u1 + m).ceil() + 1.0, w),
        clamp((v0 - m).floor(), h),
        clamp((v1 + m).ceil() + 1.0, h),
    ]
}

/// Separable Gaussian blur of a float image in place (edges clamped).
fn gaussian_blur(img: &mut [f32], w: usize, h: usize, sigma: f64) {
    if !(sigma > 0.05) {
        return;
    }
    let radius = (3.0 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let s: f32 = k.iter().sum();
    k.iter_mut().for_each(|x| *x /= s);
    let mut tmp = vec![0f32; w * h];
    for y in 0..h {
        let row = &img[y * w..(y + 1) * w];
        for x in 0..w {
            let mut acc = 0f32;
            for (j, kj) in k.iter().enumerate() {
                let xx = (x as isize + j as isize - radius).clamp(0, w as isize - 1) as usize;
                acc += kj * row[xx];
            }
            tmp[y * w + x] = acc;
        }
    }
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0f32;
            for (j, kj) in k.iter().enumerate() {
                let yy = (y as isize + j as isize - radius).clamp(0, h as isize - 1) as usize;
                acc += kj * tmp[yy * w + x];
            }
            img[y * w + x] = acc;
        }
    }
}

/// A sub-pixel ray and what it meets.
type SubRay = (Vector3<f64>, Option<(f64, Hit)>);

/// Sub-pixel rays at most (`supersampling` is at most 8 per side).
const MAX_SUBSAMPLES: usize = 64;

/// The sub-pixel context and the whole-pixel one (footprint variance `1/12`).
struct Both<'a> {
    sub: Ctx<'a>,
    pixel: Ctx<'a>,
}

impl Both<'_> {
    fn nearest(&self, r: &Vector3<f64>) -> Option<(f64, Hit)> {
        self.sub.nearest(r)
    }

    fn ray_value(
        &self,
        r: &Vector3<f64>,
        ru: &Vector3<f64>,
        rv: &Vector3<f64>,
        near: Option<(f64, Hit)>,
    ) -> f64 {
        self.sub.ray_value(r, ru, rv, near)
    }
}

/// Stage 1: ray casting into a float image.
pub fn radiance(
    scene: &CameraScene,
    camera: &CameraModel,
    rays: &RayMap,
    exposure: &Exposure,
) -> Result<Vec<f32>> {
    let (w, h) = (rays.width(), rays.height());
    let n = exposure.supersampling.max(1) as usize;
    let ctx = Ctx {
        scene,
        planes: prepare_planes(scene),
        faces: prepare_faces(scene),
        e: exposure,
        fx: camera.fx(),
        sub_var: 1.0 / (12.0 * (n * n) as f64),
    };
    let pixel_ctx = Ctx {
        scene,
        planes: prepare_planes(scene),
        faces: prepare_faces(scene),
        e: exposure,
        fx: camera.fx(),
        sub_var: 1.0 / 12.0,
    };
    let ctx = Both {
        sub: ctx,
        pixel: pixel_ctx,
    };
    let [u0, u1, v0, v1] = pixel_bounds(scene, camera);
    let offsets: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) / n as f64 - 0.5).collect();
    let mut radiance = vec![exposure.background_dn as f32; w * h];
    {
        let mut rows: Vec<&mut [f32]> = radiance.chunks_mut(w).collect();
        for_each_row_chunk(&mut rows, |v, row| {
            if v < v0 || v >= v1 {
                return Ok(());
            }
            for (u, out) in row.iter_mut().enumerate().take(u1).skip(u0) {
                let (xy, j) = rays.at(u, v);
                let ru = Vector3::new(j[0], j[2], 0.0);
                let rv = Vector3::new(j[1], j[3], 0.0);
                // Rays through the sub-pixel centres; when all meet the same surface, one box-filtered value over
                // the whole pixel (exact for a pattern, and the same as the sub-sample mean on plain surfaces).
                let mut hits = [None; MAX_SUBSAMPLES];
                let mut same = true;
                let mut k = 0;
                for dv in &offsets {
                    for du in &offsets {
                        let r = Vector3::new(
                            xy[0] + j[0] * du + j[1] * dv,
                            xy[1] + j[2] * du + j[3] * dv,
                            1.0,
                        );
                        hits[k] = Some((r, ctx.nearest(&r)));
                        if k > 0 {
                            let id =
                                |h: &Option<SubRay>| h.and_then(|(_, n)| n.map(|(_, hit)| hit));
                            same &= id(&hits[k]) == id(&hits[0]);
                        }
                        k += 1;
                    }
                }
                let acc = if same {
                    let r = Vector3::new(xy[0], xy[1], 1.0);
                    let near = ctx.nearest(&r);
                    let value = ctx.pixel.ray_value(&r, &ru, &rv, near);
                    value * (n * n) as f64
                } else {
                    hits[..k]
                        .iter()
                        .flatten()
                        .map(|(r, near)| ctx.ray_value(r, &ru, &rv, *near))
                        .sum()
                };
                *out = (acc / (n * n) as f64) as f32;
            }
            Ok(())
        })?;
    }
    Ok(radiance)
}

/// Stage 2: vignetting.
pub fn vignette(radiance: &mut [f32], camera: &CameraModel, exposure: &Exposure) {
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let (cx, cy) = (camera.cx(), camera.cy());
    let half_diag2 = 0.25 * ((w * w + h * h) as f64);
    if exposure.vignetting > 0.0 {
        for v in 0..h {
            for u in 0..w {
                let r2 = ((u as f64 - cx).powi(2) + (v as f64 - cy).powi(2)) / half_diag2;
                radiance[v * w + u] *= (1.0 - exposure.vignetting * r2.min(1.5)) as f32;
            }
        }
    }
}

/// Stage 3: blur.
pub fn blur(radiance: &mut [f32], camera: &CameraModel, exposure: &Exposure) {
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    gaussian_blur(radiance, w, h, exposure.optical_blur_px);
}

/// Stage 4: noise and quantisation.
pub fn noise(
    radiance: &[f32],
    camera: &CameraModel,
    exposure: &Exposure,
    seed: u64,
) -> Result<GreyFrame> {
    let (w, h) = (camera.width() as usize, camera.height() as usize);
    let gain = exposure.full_well_e / 255.0;
    let read_var = (exposure.read_noise_e / gain).powi(2);
    let mut data = vec![0u8; w * h];
    {
        let mut rows: Vec<(&mut [u8], &[f32])> =
            data.chunks_mut(w).zip(radiance.chunks(w)).collect();
        for_each_row_chunk(&mut rows, |v, (out, inp)| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(v as u64);
            for (o, &s) in out.iter_mut().zip(inp.iter()) {
                let s = f64::from(s).max(0.0);
                let val = if exposure.noise {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    s + z * (s / gain + read_var).sqrt()
                } else {
                    s
                };
                *o = val.round().clamp(0.0, 255.0) as u8;
            }
            Ok(())
        })?;
    }
    GreyFrame::new(w as u32, h as u32, data)
}

/// The whole old renderer.
pub fn render(
    scene: &CameraScene,
    camera: &CameraModel,
    rays: &RayMap,
    exposure: &Exposure,
    seed: u64,
) -> Result<GreyFrame> {
    let mut r = radiance(scene, camera, rays, exposure)?;
    vignette(&mut r, camera, exposure);
    blur(&mut r, camera, exposure);
    noise(&r, camera, exposure, seed)
}
