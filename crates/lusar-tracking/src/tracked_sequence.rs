//! The tracked pose sequence: what `lusar track` writes and later stages read (`lusar sequence merge`, the
//! reconstruction, the experiments). One [`TrackedFrame`] per stereo frame, tracked or not, in frame order.
//!
//! ## File (`"format": "lusar-tracked-sequence"`, version 1)
//! JSON object: `format`, `version`, `units`, `conventions` (for people; the reader ignores the last two), `rig`
//! and `marker` (the files used), `method` (`"paper"` = triangulate and register, `"optimal"` = stereo reprojection
//! minimisation), `frames_tracked` (checked against the frames), `frames`. Each frame: `frame` (0-based, equal to its
//! position), `left`, `right` (image files), `status` (`"tracked"` / `"not tracked"`), `reason` (why not tracked, else
//! null), `camera_from_probe` (row-major 4x4, mm), `covariance` (6x6 row-major over `[rx, ry, rz, tx, ty, tz]` of
//! `camera_from_probe`, rad² and mm², for pixel noise `sigma_px`), `sigma_px`, `sigma_source` (`"known"` /
//! `"estimated"`), `fre_mm` (the paper's method only), `reprojection_rms_px`, `points_used`, `points_detected`, and
//! the search counters `roi_searches`, `roi_hits`, `roi_vetoes`, `full_searches`, `symmetric_dropped`, and `focus` (only with a calibration library: the chosen focus setting, its score and the
//! stale flag, `crate::focus_record`). The pose
//! fields are null exactly when the frame is not tracked. Full description: `docs/formats.md`.
//!
//! ## Conventions
//! `camera` is the rig's left camera; `camera_from_probe` maps probe coordinates to camera coordinates (mm). The
//! covariance's rotation part is that of the rotation vector of `camera_from_probe` (`lusar_geometry::transform`).
//!
//! ## Exactness and checks
//! Matrices are kept as the rows written (an `Isometry3` stores a quaternion, and matrix → quaternion → matrix
//! changes the last bits) and numbers are written in their shortest round-trip form: write → read gives an equal record, write →
//! read → write the same bytes. The reader and the writer check every frame: a rigid `camera_from_probe` with the
//! last row `0 0 0 1`, a finite symmetric covariance, the pose fields present exactly for tracked frames, frame
//! indices in order; errors name the file and the frame.

use std::path::Path;

use nalgebra::{Isometry3, Matrix6};
use serde::{Deserialize, Serialize};

use crate::error::{Result, TrackingError};
use crate::focus_record::FocusRecord;
use crate::pose::{PoseMethod, PoseOutcome, SigmaSource};
use crate::record_file::{
    check_covariance, check_non_negative, file_error, record_error, rigid, rows6,
};
use crate::tracker::FrameResult;
use lusar_geometry::transform::to_row_major;
use lusar_io::record::{Record, RecordError};

/// `format` of a tracked pose sequence file.
pub const TRACKED_SEQUENCE_FORMAT: &str = "lusar-tracked-sequence";
/// The version this crate reads and writes.
pub const TRACKED_SEQUENCE_VERSION: u32 = 1;
/// `units` written into the file.
pub const TRACKED_SEQUENCE_UNITS: &str =
    "mm and radians; pixels (0, 0) = centre of the top-left pixel";
/// `conventions` written into the file.
pub const TRACKED_SEQUENCE_CONVENTIONS: &str = "camera = the rig's left camera; camera_from_probe maps probe to \
camera coordinates; 4x4 matrices row-major; covariance 6x6 row-major over [rx, ry, rz, tx, ty, tz] (rotation vector, \
translation) of camera_from_probe, for pixel noise sigma_px per axis";

const WHAT: &str = "tracked pose sequence";

/// Whether a frame gave a pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrameStatus {
    /// A pose was found (`"tracked"`).
    #[serde(rename = "tracked")]
    Tracked,
    /// No pose (`"not tracked"`); the frame's `reason` says why.
    #[serde(rename = "not tracked")]
    NotTracked,
}

