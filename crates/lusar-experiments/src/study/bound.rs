//! The first-order bound of the reconstruction's mean error with the nuisance parameters included: what lusar's
//! best should achieve if every error the pipeline models were the only error.
//!
//! # Model
//! Frame `i`'s estimate is `x_i = T(ξ_i) · T(ψ) · p_i` with `p_i = (s_x u, s_y v, 0)`, and the cell's figure is the
//! error of `x̄ = (1/n) Σ x_i`. To first order
//!
//! ```text
//! δx_i = A_i δξ_i + B_i δψ + C_i δu_i,     A_i = ∂x/∂ξ (3x6), B_i = R_ξ ∂(T(ψ) p)/∂ψ (3x6), C_i = R_ξ R_ψ diag(s_x, s_y, 1)
//! δξ_i = δξ_i⁰ + D_i δθ,                  D_i = −(J_ξᵀ J_ξ)⁻¹ J_ξᵀ J_θ      (the pose's sensitivity to the rig, 6x26)
//! ```
//!
//! where `δξ_i⁰` is the pose's own noise (its reported covariance), `δu_i` the pinhead's image error (segmentation,
//! and the elevation slab as `z`), `θ` the tracking rig's 26 parameters and `J_ξ`, `J_θ` the Jacobians of the pose's
//! reprojection residuals (the stereo-reprojection estimator's normal equations). Then
//!
//! ```text
//! Σ_x̄ = (1/n²) Σ_i (A_i Σ_ξi A_iᵀ + C_i Σ_ui C_iᵀ) + G Σ_shared Gᵀ,     G = (1/n) Σ_i [B_i, A_i D_i]
//! ```
//!
//! with `Σ_shared` the covariance of `[ψ, θ]`: the bundle adjustment's joint posterior when the rig it adjusted is
//! the one that tracks (the calibration's error and the rig's are correlated there, and the adjustment knows how),
//! else `ψ`'s and the tracking rig's calibration covariance side by side, as if independent: exact for another rig
//! or another focus, conservative where the rig held in the adjustment also tracks (its error then moves the
//! calibration and the reconstruction alike, and the two partly cancel).
//!
//! Evaluated at the estimates with the σ's the stages estimated, this is the Cramér-Rao bound of the study's
//! estimator to first order, nuisances (rig, phantom, marker poses) included. What it cannot cover are the biases no
//! model in the pipeline has: the interlaced field jitter (corners of one field shift together), the board's print
//! scale, the sphere's residual front-surface offset, the wires' echo offsets, a stale focus.

use lusar_camera::StereoRig;
use lusar_camera::calibration::{BoardCornerResidual, IntrinsicsMap, RightCornerResidual};
use lusar_geometry::lsq::ResidualBlock;
use lusar_geometry::transform::{params_from_isometry, transform_point_with_jacobians};
use lusar_models::ProbeMarker;
use lusar_tracking::PoseEstimate;
use lusar_ultrasound::calibration::UsCalibration;
use nalgebra::{DMatrix, Matrix3, Point3, SMatrix, Vector6};

use crate::study::pinhead::PinheadEcho;
use crate::study::track::FramePoses;

/// The rig's parameters: `θ_L (10), θ_R (10), rvec, tvec` (the calibration covariance's layout).
const RIG: usize = 26;

/// The covariance shared by every frame of a cell (see the module doc).
#[derive(Clone, Copy, Debug)]
pub enum Shared<'a> {
    /// The bundle adjustment's joint covariance of `[ψ (6), rig (26)]`; its rig tracks.
    Joint(&'a DMatrix<f64>),
    /// `ψ`'s covariance (6x6) and the tracking rig's calibration covariance (26x26), independent.
    Independent(&'a DMatrix<f64>, &'a DMatrix<f64>),
}

