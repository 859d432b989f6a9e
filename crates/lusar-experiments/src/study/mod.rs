//! The paper's study end to end on the virtual lab, from rendered pixels to the tables (issue 13).
//!
//! # Protocol
//! 1. **Rig calibrations**: each rig (narrow at 100 mm, wide, narrow at 160 mm) calibrated from its ~20 rendered
//!    board views ([`rig_calibration`]).
//! 2. **Calibration poses**: the 30 poses recorded by the narrow and the wide rig at once, with the ultrasound
//!    ([`capture`]); each rig registers the phantom from the first frame ([`phantom`]) and tracks every frame
//!    ([`track`]) with its own calibration; the N-wire echoes are segmented once ([`us`]).
//! 3. **Groups**: independent random k-subsets of the 30 ([`crate::groups`]); each group's `probe_from_image` is
//!    calibrated with narrow-rig and with wide-rig tracking.
//! 4. **Reconstruction**: 22 poses over the pinhead, recorded by the narrow rig (and the wide one, for the
//!    discussion's figures); the pinhead is segmented ([`pinhead`]) and mapped through each group's calibration and
//!    each frame's tracked pose; the reference is triangulated by the tracking rig.
//! 5. **Table 3**: 16 poses with the narrow rig refocused to 160 mm, tracked with its stale 100 mm and its 160 mm
//!    calibration, through Table 1's 15-pose calibrations; the reference triangulated with the 160 mm calibration.
//!
//! Every figure is computed for each [`variant::Variant`]; the paper's method and lusar's best are the tables'
//! two columns of ours, the others attribute the gain.
//!
//! # Figures (per group, [`GroupFigures`])
//! Accuracy `|x̄ − x*|` against the reference and against the truth, precision `(1/n) Σ |x_i − x̄|`, the mean
//! and RMS per-frame distance from the truth and the mean error per camera axis (x, y, depth), as
//! `lusar_ultrasound::point_target::point_statistics` defines them. A cell is the mean ± SD over its groups.

pub mod bound;
pub mod budget;
pub mod built;
pub mod capture;
pub mod config;
pub mod focus_auto;
pub mod phantom;
pub mod pinhead;
pub mod plots;
pub mod report;
pub mod rig_calibration;
pub mod track;
pub mod trials;
pub mod us;
pub mod variant;

use std::time::Instant;

