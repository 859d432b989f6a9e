//! The strip model ([`StripSpec`]: squares, size, colour, vertex ids and model positions) and what the detector
//! reports ([`StripDetection`], [`StripPoint`]). Ids and positions as in [`crate::strip`]'s "Model and ids".

use crate::board::SquareColour;
use crate::error::{Result, VisionError};

/// The most squares a strip may have along (a sanity bound, far beyond any real marker).
const MAX_SQUARES_LONG: u32 = 1000;
/// The fewest squares along: two inner corners give no interior column for the colour parity and the ends.
const MIN_SQUARES_LONG: u32 = 3;
/// Squares across: the detector handles two-square-wide strips only (one inner row).
const SQUARES_SHORT: u32 = 2;

/// A strip marker's specification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StripSpec {
    /// Squares along the strip (6 or 7 on the probe).
    pub squares_long: u32,
    /// Squares across (must be 2).
    pub squares_short: u32,
    /// Square side (mm), 3.175 on the probe.
    pub square_mm: f64,
    /// Colour of square `(0, 0)` (between vertices `(0, 0)` and `(1, 1)`); squares `(i, j)` with `i + j` even
    /// share it. [`SquareColour::Dark`] by [`StripSpec::new`].
    pub first_square: SquareColour,
}

impl StripSpec {
    /// A strip of `squares_long x 2` squares of `square_mm` with a dark first square, validated.
    pub fn new(squares_long: u32, square_mm: f64) -> Result<Self> {
        let spec = StripSpec {
            squares_long,
            squares_short: SQUARES_SHORT,
            square_mm,
            first_square: SquareColour::Dark,
        };
        spec.validate()?;
        Ok(spec)
    }

    /// Checks the spec: `squares_short == 2`, `3 <= squares_long <= 1000`, positive finite square size.
    pub fn validate(&self) -> Result<()> {
        if self.squares_short != SQUARES_SHORT
            || !(MIN_SQUARES_LONG..=MAX_SQUARES_LONG).contains(&self.squares_long)
        {
            return Err(VisionError::InvalidStrip {
                squares_long: self.squares_long,
                squares_short: self.squares_short,
                reason: "a strip needs 2 squares across and 3..=1000 along",
            });
        }
        if !(self.square_mm.is_finite() && self.square_mm > 0.0) {
            return Err(VisionError::InvalidConfig {
                field: "square_mm",
                value: self.square_mm,
                reason: "must be positive and finite",
            });
        }
        Ok(())
    }

    /// Vertex columns (`squares_long + 1`).
    pub fn vertex_cols(&self) -> u32 {
        self.squares_long + 1
    }

    /// Number of vertices (`(squares_long + 1) * 3`).
    pub fn len(&self) -> usize {
        self.vertex_cols() as usize * (self.squares_short as usize + 1)
    }

    /// Whether the model has no vertices (never, for a valid spec).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Model position (mm) of vertex `id`, `None` outside the grid.
    pub fn model_point(&self, id: u32) -> Option<[f64; 2]> {
        ((id as usize) < self.len()).then(|| {
            let (c, r) = (id % self.vertex_cols(), id / self.vertex_cols());
            [c as f64 * self.square_mm, r as f64 * self.square_mm]
        })
    }
}

/// One identified strip point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StripPoint {
    /// Vertex id `r * (squares_long + 1) + c`.
    pub id: u32,
    /// Pixel position `[x, y]`.
    pub xy: [f64; 2],
    /// Whether the point was refined on image structure (`false`: intersection of two fitted border lines, for a
    /// corner with no contrast against the tape).
    pub measured: bool,
}

/// A detected strip.
#[derive(Debug, Clone, PartialEq)]
pub struct StripDetection {
    /// The strip searched for.
    pub spec: StripSpec,
    /// Identified points, sorted by id.
    pub points: Vec<StripPoint>,
}
