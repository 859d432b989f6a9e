//! `lusar calibrate camera` and `lusar calibrate stereo`: corners from images (the project's detector) or from point
//! files, the calibration with its uncertainty (lusar-camera), the files and the report.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};
use lusar_camera::calibration::{
    CalibrationView, MonoCalibration, MonoOptions, OutlierOptions, StereoCalibration,
    StereoOptions, UncertaintyMapSpec, calibrate_mono, calibrate_stereo, views_from_points,
};
use lusar_camera::formats::CalibrationFormat;
use lusar_camera::formats::points::PointViews;

use super::point_input::{pair_by_name, read_points};
use lusar_camera::report::{report_file_names, write_report};
use lusar_camera::{
    CalibratedCamera, CalibratedRig, CameraError, CameraModel, Rectification, RectifyScaling,
    RosCameraInfo, Side,
};
use lusar_geometry::stats::median;
use lusar_vision::calibration_views::{
    ImageDetection, detect_in_image, mono_views, stereo_views as pair_views, view_name,
};
use lusar_vision::detector::CheckerboardDetector;
use lusar_vision::pixel_aspect::{AspectDetector, pixel_aspect_for};
use serde::Serialize;

use crate::cli::{BoardCalibrationArgs, CameraCalibrationArgs, StereoCalibrationArgs};
use crate::commands::{parse_board, parse_image_size};
use crate::failure::{BadInput, Failure, JobFailed};
use crate::io::Outputs;

/// Cells across the report's uncertainty map (rows follow the image's aspect ratio).
const UNCERTAINTY_MAP_COLS: usize = 64;

fn progress(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({eta})") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    bar
}

/// Detects the board in one image (complete or partial boards are both kept).
/// Detects the board in one image; `aspect` is `--pixel-aspect` (see `lusar_vision::pixel_aspect`). Says once per
/// run when an image's shape made it a field of an interlaced frame.
fn detect(
    path: &Path,
    board: &lusar_vision::BoardSpec,
    square: f64,
    aspect: Option<f64>,
) -> Result<ImageDetection, Failure> {
    let detector = AspectDetector {
        inner: CheckerboardDetector::default(),
        aspect,
    };
    let d = detect_in_image(path, board, square, &detector)
        .map_err(anyhow::Error::from)
        .bad_input()?;
    static SAID: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    let (a, guessed) = pixel_aspect_for(d.size.0, d.size.1, aspect);
    if guessed && !SAID.swap(true, std::sync::atomic::Ordering::Relaxed) {
        eprintln!(
            "note: {} is {}x{}, taken as one field of an interlaced frame (pixel aspect {a}; corners in the field's \
             pixels); --pixel-aspect 1 to not",
            path.display(),
            d.size.0,
            d.size.1
        );
    }
    Ok(d)
}

fn board_of(common: &BoardCalibrationArgs) -> Result<lusar_vision::BoardSpec, Failure> {
    let board = common
        .board
        .as_deref()
        .ok_or_else(|| anyhow!("--board COLSxROWS is needed to detect corners in images"))
        .bad_input()?;
    let (c, r) = parse_board(board).bad_input()?;
    if !(common.square > 0.0 && common.square.is_finite()) {
        return Err(Failure::BadInput(anyhow!(
            "--square must be a positive length, got {}",
            common.square
        )));
    }
    if let Some(a) = common.pixel_aspect {
        lusar_vision::pixel_aspect::check_pixel_aspect(a)
            .map_err(|e| anyhow!("--pixel-aspect {a}: {e}"))
            .bad_input()?;
    }
    let (cols, rows) = (c as u32, r as u32);
    lusar_vision::BoardSpec::new(cols, rows)
        .map_err(|e| anyhow::Error::new(e).context(format!("--board {cols}x{rows}")))
        .bad_input()
}

/// The board with its square size, for point files that give only pixels; `None` without `--board`.
fn points_board(common: &BoardCalibrationArgs) -> Result<Option<lusar_vision::BoardSpec>, Failure> {
    if common.board.is_none() {
        return Ok(None);
    }
    let board = board_of(common)?;
    Ok(Some(lusar_vision::BoardSpec {
        square_size: common.square,
        ..board
    }))
}

/// The `--image-size` given, parsed (`None` without it).
fn given_size(given: Option<&str>) -> Result<Option<(u32, u32)>, Failure> {
    given.map(parse_image_size).transpose().bad_input()
}

