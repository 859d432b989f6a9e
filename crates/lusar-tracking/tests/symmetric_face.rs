//! The 180°-symmetric 6x2 face oriented without an identified 7x2 (`symmetry`'s third kind of evidence: the 7x2's
//! squares in the image), and dropped, never guessed, when that evidence is taken away.
//!
//! The frame: the virtual lab's narrow rig (100 mm focus), reconstruction pose 12 of seed 4, where the top 7x2 face
//! is seen at a grazing angle (squares ~5 px across) and the strip detector identifies it in neither image.

mod common;
use common::grey;
use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, RigRays};
use lusar_sim::truth::PointTruth;
use lusar_tracking::Side;
use lusar_tracking::detect::{DetectConfig, detect_marker};
use lusar_vision::GreyImage;
use nalgebra::Point2;

/// A detected point farther than this from its true pixel has a wrong id (the squares are ~17 px long here).
const WRONG_ID_PX: f64 = 2.0;
/// The painted-out 7x2: its outline grown by this fraction of its size from its centre (covers its border
/// vertices' surroundings, short of the 6x2 about 1.4 squares away).
const PAINT_GROWTH: f64 = 0.15;

const SEED: u64 = 4;
const FRAME: usize = 12;
/// The 7x2 face's outer corners (marker ids: `id_offset` 100 + local ids 0, 7, 23, 16), in order round it.
const OUTLINE_IDS: [u32; 4] = [100, 107, 123, 116];

/// Fills the convex quadrilateral through the truth pixels of `OUTLINE_IDS` (grown by `PAINT_GROWTH`) with the
/// median grey of its outline: the 7x2 gone, the probe body's grey in its place.
fn paint_out(img: &mut GreyImage, truth: &[PointTruth]) {
    let corners: Vec<Point2<f64>> = OUTLINE_IDS
        .iter()
        .map(|id| {
            let t = truth.iter().find(|p| p.id == *id).unwrap();
            Point2::new(t.xy[0], t.xy[1])
        })
        .collect();
    let c = corners
        .iter()
        .fold(Point2::origin(), |a, p| a + p.coords / 4.0);
    let q: Vec<Point2<f64>> = corners
        .iter()
        .map(|p| c + (p - c) * (1.0 + PAINT_GROWTH))
        .collect();
    let cross = |a: Point2<f64>, b: Point2<f64>, x: f64, y: f64| {
        (b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x)
    };
    let sign = cross(q[0], q[1], q[2].x, q[2].y).signum();
    let inside = |x: f64, y: f64| (0..4).all(|k| sign * cross(q[k], q[(k + 1) % 4], x, y) >= 0.0);
    let mut outline: Vec<u8> = (0..4)
        .flat_map(|k| {
            let (a, b) = (q[k], q[(k + 1) % 4]);
            (0..50).map(move |i| a + (b - a) * (f64::from(i) / 50.0))
        })
        .filter_map(|p| img.get(p.x.round() as u32, p.y.round() as u32))
        .collect();
    outline.sort_unstable();
    let fill = outline[outline.len() / 2];
    let w = img.width();
    for y in 0..img.height() {
        for x in 0..w {
            if inside(f64::from(x), f64::from(y)) {
                img.data_mut()[(y * w + x) as usize] = fill;
            }
        }
    }
}

#[test]
fn the_6x2_is_oriented_by_the_7x2_squares_and_dropped_without_them() {
    let lab = Lab::paper().unwrap();
    let job = Job {
        rig: "narrow-100".into(),
        kind: Kind::Reconstruction,
    };
    let plan = lab.plan(&job, SEED).unwrap();
    let rays = RigRays::new(&plan.cams).unwrap();
    let rig = plan.cams.stereo_rig().unwrap();
    let f = lab.render_frame(&plan, &rays, FRAME).unwrap();
    let marker = &lab.models.marker;
    let six = marker.faces.iter().find(|f| f.squares_long == 6).unwrap();
    let seven = marker.faces.iter().find(|f| f.squares_long == 7).unwrap();
    let (mut left, mut right) = (grey(&f.left), grey(&f.right));

    let (obs, report) =
        detect_marker(&rig, marker, &left, &right, None, &DetectConfig::default()).unwrap();
    // The case this test is about: no 7x2 point in either image (if the detector learns to find this 7x2, pick a
    // frame where it still does not).
    assert!(
        obs.points().iter().all(|p| seven.local_id(p.id).is_none()),
        "the 7x2 is identified in this frame now; the test needs a frame where it is not"
    );
    assert_eq!(report.symmetric_dropped, 0, "{report:?}");
    for (side, truth) in [
        (Side::Left, &f.truth.left_points),
        (Side::Right, &f.truth.right_points),
    ] {
        let mut n = 0;
        for p in obs.points() {
            let Some(q) = p.pixel(side) else { continue };
            let t = truth.iter().find(|t| t.id == p.id).unwrap();
            let d = (q.x - t.xy[0]).hypot(q.y - t.xy[1]);
            assert!(
                d < WRONG_ID_PX,
                "{side:?}: id {} is {d:.2} px from its truth",
                p.id
            );
            assert!(six.local_id(p.id).is_some());
            n += 1;
        }
        assert_eq!(n, six.num_points() as usize, "{side:?}: the whole 6x2");
    }

    // Without the 7x2's squares nothing tells the two labellings apart: the 6x2 is dropped in both images.
    paint_out(&mut left, &f.truth.left_points);
    paint_out(&mut right, &f.truth.right_points);
    let (obs, report) =
        detect_marker(&rig, marker, &left, &right, None, &DetectConfig::default()).unwrap();
    assert_eq!(obs.points().len(), 0, "{:?}", obs.points());
    assert_eq!(report.symmetric_dropped, 2, "{report:?}");
}
