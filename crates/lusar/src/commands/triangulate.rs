//! `lusar triangulate`: triangulates corresponding pixels of a calibrated stereo rig.

use std::path::Path;

use lusar_geometry::stats::{mean_sd, median, rms as rms_of};
use lusar_geometry::triangulation::{Method, triangulate};
use lusar_geometry::view::View;
use nalgebra::Point2;
use serde::Serialize;

use crate::cli::{MethodArg, TriangulateArgs};
use crate::commands::parse_board;
use crate::failure::{BadInput, Failure, JobFailed};
use crate::io::{check_output, read_table, write_atomic};

#[derive(Serialize)]
struct PointOut {
    xyz: [f64; 3],
    /// Row-major 3x3 covariance (units²) for the given pixel sigma.
    covariance: [[f64; 3]; 3],
    reprojection_px: [f64; 2],
}

#[derive(Serialize)]
struct FrameOut {
    left: String,
    right: String,
    points: Vec<PointOut>,
    reprojection_rms_px: f64,
    /// Mean ± sd distance of neighbouring board corners (only with --board).
    neighbour_spacing: Option<[f64; 2]>,
}

#[derive(Serialize)]
struct Output {
    rig: String,
    method: &'static str,
    pixel_sigma_px: f64,
    baseline: f64,
    frames: Vec<FrameOut>,
    median_reprojection_px: f64,
    neighbour_spacing: Option<[f64; 2]>,
}

fn pixels(path: &Path) -> anyhow::Result<Vec<Point2<f64>>> {
    Ok(read_table(path, 2)?
        .into_iter()
        .map(|r| Point2::new(r[0], r[1]))
        .collect())
}

pub fn run(args: &TriangulateArgs) -> Result<(), Failure> {
    if let Some(o) = &args.out.output {
        check_output(o, args.out.force).bad_input()?;
    }
    if args.left.len() != args.right.len() {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "{} left files but {} right files: they must pair up",
            args.left.len(),
            args.right.len()
        )));
    }
    if !(args.sigma.is_finite() && args.sigma >= 0.0) {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "--sigma must be a non-negative number, got {}",
            args.sigma
        )));
    }
    let board = args
        .board
        .as_deref()
        .map(parse_board)
        .transpose()
        .bad_input()?;
    let rig = lusar_camera::formats::read_rig(&args.rig)
        .and_then(|r| r.stereo_rig())
        .bad_input()?;
    let (left_view, right_view) = (rig.left_view(), rig.right_view());
    let views: [&dyn View; 2] = [&left_view, &right_view];
    let method = match args.method {
        MethodArg::Linear => Method::Linear,
        MethodArg::Midpoint => Method::Midpoint,
        MethodArg::Refined => Method::Refined,
    };
    let mut frames = Vec::new();
    let mut all_rms = Vec::new();
    let mut all_spacing = Vec::new();
    for (lp, rp) in args.left.iter().zip(&args.right) {
        let l = pixels(lp).bad_input()?;
        let r = pixels(rp).bad_input()?;
        if l.len() != r.len() {
            return Err(Failure::BadInput(anyhow::anyhow!(
                "{} has {} points but {} has {}",
                lp.display(),
                l.len(),
                rp.display(),
                r.len()
            )));
        }
        if let Some((c, rows)) = board
            && l.len() != c * rows
        {
            return Err(Failure::BadInput(anyhow::anyhow!(
                "{}: {} points, but a {c}x{rows} board has {}",
                lp.display(),
                l.len(),
                c * rows
            )));
        }
        let mut pts = Vec::with_capacity(l.len());
        let mut out = Vec::with_capacity(l.len());
        for (i, (a, b)) in l.iter().zip(&r).enumerate() {
            let t = triangulate(&views, &[*a, *b], method, args.sigma)
                .map_err(|e| {
                    anyhow::anyhow!("{} / {}, point {}: {e}", lp.display(), rp.display(), i + 1)
                })
                .job_failed()?;
            let c = t.covariance;
            out.push(PointOut {
                xyz: [t.point.x, t.point.y, t.point.z],
                covariance: [
                    [c[(0, 0)], c[(0, 1)], c[(0, 2)]],
                    [c[(1, 0)], c[(1, 1)], c[(1, 2)]],
                    [c[(2, 0)], c[(2, 1)], c[(2, 2)]],
                ],
                reprojection_px: [t.reprojection_px[0], t.reprojection_px[1]],
            });
            pts.push(t.point);
        }
        let errs: Vec<f64> = out.iter().flat_map(|p| p.reprojection_px).collect();
        let rms = rms_of(&errs).unwrap_or(f64::NAN);
        all_rms.push(rms);
        let spacing = board.and_then(|(c, rows)| {
            let d = lusar_geometry::board::BoardSpec::new(c as u32, rows as u32)
                .ok()?
                .neighbour_distances(&pts)?;
            all_spacing.extend_from_slice(&d);
            mean_sd(&d).ok().map(|m| [m.mean, m.sd])
        });
        frames.push(FrameOut {
            left: lp.display().to_string(),
            right: rp.display().to_string(),
            points: out,
            reprojection_rms_px: rms,
            neighbour_spacing: spacing,
        });
    }
    let output = Output {
        rig: args.rig.display().to_string(),
        method: match method {
            Method::Linear => "linear",
            Method::Midpoint => "midpoint",
            Method::Refined => "refined",
        },
        pixel_sigma_px: args.sigma,
        baseline: rig.baseline(),
        median_reprojection_px: median(&all_rms).job_failed()?,
        neighbour_spacing: if all_spacing.is_empty() {
            None
        } else {
            mean_sd(&all_spacing).ok().map(|m| [m.mean, m.sd])
        },
        frames,
    };
    let json = serde_json::to_string_pretty(&output).job_failed()?;
    if let Some(o) = &args.out.output {
        write_atomic(o, json.as_bytes(), args.out.force).bad_input()?;
    }
    if args.out.json {
        let mut summary = serde_json::to_value(&output).job_failed()?;
        if let Some(frames) = summary.get_mut("frames").and_then(|f| f.as_array_mut()) {
            for f in frames {
                if let Some(obj) = f.as_object_mut() {
                    obj.remove("points");
                }
            }
        }
        say!("{}", serde_json::to_string_pretty(&summary).job_failed()?);
    } else {
        say!(
            "{} frames, {} method, baseline {:.4} (rig units)",
            output.frames.len(),
            output.method,
            output.baseline
        );
        say!(
            "{:<40} {:>8} {:>22}",
            "frame",
            "rms px",
            "neighbour spacing"
        );
        for f in &output.frames {
            let name = Path::new(&f.left)
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default();
            let sp = f
                .neighbour_spacing
                .map(|[m, s]| format!("{m:.4} ± {s:.4}"))
                .unwrap_or_default();
            say!("{name:<40} {:>8.4} {sp:>22}", f.reprojection_rms_px);
        }
        if let Some([m, s]) = output.neighbour_spacing {
            say!(
                "all frames: neighbour spacing {m:.4} ± {s:.4}, median reprojection RMS {:.4} px",
                output.median_reprojection_px
            );
        }
    }
    Ok(())
}
