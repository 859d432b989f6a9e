//! `lusar overlay`: the ultrasound slice in the laparoscope's view, frame by frame (`lusar_ar::overlay`).
//!
//! Per stereo pair `i` and ultrasound frame `i`: track the probe (`lusar_tracking::Tracker`, as `lusar track`),
//! `camera_from_image = camera_from_probe · probe_from_image`, warp the ultrasound frame into the left and right
//! images (the right through the rig's `right_from_left`), draw the image outline, the probe's axes, the 95 % ring
//! of the image centre's projected error (tracking and calibration covariances), and with `--sphere-radius` the
//! point target (pinhead) found in the ultrasound frame with its own ring (adding the segmentation and the
//! elevation). A frame not tracked keeps its camera images with a red border.
//!
//! Writes `DIR/left_NNNN.png`, `DIR/right_NNNN.png`, `DIR/overlay.json` (`"format": "lusar-overlay"`, version
//! 1: per frame `frame`, `tracked`, `reason` (when not), and per camera (`left`, `right`) the image centre's pixel,
//! its 2x2 pixel covariance and 95 % radius, and the target's likewise, or null; the same inputs give the same
//! bytes), and the measured latency per frame, `DIR/latency.csv` (`track_ms`: detection and pose; `overlay_ms`: both
//! views warped and drawn; PNG decoding and encoding excluded) and its plot `DIR/latency.png`. Every output is
//! checked before any work and written atomically; a failed run leaves none.
//!
//! Exit codes: 0 done, 1 no frame tracked, 2 bad input (unreadable file, counts that differ, a bad option).

use std::path::Path;
use std::time::Instant;

use lusar_ar::overlay::draw::border;
use lusar_ar::overlay::{
    Canvas, OverlayConfig, ProjectedPoint, STATUS_BORDER_PX, UsFrame, colours,
    project_with_covariance, render_view,
};
use lusar_camera::CameraModel;
use lusar_models::marker_toml::read_probe_marker;
use lusar_tracking::{PoseOutcome, Tracker, TrackerConfig, read_rig};
use lusar_ultrasound::point_target::{
    CalibrationWithCovariance, ImagePoint, ReconstructionConfig, TrackedPose, map_point,
    reconstruct_point,
};
use lusar_ultrasound::{read_sequence, read_us_calibration};
use lusar_vision::GreyImage;
use nalgebra::{Isometry3, Matrix2, Matrix3, Point2};
use serde_json::{Value, json};

use crate::cli::OverlayArgs;
use crate::failure::{BadInput, Failure, JobFailed};
use crate::io::{Outputs, check_folder_to_create, write_atomic};

/// `format` of the overlay record.
pub const OVERLAY_FORMAT: &str = "lusar-overlay";

fn projected_json(p: Option<&ProjectedPoint>) -> Value {
    match p {
        None => Value::Null,
        Some(p) => json!({
            "px": [p.px.x, p.px.y],
            "covariance_px2": [[p.covariance_px[(0, 0)], p.covariance_px[(0, 1)]],
                               [p.covariance_px[(1, 0)], p.covariance_px[(1, 1)]]],
            "radius_95_px": p.radius_95_px(),
        }),
    }
}

/// One camera's view of a tracked frame.
struct View<'a> {
    camera: &'a CameraModel,
    /// This camera from the left camera (identity for the left).
    from_left: Isometry3<f64>,
}

impl View<'_> {
    /// Projects a left-camera point with its covariance into this camera.
    fn project(
        &self,
        q_left: &nalgebra::Point3<f64>,
        cov_left: &Matrix3<f64>,
    ) -> Option<ProjectedPoint> {
        let r = self.from_left.rotation.to_rotation_matrix();
        let q = self.from_left * q_left;
        project_with_covariance(
            self.camera,
            &q,
            &(r.matrix() * cov_left * r.matrix().transpose()),
        )
        .ok()
    }
}

fn load(path: &Path, frame: usize) -> Result<GreyImage, Failure> {
    GreyImage::load(path)
        .map_err(|e| anyhow::Error::new(e).context(format!("frame {frame}")))
        .bad_input()
}

