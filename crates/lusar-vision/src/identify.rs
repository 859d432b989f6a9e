//! Giving a grown grid its board ids: orientation, offset, and the refusal to guess.
//!
//! The grown grid has local ids `(a, b)`, `a in 0..w`, `b in 0..h`, with the board's chirality. The four
//! orientation-preserving lattice maps to board coordinates `(c, r)` are
//! `R0: (ox + a, oy + b)`, `R90: (ox - b, oy + a)`, `R180: (ox - a, oy - b)`, `R270: (ox + b, oy - a)`.
//! A placement (map and offset) is **consistent** if
//! 1. every node lands on the board;
//! 2. the colour of the grid's first square (between `(0,0)` and `(1,1)`, measured as the sign of
//!    `Σ (-1)^(a+b) I(square centre)` over all complete squares) equals the board's colour there;
//! 3. every side of the grid verified as the board's edge ([`SideEvidence::Edge`]) maps to a board edge, and every
//!    side verified as continuing ([`SideEvidence::Continues`]) does not.
//!
//! A side is tested on the squares beyond it: the outer row of squares is always there (it lies between the last
//! inner-corner line and the board's edge). A side **continues** when, on at least two neighbouring squares along it,
//! the sample 1.5 squares out repeats the colour of the square 0.5 in (the checker goes on: a uniform background
//! cannot match both colours). It is an **edge** when it does not continue and, on at least half of the squares,
//! 1.2 squares out is bright where a continuing board would be dark (the board's margin). Otherwise, or when the
//! samples leave the image, it is unknown. This assumes a bright margin of at least a third of a square.
//!
//! Exactly one consistent placement gives ids; none or several give nothing. A complete view (`w x h` equal to the
//! board's `cols x rows`, or transposed) fixes the offset by rule 1 alone and the turn by colour (rule 2); for
//! colour-symmetric boards (`cols + rows` even) the turn whose corner 0 is nearer the image's top-left pixel is chosen
//! (see [`crate::board`]).

use crate::board::{BoardSpec, SquareColour};
use crate::grid::Grid;
use crate::saddle::ResponseMap;

/// How far beyond a side, in squares, the margin is sampled: past the outer row of squares (which ends at 1.0) by a
/// fifth of a square, so margins down to a third of a square (OpenCV's sample board) are seen.
pub(crate) const MARGIN_SAMPLE_SQUARES: f64 = 1.2;
/// A margin sample counts as bright (or dark) if it lies this fraction of the local contrast above (below) the
/// local mid-level.
pub(crate) const MARGIN_DECISION_FRACTION: f32 = 0.25;
/// Where, in squares beyond a side, a continuing board's next row of squares is sampled (its centre).
pub(crate) const FAR_SAMPLE_SQUARES: f64 = 1.5;
/// Smallest contrast (grey levels) between the last two rows of squares for a side to be judged at all.
pub(crate) const MIN_SIDE_CONTRAST: f32 = 10.0;

/// Three consecutive nodes on a line perpendicular to a side, the third optional.
type NodeLine = ([f64; 2], [f64; 2], Option<[f64; 2]>);

/// What the image says about one side of the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SideEvidence {
    /// The board's edge lies one square beyond this side.
    Edge,
    /// The board continues beyond this side.
    Continues,
    /// Cut by the image, occluded, or undecided.
    Unknown,
}

/// A board placement of a local grid: the lattice map and offset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Placement {
    /// Quarter turns (0..4) of the map `R0, R90, R180, R270`.
    pub turns: u8,
    /// Offset `ox`.
    pub ox: i64,
    /// Offset `oy`.
    pub oy: i64,
}

impl Placement {
    /// The board `(c, r)` of local `(a, b)`.
    pub(crate) fn map(&self, a: i64, b: i64) -> (i64, i64) {
        match self.turns {
            0 => (self.ox + a, self.oy + b),
            1 => (self.ox - b, self.oy + a),
            2 => (self.ox - a, self.oy - b),
            _ => (self.ox + b, self.oy - a),
        }
    }

