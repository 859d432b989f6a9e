//! Building the camera scenes of the apparatus (a board view, the probe over the phantom) and their visible
//! ground-truth points.
//!
//! ## Models
//! - Board: the checkerboard of [`BoardTarget`] in the board frame of `docs/conventions.md` (origin at the first
//!   inner corner, x along the first row, z into the board), on its white margin, against the background.
//! - Probe: a convex body (bottom `z = 0` at the array's face, flat top at `z = −height`, sides `|y| = half
//!   width`, ends `|x| = length/2`, and one slanted plane per marker face, through the face, along its outward
//!   normal). Each face plane carries its strip (`lusar_models::MarkerFace`, the strip's colouring by
//!   `first_square`) on the tape rectangle centred on the strip; the rest of the body is plain.
//! - Phantom fiducials: diffuse spheres (`lusar_models::PhantomFiducials`).

use lusar_models::{FaceColour, PhantomFiducials, ProbeMarker};
use nalgebra::{Isometry3, Point3, Vector3};

use crate::apparatus::{BoardTarget, Imaging, ProbeBody};
use crate::render::camera::{
    BodyPlane, Bow, CameraScene, ConvexBody, PlaneObject, Sphere, first_hit,
};
use crate::render::pattern::{Checker, PlanarPattern};

/// Points sampled along each edge of an outline for the scene's projected bounds.
const BOUND_SAMPLES_PER_EDGE: usize = 12;
/// A point is visible when the first surface along its ray is within this fraction of its distance.
const VISIBILITY_TOLERANCE: f64 = 1e-6;

fn edge_points(corners: &[Point3<f64>], out: &mut Vec<Point3<f64>>, closed: bool) {
    let n = corners.len();
    let m = if closed { n } else { n - 1 };
    for i in 0..m {
        let (a, b) = (corners[i], corners[(i + 1) % n]);
        for k in 0..=BOUND_SAMPLES_PER_EDGE {
            let s = k as f64 / BOUND_SAMPLES_PER_EDGE as f64;
            out.push(a + (b - a) * s);
        }
    }
}

/// The board's outline `[x0, x1, y0, y1]` (mm, board frame: margin included).
pub(crate) fn board_extent(b: &BoardTarget) -> [f64; 4] {
    let s = b.square_mm;
    let [nx, ny] = b.squares;
    [
        -s - b.margin_mm,
        f64::from(nx - 1) * s + b.margin_mm,
        -s - b.margin_mm,
        f64::from(ny - 1) * s + b.margin_mm,
    ]
}

/// Half the diagonal of the board's outline (mm).
pub(crate) fn board_half_diagonal(b: &BoardTarget) -> f64 {
    let e = board_extent(b);
    0.5 * (e[1] - e[0]).hypot(e[3] - e[2])
}

/// The board's bow as the renderer takes it (`None` when flat): `z = k ρ²` about the outline's centre.
pub(crate) fn board_bow(b: &BoardTarget) -> Option<Bow> {
    if b.bow_mm == 0.0 {
        return None;
    }
    let e = board_extent(b);
    let r = board_half_diagonal(b);
    Some(Bow {
        centre: [0.5 * (e[0] + e[1]), 0.5 * (e[2] + e[3])],
        curvature: b.bow_mm / (r * r),
    })
}

/// The inner corners of the board in the board frame, by id `r * cols + c` (on the bowed surface, if bowed).
pub(crate) fn board_corners(b: &BoardTarget) -> Vec<Point3<f64>> {
    let [nx, ny] = b.squares;
    let bow = board_bow(b);
    let mut out = Vec::new();
    for r in 0..ny - 1 {
        for c in 0..nx - 1 {
            let (x, y) = (f64::from(c) * b.square_mm, f64::from(r) * b.square_mm);
            let z = bow.map_or(0.0, |w| w.z(x, y));
            out.push(Point3::new(x, y, z));
        }
    }
    out
}

