//! The point-reconstruction record: what `lusar reconstruct -o` writes and later stages (the experiments, the
//! overlay) read: per frame the target found in the ultrasound image and its camera-frame estimate with the
//! propagated covariance, and the statistics of the estimates (against a reference point when one is given).
//!
//! ## File (`"format": "lusar-point-reconstruction"`, version 1)
//! JSON object: `format`, `version`, `units`, `conventions` (for people; not read), then
//! - `sequence`, `tracking`, `calibration` (the files used; text), `front_surface_radius_mm` (the sphere radius
//!   added along the beam, or null), `elevation_sd_mm`;
//! - `frames`, one per sequence frame in order: `frame`, `status` (`"reconstructed"`, `"image-invalid"`,
//!   `"no-target"`, `"not-tracked"`), `reason` (null when reconstructed), `echo_px` and `target_px` (`[x, y]`, the
//!   echo and the front-surface-corrected target; null when no target), `target_covariance_px` (2x2 row-major),
//!   `camera_mm` (`[x, y, z]`, null unless reconstructed), `covariance_mm2` (3x3 row-major) and its three shares
//!   `covariance_from_pose_mm2`, `covariance_from_calibration_mm2`, `covariance_from_image_mm2`;
//! - `reconstructed` (count), `centroid_mm` and `precision_mm` (the paper's: mean distance from the centroid; null
//!   when fewer than one estimate);
//! - `reference` (null, or `point_mm` with `accuracy_mm` = |mean − reference| (the paper's), `mean_distance_mm`,
//!   `rms_distance_mm`, `max_distance_mm`, `mean_error_mm`, `rms_error_mm`, `sd_mm` per camera axis).
//!
//! ## Exactness and checks
//! Numbers are written in their shortest round-trip form, so write → read gives an equal record and write → read →
//! write the same bytes. The reader and the writer check: statuses consistent with the fields present, finite
//! values, symmetric covariances with non-negative diagonals, frames numbered 0, 1, 2, … and a count that matches.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{PointEstimate, PointStatus, point_statistics};
use crate::error::{Result, UltrasoundError, record_error as bad, record_file_error};
use lusar_io::record::{Record, RecordError};

/// `format` of a point-reconstruction file.
pub const RECONSTRUCTION_FORMAT: &str = "lusar-point-reconstruction";
/// The version this crate reads and writes.
pub const RECONSTRUCTION_VERSION: u32 = 1;
/// `units` written into the file.
pub const RECONSTRUCTION_UNITS: &str =
    "mm and mm² in the camera frame; pixels and px² in the ultrasound image";
/// `conventions` written into the file.
pub const RECONSTRUCTION_CONVENTIONS: &str = "camera = the tracking rig's left camera; camera_mm = camera_from_probe \
* probe_from_image * (sx x, sy y, 0); pixels (0,0) = centre of the first pixel, x = column, y = row (depth); \
matrices row-major; covariances first-order (pose, calibration and image shares add up to the total)";

/// Largest `|C - Cᵀ|` element of a covariance relative to its largest element: the propagated covariances are
/// symmetric to rounding (~1e-16 relative), so 1e-9 only catches an edited element.
pub(crate) const SYMMETRY_TOLERANCE: f64 = 1e-9;

const WHAT: &str = "point reconstruction";

/// One frame of the record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReconstructedFrame {
    /// 0-based frame index in the sequence.
    pub frame: usize,
    /// `reconstructed`, `image-invalid`, `no-target` or `not-tracked`.
    pub status: String,
    /// Why the frame gave no estimate (null when reconstructed).
    pub reason: Option<String>,
    /// The echo's position (px), before the front-surface correction.
    pub echo_px: Option<[f64; 2]>,
    /// The target's position (px), after it.
    pub target_px: Option<[f64; 2]>,
    /// Covariance of `target_px` (px², row-major).
    pub target_covariance_px: Option<[[f64; 2]; 2]>,
    /// The estimate in the camera frame (mm).
    pub camera_mm: Option<[f64; 3]>,
    /// Its covariance (mm², row-major).
    pub covariance_mm2: Option<[[f64; 3]; 3]>,
    /// The tracking's share of it.
    pub covariance_from_pose_mm2: Option<[[f64; 3]; 3]>,
    /// The ultrasound calibration's share.
    pub covariance_from_calibration_mm2: Option<[[f64; 3]; 3]>,
    /// The image point's share (segmentation and elevation).
    pub covariance_from_image_mm2: Option<[[f64; 3]; 3]>,
}

