//! Helpers shared by the integration tests (data and scratch folders come from `lusar-testdata`).
#![allow(dead_code)]

/// The numbers of the header line `key = ...` (MetaImage), read directly from the file's text.
pub fn header_numbers(bytes: &[u8], key: &str) -> Vec<f64> {
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(4 << 20)]);
    let line = text
        .lines()
        .find(|l| l.split('=').next().map(str::trim) == Some(key))
        .unwrap_or_else(|| panic!("no line {key}"));
    line.split_once('=')
        .unwrap()
        .1
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}

use lusar_geometry::rotation::rotation_from_vector;
use lusar_ultrasound::config::phantom::{NWirePattern, PhantomDefinition, Wire};
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;

pub fn wire(f: [f64; 3], b: [f64; 3]) -> Wire {
    Wire {
        id: None,
        name: String::new(),
        front: Point3::from(f),
        back: Point3::from(b),
    }
}

/// The fCal 1.2 phantom's three Ns (mm), as in PLUS's device set.
pub fn phantom() -> PhantomDefinition {
    let n = |z: f64, d: ([f64; 2], [f64; 2]), x1: f64, x3: f64| NWirePattern {
        wires: [
            wire([x1, 0.0, z], [x1, 40.0, z]),
            wire([d.0[0], d.0[1], z], [d.1[0], d.1[1], z]),
            wire([x3, 0.0, z], [x3, 40.0, z]),
        ],
    };
    PhantomDefinition {
        patterns: vec![
            n(10.0, ([40.0, 0.0], [25.0, 40.0]), 20.0, 45.0),
            n(5.0, ([25.0, 0.0], [45.0, 40.0]), 20.0, 50.0),
            n(0.0, ([45.0, 0.0], [25.0, 40.0]), 20.0, 50.0),
        ],
        ..PhantomDefinition::default()
    }
}

pub fn iso(w: [f64; 3], t: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_rotation_matrix(&rotation_from_vector(&Vector3::from(w))),
    )
}

/// A calibration frame's `phantom_from_image` over the fCal phantom: image x along phantom x, image y down into the
/// phantom (phantom -z), the plane's normal along phantom y, tilted by up to `max_tilt` rad about each axis, its
/// origin at the phantom's top (z = 25 mm) over the wires.
pub fn sweep_pose<R: Rng>(rng: &mut R, max_tilt: f64) -> Isometry3<f64> {
    let base = Rotation3::from_basis_unchecked(&[
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 0.0, -1.0),
        Vector3::new(0.0, 1.0, 0.0),
    ]);
    let tilt = rotation_from_vector(&Vector3::new(
        rng.random_range(-max_tilt..max_tilt),
        rng.random_range(-max_tilt..max_tilt),
        rng.random_range(-max_tilt..max_tilt),
    ));
    Isometry3::from_parts(
        Translation3::new(
            rng.random_range(5.0..10.0),
            rng.random_range(12.0..28.0),
            25.0,
        ),
        UnitQuaternion::from_rotation_matrix(&(tilt * base)),
    )
}

/// Where `wire` crosses the image plane (image mm, z = 0).
pub fn wire_crossing(image_from_phantom: &Isometry3<f64>, wire: &Wire) -> Point3<f64> {
    let f = image_from_phantom * wire.front;
    let d = image_from_phantom * wire.direction();
    f + d * (-f.z / d.z)
}

/// Position (mm, the image origin) and orientation (degrees) difference of two `ImageToProbe` matrices (their
/// columns normalised, the nearest rotation taken).
pub fn image_to_probe_difference(
    a: &nalgebra::Matrix4<f64>,
    b: &nalgebra::Matrix4<f64>,
) -> (f64, f64) {
    use lusar_geometry::rotation::{angle_between, nearest_rotation};
    use nalgebra::Matrix3;
    let rot = |m: &nalgebra::Matrix4<f64>| {
        let c: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        nearest_rotation(&Matrix3::from_columns(&[
            c.column(0).normalize(),
            c.column(1).normalize(),
            c.column(2).normalize(),
        ]))
    };
    let t = |m: &nalgebra::Matrix4<f64>| Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
    (
        (t(a) - t(b)).norm(),
        angle_between(&rot(a), &rot(b)).to_degrees(),
    )
}

/// The pipeline's calibration of `cal` validated on `val`, with the segmentation tuned or as the device set has it.
pub fn calibrate_tuned(
    set: &lusar_ultrasound::DeviceSet,
    config: &std::path::Path,
    cal: &lusar_ultrasound::Sequence,
    val: &lusar_ultrasound::Sequence,
    tune: bool,
) -> lusar_ultrasound::pipeline::CalibrationReport {
    let options = lusar_ultrasound::pipeline::PipelineOptions {
        tune_segmentation: tune,
        ..lusar_ultrasound::pipeline::PipelineOptions::default()
    };
    lusar_ultrasound::pipeline::calibrate(set, config, cal, Some(val), &options).unwrap()
}

/// PLUS's fCal 1.2 recording read: the device-set path, the device set, the calibration and validation sequences;
/// `None` (with SKIP printed) without the data.
pub fn fcal() -> Option<(
    std::path::PathBuf,
    lusar_ultrasound::DeviceSet,
    lusar_ultrasound::Sequence,
    lusar_ultrasound::Sequence,
)> {
    let [config, cal, val] = lusar_testdata::data_files([
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
        "plus-fcal-1.2/fCal_Test_Calibration_3NWires.igs.mha",
        "plus-fcal-1.2/fCal_Test_Validation_3NWires.igs.mha",
    ])?;
    let set = lusar_ultrasound::read_device_set(&config).unwrap();
    let cal = lusar_ultrasound::read_sequence(&cal).unwrap();
    let val = lusar_ultrasound::read_sequence(&val).unwrap();
    Some((config, set, cal, val))
}
