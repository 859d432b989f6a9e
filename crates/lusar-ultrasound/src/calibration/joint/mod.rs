//! The joint bundle adjustment of a tracked N-wire calibration: `probe_from_image`, every frame's marker pose,
//! `camera_from_phantom` and the stereo rig's parameters estimated at once from everything the cameras and the
//! ultrasound saw.
//!
//! # Why
//! The two-step calibration (track each frame, register the phantom, then solve `probe_from_image` from the
//! frames' `probe_from_phantom`) treats the poses as exact. On a 5 mm-baseline laparoscope they are not: each pose's
//! depth is ~20 times less certain than its lateral position, the phantom's registration error is shared by every
//! frame, and the rig's calibration error is shared by everything. The echoes are metric evidence about all of them
//! (the wires' geometry is known to a fraction of a millimetre), so a joint estimate lets them correct the poses,
//! and lets the posterior covariance of `probe_from_image` include what the poses, the phantom and the rig do not
//! know.
//!
//! # Unknowns (parameter blocks, `[rvec, tvec]` for poses)
//! - `ψ = probe_from_image` (6; the pixel spacing is held at its known value),
//! - `φ = camera_from_phantom` (6),
//! - `ξ_i = camera_from_probe` of every frame (6 each; eliminated by the Schur complement),
//! - `θ_L`, `θ_R` (10 each: `fx, fy, cx, cy, skew, k1, k2, p1, p2, k3`) and `η = right_from_left` (6): the rig,
//!   under a Gaussian prior from its calibration covariance ([`RigPrior`]); components the calibration held fixed
//!   (zero variance, e.g. the skew) are held fixed here, and without a covariance the whole rig is held.
//!
//! # Observations (each whitened by its class's σ)
//! - the marker's corners in the left and right images: `π(θ_L, T(ξ_i) m) − q`, `π(θ_R, T(η) T(ξ_i) m) − q`
//!   (`lusar_camera::calibration`'s residual blocks), σ_c;
//! - the phantom's fiducials in both images: the same with `φ` and the fiducial's model position, σ_f;
//! - every wire echo: its in-plane distance from where its wire, carried through `φ`, `ξ_i` and `ψ`, crosses the
//!   image ([`residuals`]), σ_e, under a Huber loss at [`JointOptions::echo_huber_sigmas`];
//! - the rig prior `L⁻¹(x − x₀)` with `Σ = L Lᵀ`.
//!
//! Under Gaussian noise of the given σ's this is the maximum-likelihood estimate of all unknowns, and the
//! inverse of `JᵀJ` (whitened) at the solution is its covariance: the Cramér-Rao bound evaluated at the estimate.
//!
//! # Noise levels (variance components)
//! σ_c and σ_e start at the caller's values and are re-estimated from the fit ([`JointOptions::variance_passes`]
//! times): `σ² ← σ² · Σ r̃² / r`, with `r̃` the whitened residuals of the class and `r = m − tr(Σ J̃ᵀJ̃)` its
//! redundancy (`m` residuals less the share of the parameters they determine, with `Σ` the unscaled covariance of
//! every unknown, poses included): Helmert's variance component estimation. The trace matters: on a narrow rig
//! the echoes fix much of every pose's depth, so `m − 6` would overstate their redundancy and underestimate σ_e by
//! ~10%. σ_f (8 residuals per
//! registration) is too poorly determined by its own residuals and stays as given.
//!
//! # Covariance
//! `(J̃ᵀJ̃)⁻¹` of the whitened problem at the solution (`lsq::VarianceScale::Unscaled`), with the poses
//! marginalised: [`JointCalibration::covariance`] over `[ψ, φ, θ_L, θ_R, η]`.

pub(crate) mod residuals;

