//! The phantom's pose from its fiducials: `camera_from_phantom` with the FRE and the 6x6 covariance.
//!
//! ## Fiducial centres
//! - **Picked:** a file of pixel positions picked by hand ([`read_picked`]), one row per fiducial:
//!   CSV `name,left_u,left_v,right_u,right_v` (a header line starting with `name` and `#` comments allowed), or JSON
//!   `{"fiducials": [{"name": "F1", "left": [u, v], "right": [u, v]}, ...]}` (chosen by the `.json` extension).
//!   Pixels are distorted image coordinates, `(0, 0)` the centre of the top-left pixel. Names must be the model's.
//! - **Detected:** bright round blobs in both images (`lusar_vision::blob`); candidate stereo pairs are the
//!   left/right blobs within [`PhantomConfig::max_epipolar_px`] of each other's epipolar lines, triangulated in
//!   front of the rig. Fiducials are assigned to pairs (each blob used once) by depth-first search over the
//!   assignments whose pairwise distances all agree with the model's within
//!   [`PhantomConfig::distance_tolerance_mm`] plus `DISTANCE_GATE_SIGMAS` standard deviations of the measured
//!   distance (from the triangulation covariances at [`PhantomConfig::sigma_px`]); the assignment with the most
//!   fiducials, then the lowest FRE of its rigid fit, wins.
//!   When a different assignment of as many fiducials has an FRE within `AMBIGUITY_RATIO` of the best, the
//!   phantom is "not registered" (ambiguous) rather than guessed.
//!
//! ## Registration
//! As the paper's probe method (`triangulate_register::fit_rigid`): refined triangulation with covariance, absolute
//! orientation (unweighted, or weighted by the triangulation covariances), covariance by first-order propagation.

use std::path::Path;

use lusar_camera::StereoRig;
use lusar_geometry::registration::register_rigid;
use lusar_geometry::transform::isometry_from_params;
use lusar_geometry::triangulation::{Method, triangulate};
use lusar_geometry::view::View;
use lusar_models::fiducials::PhantomFiducials;
use lusar_vision::{BlobConfig, GreyImage, detect_blobs};
use nalgebra::{Isometry3, Matrix3, Matrix6, Point2, Point3};
use serde::Deserialize;

use crate::detect::check_image_sizes;
use crate::error::{Result, TrackingError};
use crate::pose::NotTracked;
use crate::triangulate_register::{MIN_STEREO_POINTS, fit_rigid};

/// Default fiducial-centre noise (px per axis): a blob centroid is good to ~0.05 px on clean discs, a hand-picked
/// centre to a few tenths; 0.3 px covers both.
pub const DEFAULT_FIDUCIAL_SIGMA_PX: f64 = 0.3;
/// Default epipolar tolerance for blob pairs (px): blob centres are noisier than corners.
pub const DEFAULT_FIDUCIAL_EPIPOLAR_PX: f64 = 3.0;
/// Default tolerance (mm) on the inter-fiducial distances during matching: the narrow rig's depth error for a
/// fiducial ~150 mm away is about a millimetre.
pub const DEFAULT_DISTANCE_TOLERANCE_MM: f64 = 3.0;
/// Inter-fiducial distances may differ from the model's by [`PhantomConfig::distance_tolerance_mm`] plus this many
/// of their own standard deviations (from the two triangulation covariances): the narrow rig's depth error grows
/// as depth² / baseline, several millimetres for fiducials 150 mm away, which no fixed tolerance fits both rigs.
pub(crate) const DISTANCE_GATE_SIGMAS: f64 = 4.0;
/// A second assignment whose FRE is below this multiple of the best one's makes the match ambiguous.
pub(crate) const AMBIGUITY_RATIO: f64 = 3.0;
/// FRE floor (mm) of the ambiguity test: an exact fit (FRE ~0) must not make every other assignment "ambiguous"
/// only because it is a few times a tiny number; 0.05 mm is below any stereo rig's fiducial error.
pub(crate) const MIN_FRE_FOR_AMBIGUITY_MM: f64 = 0.05;
/// Most blobs considered per image (the brightest): the assignment search is exponential in the candidates.
pub(crate) const MAX_BLOBS: usize = 16;
/// Largest picked-fiducial file read (bytes).
pub(crate) const MAX_PICKED_BYTES: u64 = 1 << 20;