/// The statistics against a reference point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceStatistics {
    /// The reference (mm, camera frame).
    pub point_mm: [f64; 3],
    /// The paper's accuracy: |mean − reference| (mm).
    pub accuracy_mm: f64,
    /// Mean per-estimate distance from the reference (mm).
    pub mean_distance_mm: f64,
    /// RMS distance (mm).
    pub rms_distance_mm: f64,
    /// Largest distance (mm).
    pub max_distance_mm: f64,
    /// Mean error per camera axis (mm).
    pub mean_error_mm: [f64; 3],
    /// RMS error per camera axis (mm).
    pub rms_error_mm: [f64; 3],
    /// Sample standard deviation per camera axis (mm).
    pub sd_mm: [f64; 3],
}

/// A point reconstruction over a sequence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReconstructionRecord {
    /// The ultrasound sequence.
    pub sequence: String,
    /// The tracked pose sequence.
    pub tracking: String,
    /// The ultrasound calibration.
    pub calibration: String,
    /// The front-surface correction's radius (mm), null when off.
    pub front_surface_radius_mm: Option<f64>,
    /// The elevation standard deviation entered into each estimate (mm).
    pub elevation_sd_mm: f64,
    /// One entry per frame.
    pub frames: Vec<ReconstructedFrame>,
    /// Frames reconstructed.
    pub reconstructed: usize,
    /// Mean of the estimates (mm).
    pub centroid_mm: Option<[f64; 3]>,
    /// The paper's precision: mean distance from the centroid (mm).
    pub precision_mm: Option<f64>,
    /// Statistics against a reference point, when given.
    pub reference: Option<ReferenceStatistics>,
}

fn rows<const N: usize>(m: &nalgebra::SMatrix<f64, N, N>) -> [[f64; N]; N] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

fn status_word(s: &PointStatus) -> &'static str {
    match s {
        PointStatus::Reconstructed => "reconstructed",
        PointStatus::ImageInvalid => "image-invalid",
        PointStatus::NoTarget(_) => "no-target",
        PointStatus::NotTracked => "not-tracked",
    }
}

impl ReconstructedFrame {
    /// The record of one estimate.
    pub fn from_estimate(e: &PointEstimate) -> Self {
        let target = e.target.as_ref();
        let point = e.point.as_ref();
        Self {
            frame: e.frame,
            status: status_word(&e.status).into(),
            reason: (e.status != PointStatus::Reconstructed).then(|| e.status.to_string()),
            echo_px: target.map(|t| [t.echo_px.x, t.echo_px.y]),
            target_px: target.map(|t| [t.px.x, t.px.y]),
            target_covariance_px: target.map(|t| rows(&t.covariance_px)),
            camera_mm: point.map(|p| [p.camera_mm.x, p.camera_mm.y, p.camera_mm.z]),
            covariance_mm2: point.map(|p| rows(&p.covariance)),
            covariance_from_pose_mm2: point.map(|p| rows(&p.covariance_from_pose)),
            covariance_from_calibration_mm2: point.map(|p| rows(&p.covariance_from_calibration)),
            covariance_from_image_mm2: point.map(|p| rows(&p.covariance_from_image)),
        }
    }
}

/// The files a reconstruction came from, and its settings, for the record.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReconstructionSources {
    /// The ultrasound sequence.
    pub sequence: String,
    /// The tracked pose sequence.
    pub tracking: String,
    /// The ultrasound calibration.
    pub calibration: String,
    /// The front-surface correction's radius (mm), `None` when off.
    pub front_surface_radius_mm: Option<f64>,
    /// The elevation standard deviation entered into each estimate (mm).
    pub elevation_sd_mm: f64,
}