use lusar_camera::CameraModel;
use lusar_camera::calibration::{
    BoardCornerResidual, IntrinsicsMap, RightCornerResidual, StereoCalibration,
};
use lusar_geometry::lsq::{
    BlockId, CovarianceOptions, Loss, Problem, ResidualBlock, SolverOptions, Summary,
    VarianceScale, covariance, solve,
};
use lusar_geometry::transform::{isometry_from_params, params_from_isometry};
use nalgebra::{DMatrix, DVector, Isometry3, Point2, Point3, Vector6};

use super::UsCalibration;
use super::refine::RefinedCalibration;
use crate::config::phantom::PhantomDefinition;
use crate::error::{Result, UltrasoundError};
use residuals::{EchoResidual, GaussianPrior, Whitened};

/// Parameters of the rig prior: `θ_L (10), θ_R (10), rvec (3), tvec (3)` (the layout of
/// `StereoCalibration::covariance`).
pub const RIG_PARAMETERS: usize = 26;
/// Rows and columns of [`JointCalibration::covariance`]: `ψ (6), φ (6)` and the rig's [`RIG_PARAMETERS`].
pub const JOINT_PARAMETERS: usize = 12 + RIG_PARAMETERS;
/// A prior variance at or below this is a component the calibration held fixed (its covariance rows are zero).
const FIXED_VARIANCE: f64 = 0.0;
/// A class with fewer redundant residuals than this keeps its σ: its own residuals say too little about it
/// (the relative SD of a variance estimated from r residuals is √(2/r), 30% at 20).
const MIN_REDUNDANCY: f64 = 20.0;

/// The stereo rig as the adjustment starts from it, with the prior on its parameters.
#[derive(Clone, Debug)]
pub struct RigPrior {
    /// Left camera.
    pub left: CameraModel,
    /// Right camera.
    pub right: CameraModel,
    /// `right_from_left`.
    pub right_from_left: Isometry3<f64>,
    /// Covariance of `[θ_L, θ_R, rvec, tvec]` ([`RIG_PARAMETERS`] square, zero rows for fixed components);
    /// `None`: the rig is held fixed.
    pub covariance: Option<DMatrix<f64>>,
}

impl RigPrior {
    /// The rig of a stereo calibration, under its covariance.
    pub fn from_calibration(c: &StereoCalibration) -> Self {
        Self {
            left: c.left.clone(),
            right: c.right.clone(),
            right_from_left: c.right_from_left,
            covariance: Some(c.covariance.clone()),
        }
    }
}

/// A model point and where the two cameras saw it (either may be missing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StereoPixel {
    /// The point in its model frame (probe for marker corners, phantom for fiducials; mm).
    pub model: Point3<f64>,
    /// Its pixel in the left image.
    pub left: Option<Point2<f64>>,
    /// Its pixel in the right image.
    pub right: Option<Point2<f64>>,
}

/// One tracked, segmented calibration frame.
#[derive(Clone, Debug)]
pub struct JointFrame {
    /// Its index in the recording (for messages).
    pub frame: usize,
    /// The tracked pose: the start of `ξ_i`.
    pub camera_from_probe: Isometry3<f64>,
    /// The marker's corners seen in this frame.
    pub marker: Vec<StereoPixel>,
    /// Per N pattern of the phantom, its three wires' echoes (pixels), `None` where not found.
    pub echoes: Vec<Option<[Point2<f64>; 3]>>,
}

/// What the adjustment is given.
#[derive(Clone, Debug)]
pub struct JointInput<'a> {
    /// The rig and its prior.
    pub rig: &'a RigPrior,
    /// The phantom's wires.
    pub phantom: &'a PhantomDefinition,
    /// The phantom's registration: the start of `φ`.
    pub camera_from_phantom: Isometry3<f64>,
    /// The fiducials (phantom frame) and their pixels.
    pub fiducials: Vec<StereoPixel>,
    /// The start of `ψ`, and the pixel spacing (held).
    pub start: UsCalibration,
    /// The frames.
    pub frames: Vec<JointFrame>,
}

