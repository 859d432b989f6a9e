//! The probe's marker model: flat faces carrying strip checkerboards, posed in the probe frame.
//!
//! ## Model
//! A [`MarkerFace`] is a checkerboard of `squares_long x squares_short` squares of side `square_mm`. Its vertex
//! grid has `(squares_long + 1) x (squares_short + 1)` points; vertex `(c, r)` has the local id
//! `r * (squares_long + 1) + c` ([`MarkerFace::local_id_of`], [`MarkerFace::vertex`]: the ids `lusar_vision::strip`
//! gives a 2-row strip's points, which `lusar-tracking`'s `tests/strip_ids.rs` checks) and the face position
//! `(c · square_mm, r · square_mm, 0)`. In the probe frame it is `probe_from_face · (c s, r s, 0)`. The face's
//! outward normal (towards a camera that sees its front) is `−z` of the face frame, `probe_from_face · (0, 0, −1)`.
//! Vertices with `0 < c < squares_long` and `0 < r < squares_short` are inner saddle points; the others lie on the
//! board's border, where it meets the tape.
//!
//! A [`ProbeMarker`] is a set of faces whose id ranges `[id_offset, id_offset + n)` do not overlap, so every point of
//! the marker has one id.
//!
//! ## The paper's probe ([`ProbeMarker::paper`])
//! The pick-up transducer carries a 6x2 and a 7x2 board of 3.175 mm (1/8 inch) squares on two flat 9 x 27 mm faces.
//! The paper does not give the faces' poses; the preset puts them on the two upper sides of the body, one each side
//! of the array's plane, each inclined [`PAPER_FACE_TILT_DEG`] from the top plane so that a camera above the probe
//! sees both, with each board centred on its face. Override it with a TOML file ([`crate::marker_toml`]) for a real
//! probe.

use nalgebra::{
    Isometry3, Matrix3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};
use serde::{Deserialize, Serialize};

use crate::error::{ModelsError, Result};

/// Two points of different faces closer than this (mm) mean the faces overlap: an inconsistent model.
pub(crate) const MIN_POINT_SEPARATION_MM: f64 = 0.5;
/// Largest square accepted (mm): a probe marker's squares are a few millimetres; 100 mm is a typo.
pub(crate) const MAX_SQUARE_MM: f64 = 100.0;
/// Most squares along a face's side: a strip or small board, not a wall.
pub(crate) const MAX_SQUARES: u32 = 64;
/// The paper's square size (mm): 1/8 inch.
pub const PAPER_SQUARE_MM: f64 = 3.175;
/// Width and length (mm) of each of the paper probe's flat faces.
pub const PAPER_FACE_SIZE_MM: [f64; 2] = [27.0, 9.0];
/// Inclination (degrees) of each preset face from the probe's top plane (the preset's choice; see the module doc).
pub const PAPER_FACE_TILT_DEG: f64 = 40.0;
/// Height (mm) of the preset body's flat top above the array's surface (the faces' upper edges lie on it).
pub const PAPER_BODY_HEIGHT_MM: f64 = 14.0;
/// Half width (mm) of the preset body's flat top, between the two faces' upper edges.
pub const PAPER_TOP_HALF_WIDTH_MM: f64 = 2.0;
/// Id offset of the paper's second face (7x2): ids 100.. are easy to tell from the first face's 0..20.
pub const PAPER_SECOND_FACE_ID_OFFSET: u32 = 100;

/// The colour of a face's first square (square (0, 0), at vertex 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FaceColour {
    /// Dark (black) first square, the default (as `lusar_vision::board`).
    Dark,
    /// Light (white) first square.
    Light,
}

/// One flat face of the probe carrying a checkerboard.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkerFace {
    /// The face's name (unique on the marker), e.g. `"6x2"`.
    pub name: String,
    /// Squares along the long side (6 or 7 on the paper's probe).
    pub squares_long: u32,
    /// Squares across (2 for the strips `lusar_vision::strip` detects).
    pub squares_short: u32,
    /// Side of one square (mm).
    pub square_mm: f64,
    /// The colour of square (0, 0).
    pub first_square: FaceColour,
    /// Added to the local vertex ids to give the marker's point ids.
    pub id_offset: u32,
    /// Maps face coordinates to probe coordinates (see the module doc for the face frame).
    pub probe_from_face: Isometry3<f64>,
}

