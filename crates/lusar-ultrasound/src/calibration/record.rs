//! The ultrasound calibration record: what `lusar calibrate ultrasound -o` writes and later stages read (the
//! reconstruction, the overlay, the experiments): `probe_from_image` and the spacing with their covariance, the
//! metrics, and the frames used and skipped.
//!
//! ## File (`"format": "lusar-us-calibration"`, version 1)
//! JSON object: `format`, `version`, `units`, `conventions` (for people; not read), then
//! - `probe_from_image` (row-major 4x4, rigid: image-plane mm `(sx·x, sy·y, 0)` to probe mm),
//!   `spacing_mm_per_px` `[sx, sy]`, `image_to_probe` (PLUS's `ImageToProbe`, pixels to probe mm, row-major: the
//!   first two columns carry the spacing, the third their mean; [`super::UsCalibration::image_to_probe`]);
//! - `covariance` (8x8 row-major over `[rx, ry, rz, tx, ty, tz, sx, sy]`, rad², mm², (mm/px)²; rows and columns of
//!   fixed parameters are zero), and the standard deviations `sd_rotation_deg`, `sd_translation_mm`,
//!   `sd_spacing_mm_per_px` taken from its diagonal;
//! - `scale_model` (`"known"`, `"isotropic"`, `"anisotropic"`), `objective` (`"pre3d"`, `"in-plane"`, `"linear"`),
//!   `solver` (the least-squares summary, text, without its wall-clock time so that the same inputs give the same
//!   bytes);
//! - `plus_config`, `phantom` (the files used; `phantom` null when the device set's definition was used);
//! - `calibration_frames` and `validation_frames` (null without a validation sequence): `file`, `frames` (in the
//!   sequence), `used` (count), `used_frames` (their indices), `skipped` (`[index, reason]` pairs; every frame is
//!   used or skipped);
//! - `outliers_rejected` and `outlier_points` (`[frame, pattern]` of each middle-wire point the k-sigma rejection
//!   removed);
//! - `calibration_error`, `validation_error`, `closed_form_validation_error` (PRE3D: `mean_mm`, `sd_mm`,
//!   `trimmed_mean_95_mm` as PLUS reports it, `max_mm`, `points`), `in_plane_error` (per wire: `pattern`, `wire`,
//!   `mean_px`, `sd_px`, `n`), `reproducibility_mm` (image corners TL, TR, BR, BL and centre, or null).
//! - optional (absent in files written before them; still version 1): `segmentation` (the settings used, what
//!   the tuning changed and the rejections by rule, [`super::segmentation_record`]) and `quality_warnings` (the
//!   quality gates, [`crate::quality`], a result failed and was kept past with `--accept`).
//!
//! ## Exactness and checks
//! Matrices are kept as the rows written and numbers are written in their shortest round-trip form, so write →
//! read gives an equal record and write → read → write the same bytes. The reader and the writer check a rigid
//! `probe_from_image` (last row `0 0 0 1`), an `image_to_probe` that agrees with it and the spacing, a positive
//! spacing, a finite symmetric covariance, finite non-negative metrics and consistent frame counts.

use std::path::Path;

use lusar_geometry::transform::{from_row_major, to_row_major};
use nalgebra::{Isometry3, SMatrix};
use serde::{Deserialize, Serialize};

use super::segmentation_record::SegmentationRecord;
use super::{ScaleModel, UsCalibration};
use crate::error::{Result, UltrasoundError, record_error as bad, record_file_error};
use crate::pipeline::{CalibrationReport, ErrorSummary, Objective, Observations, PipelineOptions};
use lusar_io::record::{Record, RecordError};

/// `format` of an ultrasound calibration file.
pub const US_CALIBRATION_FORMAT: &str = "lusar-us-calibration";
/// The version this crate reads and writes.
pub const US_CALIBRATION_VERSION: u32 = 1;
/// `units` written into the file.
pub const US_CALIBRATION_UNITS: &str = "mm, radians inside the covariance, degrees where a name ends in _deg; \
spacing mm/pixel; in-plane errors pixels";
/// `conventions` written into the file.
pub const US_CALIBRATION_CONVENTIONS: &str = "lusar: a_from_b maps b coordinates to a; pixels (0,0) = centre of \
the first pixel, x = column, y = row; matrices row-major; probe_from_image maps image-plane mm (sx x, sy y, 0) to \
probe mm; image_to_probe (PLUS ImageToProbe) maps pixels (x, y, 0, 1) to probe mm; covariance over [rx, ry, rz, tx, \
ty, tz, sx, sy] (rotation vector of probe_from_image, its translation, the spacing)";

