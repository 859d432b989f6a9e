//! `lusar reconstruct`: a point target in every ultrasound frame, mapped into the camera frame through the tracked
//! pose and the ultrasound calibration (`lusar_ultrasound::point_target`), written as a reconstruction record.
//!
//! Exit codes: 0 done (every frame has a status in the output), 1 no frame reconstructed, 2 bad usage or bad input
//! (unreadable or invalid file, frame counts that differ, refused overwrite).

use anyhow::anyhow;
use lusar_tracking::read_tracked_sequence;
use lusar_ultrasound::point_target::{
    CalibrationWithCovariance, ReconstructionConfig, ReconstructionRecord, ReconstructionSources,
    TrackedPose, reconstruct_points, write_reconstruction,
};
use lusar_ultrasound::{read_sequence, read_us_calibration};
use nalgebra::Point3;

use crate::cli::ReconstructArgs;
use crate::failure::{BadInput, Failure, JobFailed};
use crate::io::check_output;

fn parse_point(s: &str) -> anyhow::Result<Point3<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow!("--reference must be X,Y,Z in mm, got {s:?}"))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Point3::new(*x, *y, *z)),
        _ => Err(anyhow!(
            "--reference must be three finite numbers X,Y,Z (mm), got {s:?}"
        )),
    }
}

/// Runs `lusar reconstruct`.
pub fn run(args: &ReconstructArgs) -> Result<(), Failure> {
    if let Some(o) = &args.out.output {
        check_output(o, args.out.force).bad_input()?;
    }
    if let Some(r) = args.sphere_radius
        && !(r > 0.0 && r.is_finite())
    {
        return Err(Failure::BadInput(anyhow!(
            "--sphere-radius must be a positive length (mm), got {r}"
        )));
    }
    if !(args.elevation_sd >= 0.0 && args.elevation_sd.is_finite()) {
        return Err(Failure::BadInput(anyhow!(
            "--elevation-sd must be 0 or a positive length (mm), got {}",
            args.elevation_sd
        )));
    }
    let reference = args
        .reference
        .as_deref()
        .map(parse_point)
        .transpose()
        .bad_input()?;
    let track = read_tracked_sequence(&args.track).bad_input()?;
    let calibration = read_us_calibration(&args.us_calibration).bad_input()?;
    let sequence = read_sequence(&args.sequence).bad_input()?;
    crate::commands::require_images(&sequence, &args.sequence)?;
    let mut poses = Vec::with_capacity(track.frames.len());
    for f in &track.frames {
        let pose = f
            .camera_from_probe_isometry()
            .map_err(|e| anyhow::Error::new(e).context(args.track.display().to_string()))
            .bad_input()?;
        poses.push(pose.map(|camera_from_probe| {
            TrackedPose {
                camera_from_probe,
                covariance: f
                    .covariance_matrix()
                    .unwrap_or_else(nalgebra::Matrix6::zeros),
            }
        }));
    }
    let with_covariance = CalibrationWithCovariance {
        calibration: calibration
            .calibration()
            .map_err(|e| anyhow::Error::new(e).context(args.us_calibration.display().to_string()))
            .bad_input()?,
        covariance: calibration.covariance_matrix(),
    };
    let mut config = ReconstructionConfig {
        elevation_sd_mm: args.elevation_sd,
        ..ReconstructionConfig::default()
    };
    config.segmentation.front_surface_radius_mm = args.sphere_radius;
    let estimates = reconstruct_points(&sequence, &poses, &with_covariance, &config)
        .map_err(|e| {
            anyhow::Error::new(e).context(format!(
                "{} with {}",
                args.sequence.display(),
                args.track.display()
            ))
        })
        .bad_input()?;
    let record = ReconstructionRecord::from_estimates(
        ReconstructionSources {
            sequence: args.sequence.display().to_string(),
            tracking: args.track.display().to_string(),
            calibration: args.us_calibration.display().to_string(),
            front_surface_radius_mm: args.sphere_radius,
            elevation_sd_mm: args.elevation_sd,
        },
        &estimates,
        reference,
    )
    .job_failed()?;
    if let Some(o) = &args.out.output {
        write_reconstruction(o, &record, args.out.force).bad_input()?;
    }
    if args.out.json {
        say!("{}", record.to_json_string().job_failed()?.trim_end());
    } else {
        say!(
            "{} of {} frames reconstructed",
            record.reconstructed,
            record.frames.len()
        );
        for f in record.frames.iter().filter(|f| f.reason.is_some()) {
            say!(
                "frame {}: {}",
                f.frame,
                f.reason.as_deref().unwrap_or_default()
            );
        }
        if let (Some(c), Some(p)) = (record.centroid_mm, record.precision_mm) {
            say!(
                "centroid ({:.3}, {:.3}, {:.3}) mm, precision {p:.3} mm",
                c[0],
                c[1],
                c[2]
            );
        }
        if let Some(r) = &record.reference {
            say!(
                "against the reference: accuracy {:.3} mm, mean distance {:.3} mm, RMS {:.3} mm; mean error x {:+.3} y {:+.3} z {:+.3} mm",
                r.accuracy_mm,
                r.mean_distance_mm,
                r.rms_distance_mm,
                r.mean_error_mm[0],
                r.mean_error_mm[1],
                r.mean_error_mm[2]
            );
        }
    }
    if record.reconstructed == 0 {
        return Err(Failure::Job(anyhow!(
            "no frame of {} was reconstructed",
            args.sequence.display()
        )));
    }
    Ok(())
}