/// One point of a marker, in the probe frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarkerPoint {
    /// The marker's id of the point (`face.id_offset + local_id`).
    pub id: u32,
    /// Index of its face in [`ProbeMarker::faces`].
    pub face: usize,
    /// The vertex id on its face.
    pub local_id: u32,
    /// Position in the probe frame (mm).
    pub position: Point3<f64>,
    /// The face's outward unit normal in the probe frame.
    pub normal: Vector3<f64>,
    /// True for an inner saddle point, false for a border vertex.
    pub inner: bool,
}

impl MarkerFace {
    /// Vertices along the long side (`squares_long + 1`).
    pub fn vertex_cols(&self) -> u32 {
        self.squares_long + 1
    }

    /// Vertices across (`squares_short + 1`).
    pub fn vertex_rows(&self) -> u32 {
        self.squares_short + 1
    }

    /// Number of vertices on the face.
    pub fn num_points(&self) -> u32 {
        self.vertex_cols() * self.vertex_rows()
    }

    /// The board's size (mm): long side, short side.
    pub fn size_mm(&self) -> [f64; 2] {
        [
            f64::from(self.squares_long) * self.square_mm,
            f64::from(self.squares_short) * self.square_mm,
        ]
    }

    /// The local id of vertex `(c, r)` (column along the long side, row across): `r * (squares_long + 1) + c`,
    /// `None` outside the grid.
    pub fn local_id_of(&self, c: u32, r: u32) -> Option<u32> {
        (c < self.vertex_cols() && r < self.vertex_rows()).then(|| r * self.vertex_cols() + c)
    }

    /// The vertex `(c, r)` of a local id (the inverse of [`MarkerFace::local_id_of`]), `None` past the last vertex.
    pub fn vertex(&self, local_id: u32) -> Option<(u32, u32)> {
        (local_id < self.num_points())
            .then(|| (local_id % self.vertex_cols(), local_id / self.vertex_cols()))
    }

    /// The face position of a local vertex id, or `None` past the last vertex.
    pub fn face_point(&self, local_id: u32) -> Option<Point2<f64>> {
        self.vertex(local_id)
            .map(|(c, r)| Point2::new(f64::from(c) * self.square_mm, f64::from(r) * self.square_mm))
    }

    /// The probe-frame position of a local vertex id.
    pub fn probe_point(&self, local_id: u32) -> Option<Point3<f64>> {
        self.face_point(local_id)
            .map(|p| self.probe_from_face * Point3::new(p.x, p.y, 0.0))
    }

    /// Whether a local vertex is an inner saddle point (not on the border).
    pub fn is_inner(&self, local_id: u32) -> bool {
        self.vertex(local_id)
            .is_some_and(|(c, r)| c > 0 && c < self.squares_long && r > 0 && r < self.squares_short)
    }

    /// The face's outward unit normal in the probe frame.
    pub fn outward_normal(&self) -> Vector3<f64> {
        self.probe_from_face.rotation * -Vector3::z()
    }

    /// The local id of a marker id, if it belongs to this face.
    pub fn local_id(&self, id: u32) -> Option<u32> {
        id.checked_sub(self.id_offset)
            .filter(|local| *local < self.num_points())
    }

    /// Checks the face on its own (sizes, square, id range).
    pub fn validate(&self, model: &str) -> Result<()> {
        let bad = |message: String| {
            Err(ModelsError::InvalidModel {
                model: model.to_string(),
                message: format!("face `{}`: {message}", self.name),
            })
        };
        if self.name.is_empty() {
            return bad("a face needs a name".into());
        }
        if self.squares_short < 2 || self.squares_long < self.squares_short {
            return bad(format!(
                "{}x{} squares: need at least 2 across and no more across than along",
                self.squares_long, self.squares_short
            ));
        }
        if self.squares_long > MAX_SQUARES {
            return bad(format!(
                "{} squares along is more than MAX_SQUARES ({MAX_SQUARES})",
                self.squares_long
            ));
        }
        if !(self.square_mm > 0.0 && self.square_mm <= MAX_SQUARE_MM) {
            return bad(format!(
                "square {} mm is not in (0, {MAX_SQUARE_MM}]",
                self.square_mm
            ));
        }
        let t = self.probe_from_face.translation.vector;
        let q = self.probe_from_face.rotation.coords;
        if !(t.iter().all(|x| x.is_finite()) && q.iter().all(|x| x.is_finite())) {
            return bad("probe_from_face is not finite".into());
        }
        if self.id_offset.checked_add(self.num_points()).is_none() {
            return bad(format!("id_offset {} overflows the ids", self.id_offset));
        }
        Ok(())
    }
}