use lusar_camera::StereoRig;
use lusar_geometry::transform::difference;
use lusar_sim::lab::seed_for;
use lusar_sim::nwire_phantom::pinhead_centre;
use lusar_sim::{Job, Kind};
use lusar_tracking::phantom_registration::PhantomPose;
use lusar_tracking::{PoseEstimate, PoseMethod};
use lusar_ultrasound::calibration::RigPrior;
use lusar_ultrasound::nwire::NWireGeometry;
use lusar_ultrasound::point_target::CalibrationWithCovariance;
use lusar_ultrasound::point_target::point_statistics;
use nalgebra::{Isometry3, Point3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::error::{ExperimentError, Result};
use crate::groups::GroupPlan;
use capture::{RigView, record};
use config::StudyConfig;
use track::{FramePoses, track_frames};
use us::{WireEchoes, calibrate_group, segment_wires};
use variant::{FiducialMethod, VARIANTS, Variant};

/// The detected fiducials' σ (px per axis) in the bundle adjustment: a blob centroid is good to ~0.05 px on clean
/// discs (`lusar_tracking::phantom_registration`'s note). The registration's own covariance uses a cautious 0.3 px
/// that covers hand-picked centres too; weighted by that, the adjustment let the echoes' small biases move the
/// phantom (wide / wide 0.31 mm against 0.22 mm with 0.05 px, seeds 1-4).
const DETECTED_FIDUCIAL_SIGMA_PX: f64 = 0.05;

/// The table number of Table 3's rows with the focus setting chosen automatically per frame (issue 15): not one
/// of the paper's tables (1, 2, 3; 0 is the discussion).
pub const TABLE_3_AUTOMATIC: u8 = 4;

/// The stages, in order, for progress reports.
pub const STAGES: [&str; 8] = [
    "calibrating the rigs",
    "recording the calibration poses",
    "registering the phantom",
    "tracking the calibration poses",
    "segmenting the ultrasound",
    "recording the reconstruction poses",
    "recording the refocused poses",
    "calibrating and reconstructing",
];

/// How a rig's calibration came out against the lab's truth.
#[derive(Clone, Debug, Serialize)]
pub struct RigSummary {
    /// The rig.
    pub rig: String,
    /// Board views rendered and used.
    pub views: [usize; 2],
    /// The calibration's RMS reprojection error (px).
    pub rms_px: f64,
    /// Baseline `|T|` calibrated and true (mm).
    pub baseline_mm: [f64; 2],
    /// Left camera's fx calibrated and true (px).
    pub left_fx_px: [f64; 2],
}

/// A phantom registration against the truth.
#[derive(Clone, Debug, Serialize)]
pub struct PhantomSummary {
    /// The rig.
    pub rig: String,
    /// How the fiducials were located.
    pub fiducials: FiducialMethod,
    /// The FRE (mm).
    pub fre_mm: f64,
    /// Error of `camera_from_phantom`: translation (mm) and rotation (degrees).
    pub error: [f64; 2],
}

/// A part's tracking against the truth.
#[derive(Clone, Debug, Serialize)]
pub struct TrackingSummary {
    /// The part ("calibration", "reconstruction", "refocused").
    pub part: String,
    /// The rig whose images were tracked.
    pub rig: String,
    /// The calibration used.
    pub calibration: String,
    /// The method.
    pub method: String,
    /// Frames tracked and recorded.
    pub tracked: [usize; 2],
    /// RMS position error of the probe's origin (mm) over the tracked frames.
    pub rms_position_mm: f64,
}

/// One group's figures (see the module doc).
#[derive(Clone, Debug, Serialize)]
pub struct GroupFigures {
    /// The group's size.
    pub size: usize,
    /// Its index among the groups of its size.
    pub index: usize,
    /// Calibration frames used (tracked, segmented).
    pub calibration_frames: usize,
    /// Error of the group's `probe_from_image`: translation (mm) and rotation (degrees).
    pub calibration_error: [f64; 2],
    /// Pinhead estimates.
    pub estimates: usize,
    /// Accuracy against the reference (mm).
    pub accuracy_reference_mm: f64,
    /// Accuracy against the truth (mm).
    pub accuracy_truth_mm: f64,
    /// Precision (mm).
    pub precision_mm: f64,
    /// Mean per-frame distance from the truth (mm).
    pub mean_distance_truth_mm: f64,
    /// RMS distance from the truth (mm).
    pub rms_truth_mm: f64,
    /// Mean error per camera axis against the truth (mm).
    pub mean_error_truth_mm: [f64; 3],
    /// The reference's distance from the truth (mm).
    pub reference_error_mm: f64,
    /// The RMS error of the mean estimate that the stages' own covariances predict (mm, `sqrt(trace Σ̄)`, see
    /// `pinhead::predicted_mean_covariance`): to set beside the actual error over trials.
    pub predicted_rms_mm: Option<f64>,
    /// lusar's estimators with stereo-reprojection tracking: the RMS error of the mean estimate (mm,
    /// `sqrt(trace Σ)`) that the first-order bound with the rig, the phantom and the marker poses predicts
    /// (`bound::mean_covariance`).
    pub bound_rms_mm: Option<f64>,
    /// The first group of each size only (to keep files small): each estimate's error against the truth, camera
    /// x, y, depth (mm), in frame order.
    pub frame_errors_truth_mm: Option<Vec<[f64; 3]>>,
}

/// Which rigs a cell uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RigRole {
    /// The narrow rig (the laparoscope).
    Narrow,
    /// The wide rig.
    Wide,
}

