//! The orientation of 180°-symmetric faces (the 6x2: `squares_long + squares_short` even), which
//! `lusar_vision::strip` identifies only up to a half turn (its vertex 0 is the one nearer the image's top-left
//! corner, a convention).
//!
//! ## Evidence, in order
//! 1. **An asymmetric face that spans a plane** (four or more points, not all on one line, in either image): its
//!    single-camera pose (homography) predicts the symmetric face's vertices under both labellings.
//! 2. **An asymmetric face's points on one line** (a dim 7x2 gives only its inner row, whose homography is any plane
//!    through the row): the symmetric face's own pose under each labelling predicts them, in both images.
//! 3. **The asymmetric face's squares in the image**, when it was not detected at all (the top face seen at a
//!    grazing angle, squares ~5 px across): under each labelling the symmetric face's pose predicts the centres
//!    of the other face's squares; a labelling is supported when every predicted light square is brighter than
//!    every predicted dark one by [`CHECKER_MIN_STEP`] grey levels (a pattern of 14 alternating squares that
//!    a wrong placement meets by chance about once in 3432 for random greys). Under the half turn the other face
//!    is predicted across the symmetric face, on the probe body or the background.
//!
//! In 1 and 2 a labelling wins when its RMS distance is [`SYMMETRY_MARGIN`] times smaller than the other's; in 3
//! when it is supported and the other is not. Otherwise (or with none of the evidence) the face is dropped.
//! Measured with `cargo run -p lusar-sim --release --example probe_detection -- narrow-100 reconstruction SEED`.

use lusar_camera::{CameraModel, StereoRig};
use lusar_models::marker::{FaceColour, MarkerFace, ProbeMarker};
use lusar_vision::GreyImage;
use nalgebra::{Isometry3, Point2, Point3, Vector3};

use crate::detect::SearchReport;
use crate::observation::Side;

/// Identified points of one image: (marker id, pixel).
type IdPixels = Vec<(u32, Point2<f64>)>;

/// A symmetric face's labelling (or its half turn) is accepted when its RMS distance to the reference prediction
/// is this many times smaller than the other's.
pub(crate) const SYMMETRY_MARGIN: f64 = 3.0;
/// Smallest step (grey levels) between the darkest predicted light square and the brightest predicted dark one for
/// the checker evidence (3): the strip detector's default smallest corner contrast (12) less the share lost to
/// sampling a foreshortened square near its edge.
pub const CHECKER_MIN_STEP: f64 = 8.0;
/// Where each square is sampled, as fractions of the square from its centre along both face axes (the centre and
/// four points a fifth of a square away; the mean of the five): tolerant to a prediction ~1 px off on a square ~5 px
/// across.
const CHECKER_SAMPLE_OFFSET: f64 = 0.2;

/// Whether a face's pattern is unchanged by a half turn (`squares_long + squares_short` even): its detected ids
/// are then known only up to that turn.
pub(crate) fn is_symmetric(face: &MarkerFace) -> bool {
    (face.squares_long + face.squares_short).is_multiple_of(2)
}

/// The local id of vertex `(c, r)` after a half turn: `(L − c, S − r)`.
pub(crate) fn half_turn(face: &MarkerFace, local: u32) -> u32 {
    let cols = face.vertex_cols();
    let (c, r) = (local % cols, local / cols);
    (face.squares_short - r) * cols + (face.squares_long - c)
}

