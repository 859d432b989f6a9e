//! The apparatus: every figure of the virtual lab, with the paper's values as defaults ([`Apparatus::paper`]).
//!
//! An apparatus is read from TOML ([`Apparatus::from_toml_str`]); every field is optional (missing fields keep the
//! paper's value), unknown fields are errors, and the result is checked ([`Apparatus::validate`]): negative
//! distances, impossible board sizes, a focus outside the lens's range, a probe outside every view and the like are
//! refused with the field's path and the reason.
//!
//! ## Conventions
//! Millimetres and radians inside; degrees only in fields named `_deg`. Reflectances are fractions of a white
//! diffuser (0-1). Each field's doc gives the source of its default: the paper where it states the figure, else
//! the reasoning behind the choice (summarised in `docs/virtual-lab.md`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError, invalid};
use crate::rig::{RigSpec, in_range, non_negative, positive};

/// Most board views one rig may be asked for. Calibrations use 10-50; a Monte-Carlo study repeats whole runs
/// rather than asking for more views. Every view's pose is drawn even when `--max-frames` renders few, so an
/// unbounded count would run without bound in time and memory.
pub const MAX_BOARD_VIEWS: usize = 10_000;

/// Most poses of one probe sweep (calibration, reconstruction, focus): the paper's have 16-30; the bound is the
/// same reasoning as [`MAX_BOARD_VIEWS`].
pub const MAX_SWEEP_POSES: usize = 10_000;

/// Most draws a pose sampler may try per accepted pose (default 200): with the counts above, a sampler that never
/// succeeds gives up after at most 10^8 cheap draws.
pub const MAX_ATTEMPTS_PER_POSE: usize = 10_000;

/// Largest board bow as a fraction of the board's half-diagonal (0.7 mm on the paper's board): the renderer treats
/// the bowed board's slope (at most `2 · MAX_BOW_FRACTION`, at the corners) as small: its pattern is read at the
/// hit's plane coordinates, its shading and footprint use the flat plane's normal, relative errors of the order of
/// the squared slope (below 0.16 %).
pub const MAX_BOW_FRACTION: f64 = 0.02;

/// The calibration board (a printed checkerboard on a white card).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoardTarget {
    /// Squares along the board's x and y axes. Default `[8, 10]` (the paper's 8x10 board: 7x9 inner corners).
    pub squares: [u32; 2],
    /// Square side (mm). Default 5 (the paper).
    pub square_mm: f64,
    /// White margin around the squares (mm). Default 5: a printed board's quiet zone, which detectors need.
    pub margin_mm: f64,
    /// Reflectance of the dark squares. Default 0.08 (matte black print).
    pub dark: f64,
    /// Reflectance of the bright squares and margin. Default 0.85 (white paper).
    pub bright: f64,
    /// Board views per rig. Default 20 (the paper).
    pub views: usize,
    /// Largest tilt of the board about its x and y axes (degrees). Default 35: varied views for calibration,
    /// short of the grazing angles where corners stop being measurable.
    pub max_tilt_deg: f64,
    /// Largest in-plane turn (degrees). Default 15: keeps corner 0 at the top left, where the detector puts it for
    /// 180°-symmetric boards like this one (7 + 9 inner corners is even).
    pub max_roll_deg: f64,
    /// Relative spread of the board's distance around the rig's working distance. Default 0.15.
    pub distance_spread: f64,
    /// Every board corner (margin included) must be this far inside both images (pixels). Default 8.
    pub view_margin_px: f64,
    /// The board's bow (mm): its surface is `z = bow · ρ² / R²` in the board frame, `ρ` the distance from the
    /// extent's centre and `R` the half-diagonal, so the outline's corners lie `bow` mm behind the centre (along
    /// the board's z, away from a camera that faces it when positive). Default 0 (flat). A card held flat by
    /// hand bows by a few tenths of a millimetre; calibration assumes it flat.
    pub bow_mm: f64,
}

impl Default for BoardTarget {
    fn default() -> Self {
        Self {
            squares: [8, 10],
            square_mm: 5.0,
            margin_mm: 5.0,
            dark: 0.08,
            bright: 0.85,
            views: 20,
            max_tilt_deg: 35.0,
            max_roll_deg: 15.0,
            distance_spread: 0.15,
            view_margin_px: 8.0,
            bow_mm: 0.0,
        }
    }
}