/// One stereo frame of a tracked sequence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackedFrame {
    /// 0-based frame index (its position in the sequence, and the ultrasound frame it goes with).
    pub frame: usize,
    /// The left image file.
    pub left: String,
    /// The right image file.
    pub right: String,
    /// Tracked or not.
    pub status: FrameStatus,
    /// Why the frame was not tracked (`None` when tracked).
    pub reason: Option<String>,
    /// Row-major 4x4 of `camera_from_probe` (mm); `None` when not tracked.
    pub camera_from_probe: Option<[[f64; 4]; 4]>,
    /// 6x6 covariance (row-major) of `[rx, ry, rz, tx, ty, tz]` of `camera_from_probe` (rad², mm²).
    pub covariance: Option<[[f64; 6]; 6]>,
    /// The pixel noise σ (px per axis) the covariance is scaled by.
    pub sigma_px: Option<f64>,
    /// Whether σ is the configured corner noise or estimated from the residuals.
    #[serde(with = "sigma_source_name")]
    pub sigma_source: Option<SigmaSource>,
    /// The paper's method: RMS 3D residual of the triangulated points (mm); `None` for the optimal method.
    pub fre_mm: Option<f64>,
    /// RMS reprojection error of the model points at the pose (px per observation and axis).
    pub reprojection_rms_px: Option<f64>,
    /// Distinct marker points used by the pose (0 when not tracked).
    pub points_used: usize,
    /// Marker points detected in either image.
    pub points_detected: usize,
    /// Face searches done in a predicted region of interest.
    pub roi_searches: usize,
    /// Region-of-interest searches whose detection was accepted.
    pub roi_hits: usize,
    /// Region-of-interest detections vetoed because their ids disagreed with the prediction.
    pub roi_vetoes: usize,
    /// Face searches done in the whole image.
    pub full_searches: usize,
    /// Detections of 180°-symmetric faces dropped because their orientation could not be decided.
    pub symmetric_dropped: usize,
    /// With a calibration library (`lusar track --calibrations`): the chosen focus setting, its score and the stale
    /// flag ([`FocusRecord`]); absent (and not written) otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focus: Option<FocusRecord>,
}

impl TrackedFrame {
    /// The record of frame `frame` from the tracker's result for it (images `left`, `right`).
    pub fn from_result(
        frame: usize,
        left: impl Into<String>,
        right: impl Into<String>,
        result: &FrameResult,
    ) -> Self {
        let p = result.outcome.pose();
        TrackedFrame {
            frame,
            left: left.into(),
            right: right.into(),
            status: if p.is_some() {
                FrameStatus::Tracked
            } else {
                FrameStatus::NotTracked
            },
            reason: match &result.outcome {
                PoseOutcome::NotTracked(why) => Some(why.to_string()),
                PoseOutcome::Tracked(_) => None,
            },
            camera_from_probe: p.map(|p| to_row_major(&p.camera_from_probe)),
            covariance: p.map(|p| rows6(&p.covariance)),
            sigma_px: p.map(|p| p.sigma_px),
            sigma_source: p.map(|p| p.sigma_source),
            fre_mm: p.and_then(|p| p.fre_mm),
            reprojection_rms_px: p.map(|p| p.reprojection_rms_px),
            points_used: p.map_or(0, |p| p.points_used),
            points_detected: result.observations.points().len(),
            roi_searches: result.search.roi_searches,
            roi_hits: result.search.roi_hits,
            roi_vetoes: result.search.roi_vetoes,
            full_searches: result.search.full_searches,
            symmetric_dropped: result.search.symmetric_dropped,
            focus: None,
        }
    }

    /// Whether the frame has a pose.
    pub fn is_tracked(&self) -> bool {
        self.status == FrameStatus::Tracked
    }

    /// `camera_from_probe` as a transform (`None` when not tracked); an error when the matrix is not rigid.
    pub fn camera_from_probe_isometry(&self) -> Result<Option<Isometry3<f64>>> {
        self.camera_from_probe
            .as_ref()
            .map(|m| rigid(m, Path::new(WHAT), Some(self.frame), "camera_from_probe"))
            .transpose()
    }