impl ReconstructionRecord {
    /// The record of a reconstruction, with the statistics against `reference` (camera frame, mm) when given.
    ///
    /// # Errors
    /// A non-finite estimate or reference.
    pub fn from_estimates(
        sources: ReconstructionSources,
        estimates: &[PointEstimate],
        reference: Option<nalgebra::Point3<f64>>,
    ) -> Result<Self> {
        let points: Vec<nalgebra::Point3<f64>> = estimates
            .iter()
            .filter_map(|e| e.point.as_ref().map(|p| p.camera_mm))
            .collect();
        let (centroid_mm, precision_mm) = if points.is_empty() {
            (None, None)
        } else {
            let c = lusar_geometry::stats::centroid(&points)?;
            (
                Some([c.x, c.y, c.z]),
                Some(lusar_geometry::stats::precision(&points)?),
            )
        };
        let reference = match reference {
            Some(r) if !points.is_empty() => {
                let s = point_statistics(&points, &r)?;
                Some(ReferenceStatistics {
                    point_mm: [r.x, r.y, r.z],
                    accuracy_mm: s.accuracy_mm,
                    mean_distance_mm: s.mean_distance_mm,
                    rms_distance_mm: s.rms_distance_mm,
                    max_distance_mm: s.max_distance_mm,
                    mean_error_mm: s.mean_error_mm.into(),
                    rms_error_mm: s.rms_error_mm.into(),
                    sd_mm: s.sd_mm.into(),
                })
            }
            _ => None,
        };
        Ok(Self {
            sequence: sources.sequence,
            tracking: sources.tracking,
            calibration: sources.calibration,
            front_surface_radius_mm: sources.front_surface_radius_mm,
            elevation_sd_mm: sources.elevation_sd_mm,
            frames: estimates
                .iter()
                .map(ReconstructedFrame::from_estimate)
                .collect(),
            reconstructed: points.len(),
            centroid_mm,
            precision_mm,
            reference,
        })
    }

    /// The camera-frame estimates of the reconstructed frames, in frame order.
    pub fn points(&self) -> Vec<nalgebra::Point3<f64>> {
        self.frames
            .iter()
            .filter_map(|f| f.camera_mm.map(nalgebra::Point3::from))
            .collect()
    }