/// One cell: a table, rigs, group size and variant, with its groups' figures.
#[derive(Clone, Debug, Serialize)]
pub struct CellResult {
    /// 1 (Tables 1 and 2), 3, or 0 (the discussion's figures).
    pub table: u8,
    /// The rig whose tracking calibrated the ultrasound.
    pub calibration_rig: RigRole,
    /// The rig that tracked the probe during reconstruction.
    pub tracking_rig: RigRole,
    /// Table 3: the focus (mm) of the camera calibration used for tracking.
    pub camera_focus_mm: Option<u32>,
    /// The group size.
    pub size: usize,
    /// The variant's name.
    pub variant: &'static str,
    /// The groups.
    pub groups: Vec<GroupFigures>,
}

/// A group whose ultrasound calibration failed, and why.
#[derive(Clone, Debug, Serialize)]
pub struct GroupFailure {
    /// The variant.
    pub variant: &'static str,
    /// The rig whose tracking calibrated.
    pub calibration_rig: RigRole,
    /// The group's size.
    pub size: usize,
    /// Its index.
    pub index: usize,
    /// Why.
    pub reason: String,
}

/// Everything one run of the study gives.
#[derive(Clone, Debug, Serialize)]
pub struct StudyResult {
    /// The seed.
    pub seed: u64,
    /// This trial's draws of the apparatus as built (print scales, face placements, wire holes, focus setting,
    /// channel drift; see [`built`]).
    pub built: built::BuiltDraws,
    /// Table 3's automatic focus-setting selection (see [`focus_auto`]).
    pub focus_selection: focus_auto::FocusSelectionSummary,
    /// The variants computed.
    pub variants: Vec<Variant>,
    /// The rig calibrations.
    pub rigs: Vec<RigSummary>,
    /// The phantom registrations.
    pub phantom: Vec<PhantomSummary>,
    /// The tracking of every part.
    pub tracking: Vec<TrackingSummary>,
    /// The cells.
    pub cells: Vec<CellResult>,
    /// The groups whose ultrasound calibration failed (left out of their cells).
    pub failures: Vec<GroupFailure>,
    /// Seconds per stage ([`STAGES`]).
    pub stage_seconds: Vec<(String, f64)>,
}

impl StudyResult {
    /// The cell of a table, rigs, size, focus and variant.
    pub fn cell(
        &self,
        table: u8,
        rigs: (RigRole, RigRole),
        size: usize,
        focus: Option<u32>,
        variant: &str,
    ) -> Option<&CellResult> {
        self.cells.iter().find(|c| {
            c.table == table
                && (c.calibration_rig, c.tracking_rig) == rigs
                && c.size == size
                && c.camera_focus_mm == focus
                && c.variant == variant
        })
    }
}

/// A rig's view of a part, tracked: the poses of every frame.
#[derive(Clone)]
struct Tracked {
    poses: Vec<FramePoses>,
}

impl Tracked {
    fn camera_from_probe(&self, v: &Variant) -> Vec<Option<Isometry3<f64>>> {
        self.poses
            .iter()
            .map(|p| p.pose(v.tracking).map(|e| e.camera_from_probe))
            .collect()
    }

    /// The tracking of `view`'s frames against their truth.
    fn summary(&self, view: &RigView, part: &str, calibration: &str) -> Vec<TrackingSummary> {
        track::METHODS
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let mut sq = Vec::new();
                for (p, t) in self.poses.iter().zip(&view.truth) {
                    if let (Some(e), Some(rows)) = (&p.by_method[k], &t.camera_from_probe)
                        && let Ok(truth) = lusar_sim::truth::iso(rows)
                    {
                        sq.push(
                            (e.camera_from_probe.translation.vector - truth.translation.vector)
                                .norm_squared(),
                        );
                    }
                }
                let n = sq.len();
                TrackingSummary {
                    part: part.into(),
                    rig: view.plan.rig.name.clone(),
                    calibration: calibration.into(),
                    method: m.name().into(),
                    tracked: [n, self.poses.len()],
                    rms_position_mm: if n == 0 {
                        f64::NAN
                    } else {
                        (sq.iter().sum::<f64>() / n as f64).sqrt()
                    },
                }
            })
            .collect()
    }
}

