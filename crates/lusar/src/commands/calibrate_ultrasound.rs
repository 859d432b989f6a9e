//! `lusar calibrate ultrasound`: N-wire ultrasound calibration from PLUS files.

use std::path::PathBuf;

use lusar_ultrasound::calibration::{
    CalibrationSources, ScaleModel, UsCalibrationRecord, image_to_probe_xml, write_us_calibration,
};
use lusar_ultrasound::config::phantom_toml::read_phantom_toml;
use lusar_ultrasound::handedness::check_handedness;
use lusar_ultrasound::pipeline::{Objective, Observations, PipelineOptions, calibrate};
use lusar_ultrasound::quality::check_quality;
use lusar_ultrasound::segmentation::Segmenter;
use lusar_ultrasound::segmentation::diagnostic::{encode_png_rgb, render_diagnostic};
use lusar_ultrasound::{ReadOptions, Reorientation, read_device_set, read_sequence_mf};

use crate::cli::{ObjectiveArg, ScaleArg, UltrasoundArgs};
use crate::commands::require_images;
use crate::failure::{BadInput, Failure, JobFailed};
use crate::io::{Outputs, check_folder_to_create, check_output, write_atomic};

/// Checks, before any frame is read, that the device set holds what the calibration needs: the phantom (from the
/// file or --phantom), the segmentation parameters and the PhantomToReference transform. Each is bad input.
fn check_device_set(
    device_set: &lusar_ultrasound::DeviceSet,
    path: &std::path::Path,
) -> Result<(), Failure> {
    let missing = |what: &str, hint: &str| {
        Failure::BadInput(anyhow::anyhow!(
            "{}: the device set has no {what}{hint}",
            path.display()
        ))
    };
    if device_set.phantom.is_none() {
        return Err(missing(
            "PhantomDefinition",
            " (add one, or give the phantom with --phantom PHANTOM.toml)",
        ));
    }
    if device_set.segmentation.is_none() {
        return Err(missing("Segmentation element", ""));
    }
    if device_set
        .coordinates
        .by_lusar_name("reference_from_phantom")
        .is_none()
    {
        return Err(missing(
            "PhantomToReference transform",
            " (a CoordinateDefinitions Transform From=\"Phantom\" To=\"Reference\")",
        ));
    }
    device_set
        .coordinates
        .rigid("reference_from_phantom", path)
        .bad_input()?;
    Ok(())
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

/// Writes `<which>_frameNNNN.png` for every frame whose segmentation failed; returns how many.
fn write_diagnostics(
    dir: &std::path::Path,
    segmentation: (
        &lusar_ultrasound::segmentation::SegmentationConfig,
        Option<&lusar_ultrasound::config::PhantomDefinition>,
    ),
    sequence: &lusar_ultrasound::Sequence,
    observations: &Observations,
    which: &str,
    force: bool,
    outputs: &mut Outputs,
) -> Result<usize, Failure> {
    let (config, Some(phantom)) = segmentation else {
        return Ok(0);
    };
    outputs.create_folder(dir).bad_input()?;
    let mut segmenter = Segmenter::with_config(config.clone(), phantom).job_failed()?;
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
        outputs.wrote(&path);
        n += 1;
    }
    Ok(n)
}

/// Prints what the tuning changed and why the segmentation rejected frames.
fn say_segmentation(report: &lusar_ultrasound::pipeline::CalibrationReport) {
    if let Some(t) = &report.tuning {
        let n = t.sample.len();
        if t.changed() {
            say!(
                "segmentation tuned on {n} sample frames ({} labelled with the device set's values, {} tuned); \
                 write these back into the PLUS config's Segmentation element:",
                t.labelled_with_hint,
                t.labelled_tuned
            );
            for c in &t.changes {
                say!(
                    "  {}: {} -> {:.4} ({})",
                    c.parameter,
                    c.hint,
                    c.tuned,
                    c.reason
                );
            }
        } else {
            say!(
                "segmentation: the device set's values fit the echoes ({} of {n} sample frames labelled)",
                t.labelled_tuned
            );
        }
    }
    let sequences = std::iter::once(("calibration", &report.calibration))
        .chain(report.validation.iter().map(|v| ("validation", v)));
    for (which, obs) in sequences {
        if obs.rejections.rejected > 0 {
            say!("{which}: {}", obs.rejections);
        }
    }
}

/// Says on stderr (stdout may carry JSON) that a sequence's frames were flipped to MF on read.
fn note_reorientation(path: &std::path::Path, turn: &Reorientation) {
    eprintln!(
        "lusar: note: {}: frames reoriented on read, {}; ImageToProbe is for the MF frames (PLUS's Image \
         coordinates), for the stored pixels compose it with the same flip",
        path.display(),
        turn.describe()
    );
}

