//! N-wire phantom definitions: PLUS's `PhantomDefinition` element, and PLUS's rules for an N-wire pattern.
//!
//! # Format
//! ```xml
//! <PhantomDefinition>
//!   <Description Name="fCAL" Type="Multi-N" Version="1.2" WiringVersion="1.1" Institution="..." />
//!   <Geometry>
//!     <Pattern Type="NWire">
//!       <Wire Name="1:E2_e2" EndPointFront="20.0 0.0 10.0" EndPointBack="20.0 40.0 10.0" />
//!       <Wire ... /> <Wire ... />
//!     </Pattern>
//!     ...
//!     <Landmarks> <Landmark Name="#1" Position="95.0 5.0 15.0" /> ... </Landmarks>
//!   </Geometry>
//! </PhantomDefinition>
//! ```
//! The older layout of PLUS's fCal 1.0 configs, `<NWire>` elements (each with three `<Wire Id=".." Name=".."
//! EndPointFront=".." EndPointBack=".."/>`, `Name` optional) directly under `<Geometry>`, is read the same way.
//! Coordinates are millimetres in the phantom frame. Each pattern is an "N": wires 1 and 3 are parallel, wire 2 is
//! the diagonal, in the same plane, crossing the lines of both. The echo of the diagonal between the echoes of
//! wires 1 and 3 locates the image plane along the wires (the N-wire method).

use nalgebra::{Point3, Vector3};
use roxmltree::Node;

use super::xml::Xml;
use crate::error::{Location, Result, UltrasoundError};

/// Shortest wire accepted (mm): the end points must be distinct for the wire to have a direction; real phantom
/// wires are tens of millimetres long.
pub const MIN_WIRE_LENGTH_MM: f64 = 1.0;

/// Largest `sin(angle)` between wires 1 and 3 for them to count as parallel. Phantom definitions give end points to
/// 0.01 mm; on a 10 mm wire that tilts the direction by at most 0.02 / 10 = 2e-3 rad, so a true parallel pair
/// always passes and a pair 0.2° apart does not.
pub const PARALLEL_SINE_TOLERANCE: f64 = 2e-3;

/// Largest distance (mm) of the diagonal's end points from the plane of wires 1 and 3. Five times the 0.01 mm
/// precision of a definition, and far below the ~0.5-1 mm size of a wire echo.
pub const COPLANAR_TOLERANCE_MM: f64 = 0.05;

/// Smallest `sin(angle)` between the diagonal and wire 1 (about 3°): a nearly parallel diagonal meets the other
/// lines far away and makes the position along the wires ill-conditioned. The fCal and iCAL diagonals are at
/// 14-36°.
pub const MIN_DIAGONAL_SINE: f64 = 0.05;

/// Smallest distance (mm) between the lines of wires 1 and 3: two coincident wires make no N.
pub const MIN_PARALLEL_SEPARATION_MM: f64 = 1.0;

/// Identity and provenance of a phantom (`Description`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PhantomDescription {
    /// `Name` (`fCAL`, `iCAL`).
    pub name: Option<String>,
    /// `Type` (`Multi-N`).
    pub kind: Option<String>,
    /// `Version` of the phantom design.
    pub version: Option<String>,
    /// `WiringVersion`: which wiring of the holes.
    pub wiring_version: Option<String>,
    /// `Institution`.
    pub institution: Option<String>,
}

/// One wire, as a straight line between two end points in phantom coordinates (mm).
#[derive(Debug, Clone, PartialEq)]
pub struct Wire {
    /// `Id`, when given.
    pub id: Option<u32>,
    /// `Name` (fCal names the holes it runs between, e.g. `1:E2_e2`).
    pub name: String,
    /// `EndPointFront` (mm).
    pub front: Point3<f64>,
    /// `EndPointBack` (mm).
    pub back: Point3<f64>,
}

impl Wire {
    /// `back - front`.
    pub fn direction(&self) -> Vector3<f64> {
        self.back - self.front
    }
}

