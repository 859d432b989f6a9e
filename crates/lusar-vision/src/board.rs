//! The board specification ([`BoardSpec`]): a checkerboard's inner-corner grid and its colouring.
//!
//! ## Conventions
//! A board of `cols x rows` inner corners has `(cols + 1) x (rows + 1)` squares. Corner `(c, r)`, `c in 0..cols`,
//! `r in 0..rows`, has the id `r * cols + c` (row-major, rows of `cols` corners, as OpenCV's `patternSize =
//! (cols, rows)`). On the board seen from the front, `c` grows along a row and `r` across rows such that
//! the image vectors `d_c` (towards `c + 1`) and `d_r` (towards `r + 1`) satisfy `d_c.x * d_r.y - d_c.y * d_r.x > 0`
//! (with y down: turning from `d_c` to `d_r` is clockwise on screen, like x to y of the image).
//!
//! The square whose corners are `(0, 0), (1, 0), (0, 1), (1, 1)` (the first interior square) has the colour
//! [`BoardSpec::first_square`]. With `cols + rows` odd (e.g. OpenCV's 9x6) the colouring is not symmetric under a
//! 180° turn, so colour fixes the order uniquely: the default, [`SquareColour::Dark`], reproduces OpenCV 4.10's
//! order on all 26 images of its stereo sample. With `cols + rows` even, colour cannot tell the two turns apart and
//! the detector chooses the one whose corner 0 is nearer the image's top-left pixel (a documented guess that is only
//! used for full views; partial views of such boards are reported only when unambiguous).

use crate::error::{Result, VisionError};

/// The most inner corners a board may have on one axis (a sanity bound, far beyond any real target).
pub const MAX_CORNERS_PER_AXIS: u32 = 1000;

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

/// A checkerboard: its inner-corner grid and the colour of its first interior square.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoardSpec {
    /// Inner corners per row (OpenCV's `patternSize.width`).
    pub cols: u32,
    /// Inner corners per column (OpenCV's `patternSize.height`).
    pub rows: u32,
    /// Colour of the square between corners `(0,0)` and `(1,1)`; default [`SquareColour::Dark`] (OpenCV's order).
    pub first_square: SquareColour,
}

impl BoardSpec {
    /// A board of `cols x rows` inner corners with a dark first square, validated.
    pub fn new(cols: u32, rows: u32) -> Result<Self> {
        let spec = BoardSpec {
            cols,
            rows,
            first_square: SquareColour::Dark,
        };
        spec.validate()?;
        Ok(spec)
    }

    /// Checks the board is usable: at least 2 corners on each axis, at most [`MAX_CORNERS_PER_AXIS`].
    pub fn validate(&self) -> Result<()> {
        if self.cols < 2 || self.rows < 2 {
            return Err(VisionError::InvalidBoard {
                cols: self.cols,
                rows: self.rows,
                reason: "needs at least 2 inner corners on each axis",
            });
        }
        if self.cols > MAX_CORNERS_PER_AXIS || self.rows > MAX_CORNERS_PER_AXIS {
            return Err(VisionError::InvalidBoard {
                cols: self.cols,
                rows: self.rows,
                reason: "more than MAX_CORNERS_PER_AXIS inner corners on an axis",
            });
        }
        Ok(())
    }

    /// Number of inner corners.
    pub fn len(&self) -> usize {
        self.cols as usize * self.rows as usize
    }

    /// Always false (a valid board has at least 4 corners); present for API symmetry with `len`.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The id of corner `(c, r)`.
    pub fn id(&self, c: u32, r: u32) -> u32 {
        r * self.cols + c
    }

    /// The `(c, r)` of an id.
    pub fn col_row(&self, id: u32) -> (u32, u32) {
        (id % self.cols, id / self.cols)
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