/// Options of [`calibrate_jointly`].
#[derive(Clone, Debug, PartialEq)]
pub struct JointOptions {
    /// The corners' σ (px per axis) to start from.
    pub corner_sigma_px: f64,
    /// The fiducials' σ (px per axis), held.
    pub fiducial_sigma_px: f64,
    /// The echoes' σ (px per axis) to start from.
    pub echo_sigma_px: f64,
    /// Re-estimations of σ_c and σ_e (module doc). 2: the first corrects the starting guesses by their ratio to the
    /// data, the second settles the small change that makes in the fit; further passes change σ by < 1%.
    pub variance_passes: usize,
    /// Huber threshold of the echo residuals in units of σ_e. 3: a correctly segmented echo lies beyond 3σ once in
    /// ~100; a mislabelled or merged one, tens of σ away, then pulls only linearly.
    pub echo_huber_sigmas: f64,
}

impl Default for JointOptions {
    fn default() -> Self {
        Self {
            corner_sigma_px: 0.2,
            fiducial_sigma_px: 0.3,
            echo_sigma_px: 0.5,
            variance_passes: 2,
            echo_huber_sigmas: 3.0,
        }
    }
}

/// One class of observations after the fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseClass {
    /// Its σ (px per axis) in the final pass.
    pub sigma_px: f64,
    /// Scalar residuals.
    pub residuals: usize,
    /// RMS of its residuals in pixels.
    pub rms_px: f64,
}

/// The result of [`calibrate_jointly`].
#[derive(Clone, Debug)]
pub struct JointCalibration {
    /// `probe_from_image` with its marginal covariance (8x8 as [`RefinedCalibration`] lays it out; spacing rows
    /// zero).
    pub calibration: RefinedCalibration,
    /// The adjusted `camera_from_phantom`.
    pub camera_from_phantom: Isometry3<f64>,
    /// The adjusted rig, with its posterior covariance.
    pub rig: RigPrior,
    /// The adjusted marker pose of every frame, in input order.
    pub camera_from_probe: Vec<Isometry3<f64>>,
    /// The marker corners.
    pub corners: NoiseClass,
    /// The fiducials.
    pub fiducials: NoiseClass,
    /// The wire echoes.
    pub echoes: NoiseClass,
    /// Joint covariance of `[ψ (6), φ (6), θ_L (10), θ_R (10), rvec, tvec of η]` ([`JOINT_PARAMETERS`] square).
    pub covariance: DMatrix<f64>,
    /// The last pass's solver run.
    pub summary: Summary,
}

fn bad(message: impl Into<String>) -> UltrasoundError {
    UltrasoundError::Calibration(message.into())
}

/// A copy of one residual block added to the problem, for the redundancy of its class.
struct Entry {
    class: usize,
    block: Box<dyn ResidualBlock>,
    params: Vec<BlockId>,
}

struct Blocks {
    psi: BlockId,
    phi: BlockId,
    left: BlockId,
    right: BlockId,
    eta: BlockId,
    frames: Vec<BlockId>,
}

/// Counts of scalar residuals per class, in the order they are added.
#[derive(Clone, Copy, Default)]
struct Counts {
    corners: usize,
    fiducials: usize,
    echoes: usize,
}

struct Values {
    psi: Vector6<f64>,
    phi: Vector6<f64>,
    left: [f64; 10],
    right: [f64; 10],
    eta: Vector6<f64>,
    frames: Vec<Vector6<f64>>,
}

fn intrinsics(c: &CameraModel) -> [f64; 10] {
    let p = c.to_params();
    std::array::from_fn(|i| p[i])
}

fn camera(like: &CameraModel, theta: &[f64]) -> Result<CameraModel> {
    let p = lusar_camera::intrinsics::IntrinsicParams::from_column_slice(theta);
    CameraModel::from_params(like.width(), like.height(), &p)
        .map_err(|e| bad(format!("the adjusted camera is not valid: {e}")))
}

fn checked_sigma(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad(format!(
            "joint calibration: {name} must be finite and > 0, got {v}"
        )))
    }
}