/// An N-wire pattern: `wires[0]` and `wires[2]` parallel, `wires[1]` the diagonal.
#[derive(Debug, Clone, PartialEq)]
pub struct NWirePattern {
    /// The three wires in file order.
    pub wires: [Wire; 3],
}

/// A named point on the phantom (mm), used to register the phantom to its tracked reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Landmark {
    /// `Name`.
    pub name: String,
    /// `Position` (mm).
    pub position: Point3<f64>,
}

/// A phantom: its description, N-wire patterns and landmarks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PhantomDefinition {
    /// `Description`.
    pub description: PhantomDescription,
    /// `Geometry/Pattern` elements, in file order.
    pub patterns: Vec<NWirePattern>,
    /// `Geometry/Landmarks/Landmark` elements, in file order (empty when absent).
    pub landmarks: Vec<Landmark>,
}

impl PhantomDefinition {
    /// All wires, pattern after pattern.
    pub fn wires(&self) -> impl Iterator<Item = &Wire> {
        self.patterns.iter().flat_map(|p| p.wires.iter())
    }

    /// Checks every pattern with [`check_n_wire`]; the error gives the 0-based pattern index and the rule.
    pub fn validate(&self) -> std::result::Result<(), (usize, String)> {
        for (i, p) in self.patterns.iter().enumerate() {
            check_n_wire(&p.wires).map_err(|m| (i, m))?;
        }
        Ok(())
    }
}

/// PLUS's N-wire rules for one pattern: 3 wires, each at least [`MIN_WIRE_LENGTH_MM`] long; wires 1 and 3
/// parallel ([`PARALLEL_SINE_TOLERANCE`]) and apart ([`MIN_PARALLEL_SEPARATION_MM`]); wire 2 in their plane
/// ([`COPLANAR_TOLERANCE_MM`]) and not parallel to them ([`MIN_DIAGONAL_SINE`]), so that its line meets both.
/// The error says which rule failed, with the measured value.
pub fn check_n_wire(wires: &[Wire]) -> std::result::Result<(), String> {
    let [w1, w2, w3] = wires else {
        return Err(format!(
            "an N-wire pattern has 3 wires, this one has {}",
            wires.len()
        ));
    };
    for w in [w1, w2, w3] {
        let len = w.direction().norm();
        if !(len >= MIN_WIRE_LENGTH_MM) {
            return Err(format!(
                "wire {} is {len:.3} mm long (its end points must be at least {MIN_WIRE_LENGTH_MM} mm apart)",
                w.name
            ));
        }
    }
    let (d1, d2, d3) = (
        w1.direction().normalize(),
        w2.direction().normalize(),
        w3.direction().normalize(),
    );
    let sine13 = d1.cross(&d3).norm();
    if sine13 > PARALLEL_SINE_TOLERANCE {
        return Err(format!(
            "wires {} and {} (1 and 3) are not parallel: {:.3}° apart (tolerance sin = {PARALLEL_SINE_TOLERANCE})",
            w1.name,
            w3.name,
            sine13.asin().to_degrees()
        ));
    }
    let offset = w3.front - w1.front;
    let separation = (offset - d1 * offset.dot(&d1)).norm();
    if separation < MIN_PARALLEL_SEPARATION_MM {
        return Err(format!(
            "wires {} and {} (1 and 3) are {separation:.3} mm apart (at least {MIN_PARALLEL_SEPARATION_MM} mm)",
            w1.name, w3.name
        ));
    }
    let normal = d1.cross(&offset).normalize();
    for (end, p) in [("front", w2.front), ("back", w2.back)] {
        let distance = (p - w1.front).dot(&normal).abs();
        if distance > COPLANAR_TOLERANCE_MM {
            return Err(format!(
                "wire {} (2) is not in the plane of wires 1 and 3: its {end} end point is {distance:.3} mm off \
                 (tolerance {COPLANAR_TOLERANCE_MM} mm)",
                w2.name
            ));
        }
    }
    let sine12 = d1.cross(&d2).norm();
    if sine12 < MIN_DIAGONAL_SINE {
        return Err(format!(
            "wire {} (2) is nearly parallel to wires 1 and 3 ({:.2}°; at least sin = {MIN_DIAGONAL_SINE})",
            w2.name,
            sine12.asin().to_degrees()
        ));
    }
    Ok(())
}