fn image_size_of(
    points: &PointViews,
    given: Option<&str>,
    path: &Path,
) -> Result<(u32, u32), Failure> {
    match (given, points.image_size) {
        (Some(s), _) => parse_image_size(s).bad_input(),
        (None, Some(size)) => Ok(size),
        (None, None) => Err(Failure::BadInput(anyhow!(
            "{}: the point file gives no image_size; pass --image-size WxH",
            path.display()
        ))),
    }
}

fn mono_options(common: &BoardCalibrationArgs) -> Result<MonoOptions, Failure> {
    if !(common.reject_k >= 0.0 && common.reject_k.is_finite()) {
        return Err(Failure::BadInput(anyhow!(
            "--reject-k must be 0 (off) or positive, got {}",
            common.reject_k
        )));
    }
    let outliers = if common.reject_k == 0.0 {
        OutlierOptions::disabled()
    } else {
        OutlierOptions {
            corner_k: common.reject_k,
            view_k: common.reject_k,
            ..OutlierOptions::default()
        }
    };
    Ok(MonoOptions {
        fix_skew: !common.free_skew,
        fix_k3: common.fix_k3,
        fix_tangential: common.fix_tangential,
        fix_aspect_ratio: common.fix_aspect_ratio,
        fix_principal_point: common.fix_principal_point,
        outliers,
        ..MonoOptions::default()
    })
}

/// Calibration errors caused by the data (too few views, degenerate geometry) are bad input; the rest job failures.
fn calibration_failure(e: CameraError) -> Failure {
    match e {
        CameraError::CalibrationSolver(_) | CameraError::Solver { .. } => {
            Failure::Job(anyhow::Error::from(e).context("calibration failed"))
        }
        other => Failure::BadInput(anyhow::Error::from(other).context("calibration refused")),
    }
}

fn output_format(path: &Path) -> Result<CalibrationFormat, Failure> {
    CalibrationFormat::from_path(path)
        .map_err(|e| anyhow::Error::from(e).context("-o"))
        .bad_input()
}

fn ros_path(prefix: &Path, suffix: &str) -> PathBuf {
    let mut name = prefix
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "camera".into());
    name.push_str(suffix);
    name.push_str(".yaml");
    prefix.with_file_name(name)
}

/// Checks every output up front (the calibration file, the ROS files, every chart of the report in each of
/// `report_dirs` with or without an uncertainty map and epipolar errors), so that a refused overwrite, a missing
/// folder or two outputs with one name cost no computation and leave nothing written. The plan returned removes
/// what the run wrote if a later output fails.
fn check_outputs(
    common: &BoardCalibrationArgs,
    ros_suffixes: &[&str],
    report_dirs: &[(PathBuf, bool, bool)],
) -> Result<Outputs, Failure> {
    let mut outputs = Outputs::new(common.out.force);
    if let Some(o) = &common.out.output {
        output_format(o)?;
        outputs.file(o, "-o").bad_input()?;
    }
    if let Some(prefix) = &common.ros {
        for s in ros_suffixes {
            outputs.file(&ros_path(prefix, s), "--ros").bad_input()?;
        }
    }
    for (dir, uncertainty, epipolar) in report_dirs {
        for name in report_file_names(*uncertainty, *epipolar) {
            outputs
                .file_in_new_folder(&dir.join(name), "--report")
                .bad_input()?;
        }
    }
    Ok(outputs)
}

fn uncertainty_spec(
    calibration: &MonoCalibration,
    given: Option<f64>,
) -> Result<UncertaintyMapSpec, Failure> {
    let distance = match given {
        Some(d) if d > 0.0 && d.is_finite() => d,
        Some(d) => {
            return Err(Failure::BadInput(anyhow!(
                "--uncertainty-distance must be positive, got {d}"
            )));
        }
        None => median(
            &calibration
                .views
                .iter()
                .filter(|v| v.view_used)
                .map(|v| v.camera_from_board.translation.vector.norm())
                .collect::<Vec<_>>(),
        )
        .map_err(|_| Failure::Job(anyhow!("no view to take the board distance from")))?,
    };
    let (w, h) = (calibration.camera.width(), calibration.camera.height());
    let rows = ((UNCERTAINTY_MAP_COLS as f64) * f64::from(h) / f64::from(w))
        .round()
        .max(2.0) as usize;
    Ok(UncertaintyMapSpec {
        distance,
        cols: UNCERTAINTY_MAP_COLS,
        rows,
    })
}

