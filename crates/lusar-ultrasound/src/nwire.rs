//! N-wire geometry: where the image plane cut the diagonal wire, in phantom coordinates.
//!
//! # Mathematics
//! An N-wire pattern has two parallel wires `w1`, `w3` and a diagonal `w2` in their plane. The image plane cuts the
//! three wires at points whose echoes `p1`, `p2`, `p3` lie on one line in the image. Let `A` and `B` be the points
//! where the (infinite) line of `w2` meets the lines of `w1` and `w3`. The triangles `A, cut(w1), cut(w2)` and
//! `B, cut(w3), cut(w2)` are similar, so the cut point on the diagonal divides `A → B` in the ratio in which `p2`
//! divides `p1 → p3`:
//!
//! ```text
//! α = |p2 - p1| / |p3 - p1|,     m = A + α (B - A)
//! ```
//!
//! (Comeau et al., Med. Phys. 27(4), 2000; Chen et al., Med. Phys. 36(8), 2009; PLUS computes the same.) Ratios of
//! distances along a line are invariant under affine maps, so `α` may be computed in pixels even when the pixel
//! spacing differs between x and y. `A` and `B` depend only on the phantom and are computed once
//! ([`NWireGeometry`]); where the lines do not meet exactly (wires in a phantom file given to 0.1 mm), the midpoint
//! of the shortest segment between them is used.
//!
//! # Conventions
//! Phantom coordinates in mm. Pattern and wire order as in the phantom definition: `wires[0]`, `wires[2]` parallel,
//! `wires[1]` the diagonal. Image points in pixels ((0, 0) = centre of the first pixel).

use nalgebra::{Point2, Point3, Vector3};

use crate::config::phantom::{NWirePattern, PhantomDefinition};
use crate::error::{Result, UltrasoundError};

/// Lines whose direction cross product (of unit vectors) is below this are parallel: no intersection. The phantom
/// rules ([`crate::config::phantom::check_n_wire`]) already demand a clearly slanted diagonal.
const PARALLEL_LINES_SINE: f64 = 1e-9;

/// Echoes of wires 1 and 3 closer than this (pixels) give no usable ratio: the plane would pass through the
/// crossing of the N, where the position along the diagonal is not determined.
pub(crate) const MIN_OUTER_ECHO_DISTANCE_PX: f64 = 1.0;

/// The fixed points of one N pattern.
#[derive(Debug, Clone, PartialEq)]
pub struct NWireFrame {
    /// Where the diagonal's line meets wire 1's line (phantom mm).
    pub a: Point3<f64>,
    /// Where the diagonal's line meets wire 3's line (phantom mm).
    pub b: Point3<f64>,
}

/// The phantom's N patterns reduced to what the middle-wire computation needs.
#[derive(Debug, Clone, PartialEq)]
pub struct NWireGeometry {
    /// One entry per pattern, in the phantom definition's order.
    pub patterns: Vec<NWireFrame>,
}

/// The closest points of two lines `p + s u` and `q + t v`, or `None` if they are parallel.
fn closest_points(
    p: &Point3<f64>,
    u: &Vector3<f64>,
    q: &Point3<f64>,
    v: &Vector3<f64>,
) -> Option<(Point3<f64>, Point3<f64>)> {
    let (uu, vv, uv) = (u.dot(u), v.dot(v), u.dot(v));
    let denom = uu * vv - uv * uv;
    if denom <= (PARALLEL_LINES_SINE * PARALLEL_LINES_SINE) * uu * vv {
        return None;
    }
    let w = p - q;
    let s = (uv * v.dot(&w) - vv * u.dot(&w)) / denom;
    let t = (uu * v.dot(&w) - uv * u.dot(&w)) / denom;
    Some((p + u * s, q + v * t))
}