    /// The covariance as a matrix (`None` when not tracked).
    pub fn covariance_matrix(&self) -> Option<Matrix6<f64>> {
        self.covariance
            .as_ref()
            .map(|c| Matrix6::from_fn(|r, k| c[r][k]))
    }

    fn validate(&self, source: &Path, position: usize) -> Result<()> {
        let at = Some(self.frame);
        let fail = |m: String| Err(record_error(source, at, m));
        if self.frame != position {
            return Err(record_error(
                source,
                Some(position),
                format!(
                    "frame index {} at position {position}: frames must be numbered 0, 1, 2, ... in order",
                    self.frame
                ),
            ));
        }
        let pose_fields = [
            ("camera_from_probe", self.camera_from_probe.is_some()),
            ("covariance", self.covariance.is_some()),
            ("sigma_px", self.sigma_px.is_some()),
            ("sigma_source", self.sigma_source.is_some()),
            ("reprojection_rms_px", self.reprojection_rms_px.is_some()),
        ];
        match self.status {
            FrameStatus::Tracked => {
                if let Some((name, _)) = pose_fields.iter().find(|(_, present)| !present) {
                    return fail(format!("status is tracked but {name} is null"));
                }
                if self.reason.is_some() {
                    return fail("status is tracked but a reason is given".into());
                }
            }
            FrameStatus::NotTracked => {
                if let Some((name, _)) = pose_fields.iter().find(|(_, present)| *present) {
                    return fail(format!("status is not tracked but {name} is given"));
                }
                if self.fre_mm.is_some() {
                    return fail("status is not tracked but fre_mm is given".into());
                }
                if self.reason.is_none() {
                    return fail("status is not tracked but no reason is given".into());
                }
            }
        }
        if let Some(m) = &self.camera_from_probe {
            rigid(m, source, at, "camera_from_probe")?;
        }
        if let Some(c) = &self.covariance {
            check_covariance(c, source, at, "covariance")?;
        }
        if let Some(s) = self.sigma_px
            && !(s.is_finite() && s > 0.0)
        {
            return fail(format!("sigma_px must be finite and positive, got {s}"));
        }
        check_non_negative(self.fre_mm, source, at, "fre_mm")?;
        check_non_negative(self.reprojection_rms_px, source, at, "reprojection_rms_px")?;
        Ok(())
    }
}

/// A tracked pose sequence: the probe's pose (or why there is none) in every stereo frame.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackedSequence {
    /// The stereo rig file used.
    pub rig: String,
    /// The probe marker file used.
    pub marker: String,
    /// The pose estimator.
    pub method: PoseMethod,
    /// The frames, in order (`frames[i].frame == i`).
    pub frames: Vec<TrackedFrame>,
}

/// The file's fields after the header, as written ([`FileOut`]) and read ([`FileIn`]): the record keeps the method
/// as a [`PoseMethod`] and counts `frames_tracked` rather than storing it. Public types in a private module, so that
/// the [`Record`] implementation can name them and no user can.
mod file {
    use serde::{Deserialize, Serialize};

    use super::TrackedFrame;

    #[derive(Debug, Serialize)]
    pub struct FileOut<'a> {
        pub(super) rig: &'a str,
        pub(super) marker: &'a str,
        pub(super) method: &'static str,
        pub(super) frames_tracked: usize,
        pub(super) frames: &'a [TrackedFrame],
    }

    #[derive(Debug, Deserialize)]
    pub struct FileIn {
        pub(super) rig: String,
        pub(super) marker: String,
        pub(super) method: String,
        pub(super) frames_tracked: usize,
        pub(super) frames: Vec<TrackedFrame>,
    }
}
use file::{FileIn, FileOut};

/// The file's word for a method.
fn method_name(m: PoseMethod) -> &'static str {
    match m {
        PoseMethod::TriangulateRegister => "paper",
        PoseMethod::StereoReprojection => "optimal",
    }
}

fn method_from_name(name: &str) -> Option<PoseMethod> {
    [
        PoseMethod::TriangulateRegister,
        PoseMethod::StereoReprojection,
    ]
    .into_iter()
    .find(|m| method_name(*m) == name)
}