#[derive(Serialize)]
struct IntrinsicsOut {
    rms_px: Option<f64>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    skew: f64,
    dist: [f64; 5],
    sigma: Option<SigmaOut>,
}

#[derive(Serialize)]
struct SigmaOut {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    skew: f64,
    dist: [f64; 5],
}

fn intrinsics_out(record: &CalibratedCamera) -> IntrinsicsOut {
    let p = record.model.to_params();
    IntrinsicsOut {
        rms_px: record.rms_px,
        fx: p[0],
        fy: p[1],
        cx: p[2],
        cy: p[3],
        skew: p[4],
        dist: [p[5], p[6], p[7], p[8], p[9]],
        sigma: record.intrinsic_sigmas.map(|s| SigmaOut {
            fx: s[0],
            fy: s[1],
            cx: s[2],
            cy: s[3],
            skew: s[4],
            dist: [s[5], s[6], s[7], s[8], s[9]],
        }),
    }
}

#[derive(Serialize)]
struct DroppedOut {
    view: String,
    point_id: Option<u32>,
    reason: String,
}

#[derive(Serialize)]
struct CameraSummary {
    views_used: usize,
    views_given: usize,
    points: usize,
    #[serde(flatten)]
    intrinsics: IntrinsicsOut,
    dropped: Vec<DroppedOut>,
}

fn write_camera(record: &CalibratedCamera, path: &Path, force: bool) -> Result<(), Failure> {
    output_format(path)?;
    record
        .write(path, force)
        .map_err(anyhow::Error::from)
        .bad_input()
}

/// The views, the image size and how many views were given.
type MonoInput = (Vec<CalibrationView>, (u32, u32), usize);

fn camera_views(args: &CameraCalibrationArgs) -> Result<MonoInput, Failure> {
    if let Some(points) = &args.points {
        let file = read_points(
            points,
            points_board(&args.common)?,
            given_size(args.image_size.as_deref())?,
        )?;
        let size = image_size_of(&file, args.image_size.as_deref(), points)?;
        let views = views_from_points(&file);
        let n = views.len();
        return Ok((views, size, n));
    }
    let board = board_of(&args.common)?;
    let bar = progress(args.images.len(), "detecting");
    let mut detections = Vec::with_capacity(args.images.len());
    for path in &args.images {
        let d = detect(path, &board, args.common.square, args.common.pixel_aspect)?;
        bar.inc(1);
        detections.push(d);
    }
    bar.finish_and_clear();
    let views = mono_views(detections)
        .map_err(anyhow::Error::from)
        .bad_input()?;
    for path in &views.without_board {
        // The bar is cleared by now: notes go straight to stderr.
        eprintln!("{}: no board, view left out", path.display());
    }
    Ok((views.views, views.image_size, views.images_given))
}

/// `lusar calibrate camera`.
pub fn run_camera(args: &CameraCalibrationArgs) -> Result<(), Failure> {
    let common = &args.common;
    let report_dirs: Vec<(PathBuf, bool, bool)> = common
        .report
        .iter()
        .map(|d| (d.clone(), true, false))
        .collect();
    let mut outputs = check_outputs(common, &[""], &report_dirs)?;
    let options = mono_options(common)?;
    let (views, (w, h), given) = camera_views(args)?;
    let calibration = calibrate_mono(&views, w, h, &options).map_err(calibration_failure)?;
    let provenance = format!(
        "lusar {} calibrate camera: {} of {} views, {} corners",
        env!("CARGO_PKG_VERSION"),
        calibration.views.iter().filter(|v| v.view_used).count(),
        given,
        calibration.num_points
    );
    let record = calibration.to_record(provenance);
    if let Some(dir) = &common.report {
        let spec = uncertainty_spec(&calibration, common.uncertainty_distance)?;
        let data = calibration
            .report_data("camera", &views, Some(spec))
            .map_err(|e| anyhow::Error::from(e).context("report"))
            .job_failed()?;
        outputs.create_folder(dir).bad_input()?;
        for p in write_report(dir, &data, common.out.force)
            .map_err(anyhow::Error::from)
            .bad_input()?
        {
            outputs.wrote(&p);
        }
    }
    if let Some(o) = &common.out.output {
        write_camera(&record, o, common.out.force)?;
        outputs.wrote(o);
    }
    if let Some(prefix) = &common.ros {
        RosCameraInfo::mono(view_name(prefix), &record.model)
            .write_yaml(ros_path(prefix, ""), common.out.force)
            .map_err(anyhow::Error::from)
            .bad_input()?;
        outputs.wrote(&ros_path(prefix, ""));
    }
    outputs.keep();
    let summary = CameraSummary {
        views_used: calibration.views.iter().filter(|v| v.view_used).count(),
        views_given: given,
        points: calibration.num_points,
        intrinsics: intrinsics_out(&record),
        dropped: calibration
            .dropped
            .iter()
            .map(|d| DroppedOut {
                view: d.view.clone(),
                point_id: d.point_id,
                reason: format!("{:?}", d.reason),
            })
            .collect(),
    };
    if common.out.json {
        say!(
            "{}",
            serde_json::to_string(&summary).map_err(|e| Failure::Job(e.into()))?
        );
    } else {
        print_camera("camera", &summary.intrinsics);
        say!(
            "{} of {} views, {} corners; {} dropped as outliers",
            summary.views_used,
            summary.views_given,
            summary.points,
            summary.dropped.len()
        );
    }
    Ok(())
}

