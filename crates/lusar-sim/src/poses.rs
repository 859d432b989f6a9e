//! Pose samplers: board views, and probe sweeps over the phantom seen by a rig.
//!
//! ## Conventions
//! All draws come from the `ChaCha8Rng` passed in. Poses are `a_from_b`.
//! - **Board views** (`camera_from_board`): the board's centre at the rig's working distance times
//!   `1 + spread · U(−1, 1)`, shifted sideways by up to a quarter of the half field of view, turned by
//!   `R = R_z(roll) R_x(tilt_x) R_y(tilt_y)` from facing the camera (tilts `U(±max_tilt)`, roll `U(±max_roll)`);
//!   kept when the whole board (margin included) is inside both images by `view_margin_px`.
//! - **Probe sweeps** (`phantom_from_probe`): position `centre + U(±cuboid/2)` per phantom axis, rotation
//!   `R_x(a) R_y(b) R_z(c)` about the probe's origin with `a, b, c` uniform in `±range/2`; kept when at least one
//!   marker face is wholly inside both images and faces the cameras, and the ultrasound shows what the sweep is
//!   for (every wire echo inside the image by `ECHO_MARGIN_MM` for calibration and focus; for reconstruction the
//!   pose is first slid along its elevation axis so that the pinhead's centre is within
//!   `pinhead_elevation_jitter_mm` of the image plane, and the pinhead must be inside the image).
//! - **The rig** is placed once per sweep: it looks at the marker's centroid in the sweep's nominal pose from the
//!   rig's working distance, its viewing direction tilted from the probe's "up" (−z) by `view_tilt_deg` (about the
//!   probe's y, then x axis), image x along the probe's x axis. That fixes `camera_from_phantom`; each pose's
//!   `camera_from_probe = camera_from_phantom · phantom_from_probe`.

use lusar_camera::CameraModel;
use lusar_geometry::rotation::{EulerOrder, rotation_from_euler};
use lusar_models::ProbeMarker;
use lusar_ultrasound::config::PhantomDefinition;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::apparatus::{BoardTarget, PoseSampling, ProbeSweep, Transducer};
use crate::error::{Result, SimError};
use crate::render::ultrasound::wire_crossings;
use crate::rig::RigSpec;
use crate::scene::board_scene;

/// Every wire echo must be this far inside the ultrasound image (mm): the segmentation's morphological margins
/// and its dot margin (about 1.9 mm with the written parameters) plus a little.
pub(crate) const ECHO_MARGIN_MM: f64 = 2.2;
/// A marker face counts as seen when the angle between its outward normal and the direction to the camera is below
/// this (degrees).
pub(crate) const MAX_FACE_VIEW_ANGLE_DEG: f64 = 75.0;
/// Marker points must be this far inside the images (pixels).
pub(crate) const MARKER_MARGIN_PX: f64 = 4.0;

fn uniform(rng: &mut ChaCha8Rng, half: f64) -> f64 {
    if half > 0.0 {
        rng.random_range(-half..=half)
    } else {
        0.0
    }
}

fn inside(camera: &CameraModel, p: &Point3<f64>, margin: f64) -> bool {
    if !(p.z > 0.0) {
        return false;
    }
    let r2 = (p.x * p.x + p.y * p.y) / (p.z * p.z);
    if r2 >= camera.radial_limit_sq() {
        return false;
    }
    match camera.project(p) {
        Ok(q) => {
            q.x >= margin
                && q.y >= margin
                && q.x <= f64::from(camera.width()) - 1.0 - margin
                && q.y <= f64::from(camera.height()) - 1.0 - margin
        }
        Err(_) => false,
    }
}

/// The two cameras of a rig and `right_from_left`.
#[derive(Clone, Debug)]
pub struct RigCameras {
    /// Left camera.
    pub left: CameraModel,
    /// Right camera.
    pub right: CameraModel,
    /// `right_from_left`.
    pub right_from_left: Isometry3<f64>,
}

impl RigCameras {
    /// The cameras of a rig spec.
    pub fn new(rig: &RigSpec) -> Result<Self> {
        Ok(Self {
            left: rig.left_camera()?,
            right: rig.right_camera()?,
            right_from_left: rig.right_from_left(),
        })
    }

    /// The cameras as a `lusar_camera::StereoRig` (the true calibration, as tracking takes it).
    pub fn stereo_rig(&self) -> Result<lusar_camera::StereoRig> {
        Ok(lusar_camera::StereoRig::new(
            self.left.clone(),
            self.right.clone(),
            self.right_from_left,
        )?)
    }

