//! Calibration reports: PNG charts of a calibration's residuals, per-view errors, corner coverage and projection
//! uncertainty (after mrcal's reports: the residuals and where the data lies, not one RMS number).
//!
//! The input is a plain [`CalibrationReportData`], filled from any solver's results
//! (`MonoCalibration::report_data`, `StereoCalibration::report_data`). With the cargo feature `report` (off by
//! default, so that a crate needing only the camera model does not compile the plotting stack), `write_report`
//! writes, into a directory:
//!
//! | file | chart |
//! | --- | --- |
//! | `residuals.png` | every residual `(du, dv)` in px, kept ones as dots, rejected ones (outliers) as red crosses, equal axes |
//! | `view_rms.png` | RMS of the kept residuals per view (bars), the overall RMS as a line |
//! | `coverage.png` | every view's corners over the image rectangle, one colour per view |
//! | `uncertainty.png` | (if given) the projection uncertainty in px across the image, viridis with a colour bar |
//! | `epipolar.png` | (if given) the stereo epipolar errors in px, sorted (a cumulative view) |
//!
//! Residuals are `observed - predicted` in pixels. Image coordinates: `(0, 0)` the centre of the top-left pixel,
//! y down; the uncertainty grid covers `[-0.5, w - 0.5] x [-0.5, h - 0.5]`, row 0 at the top.

/// File of the residual scatter.
pub const RESIDUALS_FILE: &str = "residuals.png";
/// File of the per-view RMS bars.
pub const VIEW_RMS_FILE: &str = "view_rms.png";
/// File of the corner coverage.
pub const COVERAGE_FILE: &str = "coverage.png";
/// File of the projection-uncertainty map (written when the data has one).
pub const UNCERTAINTY_FILE: &str = "uncertainty.png";
/// File of the epipolar errors (written when the data has them).
pub const EPIPOLAR_FILE: &str = "epipolar.png";

/// The files a report writes, in order, for data with or without an uncertainty map and epipolar errors: a caller
/// can check every output before it computes anything.
pub fn report_file_names(uncertainty: bool, epipolar: bool) -> Vec<&'static str> {
    let mut names = vec![RESIDUALS_FILE, VIEW_RMS_FILE, COVERAGE_FILE];
    if uncertainty {
        names.push(UNCERTAINTY_FILE);
    }
    if epipolar {
        names.push(EPIPOLAR_FILE);
    }
    names
}

#[cfg(feature = "report")]
mod png;
#[cfg(feature = "report")]
pub use png::write_report;

/// One view's corners and residuals.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportView {
    /// View name (image file stem).
    pub name: String,
    /// Observed corner pixels.
    pub corners: Vec<[f64; 2]>,
    /// Residuals `observed - predicted` in px, one per corner.
    pub residuals: Vec<[f64; 2]>,
    /// Whether each corner was kept by the solver (false: rejected as an outlier).
    pub kept: Vec<bool>,
}

/// A grid of projection-uncertainty values (px) over the image; see the module documentation for its layout.
#[derive(Debug, Clone, PartialEq)]
pub struct UncertaintyGrid {
    /// Cells across the image.
    pub cols: usize,
    /// Cells down the image.
    pub rows: usize,
    /// `rows * cols` values in px, row-major, row 0 at the top (non-finite: no value).
    pub values_px: Vec<f64>,
}

/// What a report shows.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationReportData {
    /// Title prefix of every chart (e.g. the camera's name).
    pub title: String,
    /// `(width, height)` of the images in px.
    pub image_size: (u32, u32),
    /// The views.
    pub views: Vec<ReportView>,
    /// Projection uncertainty across the image, if computed.
    pub uncertainty: Option<UncertaintyGrid>,
    /// Symmetric epipolar distances (px) of stereo correspondences, if a rig.
    pub epipolar_errors_px: Option<Vec<f64>>,
}

impl CalibrationReportData {
    /// RMS (px) of each view's kept residuals (NaN for a view with none kept).
    pub fn view_rms_px(&self) -> Vec<f64> {
        self.views
            .iter()
            .map(|v| {
                let (sum, n) = v
                    .residuals
                    .iter()
                    .zip(&v.kept)
                    .filter(|(_, k)| **k)
                    .fold((0.0, 0usize), |(s, n), (r, _)| {
                        (s + r[0] * r[0] + r[1] * r[1], n + 1)
                    });
                if n == 0 {
                    f64::NAN
                } else {
                    (sum / n as f64).sqrt()
                }
            })
            .collect()
    }

    /// RMS (px) of all kept residuals.
    pub fn overall_rms_px(&self) -> f64 {
        let (sum, n) = self
            .views
            .iter()
            .flat_map(|v| v.residuals.iter().zip(&v.kept))
            .filter(|(_, k)| **k)
            .fold((0.0, 0usize), |(s, n), (r, _)| {
                (s + r[0] * r[0] + r[1] * r[1], n + 1)
            });
        if n == 0 {
            f64::NAN
        } else {
            (sum / n as f64).sqrt()
        }
    }
}