/// `D = dξ/dθ` of a stereo-reprojection pose (module doc) from the corners it used; `None` when they do not fix the
/// pose.
fn rig_sensitivity(
    rig: &StereoRig,
    marker: &ProbeMarker,
    frame: &FramePoses,
    pose: &PoseEstimate,
) -> Option<RigSensitivity> {
    let xi = params_from_isometry(&pose.camera_from_probe);
    let left: Vec<f64> = rig.left.to_params().iter().copied().collect();
    let right: Vec<f64> = rig.right.to_params().iter().copied().collect();
    let eta = params_from_isometry(&rig.right_from_left);
    let (mut n, mut m) = (
        SMatrix::<f64, 6, 6>::zeros(),
        SMatrix::<f64, 6, RIG>::zeros(),
    );
    let map = IntrinsicsMap::default();
    let mut r = [0.0; 2];
    for o in frame.observations.points() {
        if !pose.ids.contains(&o.id) {
            continue;
        }
        let model = marker.point(o.id)?.position;
        if let Some(q) = o.left {
            let block = BoardCornerResidual {
                board: model,
                observed: q,
                map,
            };
            let (mut jx, mut jt) = ([0.0; 12], [0.0; 20]);
            let ok = block.evaluate(
                &[xi.as_slice(), &left],
                &mut r,
                Some(&mut [&mut jx, &mut jt]),
            );
            if ok {
                let jx = SMatrix::<f64, 2, 6>::from_row_slice(&jx);
                let mut full = SMatrix::<f64, 2, RIG>::zeros();
                full.fixed_view_mut::<2, 10>(0, 0)
                    .copy_from(&SMatrix::<f64, 2, 10>::from_row_slice(&jt));
                n += jx.transpose() * jx;
                m += jx.transpose() * full;
            }
        }
        if let Some(q) = o.right {
            let block = RightCornerResidual {
                board: model,
                observed: q,
                map,
            };
            let (mut jx, mut je, mut jt) = ([0.0; 12], [0.0; 12], [0.0; 20]);
            let ok = block.evaluate(
                &[xi.as_slice(), eta.as_slice(), &right],
                &mut r,
                Some(&mut [&mut jx, &mut je, &mut jt]),
            );
            if ok {
                let jx = SMatrix::<f64, 2, 6>::from_row_slice(&jx);
                let mut full = SMatrix::<f64, 2, RIG>::zeros();
                full.fixed_view_mut::<2, 10>(0, 10)
                    .copy_from(&SMatrix::<f64, 2, 10>::from_row_slice(&jt));
                full.fixed_view_mut::<2, 6>(0, 20)
                    .copy_from(&SMatrix::<f64, 2, 6>::from_row_slice(&je));
                n += jx.transpose() * jx;
                m += jx.transpose() * full;
            }
        }
    }
    let inv = n.try_inverse()?;
    Some(-(inv * m))
}

/// A pose's sensitivity to the rig's parameters, `D = dξ/dθ` (6x26, see the module doc).
pub type RigSensitivity = SMatrix<f64, 6, RIG>;

/// `D` of every frame's pose (`None` without a pose, or where its corners do not fix it), for [`mean_covariance`]:
/// it depends on the rig and the poses only, so a cell computes it once for all its groups.
pub fn rig_sensitivities(
    rig: &StereoRig,
    marker: &ProbeMarker,
    frames: &[FramePoses],
    poses: &[Option<&PoseEstimate>],
) -> Vec<Option<RigSensitivity>> {
    frames
        .iter()
        .zip(poses)
        .map(|(f, p)| rig_sensitivity(rig, marker, f, p.as_ref()?))
        .collect()
}