    /// Whether a left-camera point is inside both images by `margin` pixels.
    pub fn sees(&self, p_left: &Point3<f64>, margin: f64) -> bool {
        inside(&self.left, p_left, margin)
            && inside(&self.right, &(self.right_from_left * p_left), margin)
    }
}

/// Samples `board.views` board poses `camera_from_board` for a rig.
pub fn sample_board_views(
    rig: &RigSpec,
    cams: &RigCameras,
    board: &BoardTarget,
    max_attempts_per_pose: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Isometry3<f64>>> {
    let s = board.square_mm;
    let [nx, ny] = board.squares;
    let centre = Vector3::new(
        (f64::from(nx) / 2.0 - 1.0) * s,
        (f64::from(ny) / 2.0 - 1.0) * s,
        0.0,
    );
    let mut out = Vec::new();
    let budget = board.views * max_attempts_per_pose;
    for _ in 0..budget {
        if out.len() == board.views {
            break;
        }
        let d = rig.working_distance_mm * (1.0 + uniform(rng, board.distance_spread));
        let ox = uniform(rng, 0.25 * d * f64::from(rig.width) / 2.0 / rig.left.fx);
        let oy = uniform(rng, 0.25 * d * f64::from(rig.height) / 2.0 / rig.left.fy);
        let tilt = board.max_tilt_deg.to_radians();
        let (tx, ty) = (uniform(rng, tilt), uniform(rng, tilt));
        let roll = uniform(rng, board.max_roll_deg.to_radians());
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), roll)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), tx)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), ty);
        let t = Vector3::new(ox, oy, d) - r * centre;
        let pose = Isometry3::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_rotation_matrix(&r),
        );
        let scene = board_scene(board, &pose);
        if scene
            .bounds
            .iter()
            .all(|p| cams.sees(p, board.view_margin_px))
        {
            out.push(pose);
        }
    }
    if out.len() < board.views {
        return Err(SimError::Sampling {
            what: format!("{} board views", rig.name),
            message: format!(
                "only {} of {} views keep the {}x{}-square board ({} mm squares) inside both images after {budget} \
                 draws: the board is too large for the view at {} mm",
                out.len(),
                board.views,
                nx,
                ny,
                s,
                rig.working_distance_mm
            ),
        });
    }
    Ok(out)
}

/// The rig's nominal `camera_from_probe` (see the module doc).
pub(crate) fn nominal_camera_from_probe(rig: &RigSpec, marker: &ProbeMarker) -> Isometry3<f64> {
    let pts = marker.points();
    let n = pts.len().max(1) as f64;
    let target = pts
        .iter()
        .fold(Vector3::zeros(), |s, p| s + p.position.coords)
        / n;
    let [a, b] = rig.view_tilt_deg.map(f64::to_radians);
    let r = Rotation3::from_axis_angle(&Vector3::y_axis(), a)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), b);
    let eye = target - r * Vector3::z() * rig.working_distance_mm;
    Isometry3::from_parts(
        Translation3::from(eye),
        UnitQuaternion::from_rotation_matrix(&r),
    )
    .inverse()
}

/// The sweep's nominal `phantom_from_probe` (probe axes = phantom axes at `centre_mm`).
pub(crate) fn nominal_phantom_from_probe(sweep: &ProbeSweep) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(Vector3::from(sweep.centre_mm)),
        UnitQuaternion::identity(),
    )
}

/// What the ultrasound must show for a pose to be kept.
#[derive(Clone, Copy, Debug)]
pub enum UsRequirement<'a> {
    /// Every wire echo inside the image (calibration, focus).
    AllWires(&'a PhantomDefinition),
    /// The pinhead (centre, phantom frame) in the image plane and inside the image (reconstruction).
    Pinhead(Point3<f64>),
}

/// A sampled probe pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbePose {
    /// The probe in the phantom frame.
    pub phantom_from_probe: Isometry3<f64>,
    /// The probe in the left camera's frame.
    pub camera_from_probe: Isometry3<f64>,
}

/// Whether the marker is seen: at least one face wholly inside both images and facing the cameras.
pub(crate) fn marker_seen(
    cams: &RigCameras,
    marker: &ProbeMarker,
    camera_from_probe: &Isometry3<f64>,
) -> bool {
    let eye_probe = camera_from_probe.inverse() * Point3::origin();
    let eye_right =
        camera_from_probe.inverse() * (cams.right_from_left.inverse() * Point3::origin());
    let cos_max = MAX_FACE_VIEW_ANGLE_DEG.to_radians().cos();
    marker.faces.iter().any(|f| {
        let n = f.outward_normal();
        (0..f.num_points()).all(|id| {
            let Some(p) = f.probe_point(id) else {
                return false;
            };
            let faces = |eye: &Point3<f64>| n.dot(&(eye - p).normalize()) > cos_max;
            faces(&eye_probe)
                && faces(&eye_right)
                && cams.sees(&(camera_from_probe * p), MARKER_MARGIN_PX)
        })
    })
}

