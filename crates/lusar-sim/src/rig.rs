//! Stereo rigs of the apparatus: camera intrinsics, the focus model and the geometry of the pair.
//!
//! ## Rig geometry
//! The left camera is the rig's frame (x right, y down, z forward). The right camera's centre is `baseline_mm` to
//! the right. With `convergence_mm = D > 0` both cameras are toed in by `θ = atan(b / 2D)` so that their axes meet
//! at `D` in front of the baseline's middle (`rig_from_left = R_y(θ)`, `rig_from_right = (b, 0, 0) · R_y(−θ) · M`
//! with `M` the right camera's small misalignment, `R_y` a rotation about the cameras' y axis); with `D = 0` the
//! axes are parallel (`θ = 0`). Then `right_from_left = rig_from_right⁻¹ · rig_from_left` (OpenCV's `R, T`).
//!
//! ## Focus model (how the paper preset's two narrow focus settings differ)
//! A focus change moves the lens (unit focusing of a thin lens of focal length `f`): the image distance is
//! `v(u) = f u / (u − f)` for an object in focus at `u`, and the focal length in pixels scales with `v`:
//! `fx(u₂) = fx(u₁) · v(u₂) / v(u₁)` (the same for `fy`). The focusing group is assumed to decentre slightly as it
//! travels, moving the principal point by a fixed few pixels between the presets, and the distortion coefficients
//! change by a few percent with the magnification (see `docs/virtual-lab.md` for the figures and why).

use lusar_camera::{CameraModel, Distortion, StereoRig};
use lusar_geometry::rotation::{EulerOrder, rotation_from_euler};
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError, invalid};

/// The ten intrinsics in lusar's order (`fx, fy, cx, cy, skew, k1, k2, p1, p2, k3`), pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    /// Focal length along x (pixels).
    pub fx: f64,
    /// Focal length along y (pixels).
    pub fy: f64,
    /// Principal point x (pixels, (0, 0) the centre of the top-left pixel).
    pub cx: f64,
    /// Principal point y (pixels).
    pub cy: f64,
    /// Skew `K[0][1]` (pixels).
    #[serde(default)]
    pub skew: f64,
    /// Radial k1.
    pub k1: f64,
    /// Radial k2.
    pub k2: f64,
    /// Tangential p1.
    #[serde(default)]
    pub p1: f64,
    /// Tangential p2.
    #[serde(default)]
    pub p2: f64,
    /// Radial k3.
    #[serde(default)]
    pub k3: f64,
}

impl Intrinsics {
    /// The camera model of an image `width x height`.
    pub fn camera(&self, width: u32, height: u32) -> Result<CameraModel> {
        Ok(CameraModel::new(
            width,
            height,
            self.fx,
            self.fy,
            self.cx,
            self.cy,
            self.skew,
            Distortion {
                k1: self.k1,
                k2: self.k2,
                p1: self.p1,
                p2: self.p2,
                k3: self.k3,
            },
        )?)
    }

    /// The ten values in lusar's order.
    pub fn to_array(&self) -> [f64; 10] {
        [
            self.fx, self.fy, self.cx, self.cy, self.skew, self.k1, self.k2, self.p1, self.p2,
            self.k3,
        ]
    }

    /// These intrinsics refocused from `from_mm` to `to_mm` (see the module doc): focal lengths scaled by
    /// `v(to) / v(from)` for a thin lens of `lens_focal_mm`, the principal point moved by `shift_px`, the radial
    /// coefficients scaled by `distortion_scale`.
    pub fn refocused(
        &self,
        lens_focal_mm: f64,
        from_mm: f64,
        to_mm: f64,
        shift_px: [f64; 2],
        distortion_scale: f64,
    ) -> Self {
        let v = |u: f64| lens_focal_mm * u / (u - lens_focal_mm);
        let m = v(to_mm) / v(from_mm);
        Self {
            fx: self.fx * m,
            fy: self.fy * m,
            cx: self.cx + shift_px[0],
            cy: self.cy + shift_px[1],
            k1: self.k1 * distortion_scale,
            k2: self.k2 * distortion_scale,
            k3: self.k3 * distortion_scale,
            ..*self
        }
    }
}

