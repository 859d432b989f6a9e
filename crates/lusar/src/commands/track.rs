//! `lusar track`: the probe's pose per stereo frame; `lusar track phantom`: the phantom's pose from its fiducials.
//!
//! Exit codes: 0 done (every frame has a status in the output), 1 no frame tracked / phantom not registered,
//! 2 bad usage or bad input (unreadable file, images of the wrong size for the rig, inconsistent model).

use std::path::Path;

use lusar_geometry::transform::to_row_major;
use lusar_models::marker_toml::{read_phantom_fiducials, read_probe_marker};
use lusar_tracking::phantom::{
    PhantomConfig, PhantomOutcome, phantom_from_images, phantom_from_picked, read_picked,
};
use lusar_tracking::{
    PoseConfig, PoseMethod, PoseOutcome, Prediction, SigmaSource, Tracker, TrackerConfig, read_rig,
};
use lusar_vision::GreyImage;
use nalgebra::{Isometry3, Matrix6};
use serde::Serialize;

use crate::cli::{OutputArgs, PhantomArgs, PredictionArg, TrackArgs, TrackCommand, TrackMethodArg};
use crate::failure::{BadInput, Failure};
use crate::io::{check_output, write_atomic};

const UNITS: &str = "mm and radians; pixels (0, 0) = centre of the top-left pixel";
const CONVENTIONS: &str = "camera = the rig's left camera; 4x4 matrices row-major; covariance 6x6 row-major over \
                           [rx, ry, rz, tx, ty, tz] (rotation vector, translation) of the pose";

#[derive(Serialize)]
struct FrameOut {
    frame: usize,
    left: String,
    right: String,
    status: &'static str,
    reason: Option<String>,
    camera_from_probe: Option<[[f64; 4]; 4]>,
    covariance: Option<[[f64; 6]; 6]>,
    sigma_px: Option<f64>,
    sigma_source: Option<&'static str>,
    fre_mm: Option<f64>,
    reprojection_rms_px: Option<f64>,
    points_used: usize,
    points_detected: usize,
    roi_hits: usize,
    full_searches: usize,
}

#[derive(Serialize)]
struct TrackOut {
    units: &'static str,
    conventions: &'static str,
    rig: String,
    marker: String,
    method: &'static str,
    frames_tracked: usize,
    frames: Vec<FrameOut>,
}

fn rows6(m: &Matrix6<f64>) -> [[f64; 6]; 6] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

fn load(path: &Path, frame: usize) -> Result<GreyImage, Failure> {
    GreyImage::load(path)
        .map_err(|e| anyhow::anyhow!("frame {frame}: {e}"))
        .bad_input()
}

fn finish(out: &OutputArgs, json: String, summary: String) -> Result<(), Failure> {
    if let Some(o) = &out.output {
        write_atomic(o, json.as_bytes(), out.force).bad_input()?;
    }
    if out.json {
        crate::io::print_line(&json);
    } else {
        crate::io::print_line(&summary);
    }
    Ok(())
}

fn required<'a>(v: &'a Option<std::path::PathBuf>, flag: &str) -> Result<&'a Path, Failure> {
    v.as_deref()
        .ok_or_else(|| Failure::BadInput(anyhow::anyhow!("{flag} is required")))
}

/// Runs `lusar track` (or its `phantom` subcommand).
pub fn run(args: &TrackArgs) -> Result<(), Failure> {
    if let Some(TrackCommand::Phantom(p)) = &args.phantom {
        return run_phantom(p);
    }
    if let Some(o) = &args.out.output {
        check_output(o, args.out.force).bad_input()?;
    }
    if args.left.len() != args.right.len() {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "{} left images but {} right images: they must pair up",
            args.left.len(),
            args.right.len()
        )));
    }
    let rig_path = required(&args.rig, "--rig")?;
    let marker_path = required(&args.marker, "--marker")?;
    let rig = read_rig(rig_path).bad_input()?;
    let marker = read_probe_marker(marker_path).bad_input()?;
    let method = match args.method {
        TrackMethodArg::Paper => PoseMethod::Paper,
        TrackMethodArg::Optimal => PoseMethod::Optimal,
    };
    let config = TrackerConfig {
        pose: PoseConfig {
            method,
            corner_sigma_px: args.sigma,
            sigma: if args.estimate_sigma {
                SigmaSource::Estimated
            } else {
                SigmaSource::Known
            },
            weighted_registration: args.weighted,
            huber_k: args.huber,
            ..PoseConfig::default()
        },
        prediction: match args.prediction {
            PredictionArg::None => Prediction::None,
            PredictionArg::ConstantPosition => Prediction::ConstantPosition,
            PredictionArg::ConstantVelocity => Prediction::ConstantVelocity,
        },
        ..TrackerConfig::default()
    };
    let mut tracker = Tracker::new(rig, marker.clone(), config)
        .map_err(|e| anyhow::anyhow!("{}: {e}", marker_path.display()))
        .bad_input()?;
    let mut frames = Vec::new();
    for (i, (lp, rp)) in args.left.iter().zip(&args.right).enumerate() {
        let (l, r) = (load(lp, i)?, load(rp, i)?);
        let f = tracker
            .track(&l, &r)
            .map_err(|e| anyhow::anyhow!("frame {i} ({} / {}): {e}", lp.display(), rp.display()))
            .bad_input()?;
        let p = f.outcome.pose();
        frames.push(FrameOut {
            frame: i,
            left: lp.display().to_string(),
            right: rp.display().to_string(),
            status: if p.is_some() {
                "tracked"
            } else {
                "not tracked"
            },
            reason: match &f.outcome {
                PoseOutcome::NotTracked(why) => Some(why.to_string()),
                PoseOutcome::Tracked(_) => None,
            },
            camera_from_probe: p.map(|p| to_row_major(&p.camera_from_probe)),
            covariance: p.map(|p| rows6(&p.covariance)),
            sigma_px: p.map(|p| p.sigma_px),
            sigma_source: p.map(|p| match p.sigma_source {
                SigmaSource::Known => "known",
                SigmaSource::Estimated => "estimated",
            }),
            fre_mm: p.and_then(|p| p.fre_mm),
            reprojection_rms_px: p.map(|p| p.reprojection_rms_px),
            points_used: p.map_or(0, |p| p.points_used),
            points_detected: f.observations.points().len(),
            roi_hits: f.search.roi_hits,
            full_searches: f.search.full_searches,
        });
    }
    let tracked = frames
        .iter()
        .filter(|f| f.camera_from_probe.is_some())
        .count();
    let out = TrackOut {
        units: UNITS,
        conventions: CONVENTIONS,
        rig: rig_path.display().to_string(),
        marker: marker_path.display().to_string(),
        method: method.name(),
        frames_tracked: tracked,
        frames,
    };
    let json = serde_json::to_string_pretty(&out).map_err(|e| Failure::Job(e.into()))?;
    let summary = format!(
        "{tracked} of {} frames tracked ({})",
        out.frames.len(),
        method.name()
    );
    finish(&args.out, json, summary)?;
    if tracked == 0 {
        return Err(Failure::Job(anyhow::anyhow!(
            "no frame tracked: {}",
            out.frames
                .first()
                .and_then(|f| f.reason.clone())
                .unwrap_or_default()
        )));
    }
    Ok(())
}

