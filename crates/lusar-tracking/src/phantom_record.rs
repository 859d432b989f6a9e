//! The phantom registration record: what `lusar track phantom` writes and `lusar sequence merge` reads, the pose
//! of the phantom in the camera with its uncertainty and the fiducials it rests on.
//!
//! ## File (`"format": "lusar-phantom-registration"`, version 1)
//! JSON object: `format`, `version`, `units`, `conventions` (for people; not read), `rig` and `fiducial_model` (the
//! files used), `method` (`"picked"`: centres picked by hand; `"automatic"`: detected as blobs and matched to the
//! model), `status` (`"registered"` / `"not registered"`), `reason` (why not, else null), `camera_from_phantom`
//! (row-major 4x4, mm), `covariance` (6x6 row-major over `[rx, ry, rz, tx, ty, tz]` of `camera_from_phantom`, rad²
//! and mm², for fiducial-centre noise `sigma_px`), `sigma_px`, `fre_mm`, and `fiducials`: per fiducial used, `name`,
//! `model_mm` (centre in phantom coordinates), `triangulated_mm` (in camera coordinates), `left` and `right` (its
//! centre's pixels) and `residual_mm` (distance of the registered model centre from the triangulated one). The pose
//! fields are null and `fiducials` empty exactly when the phantom is not registered. Full description:
//! `docs/formats.md`.
//!
//! ## Conventions
//! `camera` is the rig's left camera; `camera_from_phantom` maps phantom coordinates to camera coordinates (mm).
//! Pixels are distorted image coordinates, `(0, 0)` the centre of the top-left pixel.
//!
//! ## Exactness and checks
//! As [`crate::tracked_sequence`]: matrices kept as the rows written, bit-exact round trips; the reader and the
//! writer check a rigid `camera_from_phantom` with last row `0 0 0 1`, a finite symmetric covariance, finite pixels
//! and points, and the pose fields present exactly when registered.

use std::path::Path;

use lusar_geometry::transform::to_row_major;
use lusar_models::fiducials::PhantomFiducials;
use nalgebra::{Isometry3, Matrix6};
use serde::{Deserialize, Serialize};

use crate::error::{Result, TrackingError};
use crate::phantom_registration::PhantomOutcome;
use crate::record_file::{
    check_covariance, check_finite, check_non_negative, file_error, record_error, rigid, rows6,
};
use lusar_io::record::{Record, RecordError};

/// `format` of a phantom registration file.
pub const PHANTOM_REGISTRATION_FORMAT: &str = "lusar-phantom-registration";
/// The version this crate reads and writes.
pub const PHANTOM_REGISTRATION_VERSION: u32 = 1;
/// `units` written into the file.
pub const PHANTOM_REGISTRATION_UNITS: &str =
    "mm and radians; pixels (0, 0) = centre of the top-left pixel";
/// `conventions` written into the file.
pub const PHANTOM_REGISTRATION_CONVENTIONS: &str = "camera = the rig's left camera; camera_from_phantom maps \
phantom to camera coordinates; 4x4 matrices row-major; covariance 6x6 row-major over [rx, ry, rz, tx, ty, tz] \
(rotation vector, translation) of camera_from_phantom, for fiducial-centre noise sigma_px per axis; model_mm in \
phantom coordinates, triangulated_mm in camera coordinates";

const WHAT: &str = "phantom registration";

/// How the fiducial centres were found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RegistrationMethod {
    /// Picked by hand (`"picked"`, `lusar track phantom --picked`).
    #[serde(rename = "picked")]
    Picked,
    /// Detected as bright blobs and matched to the model (`"automatic"`, `lusar track phantom --left --right`).
    #[serde(rename = "automatic")]
    Automatic,
}

/// Whether the phantom was registered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RegistrationStatus {
    /// A pose (`"registered"`).
    #[serde(rename = "registered")]
    Registered,
    /// No pose (`"not registered"`); `reason` says why.
    #[serde(rename = "not registered")]
    NotRegistered,
}