/// The probe's body (what occludes) and the look of its marker faces. The faces' geometry is the marker model
/// (`lusar_models::ProbeMarker`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProbeBody {
    /// Length of the body along the array (probe x, mm). Default 40 (a pick-up LUS probe's head; the array is 28).
    pub length_mm: f64,
    /// Half width of the body across the array (probe y, mm). Default 9: the preset's faces end at |y| ≈ 8.9 mm.
    pub half_width_mm: f64,
    /// Height of the body's flat top above the array (mm). Default 14 (`lusar_models`' preset, `PAPER_BODY_HEIGHT_MM`).
    pub height_mm: f64,
    /// Size of the tape on each face (mm, along and across). Default `[27, 9]`: the paper's 9 x 27 mm faces.
    pub tape_mm: [f64; 2],
    /// Reflectance of the body (dark plastic). Default 0.12.
    pub body: f64,
    /// Reflectance of the tape around the strips. Default 0.65: a light grey that contrasts with both square
    /// colours (the paper: "contrasting tape") and is not the squares' mean grey, where edge crossings between a
    /// square and the tape are ill-defined.
    pub tape: f64,
    /// Reflectance of the strips' dark squares. Default 0.08.
    pub dark: f64,
    /// Reflectance of the strips' bright squares. Default 0.85.
    pub bright: f64,
}

impl Default for ProbeBody {
    fn default() -> Self {
        Self {
            length_mm: 40.0,
            half_width_mm: 9.0,
            height_mm: lusar_models::marker::PAPER_BODY_HEIGHT_MM,
            tape_mm: lusar_models::marker::PAPER_FACE_SIZE_MM,
            body: 0.12,
            tape: 0.65,
            dark: 0.08,
            bright: 0.85,
        }
    }
}

/// Lighting and the sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Imaging {
    /// Grey level of a white (reflectance 1) surface facing the camera at the rig's working distance, at the image
    /// centre. Default 200: highlights stay below saturation at the nearer board distances.
    pub white_dn: f64,
    /// Exponent of the light's fall-off with distance (the laparoscope's light is at its tip). Default 2
    /// (inverse square); 0 turns the fall-off off.
    pub light_falloff: f64,
    /// Grey level of the background (what lies behind the objects). Default 45.
    pub background_dn: f64,
    /// Reflectance of the phantom's fiducial spheres. Default 0.9 (white plastic).
    pub fiducial: f64,
    /// Electrons at grey level 255 (full well). Default 8000: a small CCD/CMOS pixel.
    pub full_well_e: f64,
    /// Read noise (electrons). Default 12.
    pub read_noise_e: f64,
    /// Sub-samples per pixel side. Default 2: 4 rays per pixel; surfaces are box-filtered analytically on top.
    pub supersampling: u32,
}

impl Default for Imaging {
    fn default() -> Self {
        Self {
            white_dn: 200.0,
            light_falloff: 2.0,
            background_dn: 45.0,
            fiducial: 0.9,
            full_well_e: 8000.0,
            read_noise_e: 12.0,
            supersampling: 2,
        }
    }
}