#[derive(Serialize)]
struct FiducialOut {
    name: String,
    left: [f64; 2],
    right: [f64; 2],
    residual_mm: f64,
}

#[derive(Serialize)]
struct PhantomOut {
    units: &'static str,
    conventions: &'static str,
    status: &'static str,
    reason: Option<String>,
    camera_from_phantom: Option<[[f64; 4]; 4]>,
    covariance: Option<[[f64; 6]; 6]>,
    sigma_px: f64,
    fre_mm: Option<f64>,
    fiducials: Vec<FiducialOut>,
}

fn run_phantom(args: &PhantomArgs) -> Result<(), Failure> {
    if let Some(o) = &args.out.output {
        check_output(o, args.out.force).bad_input()?;
    }
    let rig = read_rig(&args.rig).bad_input()?;
    let model = read_phantom_fiducials(&args.fiducials).bad_input()?;
    let config = PhantomConfig {
        sigma_px: args.sigma,
        ..PhantomConfig::default()
    };
    let outcome = match (&args.picked, &args.left, &args.right) {
        (Some(p), _, _) => {
            let picked = read_picked(p).bad_input()?;
            phantom_from_picked(&rig, &model, &picked, &config)
                .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))
                .bad_input()?
        }
        (None, Some(l), Some(r)) => {
            let (li, ri) = (load(l, 0)?, load(r, 0)?);
            phantom_from_images(&rig, &model, &li, &ri, &config).bad_input()?
        }
        _ => {
            return Err(Failure::BadInput(anyhow::anyhow!(
                "give --picked FILE, or --left IMG and --right IMG"
            )));
        }
    };
    let (status, reason, pose) = match &outcome {
        PhantomOutcome::Registered(p) => ("registered", None, Some(p)),
        PhantomOutcome::NotRegistered(why) => ("not registered", Some(why.to_string()), None),
    };
    let out = PhantomOut {
        units: UNITS,
        conventions: CONVENTIONS,
        status,
        reason: reason.clone(),
        camera_from_phantom: pose.map(|p| to_row_major(&p.camera_from_phantom)),
        covariance: pose.map(|p| rows6(&p.covariance)),
        sigma_px: args.sigma,
        fre_mm: pose.map(|p| p.fre_mm),
        fiducials: pose
            .map(|p| {
                p.fiducials
                    .iter()
                    .zip(&p.residuals_mm)
                    .map(|(f, r)| FiducialOut {
                        name: f.name.clone(),
                        left: [f.left.x, f.left.y],
                        right: [f.right.x, f.right.y],
                        residual_mm: *r,
                    })
                    .collect()
            })
            .unwrap_or_default(),
    };
    let json = serde_json::to_string_pretty(&out).map_err(|e| Failure::Job(e.into()))?;
    let summary = match pose {
        Some(p) => {
            let t: Isometry3<f64> = p.camera_from_phantom;
            format!(
                "phantom registered: FRE {:.3} mm over {} fiducials, origin at ({:.2}, {:.2}, {:.2}) mm",
                p.fre_mm,
                p.fiducials.len(),
                t.translation.x,
                t.translation.y,
                t.translation.z
            )
        }
        None => format!(
            "phantom not registered: {}",
            reason.clone().unwrap_or_default()
        ),
    };
    finish(&args.out, json, summary)?;
    if pose.is_none() {
        return Err(Failure::Job(anyhow::anyhow!(
            "phantom not registered: {}",
            reason.unwrap_or_default()
        )));
    }
    Ok(())
}