/// One fiducial used by the registration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FiducialRecord {
    /// The model's name of the fiducial.
    pub name: String,
    /// Its centre in phantom coordinates (mm), from the model.
    pub model_mm: [f64; 3],
    /// Its triangulated centre in camera coordinates (mm).
    pub triangulated_mm: [f64; 3],
    /// Its centre in the left image (px).
    pub left: [f64; 2],
    /// Its centre in the right image (px).
    pub right: [f64; 2],
    /// Distance (mm) of the registered model centre from the triangulated one.
    pub residual_mm: f64,
}

/// A phantom registration: `camera_from_phantom` with its FRE and covariance, and the fiducials used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhantomRegistration {
    /// The stereo rig file used.
    pub rig: String,
    /// The fiducial model file used.
    pub fiducial_model: String,
    /// How the fiducial centres were found.
    pub method: RegistrationMethod,
    /// Registered or not.
    pub status: RegistrationStatus,
    /// Why the phantom was not registered (`None` when registered).
    pub reason: Option<String>,
    /// Row-major 4x4 of `camera_from_phantom` (mm); `None` when not registered.
    pub camera_from_phantom: Option<[[f64; 4]; 4]>,
    /// 6x6 covariance (row-major) of `[rx, ry, rz, tx, ty, tz]` of `camera_from_phantom` (rad², mm²).
    pub covariance: Option<[[f64; 6]; 6]>,
    /// The fiducial-centre noise σ (px per axis) the covariance is scaled by.
    pub sigma_px: f64,
    /// Fiducial registration error (RMS of the residuals, mm).
    pub fre_mm: Option<f64>,
    /// The fiducials used (empty when not registered).
    pub fiducials: Vec<FiducialRecord>,
}

impl PhantomRegistration {
    /// The record of a registration's outcome; `model` gives the fiducials' model positions, `sigma_px` is the
    /// centre noise the registration was run with, `rig` and `fiducial_model` name the files used.
    pub fn from_outcome(
        outcome: &PhantomOutcome,
        model: &PhantomFiducials,
        method: RegistrationMethod,
        sigma_px: f64,
        rig: impl Into<String>,
        fiducial_model: impl Into<String>,
    ) -> Self {
        let (status, reason, pose) = match outcome {
            PhantomOutcome::Registered(p) => (RegistrationStatus::Registered, None, Some(p)),
            PhantomOutcome::NotRegistered(why) => (
                RegistrationStatus::NotRegistered,
                Some(why.to_string()),
                None,
            ),
        };
        let fiducials = pose
            .map(|p| {
                p.fiducials
                    .iter()
                    .zip(&p.triangulated_mm)
                    .zip(&p.residuals_mm)
                    .filter_map(|((f, x), r)| {
                        let m = model.fiducials.iter().find(|m| m.name == f.name)?;
                        Some(FiducialRecord {
                            name: f.name.clone(),
                            model_mm: [m.position.x, m.position.y, m.position.z],
                            triangulated_mm: [x.x, x.y, x.z],
                            left: [f.left.x, f.left.y],
                            right: [f.right.x, f.right.y],
                            residual_mm: *r,
                        })
                    })
                    .collect()
            })
            .unwrap_or_default();
        PhantomRegistration {
            rig: rig.into(),
            fiducial_model: fiducial_model.into(),
            method,
            status,
            reason,
            camera_from_phantom: pose.map(|p| to_row_major(&p.camera_from_phantom)),
            covariance: pose.map(|p| rows6(&p.covariance)),
            sigma_px,
            fre_mm: pose.map(|p| p.fre_mm),
            fiducials,
        }
    }

    /// Whether the phantom was registered.
    pub fn is_registered(&self) -> bool {
        self.status == RegistrationStatus::Registered
    }

    /// `camera_from_phantom` as a transform (`None` when not registered); an error when it is not rigid.
    pub fn camera_from_phantom_isometry(&self) -> Result<Option<Isometry3<f64>>> {
        self.camera_from_phantom
            .as_ref()
            .map(|m| rigid(m, Path::new(WHAT), None, "camera_from_phantom"))
            .transpose()
    }