/// Options of the phantom registration.
#[derive(Clone, Debug, PartialEq)]
pub struct PhantomConfig {
    /// Fiducial-centre noise (px per axis) for the covariance. Default [`DEFAULT_FIDUCIAL_SIGMA_PX`].
    pub sigma_px: f64,
    /// Weight the registration by the triangulation covariances. Default `false` (the paper's registration).
    pub weighted: bool,
    /// Largest epipolar distance of a blob pair (px). Default [`DEFAULT_FIDUCIAL_EPIPOLAR_PX`].
    pub max_epipolar_px: f64,
    /// Tolerance on inter-fiducial distances (mm). Default [`DEFAULT_DISTANCE_TOLERANCE_MM`].
    pub distance_tolerance_mm: f64,
    /// Blob detection. Default `BlobConfig::default()`.
    pub blob: BlobConfig,
}

impl Default for PhantomConfig {
    fn default() -> Self {
        PhantomConfig {
            sigma_px: DEFAULT_FIDUCIAL_SIGMA_PX,
            weighted: false,
            max_epipolar_px: DEFAULT_FIDUCIAL_EPIPOLAR_PX,
            distance_tolerance_mm: DEFAULT_DISTANCE_TOLERANCE_MM,
            blob: BlobConfig::default(),
        }
    }
}

/// One fiducial's picked (or detected) pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct PickedFiducial {
    /// The model's name of the fiducial.
    pub name: String,
    /// Its centre in the left image.
    pub left: Point2<f64>,
    /// Its centre in the right image.
    pub right: Point2<f64>,
}

/// The phantom's pose.
#[derive(Clone, Debug, PartialEq)]
pub struct PhantomPose {
    /// Phantom coordinates to left-camera coordinates.
    pub camera_from_phantom: Isometry3<f64>,
    /// 6x6 covariance of `[rvec, tvec]` of `camera_from_phantom` (rad², mm²).
    pub covariance: Matrix6<f64>,
    /// The fiducial registration error (mm, RMS).
    pub fre_mm: f64,
    /// The pixel noise σ of the covariance (px per axis, the configured one).
    pub sigma_px: f64,
    /// The fiducials used with their pixels.
    pub fiducials: Vec<PickedFiducial>,
    /// Each used fiducial's triangulated centre (left-camera coordinates, mm), in the order of `fiducials`.
    pub triangulated_mm: Vec<Point3<f64>>,
    /// Each used fiducial's residual distance after registration (mm).
    pub residuals_mm: Vec<f64>,
}

/// The outcome of a phantom registration.
#[allow(clippy::large_enum_variant)] // one per call: boxing would only add an allocation
#[derive(Clone, Debug, PartialEq)]
pub enum PhantomOutcome {
    /// A pose.
    Registered(PhantomPose),
    /// No pose, and why.
    NotRegistered(NotTracked),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonPicked {
    fiducials: Vec<JsonFiducial>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonFiducial {
    name: String,
    left: [f64; 2],
    right: [f64; 2],
}

fn config_error(path: &Path, line: Option<usize>, message: String) -> TrackingError {
    TrackingError::Config {
        path: path.to_path_buf(),
        line,
        message,
    }
}

/// Parses the CSV form (see the module documentation); `source` names the text in errors.
pub fn parse_picked_csv(text: &str, source: &Path) -> Result<Vec<PickedFiducial>> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() || (out.is_empty() && line.to_ascii_lowercase().starts_with("name")) {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 5 {
            return Err(config_error(
                source,
                Some(i + 1),
                format!(
                    "expected name,left_u,left_v,right_u,right_v, got {} fields",
                    fields.len()
                ),
            ));
        }
        let mut v = [0.0; 4];
        for (k, f) in fields[1..].iter().enumerate() {
            v[k] = f
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    config_error(source, Some(i + 1), format!("{f:?} is not a finite number"))
                })?;
        }
        out.push(PickedFiducial {
            name: fields[0].to_string(),
            left: Point2::new(v[0], v[1]),
            right: Point2::new(v[2], v[3]),
        });
    }
    Ok(out)
}