/// The probe's marker: its checkerboard faces.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeMarker {
    /// The marker's name (for messages and files).
    pub name: String,
    /// The faces, in order.
    pub faces: Vec<MarkerFace>,
}

impl ProbeMarker {
    /// Checks the whole model: every face, unique names, disjoint id ranges, no overlapping faces.
    pub fn validate(&self) -> Result<()> {
        let bad = |message: String| {
            Err(ModelsError::InvalidModel {
                model: self.name.clone(),
                message,
            })
        };
        if self.faces.is_empty() {
            return bad("a marker needs at least one face".into());
        }
        for (i, f) in self.faces.iter().enumerate() {
            f.validate(&self.name)?;
            for g in &self.faces[..i] {
                if g.name == f.name {
                    return bad(format!("two faces are named `{}`", f.name));
                }
                let (a0, a1) = (f.id_offset, f.id_offset + f.num_points());
                let (b0, b1) = (g.id_offset, g.id_offset + g.num_points());
                if a0 < b1 && b0 < a1 {
                    return bad(format!(
                        "faces `{}` (ids {a0}..{a1}) and `{}` (ids {b0}..{b1}) share ids",
                        f.name, g.name
                    ));
                }
            }
        }
        let points = self.points();
        for (i, p) in points.iter().enumerate() {
            for q in &points[..i] {
                if p.face != q.face && (p.position - q.position).norm() < MIN_POINT_SEPARATION_MM {
                    return bad(format!(
                        "points {} and {} of faces `{}` and `{}` are {:.3} mm apart: the faces overlap",
                        q.id,
                        p.id,
                        self.faces[q.face].name,
                        self.faces[p.face].name,
                        (p.position - q.position).norm()
                    ));
                }
            }
        }
        Ok(())
    }

    /// Every point of the marker, face by face, in id order within a face.
    pub fn points(&self) -> Vec<MarkerPoint> {
        let mut out = Vec::new();
        for (face, f) in self.faces.iter().enumerate() {
            let normal = f.outward_normal();
            for local_id in 0..f.num_points() {
                if let Some(position) = f.probe_point(local_id) {
                    out.push(MarkerPoint {
                        id: f.id_offset + local_id,
                        face,
                        local_id,
                        position,
                        normal,
                        inner: f.is_inner(local_id),
                    });
                }
            }
        }
        out
    }

    /// The point with a marker id, if any.
    pub fn point(&self, id: u32) -> Option<MarkerPoint> {
        self.faces.iter().enumerate().find_map(|(face, f)| {
            let local_id = f.local_id(id)?;
            Some(MarkerPoint {
                id,
                face,
                local_id,
                position: f.probe_point(local_id)?,
                normal: f.outward_normal(),
                inner: f.is_inner(local_id),
            })
        })
    }

    /// The face with a name, if any.
    pub fn face(&self, name: &str) -> Option<&MarkerFace> {
        self.faces.iter().find(|f| f.name == name)
    }