/// Largest difference between `image_to_probe` and the product of `probe_from_image` and the spacing, relative to
/// the element's size (plus one): both come from the same numbers, so anything beyond rounding is an edit.
pub(crate) const IMAGE_TO_PROBE_TOLERANCE: f64 = 1e-9;
/// Largest `|C - Cᵀ|` element of the covariance, relative to its largest element: `(JᵀJ)⁻¹` is symmetric to
/// rounding (~1e-16 relative), so 1e-9 only catches an edited or transposed element.
pub const COVARIANCE_SYMMETRY_TOLERANCE: f64 = 1e-9;

const WHAT: &str = "ultrasound calibration";

/// PRE3D statistics (mm) of a point set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorRecord {
    /// Mean over all points.
    pub mean_mm: f64,
    /// Sample standard deviation.
    pub sd_mm: f64,
    /// Mean of the lowest 95 % (PLUS's figure).
    pub trimmed_mean_95_mm: f64,
    /// Largest error.
    pub max_mm: f64,
    /// Points counted.
    pub points: usize,
}

impl From<&ErrorSummary> for ErrorRecord {
    fn from(e: &ErrorSummary) -> Self {
        ErrorRecord {
            mean_mm: e.all.mean,
            sd_mm: e.all.sd,
            trimmed_mean_95_mm: e.trimmed_mean,
            max_mm: e.max,
            points: e.all.n,
        }
    }
}

/// The frames of one sequence: used, or skipped with the reason.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FramesRecord {
    /// The sequence file.
    pub file: String,
    /// Frames in the sequence.
    pub frames: usize,
    /// Frames used (`used_frames.len()`).
    pub used: usize,
    /// Indices of the frames used.
    pub used_frames: Vec<usize>,
    /// Skipped frames: `(index, reason)` (segmentation failed, a transform is INVALID, ...).
    pub skipped: Vec<(usize, String)>,
}

impl FramesRecord {
    /// The record of a sequence's observations.
    pub fn new(file: impl Into<String>, o: &Observations) -> Self {
        FramesRecord {
            file: file.into(),
            frames: o.frames,
            used: o.used_frames,
            used_frames: o.echoes.iter().map(|e| e.frame).collect(),
            skipped: o.skipped.clone(),
        }
    }
}

/// In-plane error statistics of one wire (pixels).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WireErrorRecord {
    /// Pattern index.
    pub pattern: usize,
    /// Wire index in the pattern.
    pub wire: usize,
    /// Mean error (x, y).
    pub mean_px: [f64; 2],
    /// Sample standard deviation of x and y.
    pub sd_px: [f64; 2],
    /// Echoes counted.
    pub n: usize,
}

/// The files a calibration was computed from, as they are to be named in its record.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct CalibrationSources {
    /// The PLUS device set.
    pub plus_config: String,
    /// The phantom TOML that replaced the device set's definition, if any.
    pub phantom: Option<String>,
    /// The calibration sequence.
    pub calibration: String,
    /// The validation sequence, if any.
    pub validation: Option<String>,
}

/// An ultrasound calibration with its uncertainty, metrics and frames (see the module documentation).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UsCalibrationRecord {
    /// Row-major 4x4 of the rigid `probe_from_image` (image-plane mm to probe mm).
    pub probe_from_image: [[f64; 4]; 4],
    /// Pixel spacing `[sx, sy]` (mm per pixel along columns and rows).
    pub spacing_mm_per_px: [f64; 2],
    /// PLUS's `ImageToProbe` (pixels to probe mm), row-major.
    pub image_to_probe: [[f64; 4]; 4],
    /// Standard deviations of `[rx, ry, rz]` (deg).
    pub sd_rotation_deg: [f64; 3],
    /// Standard deviations of `[tx, ty, tz]` (mm).
    pub sd_translation_mm: [f64; 3],
    /// Standard deviations of `[sx, sy]` (mm/px).
    pub sd_spacing_mm_per_px: [f64; 2],
    /// Covariance of `[rx, ry, rz, tx, ty, tz, sx, sy]` (rad², mm², (mm/px)²), row-major 8x8.
    pub covariance: [[f64; 8]; 8],
    /// The spacing model.
    #[serde(with = "scale_model_name")]
    pub scale_model: ScaleModel,
    /// What the refinement minimised.
    #[serde(with = "objective_name")]
    pub objective: Objective,
    /// The PLUS device-set file.
    pub plus_config: String,
    /// The phantom TOML used instead of the device set's definition, if any.
    pub phantom: Option<String>,
    /// The calibration sequence's frames.
    pub calibration_frames: FramesRecord,
    /// The validation sequence's frames, if one was given.
    pub validation_frames: Option<FramesRecord>,
    /// Middle-wire points removed by the outlier rejection.
    pub outliers_rejected: usize,
    /// `[frame, pattern]` of each removed point.
    pub outlier_points: Vec<[usize; 2]>,
    /// PRE3D on the kept calibration points.
    pub calibration_error: ErrorRecord,
    /// PRE3D on the validation points.
    pub validation_error: Option<ErrorRecord>,
    /// PRE3D of the closed-form (PLUS's linear) solution on the validation points.
    pub closed_form_validation_error: Option<ErrorRecord>,
    /// In-plane error per wire (validation frames, or calibration frames without validation).
    pub in_plane_error: Vec<WireErrorRecord>,
    /// Mean spread (mm) of the image corners TL, TR, BR, BL and the centre over calibrations of disjoint thirds of
    /// the calibration frames; `None` when a third is too small.
    pub reproducibility_mm: Option<[f64; 5]>,
    /// The solver's summary.
    pub solver: String,
    /// The segmentation's settings, tuning and rejections ([`super::segmentation_record`]); absent in files
    /// written before it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segmentation: Option<SegmentationRecord>,
    /// The quality gates ([`crate::quality`]) the result failed and was kept past (`--accept`); absent when it
    /// passed them all.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub quality_warnings: Vec<String>,
}

