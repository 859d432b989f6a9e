//! The checkerboard specification ([`BoardSpec`]) shared by the detector (`lusar-vision`) and the calibration
//! file formats (`lusar-camera`): the inner-corner grid, the square size and the colouring.
//!
//! ## Conventions
//! A board of `cols x rows` inner corners has `(cols + 1) x (rows + 1)` squares. Corner `(c, r)`, `c in 0..cols`,
//! `r in 0..rows`, has the id `r * cols + c` (row-major, rows of `cols` corners, as OpenCV's `patternSize =
//! (cols, rows)`) and the board coordinates `(c * square_size, r * square_size, 0)` (mm, or board units).
//!
//! The square whose corners are `(0, 0), (1, 0), (0, 1), (1, 1)` (the first interior square) has the colour
//! [`BoardSpec::first_square`]; squares alternate from it. With `cols + rows` odd (e.g. OpenCV's 9x6) the colouring
//! is not symmetric under a 180° turn, so colour fixes the order of a seen board uniquely; with `cols + rows` even
//! it does not ([`BoardSpec::colour_symmetric_180`]). How a detector uses this is its own business
//! (`lusar_vision::board`).

use crate::error::{GeometryError, Result};

/// The most inner corners a board may have on one axis (a sanity bound, far beyond any real target).
pub const MAX_CORNERS_PER_AXIS: u32 = 1000;
/// The fewest inner corners on an axis: one corner on an axis is a line of points, not a grid.
pub const MIN_CORNERS_PER_AXIS: u32 = 2;

/// The colour of a square.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SquareColour {
    /// Darker than its neighbours (black on a printed board).
    Dark,
    /// Brighter than its neighbours (white on a printed board).
    Bright,
}

impl SquareColour {
    /// The other colour.
    pub fn flipped(self) -> Self {
        match self {
            SquareColour::Dark => SquareColour::Bright,
            SquareColour::Bright => SquareColour::Dark,
        }
    }
}

/// A checkerboard: its inner-corner grid, its square size and the colour of its first interior square.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardSpec {
    /// Inner corners per row (OpenCV's `patternSize.width`).
    pub cols: u32,
    /// Inner corners per column (OpenCV's `patternSize.height`).
    pub rows: u32,
    /// Square side (mm, or board units); 1 (board units) from [`BoardSpec::new`]. Only the board coordinates
    /// ([`BoardSpec::point`]) depend on it: detection does not.
    pub square_size: f64,
    /// Colour of the square between corners `(0,0)` and `(1,1)`; [`SquareColour::Dark`] from [`BoardSpec::new`]
    /// (OpenCV's order for its 9x6 board, see `lusar_vision::board`).
    pub first_square: SquareColour,
}

impl BoardSpec {
    /// A board of `cols x rows` inner corners, squares of 1 board unit and a dark first square, validated.
    pub fn new(cols: u32, rows: u32) -> Result<Self> {
        let spec = BoardSpec {
            cols,
            rows,
            square_size: 1.0,
            first_square: SquareColour::Dark,
        };
        spec.validate()?;
        Ok(spec)
    }

    /// The same board with squares of `square_size` (mm or board units), validated.
    pub fn with_square_size(self, square_size: f64) -> Result<Self> {
        let spec = BoardSpec {
            square_size,
            ..self
        };
        spec.validate()?;
        Ok(spec)
    }

    /// Checks the board is usable: [`MIN_CORNERS_PER_AXIS`] to [`MAX_CORNERS_PER_AXIS`] corners on each axis, a
    /// positive finite square size.
    pub fn validate(&self) -> Result<()> {
        let bad = |reason| {
            Err(GeometryError::InvalidBoard {
                cols: self.cols,
                rows: self.rows,
                reason,
            })
        };
        if self.cols < MIN_CORNERS_PER_AXIS || self.rows < MIN_CORNERS_PER_AXIS {
            return bad("needs at least 2 inner corners on each axis");
        }
        if self.cols > MAX_CORNERS_PER_AXIS || self.rows > MAX_CORNERS_PER_AXIS {
            return bad("more than 1000 inner corners on an axis (MAX_CORNERS_PER_AXIS)");
        }
        if !(self.square_size.is_finite() && self.square_size > 0.0) {
            return bad("the square size must be positive and finite");
        }
        Ok(())
    }

