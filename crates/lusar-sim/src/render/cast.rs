//! Ray casting against a [`CameraScene`]: which surface a ray meets first, and the value it sees there.
//!
//! Every surface of the scene (each patterned plane, each bounding plane of each convex body, each sphere) gets a
//! [`SurfaceId`] (1-based; [`NO_HIT`] is the background), so that a pixel's corners can be compared cheaply.
//! A ray is `t · r` with `r = (x, y, 1)` in the camera frame; its pixel derivatives `ru = ∂r/∂u`, `rv = ∂r/∂v`
//! come from the [`RayMap`](crate::render::rays::RayMap).
//!
//! The value of a patterned surface is its exact box mean ([`PlanarPattern::box_mean`]) over a footprint of
//! per-axis variance `var_px + b²/16` px² mapped onto the plane by the ray's Jacobian (`b` the defocus disc's
//! diameter at depth `t`, see [`super::camera`]); shading is `white_dn · ρ · |cos θ| · (d_ref / d)^falloff`.

use nalgebra::{Isometry3, Matrix3, Vector3};

use crate::render::camera::{Bow, CameraScene, ConvexBody, Exposure};
use crate::render::pattern::PlanarPattern;

/// Smallest `|n · r|` (cosine times ray length) for a plane to count as hit: grazing rays see nothing.
const GRAZING: f64 = 1e-9;
/// How far (mm) beyond its extent a finite plane still counts as hit: there its box mean blends with the
/// background, so that the board's outline is area-sampled like its squares.
const EXTENT_MARGIN_MM: f64 = 0.5;

/// Relative tolerance on a body's vertex lying inside all its half-spaces, and the bounding sphere's slack (mm).
const VERTEX_TOLERANCE_MM: f64 = 1e-6;

/// A surface of the scene, 1-based; [`NO_HIT`] means the ray meets nothing.
pub(crate) type SurfaceId = u32;

/// The id of "no surface" (the background).
pub(crate) const NO_HIT: SurfaceId = 0;

/// A plane frame prepared for ray casting: `plane_from_camera`'s rotation, the normal (plane z), the origin.
#[derive(Clone, Copy, Debug)]
struct Frame {
    rt: Matrix3<f64>,
    n: Vector3<f64>,
    o: Vector3<f64>,
    /// `Rᵀ o`.
    rto: Vector3<f64>,
    no: f64,
}

impl Frame {
    fn new(camera_from_plane: &Isometry3<f64>) -> Self {
        let r = camera_from_plane.rotation.to_rotation_matrix().into_inner();
        let n = r.column(2).into_owned();
        let o = camera_from_plane.translation.vector;
        let rt = r.transpose();
        Self {
            rt,
            n,
            o,
            rto: rt * o,
            no: n.dot(&o),
        }
    }

    /// Plane coordinates `(x, y)` of the camera-frame point `p`.
    #[inline]
    fn xy(&self, p: &Vector3<f64>) -> (f64, f64) {
        let d = p - self.o;
        let m = &self.rt;
        (
            m[(0, 0)] * d.x + m[(0, 1)] * d.y + m[(0, 2)] * d.z,
            m[(1, 0)] * d.x + m[(1, 1)] * d.y + m[(1, 2)] * d.z,
        )
    }
}

/// Newton steps from the flat plane's hit to a bowed plane's: the bow's slope is below 4 % (twice the apparatus's
/// `MAX_BOW_FRACTION`), so each step gains more than a factor 50 and four reach machine precision.
const BOW_NEWTON_STEPS: usize = 4;

/// Where the ray `r` meets the (maybe bowed) plane `f`: the flat plane's `t = (n · o) / (n · r)`, then Newton's
/// method on `g(t) = q_z(t) − k ρ²(t)` with `q(t) = Rᵀ (r t − o)` the hit in the plane's frame. `None` for a
/// grazing ray.
#[inline]
fn plane_t(f: &Frame, bow: Option<&Bow>, r: &Vector3<f64>) -> Option<f64> {
    let nr = f.n.dot(r);
    if nr.abs() < GRAZING {
        return None;
    }
    let mut t = f.no / nr;
    if let Some(b) = bow {
        let m = f.rt * r;
        for _ in 0..BOW_NEWTON_STEPS {
            let q = m * t - f.rto;
            let (dx, dy) = (q.x - b.centre[0], q.y - b.centre[1]);
            let g = q.z - b.curvature * (dx * dx + dy * dy);
            let dg = m.z - 2.0 * b.curvature * (dx * m.x + dy * m.y);
            if dg.abs() < GRAZING {
                return None;
            }
            t -= g / dg;
        }
    }
    Some(t)
}

