//! `lusar calibrate ultrasound`: N-wire ultrasound calibration from PLUS files.

use std::path::PathBuf;

use lusar_geometry::transform::to_row_major;
use lusar_ultrasound::calibration::{ScaleModel, image_to_probe_xml};
use lusar_ultrasound::config::phantom_toml::read_phantom_toml;
use lusar_ultrasound::pipeline::{
    CalibrationReport, ErrorSummary, Objective, Observations, PipelineOptions, calibrate,
};
use lusar_ultrasound::segmentation::Segmenter;
use lusar_ultrasound::segmentation::diagnostic::{encode_png_rgb, render_diagnostic};
use lusar_ultrasound::{read_device_set, read_sequence};
use serde::Serialize;

use crate::cli::{ObjectiveArg, ScaleArg, UltrasoundArgs};
use crate::failure::{BadInput, Failure, JobFailed};
use crate::io::{check_output, write_atomic};

#[derive(Serialize)]
struct Errors {
    mean_mm: f64,
    sd_mm: f64,
    trimmed_mean_95_mm: f64,
    max_mm: f64,
    points: usize,
}

impl From<&ErrorSummary> for Errors {
    fn from(e: &ErrorSummary) -> Self {
        Errors {
            mean_mm: e.all.mean,
            sd_mm: e.all.sd,
            trimmed_mean_95_mm: e.trimmed_mean,
            max_mm: e.max,
            points: e.all.n,
        }
    }
}

#[derive(Serialize)]
struct Frames {
    file: String,
    frames: usize,
    used: usize,
    skipped: Vec<(usize, String)>,
}

impl Frames {
    fn new(file: &std::path::Path, o: &Observations) -> Self {
        Frames {
            file: file.display().to_string(),
            frames: o.frames,
            used: o.used_frames,
            skipped: o.skipped.clone(),
        }
    }
}

#[derive(Serialize)]
struct WireOut {
    pattern: usize,
    wire: usize,
    mean_px: [f64; 2],
    sd_px: [f64; 2],
    n: usize,
}

#[derive(Serialize)]
struct Output {
    conventions: &'static str,
    /// Rigid part, row-major 4x4: image-plane mm (sx·x, sy·y, 0) to probe mm.
    probe_from_image: [[f64; 4]; 4],
    spacing_mm_per_px: [f64; 2],
    /// PLUS's ImageToProbe (pixels to probe mm), row-major.
    image_to_probe: [[f64; 4]; 4],
    /// Standard deviations of [rx, ry, rz] (deg), [tx, ty, tz] (mm), [sx, sy] (mm/px).
    sd_rotation_deg: [f64; 3],
    sd_translation_mm: [f64; 3],
    sd_spacing_mm_per_px: [f64; 2],
    /// Covariance of [rvec (rad), tvec (mm), sx, sy], row-major 8x8.
    covariance: Vec<Vec<f64>>,
    scale_model: &'static str,
    calibration_frames: Frames,
    validation_frames: Option<Frames>,
    outliers_rejected: usize,
    calibration_error: Errors,
    validation_error: Option<Errors>,
    /// The closed-form (linear, PLUS's method) solution's validation error, for comparison.
    closed_form_validation_error: Option<Errors>,
    in_plane_error: Vec<WireOut>,
    /// Mean distance (mm) of the image corners (TL, TR, BR, BL) and centre mapped through calibrations of disjoint
    /// thirds of the calibration frames from their centroid.
    reproducibility_mm: Option<[f64; 5]>,
    solver: String,
}

fn parse_spacing(s: &str) -> anyhow::Result<[f64; 2]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x, y] = parts.as_slice() else {
        anyhow::bail!("--spacing must be SX,SY in mm/pixel, got {s:?}")
    };
    let x: f64 = x
        .parse()
        .map_err(|_| anyhow::anyhow!("--spacing: {x:?} is not a number"))?;
    let y: f64 = y
        .parse()
        .map_err(|_| anyhow::anyhow!("--spacing: {y:?} is not a number"))?;
    if !(x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite()) {
        anyhow::bail!("--spacing must be positive, got {s:?}");
    }
    Ok([x, y])
}