/// The ultrasound transducer and the B-mode image it makes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Transducer {
    /// Length of the linear array = image width (mm). Default 28 (the paper).
    pub width_mm: f64,
    /// Image depth (mm). Default 20 (the paper).
    pub depth_mm: f64,
    /// Centre frequency (MHz). Default 10 (the paper); sets the attenuation.
    pub frequency_mhz: f64,
    /// Pixel spacing (x along the array, y in depth; mm/pixel). Default `[0.1, 0.1]` (280 x 200 pixels).
    pub spacing_mm: [f64; 2],
    /// Rotation of the image plane from its nominal place in the probe (degrees, x-y-z Euler). Default
    /// `[0.6, 1.2, -0.4]`: mounting is never perfect; the calibration has something to find.
    pub mount_rotation_deg: [f64; 3],
    /// Offset of the image plane from its nominal place (mm, probe axes). Default `[0.3, -0.2, 0.4]`.
    pub mount_offset_mm: [f64; 3],
    /// Full width at half maximum of the beam's elevation profile (mm): the slab a wire must cross. Default 1.2
    /// (a 10 MHz linear array near its elevation focus).
    pub elevation_fwhm_mm: f64,
    /// Axial FWHM of the point-spread function (mm). Default 0.3 (two cycles at 10 MHz: 2 x 0.154 mm).
    pub axial_fwhm_mm: f64,
    /// Lateral FWHM of the point-spread function (mm). Default 0.6 (about λ · f-number 4).
    pub lateral_fwhm_mm: f64,
    /// Attenuation (dB per cm per MHz, one way). Default 0.5 (soft tissue / agar).
    pub attenuation_db_cm_mhz: f64,
    /// Fraction of the round-trip attenuation the time-gain compensation restores. Default 0.7.
    pub tgc_fraction: f64,
    /// Mean speckle level relative to a wire echo (dB). Default -38 (a weakly scattering gel).
    pub speckle_db: f64,
    /// Electronic noise relative to a wire echo (dB). Default -55.
    pub noise_db: f64,
    /// Displayed dynamic range of the log compression (dB). Default 50.
    pub dynamic_range_db: f64,
    /// Exponent `m` of the pinhead's specular echo `cos^m θ` (θ between the surface normal and the beam). Default 4.
    pub specular_exponent: f64,
}

impl Default for Transducer {
    fn default() -> Self {
        Self {
            width_mm: 28.0,
            depth_mm: 20.0,
            frequency_mhz: 10.0,
            spacing_mm: [0.1, 0.1],
            mount_rotation_deg: [0.6, 1.2, -0.4],
            mount_offset_mm: [0.3, -0.2, 0.4],
            elevation_fwhm_mm: 1.2,
            axial_fwhm_mm: 0.3,
            lateral_fwhm_mm: 0.6,
            attenuation_db_cm_mhz: 0.5,
            tgc_fraction: 0.7,
            speckle_db: -38.0,
            noise_db: -55.0,
            dynamic_range_db: 50.0,
            specular_exponent: 4.0,
        }
    }
}

impl Transducer {
    /// Image size in pixels (columns, rows): `round(width / sx)`, `round(depth / sy)`.
    pub fn image_size(&self) -> [usize; 2] {
        [
            (self.width_mm / self.spacing_mm[0]).round() as usize,
            (self.depth_mm / self.spacing_mm[1]).round() as usize,
        ]
    }
}

/// The triple N-wire phantom's design (the phantom frame is `lusar_models::PhantomFiducials::paper`'s: fiducial
/// centres on an 80 x 60 mm frame, z down into the phantom).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhantomDesign {
    /// x of the Ns' centre line (mm). Default 40 (the middle of the 80 mm frame).
    pub centre_x_mm: f64,
    /// Distance between each N's parallel wires (mm). Default 12: the three Ns stay inside the 28 mm image over
    /// the calibration poses' lateral spread and rotations.
    pub n_width_mm: f64,
    /// How far the diagonal's ends are set in from the parallel wires' holes (mm). Default 1.5: 18 distinct holes.
    pub diagonal_inset_mm: f64,
    /// Depth of each N's plane (phantom z, mm). Default `[5, 10, 15]`: 5 mm apart, inside the 20 mm image.
    pub depths_mm: Vec<f64>,
    /// y of the front and back walls the wires run between (mm). Default `[0, 60]` (the frame's sides).
    pub wall_y_mm: [f64; 2],
    /// Centre of the 2.5 mm pinhead target (phantom frame, mm). Default `[15, 30, 10]`: beside the wires, 10 mm deep.
    pub pinhead_mm: [f64; 3],
    /// Pinhead diameter (mm). Default 2.5 (the paper).
    pub pinhead_diameter_mm: f64,
}

impl Default for PhantomDesign {
    fn default() -> Self {
        Self {
            centre_x_mm: 40.0,
            n_width_mm: 12.0,
            diagonal_inset_mm: 1.5,
            depths_mm: vec![5.0, 10.0, 15.0],
            wall_y_mm: [0.0, 60.0],
            pinhead_mm: [15.0, 30.0, 10.0],
            pinhead_diameter_mm: 2.5,
        }
    }
}

