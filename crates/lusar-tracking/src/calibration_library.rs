//! A library of pre-calibrated focus settings of one stereo rig: a folder of rig calibration files plus an index
//! (`library.toml`) labelling each with its name and focus distance.
//!
//! ## Format (`docs/formats.md`, "Calibration library")
//! ```toml
//! kind = "calibration-library"
//! version = 1
//!
//! [[setting]]
//! name = "focus-100"       # unique, non-empty
//! focus_mm = 100.0         # the distance the laparoscope was focused at when calibrated; unique, > 0
//! file = "narrow-100.json" # a rig file, relative to the folder (the project's JSON or OpenCV YAML)
//! ```
//! Each file is read by `lusar_camera::formats::read_rig`, so the uncertainty a JSON calibration carries (each
//! camera's 10x10 intrinsic covariance, the 6x6 covariance of `right_from_left`) comes with it; the scale test can
//! use it (`FocusConfig::use_calibration_covariance`, off by default, see [`crate::focus_score`]). Every setting must have the same image sizes (one rig, refocused). The settings are
//! kept in increasing focus order.

use std::path::{Path, PathBuf};

use lusar_camera::StereoRig;
use lusar_camera::formats::CalibratedRig;
use serde::Deserialize;

use crate::error::{Result, TrackingError};

/// The index file's name inside a library folder.
pub const LIBRARY_INDEX: &str = "library.toml";
/// The index's `kind`.
pub const LIBRARY_KIND: &str = "calibration-library";
/// The index format's version.
pub const LIBRARY_VERSION: u32 = 1;

/// One pre-calibrated focus setting.
#[derive(Clone, Debug)]
pub struct CalibrationSetting {
    /// Its label (unique in the library).
    pub name: String,
    /// The focus distance it was calibrated at (mm).
    pub focus_mm: f64,
    /// The rig file it was read from (empty for a library built in memory).
    pub file: PathBuf,
    /// The calibration record (with its covariances, when the file has them).
    pub calibration: CalibratedRig,
    /// The rig.
    pub rig: StereoRig,
}

/// The settings of one rig, in increasing focus order.
#[derive(Clone, Debug)]
pub struct CalibrationLibrary {
    settings: Vec<CalibrationSetting>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct IndexFile {
    kind: String,
    version: u32,
    #[serde(default)]
    setting: Vec<IndexEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct IndexEntry {
    name: String,
    focus_mm: f64,
    file: PathBuf,
}

impl CalibrationLibrary {
    /// A library from settings in memory (`(name, focus_mm, calibration)`), checked as a read library is: at
    /// least one setting, names non-empty and unique, focus distances positive, finite and unique, equal image sizes.
    pub fn new(settings: Vec<(String, f64, CalibratedRig)>) -> Result<Self> {
        let source = Path::new("<memory>");
        let mut out = Vec::with_capacity(settings.len());
        for (name, focus_mm, calibration) in settings {
            let rig = calibration.stereo_rig()?;
            out.push(CalibrationSetting {
                name,
                focus_mm,
                file: PathBuf::new(),
                calibration,
                rig,
            });
        }
        Self::checked(out, source)
    }

    fn checked(mut settings: Vec<CalibrationSetting>, source: &Path) -> Result<Self> {
        let bad = |message: String| TrackingError::Config {
            path: source.to_path_buf(),
            line: None,
            message,
        };
        if settings.is_empty() {
            return Err(bad(
                "the library has no setting ([[setting]] entries)".into()
            ));
        }
        for (i, s) in settings.iter().enumerate() {
            if s.name.trim().is_empty() {
                return Err(bad(format!("setting {} has an empty name", i + 1)));
            }
            if !(s.focus_mm.is_finite() && s.focus_mm > 0.0) {
                return Err(bad(format!(
                    "setting `{}`: focus_mm must be positive, got {}",
                    s.name, s.focus_mm
                )));
            }
            for t in &settings[..i] {
                if t.name == s.name {
                    return Err(bad(format!("setting name `{}` appears twice", s.name)));
                }
                if t.focus_mm == s.focus_mm {
                    return Err(bad(format!(
                        "settings `{}` and `{}` have the same focus_mm {}",
                        t.name, s.name, s.focus_mm
                    )));
                }
            }
            let size = |r: &StereoRig| {
                (
                    r.left.width(),
                    r.left.height(),
                    r.right.width(),
                    r.right.height(),
                )
            };
            if size(&s.rig) != size(&settings[0].rig) {
                return Err(bad(format!(
                    "setting `{}` has other image sizes than `{}` (one rig's settings must share them)",
                    s.name, settings[0].name
                )));
            }
        }
        settings.sort_by(|a, b| a.focus_mm.total_cmp(&b.focus_mm));
        Ok(Self { settings })
    }

    /// The settings, in increasing focus order.
    pub fn settings(&self) -> &[CalibrationSetting] {
        &self.settings
    }

    /// The number of settings (at least one).
    pub fn len(&self) -> usize {
        self.settings.len()
    }

    /// Always false: a library has at least one setting.
    pub fn is_empty(&self) -> bool {
        self.settings.is_empty()
    }

    /// The index of the setting named `name`.
    pub fn position(&self, name: &str) -> Option<usize> {
        self.settings.iter().position(|s| s.name == name)
    }
}

/// Reads a calibration library: `dir/library.toml` and the rig files it names (see the module documentation).
/// Errors name the file and what is wrong: a missing index or rig file, a malformed index, duplicate names or focus
/// distances, an empty library, rigs of different image sizes.
pub fn read_calibration_library(dir: impl AsRef<Path>) -> Result<CalibrationLibrary> {
    let dir = dir.as_ref();
    let index = dir.join(LIBRARY_INDEX);
    let text = std::fs::read_to_string(&index).map_err(|source| TrackingError::Io {
        path: index.clone(),
        source,
    })?;
    let parsed: IndexFile = toml::from_str(&text).map_err(|e| TrackingError::Config {
        path: index.clone(),
        line: e.span().map(|s| text[..s.start].lines().count().max(1)),
        message: e.message().to_string(),
    })?;
    let bad = |message: String| TrackingError::Config {
        path: index.clone(),
        line: None,
        message,
    };
    if parsed.kind != LIBRARY_KIND {
        return Err(bad(format!(
            "kind is `{}`, expected `{LIBRARY_KIND}`",
            parsed.kind
        )));
    }
    if parsed.version != LIBRARY_VERSION {
        return Err(bad(format!(
            "version {} is not supported (this reader knows version {LIBRARY_VERSION})",
            parsed.version
        )));
    }
    let mut settings = Vec::with_capacity(parsed.setting.len());
    for e in parsed.setting {
        let file = dir.join(&e.file);
        if !file.is_file() {
            return Err(bad(format!(
                "setting `{}`: rig file {} does not exist",
                e.name,
                file.display()
            )));
        }
        let calibration = lusar_camera::formats::read_rig(&file)?;
        let rig = calibration.stereo_rig()?;
        settings.push(CalibrationSetting {
            name: e.name,
            focus_mm: e.focus_mm,
            file,
            calibration,
            rig,
        });
    }
    CalibrationLibrary::checked(settings, &index)
}