/// Decides the orientation of every detected 180°-symmetric face (see the module documentation): reference poses
/// from the evidence, in its order (1: the asymmetric face with the most points in either image, its homography),
/// predict the symmetric face's vertices; the first reference under which one labelling is [`SYMMETRY_MARGIN`]
/// times closer than the other decides it (kept or turned); with none, the face is dropped (counted in `report`).
pub(crate) fn resolve_symmetric(
    rig: &StereoRig,
    marker: &ProbeMarker,
    images: [&GreyImage; 2],
    left: Vec<(u32, Point2<f64>)>,
    right: Vec<(u32, Point2<f64>)>,
    report: &mut SearchReport,
) -> (IdPixels, IdPixels) {
    let face_of = |id: u32| marker.faces.iter().position(|f| f.local_id(id).is_some());
    if !marker.faces.iter().any(is_symmetric) {
        return (left, right);
    }
    // Reference pose (left-camera frame).
    let mut best: Option<(usize, Isometry3<f64>)> = None;
    for (side, pts) in [(Side::Left, &left), (Side::Right, &right)] {
        let camera = match side {
            Side::Left => &rig.left,
            Side::Right => &rig.right,
        };
        for (fi, face) in marker.faces.iter().enumerate() {
            if is_symmetric(face) {
                continue;
            }
            let (mut f, mut px) = (Vec::new(), Vec::new());
            for (id, q) in pts.iter() {
                if let Some(p) = face.local_id(*id).and_then(|l| face.face_point(l)) {
                    f.push(p);
                    px.push(*q);
                }
            }
            if best.as_ref().is_some_and(|b| b.0 >= f.len()) || !spans_plane(&f) {
                continue;
            }
            if let Some(c_from_face) = crate::planar_pose::planar_pose(camera, &f, &px) {
                let c_from_probe = c_from_face * marker.faces[fi].probe_from_face.inverse();
                let left_from_probe = match side {
                    Side::Left => c_from_probe,
                    Side::Right => rig.right_from_left.inverse() * c_from_probe,
                };
                best = Some((f.len(), left_from_probe));
            }
        }
    }
    // The references in the order of the evidence; each face takes the first that decides it.
    let references: Vec<Isometry3<f64>> = best
        .map(|b| b.1)
        .into_iter()
        .chain(reference_from_symmetric(rig, marker, &left, &right))
        .chain(reference_from_checker(rig, marker, images, &left, &right))
        .collect();
    let mut resolve =
        |pts: Vec<(u32, Point2<f64>)>, camera: &CameraModel, c_from_left: Isometry3<f64>| {
            let mut out = Vec::new();
            for (fi, face) in marker.faces.iter().enumerate() {
                let mine: Vec<(u32, Point2<f64>)> = pts
                    .iter()
                    .copied()
                    .filter(|(id, _)| face_of(*id) == Some(fi))
                    .collect();
                if mine.is_empty() {
                    continue;
                }
                if !is_symmetric(face) {
                    out.extend(mine);
                    continue;
                }
                let err = |pose: &Isometry3<f64>, turn: bool| -> f64 {
                    let mut s = 0.0;
                    for (id, q) in &mine {
                        let local = face.local_id(*id).unwrap_or(0);
                        let local = if turn { half_turn(face, local) } else { local };
                        match face.probe_point(local).map(|p| camera.project(&(pose * p))) {
                            Some(Ok(pr)) => s += (pr - q).norm_squared(),
                            _ => return f64::INFINITY,
                        }
                    }
                    s
                };
                let m2 = SYMMETRY_MARGIN * SYMMETRY_MARGIN;
                let decided = references.iter().find_map(|reference| {
                    let pose = c_from_left * reference;
                    let (keep, turn) = (err(&pose, false), err(&pose, true));
                    if keep * m2 < turn {
                        Some(false)
                    } else if turn * m2 < keep {
                        Some(true)
                    } else {
                        None
                    }
                });
                match decided {
                    Some(false) => out.extend(mine),
                    Some(true) => out.extend(mine.into_iter().map(|(id, q)| {
                        let local = face.local_id(id).unwrap_or(0);
                        (face.id_offset + half_turn(face, local), q)
                    })),
                    None => report.symmetric_dropped += 1,
                }
            }
            out
        };
    let l = resolve(left, &rig.left, Isometry3::identity());
    let r = resolve(right, &rig.right, rig.right_from_left);
    (l, r)
}

/// Whether face points (mm) span the plane: at least four, not all on one line (a homography from one row of
/// points is any plane through it). Exact grid coordinates, so the test is exact.
fn spans_plane(f: &[Point2<f64>]) -> bool {
    let Some((a, b)) = f.first().zip(f.iter().find(|p| *p != &f[0])) else {
        return false;
    };
    let d = b - a;
    f.len() >= 4
        && f.iter().any(|p| {
            let e = p - a;
            (d.x * e.y - d.y * e.x).abs() > 1e-9 * d.norm_squared()
        })
}