fn true_rig(view: &RigView) -> Result<StereoRig> {
    Ok(view.plan.cams.stereo_rig()?)
}

fn true_camera_from_phantom(view: &RigView) -> Result<Isometry3<f64>> {
    view.plan
        .camera_from_phantom
        .ok_or_else(|| ExperimentError::failed("plan", "a probe part without camera_from_phantom"))
}

fn rng(seed: u64, what: &str) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed_for(seed, what))
}

fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> [f64; 2] {
    let (r, t) = difference(a, b);
    [t, r.to_degrees()]
}

/// A rig's calibration-part data, for the ultrasound calibrations.
struct CalibrationSide {
    tracked: Tracked,
    phantom: [PhantomPose; 2],
    rig: RigPrior,
}

impl CalibrationSide {
    fn registration(&self, v: &Variant) -> &PhantomPose {
        match v.fiducials {
            FiducialMethod::Clicked => &self.phantom[0],
            FiducialMethod::Detected => &self.phantom[1],
        }
    }

    fn probe_from_phantom(&self, v: &Variant) -> Vec<Option<Isometry3<f64>>> {
        let camera_from_phantom = self.registration(v).camera_from_phantom;
        self.tracked
            .camera_from_probe(v)
            .into_iter()
            .map(|p| p.map(|p| p.inverse() * camera_from_phantom))
            .collect()
    }
}

/// A reconstruction part as one rig tracked it with one calibration, and its reference.
#[derive(Clone)]
struct ReconstructionSide {
    tracked: Tracked,
    /// The calibration that tracked it, and its covariance.
    rig: StereoRig,
    rig_covariance: nalgebra::DMatrix<f64>,
    reference: Point3<f64>,
    truth: Point3<f64>,
    targets: Vec<Option<pinhead::PinheadEcho>>,
}

