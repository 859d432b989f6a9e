//! Rendered probe frames: the strips are found by `lusar_vision::strip::detect_strip` with their true ids, and
//! the ultrasound frames are segmented by the project's `Segmenter` at the true echoes.

use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, RigRays};
use lusar_sim::plus_xml::segmentation_parameters;
use lusar_ultrasound::segmentation::Segmenter;
use lusar_vision::{GreyImage, StripConfig, StripSpec, detect_strip};

/// A strip point further than this from its truth is a wrong id.
const WRONG_ID_PX: f64 = 2.0;
/// Fewest strip detections accepted, as a fraction of the face views whose points are all visible (measured: 48 %
/// narrow, 79 % wide at seed 11; the misses are `detect_strip`'s, see the crate report).
const MIN_STRIP_RATE: f64 = 0.4;
/// Largest RMS of the strips' inner points (px).
const MAX_STRIP_RMS_PX: f64 = 0.3;
/// Fewest ultrasound frames with every N labelled, as a fraction.
const MIN_SEGMENTED: f64 = 0.9;
/// Largest RMS error of a segmented echo from its true position (px).
const MAX_ECHO_RMS_PX: f64 = 1.5;

fn frames(rig: &str, kind: Kind, n: usize) -> (Lab, Vec<lusar_sim::lab::RenderedFrame>) {
    let lab = Lab::paper().unwrap();
    let plan = lab
        .plan(
            &Job {
                rig: rig.into(),
                kind,
            },
            11,
        )
        .unwrap();
    let rays = RigRays::new(&plan.cams).unwrap();
    let n = n.min(Lab::frame_count(&plan));
    let f = (0..n)
        .map(|i| lab.render_frame(&plan, &rays, i).unwrap())
        .collect();
    (lab, f)
}

/// The image cropped to the points' bounding box grown by a third of its larger side; and the crop's origin.
fn crop(img: &lusar_sim::GreyFrame, pts: &[[f64; 2]]) -> (GreyImage, [u32; 2]) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in pts {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    let m = (x1 - x0).max(y1 - y0) / 3.0;
    let (w, h) = (img.width() as f64, img.height() as f64);
    let (x0, y0) = ((x0 - m).max(0.0) as u32, (y0 - m).max(0.0) as u32);
    let (x1, y1) = ((x1 + m).min(w - 1.0) as u32, (y1 + m).min(h - 1.0) as u32);
    let (cw, ch) = (x1 - x0 + 1, y1 - y0 + 1);
    let mut data = Vec::with_capacity((cw * ch) as usize);
    for y in y0..=y1 {
        let row = (y * img.width()) as usize;
        data.extend_from_slice(&img.data()[row + x0 as usize..=row + x1 as usize]);
    }
    (GreyImage::from_raw(cw, ch, data).unwrap(), [x0, y0])
}