    /// The board square (by its top-left inner corner `(c, r)`) of the local square whose top-left is `(a, b)`.
    fn square(&self, a: i64, b: i64) -> (i64, i64) {
        let corners = [
            self.map(a, b),
            self.map(a + 1, b),
            self.map(a, b + 1),
            self.map(a + 1, b + 1),
        ];
        let c = corners.iter().map(|x| x.0).min().unwrap_or(0);
        let r = corners.iter().map(|x| x.1).min().unwrap_or(0);
        (c, r)
    }
}

/// Lagrange extrapolation along a line of nodes `p0, p1, (p2)` at parameter `t` (0 at `p0`, 1 at `p1`).
fn along(p0: [f64; 2], p1: [f64; 2], p2: Option<[f64; 2]>, t: f64) -> [f64; 2] {
    match p2 {
        Some(p2) => {
            let l0 = (t - 1.0) * (t - 2.0) / 2.0;
            let l1 = -t * (t - 2.0);
            let l2 = t * (t - 1.0) / 2.0;
            [
                l0 * p0[0] + l1 * p1[0] + l2 * p2[0],
                l0 * p0[1] + l1 * p1[1] + l2 * p2[1],
            ]
        }
        None => [p0[0] + t * (p1[0] - p0[0]), p0[1] + t * (p1[1] - p0[1])],
    }
}

/// The colour of the local square `(0,0)-(1,1)`, `None` if the grid has no complete square or no clear sign.
pub fn first_square_colour(map: &ResponseMap, grid: &Grid) -> Option<SquareColour> {
    let mut s = 0.0f64;
    let mut n = 0;
    for (&(a, b), p00) in &grid.nodes {
        let (Some(p10), Some(p01), Some(p11)) = (
            grid.nodes.get(&(a + 1, b)),
            grid.nodes.get(&(a, b + 1)),
            grid.nodes.get(&(a + 1, b + 1)),
        ) else {
            continue;
        };
        let cx = 0.25 * (p00[0] + p10[0] + p01[0] + p11[0]);
        let cy = 0.25 * (p00[1] + p10[1] + p01[1] + p11[1]);
        let v = map.sample(cx as f32, cy as f32) as f64 - 127.5;
        s += if (a + b).rem_euclid(2) == 0 { v } else { -v };
        n += 1;
    }
    if n == 0 || s == 0.0 {
        return None;
    }
    Some(if s < 0.0 {
        SquareColour::Dark
    } else {
        SquareColour::Bright
    })
}