/// Reads a `PhantomDefinition` element and checks its N-wire patterns.
pub(crate) fn parse_phantom(xml: &Xml<'_, '_>, node: Node<'_, '_>) -> Result<PhantomDefinition> {
    let mut phantom = PhantomDefinition::default();
    if let Some(d) = Xml::child(node, "Description") {
        let get = |k: &str| d.attribute(k).map(str::to_string);
        phantom.description = PhantomDescription {
            name: get("Name"),
            kind: get("Type"),
            version: get("Version"),
            wiring_version: get("WiringVersion"),
            institution: get("Institution"),
        };
    }
    let geometry = Xml::child(node, "Geometry")
        .ok_or_else(|| xml.error(node, "<PhantomDefinition> has no <Geometry>".to_string()))?;
    // PLUS's current layout wraps each N in `<Pattern Type="NWire">`; the older one (PLUS's fCal 1.0 configs,
    // read by its vtkCalibrationController) puts `<NWire>` elements directly under `<Geometry>`.
    let patterns = geometry
        .children()
        .filter(|c| c.is_element() && matches!(c.tag_name().name(), "Pattern" | "NWire"));
    for (index, pattern) in patterns.enumerate() {
        let older = pattern.tag_name().name() == "NWire";
        let kind = if older {
            "NWire"
        } else {
            xml.required(pattern, "Type")?
        };
        if kind != "NWire" {
            return Err(UltrasoundError::Unsupported {
                at: Location::line(xml.path, xml.line(pattern)),
                what: format!("pattern {index}: Type=\"{kind}\" (only NWire)"),
            });
        }
        let mut wires = Vec::new();
        for w in Xml::children(pattern, "Wire") {
            let point = |k: &str| -> Result<Point3<f64>> {
                xml.numbers::<3>(w, k)?
                    .map(Point3::from)
                    .ok_or_else(|| xml.error(w, format!("<Wire> has no {k}")))
            };
            let id = xml.integer(w, "Id")?;
            let name = match (w.attribute("Name"), older, id) {
                (Some(n), _, _) => n.to_string(),
                // The older layout's Name is optional (PLUS copies it when present); the Id names the wire.
                (None, true, Some(id)) => format!("wire {id}"),
                _ => xml.required(w, "Name")?.to_string(),
            };
            wires.push(Wire {
                id,
                name,
                front: point("EndPointFront")?,
                back: point("EndPointBack")?,
            });
        }
        let invalid = |message: String| UltrasoundError::InvalidPhantom {
            at: Location::line(xml.path, xml.line(pattern)),
            pattern: index,
            message,
        };
        check_n_wire(&wires).map_err(invalid)?;
        let wires: [Wire; 3] = wires
            .try_into()
            .map_err(|_| invalid("an N-wire pattern has 3 wires".to_string()))?;
        phantom.patterns.push(NWirePattern { wires });
    }
    if phantom.patterns.is_empty() {
        return Err(xml.error(
            geometry,
            "<Geometry> has no <Pattern> (nor an older-layout <NWire>)".to_string(),
        ));
    }
    if let Some(landmarks) = Xml::child(geometry, "Landmarks") {
        for l in Xml::children(landmarks, "Landmark") {
            phantom.landmarks.push(Landmark {
                name: xml.required(l, "Name")?.to_string(),
                position: xml
                    .numbers::<3>(l, "Position")?
                    .map(Point3::from)
                    .ok_or_else(|| xml.error(l, "<Landmark> has no Position".to_string()))?,
            });
        }
    }
    Ok(phantom)
}
