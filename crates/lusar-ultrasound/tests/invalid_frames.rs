//! Frames whose tracker transform is INVALID (PLUS's mark of a tool the tracker did not see, and what
//! `merge_tracking` writes for an untracked frame) are skipped by the calibration with that reason, never used and
//! never silently dropped, on PLUS's real fCal recording.

use lusar_ultrasound::nwire::NWireGeometry;
use lusar_ultrasound::pipeline::{PipelineOptions, observe};
use lusar_ultrasound::{
    HomogeneousMatrix, MergeOptions, Segmenter, Sequence, merge_tracking, read_device_set,
    read_sequence,
};

/// Frames of the recording used (the first ones: enough to see used and skipped frames side by side).
const FRAMES: usize = 6;
/// The frames marked INVALID.
const INVALID: [usize; 2] = [1, 4];

#[test]
fn invalid_frames_are_skipped_with_their_reason() {
    let Some([config, seq]) = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
    ]) else {
        return;
    };
    let set = read_device_set(&config).unwrap();
    let full = read_sequence(&seq).unwrap();
    let mut short = Sequence::new(full.width(), full.height(), full.pixel_type());
    for f in full.frames().take(FRAMES) {
        short.push_frame(f.image, f.fields.clone()).unwrap();
    }
    // The recording's own poses, with the chosen frames not tracked; the reference as recorded in frame 0 (whether
    // a frame is used does not depend on where the reference is).
    let poses: Vec<Option<HomogeneousMatrix>> = short
        .frames()
        .map(|f| {
            (!INVALID.contains(&f.index)).then(|| f.fields.transforms["ProbeToTracker"].matrix)
        })
        .collect();
    let reference = short.frame(0).unwrap().fields.transforms["ReferenceToTracker"].matrix;
    let (merged, summary) =
        merge_tracking(short.clone(), &poses, &reference, &MergeOptions::default()).unwrap();
    assert_eq!(summary.invalid, INVALID.len());

    let phantom = set.phantom.as_ref().unwrap();
    let geometry = NWireGeometry::new(phantom).unwrap();
    let mut segmenter = Segmenter::new(set.segmentation.as_ref().unwrap(), phantom).unwrap();
    let reference_from_phantom = set
        .coordinates
        .rigid("reference_from_phantom", &config)
        .unwrap();
    let options = PipelineOptions::default();
    let before = observe(
        &short,
        &mut segmenter,
        &geometry,
        &reference_from_phantom,
        &options,
    )
    .unwrap();
    let after = observe(
        &merged,
        &mut segmenter,
        &geometry,
        &reference_from_phantom,
        &options,
    )
    .unwrap();
    // Without the marks the chosen frames are used (so the test can see them disappear).
    let used_before: Vec<usize> = before.echoes.iter().map(|e| e.frame).collect();
    for i in INVALID {
        assert!(
            used_before.contains(&i),
            "frame {i} is used as recorded: {:?}",
            before.skipped
        );
    }
    assert_eq!(after.frames, FRAMES);
    assert_eq!(
        after.used_frames + after.skipped.len(),
        FRAMES,
        "no frame dropped"
    );
    for i in INVALID {
        let (_, why) = after
            .skipped
            .iter()
            .find(|(k, _)| *k == i)
            .unwrap_or_else(|| panic!("frame {i} not skipped: {:?}", after.skipped));
        assert!(
            why.contains("INVALID") && why.contains("ProbeToTracker"),
            "{why}"
        );
        assert!(!after.points.iter().any(|p| p.frame == i));
    }
    // The other frames are used exactly as before.
    let used_after: Vec<usize> = after.echoes.iter().map(|e| e.frame).collect();
    let expected: Vec<usize> = used_before
        .into_iter()
        .filter(|i| !INVALID.contains(i))
        .collect();
    assert_eq!(used_after, expected);
}
