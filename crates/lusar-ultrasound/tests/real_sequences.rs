//! Reading PLUS's own test sequences (see shared/data/*/SOURCE.md).

mod common;

use std::time::Instant;

use lusar_ultrasound::sequence::{ImageStatus, PixelType, SequenceReader, TransformStatus};
use lusar_ultrasound::{ReadOptions, UltrasoundError, read_sequence};

fn rows(v: &[f64]) -> [[f64; 4]; 4] {
    assert_eq!(v.len(), 16);
    let mut r = [[0.0; 4]; 4];
    for (i, x) in v.iter().enumerate() {
        r[i / 4][i % 4] = *x;
    }
    r
}

fn check_fcal(rel: &str, frames: usize) {
    let Some(path) = lusar_testdata::data_file(rel) else {
        return;
    };
    let text = std::fs::read(&path).unwrap();
    let t0 = Instant::now();
    let seq = read_sequence(&path).unwrap();
    println!("read {rel}: {:.1} ms", t0.elapsed().as_secs_f64() * 1e3);
    assert_eq!(seq.frame_count(), frames);
    assert_eq!((seq.width(), seq.height()), (820, 616));
    assert_eq!(seq.pixel_type(), PixelType::U8);
    assert_eq!(seq.header().image_orientation.as_deref(), Some("MFA"));
    assert_eq!(seq.header().spacing_mm, [1.0, 1.0]);
    assert_eq!(
        seq.header()
            .fields
            .get("AnatomicalOrientation")
            .map(String::as_str),
        Some("RAI")
    );
    assert_eq!(seq.pixels().len(), 820 * 616 * frames);

    let last = frames - 1;
    for (frame, name) in [
        (0, "ProbeToTracker"),
        (0, "ReferenceToTracker"),
        (last, "ProbeToTracker"),
        (last, "StylusToTracker"),
    ] {
        let expected = rows(&common::header_numbers(
            &text,
            &format!("Seq_Frame{frame:04}_{name}Transform"),
        ));
        let got = seq.frame(frame).unwrap().transform(name).unwrap();
        assert_eq!(got.matrix.rows, expected, "frame {frame} {name}");
        assert_eq!(got.status, TransformStatus::Ok);
    }
    let ts_last = common::header_numbers(&text, &format!("Seq_Frame{last:04}_Timestamp"))[0];
    assert_eq!(seq.frame(last).unwrap().fields.timestamp, Some(ts_last));

    let mut previous = f64::NEG_INFINITY;
    let mut nonzero = 0usize;
    for f in seq.frames() {
        let t = f.fields.timestamp.unwrap();
        assert!(
            t > previous,
            "frame {}: timestamp {t} after {previous}",
            f.index
        );
        previous = t;
        assert_eq!(f.fields.image_status, Some(ImageStatus::Ok));
        assert_eq!(f.fields.transforms.len(), 3);
        for (name, t) in &f.fields.transforms {
            assert_eq!(t.status, TransformStatus::Ok, "frame {} {name}", f.index);
        }
        // Every tracker transform is rigid within PLUS's 6-digit precision.
        let tracker_from_probe = f.rigid_transform("ProbeToTracker").unwrap();
        assert!(tracker_from_probe.translation.vector.norm() > 100.0);
        f.rigid_transform("ReferenceToTracker").unwrap();
        nonzero += f.image.iter().filter(|&&p| p != 0).count();
    }
    let fraction = nonzero as f64 / seq.pixels().len() as f64;
    println!("{rel}: {:.2} % non-zero pixels", fraction * 100.0);
    assert!(
        (0.005..0.03).contains(&fraction),
        "non-zero fraction {fraction}"
    );
    // The lusar name reaches the same transform.
    let f0 = seq.frame(0).unwrap();
    assert_eq!(
        f0.transform_by_lusar_name("tracker_from_probe"),
        f0.transform("ProbeToTracker")
    );
}

#[test]
fn fcal_calibration_sequence() {
    check_fcal("plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha", 188);
}

#[test]
fn fcal_validation_sequence() {
    check_fcal("plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha", 94);
}

#[test]
fn streaming_reader_gives_the_same_frames() {
    let Some(path) =
        lusar_testdata::data_file("plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha")
    else {
        return;
    };
    let whole = read_sequence(&path).unwrap();
    let mut reader = SequenceReader::open(&path, &ReadOptions::default()).unwrap();
    assert_eq!(reader.header(), whole.header());
    let mut image = Vec::new();
    let mut count = 0;
    while let Some(i) = reader.read_next(&mut image).unwrap() {
        assert_eq!(i, count);
        assert_eq!(image.as_slice(), whole.frame(i).unwrap().image, "frame {i}");
        count += 1;
    }
    assert_eq!(count, 94);
}

#[test]
fn vlcus_segmentation_sequence() {
    let Some(path) = lusar_testdata::data_file(
        "plus-segmentation/SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha",
    ) else {
        return;
    };
    let text = std::fs::read(&path).unwrap();
    let seq = read_sequence(&path).unwrap();
    assert_eq!(seq.frame_count(), 201);
    assert_eq!((seq.width(), seq.height()), (640, 480));
    assert_eq!(seq.header().image_orientation.as_deref(), Some("MFA"));
    assert_eq!(
        seq.header()
            .fields
            .get("DefaultFrameTransformName")
            .map(String::as_str),
        Some("ToolToTrackerTransform")
    );
    let expected = rows(&common::header_numbers(
        &text,
        "Seq_Frame0200_ToolToTrackerTransform",
    ));
    let last = seq.frame(200).unwrap();
    let t = last.transform("ToolToTracker").unwrap();
    assert_eq!(t.matrix.rows, expected);
    // This file records neither statuses nor timestamps.
    assert_eq!(t.status, TransformStatus::Unrecorded);
    assert_eq!(last.fields.timestamp, None);
    assert_eq!(last.fields.image_status, None);
    let err = last.rigid_transform("ToolToTracker").unwrap_err();
    assert!(
        matches!(err, UltrasoundError::Transform { frame: 200, .. }),
        "{err}"
    );
    assert!(
        err.to_string().contains("VLCUS") && err.to_string().contains("frame 200"),
        "{err}"
    );
    // Full B-mode frames: most pixels are non-zero.
    let nonzero = seq.pixels().iter().filter(|&&p| p != 0).count();
    assert!(nonzero as f64 > 0.5 * seq.pixels().len() as f64);
}

#[test]
fn bk_trimmed_segmentation_sequence() {
    let Some(path) = lusar_testdata::data_file(
        "plus-segmentation/SegmentationTest_BKMedical_RandomStepperMotionData2_Trimmed.igs.mha",
    ) else {
        return;
    };
    let seq = read_sequence(&path).unwrap();
    // `DimSize = 640 480                      6`: PLUS's padding inside the value.
    assert_eq!(seq.frame_count(), 6);
    assert_eq!((seq.width(), seq.height()), (640, 480));
    assert_eq!(
        seq.header()
            .fields
            .get("UltrasoundImageType")
            .map(String::as_str),
        Some("BRIGHTNESS")
    );
    for f in seq.frames() {
        assert_eq!(f.fields.image_status, Some(ImageStatus::Ok));
        assert_eq!(
            f.transform("ToolToTracker").unwrap().status,
            TransformStatus::Unrecorded
        );
    }
    let m = seq
        .frame(5)
        .unwrap()
        .transform("ToolToTracker")
        .unwrap()
        .matrix;
    assert_eq!(m.rows[0][3], 2.87723);
    assert_eq!(m.rows[2][3], -90.1558);
}