/// The covariance (mm²) of the mean estimate (module doc) of the frames with a target and a pose, given each pose's
/// [`rig_sensitivities`] with the rig that tracked it; `None` without any such frame, or when one's sensitivity is
/// missing (its corners do not fix its pose).
pub fn mean_covariance(
    targets: &[Option<PinheadEcho>],
    poses: &[Option<&PoseEstimate>],
    sensitivities: &[Option<RigSensitivity>],
    calibration: &UsCalibration,
    shared: &Shared,
    corrected: bool,
    elevation_sd_mm: f64,
) -> Option<Matrix3<f64>> {
    let [sx, sy] = calibration.spacing_mm;
    let psi = params_from_isometry(&calibration.probe_from_image);
    let mut independent = Matrix3::zeros();
    let mut g = SMatrix::<f64, 3, { 6 + RIG }>::zeros();
    let mut count = 0usize;
    for ((t, p), d) in targets.iter().zip(poses).zip(sensitivities) {
        let (Some(t), Some(p)) = (t, p) else { continue };
        let (px, cov_px) = if corrected {
            (t.corrected_px, t.corrected_covariance_px)
        } else {
            (t.centroid_px, t.centroid_covariance_px)
        };
        let image = Point3::new(sx * px.x, sy * px.y, 0.0);
        let (r, j_psi, rot_psi) = transform_point_with_jacobians(&psi, &image);
        let xi: Vector6<f64> = params_from_isometry(&p.camera_from_probe);
        let (_, a, rot_xi) = transform_point_with_jacobians(&xi, &r);
        let b = rot_xi * j_psi;
        let rr = rot_xi * rot_psi;
        let c = Matrix3::from_columns(&[
            rr.column(0) * sx,
            rr.column(1) * sy,
            rr.column(2).into_owned(),
        ]);
        let mut cov_u = Matrix3::zeros();
        cov_u.fixed_view_mut::<2, 2>(0, 0).copy_from(&cov_px);
        cov_u[(2, 2)] = elevation_sd_mm * elevation_sd_mm;
        independent += a * p.covariance * a.transpose() + c * cov_u * c.transpose();
        let d = (*d)?;
        let ad = a * d;
        let mut head = g.fixed_view_mut::<3, 6>(0, 0);
        head += b;
        let mut tail = g.fixed_view_mut::<3, RIG>(0, 6);
        tail += ad;
        count += 1;
    }
    if count == 0 {
        return None;
    }
    let n = count as f64;
    let g = g / n;
    let shared_cov = match shared {
        Shared::Joint(c) if c.nrows() == 6 + RIG && c.ncols() == 6 + RIG => {
            let gd = DMatrix::from_column_slice(3, 6 + RIG, g.as_slice());
            &gd * *c * gd.transpose()
        }
        Shared::Independent(psi, rig) if psi.nrows() >= 6 && rig.nrows() == RIG => {
            let gp = DMatrix::from_fn(3, 6, |i, j| g[(i, j)]);
            let gr = DMatrix::from_fn(3, RIG, |i, j| g[(i, 6 + j)]);
            &gp * psi.view((0, 0), (6, 6)) * gp.transpose() + &gr * *rig * gr.transpose()
        }
        _ => return None,
    };
    let s = Matrix3::from_fn(|i, j| shared_cov[(i, j)]);
    Some(independent / (n * n) + s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use lusar_camera::CameraModel;
    use lusar_camera::distortion::Distortion;
    use lusar_geometry::transform::isometry_from_params;
    use lusar_tracking::observation::{MarkerObservations, PointObservation};
    use lusar_tracking::{PoseConfig, PoseMethod, estimate_pose};
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

    fn rig(theta: &[f64; RIG]) -> StereoRig {
        let cam = |p: &[f64]| {
            CameraModel::from_params(
                720,
                486,
                &lusar_camera::intrinsics::IntrinsicParams::from_column_slice(p),
            )
            .unwrap()
        };
        let eta = Vector6::from_column_slice(&theta[20..]);
        StereoRig::new(
            cam(&theta[..10]),
            cam(&theta[10..20]),
            isometry_from_params(&eta),
        )
        .unwrap()
    }

    fn pose(rig: &StereoRig, marker: &ProbeMarker, obs: &MarkerObservations) -> PoseEstimate {
        let config = PoseConfig {
            method: PoseMethod::StereoReprojection,
            ..PoseConfig::default()
        };
        estimate_pose(rig, marker, obs, &config)
            .unwrap()
            .pose()
            .cloned()
            .unwrap()
    }

    /// `D = dξ/dθ` against re-estimating the pose with each rig parameter nudged (central differences).
    #[test]
    fn the_poses_rig_sensitivity_matches_re_estimation() {
        let marker = lusar_sim::Models::paper().marker;
        let cam = Distortion::from_array([-0.3, 0.1, 0.001, -0.001, 0.0]);
        let d = cam.to_array();
        let mut theta = [0.0; RIG];
        theta[..10].copy_from_slice(&[
            550.0, 551.0, 360.0, 243.0, 0.0, d[0], d[1], d[2], d[3], d[4],
        ]);
        theta[10..20].copy_from_slice(&[
            552.0, 552.5, 362.0, 240.0, 0.0, d[0], d[1], d[2], d[3], d[4],
        ]);
        theta[20..].copy_from_slice(&[0.001, -0.02, 0.002, -5.0, 0.02, 0.1]);
        let truth = rig(&theta);
        let camera_from_probe = Isometry3::from_parts(
            Translation3::new(3.0, -2.0, 95.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.5, 0.8, 0.3)),
        );
        let points: Vec<PointObservation> = marker
            .points()
            .iter()
            .filter_map(|m| {
                let p = camera_from_probe * m.position;
                let l = truth.left.project(&p).ok()?;
                let r = truth.right.project(&(truth.right_from_left * p)).ok()?;
                let inside = |q: &nalgebra::Point2<f64>| {
                    q.x > 0.0 && q.y > 0.0 && q.x < 719.0 && q.y < 485.0
                };
                (inside(&l) && inside(&r)).then_some(PointObservation {
                    id: m.id,
                    left: Some(l),
                    right: Some(r),
                })
            })
            .collect();
        assert!(points.len() >= 8, "{} points seen", points.len());
        let obs = MarkerObservations::from_points(&marker, points).unwrap();
        let frame = FramePoses {
            by_method: [None, None],
            observations: obs.clone(),
        };
        let at = pose(&truth, &marker, &obs);
        let sensitivity = rig_sensitivity(&truth, &marker, &frame, &at).unwrap();
        // Steps large enough that the pose's convergence tolerance (~1e-10) is far below the change, small enough that
        // the second-order term is too (k2 and k3 move the pose least).
        let steps = [0.5, 0.5, 0.5, 0.5, 0.0, 1e-4, 1e-3, 1e-5, 1e-5, 3e-2];
        let mut worst: f64 = 0.0;
        for k in 0..RIG {
            let h = match k {
                0..10 => steps[k],
                10..20 => steps[k - 10],
                20..23 => 1e-4,
                _ => 0.01,
            };
            if h == 0.0 {
                continue;
            }
            let nudged = |s: f64| {
                let mut t = theta;
                t[k] += s * h;
                params_from_isometry(&pose(&rig(&t), &marker, &obs).camera_from_probe)
            };
            // Richardson's extrapolation of two central differences cancels their h² term.
            let central = |f: f64| (nudged(f) - nudged(-f)) / (2.0 * f * h);
            let numeric = (central(0.5) * 4.0 - central(1.0)) / 3.0;
            let analytic = sensitivity.column(k);
            let scale = numeric.norm().max(analytic.norm()).max(1e-9);
            worst = worst.max((numeric - analytic).norm() / scale);
        }
        assert!(worst < 1e-3, "worst relative difference {worst:.2e}");
    }
}