fn check_non_negative(values: &[f64], source: &Path, field: &str) -> Result<()> {
    match values.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
        Some(v) => Err(bad(
            source,
            format!("{field} must be finite and >= 0, got {v}"),
        )),
        None => Ok(()),
    }
}

fn check_errors(e: &ErrorRecord, source: &Path, field: &str) -> Result<()> {
    check_non_negative(
        &[e.mean_mm, e.sd_mm, e.trimmed_mean_95_mm, e.max_mm],
        source,
        field,
    )
}

fn check_frames(f: &FramesRecord, source: &Path, field: &str) -> Result<()> {
    if f.used != f.used_frames.len() {
        return Err(bad(
            source,
            format!(
                "{field}: used is {} but {} frames are listed",
                f.used,
                f.used_frames.len()
            ),
        ));
    }
    if f.used + f.skipped.len() != f.frames {
        return Err(bad(
            source,
            format!(
                "{field}: {} used and {} skipped frames, but the sequence has {}",
                f.used,
                f.skipped.len(),
                f.frames
            ),
        ));
    }
    let mut seen = vec![false; f.frames];
    for i in f.used_frames.iter().chain(f.skipped.iter().map(|s| &s.0)) {
        match seen.get_mut(*i) {
            Some(s) if !*s => *s = true,
            Some(_) => {
                return Err(bad(source, format!("{field}: frame {i} is listed twice")));
            }
            None => {
                return Err(bad(
                    source,
                    format!("{field}: frame {i} is past the {} frames", f.frames),
                ));
            }
        }
    }
    Ok(())
}

impl UsCalibrationRecord {
    /// The record of a pipeline report (`crate::pipeline::calibrate`), computed with `options` from the files
    /// `sources`.
    pub fn from_report(
        report: &CalibrationReport,
        options: &PipelineOptions,
        sources: &CalibrationSources,
    ) -> Self {
        let c = &report.refined.calibration;
        let m = c.image_to_probe();
        let sd = report.refined.std_devs();
        let cov = &report.refined.covariance;
        let outlier_points: Vec<[usize; 2]> = report
            .calibration
            .points
            .iter()
            .zip(&report.kept)
            .filter(|(_, k)| !**k)
            .map(|(p, _)| [p.frame, p.pattern])
            .collect();
        UsCalibrationRecord {
            probe_from_image: to_row_major(&c.probe_from_image),
            spacing_mm_per_px: c.spacing_mm,
            image_to_probe: std::array::from_fn(|r| std::array::from_fn(|k| m[(r, k)])),
            sd_rotation_deg: [sd[0].to_degrees(), sd[1].to_degrees(), sd[2].to_degrees()],
            sd_translation_mm: [sd[3], sd[4], sd[5]],
            sd_spacing_mm_per_px: [sd[6], sd[7]],
            covariance: std::array::from_fn(|r| {
                std::array::from_fn(|k| cov.get((r, k)).copied().unwrap_or(0.0))
            }),
            scale_model: options.scale_model,
            objective: options.objective,
            plus_config: sources.plus_config.clone(),
            phantom: sources.phantom.clone(),
            calibration_frames: FramesRecord::new(&sources.calibration, &report.calibration),
            validation_frames: report
                .validation
                .as_ref()
                .map(|o| FramesRecord::new(sources.validation.clone().unwrap_or_default(), o)),
            outliers_rejected: outlier_points.len(),
            outlier_points,
            calibration_error: (&report.calibration_error).into(),
            validation_error: report.validation_error.as_ref().map(Into::into),
            closed_form_validation_error: report
                .closed_form_validation_error
                .as_ref()
                .map(Into::into),
            in_plane_error: report
                .in_plane
                .iter()
                .map(|w| WireErrorRecord {
                    pattern: w.pattern,
                    wire: w.wire,
                    mean_px: [w.mean_px.x, w.mean_px.y],
                    sd_px: [w.sd_px.x, w.sd_px.y],
                    n: w.n,
                })
                .collect(),
            reproducibility_mm: report.reproducibility.as_ref().map(|r| r.spread_mm),
            solver: report.refined.summary.text_without_time(),
            segmentation: Some(SegmentationRecord::from_report(report)),
            quality_warnings: Vec::new(),
        }
    }