fn print_camera(name: &str, c: &IntrinsicsOut) {
    let s = c.sigma.as_ref();
    let pm = |v: f64, sd: Option<f64>| match sd {
        Some(sd) => format!("{v:.4} ± {sd:.4}"),
        None => format!("{v:.4}"),
    };
    if let Some(rms) = c.rms_px {
        say!("{name}: RMS {rms:.5} px");
    }
    say!(
        "{name}: fx {}  fy {}  cx {}  cy {}  skew {}",
        pm(c.fx, s.map(|s| s.fx)),
        pm(c.fy, s.map(|s| s.fy)),
        pm(c.cx, s.map(|s| s.cx)),
        pm(c.cy, s.map(|s| s.cy)),
        pm(c.skew, s.map(|s| s.skew)),
    );
    let names = ["k1", "k2", "p1", "p2", "k3"];
    let dist: Vec<String> = names
        .iter()
        .enumerate()
        .map(|(i, n)| format!("{n} {}", pm(c.dist[i], s.map(|s| s.dist[i]))))
        .collect();
    say!("{name}: {}", dist.join("  "));
}

#[derive(Serialize)]
struct StereoSummary {
    views_used: usize,
    views_given: usize,
    rms_px: Option<f64>,
    left: IntrinsicsOut,
    right: IntrinsicsOut,
    /// Rotation of right_from_left as a rotation vector (rad).
    r_rvec: [f64; 3],
    /// Rotation matrix of right_from_left, row-major.
    r: [[f64; 3]; 3],
    t: [f64; 3],
    sigma_r_rvec: Option<[f64; 3]>,
    sigma_t: Option<[f64; 3]>,
    epipolar_median_px: f64,
    epipolar_max_px: f64,
    /// The stored rectification's scaling and valid regions (absent with --no-rectify).
    rectification: Option<RectificationOut>,
}

/// What the summary says about the rectification.
#[derive(Serialize)]
struct RectificationOut {
    /// OpenCV's alpha it was scaled with.
    alpha: f64,
    /// Focal length of the rectified images (px).
    f: f64,
    /// Their common principal point (px).
    cx: f64,
    cy: f64,
    /// The rectangles `[x0, y0, x1, y1]` (px, pixel centres) of rectified pixels with a valid source, per image.
    valid_left: [f64; 4],
    valid_right: [f64; 4],
    /// Image corners (of 4) beyond each camera's distortion fold: they have no undistorted point.
    corners_beyond_fold: [usize; 2],
}