/// One surface, flattened out of the scene.
#[derive(Clone, Copy, Debug)]
enum Surface<'a> {
    /// A finite patterned plane (blends with the background at its edge), maybe bowed.
    Plane {
        frame: Frame,
        pattern: &'a PlanarPattern,
        bow: Option<Bow>,
    },
    /// A bounding plane of a convex body.
    Face {
        normal: Vector3<f64>,
        offset: f64,
        pattern: Option<(Frame, &'a PlanarPattern)>,
        reflectance: f64,
    },
    /// A sphere.
    Sphere {
        centre: Vector3<f64>,
        radius: f64,
        reflectance: f64,
    },
}

/// The vertices of a bounded convex body (the points where three bounding planes meet inside all the others);
/// `None` for an unbounded body.
fn vertices(body: &ConvexBody) -> Option<Vec<Vector3<f64>>> {
    let p = &body.planes;
    let mut vertices = Vec::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            for k in j + 1..p.len() {
                let m = Matrix3::from_rows(&[
                    p[i].normal.transpose(),
                    p[j].normal.transpose(),
                    p[k].normal.transpose(),
                ]);
                let Some(inv) = m.try_inverse() else {
                    continue;
                };
                let x = inv * Vector3::new(p[i].offset, p[j].offset, p[k].offset);
                if p.iter()
                    .all(|q| q.normal.dot(&x) <= q.offset + VERTEX_TOLERANCE_MM)
                {
                    vertices.push(x);
                }
            }
        }
    }
    // Bounded when the recession cone {d : n · d <= 0 for every plane} is {0}. With a vertex the cone is pointed,
    // so if it is not {0} it has an extreme ray, which lies on two of the planes: d = ±(n_i × n_j).
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let d = p[i].normal.cross(&p[j].normal);
            if d.norm() < VERTEX_TOLERANCE_MM {
                continue;
            }
            for d in [d, -d] {
                if p.iter().all(|q| q.normal.dot(&d) <= VERTEX_TOLERANCE_MM) {
                    return None;
                }
            }
        }
    }
    (!vertices.is_empty()).then_some(vertices)
}

/// A sphere around every vertex of a convex body: its centre and `|c|² − R²` (`None` for an unbounded body).
fn bounding_sphere(body: &ConvexBody) -> Option<(Vector3<f64>, f64)> {
    let vertices = vertices(body)?;
    let (mut lo, mut hi) = (vertices[0], vertices[0]);
    for v in &vertices {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    let c = (lo + hi) / 2.0;
    let r = vertices.iter().map(|v| (v - c).norm()).fold(0.0, f64::max) + VERTEX_TOLERANCE_MM;
    Some((c, c.norm_squared() - r * r))
}

/// Slack of a ray-space box (in `x/z`, `y/z`; 1e-9 is ~1e-6 px for the paper's cameras).
const RAY_BOX_SLACK: f64 = 1e-9;

/// The box `[x0, x1, y0, y1]` in ray space (`x/z`, `y/z`) holding the perspective images of `points`, if all are in
/// front of the camera. The image of a convex polytope in front of the camera is the convex hull of its vertices'
/// images, so a ray `(x, y, 1)` outside the box of a body's vertices cannot meet the body.
fn ray_box(points: &[Vector3<f64>]) -> Option<[f64; 4]> {
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in points {
        if !(p.z > VERTEX_TOLERANCE_MM) {
            return None;
        }
        let (x, y) = (p.x / p.z, p.y / p.z);
        b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
    }
    let s = RAY_BOX_SLACK;
    (!points.is_empty()).then_some([b[0] - s, b[1] + s, b[2] - s, b[3] + s])
}

/// Whether the ray `r` (`r.z > 0`) lies outside the ray-space box `b`.
#[inline]
fn outside_box(b: &[f64; 4], r: &Vector3<f64>) -> bool {
    r.z > 0.0 && (r.x < b[0] * r.z || r.x > b[1] * r.z || r.y < b[2] * r.z || r.y > b[3] * r.z)
}

/// A scene prepared for casting rays through one camera.
#[derive(Debug)]
pub(crate) struct Caster<'a> {
    scene: &'a CameraScene,
    e: &'a Exposure,
    fx: f64,
    /// Indexed by `id − 1`.
    surfaces: Vec<Surface<'a>>,
    /// The id of each body's first plane.
    body_first: Vec<SurfaceId>,
    /// Each body's bounding sphere (centre, `|c|² − R²`), for a quick rejection; `None` when unbounded.
    body_bounds: Vec<Option<(Vector3<f64>, f64)>>,
    /// Each body's ray-space box ([`ray_box`] of its vertices), for a tighter rejection; `None` when unbounded or
    /// reaching behind the camera.
    body_boxes: Vec<Option<[f64; 4]>>,
    /// Each sphere's `|c|² − R²`.
    sphere_c2r2: Vec<f64>,
    /// The id of the first sphere.
    sphere_first: SurfaceId,
}

