//! Ground-truth records, written as one `truth.json` per dataset part (a per-frame list).
//!
//! Every transform is a row-major 4x4 (`a_from_b`, mm); pixels have (0, 0) at the centre of the top-left pixel;
//! intrinsics are `[fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]`. Floats are written in shortest round-trip form.

use lusar_geometry::transform::{from_row_major, to_row_major};
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};

/// A row-major 4x4 transform.
pub type Matrix4Rows = [[f64; 4]; 4];

/// The text of a truth file's `conventions` field.
pub const CONVENTIONS: &str = "lusar: a_from_b maps b coordinates to a; mm; pixels (0,0) = centre of the top-left \
pixel, x right, y down; matrices row-major; intrinsics [fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]; camera = the \
rig's left camera; ultrasound image frame: x along the array, y in depth (mm), pixel (i, j) at (i sx, j sy)";

/// A transform as rows.
pub fn rows(iso: &Isometry3<f64>) -> Matrix4Rows {
    to_row_major(iso)
}

/// Rows back to a transform.
pub fn iso(rows: &Matrix4Rows) -> Result<Isometry3<f64>> {
    from_row_major(rows).map_err(|source| SimError::Transform { source })
}

/// A camera's image size and intrinsics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraTruth {
    /// Width (pixels).
    pub width: u32,
    /// Height (pixels).
    pub height: u32,
    /// `[fx, fy, cx, cy, skew, k1, k2, p1, p2, k3]`.
    pub intrinsics: [f64; 10],
}

/// A projected model point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointTruth {
    /// Board corner id (`r * cols + c`) or marker point id (`face.id_offset + vertex id`).
    pub id: u32,
    /// The marker face's name (marker points only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub face: Option<String>,
    /// Whether it is an inner saddle point (marker points only; border vertices are `false`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inner: Option<bool>,
    /// Its true pixel (through the distorted camera).
    pub xy: [f64; 2],
    /// Inside the image, facing the camera and not hidden.
    pub visible: bool,
}

/// A true wire echo.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EchoTruth {
    /// Pattern index (phantom definition order: the shallowest N first).
    pub pattern: usize,
    /// Wire index in the pattern (0 = wire 1, on the marked side).
    pub wire: usize,
    /// Where the wire crosses the image plane (image frame, mm).
    pub image_mm: [f64; 2],
    /// The same in pixels.
    pub px: [f64; 2],
    /// The crossing in the phantom frame (mm).
    pub phantom_mm: [f64; 3],
    /// Inside the image.
    pub in_image: bool,
}

/// The true pinhead.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PinheadTruth {
    /// Radius (mm).
    pub radius_mm: f64,
    /// Centre in the phantom frame (mm).
    pub phantom_mm: [f64; 3],
    /// Centre in the left camera's frame (mm).
    pub camera_mm: [f64; 3],
    /// Centre in the image frame (mm; z = its elevation off the image plane).
    pub image_mm: [f64; 3],
    /// Centre in pixels.
    pub px: [f64; 2],
    /// The top of the sphere (its point nearest the transducer, where the echo is brightest) in pixels.
    pub top_px: [f64; 2],
}

/// One frame's truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    /// Frame index (also the ultrasound frame's index in the part's sequence).
    pub index: usize,
    /// Left image file (relative to the part's folder).
    pub left_image: String,
    /// Right image file.
    pub right_image: String,
    /// The board's pose (board parts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_from_board: Option<Matrix4Rows>,
    /// The probe's pose (probe parts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_from_probe: Option<Matrix4Rows>,
    /// The probe in the phantom frame (probe parts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phantom_from_probe: Option<Matrix4Rows>,
    /// `camera_from_probe · probe_from_image` (probe parts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_from_image: Option<Matrix4Rows>,
    /// Board corners or marker points in the left image.
    pub left_points: Vec<PointTruth>,
    /// The same in the right image.
    pub right_points: Vec<PointTruth>,
    /// Wire echoes (probe parts).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub echoes: Vec<EchoTruth>,
    /// The pinhead (probe parts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinhead: Option<PinheadTruth>,
}

/// One dataset part's truth (`<rig>/<kind>/truth.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartTruth {
    /// [`CONVENTIONS`].
    pub conventions: String,
    /// The rig's name.
    pub rig: String,
    /// The kind (`board`, `calibration`, `reconstruction`, `focus`).
    pub kind: String,
    /// The dataset's seed.
    pub seed: u64,
    /// Left camera.
    pub left_camera: CameraTruth,
    /// Right camera.
    pub right_camera: CameraTruth,
    /// `right_from_left` (OpenCV's R, T).
    pub right_from_left: Matrix4Rows,
    /// The rig's focus distance (mm).
    pub focus_mm: f64,
    /// Board: inner corners per row and column (`[cols, rows]`) and the square (mm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub board_corners: Option<[u32; 2]>,
    /// Board square (mm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub board_square_mm: Option<f64>,
    /// The phantom in the left camera's frame (fixed over the part).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_from_phantom: Option<Matrix4Rows>,
    /// The ultrasound image plane in the probe frame (mm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probe_from_image: Option<Matrix4Rows>,
    /// Ultrasound pixel spacing (mm/pixel, x and y).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub us_spacing_mm_per_px: Option<[f64; 2]>,
    /// Ultrasound sequence file (relative to the part's folder).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub us_sequence: Option<String>,
    /// The frames.
    pub frames: Vec<FrameTruth>,
}

impl PartTruth {
    /// Reads a `truth.json`.
    pub fn read(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        serde_json::from_str(&text).map_err(|source| SimError::Json {
            path: path.to_path_buf(),
            source,
        })
    }
}