/// A sweep of probe poses around a nominal pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSweep {
    /// Number of poses.
    pub count: usize,
    /// Nominal position of the probe's origin (centre of the array's face) in the phantom frame (mm); the probe's
    /// axes are the phantom's there (array along x, elevation along y, beam along z).
    pub centre_mm: [f64; 3],
    /// Size of the cuboid (phantom axes x, y, z; mm) the positions are drawn from, uniformly.
    pub cuboid_mm: [f64; 3],
    /// Full ranges of the rotations about the probe's x, y, z axes (degrees), drawn uniformly in ±range/2
    /// (`R = Rx Ry Rz`).
    pub euler_range_deg: [f64; 3],
}

/// The pose samplers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoseSampling {
    /// Ultrasound calibration poses. Default: 30 poses in a 5 x 20 x 5 mm cuboid (the 20 mm along the wires),
    /// Euler ranges 23, 11, 23 degrees (the paper).
    pub calibration: ProbeSweep,
    /// Reconstruction poses over the pinhead. Default: 22 poses in 6 x 8 x 10 mm with 22, 16, 28 degrees (the
    /// paper); each pose is then slid along its elevation axis to put the pinhead in the image plane.
    pub reconstruction: ProbeSweep,
    /// Focus-study poses. Default: 16 poses as the calibration's, seen at 160 mm (the paper).
    pub focus: ProbeSweep,
    /// Largest elevation offset (mm) left between the pinhead and the image plane in reconstruction poses.
    /// Default 0.2 (the operator centres the target in the image).
    pub pinhead_elevation_jitter_mm: f64,
    /// Draws allowed per accepted pose before a sampler gives up. Default 200.
    pub max_attempts_per_pose: usize,
}

impl Default for PoseSampling {
    fn default() -> Self {
        Self {
            calibration: ProbeSweep {
                count: 30,
                centre_mm: [40.0, 30.0, 0.0],
                cuboid_mm: [5.0, 20.0, 5.0],
                euler_range_deg: [23.0, 11.0, 23.0],
            },
            reconstruction: ProbeSweep {
                count: 22,
                centre_mm: [15.0, 30.0, 0.0],
                cuboid_mm: [6.0, 8.0, 10.0],
                euler_range_deg: [22.0, 16.0, 28.0],
            },
            focus: ProbeSweep {
                count: 16,
                centre_mm: [40.0, 30.0, 0.0],
                cuboid_mm: [5.0, 20.0, 5.0],
                euler_range_deg: [23.0, 11.0, 23.0],
            },
            pinhead_elevation_jitter_mm: 0.2,
            max_attempts_per_pose: 200,
        }
    }
}

/// What a dataset part records.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Board views for stereo calibration.
    Board,
    /// N-wire ultrasound calibration: stereo images of the probe and ultrasound frames of the phantom.
    Calibration,
    /// Point reconstruction: stereo images and ultrasound frames of the pinhead.
    Reconstruction,
    /// The focus study: as calibration, at the far focus.
    Focus,
}

impl Kind {
    /// The folder name.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Board => "board",
            Kind::Calibration => "calibration",
            Kind::Reconstruction => "reconstruction",
            Kind::Focus => "focus",
        }
    }

    /// Parses a folder name.
    pub fn parse(s: &str) -> Option<Self> {
        [
            Kind::Board,
            Kind::Calibration,
            Kind::Reconstruction,
            Kind::Focus,
        ]
        .into_iter()
        .find(|k| k.name() == s)
    }
}

/// One part of the dataset: a kind recorded with a rig.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// The rig's name.
    pub rig: String,
    /// What is recorded.
    pub kind: Kind,
}

/// The whole apparatus.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Apparatus {
    /// The stereo rigs. Default: the narrow rig at 100 and 160 mm focus, and the wide rig.
    pub rigs: Vec<RigSpec>,
    /// The calibration board.
    pub board: BoardTarget,
    /// The probe's body and marker look.
    pub probe: ProbeBody,
    /// Lighting and sensor.
    pub imaging: Imaging,
    /// The ultrasound transducer.
    pub ultrasound: Transducer,
    /// The N-wire phantom and the pinhead.
    pub phantom: PhantomDesign,
    /// The pose samplers.
    pub poses: PoseSampling,
    /// The dataset's parts. Default: boards for every rig; calibration and reconstruction with `narrow-100` and
    /// `wide`; the focus study with `narrow-160`.
    pub jobs: Vec<Job>,
}