impl<'a> Caster<'a> {
    /// Prepares `scene` for a camera of focal length `fx` (px) under `e`.
    pub(crate) fn new(scene: &'a CameraScene, e: &'a Exposure, fx: f64) -> Self {
        let mut surfaces = Vec::new();
        for p in &scene.planes {
            surfaces.push(Surface::Plane {
                frame: Frame::new(&p.camera_from_plane),
                pattern: &p.pattern,
                bow: p.bow,
            });
        }
        let mut body_first = Vec::with_capacity(scene.bodies.len());
        for b in &scene.bodies {
            body_first.push(surfaces.len() as SurfaceId + 1);
            for pl in &b.planes {
                surfaces.push(Surface::Face {
                    normal: pl.normal,
                    offset: pl.offset,
                    pattern: pl.pattern.as_ref().map(|(f, p)| (Frame::new(f), p)),
                    reflectance: b.reflectance,
                });
            }
        }
        let body_bounds = scene.bodies.iter().map(bounding_sphere).collect();
        let body_boxes = scene
            .bodies
            .iter()
            .map(|b| vertices(b).and_then(|v| ray_box(&v)))
            .collect();
        let sphere_c2r2 = scene
            .spheres
            .iter()
            .map(|s| s.centre.coords.norm_squared() - s.radius * s.radius)
            .collect();
        let sphere_first = surfaces.len() as SurfaceId + 1;
        for s in &scene.spheres {
            surfaces.push(Surface::Sphere {
                centre: s.centre.coords,
                radius: s.radius,
                reflectance: s.reflectance,
            });
        }
        Self {
            scene,
            e,
            fx,
            surfaces,
            body_first,
            body_bounds,
            body_boxes,
            sphere_c2r2,
            sphere_first,
        }
    }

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

