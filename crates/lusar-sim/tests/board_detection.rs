//! Rendered board views: `lusar_vision`'s detector finds the corners with their true ids, at a sub-pixel error.

use lusar_sim::Models;
use lusar_sim::apparatus::{Apparatus, Job, Kind};
use lusar_sim::lab::{Lab, RigRays};
use lusar_vision::{BoardSpec, DetectorConfig, GreyImage, detect_board};

/// Largest RMS corner error accepted (px): the detector's figure on ideal renders is ~0.03 px; blur, noise,
/// distortion and tilt make it larger, but well below a tenth of a pixel on clean boards is the real expectation.
const MAX_RMS_PX: f64 = 0.15;
/// Fewest complete detections accepted per rig, of 40 images: the detector may give a partial grid on a steep
/// view (one of the wide rig's 40 at seed 7).
const MIN_COMPLETE: usize = 38;
/// Issue 14's figure for the HD preset (px RMS).
const HD_MAX_RMS_PX: f64 = 0.1;
/// A corner further than this from its truth means a wrong id.
const WRONG_ID_PX: f64 = 2.0;

fn run(rig: &str) -> (usize, usize, f64, f64) {
    run_in(&Lab::paper().unwrap(), rig)
}

fn run_in(lab: &Lab, rig: &str) -> (usize, usize, f64, f64) {
    let job = Job {
        rig: rig.into(),
        kind: Kind::Board,
    };
    let plan = lab.plan(&job, 7).unwrap();
    let rays = RigRays::new(&plan.cams).unwrap();
    let [c, r] = lab.apparatus.board.squares.map(|s| s - 1);
    let spec = BoardSpec::new(c, r).unwrap();
    let (mut found, mut total, mut sq, mut worst, mut n) = (0, 0, 0.0, 0.0f64, 0usize);
    for i in 0..Lab::frame_count(&plan) {
        let f = lab.render_frame(&plan, &rays, i).unwrap();
        for (img, truth) in [
            (&f.left, &f.truth.left_points),
            (&f.right, &f.truth.right_points),
        ] {
            total += 1;
            let g = GreyImage::from_raw(img.width(), img.height(), img.data().to_vec()).unwrap();
            let Some(det) = detect_board(&g, &spec, &DetectorConfig::default()).unwrap() else {
                continue;
            };
            if det.is_complete() {
                found += 1;
            }
            for corner in &det.corners {
                let t = truth.iter().find(|p| p.id == corner.id).unwrap();
                let e = (corner.xy[0] - t.xy[0]).hypot(corner.xy[1] - t.xy[1]);
                assert!(
                    e < WRONG_ID_PX,
                    "{rig} view {i}: corner {} is {e:.2} px from its truth",
                    corner.id
                );
                sq += e * e;
                worst = worst.max(e);
                n += 1;
            }
        }
    }
    let rms = (sq / n.max(1) as f64).sqrt();
    println!(
        "{rig}: complete boards {found}/{total}, {n} corners, RMS {rms:.4} px, worst {worst:.3} px"
    );
    (found, total, rms, worst)
}

#[test]
fn narrow_100_corners_match_the_truth() {
    let (found, total, rms, _) = run("narrow-100");
    assert!(found >= MIN_COMPLETE, "{found}/{total} complete");
    assert!(rms < MAX_RMS_PX, "{rms}");
}

#[test]
fn narrow_160_corners_match_the_truth() {
    let (found, total, rms, _) = run("narrow-160");
    assert!(found >= MIN_COMPLETE, "{found}/{total} complete");
    assert!(rms < MAX_RMS_PX, "{rms}");
}

#[test]
fn wide_corners_match_the_truth() {
    let (found, total, rms, _) = run("wide");
    assert!(found >= MIN_COMPLETE, "{found}/{total} complete");
    assert!(rms < MAX_RMS_PX, "{rms}");
}

/// Issue 14's HD preset (`lusar simulate hd`): 1920x1080, squares 66-90 px, defocus blur ~5.7 px, strong
/// vignetting. Every view found complete, corners within 0.1 px RMS of the truth (measured 40/40, 0.073 px; 37/40
/// without the detector's coarser pyramid levels; with a 1 mm pupil, 40/40 at 0.111 px).
#[test]
fn hd_laparoscope_views_are_all_found_within_a_tenth_of_a_pixel() {
    let lab = Lab::new(Apparatus::hd_laparoscope(), Models::paper()).unwrap();
    let (found, total, rms, _) = run_in(&lab, "hd");
    assert_eq!(found, total, "{found}/{total} complete");
    assert!(rms < HD_MAX_RMS_PX, "{rms}");
}
