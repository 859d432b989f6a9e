//! `lusar track`: the probe's pose per stereo frame; `lusar track phantom`: the phantom's pose from its fiducials.
//!
//! Exit codes: 0 done (every frame has a status in the output), 1 no frame tracked / phantom not registered,
//! 2 bad usage or bad input (unreadable file, images of the wrong size for the rig, inconsistent model).

use std::path::Path;

use lusar_models::marker_toml::{read_phantom_fiducials, read_probe_marker};
use lusar_tracking::phantom_registration::{
    PhantomConfig, phantom_from_images, phantom_from_picked, read_picked,
};
use lusar_tracking::{
    CalibrationLibrary, ChannelOffsetRefiner, FocusConfig, FocusOutcome, FocusRecord,
    FocusSelector, PhantomRegistration, PoseConfig, PoseMethod, PoseOutcome, Prediction,
    RegistrationMethod, SigmaSource, TrackedFrame, TrackedSequence, Tracker, TrackerConfig,
    estimate_pose, read_calibration_library, read_rig, score_settings, write_phantom_registration,
    write_tracked_sequence,
};
use lusar_vision::GreyImage;

use crate::cli::{OutputArgs, PhantomArgs, PredictionArg, TrackArgs, TrackCommand, TrackMethodArg};
use crate::failure::{BadInput, Failure, JobFailed};
use crate::io::check_output;

fn load(path: &Path, frame: usize) -> Result<GreyImage, Failure> {
    GreyImage::load(path)
        .map_err(|e| anyhow::Error::new(e).context(format!("frame {frame}")))
        .bad_input()
}

/// Writes the record with `write` (when -o is given) and prints the JSON or the summary.
fn finish(
    out: &OutputArgs,
    json: impl FnOnce() -> lusar_tracking::Result<String>,
    write: impl FnOnce(&Path) -> lusar_tracking::Result<()>,
    summary: String,
) -> Result<(), Failure> {
    if let Some(o) = &out.output {
        write(o).bad_input()?;
    }
    if out.json {
        crate::io::print_line(&json().job_failed()?);
    } else {
        crate::io::print_line(&summary);
    }
    Ok(())
}