    /// The nearest surface along `r`: its `t` and id.
    pub(crate) fn nearest(&self, r: &Vector3<f64>) -> Option<(f64, SurfaceId)> {
        let mut best = f64::INFINITY;
        let mut hit = NO_HIT;
        for (i, pl) in self.scene.planes.iter().enumerate() {
            let Surface::Plane { frame: f, bow, .. } = &self.surfaces[i] else {
                continue;
            };
            let Some(t) = plane_t(f, bow.as_ref(), r) else {
                continue;
            };
            if !(t > 0.0 && t < best) {
                continue;
            }
            let (x, y) = f.xy(&(r * t));
            let e = pl.extent;
            let m = EXTENT_MARGIN_MM;
            if x >= e[0] - m && x <= e[1] + m && y >= e[2] - m && y <= e[3] + m {
                best = t;
                hit = i as SurfaceId + 1;
            }
        }
        let rr = r.norm_squared();
        for (((body, &first), bound), bx) in self
            .scene
            .bodies
            .iter()
            .zip(&self.body_first)
            .zip(&self.body_bounds)
            .zip(&self.body_boxes)
        {
            if bx.is_some_and(|b| outside_box(&b, r)) {
                continue;
            }
            if let Some((c, c2r2)) = bound {
                let rc = r.dot(c);
                if rc * rc < rr * c2r2 || (rc < 0.0 && *c2r2 > 0.0) {
                    continue;
                }
            }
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
                if t_in >= t_out {
                    miss = true;
                    break;
                }
            }
            if !miss && entry != usize::MAX && t_in > 0.0 && t_in < best {
                best = t_in;
                hit = first + entry as SurfaceId;
            }
        }
        for (si, (s, c2r2)) in self.scene.spheres.iter().zip(&self.sphere_c2r2).enumerate() {
            let rc = r.dot(&s.centre.coords);
            let disc = rc * rc - rr * c2r2;
            if disc < 0.0 {
                continue;
            }
            let t = (rc - disc.sqrt()) / rr;
            if t > 0.0 && t < best {
                best = t;
                hit = self.sphere_first + si as SurfaceId;
            }
        }
        (hit != NO_HIT).then_some((best, hit))
    }

    /// The id of the nearest surface along `r` ([`NO_HIT`] for none).
    #[inline]
    pub(crate) fn hit_id(&self, r: &Vector3<f64>) -> SurfaceId {
        self.nearest(r).map_or(NO_HIT, |(_, id)| id)
    }

    /// Where `r` meets surface `id` (its own surface, ignoring the others), if it does in front of the camera.
    #[inline]
    pub(crate) fn t_on(&self, id: SurfaceId, r: &Vector3<f64>) -> Option<f64> {
        let t = match self.surfaces.get(id.checked_sub(1)? as usize)? {
            Surface::Plane { frame: f, bow, .. } => plane_t(f, bow.as_ref(), r)?,
            Surface::Face { normal, offset, .. } => {
                let den = normal.dot(r);
                if den.abs() < GRAZING {
                    return None;
                }
                offset / den
            }
            Surface::Sphere { centre, radius, .. } => {
                let rr = r.norm_squared();
                let rc = r.dot(centre);
                let disc = rc * rc - rr * (centre.norm_squared() - radius * radius);
                if disc < 0.0 {
                    return None;
                }
                (rc - disc.sqrt()) / rr
            }
        };
        (t > 0.0).then_some(t)
    }

    /// Box-filtered pattern value on a plane hit at `t` with a footprint of per-axis variance `var_px` (px²)
    /// before defocus; with `blend_background` the pattern's outside is the background.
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
        var_px: f64,
        blend_background: bool,
    ) -> f64 {
        // In the plane's frame: m = Rᵀ r (its z is n · r), q = m t − Rᵀ o; the footprint's derivatives
        // ∂q/∂u = t (Rᵀ r_u − m (n · r_u) / (n · r)), as the ray's intersection moves along the plane.
        let m = f.rt * r;
        let nr = m.z;
        let q = m * t - f.rto;
        let mu = f.rt * ru;
        let mv = f.rt * rv;
        let inr = 1.0 / nr;
        let qu = (mu - m * (mu.z * inr)) * t;
        let qv = (mv - m * (mv.z * inr)) * t;
        let b = self.e.aperture_mm * self.fx * (1.0 / t - 1.0 / self.e.focus_mm).abs();
        let var = var_px + b * b / 16.0;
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

    /// The value (grey levels, before vignetting) of ray `r` meeting surface `id` at `t`, its footprint of
    /// per-axis variance `var_px` px² (the sub-sample's or the pixel's area).
    #[inline]
    pub(crate) fn value(
        &self,
        id: SurfaceId,
        t: f64,
        r: &Vector3<f64>,
        ru: &Vector3<f64>,
        rv: &Vector3<f64>,
        var_px: f64,
    ) -> f64 {
        let Some(s) = id
            .checked_sub(1)
            .and_then(|i| self.surfaces.get(i as usize))
        else {
            return self.e.background_dn;
        };
        match s {
            Surface::Plane { frame, pattern, .. } => {
                self.pattern_value(frame, pattern, t, r, ru, rv, var_px, true)
            }
            Surface::Face {
                pattern: Some((frame, pattern)),
                ..
            } => self.pattern_value(frame, pattern, t, r, ru, rv, var_px, false),
            Surface::Face {
                normal,
                pattern: None,
                reflectance,
                ..
            } => {
                let rn = r.norm();
                self.shade((normal.dot(r) / rn).abs(), t * rn) * reflectance
            }
            Surface::Sphere {
                centre,
                radius,
                reflectance,
            } => {
                let p = r * t;
                let n = (p - centre) / *radius;
                let c = (n.dot(r) / r.norm()).abs();
                self.shade(c, p.norm()) * reflectance
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::camera::BodyPlane;

    fn box_body(faces: usize) -> ConvexBody {
        let c = Vector3::new(1.0, -2.0, 50.0);
        let planes = [
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
            Vector3::z(),
            -Vector3::z(),
        ]
        .iter()
        .take(faces)
        .map(|&n| BodyPlane {
            normal: n,
            offset: n.dot(&c) + 3.0,
            pattern: None,
        })
        .collect();
        ConvexBody {
            planes,
            reflectance: 0.5,
        }
    }

    #[test]
    fn a_box_is_bounded_by_a_sphere_through_its_corners() {
        let (c, c2r2) = bounding_sphere(&box_body(6)).unwrap();
        assert!((c - Vector3::new(1.0, -2.0, 50.0)).norm() < 1e-9);
        let r2 = c.norm_squared() - c2r2;
        assert!((r2 - 27.0).abs() < 1e-4, "{r2}");
    }

    #[test]
    fn a_ray_box_bounds_the_body_tightly() {
        let b = ray_box(&vertices(&box_body(6)).unwrap()).unwrap();
        // The box spans x in [-2, 4], y in [-5, 1] at z from 47 to 53: the extremes at the near face.
        for (got, want) in b
            .iter()
            .zip([-2.0 / 47.0, 4.0 / 47.0, -5.0 / 47.0, 1.0 / 47.0])
        {
            assert!((got - want).abs() < 1e-8, "{got} vs {want}");
        }
        let behind = [Vector3::new(0.0, 0.0, 5.0), Vector3::new(0.0, 0.0, -1.0)];
        assert!(ray_box(&behind).is_none());
    }

    #[test]
    fn a_bowed_plane_is_met_on_its_surface() {
        // A plane 100 mm away, tilted 30° about x, bowed by 0.5 mm over a 40 mm radius.
        let pose = Isometry3::from_parts(
            nalgebra::Translation3::new(3.0, -4.0, 100.0),
            nalgebra::UnitQuaternion::from_euler_angles(30f64.to_radians(), 0.0, 0.0),
        );
        let bow = Bow {
            centre: [5.0, -2.0],
            curvature: 0.5 / 1600.0,
        };
        let f = Frame::new(&pose);
        for (i, j) in [(-0.2, -0.15), (0.0, 0.0), (0.1, 0.2), (0.25, -0.05)] {
            let r = Vector3::new(i, j, 1.0);
            let flat = plane_t(&f, None, &r).unwrap();
            let t = plane_t(&f, Some(&bow), &r).unwrap();
            let q = pose.inverse() * nalgebra::Point3::from(r * t);
            assert!(
                (q.z - bow.z(q.x, q.y)).abs() < 1e-12,
                "off the surface by {}",
                q.z - bow.z(q.x, q.y)
            );
            // The bowed surface lies behind the flat one (z into the plane, positive bow) except at its centre.
            let qf = pose.inverse() * nalgebra::Point3::from(r * flat);
            assert!(
                t >= flat - 1e-12 && (t - flat) * r.norm() < 1.0,
                "{t} vs {flat} at {qf}"
            );
        }
    }

    #[test]
    fn an_open_body_is_never_culled() {
        assert!(bounding_sphere(&box_body(5)).is_none());
        assert!(bounding_sphere(&box_body(3)).is_none());
    }

    #[test]
    fn culling_does_not_change_what_a_ray_meets() {
        let scene = CameraScene {
            bodies: vec![box_body(6)],
            ..Default::default()
        };
        let e = Exposure::geometry_only();
        let mut caster = Caster::new(&scene, &e, 1.0);
        let mut hits = 0;
        for i in -40..=40 {
            for j in -40..=40 {
                let r = Vector3::new(f64::from(i) * 0.0025, f64::from(j) * 0.0025, 1.0);
                let culled = caster.nearest(&r);
                let saved = caster.body_bounds[0].take();
                let saved_box = caster.body_boxes[0].take();
                assert_eq!(caster.nearest(&r), culled, "{r}");
                caster.body_bounds[0] = saved;
                caster.body_boxes[0] = saved_box;
                hits += usize::from(culled.is_some());
            }
        }
        // The box (6 mm at 47 mm) covers about 0.13 of the ±0.1 field.
        assert!(hits > 400 && hits < 81 * 81, "{hits}");
    }
}
