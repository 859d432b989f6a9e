//! The phantom's fiducials on rendered probe views: `lusar_tracking::phantom_registration::phantom_from_images` finds the four
//! spheres as bright blobs in both images, matches them to the model and registers `camera_from_phantom`, which is
//! compared with the truth. Run with `--nocapture` for the figures.

use lusar_geometry::transform::difference;
use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, RigRays};
use lusar_tracking::phantom_registration::{PhantomConfig, PhantomOutcome, phantom_from_images};
use lusar_vision::GreyImage;

/// Frames per rig.
const FRAMES: usize = 6;
/// The error must lie within this many of the reported standard deviations (position: the norm of the three).
const COVERAGE_SIGMAS: f64 = 3.0;
/// Largest position error (mm) of `camera_from_phantom` accepted, per rig: the narrow rig's (5 mm baseline,
/// fiducials 100-150 mm away) depth error is ~20x the wide rig's. Measured with seed 5: worst 0.23 mm narrow,
/// 0.015 mm wide.
const MAX_POSITION_ERROR_MM: [(&str, f64); 2] = [("narrow-100", 1.0), ("wide", 0.1)];

fn grey(f: &lusar_sim::GreyFrame) -> GreyImage {
    GreyImage::from_raw(f.width(), f.height(), f.data().to_vec()).unwrap()
}

fn register(rig_name: &str) -> (f64, f64, f64) {
    let lab = Lab::paper().unwrap();
    let plan = lab
        .plan(
            &Job {
                rig: rig_name.into(),
                kind: Kind::Calibration,
            },
            5,
        )
        .unwrap();
    let truth = plan.camera_from_phantom.unwrap();
    let rays = RigRays::new(&plan.cams).unwrap();
    let rig = plan.cams.stereo_rig().unwrap();
    let (mut worst_t, mut worst_r, mut worst_fre) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..FRAMES {
        let f = lab.render_frame(&plan, &rays, i).unwrap();
        let out = phantom_from_images(
            &rig,
            &lab.models.fiducials,
            &grey(&f.left),
            &grey(&f.right),
            &PhantomConfig::default(),
        )
        .unwrap();
        let PhantomOutcome::Registered(p) = out else {
            panic!("{rig_name} frame {i}: {out:?}");
        };
        assert_eq!(
            p.fiducials.len(),
            lab.models.fiducials.fiducials.len(),
            "{rig_name} frame {i}: not every fiducial matched"
        );
        let (r, t) = difference(&p.camera_from_phantom, &truth);
        let sd = p.covariance.diagonal().map(f64::sqrt);
        println!(
            "{rig_name} frame {i}: position error {t:.3} mm, rotation {:.3} deg, FRE {:.3} mm; sd position {:.3} {:.3} \
             {:.3} mm",
            r.to_degrees(),
            p.fre_mm,
            sd[3],
            sd[4],
            sd[5]
        );
        // The reported covariance must cover the error (it is conservative: σ = 0.3 px covers hand-picked
        // centres, the rendered blobs' centroids are better).
        let sd_pos = (sd[3] * sd[3] + sd[4] * sd[4] + sd[5] * sd[5]).sqrt();
        let sd_rot = (sd[0] * sd[0] + sd[1] * sd[1] + sd[2] * sd[2]).sqrt();
        assert!(
            t < COVERAGE_SIGMAS * sd_pos && r < COVERAGE_SIGMAS * sd_rot,
            "{rig_name} frame {i}: error {t:.3} mm / {r:.5} rad against sd {sd_pos:.3} mm / {sd_rot:.5} rad"
        );
        worst_t = worst_t.max(t);
        worst_r = worst_r.max(r);
        worst_fre = worst_fre.max(p.fre_mm);
    }
    (worst_t, worst_r, worst_fre)
}

#[test]
fn rendered_fiducials_register_the_phantom() {
    for (rig, _) in MAX_POSITION_ERROR_MM {
        let (t, r, fre) = register(rig);
        println!(
            "{rig}: worst position {t:.3} mm, rotation {:.3} deg, FRE {fre:.3} mm",
            r.to_degrees()
        );
        let limit = MAX_POSITION_ERROR_MM
            .iter()
            .find(|(name, _)| *name == rig)
            .unwrap()
            .1;
        assert!(t < limit, "{rig}: position error {t:.3} mm");
    }
}