fn strips(rig: &str) {
    let (lab, frames) = frames(rig, Kind::Calibration, 12);
    if let Some(f) = frames.first() {
        let path = lusar_testdata::scratch("sim_probe").join(format!("sim_probe_{rig}.png"));
        std::fs::write(&path, f.left.to_png().unwrap()).unwrap();
        println!("first left frame: {}", path.display());
    }
    let (mut seen, mut found, mut sq, mut n, mut turned) = (0, 0, 0.0, 0usize, 0);
    let (mut bsq, mut bn, mut bworst) = (0.0, 0usize, 0.0f64);
    for f in &frames {
        for (img, truth) in [
            (&f.left, &f.truth.left_points),
            (&f.right, &f.truth.right_points),
        ] {
            for face in &lab.models.marker.faces {
                let pts: Vec<_> = truth
                    .iter()
                    .filter(|p| p.face.as_deref() == Some(&face.name))
                    .collect();
                if !pts.iter().all(|p| p.visible) {
                    continue;
                }
                seen += 1;
                // The search region a tracker would use: the face's neighbourhood (the other strip's end would
                // otherwise pass for a partial view of this one, a documented limit of detect_strip).
                let (g, [ox, oy]) = crop(img, &pts.iter().map(|p| p.xy).collect::<Vec<_>>());
                let spec = StripSpec::new(face.squares_long, face.square_mm).unwrap();
                let Some(mut det) = detect_strip(&g, &spec, &StripConfig::default()).unwrap()
                else {
                    continue;
                };
                for p in &mut det.points {
                    p.xy[0] += ox as f64;
                    p.xy[1] += oy as f64;
                }
                found += 1;
                let cols = face.squares_long + 1;
                // A full view of a 180°-symmetric strip (6x2) may be labelled either way round (the detector's
                // documented convention); the truth uses the model's labelling.
                let err = |turn: bool| -> Vec<f64> {
                    det.points
                        .iter()
                        .map(|p| {
                            let (c, r) = (p.id % cols, p.id / cols);
                            let local = if turn {
                                (2 - r) * cols + (face.squares_long - c)
                            } else {
                                p.id
                            };
                            let t = pts.iter().find(|q| q.id == face.id_offset + local).unwrap();
                            (p.xy[0] - t.xy[0]).hypot(p.xy[1] - t.xy[1])
                        })
                        .collect()
                };
                // The labelling is decided on the inner saddles (the 6x2's two labellings differ there by whole
                // squares); border vertices are reported separately.
                let inner = |id: u32| {
                    let (c, r) = (id % cols, id / cols);
                    r == 1 && c > 0 && c < face.squares_long
                };
                let mut e = err(false);
                let wrong = |e: &[f64]| {
                    det.points
                        .iter()
                        .zip(e)
                        .any(|(p, x)| inner(p.id) && *x > WRONG_ID_PX)
                };
                if face.squares_long % 2 == 0 && wrong(&e) {
                    e = err(true);
                    turned += 1;
                }
                for (p, x) in det.points.iter().zip(e) {
                    if inner(p.id) {
                        assert!(
                            x < WRONG_ID_PX,
                            "{rig} frame {}: strip {} inner point {x:.2} px off",
                            f.truth.index,
                            face.name
                        );
                        sq += x * x;
                        n += 1;
                    } else {
                        if std::env::var("LUSAR_DEBUG_BORDER").is_ok() {
                            let t = pts.iter().find(|q| q.id == face.id_offset + p.id).unwrap();
                            println!(
                                "border {} id {} err {x:.2} det {:?} truth {:?}",
                                face.name, p.id, p.xy, t.xy
                            );
                        }
                        bsq += x * x;
                        bn += 1;
                        bworst = bworst.max(x);
                    }
                }
            }
        }
    }
    let rate = found as f64 / seen.max(1) as f64;
    let rms = (sq / n.max(1) as f64).sqrt();
    let brms = (bsq / bn.max(1) as f64).sqrt();
    println!(
        "{rig}: strips found in {found}/{seen} fully visible face views ({:.0} %), {n} inner points RMS {rms:.3} px; \
         {bn} border vertices RMS {brms:.2} px, worst {bworst:.2} px; {turned} 6x2 views labelled the other way round",
        100.0 * rate
    );
    assert!(rate >= MIN_STRIP_RATE, "{rate}");
    assert!(rms < MAX_STRIP_RMS_PX, "{rms}");
}

#[test]
fn narrow_strips_are_found_with_their_ids() {
    strips("narrow-100");
}

#[test]
fn wide_strips_are_found_with_their_ids() {
    strips("wide");
}

#[test]
fn segmentation_finds_the_rendered_wires() {
    let (lab, frames) = frames("narrow-100", Kind::Calibration, 30);
    let us = &lab.apparatus.ultrasound;
    if let Some(f) = frames.first() {
        let u = f.us.as_ref().unwrap();
        let path = lusar_testdata::scratch("sim_us").join("sim_us.png");
        std::fs::write(&path, u.to_png().unwrap()).unwrap();
        println!("first ultrasound frame: {}", path.display());
    }
    let mut seg = Segmenter::new(&segmentation_parameters(us), &lab.phantom).unwrap();
    let (mut ok, mut sq, mut n, mut worst) = (0, 0.0, 0usize, 0.0f64);
    for f in &frames {
        let u = f.us.as_ref().unwrap();
        let r = seg
            .segment(u.data(), u.width() as usize, u.height() as usize)
            .unwrap();
        if let Some(why) = r.failure() {
            println!("frame {}: {why}", f.truth.index);
            continue;
        }
        ok += 1;
        for p in r.patterns() {
            for (w, xy) in p.points_px.iter().enumerate() {
                let t = f
                    .truth
                    .echoes
                    .iter()
                    .find(|e| e.pattern == p.pattern && e.wire == w)
                    .unwrap();
                let e = (xy[0] - t.px[0]).hypot(xy[1] - t.px[1]);
                sq += e * e;
                n += 1;
                worst = worst.max(e);
            }
        }
    }
    let rms = (sq / n.max(1) as f64).sqrt();
    println!(
        "segmentation: {ok}/{} frames with all 3 Ns, {n} echoes, RMS {rms:.3} px = {:.3} mm, worst {worst:.2} px",
        frames.len(),
        rms * us.spacing_mm[0]
    );
    assert!(ok as f64 >= MIN_SEGMENTED * frames.len() as f64, "{ok}");
    assert!(rms < MAX_ECHO_RMS_PX, "{rms}");
}
