//! The focus tests on synthetic observations (exact projections plus independent Gaussian corner noise): the
//! statistics have their stated null distributions, a shifted channel is rejected, the selector's hysteresis.

mod common;

use common::*;
use lusar_camera::formats::CalibratedRig;
use lusar_camera::{CameraModel, StereoRig};
use lusar_tracking::{
    CalibrationLibrary, FocusConfig, FocusOutcome, FocusSelector, ProbeMarker, score_settings,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Corner noise of the synthetic frames (px per axis), equal to the scorer's σ.
const SIGMA_PX: f64 = 0.1;
/// The test level for the null-distribution check: large enough to count rejections in a few hundred frames.
const TEST_ALPHA: f64 = 0.05;

/// `rig` with its right camera's principal point moved by `dx` px: the channels' relative offset a refocus causes
/// on the narrow rig (`lusar_sim::rig::NARROW_FOCUS_CHANNEL_OFFSET_PX`, 1.75 px per 60 mm of focus travel).
fn shifted(rig: &StereoRig, dx: f64) -> StereoRig {
    let r = &rig.right;
    let right = CameraModel::new(
        r.width(),
        r.height(),
        r.fx(),
        r.fy(),
        r.cx() + dx,
        r.cy(),
        r.skew(),
        *r.distortion(),
    )
    .unwrap();
    StereoRig::new(rig.left.clone(), right, rig.right_from_left).unwrap()
}

fn library(rigs: &[(&str, f64, &StereoRig)]) -> CalibrationLibrary {
    CalibrationLibrary::new(
        rigs.iter()
            .map(|(n, f, r)| (n.to_string(), *f, CalibratedRig::from_stereo_rig(r)))
            .collect(),
    )
    .unwrap()
}

#[test]
fn the_statistics_have_their_null_distribution_and_a_channel_shift_is_rejected() {
    let truth_rig = narrow_rig();
    let wrong = shifted(&truth_rig, 0.9);
    let lib = library(&[("a", 100.0, &truth_rig), ("b", 130.0, &wrong)]);
    let marker = ProbeMarker::paper();
    // Independent noise only: no shared offsets in these frames and an exact marker model, so the model's σ_b
    // and σ_s are 0.
    let config = FocusConfig {
        corner_sigma_px: SIGMA_PX,
        false_alarm_rate: TEST_ALPHA,
        shared_offset_sigma_px: 0.0,
        model_scale_sd: 0.0,
        ..FocusConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let (mut frames, mut rejected_true, mut rejected_wrong, mut picked_true) = (0, 0, 0, 0);
    let (mut sum_fit_over_dof, mut sum_scale, mut sum_epi) = (0.0, 0.0, 0.0);
    for seed in 0..12 {
        for pose in reconstruction_poses(seed) {
            let exact = exact_observations(&truth_rig, &marker, &pose);
            let obs = noisy(&exact, SIGMA_PX, &mut rng);
            let FocusOutcome::Scored(s) = score_settings(&lib, &marker, &obs, &config).unwrap()
            else {
                continue;
            };
            let t = s.settings[0].as_ref().unwrap();
            let w = s.settings[1].as_ref().unwrap();
            frames += 1;
            rejected_true += usize::from(!t.fits);
            rejected_wrong += usize::from(!w.fits);
            picked_true += usize::from(s.best() == Some(0));
            sum_fit_over_dof += t.chi2_fit / t.dof_fit as f64;
            sum_scale += t.chi2_scale;
            sum_epi += t.chi2_epipolar;
        }
    }
    let n = frames as f64;
    println!(
        "{frames} frames: true rig rejected {rejected_true} ({:.3}, level {TEST_ALPHA}), shifted rig rejected \
         {rejected_wrong}, true rig best {picked_true}; mean T_fit/dof {:.3}, mean T_scale {:.3}, mean T_epi {:.3}",
        rejected_true as f64 / n,
        sum_fit_over_dof / n,
        sum_scale / n,
        sum_epi / n
    );
    assert!(frames >= 250, "{frames} frames scored");
    // Under the null hypothesis T_fit/dof averages 1 and T_scale, T_epi (χ²(1), sd √2 each, so the mean of ~260
    // has sd 0.09) average 1.
    assert!((sum_fit_over_dof / n - 1.0).abs() < 0.05);
    assert!((sum_scale / n - 1.0).abs() < 0.3);
    assert!((sum_epi / n - 1.0).abs() < 0.3);
    // The combined test's size is at most α (Bonferroni is conservative); allow the binomial spread of 3 sd.
    let sd = (TEST_ALPHA * (1.0 - TEST_ALPHA) / n).sqrt();
    assert!((rejected_true as f64 / n) < TEST_ALPHA + 3.0 * sd);
    // A 0.9 px channel offset (a 30 mm refocus) is rejected in every frame and never preferred.
    assert_eq!(rejected_wrong, frames);
    assert_eq!(picked_true, frames);
}

#[test]
fn hysteresis_needs_the_stated_evidence_to_switch() {
    let truth_rig = narrow_rig();
    // Two settings so close (0.02 px) that a frame's evidence is a fraction of a nat: no flicker.
    let near = shifted(&truth_rig, 0.02);
    let lib = library(&[("a", 100.0, &near), ("b", 101.0, &truth_rig)]);
    let marker = ProbeMarker::paper();
    let config = FocusConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut selector = FocusSelector::new(&lib, &config).unwrap();
    let mut switches = 0;
    let mut first = None;
    for pose in reconstruction_poses(1).iter().take(12) {
        let obs = noisy(
            &exact_observations(&truth_rig, &marker, pose),
            SIGMA_PX,
            &mut rng,
        );
        let out = score_settings(&lib, &marker, &obs, &config).unwrap();
        let d = selector.update(&out);
        if first.is_none() {
            first = d.setting;
        } else {
            switches += usize::from(d.switched);
        }
        assert!(d.challenger_evidence <= config.switch_log_odds);
    }
    assert!(first.is_some());
    assert!(
        switches <= 1,
        "{switches} switches between near-equal settings"
    );
    // A gross difference switches at once: start on the wrong setting, feed frames of the right one.
    let wrong = shifted(&truth_rig, 1.5);
    let lib = library(&[("wrong", 100.0, &wrong), ("right", 160.0, &truth_rig)]);
    let mut selector = FocusSelector::new(&lib, &config).unwrap();
    let wrong_obs = noisy(
        &exact_observations(&wrong, &marker, &reconstruction_poses(2)[0]),
        SIGMA_PX,
        &mut rng,
    );
    let d = selector.update(&score_settings(&lib, &marker, &wrong_obs, &config).unwrap());
    assert_eq!(d.setting, Some(0));
    let right_obs = noisy(
        &exact_observations(&truth_rig, &marker, &reconstruction_poses(2)[1]),
        SIGMA_PX,
        &mut rng,
    );
    let d = selector.update(&score_settings(&lib, &marker, &right_obs, &config).unwrap());
    assert!(d.switched);
    assert_eq!(d.setting, Some(1));
    assert_eq!(d.stale, Some(false));
}

#[test]
fn too_little_marker_is_not_scored_and_bad_options_are_refused() {
    let rig = narrow_rig();
    let lib = library(&[("a", 100.0, &rig)]);
    let marker = ProbeMarker::paper();
    let out = score_settings(
        &lib,
        &marker,
        &lusar_tracking::MarkerObservations::new(),
        &FocusConfig::default(),
    )
    .unwrap();
    assert!(matches!(out, FocusOutcome::NotScored(_)));
    let mut selector = FocusSelector::new(&lib, &FocusConfig::default()).unwrap();
    let d = selector.update(&out);
    assert_eq!((d.setting, d.stale), (None, None));
    for bad in [
        FocusConfig {
            false_alarm_rate: 0.0,
            ..FocusConfig::default()
        },
        FocusConfig {
            corner_sigma_px: -1.0,
            ..FocusConfig::default()
        },
        FocusConfig {
            model_scale_sd: f64::NAN,
            ..FocusConfig::default()
        },
    ] {
        let e = score_settings(
            &lib,
            &marker,
            &lusar_tracking::MarkerObservations::new(),
            &bad,
        )
        .unwrap_err();
        assert!(e.to_string().contains("focus option"), "{e}");
    }
}