/// Runs the study (see the module doc); `progress(stage, done, total)` is called as stages finish.
pub fn run_study(
    config: &StudyConfig,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
) -> Result<StudyResult> {
    config.validate()?;
    let seed = config.seed;
    let p = &config.protocol;
    let apparatus = config.errors.apply(&config.apparatus);
    // The world (what the lab renders) is the apparatus as built; the pipeline knows the drawings
    // (see `built`).
    let labs = built::build(&apparatus, &config.errors, p, &|what| rng(seed, what))?;
    let (boards_lab, lab, known) = (&labs.boards, &labs.world, &labs.known);
    let nominal_square_mm = labs.nominal_square_mm;
    let click_px = config.errors.click_px;
    // The lab's elevation offsets are uniform in ±e: SD e/√3.
    let elevation_sd_mm = config.errors.pinhead_elevation_mm / 3f64.sqrt();
    let reference_click_px = config.errors.reference_click_px;
    let mut times = Vec::new();
    let mut clock = Instant::now();
    let done = |k: usize, times: &mut Vec<(String, f64)>, clock: &mut Instant| {
        times.push((STAGES[k].to_string(), clock.elapsed().as_secs_f64()));
        *clock = Instant::now();
        progress(STAGES[k], k + 1, STAGES.len());
    };

    // 1. The rigs.
    let rig_names = [&p.narrow_rig, &p.wide_rig, &p.refocused_rig];
    let mut rig_cals = Vec::new();
    for name in rig_names {
        rig_cals.push(rig_calibration::calibrate_rig(
            boards_lab,
            name,
            seed,
            nominal_square_mm,
        )?);
    }
    let mut rigs = Vec::new();
    let mut est = Vec::new();
    for rc in &rig_cals {
        let spec = lab
            .apparatus
            .rig(&rc.rig)
            .ok_or_else(|| ExperimentError::failed("rigs", format!("no rig {}", rc.rig)))?;
        let c = &rc.calibration;
        rigs.push(RigSummary {
            rig: rc.rig.clone(),
            views: [rc.views_given, rc.views_used],
            rms_px: c.rms_px,
            baseline_mm: [
                c.right_from_left.translation.vector.norm(),
                spec.right_from_left().translation.vector.norm(),
            ],
            left_fx_px: [c.left.fx(), spec.left.fx],
        });
        est.push(
            c.rig()
                .map_err(|e| ExperimentError::stage("calibrated rig", e))?,
        );
    }
    let [narrow_rig, wide_rig, refocused_rig] = [est[0].clone(), est[1].clone(), est[2].clone()];
    done(0, &mut times, &mut clock);

    // 2. The calibration poses, seen by both rigs.
    let cal = record(
        lab,
        &Job {
            rig: p.narrow_rig.clone(),
            kind: Kind::Calibration,
        },
        &[&p.wide_rig],
        seed,
        None,
    )?;
    done(1, &mut times, &mut clock);

    // 3. The phantom, per rig: clicked and detected.
    let fiducials = &known.models.fiducials;
    let mut phantom_summary = Vec::new();
    let mut registrations = Vec::new();
    for (view, rig) in cal.views.iter().zip([&narrow_rig, &wide_rig]) {
        let truth = true_camera_from_phantom(view)?;
        let first = view.images.first().ok_or_else(|| {
            ExperimentError::failed("phantom", "the calibration part has no frame")
        })?;
        let clicked = phantom::register_clicked(
            &true_rig(view)?,
            &truth,
            rig,
            fiducials,
            click_px,
            &mut rng(seed, &format!("clicks/fiducials/{}", view.plan.rig.name)),
        )?;
        let detected = phantom::register_detected(rig, fiducials, first)?;
        for (m, r) in [
            (FiducialMethod::Clicked, &clicked),
            (FiducialMethod::Detected, &detected),
        ] {
            phantom_summary.push(PhantomSummary {
                rig: view.plan.rig.name.clone(),
                fiducials: m,
                fre_mm: r.fre_mm,
                error: pose_error(&r.camera_from_phantom, &truth),
            });
        }
        registrations.push([clicked, detected]);
    }
    done(2, &mut times, &mut clock);

    // 4. Tracking of the calibration poses.
    let mut tracking = Vec::new();
    let mut sides = Vec::new();
    for (((view, rig), phantom), rc) in cal
        .views
        .iter()
        .zip([&narrow_rig, &wide_rig])
        .zip(registrations)
        .zip(&rig_cals)
    {
        let poses = track_frames(
            rig,
            &known.models.marker,
            &view.images,
            "tracking the calibration poses",
        )?;
        let tracked = Tracked { poses };
        tracking.extend(tracked.summary(view, "calibration", &view.plan.rig.name));
        sides.push(CalibrationSide {
            tracked,
            phantom,
            rig: RigPrior::from_calibration(&rc.calibration),
        });
    }
    done(3, &mut times, &mut clock);

    // 5. The N-wire echoes.
    let echoes: Vec<Option<WireEchoes>> = segment_wires(known, &cal.us)?;
    let geometry = NWireGeometry::new(&known.phantom)
        .map_err(|e| ExperimentError::stage("phantom geometry", e))?;
    done(4, &mut times, &mut clock);

    // 6. The reconstruction poses, by the narrow rig (and the wide one for the discussion).
    let pin = pinhead_centre(&lab.apparatus.phantom);
    let rec = record(
        lab,
        &Job {
            rig: p.narrow_rig.clone(),
            kind: Kind::Reconstruction,
        },
        &[&p.wide_rig],
        seed,
        None,
    )?;
    let rec_targets = pinhead::segment_pinheads(known, &rec.us)?;
    let mut rec_sides = Vec::new();
    for ((view, rig), rc) in rec
        .views
        .iter()
        .zip([&narrow_rig, &wide_rig])
        .zip(&rig_cals)
    {
        let truth = true_camera_from_phantom(view)? * pin;
        let reference = pinhead::reference(
            &true_rig(view)?,
            &truth,
            rig,
            reference_click_px,
            &mut rng(seed, &format!("clicks/pinhead/{}", view.plan.rig.name)),
        )?;
        let poses = track_frames(
            rig,
            &known.models.marker,
            &view.images,
            "tracking the reconstruction poses",
        )?;
        let tracked = Tracked { poses };
        tracking.extend(tracked.summary(view, "reconstruction", &view.plan.rig.name));
        rec_sides.push(ReconstructionSide {
            tracked,
            rig: rig.clone(),
            rig_covariance: rc.calibration.covariance.clone(),
            reference,
            truth,
            targets: rec_targets.clone(),
        });
    }
    done(5, &mut times, &mut clock);

    // 7. The refocused poses: tracked with the stale (100 mm) and the right (160 mm) calibration.
    let foc = record(
        lab,
        &Job {
            rig: p.refocused_rig.clone(),
            kind: Kind::Reconstruction,
        },
        &[],
        seed,
        Some(p.refocused_poses),
    )?;
    let foc_targets = pinhead::segment_pinheads(known, &foc.us)?;
    let foc_view = foc
        .views
        .first()
        .ok_or_else(|| ExperimentError::failed("refocused poses", "no view"))?;
    let foc_truth = true_camera_from_phantom(foc_view)? * pin;
    let foc_reference = pinhead::reference(
        &true_rig(foc_view)?,
        &foc_truth,
        &refocused_rig,
        reference_click_px,
        &mut rng(seed, "clicks/pinhead/refocused"),
    )?;
    let mut foc_sides = Vec::new();
    for (rig, name, rc) in [
        (&narrow_rig, &p.narrow_rig, &rig_cals[0]),
        (&refocused_rig, &p.refocused_rig, &rig_cals[2]),
    ] {
        let poses = track_frames(
            rig,
            &known.models.marker,
            &foc_view.images,
            "tracking the refocused poses",
        )?;
        let tracked = Tracked { poses };
        tracking.extend(tracked.summary(foc_view, "refocused", name));
        foc_sides.push(ReconstructionSide {
            tracked,
            rig: rig.clone(),
            rig_covariance: rc.calibration.covariance.clone(),
            reference: foc_reference,
            truth: foc_truth,
            targets: foc_targets.clone(),
        });
    }
    // Table 3 with the setting chosen per frame from the marker (see `focus_auto`): each frame's pose is the chosen
    // calibration's tracking of it.
    let (chosen, focus_selection) = focus_auto::select(
        (&p.narrow_rig, 100.0, &rig_cals[0].calibration),
        (&p.refocused_rig, 160.0, &rig_cals[2].calibration),
        &known.models.marker,
        &foc_sides[0].tracked.poses,
        if config.errors.interlaced_rigs.contains(&p.refocused_rig) {
            config.errors.field_jitter_px
        } else {
            0.0
        },
    )?;
    let auto_poses = chosen
        .iter()
        .enumerate()
        .map(|(i, c)| match c {
            Some(right) => foc_sides[usize::from(*right)].tracked.poses[i].clone(),
            None => FramePoses {
                by_method: [None, None],
                observations: foc_sides[0].tracked.poses[i].observations.clone(),
            },
        })
        .collect();
    // The rig and covariance of the side serve the bound only: the refocused setting's, which the selection picks.
    let auto_side = ReconstructionSide {
        tracked: Tracked { poses: auto_poses },
        ..foc_sides[1].clone()
    };
    done(6, &mut times, &mut clock);

    // 8. Per variant: the groups' calibrations and every cell.
    let n_cal = cal.us.len();
    let groups = GroupPlan::draw(n_cal, &p.groups, seed_for(seed, "groups"))?;
    let true_probe_from_image = lab.probe_from_image;
    let mut cells = Vec::new();
    let mut failures = Vec::new();
    for v in &VARIANTS {
        for (side, cal_role) in sides.iter().zip([RigRole::Narrow, RigRole::Wide]) {
            let probe_from_phantom = side.probe_from_phantom(v);
            let registration = side.registration(v);
            let bundle = us::BundleContext::new(
                &side.rig,
                &known.models.marker,
                fiducials,
                registration,
                match v.fiducials {
                    FiducialMethod::Clicked => registration.sigma_px,
                    FiducialMethod::Detected => DETECTED_FIDUCIAL_SIGMA_PX,
                },
                &side.tracked.poses,
                v.tracking,
            );
            let mut calibrations: Vec<(usize, usize, usize, us::GroupResult)> = Vec::new();
            for g in &groups.groups {
                let used = g
                    .poses
                    .iter()
                    .filter(|&&i| echoes[i].is_some() && probe_from_phantom[i].is_some())
                    .count();
                match calibrate_group(
                    known,
                    &geometry,
                    &echoes,
                    &probe_from_phantom,
                    &g.poses,
                    v.us,
                    Some(&bundle),
                )? {
                    Ok(c) => calibrations.push((g.size, g.index, used, c)),
                    Err(reason) => failures.push(GroupFailure {
                        variant: v.name,
                        calibration_rig: cal_role,
                        size: g.size,
                        index: g.index,
                        reason,
                    }),
                }
            }
            // `same_rig`: the reconstruction is tracked by the rig that calibrated; then a bundle adjustment's rig
            // tracks it (see `us::GroupResult`).
            let figures = |rs: &ReconstructionSide,
                           size: usize,
                           same_rig: bool|
             -> Result<Vec<GroupFigures>> {
                let tracked_poses: Vec<Option<PoseEstimate>> = rs
                    .tracked
                    .poses
                    .iter()
                    .map(|p| p.pose(v.tracking).cloned())
                    .collect();
                // The poses' sensitivity to the rig that tracked them, shared by every group of the cell.
                let tracked_sensitivities = if v.tracking == PoseMethod::StereoReprojection {
                    let refs: Vec<Option<&PoseEstimate>> =
                        tracked_poses.iter().map(|p| p.as_ref()).collect();
                    bound::rig_sensitivities(
                        &rs.rig,
                        &known.models.marker,
                        &rs.tracked.poses,
                        &refs,
                    )
                } else {
                    Vec::new()
                };
                let mut out = Vec::new();
                for (gs, gi, used, group) in calibrations.iter().filter(|c| c.0 == size) {
                    let refined = &group.refined;
                    let c = &refined.calibration;
                    let retracked = match (&group.rig, same_rig) {
                        (Some(rig), true) => Some(track::retrack(
                            rig,
                            &known.models.marker,
                            &rs.tracked.poses,
                            v.tracking,
                        )?),
                        _ => None,
                    };
                    let pose_list = retracked.as_ref().unwrap_or(&tracked_poses);
                    let estimates: Vec<Option<&PoseEstimate>> =
                        pose_list.iter().map(|p| p.as_ref()).collect();
                    let poses: Vec<Option<Isometry3<f64>>> = pose_list
                        .iter()
                        .map(|p| p.as_ref().map(|e| e.camera_from_probe))
                        .collect();
                    let pts = pinhead::estimates(&rs.targets, &poses, c, v.sphere_offset);
                    let with_cov = CalibrationWithCovariance::from_refined(refined)
                        .map_err(|e| ExperimentError::stage("calibration covariance", e))?;
                    let predicted = pinhead::predicted_mean_covariance(
                        &rs.targets,
                        &estimates,
                        &with_cov,
                        v.sphere_offset,
                        elevation_sd_mm,
                    )?;
                    let bound = if v.tracking == PoseMethod::StereoReprojection {
                        let (joint, shared) = match (&group.rig, &group.joint_covariance, same_rig)
                        {
                            (Some(r), Some(j), true) => (
                                Some(bound::rig_sensitivities(
                                    r,
                                    &known.models.marker,
                                    &rs.tracked.poses,
                                    &estimates,
                                )),
                                bound::Shared::Joint(j),
                            ),
                            _ => (
                                None,
                                bound::Shared::Independent(&refined.covariance, &rs.rig_covariance),
                            ),
                        };
                        bound::mean_covariance(
                            &rs.targets,
                            &estimates,
                            joint.as_deref().unwrap_or(&tracked_sensitivities),
                            c,
                            &shared,
                            v.sphere_offset,
                            elevation_sd_mm,
                        )
                    } else {
                        None
                    };
                    if pts.is_empty() {
                        continue;
                    }
                    let r = point_statistics(&pts, &rs.reference)
                        .map_err(|e| ExperimentError::stage("statistics", e))?;
                    let t = point_statistics(&pts, &rs.truth)
                        .map_err(|e| ExperimentError::stage("statistics", e))?;
                    out.push(GroupFigures {
                        size: *gs,
                        index: *gi,
                        calibration_frames: *used,
                        calibration_error: pose_error(&c.probe_from_image, &true_probe_from_image),
                        estimates: pts.len(),
                        accuracy_reference_mm: r.accuracy_mm,
                        accuracy_truth_mm: t.accuracy_mm,
                        precision_mm: t.precision_mm,
                        mean_distance_truth_mm: t.mean_distance_mm,
                        rms_truth_mm: t.rms_distance_mm,
                        mean_error_truth_mm: [
                            t.mean_error_mm.x,
                            t.mean_error_mm.y,
                            t.mean_error_mm.z,
                        ],
                        reference_error_mm: (rs.reference - rs.truth).norm(),
                        predicted_rms_mm: predicted.map(|c| c.trace().max(0.0).sqrt()),
                        bound_rms_mm: bound.map(|c| c.trace().max(0.0).sqrt()),
                        frame_errors_truth_mm: (*gi == 0).then(|| {
                            pts.iter()
                                .map(|q| {
                                    let e = q - rs.truth;
                                    [e.x, e.y, e.z]
                                })
                                .collect()
                        }),
                    });
                }
                Ok(out)
            };
            let sizes: Vec<usize> = p.groups.iter().map(|g| g.0).collect();
            for &size in &sizes {
                // Tables 1 and 2: narrow tracking; the discussion: wide tracking.
                for (table, track_role, rs) in [
                    (1u8, RigRole::Narrow, &rec_sides[0]),
                    (0, RigRole::Wide, &rec_sides[1]),
                ] {
                    let same_rig = track_role == cal_role;
                    cells.push(CellResult {
                        table,
                        calibration_rig: cal_role,
                        tracking_rig: track_role,
                        camera_focus_mm: None,
                        size,
                        variant: v.name,
                        groups: figures(rs, size, same_rig)?,
                    });
                }
            }
            cells.push(CellResult {
                table: TABLE_3_AUTOMATIC,
                calibration_rig: cal_role,
                tracking_rig: RigRole::Narrow,
                camera_focus_mm: None,
                size: p.table3_group_size,
                variant: v.name,
                groups: figures(&auto_side, p.table3_group_size, false)?,
            });
            for (focus, rs) in [(100u32, &foc_sides[0]), (160, &foc_sides[1])] {
                cells.push(CellResult {
                    table: 3,
                    calibration_rig: cal_role,
                    tracking_rig: RigRole::Narrow,
                    camera_focus_mm: Some(focus),
                    size: p.table3_group_size,
                    variant: v.name,
                    groups: figures(rs, p.table3_group_size, false)?,
                });
            }
        }
    }
    done(7, &mut times, &mut clock);
    Ok(StudyResult {
        seed,
        built: labs.draws,
        focus_selection,
        variants: VARIANTS.to_vec(),
        rigs,
        phantom: phantom_summary,
        tracking,
        cells,
        failures,
        stage_seconds: times,
    })
}
