//! The marker in one field of an interlaced frame (the even lines: pixels twice as tall as wide), tracked with the
//! rig calibrated in the field's pixels and `DetectConfig::pixel_aspect` 2: the same ids as in the frames, the
//! points at their true field pixels, the poses as good as the frames'.

use lusar_camera::{CameraModel, StereoRig};
use lusar_geometry::transform::difference;
use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, RigRays};
use lusar_sim::truth::iso;
use lusar_tracking::detect::{DetectConfig, detect_marker};
use lusar_tracking::{PoseConfig, Side, estimate_pose};
use lusar_vision::GreyImage;

/// Frames of the wide rig's reconstruction part (seed 1) used.
const FRAMES: usize = 8;
/// Largest distance (field pixels) of a detected point from its true field pixel: a wrong id is a square away.
const WRONG_ID_PX: f64 = 1.5;
/// Largest position error (mm) of a field pose: the wide rig's frames are tracked to ~0.05 mm; a field has half
/// the rows, so its vertical corner noise is twice the frame's.
const MAX_POSITION_MM: f64 = 0.5;

/// The even lines of a frame.
fn even_field(f: &lusar_sim::GreyFrame) -> GreyImage {
    let w = f.width() as usize;
    let data: Vec<u8> = f
        .data()
        .chunks_exact(w)
        .step_by(2)
        .flat_map(|r| r.iter().copied())
        .collect();
    GreyImage::from_raw(f.width(), f.height().div_ceil(2), data).unwrap()
}

/// A frame camera seen in its even field: field row r is frame row 2r, so `fy / 2`, `cy / 2`.
fn field_camera(c: &CameraModel) -> CameraModel {
    let mut p = c.to_params();
    p[1] /= 2.0;
    p[3] /= 2.0;
    CameraModel::from_params(c.width(), c.height().div_ceil(2), &p).unwrap()
}

#[test]
fn fields_are_tracked_with_a_pixel_aspect_of_two() {
    let lab = Lab::paper().unwrap();
    let job = Job {
        rig: "wide".into(),
        kind: Kind::Reconstruction,
    };
    let plan = lab.plan(&job, 1).unwrap();
    let rays = RigRays::new(&plan.cams).unwrap();
    let rig = plan.cams.stereo_rig().unwrap();
    let field_rig = StereoRig::new(
        field_camera(&rig.left),
        field_camera(&rig.right),
        rig.right_from_left,
    )
    .unwrap();
    let marker = &lab.models.marker;
    let fields = DetectConfig {
        pixel_aspect: 2.0,
        ..DetectConfig::default()
    };
    let (mut tracked, mut squashed_points, mut field_points) = (0, 0, 0);
    let mut worst_mm = 0.0f64;
    for i in 0..FRAMES {
        let f = lab.render_frame(&plan, &rays, i).unwrap();
        let (l, r) = (even_field(&f.left), even_field(&f.right));
        let (obs, _) = detect_marker(&field_rig, marker, &l, &r, None, &fields).unwrap();
        let (squashed, _) =
            detect_marker(&field_rig, marker, &l, &r, None, &DetectConfig::default()).unwrap();
        squashed_points += squashed.points().len();
        field_points += obs.points().len();
        for (side, truth) in [
            (Side::Left, &f.truth.left_points),
            (Side::Right, &f.truth.right_points),
        ] {
            for p in obs.points() {
                let Some(q) = p.pixel(side) else { continue };
                let t = truth.iter().find(|t| t.id == p.id).unwrap();
                let d = (q.x - t.xy[0]).hypot(q.y - t.xy[1] / 2.0);
                assert!(
                    d < WRONG_ID_PX,
                    "frame {i} {side:?}: id {} {d:.2} px off",
                    p.id
                );
            }
        }
        let pose = estimate_pose(&field_rig, marker, &obs, &PoseConfig::default()).unwrap();
        let Some(pose) = pose.pose() else { continue };
        tracked += 1;
        let truth = iso(f.truth.camera_from_probe.as_ref().unwrap()).unwrap();
        let (_, t) = difference(&pose.camera_from_probe, &truth);
        assert!(t < MAX_POSITION_MM, "frame {i}: {t:.3} mm off");
        worst_mm = worst_mm.max(t);
    }
    println!(
        "{tracked} of {FRAMES} fields tracked (worst position error {worst_mm:.3} mm); {field_points} points with \
         pixel aspect 2, {squashed_points} without"
    );
    assert_eq!(tracked, FRAMES);
    assert!(field_points > squashed_points, "the stretch finds more");
}
