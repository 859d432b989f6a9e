//! The study's configuration: the apparatus, the lab's error model and the protocol, as one TOML file.
//!
//! ```toml
//! seed = 1
//! [errors]              # the error sources the lab does not render by itself (see docs/virtual-lab.md)
//! click_px = 0.8
//! [protocol]
//! groups = [[10, 10], [15, 10], [30, 1]]
//! [apparatus]           # lusar-sim's apparatus (what `lusar simulate` reads); omitted: the paper's
//! ```
//!
//! Every table is optional; what is left out is the paper's ([`StudyConfig::paper`]).

use std::path::Path;

use lusar_sim::Apparatus;
use serde::{Deserialize, Serialize};

use crate::error::{ExperimentError, Result};
use crate::groups::PAPER_PLAN;

/// Largest study file read (bytes): an apparatus with its rigs is a few kB.
const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// The error sources of the paper's apparatus that the renderer does not produce on its own, each with its value.
/// Their reasoning and sources are in `docs/virtual-lab.md` ("The error model"); which of the paper's figures set
/// each value is in [`ErrorModel::paper`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ErrorModel {
    /// Standard deviation (px per axis) of a fiducial centre picked by hand (the paper's phantom registration).
    pub click_px: f64,
    /// Standard deviation (px per axis) of the reference pinhead's centre picked by hand in the drained bath's
    /// stereo view (both columns: the reference is the same for every method).
    pub reference_click_px: f64,
    /// Standard deviation (px) of the drift of the narrow rig's right channel along x between its board
    /// calibration and the probe recordings (a small refocus or thermal shift of the laparoscope's optics); each
    /// trial draws one drift, which every probe recording of the narrow rig shares.
    pub channel_drift_px: f64,
    /// Standard deviation (px) of each interlaced field's horizontal offset in the video of the rigs named in
    /// `interlaced_rigs` (analog line-sync jitter, along the disparity direction).
    pub field_jitter_px: f64,
    /// The rigs whose video is interlaced analog (NTSC): the da Vinci laparoscope's channels.
    pub interlaced_rigs: Vec<String>,
    /// Standard deviation of the calibration board's print scale (relative: 0.002 is 0.2 %): the board is rendered
    /// with squares of `square_mm · (1 + ε)`, one draw per trial, and calibrated as if they were `square_mm`.
    pub board_scale_sd: f64,
    /// Largest offset (mm, uniform) of the pinhead from the image plane's centre in the reconstruction poses: how
    /// well an operator centres a 2.5 mm sphere in the beam's slab by eye.
    pub pinhead_elevation_mm: f64,
    /// Largest bow (mm, uniform in ±) of the calibration board: its outline's corners that far out of the plane of
    /// its centre, one draw per trial; calibrated as flat.
    pub board_bow_mm: f64,
    /// Standard deviation of the probe marker's print scale (relative): both strips are rendered with squares
    /// `square_mm · (1 + ε)`, one draw per trial, and tracked as `square_mm` (see `study::built`).
    pub marker_scale_sd: f64,
    /// Standard deviation (mm per in-plane axis) of each marker face's placement on its flat (the tape applied by
    /// hand), one draw per face and trial.
    pub face_placement_mm: f64,
    /// Standard deviation (degrees about each axis) of each marker face's rotation on its flat and of the flat's
    /// own angle, one draw per face and trial.
    pub face_rotation_deg: f64,
    /// Standard deviation (mm per axis across the wire) of each N-wire hole's position relative to the phantom's
    /// drawing (its fiducials' frame), one draw per hole and trial.
    pub wire_hole_mm: f64,
    /// Standard deviation (mm) of the refocused rig's focus setting: where the focus ring lands when turned by hand
    /// to the sharpest image; one draw per trial, the intrinsics following the lab's focus model.
    pub focus_setting_mm: f64,
}

impl Default for ErrorModel {
    fn default() -> Self {
        Self::paper()
    }
}