/// A stereo rig and its optics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigSpec {
    /// Name, used as the dataset folder (`narrow-100`).
    pub name: String,
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// Distance between the optical centres (mm).
    pub baseline_mm: f64,
    /// Distance at which toed-in optical axes meet (mm); 0 for parallel axes.
    pub convergence_mm: f64,
    /// Small extra rotation of the right camera (degrees, x-y-z Euler angles): real rigs are never perfectly aligned.
    pub right_misalignment_deg: [f64; 3],
    /// Distance in focus (mm).
    pub focus_mm: f64,
    /// Range of distances the lens can focus on (mm); `focus_mm` must lie inside.
    pub focus_range_mm: [f64; 2],
    /// Entrance-pupil diameter (mm): sets the defocus blur, `b_px = aperture · fx · |1/z − 1/z_focus|`.
    pub aperture_mm: f64,
    /// Standard deviation (pixels) of the in-focus point-spread function (diffraction, aberrations, sensor).
    pub optical_blur_px: f64,
    /// Relative brightness lost at the image corners (0 = none); the fall-off is quadratic in the radius.
    pub vignetting: f64,
    /// Standard deviation (px) of each interlaced field's horizontal offset: the line-sync jitter of analog video
    /// as a frame grabber digitises it (see `lusar_sim::render::sensor`). Default 0 (a progressive digital
    /// sensor, and the ideal lab); the paper's study sets the narrow (NTSC) rig's value from its error model.
    #[serde(default)]
    pub field_jitter_px: f64,
    /// Nominal distance (mm) from the left camera to the probe's marker (and to the board's centre).
    pub working_distance_mm: f64,
    /// Viewing direction's tilt from straight above the probe (degrees): about the probe's y axis (along the
    /// wires), then about its x axis (along the array).
    pub view_tilt_deg: [f64; 2],
    /// The left camera.
    pub left: Intrinsics,
    /// The right camera.
    pub right: Intrinsics,
}

/// Name (and dataset folder) of [`RigSpec::hd`].
pub const HD_NAME: &str = "hd";

/// Focal length (mm) of the narrow rig's lens, for the focus model: a 1/3-inch sensor 720 px wide (6.7 µm
/// pixels) at `fx = 550 px` (see `docs/virtual-lab.md`).
pub const NARROW_LENS_FOCAL_MM: f64 = 3.7;
/// Principal point shift (pixels) of the narrow rig between its 100 mm and 160 mm focus (assumed decentring of
/// the focusing group; the paper gives no figure).
pub const NARROW_FOCUS_SHIFT_PX: [f64; 2] = [2.5, -1.5];
/// Extra principal-point shift (pixels, x) of the narrow rig's right channel relative to its left between its
/// 100 mm and 160 mm focus: the two channels' focusing groups do not decentre alike, so refocusing changes the
/// relative offset of the two images, which a stale calibration reads as disparity. Pinned by one of the paper's
/// figures: the ~19-20 mm error of Table 3's stale rows (see `docs/virtual-lab.md`, "Focus change"); at 160 mm a
/// pixel of disparity is `z² / (fx · b)` = 160² / (542 · 5) ≈ 9.4 mm of depth.
pub const NARROW_FOCUS_CHANNEL_OFFSET_PX: f64 = 1.75;
/// Scale of the narrow rig's radial distortion coefficients at 160 mm focus relative to 100 mm (assumed).
pub const NARROW_FOCUS_DISTORTION_SCALE: f64 = 1.03;

/// Which of a stereo rig's two channels (the right one moves by the extra relative offset when refocused).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Channel {
    Left,
    Right,
}

/// Intrinsics moved along the focus model from `from_mm` to `to_mm`: the principal-point shifts and the distortion
/// change are per 60 mm of travel (100 -> 160 mm), scaled linearly; the focal lengths follow the thin lens.
fn focus_travel(i: &Intrinsics, channel: Channel, from_mm: f64, to_mm: f64) -> Intrinsics {
    let s = (to_mm - from_mm) / 60.0;
    let offset = match channel {
        Channel::Left => 0.0,
        Channel::Right => NARROW_FOCUS_CHANNEL_OFFSET_PX,
    };
    let dx = NARROW_FOCUS_SHIFT_PX[0] + offset;
    i.refocused(
        NARROW_LENS_FOCAL_MM,
        from_mm,
        to_mm,
        [dx * s, NARROW_FOCUS_SHIFT_PX[1] * s],
        1.0 + (NARROW_FOCUS_DISTORTION_SCALE - 1.0) * s,
    )
}

/// The narrow (laparoscope-like) rig's left camera at 100 mm focus: 720x486, ~75° horizontal field of view,
/// barrel distortion, non-square pixels of NTSC D1 (4:3 display of 720x486: `fy = 0.9 fx`).
pub const NARROW_LEFT_100: Intrinsics = Intrinsics {
    fx: 550.0,
    fy: 495.0,
    cx: 362.5,
    cy: 240.0,
    skew: 0.0,
    k1: -0.30,
    k2: 0.08,
    p1: 0.0005,
    p2: -0.0003,
    k3: 0.0,
};