    /// Checks the record (see the module documentation); `source` names it in errors.
    pub fn validate(&self, source: &Path) -> Result<()> {
        let finite = |v: &[f64], what: &str, frame: Option<usize>| -> Result<()> {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                let at = frame.map(|f| format!("frame {f}: ")).unwrap_or_default();
                Err(bad(source, format!("{at}{what} must be finite, got {v:?}")))
            }
        };
        let mut count = 0;
        for (i, f) in self.frames.iter().enumerate() {
            let at = |m: String| bad(source, format!("frame {}: {m}", f.frame));
            if f.frame != i {
                return Err(at(format!(
                    "frames must be numbered 0, 1, 2, …; entry {i} is frame {}",
                    f.frame
                )));
            }
            let reconstructed = match f.status.as_str() {
                "reconstructed" => true,
                "image-invalid" | "no-target" | "not-tracked" => false,
                other => return Err(at(format!("unknown status {other:?}"))),
            };
            if reconstructed != f.camera_mm.is_some()
                || reconstructed != f.covariance_mm2.is_some()
                || reconstructed == f.reason.is_some()
            {
                return Err(at(format!(
                    "status {:?} does not match the fields present (camera_mm, covariance_mm2, reason)",
                    f.status
                )));
            }
            if reconstructed && f.target_px.is_none() {
                return Err(at("a reconstructed frame needs its target_px".into()));
            }
            count += usize::from(reconstructed);
            for v in [f.echo_px, f.target_px].iter().flatten() {
                finite(v, "a pixel position", Some(f.frame))?;
            }
            if let Some(c) = &f.target_covariance_px {
                check_covariance(&c.concat(), 2, source, f.frame, "target_covariance_px")?;
            }
            if let Some(p) = &f.camera_mm {
                finite(p, "camera_mm", Some(f.frame))?;
            }
            for (c, what) in [
                (&f.covariance_mm2, "covariance_mm2"),
                (&f.covariance_from_pose_mm2, "covariance_from_pose_mm2"),
                (
                    &f.covariance_from_calibration_mm2,
                    "covariance_from_calibration_mm2",
                ),
                (&f.covariance_from_image_mm2, "covariance_from_image_mm2"),
            ] {
                if let Some(c) = c {
                    check_covariance(&c.concat(), 3, source, f.frame, what)?;
                }
            }
        }
        if count != self.reconstructed {
            return Err(bad(
                source,
                format!(
                    "reconstructed is {} but {count} frames have the status \"reconstructed\"",
                    self.reconstructed
                ),
            ));
        }
        if let Some(c) = &self.centroid_mm {
            finite(c, "centroid_mm", None)?;
        }
        if let Some(p) = self.precision_mm
            && !(p.is_finite() && p >= 0.0)
        {
            return Err(bad(
                source,
                format!("precision_mm must be finite and >= 0, got {p}"),
            ));
        }
        if let Some(r) = &self.reference {
            finite(&r.point_mm, "reference point_mm", None)?;
            let values = [
                r.accuracy_mm,
                r.mean_distance_mm,
                r.rms_distance_mm,
                r.max_distance_mm,
            ];
            if !values.iter().all(|v| v.is_finite() && *v >= 0.0) {
                return Err(bad(
                    source,
                    format!("reference distances must be finite and >= 0, got {values:?}"),
                ));
            }
            finite(&r.mean_error_mm, "reference mean_error_mm", None)?;
            finite(&r.rms_error_mm, "reference rms_error_mm", None)?;
            finite(&r.sd_mm, "reference sd_mm", None)?;
        }
        if let Some(r) = self.front_surface_radius_mm
            && !(r.is_finite() && r > 0.0)
        {
            return Err(bad(
                source,
                format!("front_surface_radius_mm must be positive, got {r}"),
            ));
        }
        if !(self.elevation_sd_mm.is_finite() && self.elevation_sd_mm >= 0.0) {
            return Err(bad(
                source,
                format!(
                    "elevation_sd_mm must be finite and >= 0, got {}",
                    self.elevation_sd_mm
                ),
            ));
        }
        Ok(())
    }

    /// The record as the file's JSON text; refuses an invalid record.
    pub fn to_json_string(&self) -> Result<String> {
        Record::to_json_string(self)
    }

    /// Reads the record from JSON text; `source` names it in errors.
    pub fn from_json_str(text: &str, source: impl AsRef<Path>) -> Result<Self> {
        <Self as Record>::from_json_str(text, source.as_ref())
    }
}

impl Record for ReconstructionRecord {
    const FORMAT: &'static str = RECONSTRUCTION_FORMAT;
    const VERSION: u32 = RECONSTRUCTION_VERSION;
    const UNITS: &'static str = RECONSTRUCTION_UNITS;
    const CONVENTIONS: &'static str = RECONSTRUCTION_CONVENTIONS;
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
        ReconstructionRecord::validate(self, source)
    }
    fn file_error(source: &Path, error: RecordError) -> UltrasoundError {
        record_file_error(source, WHAT, error)
    }
}

fn check_covariance(c: &[f64], n: usize, source: &Path, frame: usize, what: &str) -> Result<()> {
    let at = |m: String| bad(source, format!("frame {frame}: {what}: {m}"));
    if !c.iter().all(|v| v.is_finite()) {
        return Err(at("must be finite".into()));
    }
    let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for r in 0..n {
        if c[r * n + r] < 0.0 {
            return Err(at(format!(
                "diagonal element {r} is negative ({})",
                c[r * n + r]
            )));
        }
        for k in r + 1..n {
            if (c[r * n + k] - c[k * n + r]).abs() > SYMMETRY_TOLERANCE * scale {
                return Err(at(format!("not symmetric at ({r}, {k})")));
            }
        }
    }
    Ok(())
}

/// Writes a point-reconstruction record atomically; an existing file is replaced only if `overwrite`.
pub fn write_reconstruction(
    path: impl AsRef<Path>,
    record: &ReconstructionRecord,
    overwrite: bool,
) -> Result<()> {
    record.write_file(path.as_ref(), overwrite)
}

