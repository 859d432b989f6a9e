//! Wire-echo segmentation on full B-mode frames of the iCAL double-N phantom, against PLUS's segmentation
//! baselines (`shared/data/plus-segmentation/SOURCE.md`): VLCUS (201 frames) and BK Medical (frames 0-5).

use lusar_ultrasound::plus_results::{SegmentationCase, read_segmentation_baseline};
use lusar_ultrasound::segmentation::{FrameSegmentation, Segmenter};
use lusar_ultrasound::{read_device_set, read_sequence};

fn stats(v: &mut [f64]) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    (q(0.5), q(0.95), v[v.len() - 1])
}

struct Comparison {
    plus_ok: usize,
    both_ok: usize,
    ours_only: usize,
    point_distances: Vec<f64>,
    candidate_distances: Vec<f64>,
    candidate_count_equal: usize,
}

fn compare(
    rel_dir: &str,
    device: &str,
    sequence: &str,
    baseline: &str,
    frames: usize,
) -> Option<Comparison> {
    let rels = [device, baseline, sequence].map(|f| format!("{rel_dir}/{f}"));
    let [device, baseline, sequence] =
        lusar_testdata::data_files(rels.each_ref().map(String::as_str))?;
    let device = read_device_set(&device).unwrap();
    let cases: Vec<SegmentationCase> = read_segmentation_baseline(&baseline).unwrap();
    let seq = read_sequence(&sequence).unwrap();
    let mut segmenter = Segmenter::new(
        device.segmentation.as_ref().unwrap(),
        device.phantom.as_ref().unwrap(),
    )
    .unwrap();
    let mut c = Comparison {
        plus_ok: 0,
        both_ok: 0,
        ours_only: 0,
        point_distances: Vec::new(),
        candidate_distances: Vec::new(),
        candidate_count_equal: 0,
    };
    for case in cases.iter().take(frames) {
        let frame = seq.frame(case.frame_index).unwrap();
        let s: FrameSegmentation = segmenter
            .segment(frame.image, seq.width(), seq.height())
            .unwrap();
        // Candidates: the same set (PLUS's sort is not stable, so equal intensities may swap ranks). Each of
        // PLUS's candidates is matched to the nearest of ours, whose intensity must agree to PLUS's 6 printed digits.
        if s.candidates.len() == case.candidates.len() {
            c.candidate_count_equal += 1;
        }
        for theirs in &case.candidates {
            let d = |o: &&lusar_ultrasound::segmentation::DotCandidate| {
                (o.position_px[0] - theirs.position_px[0])
                    .hypot(o.position_px[1] - theirs.position_px[1])
            };
            let Some(ours) = s.candidates.iter().min_by(|a, b| d(a).total_cmp(&d(b))) else {
                c.candidate_distances.push(f64::INFINITY);
                continue;
            };
            c.candidate_distances.push(d(&ours));
            if d(&ours) < 0.01 {
                assert!(
                    (ours.intensity - theirs.intensity).abs() <= 1e-5 * theirs.intensity.abs(),
                    "frame {}: intensity {} vs PLUS {}",
                    case.frame_index,
                    ours.intensity,
                    theirs.intensity
                );
            }
        }
        c.plus_ok += usize::from(case.success);
        match (case.success, s.is_success()) {
            (true, true) => {
                c.both_ok += 1;
                let ours = s.wire_points_px();
                assert_eq!(ours.len(), 6);
                for (p, q) in ours.iter().zip(&case.points_px) {
                    c.point_distances.push((p[0] - q[0]).hypot(p[1] - q[1]));
                }
            }
            (false, true) => c.ours_only += 1,
            (true, false) => println!(
                "{} frame {}: PLUS ok, lusar {:?}",
                sequence.display(),
                case.frame_index,
                s.outcome
            ),
            (false, false) => {}
        }
    }
    Some(c)
}

fn report(name: &str, frames: usize, c: &mut Comparison) {
    let (median, p95, max) = stats(&mut c.point_distances);
    let (cm, cp95, cmax) = stats(&mut c.candidate_distances);
    println!(
        "{name}: PLUS segmented {} of {frames} frames, lusar {} of those ({:.1}%) and {} others; \
         wire points: median {median:.5} px, p95 {p95:.5} px, max {max:.5} px over {} points; \
         candidates: same count in {} frames, nearest-match distance median {cm:.5} px, p95 {cp95:.5}, max {cmax:.5}",
        c.plus_ok,
        c.both_ok,
        100.0 * c.both_ok as f64 / c.plus_ok as f64,
        c.ours_only,
        c.point_distances.len(),
        c.candidate_count_equal,
    );
}

#[test]
fn vlcus_matches_plus_baseline() {
    let Some(mut c) = compare(
        "plus-segmentation",
        "PlusDeviceSet_iCal_CalibrationOnly_VLCUS_FrameGrabber.xml",
        "SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha",
        "SegmentationTest_VLCUS_RandomStepperMotionData2_Segmentation_baseline.xml",
        201,
    ) else {
        return;
    };
    report("VLCUS", 201, &mut c);
    assert_eq!(c.plus_ok, 196);
    assert_eq!(c.candidate_count_equal, 201);
    let (_, _, cmax) = stats(&mut c.candidate_distances);
    assert!(cmax < 0.002, "candidate max distance {cmax}");
    assert!(
        c.both_ok as f64 >= 0.95 * c.plus_ok as f64,
        "{} of {}",
        c.both_ok,
        c.plus_ok
    );
    let (median, _, _) = stats(&mut c.point_distances);
    assert!(median < 0.5, "median {median}");
}

#[test]
fn bk_matches_plus_baseline() {
    let Some(mut c) = compare(
        "plus-segmentation",
        "PlusDeviceSet_iCal_CalibrationOnly_BKMedical_FrameGrabber.xml",
        "SegmentationTest_BKMedical_RandomStepperMotionData2_Trimmed.igs.mha",
        "SegmentationTest_BKMedical_RandomStepperMotionData2_Segmentation_baseline.xml",
        6,
    ) else {
        return;
    };
    report("BK frames 0-5", 6, &mut c);
    assert_eq!(c.plus_ok, 6);
    assert_eq!(c.candidate_count_equal, 6);
    let (_, _, cmax) = stats(&mut c.candidate_distances);
    assert!(cmax < 0.002, "candidate max distance {cmax}");
    assert!(
        c.both_ok as f64 >= 0.95 * c.plus_ok as f64,
        "{} of {}",
        c.both_ok,
        c.plus_ok
    );
    let (median, _, _) = stats(&mut c.point_distances);
    assert!(median < 0.5, "median {median}");
}