/// A reference pose (left-camera frame) for [`resolve_symmetric`] when no asymmetric face spans a plane (a dim
/// 7x2 gives its inner row only): each detected symmetric face's own planar pose, under its labelling and under
/// the half turn, predicts the asymmetric faces' detected points in both images; the labelling
/// [`SYMMETRY_MARGIN`] times closer gives the reference. `None` when there are no asymmetric points or no
/// labelling is that much closer.
fn reference_from_symmetric(
    rig: &StereoRig,
    marker: &ProbeMarker,
    left: &[(u32, Point2<f64>)],
    right: &[(u32, Point2<f64>)],
) -> Option<Isometry3<f64>> {
    // The asymmetric faces' points: (probe point, pixel) per image.
    let evidence = |pts: &[(u32, Point2<f64>)]| -> Vec<(Point3<f64>, Point2<f64>)> {
        pts.iter()
            .filter_map(|(id, q)| {
                let face = marker
                    .faces
                    .iter()
                    .find(|f| !is_symmetric(f) && f.local_id(*id).is_some())?;
                Some((face.probe_point(face.local_id(*id)?)?, *q))
            })
            .collect()
    };
    let (ev_left, ev_right) = (evidence(left), evidence(right));
    if ev_left.is_empty() && ev_right.is_empty() {
        return None;
    }
    // Sum of squared reprojection errors of the evidence under a left_from_probe pose.
    let score = |left_from_probe: &Isometry3<f64>| -> f64 {
        let mut s = 0.0;
        for (camera, pose, ev) in [
            (&rig.left, *left_from_probe, &ev_left),
            (&rig.right, rig.right_from_left * left_from_probe, &ev_right),
        ] {
            for (p, q) in ev {
                match camera.project(&(pose * p)) {
                    Ok(pr) => s += (pr - q).norm_squared(),
                    Err(_) => return f64::INFINITY,
                }
            }
        }
        s
    };
    let m2 = SYMMETRY_MARGIN * SYMMETRY_MARGIN;
    first_decided(rig, marker, left, right, |keep, turn| {
        let (sk, st) = (score(keep), score(turn));
        if sk * m2 < st {
            Some(false)
        } else if st * m2 < sk {
            Some(true)
        } else {
            None
        }
    })
}

/// The first symmetric face detection (left image first) whose two labellings' poses (kept, turned) `decide`
/// tells apart (`Some(false)`: the detected labelling, `Some(true)`: the half turn), and that labelling's pose.
fn first_decided(
    rig: &StereoRig,
    marker: &ProbeMarker,
    left: &[(u32, Point2<f64>)],
    right: &[(u32, Point2<f64>)],
    decide: impl Fn(&Isometry3<f64>, &Isometry3<f64>) -> Option<bool>,
) -> Option<Isometry3<f64>> {
    for (side, pts) in [(Side::Left, left), (Side::Right, right)] {
        for face in marker.faces.iter().filter(|f| is_symmetric(f)) {
            let (Some(keep), Some(turn)) = (
                symmetric_face_pose(rig, side, face, pts, false),
                symmetric_face_pose(rig, side, face, pts, true),
            ) else {
                continue;
            };
            match decide(&keep, &turn) {
                Some(false) => return Some(keep),
                Some(true) => return Some(turn),
                None => {}
            }
        }
    }
    None
}

/// The pose (left-camera frame) of the probe from a symmetric face's points in one image, under its labelling or
/// the half turn; `None` when they do not span a plane or cannot be undistorted.
fn symmetric_face_pose(
    rig: &StereoRig,
    side: Side,
    face: &MarkerFace,
    pts: &[(u32, Point2<f64>)],
    turn: bool,
) -> Option<Isometry3<f64>> {
    let camera = match side {
        Side::Left => &rig.left,
        Side::Right => &rig.right,
    };
    let (mut f, mut px) = (Vec::new(), Vec::new());
    for (id, q) in pts {
        let Some(local) = face.local_id(*id) else {
            continue;
        };
        let local = if turn { half_turn(face, local) } else { local };
        f.push(face.face_point(local)?);
        px.push(*q);
    }
    if !spans_plane(&f) {
        return None;
    }
    let c_from_probe =
        crate::planar_pose::planar_pose(camera, &f, &px)? * face.probe_from_face.inverse();
    Some(match side {
        Side::Left => c_from_probe,
        Side::Right => rig.right_from_left.inverse() * c_from_probe,
    })
}