fn build(
    input: &JointInput,
    values: &Values,
    sigmas: [f64; 3],
    options: &JointOptions,
) -> Result<(Problem, Blocks, Counts, Vec<Entry>)> {
    let [corner, fiducial, echo] = sigmas;
    let mut problem = Problem::new();
    let psi = problem.add_parameter_block(values.psi.as_slice());
    let phi = problem.add_parameter_block(values.phi.as_slice());
    let left = problem.add_parameter_block(&values.left);
    let right = problem.add_parameter_block(&values.right);
    let eta = problem.add_parameter_block(values.eta.as_slice());
    let mut frames = Vec::with_capacity(values.frames.len());
    for x in &values.frames {
        let id = problem.add_parameter_block(x.as_slice());
        problem.mark_eliminated(id)?;
        frames.push(id);
    }
    let map = IntrinsicsMap::default();
    let mut counts = Counts::default();
    let mut entries: Vec<Entry> = Vec::new();
    let add_pixels = |problem: &mut Problem,
                      entries: &mut Vec<Entry>,
                      class: usize,
                      pose: BlockId,
                      pixels: &[StereoPixel],
                      sigma: f64|
     -> Result<usize> {
        let mut n = 0;
        for p in pixels {
            if let Some(q) = p.left {
                let inner = BoardCornerResidual {
                    board: p.model,
                    observed: q,
                    map,
                };
                let w = Whitened { inner, sigma };
                entries.push(Entry {
                    class,
                    block: Box::new(w.clone()),
                    params: vec![pose, left],
                });
                problem.add_residual_block(w, &[pose, left], Loss::Squared)?;
                n += 2;
            }
            if let Some(q) = p.right {
                let inner = RightCornerResidual {
                    board: p.model,
                    observed: q,
                    map,
                };
                let w = Whitened { inner, sigma };
                entries.push(Entry {
                    class,
                    block: Box::new(w.clone()),
                    params: vec![pose, eta, right],
                });
                problem.add_residual_block(w, &[pose, eta, right], Loss::Squared)?;
                n += 2;
            }
        }
        Ok(n)
    };
    for (f, &id) in input.frames.iter().zip(&frames) {
        counts.corners += add_pixels(&mut problem, &mut entries, 0, id, &f.marker, corner)?;
    }
    counts.fiducials = add_pixels(
        &mut problem,
        &mut entries,
        1,
        phi,
        &input.fiducials,
        fiducial,
    )?;
    let huber = Loss::Huber(options.echo_huber_sigmas);
    for (f, &id) in input.frames.iter().zip(&frames) {
        for (n, e) in input.phantom.patterns.iter().zip(&f.echoes) {
            let Some(e) = e else { continue };
            for (w, q) in n.wires.iter().zip(e) {
                let r = EchoResidual {
                    point: w.front.coords,
                    direction: w.direction(),
                    echo: *q,
                    spacing_mm: input.start.spacing_mm,
                    sigma_px: echo,
                };
                entries.push(Entry {
                    class: 2,
                    block: Box::new(r.clone()),
                    params: vec![psi, id, phi],
                });
                problem.add_residual_block(r, &[psi, id, phi], huber)?;
                counts.echoes += 2;
            }
        }
    }
    add_rig_prior(&mut problem, input.rig, [left, right, eta])?;
    Ok((
        problem,
        Blocks {
            psi,
            phi,
            left,
            right,
            eta,
            frames,
        },
        counts,
        entries,
    ))
}

