//! PLUS's `CoordinateDefinitions`: fixed transforms between named frames.
//!
//! # Format
//! `<Transform From="Phantom" To="Reference" Matrix="16 numbers, row-major" Error="0.404711" Date="..." />`.
//! PLUS's `From="A" To="B"` maps A coordinates to B coordinates: lusar's `b_from_a` (`reference_from_phantom`).
//! `Error` is PLUS's residual of the procedure that produced the matrix (mm, e.g. the landmark registration's);
//! `Date` is kept as written.

use nalgebra::Isometry3;
use roxmltree::Node;

use super::xml::Xml;
use crate::error::{Location, Result, UltrasoundError};
use crate::homogeneous::HomogeneousMatrix;
use crate::naming::{lusar_name_from_plus, plus_name_from_lusar};

/// One fixed transform.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateTransform {
    /// `From` frame (PLUS name, e.g. `Phantom`).
    pub from: String,
    /// `To` frame (PLUS name, e.g. `Reference`).
    pub to: String,
    /// `Matrix`, row-major; maps `from` coordinates to `to` coordinates. Not necessarily rigid.
    pub matrix: HomogeneousMatrix,
    /// `Error` (mm), when given.
    pub error: Option<f64>,
    /// `Date`, when given, as written.
    pub date: Option<String>,
    /// Line of the element in its file.
    pub line: usize,
}

impl CoordinateTransform {
    /// PLUS's name, `<From>To<To>` (`PhantomToReference`).
    pub fn plus_name(&self) -> String {
        format!("{}To{}", self.from, self.to)
    }

    /// lusar's name, `<to>_from_<from>` (`reference_from_phantom`), when the frame names are CamelCase.
    pub fn lusar_name(&self) -> Option<String> {
        lusar_name_from_plus(&self.plus_name())
    }
}

/// The `CoordinateDefinitions` of a device set.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CoordinateDefinitions {
    /// The transforms in file order.
    pub transforms: Vec<CoordinateTransform>,
}

impl CoordinateDefinitions {
    /// The transform `From=from To=to`.
    pub fn get(&self, from: &str, to: &str) -> Option<&CoordinateTransform> {
        self.transforms
            .iter()
            .find(|t| t.from == from && t.to == to)
    }

    /// The transform lusar calls `lusar_name` (`"reference_from_phantom"` finds `From="Phantom" To="Reference"`).
    pub fn by_lusar_name(&self, lusar_name: &str) -> Option<&CoordinateTransform> {
        let plus = plus_name_from_lusar(lusar_name)?;
        self.transforms.iter().find(|t| t.plus_name() == plus)
    }

    /// The rigid transform lusar calls `lusar_name`, e.g. `rigid("reference_from_phantom")`; an error when it is
    /// absent or not rigid. `source` names the file in the error.
    pub fn rigid(&self, lusar_name: &str, source: &std::path::Path) -> Result<Isometry3<f64>> {
        let t = self
            .by_lusar_name(lusar_name)
            .ok_or_else(|| UltrasoundError::Config {
                at: Location::file(source),
                source: None,
                message: format!("no CoordinateDefinitions transform {lusar_name}"),
            })?;
        t.matrix.to_isometry().map_err(|e| UltrasoundError::Config {
            at: Location::line(source, t.line),
            message: format!("transform {}: not rigid", t.plus_name()),
            source: Some(Box::new(e)),
        })
    }
}

/// Reads a `CoordinateDefinitions` element. A repeated `From`/`To` pair is an error.
pub(crate) fn parse_coordinates(
    xml: &Xml<'_, '_>,
    node: Node<'_, '_>,
) -> Result<CoordinateDefinitions> {
    let mut defs = CoordinateDefinitions::default();
    for t in Xml::children(node, "Transform") {
        let from = xml.required(t, "From")?.trim().to_string();
        let to = xml.required(t, "To")?.trim().to_string();
        if from.is_empty() || to.is_empty() {
            return Err(xml.error(t, "<Transform> From and To must not be empty".to_string()));
        }
        if let Some(first) = defs.get(&from, &to) {
            return Err(xml.error(
                t,
                format!(
                    "transform {from}To{to} is defined twice (first on line {})",
                    first.line
                ),
            ));
        }
        defs.transforms.push(CoordinateTransform {
            matrix: xml.matrix(t, "Matrix")?,
            error: xml.number(t, "Error")?,
            date: t.attribute("Date").map(str::to_string),
            line: xml.line(t),
            from,
            to,
        });
    }
    Ok(defs)
}
