//! The lab: the apparatus with its models, ready to plan and render the dataset's parts.
//!
//! A part is one [`Job`] (a kind recorded with a rig). Planning it samples its poses from a `ChaCha8Rng` seeded
//! by `seed_for(seed, "<rig>/<kind>")`; rendering frame `i` seeds its noise and speckle from the part's seed and
//! the frame's name, so every part and frame is reproducible on its own.

use lusar_models::{PhantomFiducials, ProbeMarker};
use lusar_ultrasound::config::PhantomDefinition;
use nalgebra::{Isometry3, Point3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::apparatus::{Apparatus, Job, Kind};
use crate::error::{Result, SimError, invalid};
use crate::frame::GreyFrame;
use crate::nwire_phantom::{phantom_definition, pinhead_centre};
use crate::poses::{
    ProbePose, RigCameras, UsRequirement, nominal_camera_from_probe, nominal_phantom_from_probe,
    sample_board_views, sample_probe_sweep,
};
use crate::render::camera::{CameraScene, Exposure, render};
use crate::render::rays::RayMap;
use crate::render::ultrasound::{UsScene, probe_from_image, render_us, wire_crossings};
use crate::rig::RigSpec;
use crate::scene::{board_corners, board_scene, probe_scene, unoccluded};
use crate::truth::{
    CONVENTIONS, CameraTruth, EchoTruth, FrameTruth, PartTruth, PinheadTruth, PointTruth, rows,
};

/// Tolerance (mm) on a marker face's tape lying on the probe's body.
const ON_BODY_TOLERANCE_MM: f64 = 0.05;

/// The marker and fiducial models the lab renders (`lusar_models`' types).
#[derive(Clone, Debug, PartialEq)]
pub struct Models {
    /// The probe's marker.
    pub marker: ProbeMarker,
    /// The phantom's fiducials.
    pub fiducials: PhantomFiducials,
}

impl Models {
    /// The paper's presets (`ProbeMarker::paper`, `PhantomFiducials::paper`).
    pub fn paper() -> Self {
        Self {
            marker: ProbeMarker::paper(),
            fiducials: PhantomFiducials::paper(),
        }
    }
}

/// A 64-bit seed for a named part or frame: FNV-1a of the name, mixed with `seed` by SplitMix64.
pub fn seed_for(seed: u64, name: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    let mut z = seed ^ h;
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The apparatus, its models and what follows from them.
#[derive(Clone, Debug)]
pub struct Lab {
    /// The apparatus.
    pub apparatus: Apparatus,
    /// The marker and fiducials.
    pub models: Models,
    /// The N-wire phantom.
    pub phantom: PhantomDefinition,
    /// The true `probe_from_image`.
    pub probe_from_image: Isometry3<f64>,
}

/// A part's poses, sampled.
#[derive(Clone, Debug)]
pub struct PartPlan {
    /// The job.
    pub job: Job,
    /// The rig.
    pub rig: RigSpec,
    /// Its cameras.
    pub cams: RigCameras,
    /// The part's seed.
    pub seed: u64,
    /// Board parts: `camera_from_board` per view.
    pub board_poses: Vec<Isometry3<f64>>,
    /// Probe parts: the probe's poses.
    pub probe_poses: Vec<ProbePose>,
    /// Probe parts: the phantom in the left camera's frame.
    pub camera_from_phantom: Option<Isometry3<f64>>,
}

/// One rendered frame.
#[derive(Clone, Debug)]
pub struct RenderedFrame {
    /// Left image.
    pub left: GreyFrame,
    /// Right image.
    pub right: GreyFrame,
    /// Ultrasound frame (probe parts).
    pub us: Option<GreyFrame>,
    /// Its truth.
    pub truth: FrameTruth,
}

/// Per-pixel rays of a rig's two cameras (computed once per rig).
#[derive(Clone, Debug)]
pub struct RigRays {
    /// Left camera.
    pub left: RayMap,
    /// Right camera.
    pub right: RayMap,
}

impl RigRays {
    /// The rays of a rig's cameras.
    pub fn new(cams: &RigCameras) -> Result<Self> {
        Ok(Self {
            left: RayMap::new(&cams.left)?,
            right: RayMap::new(&cams.right)?,
        })
    }
}

fn camera_truth(c: &lusar_camera::CameraModel) -> CameraTruth {
    let p = c.to_params();
    CameraTruth {
        width: c.width(),
        height: c.height(),
        intrinsics: std::array::from_fn(|i| p[i]),
    }
}

impl Lab {
    /// A lab, validated: the apparatus, the models, the phantom's N-wire rules, and the marker's faces on the body.
    pub fn new(apparatus: Apparatus, models: Models) -> Result<Self> {
        apparatus.validate()?;
        models.marker.validate()?;
        models.fiducials.validate()?;
        let phantom = phantom_definition(&apparatus.phantom, &models.fiducials)?;
        let b = &apparatus.probe;
        for f in &models.marker.faces {
            let [len, wid] = f.size_mm();
            let [tl, tw] = b.tape_mm;
            let (cx, cy) = (len / 2.0, wid / 2.0);
            for (x, y) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let p = f.probe_from_face * Point3::new(cx + x * tl / 2.0, cy + y * tw / 2.0, 0.0);
                let t = ON_BODY_TOLERANCE_MM;
                if p.x.abs() > b.length_mm / 2.0 + t
                    || p.y.abs() > b.half_width_mm + t
                    || p.z > t
                    || p.z < -b.height_mm - t
                {
                    return Err(invalid(
                        "probe",
                        format!(
                            "the tape of marker face `{}` reaches ({:.2}, {:.2}, {:.2}) mm, outside the {} x {} x {} \
                             mm body: the body does not carry the marker",
                            f.name,
                            p.x,
                            p.y,
                            p.z,
                            b.length_mm,
                            2.0 * b.half_width_mm,
                            b.height_mm
                        ),
                    ));
                }
            }
        }
        let probe_from_image = probe_from_image(&apparatus.ultrasound);
        Ok(Self {
            apparatus,
            models,
            phantom,
            probe_from_image,
        })
    }

    /// The paper's lab.
    pub fn paper() -> Result<Self> {
        Self::new(Apparatus::paper(), Models::paper())
    }

    /// The exposure of a rig's frames: the apparatus's lighting and sensor with the rig's optics (noise on).
    pub fn exposure(&self, rig: &RigSpec) -> Exposure {
        let i = &self.apparatus.imaging;
        Exposure {
            white_dn: i.white_dn,
            falloff: i.light_falloff,
            reference_mm: rig.working_distance_mm,
            background_dn: i.background_dn,
            full_well_e: i.full_well_e,
            read_noise_e: i.read_noise_e,
            supersampling: i.supersampling,
            aperture_mm: rig.aperture_mm,
            focus_mm: rig.focus_mm,
            optical_blur_px: rig.optical_blur_px,
            vignetting: rig.vignetting,
            field_jitter_px: rig.field_jitter_px,
            noise: true,
        }
    }

    /// Samples a part's poses.
    pub fn plan(&self, job: &Job, seed: u64) -> Result<PartPlan> {
        let mut plans = self.plan_joint(job, &[], seed)?;
        plans
            .pop()
            .ok_or_else(|| invalid("jobs", "no plan".to_string()))
    }

    /// Samples a part recorded by `job.rig` and, at the same time, by every rig named in `also`: one set of probe
    /// poses (in the phantom's frame) that every rig sees, each rig at its own nominal place (its working distance
    /// and view tilt) over the same phantom. The first plan is `job.rig`'s (seeded exactly as [`Lab::plan`] would
    /// seed it alone); the others follow in `also`'s order, each seeded from the first's seed and its rig's name.
    /// Board parts have no joint form (each rig records its own board views).
    pub fn plan_joint(&self, job: &Job, also: &[&str], seed: u64) -> Result<Vec<PartPlan>> {
        let a = &self.apparatus;
        let rig_named = |name: &str| {
            a.rig(name)
                .cloned()
                .ok_or_else(|| invalid("jobs", format!("no rig is named {name:?}")))
        };
        let rig = rig_named(&job.rig)?;
        let cams = RigCameras::new(&rig)?;
        let name = format!("{}/{}", rig.name, job.kind.name());
        let part_seed = seed_for(seed, &name);
        let mut rng = ChaCha8Rng::seed_from_u64(part_seed);
        let mut plan = PartPlan {
            job: job.clone(),
            rig: rig.clone(),
            cams: cams.clone(),
            seed: part_seed,
            board_poses: vec![],
            probe_poses: vec![],
            camera_from_phantom: None,
        };
        let what = format!("{name} poses");
        let (sweep, req) = match job.kind {
            Kind::Board => {
                if !also.is_empty() {
                    return Err(invalid(
                        "jobs",
                        "board views are recorded by one rig at a time".to_string(),
                    ));
                }
                plan.board_poses = sample_board_views(
                    &rig,
                    &cams,
                    &a.board,
                    a.poses.max_attempts_per_pose,
                    &mut rng,
                )?;
                return Ok(vec![plan]);
            }
            Kind::Calibration => (&a.poses.calibration, UsRequirement::AllWires(&self.phantom)),
            Kind::Focus => (&a.poses.focus, UsRequirement::AllWires(&self.phantom)),
            Kind::Reconstruction => (
                &a.poses.reconstruction,
                UsRequirement::Pinhead(pinhead_centre(&a.phantom)),
            ),
        };
        let placed = |rig: &RigSpec| {
            nominal_camera_from_probe(rig, &self.models.marker)
                * nominal_phantom_from_probe(sweep).inverse()
        };
        let camera_from_phantom = placed(&rig);
        let mut others = Vec::with_capacity(also.len());
        for name in also {
            let r = rig_named(name)?;
            let c = RigCameras::new(&r)?;
            let cp = placed(&r);
            others.push((r, c, cp));
        }
        let seen_by: Vec<(&RigCameras, Isometry3<f64>)> =
            others.iter().map(|(_, c, cp)| (c, *cp)).collect();
        plan.probe_poses = sample_probe_sweep(
            &what,
            sweep,
            &a.poses,
            &cams,
            &seen_by,
            &self.models.marker,
            &camera_from_phantom,
            &a.ultrasound,
            &self.probe_from_image,
            req,
            &mut rng,
        )?;
        plan.camera_from_phantom = Some(camera_from_phantom);
        let mut plans = Vec::with_capacity(1 + others.len());
        for (r, c, cp) in others {
            let probe_poses = plan
                .probe_poses
                .iter()
                .map(|p| ProbePose {
                    phantom_from_probe: p.phantom_from_probe,
                    camera_from_probe: cp * p.phantom_from_probe,
                })
                .collect();
            plans.push(PartPlan {
                job: Job {
                    rig: r.name.clone(),
                    kind: job.kind,
                },
                seed: seed_for(part_seed, &r.name),
                rig: r,
                cams: c,
                board_poses: vec![],
                probe_poses,
                camera_from_phantom: Some(cp),
            });
        }
        plans.insert(0, plan);
        Ok(plans)
    }

    /// The frame count of a plan.
    pub fn frame_count(plan: &PartPlan) -> usize {
        plan.board_poses.len().max(plan.probe_poses.len())
    }

    /// The part's truth without frames.
    pub fn part_truth(&self, plan: &PartPlan, seed: u64) -> PartTruth {
        let a = &self.apparatus;
        let probe = plan.job.kind != Kind::Board;
        PartTruth {
            conventions: CONVENTIONS.into(),
            rig: plan.rig.name.clone(),
            kind: plan.job.kind.name().into(),
            seed,
            left_camera: camera_truth(&plan.cams.left),
            right_camera: camera_truth(&plan.cams.right),
            right_from_left: rows(&plan.cams.right_from_left),
            focus_mm: plan.rig.focus_mm,
            board_corners: (!probe).then(|| a.board.squares.map(|s| s - 1)),
            board_square_mm: (!probe).then_some(a.board.square_mm),
            camera_from_phantom: plan.camera_from_phantom.as_ref().map(rows),
            probe_from_image: probe.then(|| rows(&self.probe_from_image)),
            us_spacing_mm_per_px: probe.then_some(a.ultrasound.spacing_mm),
            us_sequence: probe.then(|| "us.mha".into()),
            frames: vec![],
        }
    }

    /// Renders frame `index` of a plan.
    pub fn render_frame(
        &self,
        plan: &PartPlan,
        rays: &RigRays,
        index: usize,
    ) -> Result<RenderedFrame> {
        let a = &self.apparatus;
        let exposure = self.exposure(&plan.rig);
        let frame_seed = |what: &str| seed_for(plan.seed, &format!("{what}_{index:02}"));
        let rl = plan.cams.right_from_left;
        let mut truth = FrameTruth {
            index,
            left_image: format!("left_{index:02}.png"),
            right_image: format!("right_{index:02}.png"),
            camera_from_board: None,
            camera_from_probe: None,
            phantom_from_probe: None,
            camera_from_image: None,
            left_points: vec![],
            right_points: vec![],
            echoes: vec![],
            pinhead: None,
        };
        let project = |cam: &lusar_camera::CameraModel, p: &Point3<f64>| -> Option<[f64; 2]> {
            let r2 = (p.x * p.x + p.y * p.y) / (p.z * p.z);
            if !(p.z > 0.0 && r2 < cam.radial_limit_sq()) {
                return None;
            }
            cam.project(p).ok().map(|q| [q.x, q.y])
        };
        // The left and right images of a frame, each camera with its own scene and noise seed.
        let render_pair = |scenes: &[CameraScene; 2]| -> Result<(GreyFrame, GreyFrame)> {
            Ok((
                render(
                    &scenes[0],
                    &plan.cams.left,
                    &rays.left,
                    &exposure,
                    frame_seed("left"),
                )?,
                render(
                    &scenes[1],
                    &plan.cams.right,
                    &rays.right,
                    &exposure,
                    frame_seed("right"),
                )?,
            ))
        };
        let in_image = |cam: &lusar_camera::CameraModel, q: &[f64; 2]| {
            q[0] >= 0.0
                && q[1] >= 0.0
                && q[0] <= f64::from(cam.width()) - 1.0
                && q[1] <= f64::from(cam.height()) - 1.0
        };
        if plan.job.kind == Kind::Board {
            let pose = plan
                .board_poses
                .get(index)
                .ok_or_else(|| invalid("frame", format!("no board view {index}")))?;
            let scenes = [
                board_scene(&a.board, pose),
                board_scene(&a.board, &(rl * pose)),
            ];
            let (left, right) = render_pair(&scenes)?;
            let corners = board_corners(&a.board);
            for (side, cam, from) in [
                (0, &plan.cams.left, *pose),
                (1, &plan.cams.right, rl * pose),
            ] {
                let pts: Vec<PointTruth> = corners
                    .iter()
                    .enumerate()
                    .filter_map(|(id, c)| {
                        let q = project(cam, &(from * c))?;
                        Some(PointTruth {
                            id: id as u32,
                            face: None,
                            inner: None,
                            xy: q,
                            visible: in_image(cam, &q),
                        })
                    })
                    .collect();
                if side == 0 {
                    truth.left_points = pts;
                } else {
                    truth.right_points = pts;
                }
            }
            truth.camera_from_board = Some(rows(pose));
            return Ok(RenderedFrame {
                left,
                right,
                us: None,
                truth,
            });
        }
        let pose = plan
            .probe_poses
            .get(index)
            .ok_or_else(|| invalid("frame", format!("no probe pose {index}")))?;
        let camera_from_phantom = plan.camera_from_phantom.ok_or_else(|| SimError::Sampling {
            what: "plan".into(),
            message: "a probe part without camera_from_phantom".into(),
        })?;
        let m = &self.models;
        let scene_for = |camera_from_probe: &Isometry3<f64>,
                         camera_from_phantom: &Isometry3<f64>|
         -> CameraScene {
            probe_scene(
                &a.probe,
                &m.marker,
                Some((&m.fiducials, camera_from_phantom)),
                &a.imaging,
                camera_from_probe,
            )
        };
        let cp = pose.camera_from_probe;
        let scenes = [
            scene_for(&cp, &camera_from_phantom),
            scene_for(&(rl * cp), &(rl * camera_from_phantom)),
        ];
        let (left, right) = render_pair(&scenes)?;
        for (side, cam, from) in [
            (0usize, &plan.cams.left, cp),
            (1, &plan.cams.right, rl * cp),
        ] {
            let eye = from.inverse() * Point3::origin();
            let pts: Vec<PointTruth> = m
                .marker
                .points()
                .iter()
                .filter_map(|p| {
                    let pc = from * p.position;
                    let q = project(cam, &pc)?;
                    let facing = p.normal.dot(&(eye - p.position)) > 0.0;
                    Some(PointTruth {
                        id: p.id,
                        face: Some(m.marker.faces[p.face].name.clone()),
                        inner: Some(p.inner),
                        xy: q,
                        visible: facing && in_image(cam, &q) && unoccluded(&scenes[side], &pc),
                    })
                })
                .collect();
            if side == 0 {
                truth.left_points = pts;
            } else {
                truth.right_points = pts;
            }
        }
        let us = &a.ultrasound;
        let image_from_phantom =
            self.probe_from_image.inverse() * pose.phantom_from_probe.inverse();
        let [w, h] = us.image_size();
        let inside_us = |px: &[f64; 2]| {
            px[0] >= -0.5 && px[1] >= -0.5 && px[0] <= w as f64 - 0.5 && px[1] <= h as f64 - 0.5
        };
        truth.echoes = wire_crossings(&self.phantom, &image_from_phantom, us)
            .into_iter()
            .map(|c| EchoTruth {
                pattern: c.pattern,
                wire: c.wire,
                image_mm: c.image_mm,
                px: c.px,
                phantom_mm: c.phantom_mm,
                in_image: inside_us(&c.px),
            })
            .collect();
        let pin = pinhead_centre(&a.phantom);
        let radius = a.phantom.pinhead_diameter_mm / 2.0;
        let pi = image_from_phantom * pin;
        let pc = camera_from_phantom * pin;
        let (sx, sy) = (us.spacing_mm[0], us.spacing_mm[1]);
        truth.pinhead = Some(PinheadTruth {
            radius_mm: radius,
            phantom_mm: [pin.x, pin.y, pin.z],
            camera_mm: [pc.x, pc.y, pc.z],
            image_mm: [pi.x, pi.y, pi.z],
            px: [pi.x / sx, pi.y / sy],
            top_px: [
                pi.x / sx,
                (pi.y - (radius * radius - pi.z * pi.z).max(0.0).sqrt()) / sy,
            ],
        });
        let us_frame = render_us(
            us,
            &UsScene {
                phantom: &self.phantom,
                image_from_phantom,
                pinhead: Some((pin, radius)),
            },
            frame_seed("us"),
        )?;
        truth.camera_from_probe = Some(rows(&cp));
        truth.phantom_from_probe = Some(rows(&pose.phantom_from_probe));
        truth.camera_from_image = Some(rows(&(cp * self.probe_from_image)));
        Ok(RenderedFrame {
            left,
            right,
            us: Some(us_frame),
            truth,
        })
    }
}