/// Bilinear grey at pixel `(x, y)` (pixel centres at integers); `None` outside the image.
fn grey_at(img: &GreyImage, x: f64, y: f64) -> Option<f64> {
    let (w, h) = (f64::from(img.width()), f64::from(img.height()));
    if !(x >= 0.0 && y >= 0.0 && x <= w - 1.0 && y <= h - 1.0) {
        return None;
    }
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (x0, y0) = (x0 as u32, y0 as u32);
    let (x1, y1) = (
        (x0 + 1).min(img.width() - 1),
        (y0 + 1).min(img.height() - 1),
    );
    let g = |x, y| img.get(x, y).map(f64::from);
    let top = g(x0, y0)? * (1.0 - fx) + g(x1, y0)? * fx;
    let bottom = g(x0, y1)? * (1.0 - fx) + g(x1, y1)? * fx;
    Some(top * (1.0 - fy) + bottom * fy)
}

/// Whether `face`'s squares, predicted in `camera` by `camera_from_probe`, show its checker pattern in `img` (see
/// the module documentation, 3); `None` when the face turns its back on the camera or a square falls outside the
/// image (no evidence either way).
fn checker_seen(
    img: &GreyImage,
    camera: &CameraModel,
    camera_from_probe: &Isometry3<f64>,
    face: &MarkerFace,
) -> Option<bool> {
    let camera_from_face = camera_from_probe * face.probe_from_face;
    // The outward normal is −z of the face frame; the face is seen when it points towards the camera.
    let centre = camera_from_face * Point3::origin();
    let normal = camera_from_face * -Vector3::z();
    if normal.dot(&centre.coords) >= 0.0 {
        return None;
    }
    let s = face.square_mm;
    let (mut light_min, mut dark_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..face.squares_long {
        for j in 0..face.squares_short {
            let (cx, cy) = ((f64::from(i) + 0.5) * s, (f64::from(j) + 0.5) * s);
            let d = CHECKER_SAMPLE_OFFSET * s;
            let mut sum = 0.0;
            for (dx, dy) in [(0.0, 0.0), (d, 0.0), (-d, 0.0), (0.0, d), (0.0, -d)] {
                let q = camera
                    .project(&(camera_from_face * Point3::new(cx + dx, cy + dy, 0.0)))
                    .ok()?;
                sum += grey_at(img, q.x, q.y)?;
            }
            let grey = sum / 5.0;
            let first = (i + j).is_multiple_of(2);
            let dark = first == (face.first_square == FaceColour::Dark);
            if dark {
                dark_max = dark_max.max(grey);
            } else {
                light_min = light_min.min(grey);
            }
        }
    }
    Some(light_min - dark_max >= CHECKER_MIN_STEP)
}

/// A reference pose (left-camera frame) from the checker evidence (see the module documentation, 3): the first
/// symmetric face detection (left image first) whose labelling, and not its half turn, makes some asymmetric
/// face's squares show their pattern in either image.
fn reference_from_checker(
    rig: &StereoRig,
    marker: &ProbeMarker,
    images: [&GreyImage; 2],
    left: &[(u32, Point2<f64>)],
    right: &[(u32, Point2<f64>)],
) -> Option<Isometry3<f64>> {
    let supported = |left_from_probe: &Isometry3<f64>| {
        marker.faces.iter().filter(|f| !is_symmetric(f)).any(|f| {
            [
                (images[0], &rig.left, *left_from_probe),
                (images[1], &rig.right, rig.right_from_left * left_from_probe),
            ]
            .iter()
            .any(|(img, camera, pose)| checker_seen(img, camera, pose, f) == Some(true))
        })
    };
    first_decided(rig, marker, left, right, |keep, turn| {
        match (supported(keep), supported(turn)) {
            (true, false) => Some(false),
            (false, true) => Some(true),
            _ => None,
        }
    })
}