/// The image corners of a camera that do not undistort (beyond its distortion fold).
fn corners_beyond_fold(c: &CameraModel) -> usize {
    let (w, h) = (f64::from(c.width() - 1), f64::from(c.height() - 1));
    [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
        .iter()
        .filter(|(u, v)| c.undistort(&nalgebra::Point2::new(*u, *v)).is_err())
        .count()
}

fn rectification_out(r: &Rectification, alpha: f64) -> Result<RectificationOut, Failure> {
    let region = |side| -> Result<[f64; 4], Failure> {
        let v = r
            .valid_region(side)
            .map_err(|e| anyhow::Error::from(e).context("rectification"))
            .job_failed()?;
        Ok([v.x0, v.y0, v.x1, v.y1])
    };
    Ok(RectificationOut {
        alpha,
        f: r.new_k[(0, 0)],
        cx: r.new_k[(0, 2)],
        cy: r.new_k[(1, 2)],
        valid_left: region(Side::Left)?,
        valid_right: region(Side::Right)?,
        corners_beyond_fold: [corners_beyond_fold(&r.left), corners_beyond_fold(&r.right)],
    })
}

type StereoInput = (
    Vec<CalibrationView>,
    Vec<CalibrationView>,
    (u32, u32),
    usize,
);

fn stereo_views(args: &StereoCalibrationArgs) -> Result<StereoInput, Failure> {
    if let (Some(lp), Some(rp)) = (&args.left_points, &args.right_points) {
        let board = points_board(&args.common)?;
        let size = given_size(args.image_size.as_deref())?;
        let (lf, rf) = (read_points(lp, board, size)?, read_points(rp, board, size)?);
        let size = image_size_of(&lf, args.image_size.as_deref(), lp)?;
        let (lf, rf, note) = pair_by_name(lf, rf)?;
        if !note.is_empty() {
            eprintln!("note: {note}");
        }
        let (l, r) = (views_from_points(&lf), views_from_points(&rf));
        let n = l.len();
        return Ok((l, r, size, n));
    }
    if args.left.len() != args.right.len() {
        return Err(Failure::BadInput(anyhow!(
            "{} left images but {} right images: they pair up in order",
            args.left.len(),
            args.right.len()
        )));
    }
    let board = board_of(&args.common)?;
    let bar = progress(args.left.len(), "detecting");
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for (lp, rp) in args.left.iter().zip(&args.right) {
        left.push(detect(
            lp,
            &board,
            args.common.square,
            args.common.pixel_aspect,
        )?);
        right.push(detect(
            rp,
            &board,
            args.common.square,
            args.common.pixel_aspect,
        )?);
        bar.inc(1);
    }
    bar.finish_and_clear();
    let views = pair_views(left, right)
        .map_err(anyhow::Error::from)
        .bad_input()?;
    for p in &views.left_out {
        eprintln!(
            "{} / {}: {}, pair left out",
            p.left.display(),
            p.right.display(),
            p.reason
        );
    }
    Ok((views.left, views.right, views.image_size, views.pairs_given))
}

/// `lusar calibrate stereo`.
pub fn run_stereo(args: &StereoCalibrationArgs) -> Result<(), Failure> {
    let common = &args.common;
    if common.ros.is_some() && args.no_rectify {
        return Err(Failure::BadInput(anyhow!(
            "--ros needs the rectification (its R and P matrices); drop --no-rectify"
        )));
    }
    if !(0.0..=1.0).contains(&args.alpha) {
        return Err(Failure::BadInput(anyhow!(
            "--alpha must be in [0, 1] (0: only rectified pixels with a source, 1: every source pixel), got {}",
            args.alpha
        )));
    }
    let report_dirs: Vec<(PathBuf, bool, bool)> = common
        .report
        .iter()
        .flat_map(|d| {
            [
                (d.join("left"), false, true),
                (d.join("right"), false, true),
            ]
        })
        .collect();
    let mut outputs = check_outputs(common, &["_left", "_right"], &report_dirs)?;
    let mono = mono_options(common)?;
    let (left, right, (w, h), given) = stereo_views(args)?;
    let options = StereoOptions {
        fix_intrinsics: args.fix_intrinsics,
        ..StereoOptions::default()
    };
    let calibration: StereoCalibration =
        calibrate_stereo(&left, &right, w, h, &mono, &options).map_err(calibration_failure)?;
    let used = calibration.views.iter().filter(|v| v.used).count();
    let provenance = format!(
        "lusar {} calibrate stereo: {used} of {given} pairs",
        env!("CARGO_PKG_VERSION")
    );
    let record: CalibratedRig = calibration
        .to_record(
            provenance,
            (!args.no_rectify).then_some(RectifyScaling::Alpha(args.alpha)),
        )
        .map_err(|e| anyhow::Error::from(e).context("rectification"))
        .job_failed()?;
    if let Some(dir) = &common.report {
        let (l, r) = calibration
            .report_data("stereo", &left, &right)
            .map_err(|e| anyhow::Error::from(e).context("report"))
            .job_failed()?;
        for (data, sub) in [(l, "left"), (r, "right")] {
            outputs.create_folder(&dir.join(sub)).bad_input()?;
            for p in write_report(dir.join(sub), &data, common.out.force)
                .map_err(anyhow::Error::from)
                .bad_input()?
            {
                outputs.wrote(&p);
            }
        }
    }
    if let Some(o) = &common.out.output {
        output_format(o)?;
        record
            .write(o, common.out.force)
            .map_err(anyhow::Error::from)
            .bad_input()?;
        outputs.wrote(o);
    }
    if let Some(prefix) = &common.ros {
        let (l, r) = RosCameraInfo::stereo_pair(&record, "left", "right")
            .map_err(anyhow::Error::from)
            .job_failed()?;
        for (info, suffix) in [(l, "_left"), (r, "_right")] {
            info.write_yaml(ros_path(prefix, suffix), common.out.force)
                .map_err(anyhow::Error::from)
                .bad_input()?;
            outputs.wrote(&ros_path(prefix, suffix));
        }
    }
    outputs.keep();
    let rot = calibration.right_from_left.rotation.to_rotation_matrix();
    let m = rot.matrix();
    let rvec = calibration.right_from_left.rotation.scaled_axis();
    let t = calibration.right_from_left.translation.vector;
    let mut left_out = intrinsics_out(&record.left);
    let mut right_out = intrinsics_out(&record.right);
    left_out.rms_px = None;
    right_out.rms_px = None;
    let summary = StereoSummary {
        views_used: used,
        views_given: given,
        rms_px: record.rms_px,
        left: left_out,
        right: right_out,
        r_rvec: [rvec.x, rvec.y, rvec.z],
        r: [
            [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
        ],
        t: [t.x, t.y, t.z],
        sigma_r_rvec: record.pose_sigmas.map(|s| [s[0], s[1], s[2]]),
        sigma_t: record.pose_sigmas.map(|s| [s[3], s[4], s[5]]),
        epipolar_median_px: calibration.epipolar.median_px,
        epipolar_max_px: calibration.epipolar.max_px,
        rectification: record
            .rectification
            .as_ref()
            .map(|r| rectification_out(r, args.alpha))
            .transpose()?,
    };
    if let Some(r) = &summary.rectification {
        for (side, n) in ["left", "right"].iter().zip(r.corners_beyond_fold) {
            if n > 0 {
                eprintln!(
                    "note: {n} of the {side} image's corners lie beyond the fitted distortion's fold (no undistorted \
                     point); the rectification leaves them out"
                );
            }
        }
    }
    if common.out.json {
        say!(
            "{}",
            serde_json::to_string(&summary).map_err(|e| Failure::Job(e.into()))?
        );
    } else {
        if let Some(rms) = summary.rms_px {
            say!("stereo: RMS {rms:.5} px over {used} of {given} pairs");
        }
        print_camera("left", &summary.left);
        print_camera("right", &summary.right);
        let st = summary.sigma_t.unwrap_or([f64::NAN; 3]);
        let sr = summary.sigma_r_rvec.unwrap_or([f64::NAN; 3]);
        say!(
            "right_from_left: T [{:.5} ± {:.5}, {:.5} ± {:.5}, {:.5} ± {:.5}]",
            t.x,
            st[0],
            t.y,
            st[1],
            t.z,
            st[2]
        );
        say!(
            "right_from_left: rvec [{:.6} ± {:.6}, {:.6} ± {:.6}, {:.6} ± {:.6}] rad",
            rvec.x,
            sr[0],
            rvec.y,
            sr[1],
            rvec.z,
            sr[2]
        );
        say!(
            "epipolar distance: median {:.3} px, max {:.3} px",
            summary.epipolar_median_px,
            summary.epipolar_max_px
        );
        if let Some(r) = &summary.rectification {
            let rect =
                |v: [f64; 4]| format!("[{:.1}, {:.1}] x [{:.1}, {:.1}]", v[0], v[2], v[1], v[3]);
            say!(
                "rectification (alpha {}): f {:.2} px, principal point ({:.2}, {:.2}); valid region left {}, right {}",
                r.alpha,
                r.f,
                r.cx,
                r.cy,
                rect(r.valid_left),
                rect(r.valid_right)
            );
        }
    }
    Ok(())
}