/// Runs `lusar calibrate ultrasound`.
pub fn run(args: &UltrasoundArgs) -> Result<(), Failure> {
    let plus_xml: Option<PathBuf> = args.plus_xml.clone().or_else(|| {
        args.out
            .output
            .as_ref()
            .map(|o| o.with_extension("plus.xml"))
    });
    let mut outputs = Outputs::new(args.out.force);
    if let Some(o) = &args.out.output {
        outputs.file(o, "-o").bad_input()?;
    }
    if let Some(x) = &plus_xml {
        outputs.file(x, "--plus-xml").bad_input()?;
    }
    if let Some(dir) = &args.diagnostics {
        check_folder_to_create(dir).bad_input()?;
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
    check_device_set(&device_set, &args.plus_config)?;
    let read = |p: &PathBuf| read_sequence_mf(p, &ReadOptions::default());
    let (calibration, cal_turn) = read(&args.calibration).bad_input()?;
    require_images(&calibration, &args.calibration)?;
    let (validation, val_turn) = match args.validation.as_ref().map(read).transpose().bad_input()? {
        Some((v, t)) => (Some(v), Some(t)),
        None => (None, None),
    };
    if let (Some(v), Some(p)) = (&validation, &args.validation) {
        require_images(v, p)?;
    }
    let turns = std::iter::once((&args.calibration, &cal_turn))
        .chain(args.validation.iter().zip(val_turn.iter()));
    for (path, turn) in turns {
        if !turn.is_identity() {
            note_reorientation(path, turn);
        }
    }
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
        tune_segmentation: !args.no_tune,
    };
    let report = calibrate(
        &device_set,
        &args.plus_config,
        &calibration,
        validation.as_ref(),
        &options,
    )
    .job_failed()?;
    if !args.no_handedness_check {
        let check = check_handedness(
            &device_set,
            &args.plus_config,
            &calibration,
            &report,
            &options,
        );
        if check.mirrored() {
            return Err(Failure::Job(anyhow::anyhow!(
                "{}: the echoes say the frames are mirrored left-right relative to their \
                 UltrasoundImageOrientation {}: calibration error {:.2} mm as declared, {:.2} mm mirrored; \
                 correct the header (e.g. UF instead of MF) and run again, nothing was written",
                args.calibration.display(),
                cal_turn.declared.as_deref().unwrap_or("(none: MF assumed)"),
                check.as_declared_mm,
                check.mirrored_mm.unwrap_or(f64::NAN)
            )));
        }
    }
    if let Some(dir) = &args.diagnostics {
        // The diagnostic images are kept even when a quality gate fails below: they are what explains it.
        let mut pictures = Outputs::new(args.out.force);
        let written = write_diagnostics(
            dir,
            (&report.segmentation, device_set.phantom.as_ref()),
            &calibration,
            &report.calibration,
            "calibration",
            args.out.force,
            &mut pictures,
        )? + match (&validation, &report.validation) {
            (Some(seq), Some(obs)) => write_diagnostics(
                dir,
                (&report.segmentation, device_set.phantom.as_ref()),
                seq,
                obs,
                "validation",
                args.out.force,
                &mut pictures,
            )?,
            _ => 0,
        };
        pictures.keep();
        if !args.out.json {
            say!(
                "{written} diagnostic images of failed frames written to {}",
                dir.display()
            );
        }
    }
    let sources = CalibrationSources {
        plus_config: args.plus_config.display().to_string(),
        phantom: args.phantom.as_ref().map(|p| p.display().to_string()),
        calibration: args.calibration.display().to_string(),
        validation: args.validation.as_ref().map(|p| p.display().to_string()),
    };
    let findings = check_quality(&report, model);
    if !findings.is_empty() && !args.accept {
        let text: Vec<String> = findings.iter().map(ToString::to_string).collect();
        return Err(Failure::Job(anyhow::anyhow!(
            "{}: the calibration is probably wrong, nothing was written (--accept keeps it): {}",
            args.calibration.display(),
            text.join("; ")
        )));
    }
    let mut out = UsCalibrationRecord::from_report(&report, &options, &sources);
    out.quality_warnings = findings.iter().map(ToString::to_string).collect();
    for w in &out.quality_warnings {
        eprintln!("lusar: warning: accepted although {w}");
    }
    if let Some(o) = &args.out.output {
        write_us_calibration(o, &out, args.out.force).bad_input()?;
        outputs.wrote(o);
    }
    if let Some(x) = &plus_xml {
        let error = report
            .validation_error
            .as_ref()
            .unwrap_or(&report.calibration_error)
            .trimmed_mean;
        let xml = image_to_probe_xml(&report.refined.calibration, Some(error), None);
        write_atomic(x, xml.as_bytes(), args.out.force).bad_input()?;
        outputs.wrote(x);
    }
    outputs.keep();
    if args.out.json {
        say!("{}", out.to_json_string().job_failed()?);
    } else {
        say_segmentation(&report);
        say!(
            "ultrasound calibration ({}): {} of {} calibration frames used, {} outliers rejected",
            match out.scale_model {
                ScaleModel::Known => "known spacing",
                ScaleModel::Isotropic => "isotropic",
                ScaleModel::Anisotropic => "anisotropic",
            },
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