    /// `probe_from_image` as a transform; an error when the matrix is not rigid.
    pub fn probe_from_image_isometry(&self) -> Result<Isometry3<f64>> {
        rigid(&self.probe_from_image, Path::new(WHAT))
    }

    /// The calibration (`probe_from_image` and the spacing).
    pub fn calibration(&self) -> Result<UsCalibration> {
        Ok(UsCalibration {
            probe_from_image: self.probe_from_image_isometry()?,
            spacing_mm: self.spacing_mm_per_px,
        })
    }

    /// The covariance as a matrix.
    pub fn covariance_matrix(&self) -> SMatrix<f64, 8, 8> {
        SMatrix::from_fn(|r, k| self.covariance[r][k])
    }

    /// Checks the record (see the module documentation); `source` names it in errors.
    pub fn validate(&self, source: &Path) -> Result<()> {
        let p = &self.probe_from_image;
        rigid(p, source)?;
        let [sx, sy] = self.spacing_mm_per_px;
        if !(sx.is_finite() && sy.is_finite() && sx > 0.0 && sy > 0.0) {
            return Err(bad(
                source,
                format!("spacing_mm_per_px must be positive, got [{sx}, {sy}]"),
            ));
        }
        let scale = [sx, sy, 0.5 * (sx + sy), 1.0];
        for (r, (p_row, m_row)) in p.iter().zip(&self.image_to_probe).enumerate() {
            for (c, ((pv, got), sc)) in p_row.iter().zip(m_row).zip(scale).enumerate() {
                let expected = if r < 3 { pv * sc } else { *pv };
                if !((got - expected).abs() <= IMAGE_TO_PROBE_TOLERANCE * (1.0 + expected.abs())) {
                    return Err(bad(
                        source,
                        format!(
                            "image_to_probe[{r}][{c}] = {got} disagrees with probe_from_image and the spacing \
                             ({expected})"
                        ),
                    ));
                }
            }
        }
        let cov = &self.covariance;
        if cov.iter().flatten().any(|v| !v.is_finite()) {
            return Err(bad(source, "covariance: non-finite element".into()));
        }
        let big = cov.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        for (r, row) in cov.iter().enumerate() {
            if row[r] < 0.0 {
                return Err(bad(
                    source,
                    format!("covariance: negative variance {} at [{r}][{r}]", row[r]),
                ));
            }
            for (c, v) in row.iter().enumerate().skip(r + 1) {
                let w = cov[c][r];
                if (v - w).abs() > COVARIANCE_SYMMETRY_TOLERANCE * big {
                    return Err(bad(
                        source,
                        format!("covariance: not symmetric: [{r}][{c}] = {v}, [{c}][{r}] = {w}"),
                    ));
                }
            }
        }
        check_non_negative(&self.sd_rotation_deg, source, "sd_rotation_deg")?;
        check_non_negative(&self.sd_translation_mm, source, "sd_translation_mm")?;
        check_non_negative(&self.sd_spacing_mm_per_px, source, "sd_spacing_mm_per_px")?;
        check_frames(&self.calibration_frames, source, "calibration_frames")?;
        if let Some(v) = &self.validation_frames {
            check_frames(v, source, "validation_frames")?;
        }
        if self.outliers_rejected != self.outlier_points.len() {
            return Err(bad(
                source,
                format!(
                    "outliers_rejected is {} but {} outlier points are listed",
                    self.outliers_rejected,
                    self.outlier_points.len()
                ),
            ));
        }
        check_errors(&self.calibration_error, source, "calibration_error")?;
        for (e, field) in [
            (&self.validation_error, "validation_error"),
            (
                &self.closed_form_validation_error,
                "closed_form_validation_error",
            ),
        ] {
            if let Some(e) = e {
                check_errors(e, source, field)?;
            }
        }
        for w in &self.in_plane_error {
            if w.mean_px.iter().any(|v| !v.is_finite()) {
                return Err(bad(
                    source,
                    format!(
                        "in_plane_error of pattern {} wire {}: non-finite mean",
                        w.pattern, w.wire
                    ),
                ));
            }
            check_non_negative(&w.sd_px, source, "in_plane_error sd_px")?;
        }
        if let Some(r) = &self.reproducibility_mm {
            check_non_negative(r, source, "reproducibility_mm")?;
        }
        Ok(())
    }