/// The rig prior (module doc), or the rig held fixed without a covariance.
fn add_rig_prior(problem: &mut Problem, rig: &RigPrior, blocks: [BlockId; 3]) -> Result<()> {
    let Some(cov) = &rig.covariance else {
        for b in blocks {
            problem.set_block_fixed(b)?;
        }
        return Ok(());
    };
    if cov.nrows() != RIG_PARAMETERS || cov.ncols() != RIG_PARAMETERS {
        return Err(bad(format!(
            "joint calibration: the rig covariance must be {RIG_PARAMETERS}x{RIG_PARAMETERS}, got {}x{}",
            cov.nrows(),
            cov.ncols()
        )));
    }
    let sizes = [10usize, 10, 6];
    let mut free = Vec::new();
    let mut index = Vec::new();
    let mut start = 0;
    for (b, (&size, &id)) in sizes.iter().zip(&blocks).enumerate() {
        let mut fixed = Vec::new();
        for c in 0..size {
            let k = start + c;
            if cov[(k, k)] > FIXED_VARIANCE && cov[(k, k)].is_finite() {
                free.push((b, c));
                index.push(k);
            } else {
                fixed.push(c);
            }
        }
        if fixed.len() == size {
            problem.set_block_fixed(id)?;
        } else if !fixed.is_empty() {
            problem.set_components_fixed(id, &fixed)?;
        }
        start += size;
    }
    if free.is_empty() {
        return Ok(());
    }
    let sub = DMatrix::from_fn(index.len(), index.len(), |r, c| cov[(index[r], index[c])]);
    let chol = sub
        .cholesky()
        .ok_or_else(|| bad("joint calibration: the rig covariance is not positive definite"))?;
    let l = chol.l();
    let whitener = l
        .try_inverse()
        .ok_or_else(|| bad("joint calibration: the rig covariance cannot be inverted"))?;
    let mut values = [0.0; RIG_PARAMETERS];
    values[..10].copy_from_slice(&intrinsics(&rig.left));
    values[10..20].copy_from_slice(&intrinsics(&rig.right));
    values[20..].copy_from_slice(params_from_isometry(&rig.right_from_left).as_slice());
    let mean = DVector::from_iterator(index.len(), index.iter().map(|&k| values[k]));
    problem.add_residual_block(
        GaussianPrior {
            sizes: sizes.to_vec(),
            free,
            mean,
            whitener,
        },
        &blocks,
        Loss::Squared,
    )?;
    Ok(())
}

fn read_values(problem: &Problem, b: &Blocks) -> Result<Values> {
    let v6 = |id: BlockId| -> Result<Vector6<f64>> {
        Ok(Vector6::from_column_slice(problem.values(id)?))
    };
    let v10 = |id: BlockId| -> Result<[f64; 10]> {
        let s = problem.values(id)?;
        Ok(std::array::from_fn(|i| s[i]))
    };
    Ok(Values {
        psi: v6(b.psi)?,
        phi: v6(b.phi)?,
        left: v10(b.left)?,
        right: v10(b.right)?,
        eta: v6(b.eta)?,
        frames: b.frames.iter().map(|&id| v6(id)).collect::<Result<_>>()?,
    })
}

/// `Σ r̃²` of each class (whitened, without the loss), from the problem's residuals in the order they were added.
fn class_sums(problem: &Problem, counts: &Counts) -> Result<[f64; 3]> {
    let r = problem.residuals()?;
    let mut sums = [0.0; 3];
    let bounds = [
        counts.corners,
        counts.corners + counts.fiducials,
        counts.corners + counts.fiducials + counts.echoes,
    ];
    let mut start = 0;
    for (k, &end) in bounds.iter().enumerate() {
        sums[k] = r
            .get(start..end)
            .map_or(0.0, |s| s.iter().map(|v| v * v).sum());
        start = end;
    }
    Ok(sums)
}

