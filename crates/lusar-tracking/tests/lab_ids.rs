//! Ids never wrong, frames never lost, on the virtual lab's narrow-rig probe views: the 30 ultrasound-calibration
//! poses of seeds 1 to 5 (150 stereo pairs with dim, grazing and half-hidden faces), detected as the study does
//! (`detect_marker`, no prediction) and tracked by both pose methods.
//!
//! Seed 5's frame 1 once gave four inner corners of a dim 7x2 ids two squares off (a piece of the face's row taken
//! as its end, before `lusar_vision::strip`'s `row::select` dropped pieces of longer rows).

mod common;
use common::grey;
use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, RigRays};
use lusar_tracking::detect::{DetectConfig, detect_marker};
use lusar_tracking::{PoseConfig, PoseMethod, Side, estimate_pose};
use rayon::prelude::*;

/// A detected point farther than this from its true pixel has a wrong id (the squares are ~17 px long).
const WRONG_ID_PX: f64 = 2.0;
const SEEDS: std::ops::RangeInclusive<u64> = 1..=5;

#[test]
fn narrow_rig_calibration_views_keep_their_ids_and_are_all_tracked() {
    let lab = Lab::paper().unwrap();
    let job = Job {
        rig: "narrow-100".into(),
        kind: Kind::Calibration,
    };
    let marker = &lab.models.marker;
    let mut problems: Vec<String> = Vec::new();
    let mut frames = 0;
    for seed in SEEDS {
        let plan = lab.plan(&job, seed).unwrap();
        let rays = RigRays::new(&plan.cams).unwrap();
        let rig = plan.cams.stereo_rig().unwrap();
        let n = Lab::frame_count(&plan);
        frames += n;
        let mut found: Vec<String> = (0..n)
            .into_par_iter()
            .flat_map_iter(|i| {
                let f = lab.render_frame(&plan, &rays, i).unwrap();
                let (obs, _) = detect_marker(
                    &rig,
                    marker,
                    &grey(&f.left),
                    &grey(&f.right),
                    None,
                    &DetectConfig::default(),
                )
                .unwrap();
                let mut out = Vec::new();
                for (side, truth) in [
                    (Side::Left, &f.truth.left_points),
                    (Side::Right, &f.truth.right_points),
                ] {
                    for p in obs.points() {
                        let Some(q) = p.pixel(side) else { continue };
                        let t = truth.iter().find(|t| t.id == p.id).unwrap();
                        let d = (q.x - t.xy[0]).hypot(q.y - t.xy[1]);
                        if d >= WRONG_ID_PX {
                            out.push(format!(
                                "seed {seed} frame {i} {side:?}: id {} {d:.2} px from its truth",
                                p.id
                            ));
                        }
                    }
                }
                for method in [
                    PoseMethod::TriangulateRegister,
                    PoseMethod::StereoReprojection,
                ] {
                    let config = PoseConfig {
                        method,
                        ..PoseConfig::default()
                    };
                    if !estimate_pose(&rig, marker, &obs, &config)
                        .unwrap()
                        .is_tracked()
                    {
                        out.push(format!("seed {seed} frame {i}: not tracked by {method:?}"));
                    }
                }
                out
            })
            .collect();
        problems.append(&mut found);
    }
    assert_eq!(frames, 150);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