impl ErrorModel {
    /// The error model fitted to the paper (see `docs/virtual-lab.md`): `click_px` to Table 1's narrow/narrow
    /// accuracy, `field_jitter_px` to Table 1's wide/narrow accuracy; the pinhead's elevation offset is set from the
    /// beam's slab (not fitted); Table 2 and the discussion's figures are held out.
    pub fn paper() -> Self {
        Self {
            click_px: 1.2,
            reference_click_px: 0.1,
            channel_drift_px: 0.0,
            field_jitter_px: 0.25,
            interlaced_rigs: vec!["narrow-100".into(), "narrow-160".into()],
            board_scale_sd: 0.002,
            pinhead_elevation_mm: 1.0,
            board_bow_mm: 0.1,
            marker_scale_sd: 0.002,
            face_placement_mm: 0.02,
            face_rotation_deg: 0.05,
            wire_hole_mm: 0.1,
            focus_setting_mm: 5.0,
        }
    }

    /// No error beyond what the renderer always has (sensor noise, blur, the elevation slab of an exactly centred
    /// pinhead): the pipeline's floor.
    pub fn none() -> Self {
        Self {
            click_px: 0.0,
            reference_click_px: 0.0,
            channel_drift_px: 0.0,
            field_jitter_px: 0.0,
            interlaced_rigs: vec![],
            board_scale_sd: 0.0,
            pinhead_elevation_mm: 0.0,
            board_bow_mm: 0.0,
            marker_scale_sd: 0.0,
            face_placement_mm: 0.0,
            face_rotation_deg: 0.0,
            wire_hole_mm: 0.0,
            focus_setting_mm: 0.0,
        }
    }

    /// Checks the values (finite, not negative).
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("errors.click_px", self.click_px),
            ("errors.reference_click_px", self.reference_click_px),
            ("errors.channel_drift_px", self.channel_drift_px),
            ("errors.field_jitter_px", self.field_jitter_px),
            ("errors.board_scale_sd", self.board_scale_sd),
            ("errors.pinhead_elevation_mm", self.pinhead_elevation_mm),
            ("errors.board_bow_mm", self.board_bow_mm),
            ("errors.marker_scale_sd", self.marker_scale_sd),
            ("errors.face_placement_mm", self.face_placement_mm),
            ("errors.face_rotation_deg", self.face_rotation_deg),
            ("errors.wire_hole_mm", self.wire_hole_mm),
            ("errors.focus_setting_mm", self.focus_setting_mm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ExperimentError::InvalidProtocol(format!(
                    "{name} must be finite and not negative, got {v}"
                )));
            }
        }
        Ok(())
    }

    /// The apparatus with the rendered part of this model set: the interlaced rigs' field jitter and the
    /// reconstruction poses' elevation offset.
    pub fn apply(&self, apparatus: &Apparatus) -> Apparatus {
        let mut a = apparatus.clone();
        for rig in &mut a.rigs {
            if self.interlaced_rigs.contains(&rig.name) {
                rig.field_jitter_px = self.field_jitter_px;
            }
        }
        a.poses.pinhead_elevation_jitter_mm = self.pinhead_elevation_mm;
        a
    }
}

/// The protocol: which rigs play which part, and the pose groups.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Protocol {
    /// The laparoscope at its first focus (tracks in every table; calibrates in the narrow rows).
    pub narrow_rig: String,
    /// The second, wide-baseline rig (calibrates in the wide rows).
    pub wide_rig: String,
    /// The laparoscope refocused (Table 3).
    pub refocused_rig: String,
    /// `(size, count)` of the pose groups, drawn from the calibration poses.
    pub groups: Vec<(usize, usize)>,
    /// The group size Table 3 reuses (the paper: the ten 15-pose calibrations of Table 1).
    pub table3_group_size: usize,
    /// Reconstruction poses at the refocused distance (the paper: 16).
    pub refocused_poses: usize,
}

impl Default for Protocol {
    fn default() -> Self {
        Self {
            narrow_rig: "narrow-100".into(),
            wide_rig: "wide".into(),
            refocused_rig: "narrow-160".into(),
            groups: PAPER_PLAN.to_vec(),
            table3_group_size: 15,
            refocused_poses: 16,
        }
    }
}

/// A whole study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StudyConfig {
    /// Seeds every draw (the lab's poses and noise, the groups, the clicks).
    pub seed: u64,
    /// The error model.
    pub errors: ErrorModel,
    /// The protocol.
    pub protocol: Protocol,
    /// The apparatus (rigs, probe, phantom, poses).
    pub apparatus: Apparatus,
}

impl Default for StudyConfig {
    fn default() -> Self {
        Self::paper()
    }
}

