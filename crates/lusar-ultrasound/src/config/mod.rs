//! PLUS device-set configuration files (`PlusDeviceSet_*.xml`, root element `PlusConfiguration`).
//!
//! Read here: the N-wire phantom ([`phantom`]), the wire-segmentation parameters ([`segmentation`]) and the
//! fixed transforms ([`coordinates`]). Everything else in the file (devices, rendering, fCal's own settings) is
//! ignored. Errors name the file and the line of the offending element.

pub mod coordinates;
pub mod phantom;
pub mod phantom_toml;
pub mod segmentation;
pub mod xml;

use std::path::{Path, PathBuf};

pub use coordinates::{CoordinateDefinitions, CoordinateTransform};
pub use phantom::{
    Landmark, NWirePattern, PhantomDefinition, PhantomDescription, Wire, check_n_wire,
};
pub use segmentation::SegmentationParameters;

use crate::error::{Location, Result, UltrasoundError};
use xml::Xml;

/// What lusar reads from a PLUS device set.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceSet {
    /// The file it was read from (or `<memory>`).
    pub source: PathBuf,
    /// `PlusConfiguration`'s `version` attribute.
    pub version: Option<String>,
    /// `DataCollection/DeviceSet`'s `Name`, when present.
    pub name: Option<String>,
    /// `PhantomDefinition`, checked against the N-wire rules.
    pub phantom: Option<PhantomDefinition>,
    /// `Segmentation` parameters.
    pub segmentation: Option<SegmentationParameters>,
    /// `CoordinateDefinitions` (empty when absent).
    pub coordinates: CoordinateDefinitions,
}

/// Reads a PLUS device-set file.
pub fn read_device_set(path: impl AsRef<Path>) -> Result<DeviceSet> {
    let path = path.as_ref();
    let text = xml::read_text(path)?;
    parse_device_set(&text, path)
}

/// Parses device-set XML text; `source` names it in errors.
pub fn parse_device_set(text: &str, source: &Path) -> Result<DeviceSet> {
    let doc = xml::parse(text, source)?;
    let x = Xml {
        doc: &doc,
        path: source,
    };
    let root = doc.root_element();
    if root.tag_name().name() != "PlusConfiguration" {
        return Err(UltrasoundError::Config {
            at: Location::line(source, x.line(root)),
            source: None,
            message: format!(
                "root element is <{}>, not <PlusConfiguration>",
                root.tag_name().name()
            ),
        });
    }
    let name = Xml::child(root, "DataCollection")
        .and_then(|d| Xml::child(d, "DeviceSet"))
        .and_then(|d| d.attribute("Name"))
        .map(str::to_string);
    let phantom = match Xml::child(root, "PhantomDefinition") {
        Some(p) => Some(phantom::parse_phantom(&x, p)?),
        None => None,
    };
    let segmentation = match Xml::child(root, "Segmentation") {
        Some(s) => Some(segmentation::parse_segmentation(&x, s)?),
        None => None,
    };
    let coordinates = match Xml::child(root, "CoordinateDefinitions") {
        Some(c) => coordinates::parse_coordinates(&x, c)?,
        None => CoordinateDefinitions::default(),
    };
    Ok(DeviceSet {
        source: source.to_path_buf(),
        version: root.attribute("version").map(str::to_string),
        name,
        phantom,
        segmentation,
        coordinates,
    })
}