impl NWireFrame {
    /// The fixed points of a pattern.
    pub fn new(pattern: &NWirePattern, index: usize) -> Result<Self> {
        let [w1, w2, w3] = &pattern.wires;
        let meet = |w: &crate::config::phantom::Wire| -> Result<Point3<f64>> {
            let (on_diag, on_w) =
                closest_points(&w2.front, &w2.direction(), &w.front, &w.direction()).ok_or_else(
                    || {
                        UltrasoundError::Calibration(format!(
                            "pattern {index}: the diagonal is parallel to wire {}",
                            w.name
                        ))
                    },
                )?;
            Ok(Point3::from((on_diag.coords + on_w.coords) * 0.5))
        };
        Ok(Self {
            a: meet(w1)?,
            b: meet(w3)?,
        })
    }

    /// The point where the image plane cut the diagonal, from the three echoes in wire order.
    pub fn middle_wire_point(
        &self,
        p1: &Point2<f64>,
        p2: &Point2<f64>,
        p3: &Point2<f64>,
    ) -> Result<Point3<f64>> {
        if ![p1, p2, p3]
            .iter()
            .all(|p| p.x.is_finite() && p.y.is_finite())
        {
            return Err(UltrasoundError::Calibration(
                "non-finite wire echo position".into(),
            ));
        }
        let outer = (p3 - p1).norm();
        if outer < MIN_OUTER_ECHO_DISTANCE_PX {
            return Err(UltrasoundError::Calibration(format!(
                "echoes of the outer wires are {outer:.3} px apart: the position along the diagonal is not determined"
            )));
        }
        let alpha = (p2 - p1).norm() / outer;
        Ok(self.a + (self.b - self.a) * alpha)
    }
}

impl NWireGeometry {
    /// Precomputes every pattern of a phantom (which must have at least one).
    pub fn new(phantom: &PhantomDefinition) -> Result<Self> {
        if phantom.patterns.is_empty() {
            return Err(UltrasoundError::Calibration(
                "the phantom has no N-wire pattern".into(),
            ));
        }
        let patterns = phantom
            .patterns
            .iter()
            .enumerate()
            .map(|(i, p)| NWireFrame::new(p, i))
            .collect::<Result<_>>()?;
        Ok(Self { patterns })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::phantom::Wire;

    fn wire(name: &str, f: [f64; 3], b: [f64; 3]) -> Wire {
        Wire {
            id: None,
            name: name.into(),
            front: Point3::from(f),
            back: Point3::from(b),
        }
    }

    #[test]
    fn a_plane_through_the_n_gives_the_cut_point() {
        // fCal 1.2 pattern 1: wires at x = 20 and 45, diagonal from (40, 0) to (25, 40), all at z = 10
        let n = NWirePattern {
            wires: [
                wire("1", [20.0, 0.0, 10.0], [20.0, 40.0, 10.0]),
                wire("2", [40.0, 0.0, 10.0], [25.0, 40.0, 10.0]),
                wire("3", [45.0, 0.0, 10.0], [45.0, 40.0, 10.0]),
            ],
        };
        let f = NWireFrame::new(&n, 0).unwrap();
        // the diagonal's line x = 40 - 15 s, y = 40 s meets x = 20 at s = 4/3 and x = 45 at s = -1/3
        assert!((f.a - Point3::new(20.0, 160.0 / 3.0, 10.0)).norm() < 1e-12);
        assert!((f.b - Point3::new(45.0, -40.0 / 3.0, 10.0)).norm() < 1e-12);
        // a plane y = 20 (a slanted line in the image does not matter: only the ratio does)
        let cut1 = Point3::new(20.0, 20.0, 10.0);
        let cut2 = Point3::new(32.5, 20.0, 10.0);
        let cut3 = Point3::new(45.0, 20.0, 10.0);
        let to_px = |p: Point3<f64>| Point2::new(100.0 + 9.0 * p.x, 50.0 + 2.0 * p.x); // any affine image of the line
        let m = f
            .middle_wire_point(&to_px(cut1), &to_px(cut2), &to_px(cut3))
            .unwrap();
        assert!((m - cut2).norm() < 1e-12, "{m}");
        assert!(
            f.middle_wire_point(&to_px(cut1), &to_px(cut2), &to_px(cut1))
                .is_err()
        );
    }
}