impl StudyConfig {
    /// The paper's study with seed 1.
    pub fn paper() -> Self {
        Self {
            seed: 1,
            errors: ErrorModel::paper(),
            protocol: Protocol::default(),
            apparatus: Apparatus::paper(),
        }
    }

    /// Parses a study TOML file's text; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &Path) -> Result<Self> {
        let c: StudyConfig = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            ExperimentError::Config {
                path: source.to_path_buf(),
                message: match line {
                    Some(l) => format!("line {l}: {}", e.message()),
                    None => e.message().to_string(),
                },
            }
        })?;
        c.validate().map_err(|e| ExperimentError::Config {
            path: source.to_path_buf(),
            message: e.to_string(),
        })?;
        Ok(c)
    }

    /// Reads a study TOML file.
    pub fn read_toml(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let config_error = |message: String| ExperimentError::Config {
            path: path.to_path_buf(),
            message,
        };
        let len = std::fs::metadata(path)
            .map_err(|e| config_error(e.to_string()))?
            .len();
        if len > MAX_CONFIG_BYTES {
            return Err(config_error(format!(
                "{len} bytes is larger than a study file can be ({MAX_CONFIG_BYTES})"
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| config_error(e.to_string()))?;
        Self::from_toml_str(&text, path)
    }

    /// The configuration as TOML (what `--out` records beside the results).
    pub fn to_toml(&self) -> Result<String> {
        Ok(lusar_sim::toml_out::to_toml("study", self)?)
    }

    /// Checks the error model, the protocol and the apparatus.
    pub fn validate(&self) -> Result<()> {
        self.errors.validate()?;
        self.apparatus.validate()?;
        let p = &self.protocol;
        for name in [&p.narrow_rig, &p.wide_rig, &p.refocused_rig] {
            if self.apparatus.rig(name).is_none() {
                return Err(ExperimentError::InvalidProtocol(format!(
                    "protocol names rig {name:?}, which the apparatus does not have"
                )));
            }
        }
        if !p.groups.iter().any(|g| g.0 == p.table3_group_size) {
            return Err(ExperimentError::InvalidProtocol(format!(
                "table3_group_size {} is not among the group sizes",
                p.table3_group_size
            )));
        }
        if p.refocused_poses == 0 || p.refocused_poses > self.apparatus.poses.reconstruction.count {
            return Err(ExperimentError::InvalidProtocol(format!(
                "refocused_poses must be 1 to the {} reconstruction poses, got {}",
                self.apparatus.poses.reconstruction.count, p.refocused_poses
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_config_round_trips_through_toml() {
        let c = StudyConfig::paper();
        let text = c.to_toml().unwrap();
        let back = StudyConfig::from_toml_str(&text, Path::new("x.toml")).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn an_empty_file_is_the_paper() {
        let c = StudyConfig::from_toml_str("", Path::new("x.toml")).unwrap();
        assert_eq!(c, StudyConfig::paper());
    }

    #[test]
    fn a_bad_value_names_the_file_and_line() {
        let e = StudyConfig::from_toml_str(
            "seed = 1\n[errors]\nclick_px = \"a\"\n",
            Path::new("s.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("s.toml") && e.contains("line 3"), "{e}");
        let e = StudyConfig::from_toml_str("[errors]\nclick_px = -1.0\n", Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("click_px"), "{e}");
        let e = StudyConfig::from_toml_str("[protocol]\nnarrow_rig = \"x\"\n", Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"x\""), "{e}");
    }

    #[test]
    fn the_documented_split_b_study_reads() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/studies/split-b.toml");
        let c = StudyConfig::read_toml(&path).unwrap();
        assert!(c.errors.channel_drift_px > 0.0);
        assert!(c.errors.click_px < ErrorModel::paper().click_px);
        assert_eq!(
            c.errors.field_jitter_px,
            ErrorModel::paper().field_jitter_px
        );
    }

    #[test]
    fn the_error_model_sets_the_interlaced_rigs_only() {
        let m = ErrorModel::paper();
        assert!(m.field_jitter_px > 0.0);
        let a = m.apply(&Apparatus::paper());
        for r in &a.rigs {
            let want = if r.name.starts_with("narrow") {
                m.field_jitter_px
            } else {
                0.0
            };
            assert_eq!(r.field_jitter_px, want, "{}", r.name);
        }
        assert_eq!(a.poses.pinhead_elevation_jitter_mm, m.pinhead_elevation_mm);
    }
}
