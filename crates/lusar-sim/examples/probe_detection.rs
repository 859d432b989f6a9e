//! How completely the marker is detected on the virtual lab's probe views: per frame, the points found by
//! `detect_marker` (both faces, both images) and by one `detect_strip` per face on the whole image, against the
//! points the truth marks visible, and whether each pose method tracks the frame from them (`[TT]`: both).
//!
//! `cargo run -p lusar-sim --example probe_detection -- [RIG] [KIND] [SEED] [OUT_DIR]`
//! (defaults: narrow-100 reconstruction 100; with OUT_DIR the left/right PNGs are written there).

use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, RigRays};
use lusar_tracking::detect::{DetectConfig, detect_marker, strip_spec};
use lusar_tracking::{PoseConfig, PoseMethod, PoseOutcome, Side, estimate_pose};
use lusar_vision::{GreyImage, StripConfig, detect_strip};

/// A detected point farther than this from its true pixel is a wrong id (as the tests).
const WRONG_ID_PX: f64 = 2.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let rig_name = args.first().map_or("narrow-100", String::as_str);
    let kind = match args.get(1).map_or("reconstruction", String::as_str) {
        "calibration" => Kind::Calibration,
        "focus" => Kind::Focus,
        "reconstruction" => Kind::Reconstruction,
        other => return Err(format!("unknown kind {other:?}").into()),
    };
    let seed: u64 = args.get(2).map_or(Ok(100), |s| s.parse())?;
    let out = args.get(3);
    let lab = Lab::paper()?;
    let plan = lab.plan(
        &Job {
            rig: rig_name.into(),
            kind,
        },
        seed,
    )?;
    let rays = RigRays::new(&plan.cams)?;
    let rig = plan.cams.stereo_rig()?;
    let (mut found, mut visible, mut wrong) = (0usize, 0usize, 0usize);
    // Frames tracked by each pose method (triangulate + register, stereo reprojection).
    let mut tracked = [0usize; 2];
    for i in 0..Lab::frame_count(&plan) {
        let f = lab.render_frame(&plan, &rays, i)?;
        let grey = |g: &lusar_sim::GreyFrame| {
            GreyImage::from_raw(g.width(), g.height(), g.data().to_vec())
        };
        let (l, r) = (grey(&f.left)?, grey(&f.right)?);
        let (obs, rep) = detect_marker(
            &rig,
            &lab.models.marker,
            &l,
            &r,
            None,
            &DetectConfig::default(),
        )?;
        // Detected points against their truth: the worst offset, and those beyond 2 px (wrong ids).
        let mut worst = (0.0f64, 0u32);
        for (side, truth) in [
            (Side::Left, &f.truth.left_points),
            (Side::Right, &f.truth.right_points),
        ] {
            for o in obs.points() {
                let (Some(q), Some(t)) = (o.pixel(side), truth.iter().find(|p| p.id == o.id))
                else {
                    continue;
                };
                let d = (q.x - t.xy[0]).hypot(q.y - t.xy[1]);
                if d > worst.0 {
                    worst = (d, o.id);
                }
                if d > WRONG_ID_PX {
                    wrong += 1;
                }
            }
        }
        let mut status = String::new();
        for (k, method) in [
            PoseMethod::TriangulateRegister,
            PoseMethod::StereoReprojection,
        ]
        .into_iter()
        .enumerate()
        {
            let config = PoseConfig {
                method,
                ..PoseConfig::default()
            };
            match estimate_pose(&rig, &lab.models.marker, &obs, &config)? {
                PoseOutcome::Tracked(_) => {
                    tracked[k] += 1;
                    status += "T";
                }
                PoseOutcome::NotTracked(_) => status += "-",
            }
        }
        let mut line = format!(
            "frame {i:2} [{status}]: marker L {:2} R {:2} stereo {:2} (symmetric dropped {}, worst {:.2} px id {}) | strips:",
            obs.num_on(Side::Left),
            obs.num_on(Side::Right),
            obs.num_stereo(),
            rep.symmetric_dropped,
            worst.0,
            worst.1
        );
        for (name, img, truth) in [
            ("L", &l, &f.truth.left_points),
            ("R", &r, &f.truth.right_points),
        ] {
            visible += truth.iter().filter(|p| p.visible).count();
            for face in &lab.models.marker.faces {
                let vis = truth
                    .iter()
                    .filter(|p| p.face.as_deref() == Some(&face.name) && p.visible)
                    .count();
                let d = detect_strip(img, &strip_spec(face)?, &StripConfig::default())?;
                line += &format!(
                    " {name}{} {:2}/{vis:2}",
                    face.squares_long,
                    d.map_or(0, |d| d.points.len())
                );
            }
        }
        found += obs.num_on(Side::Left) + obs.num_on(Side::Right);
        println!("{line}");
        if let Some(dir) = out {
            std::fs::write(format!("{dir}/left_{i:02}.png"), f.left.to_png()?)?;
            std::fs::write(format!("{dir}/right_{i:02}.png"), f.right.to_png()?)?;
        }
    }
    println!(
        "{rig_name} seed {seed}: detect_marker found {found} of {visible} visible points ({:.0} %), {wrong} more than {WRONG_ID_PX} px from their truth; frames tracked {} (triangulate + register), {} (stereo reprojection) of {}",
        100.0 * found as f64 / visible.max(1) as f64,
        tracked[0],
        tracked[1],
        Lab::frame_count(&plan)
    );
    Ok(())
}
