//! The project's phantom TOML holds exactly what PLUS's PhantomDefinition holds.

use lusar_ultrasound::config::phantom_toml::{parse_phantom_toml, phantom_to_toml};
use lusar_ultrasound::read_device_set;

#[test]
fn fcal_phantom_round_trips_through_toml() {
    let Some(p) = lusar_testdata::data_file(
        "plus-fcal-1.2/PlusDeviceSet_fCal_Sim_SpatialCalibration_1.2.xml",
    ) else {
        return;
    };
    let phantom = read_device_set(&p).unwrap().phantom.unwrap();
    let text = phantom_to_toml(&phantom);
    let back = parse_phantom_toml(&text, std::path::Path::new("fcal.toml")).unwrap();
    assert_eq!(back.patterns.len(), 3);
    for (a, b) in phantom.wires().zip(back.wires()) {
        assert_eq!((&a.name, a.front, a.back), (&b.name, b.front, b.back));
    }
    assert_eq!(back.landmarks.len(), phantom.landmarks.len());
}