impl Default for Apparatus {
    fn default() -> Self {
        Self::paper()
    }
}

impl Apparatus {
    /// The paper's apparatus (see each field's doc).
    pub fn paper() -> Self {
        let job = |rig: &str, kind| Job {
            rig: rig.into(),
            kind,
        };
        Self {
            rigs: vec![
                RigSpec::narrow(100.0),
                RigSpec::narrow(160.0),
                RigSpec::wide(),
            ],
            board: BoardTarget::default(),
            probe: ProbeBody::default(),
            imaging: Imaging::default(),
            ultrasound: Transducer::default(),
            phantom: PhantomDesign::default(),
            poses: PoseSampling::default(),
            jobs: vec![
                job("narrow-100", Kind::Board),
                job("narrow-160", Kind::Board),
                job("wide", Kind::Board),
                job("narrow-100", Kind::Calibration),
                job("wide", Kind::Calibration),
                job("narrow-100", Kind::Reconstruction),
                job("wide", Kind::Reconstruction),
                job("narrow-160", Kind::Focus),
            ],
        }
    }

    /// The HD laparoscope preset: the paper's apparatus with one rig, [`RigSpec::hd`], and one part, its board
    /// views (`lusar simulate hd`): large, defocused, vignetted squares for the board detector.
    pub fn hd_laparoscope() -> Self {
        Self {
            rigs: vec![RigSpec::hd()],
            jobs: vec![Job {
                rig: crate::rig::HD_NAME.into(),
                kind: Kind::Board,
            }],
            ..Self::paper()
        }
    }