/// Reads a point-reconstruction record file (checks as in the module documentation).
pub fn read_reconstruction(path: impl AsRef<Path>) -> Result<ReconstructionRecord> {
    ReconstructionRecord::read_file(path.as_ref())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(i: usize, ok: bool) -> ReconstructedFrame {
        let c3 = [
            [0.1 + 0.2, 1e-300, -0.0],
            [1e-300, 2.5, 0.0],
            [-0.0, 0.0, 1.0 / 3.0],
        ];
        ReconstructedFrame {
            frame: i,
            status: if ok { "reconstructed" } else { "not-tracked" }.into(),
            reason: (!ok).then(|| "the probe was not tracked in this frame".into()),
            echo_px: Some([140.123_456_789_012_35, 77.0]),
            target_px: Some([140.123_456_789_012_35, 89.5]),
            target_covariance_px: Some([[0.04, 0.0], [0.0, 1.0 / 7.0]]),
            camera_mm: ok.then_some([1.0 / 3.0, -12.345678901234567, 101.1]),
            covariance_mm2: ok.then_some(c3),
            covariance_from_pose_mm2: ok.then_some(c3),
            covariance_from_calibration_mm2: ok.then_some(c3),
            covariance_from_image_mm2: ok.then_some(c3),
        }
    }

    fn record() -> ReconstructionRecord {
        ReconstructionRecord {
            sequence: "us.mha".into(),
            tracking: "t.json".into(),
            calibration: "cal.json".into(),
            front_surface_radius_mm: Some(1.25),
            elevation_sd_mm: 0.2 / 3f64.sqrt(),
            frames: vec![frame(0, true), frame(1, false), frame(2, true)],
            reconstructed: 2,
            centroid_mm: Some([0.1 + 0.2, 1e-300, 99.99999999999999]),
            precision_mm: Some(0.1 + 0.7),
            reference: Some(ReferenceStatistics {
                point_mm: [1.0, 2.0, 3.0],
                accuracy_mm: 1.3,
                mean_distance_mm: 1.4,
                rms_distance_mm: 1.5,
                max_distance_mm: 2.0,
                mean_error_mm: [-0.0, 0.1, -1.2],
                rms_error_mm: [0.3, 0.2, 1.25],
                sd_mm: [0.1, 0.1, 0.5],
            }),
        }
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let r = record();
        let text = r.to_json_string().unwrap();
        let back = ReconstructionRecord::from_json_str(&text, "x.json").unwrap();
        assert_eq!(back, r);
        assert_eq!(back.to_json_string().unwrap(), text);
        assert_eq!(back.points().len(), 2);
        assert!(back.frames[0].camera_mm.unwrap()[0].to_bits() == (1.0f64 / 3.0).to_bits());
    }

    #[test]
    fn inconsistent_records_are_refused_naming_the_frame() {
        let mut r = record();
        r.reconstructed = 3;
        assert!(
            r.to_json_string()
                .unwrap_err()
                .to_string()
                .contains("reconstructed is 3")
        );
        let mut r = record();
        r.frames[1].camera_mm = Some([0.0; 3]);
        let e = r.to_json_string().unwrap_err().to_string();
        assert!(e.contains("frame 1") && e.contains("does not match"), "{e}");
        let mut r = record();
        r.frames[2].covariance_mm2.as_mut().unwrap()[0][1] = 5.0;
        let e = r.to_json_string().unwrap_err().to_string();
        assert!(e.contains("frame 2") && e.contains("not symmetric"), "{e}");
        let mut r = record();
        r.frames[0].camera_mm = Some([f64::NAN, 0.0, 0.0]);
        assert!(r.validate(Path::new("r.json")).is_err());
    }

    #[test]
    fn wrong_format_version_and_truncation_are_refused() {
        let text = record().to_json_string().unwrap();
        let v2 = text.replacen("\"version\": 1", "\"version\": 2", 1);
        let e = ReconstructionRecord::from_json_str(&v2, "r.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.json") && e.contains("version 2"), "{e}");
        let other = text.replacen(RECONSTRUCTION_FORMAT, "lusar-us-calibration", 1);
        assert!(ReconstructionRecord::from_json_str(&other, "r.json").is_err());
        let cut = &text[..text.len() / 2];
        let e = ReconstructionRecord::from_json_str(cut, "r.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.json"), "{e}");
    }
}
