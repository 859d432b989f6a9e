//! The report's PNG charts (cargo feature `report`): see the parent module for the files and their layout.

use std::path::{Path, PathBuf};

use lusar_plot::{Bar, Chart, HeatMap, Marker, Series};

use super::CalibrationReportData;
use crate::error::{CameraError, Result};

/// Colour of rejected residuals (red: they are the ones to look at).
const OUTLIER_COLOUR: lusar_plot::Rgb = [214, 39, 40];
/// Colour of kept residuals.
const INLIER_COLOUR: lusar_plot::Rgb = [31, 119, 180];
/// Side of the square residual chart in pixels (square, so that du and dv are drawn at the same scale).
const RESIDUAL_CHART_PX: u32 = 700;

fn bad(dir: &Path, what: impl Into<String>, reason: impl Into<String>) -> CameraError {
    CameraError::BadRecord {
        path: dir.to_path_buf(),
        line: 0,
        what: what.into(),
        reason: reason.into(),
    }
}

impl CalibrationReportData {
    /// Checks that every view has one residual and one kept flag per corner, and at least one view (`dir` names
    /// the report in the error).
    fn check(&self, dir: &Path) -> Result<()> {
        if self.views.is_empty() {
            return Err(bad(dir, "views", "no view"));
        }
        for v in &self.views {
            let n = v.corners.len();
            if v.residuals.len() != n || v.kept.len() != n {
                return Err(bad(
                    dir,
                    format!("view '{}'", v.name),
                    format!(
                        "{n} corners, {} residuals, {} kept flags",
                        v.residuals.len(),
                        v.kept.len()
                    ),
                ));
            }
        }
        Ok(())
    }
}

fn plot_error(path: &Path, e: lusar_plot::PlotError) -> CameraError {
    match e {
        lusar_plot::PlotError::Exists { path } => CameraError::FileExists { path },
        // The plotter's cause alone: its own text names the path again.
        lusar_plot::PlotError::Io { path, source } => CameraError::Write { path, source },
        other => CameraError::Write {
            path: path.to_path_buf(),
            source: crate::error::Cause::new(other),
        },
    }
}

/// Writes the report's PNGs into `dir` (created if missing) and returns their paths. Refuses to replace existing
/// files unless `overwrite`; each file is written atomically.
pub fn write_report(
    dir: impl AsRef<Path>,
    data: &CalibrationReportData,
    overwrite: bool,
) -> Result<Vec<PathBuf>> {
    let dir = dir.as_ref();
    data.check(dir)?;
    std::fs::create_dir_all(dir).map_err(|e| CameraError::Write {
        path: dir.to_path_buf(),
        source: crate::error::Cause::new(e),
    })?;
    let mut written = Vec::new();
    let mut save = |name: &str,
                    img: std::result::Result<lusar_plot::RgbImage, lusar_plot::PlotError>|
     -> Result<()> {
        let path = dir.join(name);
        let img = img.map_err(|e| plot_error(&path, e))?;
        lusar_plot::write_png(&path, &img, overwrite).map_err(|e| plot_error(&path, e))?;
        written.push(path);
        Ok(())
    };
    let t = |s: &str| {
        if data.title.is_empty() {
            s.to_string()
        } else {
            format!("{}: {s}", data.title)
        }
    };

    // Residuals
    let (mut kept, mut rejected) = (Vec::new(), Vec::new());
    for v in &data.views {
        for (r, k) in v.residuals.iter().zip(&v.kept) {
            if *k { kept.push(*r) } else { rejected.push(*r) }
        }
    }
    let n_rej = rejected.len();
    let series = vec![
        Series::points(format!("kept ({})", kept.len()), kept).with_colour(INLIER_COLOUR),
        Series::points(format!("rejected ({n_rej})"), rejected)
            .with_colour(OUTLIER_COLOUR)
            .with_marker(Marker::Cross),
    ];
    let chart = Chart::new(
        t(&format!("residuals, RMS {:.3} px", data.overall_rms_px())),
        "du (px)",
        "dv (px)",
    )
    .with_size(RESIDUAL_CHART_PX, RESIDUAL_CHART_PX);
    save(
        super::RESIDUALS_FILE,
        lusar_plot::scatter(&chart, &series, true),
    )?;

    // Per-view RMS
    let rms = data.view_rms_px();
    let bars: Vec<Bar> = data
        .views
        .iter()
        .zip(&rms)
        .map(|(v, r)| Bar::new(v.name.clone(), if r.is_finite() { *r } else { 0.0 }))
        .collect();
    let overall = data.overall_rms_px();
    save(
        super::VIEW_RMS_FILE,
        lusar_plot::bar_chart(
            &Chart::new(t("RMS per view (kept corners)"), "view", "RMS (px)"),
            &bars,
            overall.is_finite().then_some(overall),
        ),
    )?;

    // Coverage
    let series: Vec<Series> = data
        .views
        .iter()
        .map(|v| Series::points(String::new(), v.corners.clone()))
        .collect();
    let (w, h) = data.image_size;
    save(
        super::COVERAGE_FILE,
        lusar_plot::coverage(
            &Chart::new(
                t(&format!("corner coverage ({} views)", data.views.len())),
                "u (px)",
                "v (px)",
            ),
            w,
            h,
            &series,
        ),
    )?;

    // Uncertainty
    if let Some(g) = &data.uncertainty {
        let map = HeatMap {
            cols: g.cols,
            rows: g.rows,
            values: g.values_px.clone(),
            x_range: [-0.5, f64::from(w) - 0.5],
            y_range: [-0.5, f64::from(h) - 0.5],
            image_axes: true,
            colour_bar_label: "projection uncertainty (px)".into(),
            value_range: None,
        };
        save(
            super::UNCERTAINTY_FILE,
            lusar_plot::heat_map(
                &Chart::new(t("projection uncertainty"), "u (px)", "v (px)"),
                &map,
            ),
        )?;
    }

    // Epipolar errors
    if let Some(e) = &data.epipolar_errors_px {
        let mut sorted: Vec<f64> = e.clone();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len().max(1) as f64;
        let pts: Vec<[f64; 2]> = sorted
            .iter()
            .enumerate()
            .map(|(i, v)| [*v, (i as f64 + 1.0) / n])
            .collect();
        save(
            super::EPIPOLAR_FILE,
            lusar_plot::line_plot(
                &Chart::new(
                    t("epipolar errors (cumulative)"),
                    "symmetric epipolar distance (px)",
                    "fraction of points",
                ),
                &[Series::line("", pts)],
            ),
        )?;
    }
    Ok(written)
}
