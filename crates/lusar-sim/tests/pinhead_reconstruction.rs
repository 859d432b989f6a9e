//! The pinhead on the virtual lab's reconstruction frames: `lusar_ultrasound::point_target` segments it in each of
//! the 22 frames of the narrow-100 rig, with and without the front-surface correction, and maps it through the TRUE
//! `camera_from_probe` and `probe_from_image`: the pipeline's floor from segmentation and the elevation slab alone.
//! Run with `--nocapture` for the figures.

use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, RigRays};
use lusar_sim::truth::{PinheadTruth, iso};
use lusar_ultrasound::calibration::UsCalibration;
use lusar_ultrasound::point_target::{
    CalibrationWithCovariance, PointEstimate, PointStatus, PointTargetConfig, PositionEstimator,
    ReconstructionConfig, TrackedPose, point_statistics, reconstruct_points,
};
use lusar_ultrasound::sequence::{FrameFields, ImageStatus, PixelType, Sequence};
use nalgebra::{Point3, Vector2};

/// The dataset seed (as the other lab tests).
const SEED: u64 = 5;
/// Largest pixel error accepted of the echo's top (uncorrected) and of the centre (corrected), per frame. Measured
/// with seed 5: worst 0.98 px (top) and 0.99 px (centre), almost all of it the axial sag of the elevation slab (the
/// echo's peak lies ~0.085 mm deeper than the sphere's top, see `point_target::segment`); a segmenter off by a PSF
/// width (3 px axially) fails.
const MAX_PIXEL_ERROR_PX: f64 = 1.5;
/// Largest accuracy and precision (mm) accepted of the camera-frame estimates through the true transforms. Measured
/// with seed 5: accuracy 0.095 mm, precision 0.103 mm (uncorrected: 1.140 and 0.227 mm); the elevation offsets left
/// by the lab (uniform within ±0.2 mm) and the axial sag set them.
const MAX_FLOOR_ACCURACY_MM: f64 = 0.2;
/// See [`MAX_FLOOR_ACCURACY_MM`].
const MAX_FLOOR_PRECISION_MM: f64 = 0.2;
/// Accepted range of the mean squared Mahalanobis distance of the corrected estimates (3 for a right covariance):
/// the reported covariance's scale must be right within a factor of about 1.7 in standard deviation. Measured with
/// seed 5: 2.66.
const MAHALANOBIS_RANGE: [f64; 2] = [1.0, 8.0];

struct Part {
    lab: Lab,
    sequence: Sequence,
    truths: Vec<PinheadTruth>,
    poses: Vec<Option<TrackedPose>>,
    calibration: CalibrationWithCovariance,
}

fn render_part() -> Part {
    let lab = Lab::paper().unwrap();
    let plan = lab
        .plan(
            &Job {
                rig: "narrow-100".into(),
                kind: Kind::Reconstruction,
            },
            SEED,
        )
        .unwrap();
    let rays = RigRays::new(&plan.cams).unwrap();
    let us = &lab.apparatus.ultrasound;
    let [w, h] = us.image_size();
    let mut sequence = Sequence::new(w, h, PixelType::U8);
    sequence.set_spacing_mm(us.spacing_mm).unwrap();
    let (mut truths, mut poses) = (Vec::new(), Vec::new());
    for i in 0..Lab::frame_count(&plan) {
        let f = lab.render_frame(&plan, &rays, i).unwrap();
        let fields = FrameFields {
            image_status: Some(ImageStatus::Ok),
            ..Default::default()
        };
        sequence.push_frame(f.us.unwrap().data(), fields).unwrap();
        truths.push(f.truth.pinhead.unwrap());
        let camera_from_probe = iso(&f.truth.camera_from_probe.unwrap()).unwrap();
        poses.push(Some(TrackedPose::exact(camera_from_probe)));
    }
    let calibration = CalibrationWithCovariance::exact(UsCalibration {
        probe_from_image: lab.probe_from_image,
        spacing_mm: us.spacing_mm,
    });
    Part {
        lab,
        sequence,
        truths,
        poses,
        calibration,
    }
}

/// Per-frame pixel errors `estimate − truth` (the truth chosen by `target`).
fn pixel_errors(
    estimates: &[PointEstimate],
    truths: &[PinheadTruth],
    target: impl Fn(&PinheadTruth) -> [f64; 2],
) -> Vec<Vector2<f64>> {
    estimates
        .iter()
        .zip(truths)
        .map(|(e, t)| {
            assert_eq!(e.status, PointStatus::Reconstructed, "frame {}", e.frame);
            let px = e.target.as_ref().unwrap().px;
            let [x, y] = target(t);
            Vector2::new(px.x - x, px.y - y)
        })
        .collect()
}

fn summary(name: &str, errors: &[Vector2<f64>]) -> (Vector2<f64>, f64) {
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<Vector2<f64>>() / n;
    let rms = (errors.iter().map(|e| e.norm_squared()).sum::<f64>() / n).sqrt();
    let worst = errors.iter().map(|e| e.norm()).fold(0.0, f64::max);
    println!(
        "{name}: mean error ({:+.3}, {:+.3}) px, RMS {rms:.3} px, worst {worst:.3} px",
        mean.x, mean.y
    );
    (mean, worst)
}