    /// The record as the file's JSON text (see the module documentation); refuses an invalid record.
    pub fn to_json_string(&self) -> Result<String> {
        Record::to_json_string(self)
    }

    /// Reads the record from JSON text; `source` names it in errors.
    pub fn from_json_str(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        <Self as Record>::from_json_str(text, source.as_ref())
    }
}

impl Record for UsCalibrationRecord {
    const FORMAT: &'static str = US_CALIBRATION_FORMAT;
    const VERSION: u32 = US_CALIBRATION_VERSION;
    const UNITS: &'static str = US_CALIBRATION_UNITS;
    const CONVENTIONS: &'static str = US_CALIBRATION_CONVENTIONS;
    const WHAT: &'static str = WHAT;
    type Error = UltrasoundError;
    type Body<'a> = &'a Self;
    type Parsed = Self;

    fn body(&self) -> &Self {
        self
    }
    fn from_parsed(parsed: Self, _source: &Path) -> Result<Self> {
        Ok(parsed)
    }
    fn validate(&self, source: &Path) -> Result<()> {
        UsCalibrationRecord::validate(self, source)
    }
    fn file_error(source: &Path, error: RecordError) -> UltrasoundError {
        record_file_error(source, WHAT, error)
    }
}

fn rigid(rows: &[[f64; 4]; 4], source: &Path) -> Result<Isometry3<f64>> {
    if rows[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(bad(
            source,
            format!(
                "probe_from_image: last row must be [0, 0, 0, 1], got {:?}",
                rows[3]
            ),
        ));
    }
    from_row_major(rows).map_err(|e| UltrasoundError::Record {
        path: source.to_path_buf(),
        message: "probe_from_image is not a rigid transform".into(),
        source: Some(e),
    })
}

/// Writes an ultrasound calibration record atomically; an existing file is replaced only if `overwrite`.
pub fn write_us_calibration(
    path: impl AsRef<Path>,
    record: &UsCalibrationRecord,
    overwrite: bool,
) -> Result<()> {
    record.write_file(path.as_ref(), overwrite)
}

/// Reads an ultrasound calibration record file (checks as in the module documentation).
pub fn read_us_calibration(path: impl AsRef<Path>) -> Result<UsCalibrationRecord> {
    UsCalibrationRecord::read_file(path.as_ref())
}

/// `scale_model` as the file's words.
mod scale_model_name {
    use serde::{Deserialize, Deserializer, Serializer};

    use crate::calibration::ScaleModel;

    pub fn serialize<S: Serializer>(v: &ScaleModel, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(match v {
            ScaleModel::Known => "known",
            ScaleModel::Isotropic => "isotropic",
            ScaleModel::Anisotropic => "anisotropic",
        })
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<ScaleModel, D::Error> {
        match String::deserialize(d)?.as_str() {
            "known" => Ok(ScaleModel::Known),
            "isotropic" => Ok(ScaleModel::Isotropic),
            "anisotropic" => Ok(ScaleModel::Anisotropic),
            other => Err(serde::de::Error::custom(format!(
                "scale_model {other:?} is not \"known\", \"isotropic\" or \"anisotropic\""
            ))),
        }
    }
}

/// `objective` as the file's words.
mod objective_name {
    use serde::{Deserialize, Deserializer, Serializer};

    use crate::pipeline::Objective;

    pub fn serialize<S: Serializer>(v: &Objective, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(match v {
            Objective::Pre3d => "pre3d",
            Objective::InPlane => "in-plane",
            Objective::Linear => "linear",
        })
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Objective, D::Error> {
        match String::deserialize(d)?.as_str() {
            "pre3d" => Ok(Objective::Pre3d),
            "in-plane" => Ok(Objective::InPlane),
            "linear" => Ok(Objective::Linear),
            other => Err(serde::de::Error::custom(format!(
                "objective {other:?} is not \"pre3d\", \"in-plane\" or \"linear\""
            ))),
        }
    }
}