/// Parses the JSON form (see the module documentation).
pub fn parse_picked_json(text: &str, source: &Path) -> Result<Vec<PickedFiducial>> {
    let parsed: JsonPicked = serde_json::from_str(text).map_err(|e| TrackingError::ConfigJson {
        path: source.to_path_buf(),
        source: e,
    })?;
    parsed
        .fiducials
        .into_iter()
        .map(|f| {
            if f.left.iter().chain(&f.right).all(|x| x.is_finite()) {
                Ok(PickedFiducial {
                    name: f.name,
                    left: Point2::new(f.left[0], f.left[1]),
                    right: Point2::new(f.right[0], f.right[1]),
                })
            } else {
                Err(config_error(
                    source,
                    None,
                    format!("fiducial `{}` has a non-finite pixel", f.name),
                ))
            }
        })
        .collect()
}

/// Reads a picked-fiducial file (JSON by extension `.json`, CSV otherwise). A file with fewer than
/// 3 fiducials (an empty one, say) is refused as a [`TrackingError::Config`] naming it.
pub fn read_picked(path: impl AsRef<Path>) -> Result<Vec<PickedFiducial>> {
    let path = path.as_ref();
    let io = |source| TrackingError::Io {
        path: path.to_path_buf(),
        source,
    };
    let len = std::fs::metadata(path).map_err(io)?.len();
    if len > MAX_PICKED_BYTES {
        return Err(config_error(
            path,
            None,
            format!("{len} bytes: not a picked-fiducial file"),
        ));
    }
    let text = std::fs::read_to_string(path).map_err(io)?;
    let picked = if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        parse_picked_json(&text, path)?
    } else {
        parse_picked_csv(&text, path)?
    };
    // A file that cannot register anything is bad input, named as such (not "phantom not registered").
    if picked.len() < MIN_STEREO_POINTS {
        return Err(config_error(
            path,
            None,
            format!(
                "{} picked fiducial(s); a registration needs at least {MIN_STEREO_POINTS}",
                picked.len()
            ),
        ));
    }
    Ok(picked)
}

/// A triangulated pair: point, covariance per unit pixel variance.
fn triangulate_pair(
    rig: &StereoRig,
    l: Point2<f64>,
    r: Point2<f64>,
) -> Option<(Point3<f64>, Matrix3<f64>)> {
    let (lv, rv) = (rig.left_view(), rig.right_view());
    let views: [&dyn View; 2] = [&lv, &rv];
    let t = triangulate(&views, &[l, r], Method::Refined, 1.0).ok()?;
    (t.point.z > 0.0).then_some((t.point, t.covariance))
}