/// The narrow rig's right camera at 100 mm focus (a little different from the left, as two real cameras are).
pub const NARROW_RIGHT_100: Intrinsics = Intrinsics {
    fx: 552.2,
    fy: 497.1,
    cx: 359.4,
    cy: 242.3,
    skew: 0.0,
    k1: -0.31,
    k2: 0.085,
    p1: -0.0004,
    p2: 0.0002,
    k3: 0.0,
};

impl RigSpec {
    /// The narrow rig focused at `focus_mm` (100 mm: the base intrinsics; another distance: refocused).
    pub fn narrow(focus_mm: f64) -> Self {
        let refocus = |i: &Intrinsics, channel: Channel| {
            if focus_mm == 100.0 {
                *i
            } else {
                focus_travel(i, channel, 100.0, focus_mm)
            }
        };
        Self {
            name: format!("narrow-{focus_mm:.0}"),
            width: 720,
            height: 486,
            baseline_mm: 5.0,
            convergence_mm: 0.0,
            right_misalignment_deg: [0.15, -0.3, 0.1],
            focus_mm,
            focus_range_mm: [30.0, 300.0],
            aperture_mm: 0.5,
            optical_blur_px: 0.6,
            vignetting: 0.35,
            working_distance_mm: focus_mm,
            view_tilt_deg: [20.0, 10.0],
            field_jitter_px: 0.0,
            left: refocus(&NARROW_LEFT_100, Channel::Left),
            right: refocus(&NARROW_RIGHT_100, Channel::Right),
        }
    }

    /// This rig with its focus moved from `focus_mm` to `to_mm` along the lab's focus model (the narrow lens's:
    /// thin-lens breathing, the focusing group's decentring and the channels' relative offset, each per mm of
    /// travel as [`RigSpec::narrow`] has them between 100 and 160 mm). Everything else (name, working distance)
    /// stays. `RigSpec::narrow(a).refocused_to(b)` is `RigSpec::narrow(b)` up to the distortion scale's
    /// compounding (a relative 1e-3 over 60 mm). An error when `to_mm` is outside the lens's focus range.
    pub fn refocused_to(&self, to_mm: f64) -> Result<Self> {
        let [near, far] = self.focus_range_mm;
        if !(to_mm.is_finite() && to_mm >= near && to_mm <= far) {
            return Err(invalid(
                format!("rig {}.focus_mm", self.name),
                format!("{to_mm} mm is outside the lens's focus range {near}-{far} mm"),
            ));
        }
        Ok(Self {
            focus_mm: to_mm,
            left: focus_travel(&self.left, Channel::Left, self.focus_mm, to_mm),
            right: focus_travel(&self.right, Channel::Right, self.focus_mm, to_mm),
            ..self.clone()
        })
    }

    /// The wide rig: two 1280x960 cameras 75 mm apart, toed in to meet at 150 mm, focused there.
    pub fn wide() -> Self {
        Self {
            name: "wide".into(),
            width: 1280,
            height: 960,
            baseline_mm: 75.0,
            convergence_mm: 150.0,
            right_misalignment_deg: [0.2, 0.1, -0.15],
            focus_mm: 150.0,
            focus_range_mm: [100.0, 1000.0],
            aperture_mm: 1.0,
            optical_blur_px: 0.7,
            vignetting: 0.25,
            field_jitter_px: 0.0,
            working_distance_mm: 150.0,
            view_tilt_deg: [15.0, 5.0],
            left: Intrinsics {
                fx: 1400.0,
                fy: 1400.0,
                cx: 641.3,
                cy: 478.2,
                skew: 0.0,
                k1: -0.08,
                k2: 0.06,
                p1: 0.0002,
                p2: 0.0001,
                k3: 0.0,
            },
            right: Intrinsics {
                fx: 1396.0,
                fy: 1395.2,
                cx: 636.9,
                cy: 482.5,
                skew: 0.0,
                k1: -0.075,
                k2: 0.055,
                p1: -0.0001,
                p2: 0.0003,
                k3: 0.0,
            },
        }
    }

