//! The board specification ([`BoardSpec`], [`SquareColour`]: lusar-geometry's, shared with lusar-camera's point
//! files) and how the detector orders a seen board's corners.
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
//!
//! The detector ignores [`BoardSpec::square_size`] (it works in pixels); an invalid board is a
//! [`crate::VisionError::Board`].

pub use lusar_geometry::board::{BoardSpec, SquareColour};
