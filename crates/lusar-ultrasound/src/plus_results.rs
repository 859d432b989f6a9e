//! PLUS's reference results, to compare lusar's segmentation and calibration against.
//!
//! # Formats
//! - **Calibration result** (`ProbeCalibrationResult`, e.g. `FreehandCalibration3NWires.results.xml`):
//!   `CalibrationResults/Transform From="Image" To="Probe" Matrix=...` (pixels → probe-marker mm, so lusar's
//!   `probe_from_image`; its columns carry the pixel spacing), `ErrorReport/ReprojectionError3DStatistics`
//!   (PLUS's trimmed mean and sd, mm), and per frame under `ValidationData` / `CalibrationData`:
//!   `Frame Index=".." SegmentationStatus=".."` with `SegmentedPoints/Point WireName=".." Position="x y 0"`
//!   (pixels) and `ReprojectionError3DList/ReprojectionError3D WireName=".." ErrorMm=".."`.
//! - **Segmentation baseline** (`TestResults`): `TestCase id=".."` with `Input ImageSeqFrameIndex=".."`,
//!   `Output SegmentationSuccess="0|1" SegmentationPoints="x y x y ..."` and
//!   `FiducialPointCandidates/Point Intensity=".." Positon="x y"` (PLUS's spelling; `Position` is read too).

use std::path::Path;

use roxmltree::Node;

use crate::config::xml::{self, Xml};
use crate::error::Result;
use crate::homogeneous::HomogeneousMatrix;

/// A segmented wire echo in a calibration result.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentedPoint {
    /// The wire's `Name` in the phantom definition (`2:I2_f2`).
    pub wire: String,
    /// Position (x, y) in pixels.
    pub position_px: [f64; 2],
}

/// One frame of a calibration result.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultFrame {
    /// `Index` in its sequence.
    pub index: usize,
    /// `SegmentationStatus == "OK"`.
    pub segmentation_ok: bool,
    /// The segmented points, one per wire, in file order.
    pub points: Vec<SegmentedPoint>,
    /// PLUS's 3-D reprojection error at each middle wire: (wire name, mm).
    pub reprojection_errors_3d_mm: Vec<(String, f64)>,
}

/// PLUS's result of a freehand probe calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationResult {
    /// `Image` → `Probe` matrix: pixels to probe-marker mm (not rigid: it carries the pixel spacing).
    pub probe_from_image: HomogeneousMatrix,
    /// PLUS's validation 3-D reprojection error statistics (mean, sd) in mm, when present.
    pub validation_error_mm: Option<(f64, f64)>,
    /// PLUS's calibration 3-D reprojection error statistics (mean, sd) in mm, when present.
    pub calibration_error_mm: Option<(f64, f64)>,
    /// Frames of the validation sequence.
    pub validation_frames: Vec<ResultFrame>,
    /// Frames of the calibration sequence.
    pub calibration_frames: Vec<ResultFrame>,
}

/// Reads a PLUS `ProbeCalibrationResult` XML file.
pub fn read_calibration_result(path: impl AsRef<Path>) -> Result<CalibrationResult> {
    let path = path.as_ref();
    let text = xml::read_text(path)?;
    let doc = xml::parse(&text, path)?;
    let x = Xml { doc: &doc, path };
    let root = doc.root_element();
    let transform = Xml::child(root, "CalibrationResults")
        .and_then(|r| {
            Xml::children(r, "Transform").find(|t| {
                t.attribute("From") == Some("Image") && t.attribute("To") == Some("Probe")
            })
        })
        .ok_or_else(|| {
            x.error(
                root,
                "no CalibrationResults/Transform From=\"Image\" To=\"Probe\"".to_string(),
            )
        })?;
    let probe_from_image = x.matrix(transform, "Matrix")?;
    let stats = Xml::child(root, "ErrorReport")
        .and_then(|e| Xml::child(e, "ReprojectionError3DStatistics"));
    let pair = |mean: &str, sd: &str| -> Result<Option<(f64, f64)>> {
        let Some(s) = stats else { return Ok(None) };
        Ok(x.number(s, mean)?.zip(x.number(s, sd)?))
    };
    let frames = |section: &str| -> Result<Vec<ResultFrame>> {
        let Some(report) = Xml::child(root, "ErrorReport") else {
            return Ok(Vec::new());
        };
        let Some(data) = Xml::child(report, section) else {
            return Ok(Vec::new());
        };
        Xml::children(data, "Frame")
            .map(|f| read_frame(&x, f))
            .collect()
    };
    Ok(CalibrationResult {
        probe_from_image,
        validation_error_mm: pair("ValidationMeanMm", "ValidationStdDevMm")?,
        calibration_error_mm: pair("CalibrationMeanMm", "CalibrationStdDevMm")?,
        validation_frames: frames("ValidationData")?,
        calibration_frames: frames("CalibrationData")?,
    })
}