/// Refuses a noise or threshold option that is not a positive finite number, naming the option (before any file is
/// read: a bad option is the command line's fault, not a file's).
fn positive_option(flag: &str, value: f64) -> Result<(), Failure> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Failure::BadInput(anyhow::anyhow!(
            "{flag} must be a positive number, got {value}"
        )))
    }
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
    positive_option("--sigma", args.sigma)?;
    if let Some(k) = args.huber {
        positive_option("--huber", k)?;
    }
    if args.left.len() != args.right.len() {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "{} left images but {} right images: they must pair up",
            args.left.len(),
            args.right.len()
        )));
    }
    if args.calibrations.is_some() && !(args.stale_alpha > 0.0 && args.stale_alpha < 1.0) {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "--stale-alpha must be between 0 and 1, got {}",
            args.stale_alpha
        )));
    }
    let marker_path = required(&args.marker, "--marker")?;
    let (rig_label, rig, library): (String, _, Option<CalibrationLibrary>) =
        match &args.calibrations {
            Some(dir) => {
                let library = read_calibration_library(dir).bad_input()?;
                let rig = library.settings()[0].rig.clone();
                (dir.display().to_string(), rig, Some(library))
            }
            None => {
                let rig_path = required(&args.rig, "--rig")?;
                (
                    rig_path.display().to_string(),
                    read_rig(rig_path).bad_input()?,
                    None,
                )
            }
        };
    let marker = read_probe_marker(marker_path).bad_input()?;
    let method = match args.method {
        TrackMethodArg::Paper => PoseMethod::TriangulateRegister,
        TrackMethodArg::Optimal => PoseMethod::StereoReprojection,
    };
    if let Some(a) = args.pixel_aspect {
        lusar_vision::pixel_aspect::check_pixel_aspect(a)
            .map_err(|e| anyhow::anyhow!("--pixel-aspect {a}: {e}"))
            .bad_input()?;
    }
    let (pixel_aspect, guessed) = lusar_vision::pixel_aspect::pixel_aspect_for(
        rig.left.width(),
        rig.left.height(),
        args.pixel_aspect,
    );
    if guessed {
        eprintln!(
            "note: the rig's images are {}x{}, taken as fields of interlaced frames (pixel aspect {pixel_aspect}; \
             points in the fields' pixels); --pixel-aspect 1 to not",
            rig.left.width(),
            rig.left.height()
        );
    }
    let config = TrackerConfig {
        detect: lusar_tracking::detect::DetectConfig {
            pixel_aspect,
            ..Default::default()
        },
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
    };
    let focus_config = FocusConfig {
        corner_sigma_px: args.sigma,
        false_alarm_rate: args.stale_alpha,
        ..FocusConfig::default()
    };
    let pose_config = config.pose.clone();
    let mut selector = match &library {
        Some(l) => Some(FocusSelector::new(l, &focus_config).bad_input()?),
        None => None,
    };
    let mut in_use = 0usize;
    let mut refiner = ChannelOffsetRefiner::new();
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
        let mut f = f;
        let mut focus = None;
        if let (Some(library), Some(selector)) = (&library, selector.as_mut()) {
            let scores = score_settings(library, &marker, &f.observations, &focus_config)
                .map_err(|e| anyhow::anyhow!("frame {i}: {e}"))
                .bad_input()?;
            let decision = selector.update(&scores);
            if let Some(chosen) = decision.setting
                && chosen != in_use
            {
                // Another setting fits better: track with it from now on, and this frame's pose under it.
                in_use = chosen;
                let rig = library.settings()[chosen].rig.clone();
                f.outcome = estimate_pose(&rig, &marker, &f.observations, &pose_config)
                    .map_err(|e| anyhow::anyhow!("frame {i}: {e}"))
                    .bad_input()?;
                tracker.set_rig(rig);
                tracker.set_last_pose(match &f.outcome {
                    PoseOutcome::Tracked(p) => Some(p.camera_from_probe),
                    PoseOutcome::NotTracked(_) => None,
                });
            }
            if let (FocusOutcome::Scored(s), Some(chosen)) = (&scores, decision.setting) {
                refiner.update(s, chosen);
            }
            focus = Some(FocusRecord::new(
                library,
                &scores,
                &decision,
                refiner.estimate().as_ref(),
            ));
        }
        let mut frame =
            TrackedFrame::from_result(i, lp.display().to_string(), rp.display().to_string(), &f);
        frame.focus = focus;
        frames.push(frame);
    }
    let record = TrackedSequence::new(rig_label, marker_path.display().to_string(), method, frames);
    let tracked = record.frames_tracked();
    let mut summary = format!(
        "{tracked} of {} frames tracked ({})",
        record.frames.len(),
        method.name()
    );
    if library.is_some() {
        let stale = record
            .frames
            .iter()
            .filter(|f| f.focus.as_ref().and_then(|x| x.stale) == Some(true))
            .count();
        let last = record
            .frames
            .iter()
            .rev()
            .find_map(|f| f.focus.as_ref().and_then(|x| x.setting.clone()))
            .unwrap_or_else(|| "none".into());
        summary.push_str(&format!(
            "; focus setting {last} at the end, {stale} frames flagged stale (no setting fits)"
        ));
    }
    finish(
        &args.out,
        || record.to_json_string(),
        |o| write_tracked_sequence(o, &record, args.out.force),
        summary,
    )?;
    if tracked == 0 {
        return Err(Failure::Job(anyhow::anyhow!(
            "no frame tracked: {}",
            record
                .frames
                .first()
                .and_then(|f| f.reason.clone())
                .unwrap_or_default()
        )));
    }
    Ok(())
}

fn run_phantom(args: &PhantomArgs) -> Result<(), Failure> {
    if let Some(o) = &args.out.output {
        check_output(o, args.out.force).bad_input()?;
    }
    positive_option("--sigma", args.sigma)?;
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
    let method = if args.picked.is_some() {
        RegistrationMethod::Picked
    } else {
        RegistrationMethod::Automatic
    };
    let record = PhantomRegistration::from_outcome(
        &outcome,
        &model,
        method,
        args.sigma,
        args.rig.display().to_string(),
        args.fiducials.display().to_string(),
    );
    let reason = record.reason.clone().unwrap_or_default();
    let summary = match record.camera_from_phantom {
        Some(m) => format!(
            "phantom registered: FRE {:.3} mm over {} fiducials, origin at ({:.2}, {:.2}, {:.2}) mm",
            record.fre_mm.unwrap_or(f64::NAN),
            record.fiducials.len(),
            m[0][3],
            m[1][3],
            m[2][3]
        ),
        None => format!("phantom not registered: {reason}"),
    };
    finish(
        &args.out,
        || record.to_json_string(),
        |o| write_phantom_registration(o, &record, args.out.force),
        summary,
    )?;
    if !record.is_registered() {
        return Err(Failure::Job(anyhow::anyhow!(
            "phantom not registered: {reason}"
        )));
    }
    Ok(())
}