/// Registers the phantom to fiducial centres given by name (picked by hand, or matched by [`phantom_from_images`]).
pub fn phantom_from_picked(
    rig: &StereoRig,
    fiducials: &PhantomFiducials,
    picked: &[PickedFiducial],
    config: &PhantomConfig,
) -> Result<PhantomOutcome> {
    fiducials.validate()?;
    if !(config.sigma_px.is_finite() && config.sigma_px > 0.0) {
        return Err(TrackingError::InvalidInput(format!(
            "fiducial sigma must be positive, got {}",
            config.sigma_px
        )));
    }
    let (mut model, mut measured, mut covs, mut used) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (i, p) in picked.iter().enumerate() {
        let Some(f) = fiducials.fiducials.iter().find(|f| f.name == p.name) else {
            return Err(TrackingError::InvalidInput(format!(
                "picked fiducial `{}` is not in `{}`",
                p.name, fiducials.name
            )));
        };
        if picked[..i].iter().any(|q| q.name == p.name) {
            return Err(TrackingError::InvalidInput(format!(
                "fiducial `{}` is picked twice",
                p.name
            )));
        }
        let Some((x, c)) = triangulate_pair(rig, p.left, p.right) else {
            continue;
        };
        model.push(f.position);
        measured.push(x);
        covs.push(c);
        used.push(p.clone());
    }
    if used.len() < MIN_STEREO_POINTS {
        return Ok(PhantomOutcome::NotRegistered(NotTracked::TooFewPoints {
            what: "triangulated fiducials",
            got: used.len(),
            needed: MIN_STEREO_POINTS,
        }));
    }
    let fit = match fit_rigid(&model, &measured, &covs, config.weighted) {
        Ok(f) => f,
        Err(reason) => return Ok(PhantomOutcome::NotRegistered(reason)),
    };
    let camera_from_phantom = isometry_from_params(&fit.params);
    let residuals_mm = model
        .iter()
        .zip(&measured)
        .map(|(m, a)| (camera_from_phantom * m - a).norm())
        .collect();
    let cov = fit.unit_covariance * (config.sigma_px * config.sigma_px);
    Ok(PhantomOutcome::Registered(PhantomPose {
        camera_from_phantom,
        covariance: 0.5 * (cov + cov.transpose()),
        fre_mm: fit.fre_mm,
        sigma_px: config.sigma_px,
        fiducials: used,
        triangulated_mm: measured,
        residuals_mm,
    }))
}

/// A candidate stereo pair of blobs.
struct Candidate {
    left: usize,
    right: usize,
    point: Point3<f64>,
    /// Its triangulation covariance (mm², for the configured centre noise).
    cov: Matrix3<f64>,
}

/// Depth-first search state of the fiducial assignment.
struct Search<'a> {
    model: &'a [Point3<f64>],
    cands: &'a [Candidate],
    tol: f64,
    /// Every complete assignment: (count, assignment). They are ranked afterwards by their rigid fit's FRE.
    best: Vec<(usize, Vec<Option<usize>>)>,
}

impl Search<'_> {
    fn run(&mut self, i: usize, current: &mut Vec<Option<usize>>) {
        if i == self.model.len() {
            let count = current.iter().flatten().count();
            if count >= MIN_STEREO_POINTS {
                self.best.push((count, current.clone()));
            }
            return;
        }
        for (k, c) in self.cands.iter().enumerate() {
            let clash = current.iter().flatten().any(|&j| {
                let o = &self.cands[j];
                o.left == c.left || o.right == c.right
            });
            if clash {
                continue;
            }
            let mut ok = true;
            for (j, a) in current.iter().enumerate() {
                if let Some(a) = a {
                    let dm = (self.model[i] - self.model[j]).norm();
                    let o = &self.cands[*a];
                    let d = c.point - o.point;
                    let dd = d.norm();
                    // The distance's own standard deviation along the line between the two centres.
                    let u = d / dd.max(f64::MIN_POSITIVE);
                    let sd = (u.transpose() * (c.cov + o.cov) * u)[0].max(0.0).sqrt();
                    if (dm - dd).abs() > self.tol + DISTANCE_GATE_SIGMAS * sd {
                        ok = false;
                        break;
                    }
                }
            }
            if ok {
                current.push(Some(k));
                self.run(i + 1, current);
                current.pop();
            }
        }
        current.push(None);
        self.run(i + 1, current);
        current.pop();
    }
}