    /// An HD stereo laparoscope close to the board ([`HD_NAME`]): two 1920x1080 progressive cameras 4 mm apart,
    /// ~70° horizontal field of view (`fx` 1370 px), moderate barrel distortion, held 90 mm from the target but
    /// focused at 60 mm with a 0.75 mm pupil, so the 5 mm squares are 66-90 px wide and defocused (blur diameter
    /// `0.75 · 1370 · (1/60 − 1/90)` ≈ 5.7 px at 90 mm), with strong vignetting: the imagery of issue 14's first
    /// case. With the board detector's half and full resolution only, 37 of its 40 board views are found complete;
    /// with the coarser levels, 40.
    pub fn hd() -> Self {
        let cam = |cx: f64, cy: f64, k1: f64| Intrinsics {
            fx: 1370.0,
            fy: 1370.0,
            cx,
            cy,
            skew: 0.0,
            k1,
            k2: 0.05,
            p1: 0.0002,
            p2: -0.0001,
            k3: 0.0,
        };
        Self {
            name: HD_NAME.into(),
            width: 1920,
            height: 1080,
            baseline_mm: 4.0,
            convergence_mm: 0.0,
            right_misalignment_deg: [0.1, -0.2, 0.1],
            focus_mm: 60.0,
            focus_range_mm: [20.0, 200.0],
            aperture_mm: 0.75,
            optical_blur_px: 0.8,
            vignetting: 0.45,
            field_jitter_px: 0.0,
            working_distance_mm: 90.0,
            view_tilt_deg: [15.0, 5.0],
            left: cam(963.1, 541.7, -0.12),
            right: cam(957.4, 538.9, -0.125),
        }
    }

    /// The left camera model.
    pub fn left_camera(&self) -> Result<CameraModel> {
        self.left.camera(self.width, self.height)
    }

    /// The right camera model.
    pub fn right_camera(&self) -> Result<CameraModel> {
        self.right.camera(self.width, self.height)
    }