fn encode(canvas: Canvas, path: &Path) -> Result<Vec<u8>, Failure> {
    let image =
        lusar_plot::RgbImage::from_raw(canvas.width as u32, canvas.height as u32, canvas.rgb)
            .ok_or_else(|| Failure::Job(anyhow::anyhow!("{}: canvas size", path.display())))?;
    lusar_plot::encode_png(&image).job_failed()
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs `lusar overlay`.
pub fn run(args: &OverlayArgs) -> Result<(), Failure> {
    if args.left.len() != args.right.len() {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "{} left images but {} right images: they must pair up",
            args.left.len(),
            args.right.len()
        )));
    }
    if !(args.alpha > 0.0 && args.alpha <= 1.0) {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "--alpha must be in (0, 1], got {}",
            args.alpha
        )));
    }
    if let Some(r) = args.sphere_radius
        && !(r > 0.0 && r.is_finite())
    {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "--sphere-radius must be a positive length (mm), got {r}"
        )));
    }
    if !(args.elevation_sd >= 0.0 && args.elevation_sd.is_finite()) {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "--elevation-sd must be 0 or a positive length (mm), got {}",
            args.elevation_sd
        )));
    }
    let n = args.left.len();
    let mut outputs = Outputs::new(args.force);
    if !args.out.is_dir() {
        check_folder_to_create(&args.out).bad_input()?;
    }
    let name = |side: &str, i: usize| args.out.join(format!("{side}_{i:04}.png"));
    let record_path = args.out.join("overlay.json");
    let latency_csv = args.out.join("latency.csv");
    let latency_png = args.out.join("latency.png");
    for i in 0..n {
        outputs
            .file_in_new_folder(&name("left", i), "overlay")
            .bad_input()?;
        outputs
            .file_in_new_folder(&name("right", i), "overlay")
            .bad_input()?;
    }
    outputs
        .file_in_new_folder(&record_path, "overlay record")
        .bad_input()?;

    let rig = read_rig(&args.rig).bad_input()?;
    let marker = read_probe_marker(&args.marker).bad_input()?;
    let record = read_us_calibration(&args.us_calibration).bad_input()?;
    let calibration = CalibrationWithCovariance {
        calibration: record
            .calibration()
            .map_err(|e| anyhow::Error::new(e).context(args.us_calibration.display().to_string()))
            .bad_input()?,
        covariance: record.covariance_matrix(),
    };
    let sequence = read_sequence(&args.ultrasound).bad_input()?;
    crate::commands::require_images(&sequence, &args.ultrasound)?;
    if sequence.pixel_type() != lusar_ultrasound::PixelType::U8 {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "{}: the overlay draws 8-bit B-mode frames, the sequence has 16-bit pixels",
            args.ultrasound.display()
        )));
    }
    if sequence.frame_count() != n {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "{}: {} ultrasound frames for {n} stereo pairs: frame i goes with pair i",
            args.ultrasound.display(),
            sequence.frame_count()
        )));
    }
    let (uw, uh) = (sequence.width(), sequence.height());
    let mut target_config = ReconstructionConfig {
        elevation_sd_mm: args.elevation_sd,
        ..ReconstructionConfig::default()
    };
    target_config.segmentation.front_surface_radius_mm = args.sphere_radius;
    let config = OverlayConfig {
        alpha: args.alpha,
        ..OverlayConfig::default()
    };
    let views = [
        View {
            camera: &rig.left,
            from_left: Isometry3::identity(),
        },
        View {
            camera: &rig.right,
            from_left: rig.right_from_left,
        },
    ];
    let mut tracker = Tracker::new(rig.clone(), marker, TrackerConfig::default())
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.marker.display()))
        .bad_input()?;
    let centre = ImagePoint {
        px: Point2::new((uw as f64 - 1.0) / 2.0, (uh as f64 - 1.0) / 2.0),
        covariance_px: Matrix2::zeros(),
        elevation_sd_mm: 0.0,
    };
    outputs.create_folder(&args.out).bad_input()?;
    let mut frames = Vec::with_capacity(n);
    let (mut track_ms, mut overlay_ms) = (Vec::new(), Vec::new());
    let mut tracked_count = 0usize;
    for (i, (lp, rp)) in args.left.iter().zip(&args.right).enumerate() {
        let images = [load(lp, i)?, load(rp, i)?];
        let us_frame = sequence.frame(i).ok_or_else(|| {
            Failure::BadInput(anyhow::anyhow!(
                "{}: frame {i} missing",
                args.ultrasound.display()
            ))
        })?;
        let us = UsFrame {
            pixels: us_frame.image,
            width: uw,
            height: uh,
        };
        let t0 = Instant::now();
        let result = tracker
            .track(&images[0], &images[1])
            .map_err(|e| anyhow::anyhow!("frame {i} ({} / {}): {e}", lp.display(), rp.display()))
            .bad_input()?;
        let t1 = Instant::now();
        let mut canvases = Vec::with_capacity(2);
        for im in &images {
            canvases.push(
                Canvas::from_grey(im.width() as usize, im.height() as usize, im.data())
                    .job_failed()?,
            );
        }
        let mut entry = json!({ "frame": i, "tracked": false });
        match &result.outcome {
            PoseOutcome::Tracked(p) => {
                tracked_count += 1;
                let pose = TrackedPose {
                    camera_from_probe: p.camera_from_probe,
                    covariance: p.covariance,
                };
                let centre_mapped = map_point(&centre, &calibration, &pose).job_failed()?;
                let target = match args.sphere_radius {
                    Some(_) => reconstruct_point(
                        i,
                        us.pixels,
                        uw,
                        uh,
                        Some(&pose),
                        &calibration,
                        &target_config,
                    )
                    .ok()
                    .and_then(|e| e.point),
                    None => None,
                };
                entry["tracked"] = json!(true);
                for (k, (view, canvas)) in views.iter().zip(canvases.iter_mut()).enumerate() {
                    let c = view.project(&centre_mapped.camera_mm, &centre_mapped.covariance);
                    let t = target
                        .as_ref()
                        .and_then(|m| view.project(&m.camera_mm, &m.covariance));
                    let rings: Vec<(ProjectedPoint, [u8; 3])> = c
                        .iter()
                        .map(|p| (*p, colours::CENTRE_RING))
                        .chain(t.iter().map(|p| (*p, colours::TARGET_RING)))
                        .collect();
                    render_view(
                        canvas,
                        view.camera,
                        &(view.from_left * p.camera_from_probe),
                        &calibration.calibration,
                        &us,
                        &rings,
                        &config,
                    )
                    .job_failed()?;
                    entry[["left", "right"][k]] = json!({
                        "centre": projected_json(c.as_ref()),
                        "target": projected_json(t.as_ref()),
                    });
                }
            }
            PoseOutcome::NotTracked(why) => {
                entry["reason"] = json!(why.to_string());
                for canvas in canvases.iter_mut() {
                    border(canvas, colours::LOST, STATUS_BORDER_PX);
                }
            }
        }
        let t2 = Instant::now();
        let (a, b) = ((t1 - t0).as_secs_f64() * 1e3, (t2 - t1).as_secs_f64() * 1e3);
        track_ms.push(a);
        overlay_ms.push(b);
        for (side, canvas) in ["left", "right"].iter().zip(canvases) {
            let path = name(side, i);
            let png = encode(canvas, &path)?;
            write_atomic(&path, &png, args.force).bad_input()?;
            outputs.wrote(&path);
        }
        frames.push(entry);
    }
    let summary = json!({
        "format": OVERLAY_FORMAT,
        "version": 1,
        "rig": args.rig.display().to_string(),
        "marker": args.marker.display().to_string(),
        "us_calibration": args.us_calibration.display().to_string(),
        "ultrasound": args.ultrasound.display().to_string(),
        "frames_tracked": tracked_count,
        "frames": frames,
    });
    let text = serde_json::to_string_pretty(&summary).job_failed()?;
    write_atomic(&record_path, text.as_bytes(), args.force).bad_input()?;
    outputs.wrote(&record_path);
    // The latency, measured, differs from run to run: kept out of overlay.json so that it is deterministic.
    let mut csv = String::from("frame,track_ms,overlay_ms\n");
    for (i, (a, b)) in track_ms.iter().zip(&overlay_ms).enumerate() {
        csv.push_str(&format!("{i},{a:.3},{b:.3}\n"));
    }
    write_atomic(&latency_csv, csv.as_bytes(), args.force).bad_input()?;
    outputs.wrote(&latency_csv);
    let series = |label: &str, v: &[f64]| {
        lusar_plot::Series::line(
            label,
            v.iter().enumerate().map(|(i, &y)| [i as f64, y]).collect(),
        )
    };
    let chart = lusar_plot::Chart::new(
        "lusar overlay: latency per frame (PNG decoding and encoding excluded)",
        "frame",
        "ms",
    );
    let plot = lusar_plot::line_plot(
        &chart,
        &[
            series("tracking (detection + pose)", &track_ms),
            series("overlay (both views)", &overlay_ms),
        ],
    )
    .job_failed()?;
    write_atomic(
        &latency_png,
        &lusar_plot::encode_png(&plot).job_failed()?,
        args.force,
    )
    .bad_input()?;
    outputs.wrote(&latency_png);
    if tracked_count == 0 {
        return Err(Failure::Job(anyhow::anyhow!(
            "no frame tracked: nothing to overlay"
        )));
    }
    outputs.keep();
    say!(
        "{tracked_count} of {n} frames overlaid to {}; median latency: tracking {:.1} ms, overlay {:.1} ms (both views)",
        args.out.display(),
        median(track_ms),
        median(overlay_ms)
    );
    Ok(())
}