    /// Parses and validates an apparatus TOML file's text; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &Path) -> Result<Self> {
        let a: Apparatus = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            SimError::Config {
                path: source.to_path_buf(),
                line,
                message: e.message().to_string(),
            }
        })?;
        a.validate()?;
        Ok(a)
    }

    /// Reads and validates an apparatus TOML file.
    pub fn read_toml(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// The apparatus as TOML (reads back to the same values).
    pub fn to_toml(&self) -> Result<String> {
        toml_string(self)
    }

    /// The rig with a name.
    pub fn rig(&self, name: &str) -> Option<&RigSpec> {
        self.rigs.iter().find(|r| r.name == name)
    }

    /// Checks every field on its own and the combinations that cannot work (the pose samplers check views).
    pub fn validate(&self) -> Result<()> {
        if self.rigs.is_empty() {
            return Err(invalid("rigs", "the apparatus needs at least one rig"));
        }
        for (i, r) in self.rigs.iter().enumerate() {
            r.validate(&format!("rigs[{i}]"))?;
            if self.rigs[..i].iter().any(|q| q.name == r.name) {
                return Err(invalid(
                    format!("rigs[{i}].name"),
                    format!("two rigs are named {:?}", r.name),
                ));
            }
        }
        self.validate_board()?;
        self.validate_probe()?;
        self.validate_imaging()?;
        self.validate_ultrasound()?;
        self.validate_phantom()?;
        self.validate_poses()?;
        for (i, j) in self.jobs.iter().enumerate() {
            if self.rig(&j.rig).is_none() {
                return Err(invalid(
                    format!("jobs[{i}].rig"),
                    format!("no rig is named {:?}", j.rig),
                ));
            }
            if self.jobs[..i].contains(j) {
                return Err(invalid(
                    format!("jobs[{i}]"),
                    format!("{} with {} is listed twice", j.kind.name(), j.rig),
                ));
            }
        }
        Ok(())
    }

    fn validate_board(&self) -> Result<()> {
        let b = &self.board;
        let [sx, sy] = b.squares;
        if !(3..=200).contains(&sx) || !(3..=200).contains(&sy) {
            return Err(invalid(
                "board.squares",
                format!(
                    "{sx}x{sy} squares: a board needs 3 to 200 squares a side (at least 2x2 inner corners)"
                ),
            ));
        }
        positive("board.square_mm", b.square_mm)?;
        non_negative("board.margin_mm", b.margin_mm)?;
        in_range("board.dark", b.dark, 0.0, 1.0)?;
        in_range("board.bright", b.bright, 0.0, 1.0)?;
        let half_diagonal = crate::scene::board_half_diagonal(b);
        let most = MAX_BOW_FRACTION * half_diagonal;
        in_range("board.bow_mm", b.bow_mm, -most, most)?;
        if !(b.bright > b.dark) {
            return Err(invalid(
                "board.bright",
                format!("{} must be brighter than board.dark ({})", b.bright, b.dark),
            ));
        }
        if b.views == 0 {
            return Err(invalid("board.views", "0 views"));
        }
        if b.views > MAX_BOARD_VIEWS {
            return Err(invalid(
                "board.views",
                format!(
                    "{} views is more than MAX_BOARD_VIEWS ({MAX_BOARD_VIEWS})",
                    b.views
                ),
            ));
        }
        in_range("board.max_tilt_deg", b.max_tilt_deg, 0.0, 70.0)?;
        in_range("board.max_roll_deg", b.max_roll_deg, 0.0, 180.0)?;
        in_range("board.distance_spread", b.distance_spread, 0.0, 0.9)?;
        non_negative("board.view_margin_px", b.view_margin_px)?;
        Ok(())
    }

    fn validate_probe(&self) -> Result<()> {
        let p = &self.probe;
        positive("probe.length_mm", p.length_mm)?;
        positive("probe.half_width_mm", p.half_width_mm)?;
        positive("probe.height_mm", p.height_mm)?;
        positive("probe.tape_mm[0]", p.tape_mm[0])?;
        positive("probe.tape_mm[1]", p.tape_mm[1])?;
        for (name, v) in [
            ("probe.body", p.body),
            ("probe.tape", p.tape),
            ("probe.dark", p.dark),
            ("probe.bright", p.bright),
        ] {
            in_range(name, v, 0.0, 1.0)?;
        }
        if !(p.bright > p.dark) {
            return Err(invalid(
                "probe.bright",
                "the bright squares must be brighter than the dark ones",
            ));
        }
        Ok(())
    }

    fn validate_imaging(&self) -> Result<()> {
        let i = &self.imaging;
        in_range("imaging.white_dn", i.white_dn, 1.0, 255.0)?;
        in_range("imaging.light_falloff", i.light_falloff, 0.0, 4.0)?;
        in_range("imaging.background_dn", i.background_dn, 0.0, 255.0)?;
        in_range("imaging.fiducial", i.fiducial, 0.0, 1.0)?;
        positive("imaging.full_well_e", i.full_well_e)?;
        non_negative("imaging.read_noise_e", i.read_noise_e)?;
        if !(1..=8).contains(&i.supersampling) {
            return Err(invalid(
                "imaging.supersampling",
                format!("{} is not in 1..=8", i.supersampling),
            ));
        }
        Ok(())
    }

    fn validate_ultrasound(&self) -> Result<()> {
        let u = &self.ultrasound;
        positive("ultrasound.width_mm", u.width_mm)?;
        positive("ultrasound.depth_mm", u.depth_mm)?;
        positive("ultrasound.frequency_mhz", u.frequency_mhz)?;
        for (k, s) in u.spacing_mm.iter().enumerate() {
            positive(&format!("ultrasound.spacing_mm[{k}]"), *s)?;
        }
        let [w, h] = u.image_size();
        if !(16..=4096).contains(&w) || !(16..=4096).contains(&h) {
            return Err(invalid(
                "ultrasound.spacing_mm",
                format!("a {w}x{h}-pixel image: the spacing does not suit the image size"),
            ));
        }
        for (k, a) in u.mount_rotation_deg.iter().enumerate() {
            in_range(
                &format!("ultrasound.mount_rotation_deg[{k}]"),
                *a,
                -30.0,
                30.0,
            )?;
        }
        for (k, a) in u.mount_offset_mm.iter().enumerate() {
            in_range(&format!("ultrasound.mount_offset_mm[{k}]"), *a, -10.0, 10.0)?;
        }
        positive("ultrasound.elevation_fwhm_mm", u.elevation_fwhm_mm)?;
        positive("ultrasound.axial_fwhm_mm", u.axial_fwhm_mm)?;
        positive("ultrasound.lateral_fwhm_mm", u.lateral_fwhm_mm)?;
        non_negative("ultrasound.attenuation_db_cm_mhz", u.attenuation_db_cm_mhz)?;
        in_range("ultrasound.tgc_fraction", u.tgc_fraction, 0.0, 1.0)?;
        in_range("ultrasound.speckle_db", u.speckle_db, -120.0, 0.0)?;
        in_range("ultrasound.noise_db", u.noise_db, -120.0, 0.0)?;
        in_range(
            "ultrasound.dynamic_range_db",
            u.dynamic_range_db,
            10.0,
            120.0,
        )?;
        non_negative("ultrasound.specular_exponent", u.specular_exponent)?;
        Ok(())
    }

    fn validate_phantom(&self) -> Result<()> {
        let p = &self.phantom;
        positive("phantom.n_width_mm", p.n_width_mm)?;
        non_negative("phantom.diagonal_inset_mm", p.diagonal_inset_mm)?;
        if !(2.0 * p.diagonal_inset_mm < p.n_width_mm) {
            return Err(invalid(
                "phantom.diagonal_inset_mm",
                format!(
                    "{} mm from each side leaves no diagonal in a {} mm N",
                    p.diagonal_inset_mm, p.n_width_mm
                ),
            ));
        }
        if p.depths_mm.is_empty() {
            return Err(invalid(
                "phantom.depths_mm",
                "the phantom needs at least one N",
            ));
        }
        for (k, d) in p.depths_mm.iter().enumerate() {
            positive(&format!("phantom.depths_mm[{k}]"), *d)?;
            if k > 0 && !(*d > p.depths_mm[k - 1]) {
                return Err(invalid(
                    format!("phantom.depths_mm[{k}]"),
                    "the Ns must be listed from the shallowest down, at distinct depths",
                ));
            }
        }
        let [y0, y1] = p.wall_y_mm;
        if !(y0.is_finite() && y1.is_finite() && y1 - y0 >= 10.0) {
            return Err(invalid(
                "phantom.wall_y_mm",
                format!("walls at y = {y0} and {y1} mm: the wires must be at least 10 mm long"),
            ));
        }
        if !p.pinhead_mm.iter().all(|v| v.is_finite()) || !p.centre_x_mm.is_finite() {
            return Err(invalid("phantom.pinhead_mm", "positions must be finite"));
        }
        positive("phantom.pinhead_diameter_mm", p.pinhead_diameter_mm)?;
        Ok(())
    }

    fn validate_poses(&self) -> Result<()> {
        let p = &self.poses;
        for (name, s) in [
            ("calibration", &p.calibration),
            ("reconstruction", &p.reconstruction),
            ("focus", &p.focus),
        ] {
            if s.count == 0 {
                return Err(invalid(format!("poses.{name}.count"), "0 poses"));
            }
            if s.count > MAX_SWEEP_POSES {
                return Err(invalid(
                    format!("poses.{name}.count"),
                    format!(
                        "{} poses is more than MAX_SWEEP_POSES ({MAX_SWEEP_POSES})",
                        s.count
                    ),
                ));
            }
            for k in 0..3 {
                non_negative(&format!("poses.{name}.cuboid_mm[{k}]"), s.cuboid_mm[k])?;
                in_range(
                    &format!("poses.{name}.euler_range_deg[{k}]"),
                    s.euler_range_deg[k],
                    0.0,
                    120.0,
                )?;
                if !s.centre_mm[k].is_finite() {
                    return Err(invalid(
                        format!("poses.{name}.centre_mm[{k}]"),
                        "must be finite",
                    ));
                }
            }
        }
        non_negative(
            "poses.pinhead_elevation_jitter_mm",
            p.pinhead_elevation_jitter_mm,
        )?;
        if !(1..=MAX_ATTEMPTS_PER_POSE).contains(&p.max_attempts_per_pose) {
            return Err(invalid(
                "poses.max_attempts_per_pose",
                format!(
                    "{} is not in 1..=MAX_ATTEMPTS_PER_POSE ({MAX_ATTEMPTS_PER_POSE})",
                    p.max_attempts_per_pose
                ),
            ));
        }
        Ok(())
    }
}

/// Serialises to TOML with the workspace's parse-only `toml` (no serializer feature): through `serde_json`'s value
/// tree and a small emitter.
fn toml_string<T: Serialize>(value: &T) -> Result<String> {
    crate::toml_out::to_toml("apparatus", value)
}