/// Detects the fiducials as bright round blobs in both images, matches them to the model (see the module
/// documentation) and registers the phantom.
pub fn phantom_from_images(
    rig: &StereoRig,
    fiducials: &PhantomFiducials,
    left: &GreyImage,
    right: &GreyImage,
    config: &PhantomConfig,
) -> Result<PhantomOutcome> {
    fiducials.validate()?;
    check_image_sizes(rig, left, right)?;
    let mut bl = detect_blobs(left, &config.blob)?;
    let mut br = detect_blobs(right, &config.blob)?;
    bl.truncate(MAX_BLOBS);
    br.truncate(MAX_BLOBS);
    if bl.is_empty() || br.is_empty() {
        return Ok(PhantomOutcome::NotRegistered(NotTracked::NoMarker));
    }
    let mut cands = Vec::new();
    for (i, a) in bl.iter().enumerate() {
        for (j, b) in br.iter().enumerate() {
            let (l, r) = (Point2::new(a.xy[0], a.xy[1]), Point2::new(b.xy[0], b.xy[1]));
            if rig
                .epipolar_distance(&l, &r)
                .is_ok_and(|d| d <= config.max_epipolar_px)
                && let Some((point, unit_cov)) = triangulate_pair(rig, l, r)
            {
                cands.push(Candidate {
                    left: i,
                    right: j,
                    point,
                    cov: unit_cov * (config.sigma_px * config.sigma_px),
                });
            }
        }
    }
    let model = fiducials.positions();
    let mut search = Search {
        model: &model,
        cands: &cands,
        tol: config.distance_tolerance_mm,
        best: Vec::new(),
    };
    search.run(0, &mut Vec::new());
    let Some(max_count) = search.best.iter().map(|b| b.0).max() else {
        return Ok(PhantomOutcome::NotRegistered(NotTracked::TooFewPoints {
            what: "fiducials matched to the model",
            got: 0,
            needed: MIN_STEREO_POINTS,
        }));
    };
    // Rank the largest assignments by the FRE of their rigid fit: the distances alone cannot tell a near-symmetric
    // layout's permutations apart (the paper's 80 x 60 mm frame with one fiducial raised 10 mm changes the
    // distances by only 0.6 mm, under the narrow rig's depth error), its rigid fit can (5 mm residuals).
    let mut top: Vec<(f64, &Vec<Option<usize>>)> = search
        .best
        .iter()
        .filter(|b| b.0 == max_count)
        .filter_map(|b| {
            let (m, c): (Vec<Point3<f64>>, Vec<Point3<f64>>) =
                b.1.iter()
                    .enumerate()
                    .filter_map(|(i, a)| a.map(|k| (model[i], cands[k].point)))
                    .unzip();
            register_rigid(&m, &c).ok().map(|r| (r.fre, &b.1))
        })
        .collect();
    top.sort_by(|a, b| a.0.total_cmp(&b.0));
    if top.is_empty() {
        return Ok(PhantomOutcome::NotRegistered(NotTracked::TooFewPoints {
            what: "fiducials matched to the model",
            got: 0,
            needed: MIN_STEREO_POINTS,
        }));
    }
    if top.len() > 1 && top[1].0 < AMBIGUITY_RATIO * top[0].0.max(MIN_FRE_FOR_AMBIGUITY_MM) {
        return Ok(PhantomOutcome::NotRegistered(NotTracked::IllConditioned {
            detail: format!(
                "ambiguous fiducial match: two assignments of {max_count} fiducials fit the model (FRE {:.3} and \
                 {:.3} mm)",
                top[0].0, top[1].0
            ),
            source: None,
        }));
    }
    let picked: Vec<PickedFiducial> = top[0]
        .1
        .iter()
        .enumerate()
        .filter_map(|(i, a)| {
            a.map(|k| {
                let c = &cands[k];
                PickedFiducial {
                    name: fiducials.fiducials[i].name.clone(),
                    left: Point2::new(bl[c.left].xy[0], bl[c.left].xy[1]),
                    right: Point2::new(br[c.right].xy[0], br[c.right].xy[1]),
                }
            })
        })
        .collect();
    phantom_from_picked(rig, fiducials, &picked, config)
}