impl TrackedSequence {
    /// A sequence of frames tracked with `method`, with the rig and marker files named as given.
    pub fn new(
        rig: impl Into<String>,
        marker: impl Into<String>,
        method: PoseMethod,
        frames: Vec<TrackedFrame>,
    ) -> Self {
        TrackedSequence {
            rig: rig.into(),
            marker: marker.into(),
            method,
            frames,
        }
    }

    /// Frames with a pose.
    pub fn frames_tracked(&self) -> usize {
        self.frames.iter().filter(|f| f.is_tracked()).count()
    }

    /// The row-major `camera_from_probe` of every frame, `None` for frames not tracked: the per-frame poses a
    /// tracked ultrasound sequence is built from (`lusar_ultrasound::merge`).
    pub fn camera_from_probe_rows(&self) -> Vec<Option<[[f64; 4]; 4]>> {
        self.frames.iter().map(|f| f.camera_from_probe).collect()
    }

    /// Checks every frame (see the module documentation); `source` names the record in errors.
    pub fn validate(&self, source: &Path) -> Result<()> {
        for (i, f) in self.frames.iter().enumerate() {
            f.validate(source, i)?;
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

impl Record for TrackedSequence {
    const FORMAT: &'static str = TRACKED_SEQUENCE_FORMAT;
    const VERSION: u32 = TRACKED_SEQUENCE_VERSION;
    const UNITS: &'static str = TRACKED_SEQUENCE_UNITS;
    const CONVENTIONS: &'static str = TRACKED_SEQUENCE_CONVENTIONS;
    const WHAT: &'static str = WHAT;
    type Error = TrackingError;
    type Body<'a> = FileOut<'a>;
    type Parsed = FileIn;

    fn body(&self) -> FileOut<'_> {
        FileOut {
            rig: &self.rig,
            marker: &self.marker,
            method: method_name(self.method),
            frames_tracked: self.frames_tracked(),
            frames: &self.frames,
        }
    }

    fn from_parsed(f: FileIn, source: &Path) -> Result<Self> {
        let method = method_from_name(&f.method).ok_or_else(|| {
            record_error(
                source,
                None,
                format!("method {:?} is not \"paper\" or \"optimal\"", f.method),
            )
        })?;
        let rec = TrackedSequence {
            rig: f.rig,
            marker: f.marker,
            method,
            frames: f.frames,
        };
        if f.frames_tracked != rec.frames_tracked() {
            return Err(record_error(
                source,
                None,
                format!(
                    "frames_tracked is {} but {} frames are tracked",
                    f.frames_tracked,
                    rec.frames_tracked()
                ),
            ));
        }
        Ok(rec)
    }

    fn validate(&self, source: &Path) -> Result<()> {
        TrackedSequence::validate(self, source)
    }

    fn file_error(source: &Path, error: RecordError) -> TrackingError {
        file_error(source, WHAT, error)
    }
}

/// Writes a tracked pose sequence atomically; an existing file is replaced only if `overwrite`.
pub fn write_tracked_sequence(
    path: impl AsRef<Path>,
    record: &TrackedSequence,
    overwrite: bool,
) -> Result<()> {
    record.write_file(path.as_ref(), overwrite)
}

/// Reads a tracked pose sequence file (checks as in the module documentation).
pub fn read_tracked_sequence(path: impl AsRef<Path>) -> Result<TrackedSequence> {
    TrackedSequence::read_file(path.as_ref())
}

/// `sigma_source` as the file's words `"known"` / `"estimated"`.
mod sigma_source_name {
    use serde::{Deserialize, Deserializer, Serializer};

    use crate::pose::SigmaSource;

    pub fn serialize<S: Serializer>(v: &Option<SigmaSource>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(SigmaSource::Known) => s.serialize_some("known"),
            Some(SigmaSource::Estimated) => s.serialize_some("estimated"),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<SigmaSource>, D::Error> {
        match Option::<String>::deserialize(d)?.as_deref() {
            None => Ok(None),
            Some("known") => Ok(Some(SigmaSource::Known)),
            Some("estimated") => Ok(Some(SigmaSource::Estimated)),
            Some(other) => Err(serde::de::Error::custom(format!(
                "sigma_source {other:?} is not \"known\" or \"estimated\""
            ))),
        }
    }
}
