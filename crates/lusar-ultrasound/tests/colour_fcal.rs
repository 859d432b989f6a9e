//! RGB and RGBA copies of PLUS's real fCal 1.2 recording (as a frame grabber delivers a grey picture) are read as
//! brightness (BT.601 luma) and calibrate as the original.

use std::path::{Path, PathBuf};

use lusar_ultrasound::pipeline::{PipelineOptions, calibrate};
use lusar_ultrasound::{
    FrameFields, PixelType, ReadOptions, Sequence, SequenceFormat, UltrasoundError, WriteOptions,
    read_device_set, read_sequence, read_sequence_bytes, write_sequence,
};

/// The header of `seq` written as an uncompressed MetaImage, declaring `channels` channels per pixel.
fn colour_header(seq: &Sequence, channels: usize, dir: &Path, name: &str) -> Vec<u8> {
    let grey_path = dir.join(format!("grey-{name}"));
    let options = WriteOptions {
        compress: false,
        overwrite: false,
    };
    write_sequence(&grey_path, seq, &options).unwrap();
    let bytes = std::fs::read(&grey_path).unwrap();
    let marker = b"ElementDataFile = LOCAL\n";
    let end = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .unwrap()
        + marker.len();
    let head = String::from_utf8(bytes[..end].to_vec()).unwrap().replace(
        "ElementType = MET_UCHAR\n",
        &format!("ElementType = MET_UCHAR\nElementNumberOfChannels = {channels}\n"),
    );
    assert!(head.contains("ElementNumberOfChannels"));
    head.into_bytes()
}

/// Writes `seq` as an uncompressed MetaImage whose pixels have `channels` bytes: R = G = B = the grey value, and
/// (RGBA) alpha = 255 - grey, which the reader must ignore.
fn colour_copy(seq: &Sequence, channels: usize, dir: &Path, name: &str) -> PathBuf {
    let mut out = colour_header(seq, channels, dir, name);
    for &g in seq.pixels() {
        out.extend_from_slice(&[g, g, g, 255 - g][..channels]);
    }
    let path = dir.join(name);
    std::fs::write(&path, out).unwrap();
    path
}

#[test]
fn rgb_and_rgba_copies_calibrate_as_the_original() {
    let Some([config, cal_path, val_path]) = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
    ]) else {
        return;
    };
    let dir = lusar_testdata::scratch("colour-fcal");
    let set = read_device_set(&config).unwrap();
    let cal = read_sequence(&cal_path).unwrap();
    let val = read_sequence(&val_path).unwrap();
    let options = PipelineOptions::default();
    let original = calibrate(&set, &config, &cal, Some(&val), &options).unwrap();
    let a = original.refined.calibration.image_to_probe();
    for channels in [3, 4] {
        let c = read_sequence(colour_copy(
            &cal,
            channels,
            &dir,
            &format!("cal{channels}.mha"),
        ))
        .unwrap();
        let v = read_sequence(colour_copy(
            &val,
            channels,
            &dir,
            &format!("val{channels}.mha"),
        ))
        .unwrap();
        assert_eq!(c.header().source_channels, channels);
        assert_eq!(c.pixels(), cal.pixels(), "{channels} channels");
        let r = calibrate(&set, &config, &c, Some(&v), &options).unwrap();
        assert_eq!(r.calibration.used_frames, 188);
        let b = r.refined.calibration.image_to_probe();
        let worst = (a - b).abs().max();
        println!("{channels} channels: ImageToProbe differs by {worst:.2e}");
        assert!(worst < 1e-9, "{worst}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn colour_pixels_take_bt601_weights_and_other_channel_counts_are_refused() {
    let dir = lusar_testdata::scratch("colour-small");
    let mut seq = Sequence::new(3, 1, PixelType::U8);
    seq.push_frame(&[0, 0, 0], FrameFields::default()).unwrap();
    let read = |bytes: &[u8]| {
        read_sequence_bytes(bytes, SequenceFormat::MetaImage, &ReadOptions::default())
    };
    // pure red, green, blue: 0.299 * 255 = 76.2, 0.587 * 255 = 149.7, 0.114 * 255 = 29.1
    let mut rgb = colour_header(&seq, 3, &dir, "rgb.mha");
    rgb.extend_from_slice(&[255, 0, 0, 0, 255, 0, 0, 0, 255]);
    let s = read(&rgb).unwrap();
    assert_eq!(s.pixels(), &[76, 150, 29]);
    assert_eq!(s.header().source_channels, 3);
    let mut two = colour_header(&seq, 2, &dir, "two.mha");
    two.extend_from_slice(&[0; 6]);
    let e = read(&two).unwrap_err();
    assert!(matches!(e, UltrasoundError::Unsupported { .. }), "{e}");
    assert!(e.to_string().contains("ElementNumberOfChannels = 2"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