    /// The paper's pick-up transducer: a 6x2 and a 7x2 board of 3.175 mm squares (see the module doc for the
    /// preset's face poses).
    pub fn paper() -> Self {
        let tilt = PAPER_FACE_TILT_DEG.to_radians();
        let (s, c) = tilt.sin_cos();
        let face = |name: &str, squares_long: u32, side: f64, id_offset: u32| {
            // Outward normal n = (0, side·sin, −cos): up (−z) and out to this side; the face z axis is −n.
            let z = Vector3::new(0.0, -side * s, c);
            let x = Vector3::new(side, 0.0, 0.0);
            let y = z.cross(&x);
            let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                Matrix3::from_columns(&[x, y, z]),
            ));
            // The face's upper edge runs along x on the top plane; its centre is half a face down the slope (y).
            let upper_edge =
                Vector3::new(0.0, side * PAPER_TOP_HALF_WIDTH_MM, -PAPER_BODY_HEIGHT_MM);
            let face_centre = upper_edge + y * (PAPER_FACE_SIZE_MM[1] / 2.0);
            let board = [
                f64::from(squares_long) * PAPER_SQUARE_MM,
                2.0 * PAPER_SQUARE_MM,
            ];
            let origin = face_centre - x * (board[0] / 2.0) - y * (board[1] / 2.0);
            MarkerFace {
                name: name.to_string(),
                squares_long,
                squares_short: 2,
                square_mm: PAPER_SQUARE_MM,
                first_square: FaceColour::Dark,
                id_offset,
                probe_from_face: Isometry3::from_parts(Translation3::from(origin), rotation),
            }
        };
        Self {
            name: "pick-up LUS transducer (paper preset)".into(),
            faces: vec![
                face("6x2", 6, 1.0, 0),
                face("7x2", 7, -1.0, PAPER_SECOND_FACE_ID_OFFSET),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_preset_is_valid_and_right_handed() {
        let m = ProbeMarker::paper();
        m.validate().unwrap();
        assert_eq!(m.points().len(), 21 + 24);
        for f in &m.faces {
            let r = f.probe_from_face.rotation.to_rotation_matrix();
            assert_relative_eq!(r.matrix().determinant(), 1.0, epsilon = 1e-12);
            // Both faces look up (−z of the probe) and outwards, 40° from the top plane.
            let n = f.outward_normal();
            assert_relative_eq!(
                n.dot(&-Vector3::z()),
                PAPER_FACE_TILT_DEG.to_radians().cos(),
                epsilon = 1e-12
            );
            // Every vertex lies within the face's 27 x 9 mm rectangle, above the array.
            let size = f.size_mm();
            assert!(size[0] <= PAPER_FACE_SIZE_MM[0] && size[1] <= PAPER_FACE_SIZE_MM[1]);
            for id in 0..f.num_points() {
                let p = f.probe_point(id).unwrap();
                assert!(p.z < 0.0 && p.z > -PAPER_BODY_HEIGHT_MM);
            }
        }
        // The two faces are on opposite sides of the array's plane (y = 0).
        assert!(m.faces[0].probe_point(0).unwrap().y > 0.0);
        assert!(m.faces[1].probe_point(0).unwrap().y < 0.0);
    }

    #[test]
    fn ids_map_back_to_points() {
        let m = ProbeMarker::paper();
        for p in m.points() {
            assert_eq!(m.point(p.id), Some(p));
        }
        assert!(m.point(21).is_none());
        assert!(m.point(124).is_none());
        let f = &m.faces[0];
        assert!(f.is_inner(8) && !f.is_inner(7) && !f.is_inner(0) && !f.is_inner(20));
        assert_eq!(
            f.face_point(8),
            Some(Point2::new(PAPER_SQUARE_MM, PAPER_SQUARE_MM))
        );
    }

    #[test]
    fn vertex_ids_are_row_major_and_invertible() {
        for f in &ProbeMarker::paper().faces {
            let cols = f.squares_long + 1;
            let mut expected = 0;
            for r in 0..f.vertex_rows() {
                for c in 0..cols {
                    assert_eq!(f.local_id_of(c, r), Some(expected));
                    assert_eq!(f.vertex(expected), Some((c, r)));
                    expected += 1;
                }
            }
            assert_eq!(expected, f.num_points());
            assert_eq!(f.vertex(expected), None);
            assert_eq!(f.local_id_of(cols, 0), None);
            assert_eq!(f.local_id_of(0, f.vertex_rows()), None);
            // The 7x2 face: vertex (3, 2) is 2 * 8 + 3.
            if f.squares_long == 7 {
                assert_eq!(f.local_id_of(3, 2), Some(19));
            }
        }
    }

    #[test]
    fn inconsistent_models_are_refused() {
        let mut m = ProbeMarker::paper();
        m.faces[1].id_offset = 10;
        let e = m.validate().unwrap_err().to_string();
        assert!(e.contains("share ids"), "{e}");

        let mut m = ProbeMarker::paper();
        m.faces[1].probe_from_face = m.faces[0].probe_from_face;
        let e = m.validate().unwrap_err().to_string();
        assert!(e.contains("overlap"), "{e}");

        let mut m = ProbeMarker::paper();
        m.faces[0].square_mm = -1.0;
        assert!(m.validate().is_err());
        m.faces[0].square_mm = f64::NAN;
        assert!(m.validate().is_err());

        let mut m = ProbeMarker::paper();
        m.faces[1].name = "6x2".into();
        assert!(m.validate().unwrap_err().to_string().contains("named"));

        let mut m = ProbeMarker::paper();
        m.faces[0].squares_short = 1;
        assert!(m.validate().is_err());
        m.faces.clear();
        assert!(m.validate().is_err());
    }
}