/// Redundancy of each class, `r_c = m_c − tr(Σ J_cᵀ J_c)` (the whitened Jacobians of the class and the whole
/// unscaled covariance, poses included): how many of its residuals are left to measure its noise.
fn redundancies(
    problem: &Problem,
    b: &Blocks,
    entries: &[Entry],
    counts: &Counts,
) -> Result<[f64; 3]> {
    let mut all = vec![b.psi, b.phi, b.left, b.right, b.eta];
    all.extend(&b.frames);
    let cov = covariance(
        problem,
        &all,
        &CovarianceOptions {
            variance: VarianceScale::Unscaled,
            ..CovarianceOptions::default()
        },
    )?;
    let mut offsets = std::collections::HashMap::new();
    let mut at = 0;
    for &id in &all {
        offsets.insert(id.index(), at);
        at += problem.block_dim(id)?;
    }
    let c = cov.matrix();
    let mut leverage = [0.0; 3];
    for e in entries {
        let values: Vec<&[f64]> = e
            .params
            .iter()
            .map(|&id| problem.values(id))
            .collect::<std::result::Result<_, _>>()?;
        let sizes: Vec<usize> = values.iter().map(|v| v.len()).collect();
        let m = e.block.num_residuals();
        let mut r = vec![0.0; m];
        let mut storage: Vec<Vec<f64>> = sizes.iter().map(|&d| vec![0.0; m * d]).collect();
        let ok = {
            let mut slices: Vec<&mut [f64]> =
                storage.iter_mut().map(|v| v.as_mut_slice()).collect();
            e.block.evaluate(&values, &mut r, Some(&mut slices))
        };
        if !ok {
            return Err(bad(
                "joint calibration: a residual cannot be evaluated at the solution",
            ));
        }
        for (ja, (&ia, &da)) in storage.iter().zip(e.params.iter().zip(&sizes)) {
            let oa = offsets[&ia.index()];
            for (jb, (&ib, &db)) in storage.iter().zip(e.params.iter().zip(&sizes)) {
                let ob = offsets[&ib.index()];
                for row in 0..m {
                    for x in 0..da {
                        let va = ja[row * da + x];
                        if va == 0.0 {
                            continue;
                        }
                        for y in 0..db {
                            leverage[e.class] += va * c[(oa + x, ob + y)] * jb[row * db + y];
                        }
                    }
                }
            }
        }
    }
    let m = [counts.corners, counts.fiducials, counts.echoes];
    Ok(std::array::from_fn(|k| m[k] as f64 - leverage[k]))
}

/// The joint bundle adjustment (module doc).
///
/// Errors: no frame, bad σ's or rig covariance, a solver that does not converge, a singular covariance (a parameter
/// the data cannot tell apart from the others).
pub fn calibrate_jointly(input: &JointInput, options: &JointOptions) -> Result<JointCalibration> {
    if input.frames.is_empty() {
        return Err(bad("joint calibration: no frame"));
    }
    let mut sigmas = [
        checked_sigma("corner_sigma_px", options.corner_sigma_px)?,
        checked_sigma("fiducial_sigma_px", options.fiducial_sigma_px)?,
        checked_sigma("echo_sigma_px", options.echo_sigma_px)?,
    ];
    checked_sigma("echo_huber_sigmas", options.echo_huber_sigmas)?;
    for f in &input.frames {
        if f.echoes.len() != input.phantom.patterns.len() {
            return Err(bad(format!(
                "joint calibration: frame {}: {} echo triples for a phantom with {} patterns",
                f.frame,
                f.echoes.len(),
                input.phantom.patterns.len()
            )));
        }
    }
    let mut values = Values {
        psi: params_from_isometry(&input.start.probe_from_image),
        phi: params_from_isometry(&input.camera_from_phantom),
        left: intrinsics(&input.rig.left),
        right: intrinsics(&input.rig.right),
        eta: params_from_isometry(&input.rig.right_from_left),
        frames: input
            .frames
            .iter()
            .map(|f| params_from_isometry(&f.camera_from_probe))
            .collect(),
    };
    let passes = options.variance_passes;
    let mut pass = 0;
    loop {
        let (mut problem, blocks, counts, entries) = build(input, &values, sigmas, options)?;
        let summary = solve(&mut problem, &SolverOptions::default())?;
        if !summary.is_converged() {
            return Err(bad(format!(
                "the joint calibration did not converge (pass {}): {summary}",
                pass + 1
            )));
        }
        values = read_values(&problem, &blocks)?;
        let sums = class_sums(&problem, &counts)?;
        if pass < passes {
            // Helmert's variance components (module doc); fiducials held.
            let redundancy = redundancies(&problem, &blocks, &entries, &counts)?;
            for k in [0usize, 2] {
                let factor = sums[k] / redundancy[k];
                if redundancy[k] > MIN_REDUNDANCY && factor.is_finite() && factor > 0.0 {
                    sigmas[k] *= factor.sqrt();
                }
            }
            pass += 1;
            continue;
        }
        return finish(
            input, &problem, &blocks, counts, sums, sigmas, values, summary,
        );
    }
}