fn us_ok(
    us: &Transducer,
    probe_from_image: &Isometry3<f64>,
    phantom_from_probe: &Isometry3<f64>,
    req: &UsRequirement<'_>,
) -> bool {
    let image_from_phantom = probe_from_image.inverse() * phantom_from_probe.inverse();
    let within = |x: f64, y: f64| {
        x >= ECHO_MARGIN_MM
            && x <= us.width_mm - ECHO_MARGIN_MM
            && y >= ECHO_MARGIN_MM
            && y <= us.depth_mm - ECHO_MARGIN_MM
    };
    match req {
        UsRequirement::AllWires(ph) => {
            let c = wire_crossings(ph, &image_from_phantom, us);
            c.len() == 3 * ph.patterns.len()
                && c.iter().all(|w| within(w.image_mm[0], w.image_mm[1]))
        }
        UsRequirement::Pinhead(p) => {
            let q = image_from_phantom * p;
            within(q.x, q.y)
        }
    }
}

/// Samples a probe sweep seen by a rig placed at `camera_from_phantom`, and by every rig of `also_seen_by` (its
/// cameras and its `camera_from_phantom`): rigs that record the same poses at the same time.
#[allow(clippy::too_many_arguments)]
pub fn sample_probe_sweep(
    what: &str,
    sweep: &ProbeSweep,
    sampling: &PoseSampling,
    cams: &RigCameras,
    also_seen_by: &[(&RigCameras, Isometry3<f64>)],
    marker: &ProbeMarker,
    camera_from_phantom: &Isometry3<f64>,
    us: &Transducer,
    probe_from_image: &Isometry3<f64>,
    req: UsRequirement<'_>,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<ProbePose>> {
    let nominal = nominal_phantom_from_probe(sweep);
    let seen_by_all = |phantom_from_probe: &Isometry3<f64>| {
        marker_seen(cams, marker, &(camera_from_phantom * phantom_from_probe))
            && also_seen_by
                .iter()
                .all(|(c, cp)| marker_seen(c, marker, &(cp * phantom_from_probe)))
    };
    if !seen_by_all(&nominal) {
        return Err(SimError::Sampling {
            what: what.into(),
            message: "the probe's marker is outside every view at the nominal pose (no face wholly inside both \
                      images and facing the cameras): check the rig's working distance and view tilt"
                .into(),
        });
    }
    let mut out = Vec::new();
    let budget = sweep.count * sampling.max_attempts_per_pose;
    for _ in 0..budget {
        if out.len() == sweep.count {
            break;
        }
        let t = Vector3::new(
            sweep.centre_mm[0] + uniform(rng, sweep.cuboid_mm[0] / 2.0),
            sweep.centre_mm[1] + uniform(rng, sweep.cuboid_mm[1] / 2.0),
            sweep.centre_mm[2] + uniform(rng, sweep.cuboid_mm[2] / 2.0),
        );
        let angles = [0, 1, 2].map(|k| uniform(rng, sweep.euler_range_deg[k].to_radians() / 2.0));
        let jitter = uniform(rng, sampling.pinhead_elevation_jitter_mm);
        let r = rotation_from_euler(EulerOrder::Xyz, angles);
        let mut phantom_from_probe = Isometry3::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_rotation_matrix(&r),
        );
        if let UsRequirement::Pinhead(p) = req {
            // Slide along the image's normal so that the pinhead is `jitter` from the plane.
            let phantom_from_image = phantom_from_probe * probe_from_image;
            let e = (phantom_from_image.inverse() * p).z;
            let normal = phantom_from_image.rotation * Vector3::z();
            phantom_from_probe = Isometry3::from_parts(
                Translation3::from(normal * (e - jitter)),
                UnitQuaternion::identity(),
            ) * phantom_from_probe;
        }
        let camera_from_probe = camera_from_phantom * phantom_from_probe;
        if seen_by_all(&phantom_from_probe)
            && us_ok(us, probe_from_image, &phantom_from_probe, &req)
        {
            out.push(ProbePose {
                phantom_from_probe,
                camera_from_probe,
            });
        }
    }
    if out.len() < sweep.count {
        return Err(SimError::Sampling {
            what: what.into(),
            message: format!(
                "only {} of {} poses keep the marker in view and the ultrasound target in the image after {budget} \
                 draws: reduce the sweep's cuboid or angle ranges",
                out.len(),
                sweep.count
            ),
        });
    }
    Ok(out)
}