fn output(report: &CalibrationReport, args: &UltrasoundArgs, model: ScaleModel) -> Output {
    let c = &report.refined.calibration;
    let m = c.image_to_probe();
    let sd = report.refined.std_devs();
    let cov = &report.refined.covariance;
    Output {
        conventions: "lusar: a_from_b maps b coordinates to a; mm; pixels (0,0) = centre of the first pixel; matrices row-major",
        probe_from_image: to_row_major(&c.probe_from_image),
        spacing_mm_per_px: c.spacing_mm,
        image_to_probe: std::array::from_fn(|r| std::array::from_fn(|k| m[(r, k)])),
        sd_rotation_deg: [sd[0].to_degrees(), sd[1].to_degrees(), sd[2].to_degrees()],
        sd_translation_mm: [sd[3], sd[4], sd[5]],
        sd_spacing_mm_per_px: [sd[6], sd[7]],
        covariance: (0..cov.nrows())
            .map(|r| (0..cov.ncols()).map(|k| cov[(r, k)]).collect())
            .collect(),
        scale_model: match model {
            ScaleModel::Known => "known",
            ScaleModel::Isotropic => "isotropic",
            ScaleModel::Anisotropic => "anisotropic",
        },
        calibration_frames: Frames::new(&args.calibration, &report.calibration),
        validation_frames: report
            .validation
            .as_ref()
            .zip(args.validation.as_ref())
            .map(|(o, p)| Frames::new(p, o)),
        outliers_rejected: report.kept.iter().filter(|k| !**k).count(),
        calibration_error: (&report.calibration_error).into(),
        validation_error: report.validation_error.as_ref().map(Into::into),
        closed_form_validation_error: report.closed_form_validation_error.as_ref().map(Into::into),
        in_plane_error: report
            .in_plane
            .iter()
            .map(|w| WireOut {
                pattern: w.pattern,
                wire: w.wire,
                mean_px: [w.mean_px.x, w.mean_px.y],
                sd_px: [w.sd_px.x, w.sd_px.y],
                n: w.n,
            })
            .collect(),
        reproducibility_mm: report.reproducibility.as_ref().map(|r| r.spread_mm),
        solver: report.refined.summary.to_string(),
    }
}

/// Writes `<which>_frameNNNN.png` for every frame whose segmentation failed; returns how many.
fn write_diagnostics(
    dir: &std::path::Path,
    device_set: &lusar_ultrasound::DeviceSet,
    sequence: &lusar_ultrasound::Sequence,
    observations: &Observations,
    which: &str,
    force: bool,
) -> Result<usize, Failure> {
    let (Some(params), Some(phantom)) = (&device_set.segmentation, &device_set.phantom) else {
        return Ok(0);
    };
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))
        .bad_input()?;
    let mut segmenter = Segmenter::new(params, phantom).job_failed()?;
    let mut n = 0;
    for (index, reason) in &observations.skipped {
        if !reason.starts_with("segmentation") {
            continue;
        }
        let Some(frame) = sequence.frame(*index) else {
            continue;
        };
        let path = dir.join(format!("{which}_frame{index:04}.png"));
        check_output(&path, force).bad_input()?;
        let seg = segmenter
            .segment(frame.image, sequence.width(), sequence.height())
            .job_failed()?;
        let picture = render_diagnostic(frame.image, sequence.width(), sequence.height(), &seg)
            .job_failed()?;
        let png = encode_png_rgb(&picture).job_failed()?;
        write_atomic(&path, &png, force).bad_input()?;
        n += 1;
    }
    Ok(n)
}