/// Evidence for the side of the grid beyond which lies `a = a_min - 1` (direction `(da, db) = (-1, 0)`), and the
/// other three sides by their directions: `(1,0)`, `(0,-1)`, `(0,1)`.
pub fn side_evidence(
    map: &ResponseMap,
    grid: &Grid,
    dir: (i32, i32),
    width: usize,
    height: usize,
) -> SideEvidence {
    let Some((i0, j0, i1, j1)) = grid.bounds() else {
        return SideEvidence::Unknown;
    };
    // The side's line of nodes, the inward direction, and the tangent along the side.
    let (edge_k, inward, tangent, range) = match dir {
        (-1, 0) => (i0, (1, 0), (0, 1), (j0, j1)),
        (1, 0) => (i1, (-1, 0), (0, 1), (j0, j1)),
        (0, -1) => (j0, (0, 1), (1, 0), (i0, i1)),
        _ => (j1, (0, -1), (1, 0), (i0, i1)),
    };
    let at = |s: i32, depth: i32| {
        let (i, j) = if tangent == (0, 1) {
            (edge_k + depth * inward.0, s)
        } else {
            (s, edge_k + depth * inward.1)
        };
        grid.nodes.get(&(i, j)).copied()
    };
    let inside = |p: [f64; 2]| {
        p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= width as f64 - 1.0 && p[1] <= height as f64 - 1.0
    };
    let (mut informative_bright, mut continuing, mut pairs) = (0, 0, 0);
    for s in range.0..range.1 {
        // Two neighbouring lines of nodes perpendicular to the side, at s and s + 1.
        let line = |s: i32| -> Option<NodeLine> { Some((at(s, 0)?, at(s, 1)?, at(s, 2))) };
        let (Some(l0), Some(l1)) = (line(s), line(s + 1)) else {
            continue;
        };
        let point = |t: f64| {
            let a = along(l0.0, l0.1, l0.2, t);
            let b = along(l1.0, l1.1, l1.2, t);
            [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]
        };
        let (inner_sq, outer_sq, margin, far) = (
            point(0.5),
            point(-0.5),
            point(-MARGIN_SAMPLE_SQUARES),
            point(-FAR_SAMPLE_SQUARES),
        );
        if !inside(far) || !inside(outer_sq) {
            return SideEvidence::Unknown;
        }
        let v = |p: [f64; 2]| map.sample(p[0] as f32, p[1] as f32);
        let (v_in, v_out, v_m, v_far) = (v(inner_sq), v(outer_sq), v(margin), v(far));
        let contrast = (v_in - v_out).abs();
        let mid = 0.5 * (v_in + v_out);
        if contrast < MIN_SIDE_CONTRAST {
            return SideEvidence::Unknown;
        }
        let th = MARGIN_DECISION_FRACTION * contrast;
        pairs += 1;
        // A continuing board repeats the inner square's colour two squares out.
        if (v_far - mid) * (v_in - mid) > 0.0 && (v_far - mid).abs() > th {
            continuing += 1;
        }
        // Where a continuing board would be dark, a bright margin tells the edge.
        if v_in < v_out && v_m > mid + th {
            informative_bright += 1;
        }
    }
    if pairs >= 2 && continuing == pairs {
        SideEvidence::Continues
    } else if informative_bright > 0 && continuing < pairs && informative_bright * 2 >= pairs {
        SideEvidence::Edge
    } else {
        SideEvidence::Unknown
    }
}

/// All consistent placements of a local grid (ids from `(0, 0)`, size `w x h`) on the board.
pub fn placements(
    board: &BoardSpec,
    grid: &Grid,
    first: SquareColour,
    sides: &[((i32, i32), SideEvidence); 4],
) -> Vec<Placement> {
    let Some((_, _, i1, j1)) = grid.bounds() else {
        return Vec::new();
    };
    let (w, h) = (i1 as i64 + 1, j1 as i64 + 1);
    let (cols, rows) = (board.cols as i64, board.rows as i64);
    let on_board = |(c, r): (i64, i64)| c >= 0 && r >= 0 && c < cols && r < rows;
    let mut out = Vec::new();
    for turns in 0..4u8 {
        for ox in -(w + h)..=(cols + w + h) {
            for oy in -(w + h)..=(rows + w + h) {
                let p = Placement { turns, ox, oy };
                let corners = [
                    p.map(0, 0),
                    p.map(w - 1, 0),
                    p.map(0, h - 1),
                    p.map(w - 1, h - 1),
                ];
                if !corners.iter().all(|&c| on_board(c)) {
                    continue;
                }
                let (sc, sr) = p.square(0, 0);
                if board.square_colour(sc, sr) != first {
                    continue;
                }
                let ok = sides.iter().all(|&(dir, ev)| {
                    // The node one step outwards from a node on this side.
                    let probe = match dir {
                        (-1, 0) => (-1, 0),
                        (1, 0) => (w, 0),
                        (0, -1) => (0, -1),
                        _ => (0, h),
                    };
                    let beyond_is_off = !on_board(p.map(probe.0, probe.1));
                    match ev {
                        SideEvidence::Edge => beyond_is_off,
                        SideEvidence::Continues => !beyond_is_off,
                        SideEvidence::Unknown => true,
                    }
                });
                if ok {
                    out.push(p);
                }
            }
        }
    }
    out
}