#[test]
fn pinhead_found_in_every_frame_and_mapped_to_its_floor() {
    let part = render_part();
    let n = part.sequence.frame_count();
    assert_eq!(n, 22, "the paper's 22 reconstruction poses");
    let radius = part.lab.apparatus.phantom.pinhead_diameter_mm / 2.0;
    let jitter = part.lab.apparatus.poses.pinhead_elevation_jitter_mm;
    let run = |estimator: PositionEstimator, correct: bool| {
        let config = ReconstructionConfig {
            segmentation: PointTargetConfig {
                estimator,
                front_surface_radius_mm: correct.then_some(radius),
                ..Default::default()
            },
            // The lab leaves the pinhead uniformly within ±jitter of the plane.
            elevation_sd_mm: jitter / 3f64.sqrt(),
        };
        reconstruct_points(&part.sequence, &part.poses, &part.calibration, &config).unwrap()
    };
    let plain = run(PositionEstimator::AxialPeak, false);
    let corrected = run(PositionEstimator::AxialPeak, true);
    let centroid = run(PositionEstimator::Centroid, false);
    let found = plain
        .iter()
        .filter(|e| e.status == PointStatus::Reconstructed)
        .count();
    assert_eq!(found, n, "every frame's pinhead is found");

    // Pixels: the echo against the sphere's top, the corrected estimate against its centre.
    let (top_mean, top_worst) = summary(
        "axial peak vs top, uncorrected",
        &pixel_errors(&plain, &part.truths, |t| t.top_px),
    );
    let (uncorrected_centre, _) = summary(
        "axial peak vs centre, uncorrected",
        &pixel_errors(&plain, &part.truths, |t| t.px),
    );
    let (centre_mean, centre_worst) = summary(
        "axial peak vs centre, front surface corrected",
        &pixel_errors(&corrected, &part.truths, |t| t.px),
    );
    let (centroid_mean, _) = summary(
        "centroid vs top, uncorrected",
        &pixel_errors(&centroid, &part.truths, |t| t.top_px),
    );
    assert!(top_worst < MAX_PIXEL_ERROR_PX, "{top_worst:.3} px");
    assert!(centre_worst < MAX_PIXEL_ERROR_PX, "{centre_worst:.3} px");
    // The correction moves the estimate by the radius (12.5 px) towards the centre.
    let sy = part.lab.apparatus.ultrasound.spacing_mm[1];
    assert!(uncorrected_centre.y < -(radius / sy) + MAX_PIXEL_ERROR_PX);
    assert!(centre_mean.y.abs() < MAX_PIXEL_ERROR_PX && top_mean.y.abs() < MAX_PIXEL_ERROR_PX);
    // The centroid is pulled deeper than the axial peak (the module doc's claim).
    assert!(
        centroid_mean.y > top_mean.y,
        "{centroid_mean} vs {top_mean}"
    );

    // Through the true transforms: accuracy and precision against the true pinhead, camera frame.
    let truth = Point3::from(part.truths[0].camera_mm);
    assert!(
        part.truths
            .iter()
            .all(|t| (Point3::from(t.camera_mm) - truth).norm() < 1e-9)
    );
    let mut coverage = 0.0;
    for (label, estimates) in [("uncorrected", &plain), ("corrected", &corrected)] {
        let points: Vec<Point3<f64>> = estimates
            .iter()
            .map(|e| e.point.as_ref().unwrap().camera_mm)
            .collect();
        let s = point_statistics(&points, &truth).unwrap();
        println!(
            "{label}, true transforms: accuracy {:.3} mm, precision {:.3} mm, mean distance {:.3} mm, RMS {:.3} mm, \
             worst {:.3} mm; mean error (x, y, z) ({:+.3}, {:+.3}, {:+.3}) mm, sd ({:.3}, {:.3}, {:.3}) mm",
            s.accuracy_mm,
            s.precision_mm,
            s.mean_distance_mm,
            s.rms_distance_mm,
            s.max_distance_mm,
            s.mean_error_mm.x,
            s.mean_error_mm.y,
            s.mean_error_mm.z,
            s.sd_mm.x,
            s.sd_mm.y,
            s.sd_mm.z
        );
        if label == "uncorrected" {
            // Without the correction the estimates sit a radius above the centre.
            assert!(
                (s.accuracy_mm - radius).abs() < MAX_FLOOR_ACCURACY_MM,
                "{}",
                s.accuracy_mm
            );
        } else {
            assert!(s.accuracy_mm < MAX_FLOOR_ACCURACY_MM, "{}", s.accuracy_mm);
            assert!(
                s.precision_mm < MAX_FLOOR_PRECISION_MM,
                "{}",
                s.precision_mm
            );
            // How well the reported covariances (segmentation + elevation; the transforms are exact) cover the
            // errors: the mean squared Mahalanobis distance is 3 for a right covariance.
            let d2: Vec<f64> = estimates
                .iter()
                .map(|e| {
                    let p = e.point.as_ref().unwrap();
                    let d = p.camera_mm - truth;
                    (d.transpose() * p.covariance.try_inverse().unwrap() * d)[(0, 0)]
                })
                .collect();
            coverage = d2.iter().sum::<f64>() / d2.len() as f64;
            println!(
                "corrected: mean squared Mahalanobis distance {coverage:.2} (3 for a right covariance)"
            );
        }
    }
    assert!(
        coverage > MAHALANOBIS_RANGE[0] && coverage < MAHALANOBIS_RANGE[1],
        "{coverage:.2}"
    );
}