pub fn run(args: &UltrasoundArgs) -> Result<(), Failure> {
    let plus_xml: Option<PathBuf> = args.plus_xml.clone().or_else(|| {
        args.out
            .output
            .as_ref()
            .map(|o| o.with_extension("plus.xml"))
    });
    for path in args.out.output.iter().chain(plus_xml.iter()) {
        check_output(path, args.out.force).bad_input()?;
    }
    if !(args.reject_k.is_finite() && args.reject_k >= 0.0) {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "--reject-k must be >= 0, got {}",
            args.reject_k
        )));
    }
    let spacing = args
        .spacing
        .as_deref()
        .map(parse_spacing)
        .transpose()
        .bad_input()?;
    let model = match args.scale {
        ScaleArg::Anisotropic => ScaleModel::Anisotropic,
        ScaleArg::Isotropic => ScaleModel::Isotropic,
        ScaleArg::Known => ScaleModel::Known,
    };
    if model == ScaleModel::Known && spacing.is_none() {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "--scale known needs --spacing SX,SY"
        )));
    }
    let mut device_set = read_device_set(&args.plus_config).bad_input()?;
    if let Some(p) = &args.phantom {
        device_set.phantom = Some(read_phantom_toml(p).bad_input()?);
    }
    let calibration = read_sequence(&args.calibration).bad_input()?;
    let validation = args
        .validation
        .as_ref()
        .map(read_sequence)
        .transpose()
        .bad_input()?;
    let options = PipelineOptions {
        scale_model: model,
        objective: match args.objective {
            ObjectiveArg::Pre3d => Objective::Pre3d,
            ObjectiveArg::InPlane => Objective::InPlane,
            ObjectiveArg::Linear => Objective::Linear,
        },
        known_spacing_mm: spacing,
        rejection_k: (args.reject_k > 0.0).then_some(args.reject_k),
        probe_transform: args.probe_transform.clone(),
        reference_transform: args.reference_transform.clone(),
    };
    let report = calibrate(
        &device_set,
        &args.plus_config,
        &calibration,
        validation.as_ref(),
        &options,
    )
    .job_failed()?;
    if let Some(dir) = &args.diagnostics {
        let written = write_diagnostics(
            dir,
            &device_set,
            &calibration,
            &report.calibration,
            "calibration",
            args.out.force,
        )? + match (&validation, &report.validation) {
            (Some(seq), Some(obs)) => {
                write_diagnostics(dir, &device_set, seq, obs, "validation", args.out.force)?
            }
            _ => 0,
        };
        if !args.out.json {
            say!(
                "{written} diagnostic images of failed frames written to {}",
                dir.display()
            );
        }
    }
    let out = output(&report, args, model);
    let json = serde_json::to_string_pretty(&out).job_failed()?;
    if let Some(o) = &args.out.output {
        write_atomic(o, json.as_bytes(), args.out.force).bad_input()?;
    }
    if let Some(x) = &plus_xml {
        let error = report
            .validation_error
            .as_ref()
            .unwrap_or(&report.calibration_error)
            .trimmed_mean;
        let xml = image_to_probe_xml(&report.refined.calibration, Some(error), None);
        write_atomic(x, xml.as_bytes(), args.out.force).bad_input()?;
    }
    if args.out.json {
        say!("{json}");
    } else {
        say!(
            "ultrasound calibration ({}): {} of {} calibration frames used, {} outliers rejected",
            out.scale_model,
            out.calibration_frames.used,
            out.calibration_frames.frames,
            out.outliers_rejected
        );
        say!(
            "spacing {:.5} x {:.5} mm/px (sd {:.1e}, {:.1e})",
            out.spacing_mm_per_px[0],
            out.spacing_mm_per_px[1],
            out.sd_spacing_mm_per_px[0],
            out.sd_spacing_mm_per_px[1]
        );
        say!("ImageToProbe (PLUS, pixels to probe mm):");
        for row in &out.image_to_probe {
            say!(
                "  {:>12.6} {:>12.6} {:>12.6} {:>12.4}",
                row[0],
                row[1],
                row[2],
                row[3]
            );
        }
        say!(
            "sd rotation [{:.3} {:.3} {:.3}] deg, translation [{:.3} {:.3} {:.3}] mm",
            out.sd_rotation_deg[0],
            out.sd_rotation_deg[1],
            out.sd_rotation_deg[2],
            out.sd_translation_mm[0],
            out.sd_translation_mm[1],
            out.sd_translation_mm[2]
        );
        let e = &out.calibration_error;
        say!(
            "calibration PRE3D: {:.3} ± {:.3} mm (95% trimmed {:.3}, max {:.3})",
            e.mean_mm,
            e.sd_mm,
            e.trimmed_mean_95_mm,
            e.max_mm
        );
        if let (Some(e), Some(f)) = (&out.validation_error, &out.validation_frames) {
            say!(
                "validation PRE3D:  {:.3} ± {:.3} mm (95% trimmed {:.3}, max {:.3}) over {} of {} frames",
                e.mean_mm,
                e.sd_mm,
                e.trimmed_mean_95_mm,
                e.max_mm,
                f.used,
                f.frames
            );
        }
        if let Some(e) = &out.closed_form_validation_error {
            say!(
                "  (closed-form linear solution, as PLUS: validation 95% trimmed {:.3} mm)",
                e.trimmed_mean_95_mm
            );
        }
        if let Some(r) = &out.reproducibility_mm {
            say!(
                "reproducibility over disjoint thirds: corners {:.2} {:.2} {:.2} {:.2} mm, centre {:.2} mm",
                r[0],
                r[1],
                r[2],
                r[3],
                r[4]
            );
        }
        if let Some(x) = &plus_xml {
            say!("ImageToProbe written to {}", x.display());
        }
    }
    Ok(())
}