#[allow(clippy::too_many_arguments)] // the parts of one finished fit
fn finish(
    input: &JointInput,
    problem: &Problem,
    blocks: &Blocks,
    counts: Counts,
    sums: [f64; 3],
    sigmas: [f64; 3],
    values: Values,
    summary: Summary,
) -> Result<JointCalibration> {
    let cov = covariance(
        problem,
        &[
            blocks.psi,
            blocks.phi,
            blocks.left,
            blocks.right,
            blocks.eta,
        ],
        &CovarianceOptions {
            variance: VarianceScale::Unscaled,
            ..CovarianceOptions::default()
        },
    )?;
    let m = cov.matrix();
    if m.nrows() != JOINT_PARAMETERS {
        return Err(bad(format!(
            "joint calibration: a {}x{} covariance where {JOINT_PARAMETERS} rows were expected",
            m.nrows(),
            m.ncols()
        )));
    }
    let mut psi_cov = DMatrix::zeros(8, 8);
    psi_cov
        .view_mut((0, 0), (6, 6))
        .copy_from(&m.view((0, 0), (6, 6)));
    let rig_cov = m
        .view((12, 12), (RIG_PARAMETERS, RIG_PARAMETERS))
        .into_owned();
    let class = |k: usize, n: usize| NoiseClass {
        sigma_px: sigmas[k],
        residuals: n,
        rms_px: if n == 0 {
            0.0
        } else {
            sigmas[k] * (sums[k] / n as f64).sqrt()
        },
    };
    Ok(JointCalibration {
        calibration: RefinedCalibration {
            calibration: UsCalibration {
                probe_from_image: isometry_from_params(&values.psi),
                spacing_mm: input.start.spacing_mm,
            },
            covariance: psi_cov,
            summary: summary.clone(),
        },
        camera_from_phantom: isometry_from_params(&values.phi),
        rig: RigPrior {
            left: camera(&input.rig.left, &values.left)?,
            right: camera(&input.rig.right, &values.right)?,
            right_from_left: isometry_from_params(&values.eta),
            covariance: input.rig.covariance.as_ref().map(|_| rig_cov),
        },
        camera_from_probe: values.frames.iter().map(isometry_from_params).collect(),
        corners: class(0, counts.corners),
        fiducials: class(1, counts.fiducials),
        echoes: class(2, counts.echoes),
        covariance: m.clone(),
        summary,
    })
}

/// Checks the analytic Jacobians of the echo residual against central differences at `params` (`[ψ, ξ, φ]`), for
/// tests: the largest relative error.
pub fn check_echo_jacobian(
    wire_front: &Point3<f64>,
    wire_direction: &nalgebra::Vector3<f64>,
    echo: &Point2<f64>,
    spacing_mm: [f64; 2],
    params: [&Vector6<f64>; 3],
) -> Result<f64> {
    let r = EchoResidual {
        point: wire_front.coords,
        direction: *wire_direction,
        echo: *echo,
        spacing_mm,
        sigma_px: 0.5,
    };
    let p: Vec<&[f64]> = params.iter().map(|v| v.as_slice()).collect();
    let report =
        lusar_geometry::lsq::check_jacobians(&r, &p, lusar_geometry::lsq::DEFAULT_CHECK_STEP)?;
    Ok(report.max_rel_error())
}