    /// `right_from_left` (see the module doc).
    pub fn right_from_left(&self) -> Isometry3<f64> {
        let theta = if self.convergence_mm > 0.0 {
            (0.5 * self.baseline_mm / self.convergence_mm).atan()
        } else {
            0.0
        };
        let ry = |a: f64| Rotation3::from_axis_angle(&Vector3::y_axis(), a);
        let m = rotation_from_euler(
            EulerOrder::Xyz,
            self.right_misalignment_deg.map(f64::to_radians),
        );
        let rig_from_left = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_rotation_matrix(&ry(theta)),
        );
        let rig_from_right = Isometry3::from_parts(
            Translation3::new(self.baseline_mm, 0.0, 0.0),
            UnitQuaternion::from_rotation_matrix(&(ry(-theta) * m)),
        );
        rig_from_right.inverse() * rig_from_left
    }

    /// The stereo rig.
    pub fn stereo(&self) -> Result<StereoRig> {
        Ok(StereoRig::new(
            self.left_camera()?,
            self.right_camera()?,
            self.right_from_left(),
        )?)
    }

    /// Checks every field; `at` is the rig's path in the apparatus (`rigs[1]`).
    pub fn validate(&self, at: &str) -> Result<()> {
        let f = |name: &str| format!("{at}.{name}");
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(invalid(
                f("name"),
                format!(
                    "{:?} must be a non-empty folder name of letters, digits, - and _",
                    self.name
                ),
            ));
        }
        if !(16..=16384).contains(&self.width) || !(16..=16384).contains(&self.height) {
            return Err(invalid(
                f("width"),
                format!(
                    "{}x{} pixels is not an image size in 16..=16384",
                    self.width, self.height
                ),
            ));
        }
        positive(&f("baseline_mm"), self.baseline_mm)?;
        non_negative(&f("convergence_mm"), self.convergence_mm)?;
        if self.convergence_mm > 0.0 && self.convergence_mm < self.baseline_mm {
            return Err(invalid(
                f("convergence_mm"),
                format!(
                    "{} mm is nearer than the baseline ({} mm): the cameras would squint",
                    self.convergence_mm, self.baseline_mm
                ),
            ));
        }
        for (i, a) in self.right_misalignment_deg.iter().enumerate() {
            if !(a.is_finite() && a.abs() <= 10.0) {
                return Err(invalid(
                    format!("{at}.right_misalignment_deg[{i}]"),
                    format!("{a} is not within ±10°"),
                ));
            }
        }
        let [near, far] = self.focus_range_mm;
        if !(near > 0.0 && near < far && far.is_finite()) {
            return Err(invalid(
                f("focus_range_mm"),
                format!("[{near}, {far}] is not a range of positive distances"),
            ));
        }
        positive(&f("focus_mm"), self.focus_mm)?;
        if !(near..=far).contains(&self.focus_mm) {
            return Err(invalid(
                f("focus_mm"),
                format!(
                    "{} mm is outside the lens's focus range [{near}, {far}] mm",
                    self.focus_mm
                ),
            ));
        }
        non_negative(&f("aperture_mm"), self.aperture_mm)?;
        non_negative(&f("optical_blur_px"), self.optical_blur_px)?;
        if !(0.0..1.0).contains(&self.vignetting) {
            return Err(invalid(
                f("vignetting"),
                format!("{} is not in [0, 1)", self.vignetting),
            ));
        }
        positive(&f("working_distance_mm"), self.working_distance_mm)?;
        for (i, a) in self.view_tilt_deg.iter().enumerate() {
            if !(a.is_finite() && a.abs() < 80.0) {
                return Err(invalid(
                    format!("{at}.view_tilt_deg[{i}]"),
                    format!("{a} is not within ±80°"),
                ));
            }
        }
        for (side, i) in [("left", &self.left), ("right", &self.right)] {
            i.camera(self.width, self.height).map_err(|e| match e {
                SimError::Camera(source) => SimError::InvalidCamera {
                    field: format!("{at}.{side}"),
                    source,
                },
                other => other,
            })?;
            if !(0.0..=f64::from(self.width)).contains(&i.cx)
                || !(0.0..=f64::from(self.height)).contains(&i.cy)
            {
                return Err(invalid(
                    format!("{at}.{side}.cx"),
                    format!(
                        "principal point ({}, {}) is outside the {}x{} image",
                        i.cx, i.cy, self.width, self.height
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Checks that a value is finite and > 0.
pub(crate) fn positive(field: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        return Err(invalid(field, format!("{v} must be positive")));
    }
    Ok(())
}

/// Checks that a value is finite and >= 0.
pub(crate) fn non_negative(field: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(invalid(field, format!("{v} must not be negative")));
    }
    Ok(())
}

/// Checks that a value is finite and in `[lo, hi]`.
pub(crate) fn in_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if !(v.is_finite() && v >= lo && v <= hi) {
        return Err(invalid(field, format!("{v} is not in [{lo}, {hi}]")));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn narrow_focus_presets_differ_as_the_model_says() {
        let a = RigSpec::narrow(100.0);
        let b = RigSpec::narrow(160.0);
        let r = b.left.fx / a.left.fx;
        assert!(r < 1.0 && r > 0.97, "{r}");
        assert!((b.left.cx - a.left.cx - 2.5).abs() < 1e-12);
        a.validate("rigs[0]").unwrap();
        b.validate("rigs[1]").unwrap();
        RigSpec::wide().validate("rigs[2]").unwrap();
    }

    #[test]
    fn refocusing_a_rig_follows_the_narrow_presets_focus_model() {
        let a = RigSpec::narrow(100.0);
        let b = a.refocused_to(160.0).unwrap();
        let c = RigSpec::narrow(160.0);
        assert_eq!(b.left, c.left);
        assert_eq!(b.right, c.right);
        assert_eq!((b.focus_mm, b.name.as_str()), (160.0, "narrow-100"));
        // From 160 to 165 mm: the preset at 165 mm up to the distortion scale's compounding.
        let d = c.refocused_to(165.0).unwrap();
        let e = RigSpec::narrow(165.0);
        for (x, y) in [(&d.left, &e.left), (&d.right, &e.right)] {
            for (p, q) in x.to_array().iter().zip(y.to_array()) {
                assert!((p - q).abs() <= 1e-3 * q.abs().max(1e-3), "{p} against {q}");
            }
        }
        // The right channel moves by the extra offset relative to the left.
        let rel = (d.right.cx - c.right.cx) - (d.left.cx - c.left.cx);
        assert!((rel - NARROW_FOCUS_CHANNEL_OFFSET_PX * 5.0 / 60.0).abs() < 1e-12);
        assert!(a.refocused_to(20.0).is_err());
        assert!(a.refocused_to(f64::NAN).is_err());
    }

    #[test]
    fn baselines_and_toe_in() {
        let n = RigSpec::narrow(100.0).right_from_left();
        assert!((n.translation.vector.norm() - 5.0).abs() < 1e-9);
        let w = RigSpec::wide();
        let t = w.right_from_left();
        assert!((t.translation.vector.norm() - 75.0).abs() < 1e-9);
        // Both optical axes pass near the convergence point (0.5° misalignment allowed).
        let theta = (37.5f64 / 150.0).atan();
        let p_left = Vector3::new(0.0, 0.0, 150.0 / theta.cos());
        let p_right = t * nalgebra::Point3::from(p_left);
        assert!(p_right.x.abs() / p_right.z < 0.01, "{p_right}");
    }
}