    /// The covariance as a matrix (`None` when not registered).
    pub fn covariance_matrix(&self) -> Option<Matrix6<f64>> {
        self.covariance
            .as_ref()
            .map(|c| Matrix6::from_fn(|r, k| c[r][k]))
    }

    /// Checks the record (see the module documentation); `source` names it in errors.
    pub fn validate(&self, source: &Path) -> Result<()> {
        let fail = |m: String| Err(record_error(source, None, m));
        let pose_fields = [
            ("camera_from_phantom", self.camera_from_phantom.is_some()),
            ("covariance", self.covariance.is_some()),
            ("fre_mm", self.fre_mm.is_some()),
        ];
        match self.status {
            RegistrationStatus::Registered => {
                if let Some((name, _)) = pose_fields.iter().find(|(_, present)| !present) {
                    return fail(format!("status is registered but {name} is null"));
                }
                if self.reason.is_some() {
                    return fail("status is registered but a reason is given".into());
                }
                if self.fiducials.is_empty() {
                    return fail("status is registered but no fiducial is listed".into());
                }
            }
            RegistrationStatus::NotRegistered => {
                if let Some((name, _)) = pose_fields.iter().find(|(_, present)| *present) {
                    return fail(format!("status is not registered but {name} is given"));
                }
                if self.reason.is_none() {
                    return fail("status is not registered but no reason is given".into());
                }
                if !self.fiducials.is_empty() {
                    return fail("status is not registered but fiducials are listed".into());
                }
            }
        }
        if let Some(m) = &self.camera_from_phantom {
            rigid(m, source, None, "camera_from_phantom")?;
        }
        if let Some(c) = &self.covariance {
            check_covariance(c, source, None, "covariance")?;
        }
        if !(self.sigma_px.is_finite() && self.sigma_px > 0.0) {
            return fail(format!(
                "sigma_px must be finite and positive, got {}",
                self.sigma_px
            ));
        }
        check_non_negative(self.fre_mm, source, None, "fre_mm")?;
        for (i, f) in self.fiducials.iter().enumerate() {
            let field = |what: &str| format!("fiducials[{i}] ({}).{what}", f.name);
            if self.fiducials[..i].iter().any(|g| g.name == f.name) {
                return fail(format!("fiducial {:?} is listed twice", f.name));
            }
            check_finite(&f.model_mm, source, None, &field("model_mm"))?;
            check_finite(&f.triangulated_mm, source, None, &field("triangulated_mm"))?;
            check_finite(&f.left, source, None, &field("left"))?;
            check_finite(&f.right, source, None, &field("right"))?;
            check_non_negative(Some(f.residual_mm), source, None, &field("residual_mm"))?;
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

impl Record for PhantomRegistration {
    const FORMAT: &'static str = PHANTOM_REGISTRATION_FORMAT;
    const VERSION: u32 = PHANTOM_REGISTRATION_VERSION;
    const UNITS: &'static str = PHANTOM_REGISTRATION_UNITS;
    const CONVENTIONS: &'static str = PHANTOM_REGISTRATION_CONVENTIONS;
    const WHAT: &'static str = WHAT;
    type Error = TrackingError;
    type Body<'a> = &'a Self;
    type Parsed = Self;

    fn body(&self) -> &Self {
        self
    }
    fn from_parsed(parsed: Self, _source: &Path) -> Result<Self> {
        Ok(parsed)
    }
    fn validate(&self, source: &Path) -> Result<()> {
        PhantomRegistration::validate(self, source)
    }
    fn file_error(source: &Path, error: RecordError) -> TrackingError {
        file_error(source, WHAT, error)
    }
}

/// Writes a phantom registration atomically; an existing file is replaced only if `overwrite`.
pub fn write_phantom_registration(
    path: impl AsRef<Path>,
    record: &PhantomRegistration,
    overwrite: bool,
) -> Result<()> {
    record.write_file(path.as_ref(), overwrite)
}

/// Reads a phantom registration file (checks as in the module documentation).
pub fn read_phantom_registration(path: impl AsRef<Path>) -> Result<PhantomRegistration> {
    PhantomRegistration::read_file(path.as_ref())
}