    /// Number of inner corners.
    pub fn len(&self) -> usize {
        self.cols as usize * self.rows as usize
    }

    /// Whether the board has no corners (never, for a valid board).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The id of corner `(c, r)`.
    pub fn id(&self, c: u32, r: u32) -> u32 {
        r * self.cols + c
    }

    /// The `(c, r)` of an id.
    pub fn col_row(&self, id: u32) -> (u32, u32) {
        let cols = self.cols.max(1);
        (id % cols, id / cols)
    }

    /// Board coordinates `[c * square_size, r * square_size, 0]` of corner `id` (row-major, see the module
    /// documentation).
    pub fn point(&self, id: u32) -> [f64; 3] {
        let (c, r) = self.col_row(id);
        [
            f64::from(c) * self.square_size,
            f64::from(r) * self.square_size,
            0.0,
        ]
    }

    /// Distances between horizontally and vertically neighbouring corners of a complete, row-major list of the
    /// board's corners (`points[id]`): the measured square sizes, e.g. of a triangulated board. `None` when the
    /// list does not hold [`BoardSpec::len`] points.
    pub fn neighbour_distances(&self, points: &[nalgebra::Point3<f64>]) -> Option<Vec<f64>> {
        if points.len() != self.len() {
            return None;
        }
        let (cols, rows) = (self.cols as usize, self.rows as usize);
        let mut d = Vec::with_capacity(2 * points.len());
        for r in 0..rows {
            for c in 0..cols {
                let i = r * cols + c;
                if c + 1 < cols {
                    d.push((points[i + 1] - points[i]).norm());
                }
                if r + 1 < rows {
                    d.push((points[i + cols] - points[i]).norm());
                }
            }
        }
        Some(d)
    }

    /// Colour of the square whose top-left corner (in board coordinates) is inner corner `(c, r)`; `c, r` may be
    /// `-1` or `cols - 1`, `rows - 1` for the outer squares.
    pub fn square_colour(&self, c: i64, r: i64) -> SquareColour {
        if (c + r).rem_euclid(2) == 0 {
            self.first_square
        } else {
            self.first_square.flipped()
        }
    }

    /// Whether a 180° turn maps the colouring onto itself (then colour cannot fix the order).
    pub fn colour_symmetric_180(&self) -> bool {
        (self.cols + self.rows).is_multiple_of(2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbour_distances_are_the_square_sizes() {
        let b = BoardSpec::new(3, 2).unwrap().with_square_size(2.5).unwrap();
        let pts: Vec<nalgebra::Point3<f64>> = (0..6).map(|i| b.point(i).into()).collect();
        let d = b.neighbour_distances(&pts).unwrap();
        assert_eq!(d.len(), 2 * 2 + 3);
        assert!(d.iter().all(|x| (x - 2.5).abs() < 1e-12), "{d:?}");
        assert_eq!(b.neighbour_distances(&pts[..5]), None);
    }

    #[test]
    fn ids_points_and_colours() {
        let b = BoardSpec::new(9, 6)
            .unwrap()
            .with_square_size(25.0)
            .unwrap();
        assert_eq!(b.len(), 54);
        assert_eq!(b.id(3, 2), 21);
        assert_eq!(b.col_row(21), (3, 2));
        assert_eq!(b.point(21), [75.0, 50.0, 0.0]);
        assert_eq!(b.square_colour(0, 0), SquareColour::Dark);
        assert_eq!(b.square_colour(-1, 0), SquareColour::Bright);
        assert!(!b.colour_symmetric_180());
        assert!(BoardSpec::new(8, 6).unwrap().colour_symmetric_180());
    }

    #[test]
    fn impossible_boards_are_errors() {
        for (c, r) in [(1, 5), (5, 1), (0, 0), (2000, 3)] {
            assert!(matches!(
                BoardSpec::new(c, r),
                Err(GeometryError::InvalidBoard { .. })
            ));
        }
        let b = BoardSpec::new(3, 2).unwrap();
        for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(b.with_square_size(s).is_err(), "square {s}");
        }
    }
}