/// The scene of a board at `camera_from_board`.
pub fn board_scene(b: &BoardTarget, camera_from_board: &Isometry3<f64>) -> CameraScene {
    let s = b.square_mm;
    let [nx, ny] = b.squares;
    let rect = [-s, f64::from(nx - 1) * s, -s, f64::from(ny - 1) * s];
    let extent = board_extent(b);
    let pattern = PlanarPattern {
        checker: Some(Checker {
            rect,
            square: s,
            dark: b.dark,
            bright: b.bright,
        }),
        surround: Some((extent, b.bright)),
        outside: 0.0,
    };
    let corners: Vec<Point3<f64>> = [
        (extent[0], extent[2]),
        (extent[1], extent[2]),
        (extent[1], extent[3]),
        (extent[0], extent[3]),
    ]
    .iter()
    .map(|&(x, y)| camera_from_board * Point3::new(x, y, 0.0))
    .collect();
    let mut bounds = Vec::new();
    edge_points(&corners, &mut bounds, true);
    CameraScene {
        planes: vec![PlaneObject {
            camera_from_plane: *camera_from_board,
            pattern,
            extent,
            bow: board_bow(b),
        }],
        bodies: vec![],
        spheres: vec![],
        bounds,
    }
}

fn transformed(
    normal: Vector3<f64>,
    offset: f64,
    camera_from_probe: &Isometry3<f64>,
) -> (Vector3<f64>, f64) {
    let n = camera_from_probe.rotation * normal;
    (n, offset + n.dot(&camera_from_probe.translation.vector))
}

/// The scene of the probe at `camera_from_probe` and the phantom's fiducials at `camera_from_phantom`.
pub fn probe_scene(
    body: &ProbeBody,
    marker: &ProbeMarker,
    fiducials: Option<(&PhantomFiducials, &Isometry3<f64>)>,
    imaging: &Imaging,
    camera_from_probe: &Isometry3<f64>,
) -> CameraScene {
    let (l2, hw, h) = (body.length_mm / 2.0, body.half_width_mm, body.height_mm);
    let mut planes: Vec<BodyPlane> = [
        (Vector3::z(), 0.0),
        (-Vector3::z(), h),
        (Vector3::y(), hw),
        (-Vector3::y(), hw),
        (Vector3::x(), l2),
        (-Vector3::x(), l2),
    ]
    .iter()
    .map(|&(n, d)| {
        let (normal, offset) = transformed(n, d, camera_from_probe);
        BodyPlane {
            normal,
            offset,
            pattern: None,
        }
    })
    .collect();
    for f in &marker.faces {
        let n = f.outward_normal();
        let d = n.dot(&f.probe_from_face.translation.vector);
        let (normal, offset) = transformed(n, d, camera_from_probe);
        let [len, wid] = f.size_mm();
        let (dark, bright) = match f.first_square {
            FaceColour::Dark => (body.dark, body.bright),
            FaceColour::Light => (body.bright, body.dark),
        };
        let [tl, tw] = body.tape_mm;
        let (cx, cy) = (len / 2.0, wid / 2.0);
        let pattern = PlanarPattern {
            checker: Some(Checker {
                rect: [0.0, len, 0.0, wid],
                square: f.square_mm,
                dark,
                bright,
            }),
            surround: Some((
                [cx - tl / 2.0, cx + tl / 2.0, cy - tw / 2.0, cy + tw / 2.0],
                body.tape,
            )),
            outside: body.body,
        };
        planes.push(BodyPlane {
            normal,
            offset,
            pattern: Some((camera_from_probe * f.probe_from_face, pattern)),
        });
    }
    let mut bounds = Vec::new();
    for &z in &[0.0, -h] {
        let c: Vec<Point3<f64>> = [(-l2, -hw), (l2, -hw), (l2, hw), (-l2, hw)]
            .iter()
            .map(|&(x, y)| camera_from_probe * Point3::new(x, y, z))
            .collect();
        edge_points(&c, &mut bounds, true);
    }
    let mut spheres = Vec::new();
    if let Some((fid, camera_from_phantom)) = fiducials {
        let r = fid.diameter_mm / 2.0;
        for f in &fid.fiducials {
            let c = camera_from_phantom * f.position;
            for d in [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y()] {
                bounds.push(c + d * r);
            }
            spheres.push(Sphere {
                centre: c,
                radius: r,
                reflectance: imaging.fiducial,
            });
        }
    }
    CameraScene {
        planes: vec![],
        bodies: vec![ConvexBody {
            planes,
            reflectance: body.body,
        }],
        spheres,
        bounds,
    }
}

/// Whether a point of a surface (camera frame) is the first thing its ray meets (not hidden by the scene).
pub(crate) fn unoccluded(scene: &CameraScene, p: &Point3<f64>) -> bool {
    if !(p.z > 0.0) {
        return false;
    }
    let r = p.coords / p.z;
    match first_hit(scene, &r) {
        Some(t) => t >= p.z * (1.0 - VISIBILITY_TOLERANCE),
        None => true,
    }
}