fn read_frame(x: &Xml<'_, '_>, f: Node<'_, '_>) -> Result<ResultFrame> {
    let index = x
        .integer(f, "Index")?
        .ok_or_else(|| x.error(f, "<Frame> has no Index".to_string()))? as usize;
    let mut points = Vec::new();
    if let Some(sp) = Xml::child(f, "SegmentedPoints") {
        for p in Xml::children(sp, "Point") {
            let [px, py, _] = x
                .numbers::<3>(p, "Position")?
                .ok_or_else(|| x.error(p, "<Point> has no Position".to_string()))?;
            points.push(SegmentedPoint {
                wire: x.required(p, "WireName")?.to_string(),
                position_px: [px, py],
            });
        }
    }
    let mut errors = Vec::new();
    if let Some(list) = Xml::child(f, "ReprojectionError3DList") {
        for e in Xml::children(list, "ReprojectionError3D") {
            let mm = x
                .number(e, "ErrorMm")?
                .ok_or_else(|| x.error(e, "<ReprojectionError3D> has no ErrorMm".to_string()))?;
            errors.push((x.required(e, "WireName")?.to_string(), mm));
        }
    }
    Ok(ResultFrame {
        index,
        segmentation_ok: f.attribute("SegmentationStatus") == Some("OK"),
        points,
        reprojection_errors_3d_mm: errors,
    })
}

/// A dot candidate of PLUS's segmentation.
#[derive(Debug, Clone, PartialEq)]
pub struct FiducialCandidate {
    /// PLUS's intensity score.
    pub intensity: f64,
    /// Position (x, y) in pixels.
    pub position_px: [f64; 2],
}

/// One test case of a PLUS segmentation baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentationCase {
    /// `TestCase id`.
    pub id: String,
    /// `Input ImageSeqFrameIndex`.
    pub frame_index: usize,
    /// `Output SegmentationSuccess == 1`.
    pub success: bool,
    /// `SegmentationPoints`, (x, y) pixels, in PLUS's pattern order (empty when segmentation failed).
    pub points_px: Vec<[f64; 2]>,
    /// `FiducialPointCandidates`.
    pub candidates: Vec<FiducialCandidate>,
}

/// Reads a PLUS segmentation baseline (`TestResults`) XML file.
pub fn read_segmentation_baseline(path: impl AsRef<Path>) -> Result<Vec<SegmentationCase>> {
    let path = path.as_ref();
    let text = xml::read_text(path)?;
    let doc = xml::parse(&text, path)?;
    let x = Xml { doc: &doc, path };
    let mut cases = Vec::new();
    for case in Xml::children(doc.root_element(), "TestCase") {
        let input = Xml::child(case, "Input")
            .ok_or_else(|| x.error(case, "<TestCase> has no <Input>".to_string()))?;
        let output = Xml::child(case, "Output")
            .ok_or_else(|| x.error(case, "<TestCase> has no <Output>".to_string()))?;
        let frame_index = x
            .integer(input, "ImageSeqFrameIndex")?
            .ok_or_else(|| x.error(input, "<Input> has no ImageSeqFrameIndex".to_string()))?
            as usize;
        let success = x.integer(output, "SegmentationSuccess")? == Some(1);
        let points_px = match output.attribute("SegmentationPoints") {
            Some(text) => {
                let v: Vec<f64> = text
                    .split_whitespace()
                    .map(|t| t.parse::<f64>().ok().filter(|v| v.is_finite()))
                    .collect::<Option<_>>()
                    .filter(|v: &Vec<f64>| v.len().is_multiple_of(2))
                    .ok_or_else(|| {
                        x.error(
                            output,
                            "SegmentationPoints is not pairs of numbers".to_string(),
                        )
                    })?;
                v.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
            }
            None => Vec::new(),
        };
        let mut candidates = Vec::new();
        if let Some(list) = Xml::child(case, "FiducialPointCandidates") {
            for p in Xml::children(list, "Point") {
                let pos = match x.numbers::<2>(p, "Positon")? {
                    Some(v) => Some(v),
                    None => x.numbers::<2>(p, "Position")?,
                };
                candidates.push(FiducialCandidate {
                    intensity: x
                        .number(p, "Intensity")?
                        .ok_or_else(|| x.error(p, "<Point> has no Intensity".to_string()))?,
                    position_px: pos
                        .ok_or_else(|| x.error(p, "<Point> has no Position".to_string()))?,
                });
            }
        }
        cases.push(SegmentationCase {
            id: x.required(case, "id")?.to_string(),
            frame_index,
            success,
            points_px,
            candidates,
        });
    }
    Ok(cases)
}
