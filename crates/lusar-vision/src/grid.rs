//! Assembly of saddle candidates into a grid with integer ids: linking, growing, filling.
//!
//! ## Method
//! 1. **Links.** For each candidate `c` with edge directions `e1, e2`, each of the four rays `±e1, ±e2` is linked to
//!    the nearest candidate `q` (among the `NEIGHBOURS_SEARCHED` nearest) such that `q - c` lies within
//!    `LINK_ANGLE_TOLERANCE_RAD` of the ray, one of `q`'s own edge directions is parallel to `q - c` within the
//!    same tolerance, and the segment `c q` is a single edge: sampled at five points along it, the two sides
//!    (offset perpendicular by a fifth of its length) differ by at least `EDGE_CONTRAST_FRACTION` of the corners'
//!    contrast, always with the same sign. The sign test rejects links that skip a corner: the squares on each side
//!    swap colour at every corner passed. Only mutual links are kept.
//! 2. **Growing by ids.** From a seed with four links the grid grows breadth-first: each node carries its local
//!    axes `(a_i, a_j)`; a link `L` of node `(i, j)` becomes `(i ± 1, j)` or `(i, j ± 1)` by its largest
//!    `|cos|` with the axes. The chirality is fixed at the seed: `a_i × a_j > 0` (x right, y down). A candidate that
//!    would get two ids, or an id two candidates, is a conflict: the component is rejected (a dropped board is better
//!    than a wrong id).
//! 3. **Geometric check.** A node whose second difference along a row or column exceeds
//!    `MAX_SECOND_DIFFERENCE` of the local spacing is dropped.
//! 4. **Prediction.** Missing ids (holes, and rows or columns beyond the current extent) are predicted by quadratic
//!    extrapolation along rows/columns (`p(k+1) = 3p(k) - 3p(k-1) + p(k-2)`, or linear with two nodes) and accepted
//!    only if a saddle is confirmed there by `crate::saddle::ring_contrast` and the edge test to the neighbour.
//!
//! These steps only use local square-size estimates (neighbour distances), so they apply to any grid-like target,
//! including 2-row strips.

use std::collections::HashMap;

use crate::saddle::{RING_RADIUS_PX, ResponseMap, Saddle, ring_contrast};

/// Candidates examined per candidate when linking: the four edge neighbours and four diagonals, plus room for
/// distractors and foreshortening.
pub(crate) const NEIGHBOURS_SEARCHED: usize = 10;
/// Angle tolerance of a link (radians, 15°): barrel distortion bends an edge between neighbouring corners by a few
/// degrees; the diagonal neighbours lie 30° or more off an edge even at 60° of perspective.
pub(crate) const LINK_ANGLE_TOLERANCE_RAD: f32 = 0.26;
/// Fraction of the smaller corner contrast that the two sides of a linked edge must differ by.
pub(crate) const EDGE_CONTRAST_FRACTION: f32 = 0.35;
/// Largest second difference `|p(k+1) - 2p(k) + p(k-1)|` as a fraction of the mean spacing (barrel distortion and
/// strong perspective give well under 0.15; a node on a wrong candidate gives about 0.5 or more).
pub(crate) const MAX_SECOND_DIFFERENCE: f64 = 0.3;
/// Neighbourhood (in ids, Chebyshev) of the local affine fit used to check each node.
pub(crate) const AFFINE_RADIUS: i32 = 2;
/// Largest allowed miss of the local affine prediction, as a fraction of the local spacing. Over two squares a 60°
/// perspective bends the grid by about 0.15 spacing; barrel distortion by less.
pub(crate) const MAX_AFFINE_MISFIT: f64 = 0.35;
/// Shortest link (pixels): closer candidates are duplicates of one corner.
pub(crate) const MIN_LINK_PX: f32 = 3.5;
/// Edge neighbours are searched up to this multiple of the nearest candidate's distance: the two axes of a square
/// seen at 60° differ by 2x, and the nearest candidate is at least the shorter axis away.
const NEIGHBOUR_REACH: f32 = 3.0;
/// Bucket size of the spatial index (pixels).
const BUCKET_PX: f32 = 16.0;

/// Integer grid coordinates `(i, j)` of a node.
pub type GridId = (i32, i32);

/// A fast hasher for small integer keys (grid ids, candidate indices): a multiply-xorshift of the written words.
/// Keys are not attacker-controlled, so SipHash's protection is not needed.
#[derive(Debug, Clone, Copy, Default)]
pub struct IdHasher(u64);

impl std::hash::Hasher for IdHasher {
    fn finish(&self) -> u64 {
        self.0 ^ (self.0 >> 29)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_i32(&mut self, v: i32) {
        self.0 = (self.0.rotate_left(23) ^ v as u32 as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
    fn write_u32(&mut self, v: u32) {
        self.write_i32(v as i32);
    }
    fn write_usize(&mut self, v: usize) {
        self.0 = (self.0.rotate_left(23) ^ v as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

/// A hash map with [`IdHasher`].
pub type IdMap<K, V> = HashMap<K, V, std::hash::BuildHasherDefault<IdHasher>>;

/// The mutual links between candidates (indices into the candidate list).
#[derive(Debug, Clone)]
pub struct Links {
    /// For each candidate, its linked neighbours (at most four).
    pub neighbours: Vec<Vec<usize>>,
}

/// A grid of nodes keyed by their integer ids, each at an image position.
#[derive(Debug, Clone, Default)]
pub struct Grid {
    /// Node positions (pixels) by id.
    pub nodes: IdMap<GridId, [f64; 2]>,
}

/// `sqrt(x² + y²)` without libm's slow, overflow-proof `hypot` (pixel coordinates never overflow).
#[inline]
pub(crate) fn len2d(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

fn sub(a: [f32; 2], b: [f32; 2]) -> [f32; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
fn norm(a: [f32; 2]) -> f32 {
    (a[0] * a[0] + a[1] * a[1]).sqrt()
}
fn dot(a: [f32; 2], b: [f32; 2]) -> f32 {
    a[0] * b[0] + a[1] * b[1]
}

/// A uniform-bucket spatial index over candidate positions.
struct Buckets {
    nx: i64,
    ny: i64,
    cells: Vec<Vec<usize>>,
}

impl Buckets {
    fn new(points: &[[f32; 2]], width: usize, height: usize) -> Self {
        let nx = ((width as f32 / BUCKET_PX).ceil() as i64).max(1);
        let ny = ((height as f32 / BUCKET_PX).ceil() as i64).max(1);
        let mut cells = vec![Vec::new(); (nx * ny) as usize];
        for (k, p) in points.iter().enumerate() {
            let (cx, cy) = Self::cell(p, nx, ny);
            cells[(cy * nx + cx) as usize].push(k);
        }
        Buckets { nx, ny, cells }
    }
    fn cell(p: &[f32; 2], nx: i64, ny: i64) -> (i64, i64) {
        (
            ((p[0] / BUCKET_PX) as i64).clamp(0, nx - 1),
            ((p[1] / BUCKET_PX) as i64).clamp(0, ny - 1),
        )
    }
    /// The `k` nearest points to `points[at]` within `max_dist` (excluding itself), nearest first.
    fn nearest(
        &self,
        points: &[[f32; 2]],
        at: usize,
        k: usize,
        max_dist: f32,
    ) -> Vec<(f32, usize)> {
        let p = points[at];
        let (cx, cy) = Self::cell(&p, self.nx, self.ny);
        let mut found: Vec<(f32, usize)> = Vec::new();
        let max_ring = (max_dist / BUCKET_PX).ceil() as i64 + 1;
        for ring in 0..=max_ring {
            // Only the cells on the ring's border: the top and bottom rows whole, the side columns between them.
            for y in (cy - ring).max(0)..=(cy + ring).min(self.ny - 1) {
                let edge_row = (y - cy).abs() == ring;
                let step = if edge_row || ring == 0 { 1 } else { 2 * ring };
                let mut x = cx - ring;
                while x <= cx + ring {
                    if x >= 0 && x < self.nx {
                        for &q in &self.cells[(y * self.nx + x) as usize] {
                            if q != at {
                                let d = norm(sub(points[q], p));
                                if d <= max_dist {
                                    found.push((d, q));
                                }
                            }
                        }
                    }
                    x += step;
                }
            }
            if !found.is_empty() {
                found.sort_by(|a, b| a.0.total_cmp(&b.0));
                // Everything in later rings is at least `ring * BUCKET_PX` away; edge neighbours lie within
                // NEIGHBOUR_REACH times the nearest one.
                let reach = ring as f32 * BUCKET_PX;
                if (found.len() >= k && found[k - 1].0 <= reach)
                    || reach > NEIGHBOUR_REACH * found[0].0
                {
                    break;
                }
            }
        }
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        found.truncate(k);
        found
    }
}

/// The edge test between two corner positions: `Some(sign)` if the segment is one edge with a consistent side.
pub(crate) fn edge_between(
    map: &ResponseMap,
    a: [f32; 2],
    b: [f32; 2],
    min_step: f32,
) -> Option<f32> {
    let d = sub(b, a);
    let len = norm(d);
    if !(len > 1.0) {
        return None;
    }
    let n = [-d[1] / len, d[0] / len];
    let off = (0.2 * len).max(1.5);
    let mut sign = 0.0f32;
    for t in [0.2f32, 0.35, 0.5, 0.65, 0.8] {
        let m = [a[0] + t * d[0], a[1] + t * d[1]];
        let s = map.sample(m[0] + off * n[0], m[1] + off * n[1])
            - map.sample(m[0] - off * n[0], m[1] - off * n[1]);
        if s.abs() < min_step {
            return None;
        }
        if sign == 0.0 {
            sign = s.signum();
        } else if s.signum() != sign {
            return None;
        }
    }
    Some(sign)
}

/// Links candidates to their edge neighbours (see the module documentation); `max_link_px` bounds the square size.
pub fn link(map: &ResponseMap, cands: &[Saddle], max_link_px: f32) -> Links {
    let pts: Vec<[f32; 2]> = cands.iter().map(|c| [c.x, c.y]).collect();
    let [_, _, x1, y1] = map.full_bounds();
    let buckets = Buckets::new(&pts, x1.max(0.0) as usize + 1, y1.max(0.0) as usize + 1);
    let cos_tol = LINK_ANGLE_TOLERANCE_RAD.cos();
    let mut chosen: Vec<Vec<usize>> = vec![Vec::new(); cands.len()];
    for (ci, c) in cands.iter().enumerate() {
        let near = buckets.nearest(&pts, ci, NEIGHBOURS_SEARCHED, max_link_px);
        for e in c.edges {
            for s in [1.0f32, -1.0] {
                let ray = [s * e[0], s * e[1]];
                for &(dist, qi) in &near {
                    if dist < MIN_LINK_PX {
                        continue;
                    }
                    let d = sub(pts[qi], pts[ci]);
                    let u = [d[0] / dist, d[1] / dist];
                    if dot(u, ray) < cos_tol {
                        continue;
                    }
                    let q = &cands[qi];
                    if !q.edges.iter().any(|&f| dot(u, f).abs() >= cos_tol) {
                        continue;
                    }
                    let step = EDGE_CONTRAST_FRACTION * c.contrast.min(q.contrast);
                    if edge_between(map, pts[ci], pts[qi], step).is_none() {
                        continue;
                    }
                    if !chosen[ci].contains(&qi) {
                        chosen[ci].push(qi);
                    }
                    break;
                }
            }
        }
    }
    let neighbours = (0..cands.len())
        .map(|a| {
            chosen[a]
                .iter()
                .copied()
                .filter(|&b| chosen[b].contains(&a))
                .collect()
        })
        .collect();
    Links { neighbours }
}

/// The result of growing one connected component.
#[derive(Debug, Clone)]
pub(crate) struct Component {
    /// Candidate index by id.
    pub ids: IdMap<GridId, usize>,
    /// Whether growing met a conflict (then the component must not be trusted).
    pub conflict: bool,
}

fn unit(v: [f32; 2]) -> [f32; 2] {
    let n = norm(v).max(1e-9);
    [v[0] / n, v[1] / n]
}

/// Grows the component of `seed` by ids (see the module documentation). `None` if the seed does not have two
/// opposite pairs of links.
pub(crate) fn grow(cands: &[Saddle], links: &Links, seed: usize) -> Option<Component> {
    let p = |k: usize| [cands[k].x, cands[k].y];
    let nb = &links.neighbours[seed];
    if nb.len() < 2 {
        return None;
    }
    // Seed axes: the first link is +i; the most orthogonal link gives j; chirality fixes j's sign.
    let ai = unit(sub(p(nb[0]), p(seed)));
    let mut aj = nb
        .iter()
        .map(|&q| unit(sub(p(q), p(seed))))
        .min_by(|a, b| dot(*a, ai).abs().total_cmp(&dot(*b, ai).abs()))?;
    if dot(aj, ai).abs() > 0.7 {
        return None;
    }
    let cross = ai[0] * aj[1] - ai[1] * aj[0];
    if cross < 0.0 {
        aj = [-aj[0], -aj[1]];
    }
    let mut ids: IdMap<GridId, usize> = IdMap::default();
    let mut of: IdMap<usize, GridId> = IdMap::default();
    let mut queue = std::collections::VecDeque::new();
    ids.insert((0, 0), seed);
    of.insert(seed, (0, 0));
    queue.push_back((seed, ai, aj));
    let mut conflict = false;
    while let Some((n, ai, aj)) = queue.pop_front() {
        let (i, j) = of[&n];
        // This node's own axes, oriented by the reference axes.
        let (mut ni, mut nj) = ([0.0f32; 2], [0.0f32; 2]);
        let mut assigned = Vec::new();
        for &q in &links.neighbours[n] {
            let u = unit(sub(p(q), p(n)));
            let (ci, cj) = (dot(u, ai), dot(u, aj));
            let id = if ci.abs() >= cj.abs() {
                if ci.abs() < 0.7 {
                    continue;
                }
                let s = ci.signum();
                ni = [ni[0] + s * u[0], ni[1] + s * u[1]];
                (i + s as i32, j)
            } else {
                if cj.abs() < 0.7 {
                    continue;
                }
                let s = cj.signum();
                nj = [nj[0] + s * u[0], nj[1] + s * u[1]];
                (i, j + s as i32)
            };
            assigned.push((q, id));
        }
        let ai_n = if norm(ni) > 0.5 { unit(ni) } else { ai };
        let aj_n = if norm(nj) > 0.5 { unit(nj) } else { aj };
        for (q, id) in assigned {
            match (of.get(&q), ids.get(&id)) {
                (Some(&have), _) if have != id => conflict = true,
                (Some(_), _) => {}
                (None, Some(_)) => conflict = true,
                (None, None) => {
                    ids.insert(id, q);
                    of.insert(q, id);
                    queue.push_back((q, ai_n, aj_n));
                }
            }
        }
    }
    Some(Component { ids, conflict })
}

impl Grid {
    /// Bounding box of the ids: `(min_i, min_j, max_i, max_j)`, `None` if empty.
    pub fn bounds(&self) -> Option<(i32, i32, i32, i32)> {
        let mut it = self.nodes.keys();
        let &(i0, j0) = it.next()?;
        let mut b = (i0, j0, i0, j0);
        for &(i, j) in self.nodes.keys() {
            b = (b.0.min(i), b.1.min(j), b.2.max(i), b.3.max(j));
        }
        Some(b)
    }

    /// Mean distance from `id` to its present 4-neighbours (the local square size), `None` without neighbours.
    pub(crate) fn local_spacing(&self, id: GridId) -> Option<f64> {
        let p = self.nodes.get(&id)?;
        let mut sum = 0.0;
        let mut n = 0;
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            if let Some(q) = self.nodes.get(&(id.0 + di, id.1 + dj)) {
                sum += ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
                n += 1;
            }
        }
        (n > 0).then(|| sum / n as f64)
    }

    /// Shortest distance from `id` to a present 4-neighbour.
    pub(crate) fn min_spacing(&self, id: GridId) -> Option<f64> {
        let p = self.nodes.get(&id)?;
        [(1, 0), (-1, 0), (0, 1), (0, -1)]
            .iter()
            .filter_map(|(di, dj)| self.nodes.get(&(id.0 + di, id.1 + dj)))
            .map(|q| ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt())
            .min_by(|a, b| a.total_cmp(b))
    }

    /// Position predicted for `id` from the nodes before it along a row or column (quadratic from three, linear
    /// from two), averaged over the directions available; `None` if no direction has two nodes.
    pub(crate) fn predict(&self, id: GridId) -> Option<[f64; 2]> {
        let mut sum = [0.0; 2];
        let mut n = 0.0;
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let at = |k: i32| self.nodes.get(&(id.0 - k * di, id.1 - k * dj));
            if let (Some(a), Some(b)) = (at(1), at(2)) {
                let pred = if let Some(c) = at(3) {
                    [
                        3.0 * a[0] - 3.0 * b[0] + c[0],
                        3.0 * a[1] - 3.0 * b[1] + c[1],
                    ]
                } else {
                    [2.0 * a[0] - b[0], 2.0 * a[1] - b[1]]
                };
                sum = [sum[0] + pred[0], sum[1] + pred[1]];
                n += 1.0;
            }
            // Interpolation between two present neighbours is better still.
            if let (Some(a), Some(b)) = (at(1), self.nodes.get(&(id.0 + di, id.1 + dj))) {
                sum = [sum[0] + 0.5 * (a[0] + b[0]), sum[1] + 0.5 * (a[1] + b[1])];
                n += 1.0;
            }
        }
        (n > 0.0).then(|| [sum[0] / n, sum[1] / n])
    }

    /// Removes outer rows and columns holding fewer than half the nodes of the grid's full width (height) while the
    /// grid is larger than `long x short` (either way round): stray nodes linked onto a board's outside. A grid that
    /// is still too large afterwards is the wrong board, and `false` is returned.
    pub(crate) fn trim_to(&mut self, long: i32, short: i32) -> bool {
        loop {
            let Some((i0, j0, i1, j1)) = self.bounds() else {
                return false;
            };
            let (w, h) = (i1 - i0 + 1, j1 - j0 + 1);
            let fits = (w <= long && h <= short) || (w <= short && h <= long);
            if fits {
                return true;
            }
            let count =
                |f: &dyn Fn(&GridId) -> bool| self.nodes.keys().filter(|k| f(k)).count() as i32;
            let sides = [
                (count(&|k| k.0 == i0), h, 0),
                (count(&|k| k.0 == i1), h, 1),
                (count(&|k| k.1 == j0), w, 2),
                (count(&|k| k.1 == j1), w, 3),
            ];
            let Some(&(n, full, which)) = sides.iter().min_by_key(|s| s.0 * 1000 / s.1.max(1))
            else {
                return false;
            };
            if 2 * n >= full {
                return false;
            }
            self.nodes.retain(|k, _| match which {
                0 => k.0 != i0,
                1 => k.0 != i1,
                2 => k.1 != j0,
                _ => k.1 != j1,
            });
        }
    }

    /// The position of `id` predicted by an affine map `(i, j) -> (x, y)` fitted by least squares to the other nodes
    /// within [`AFFINE_RADIUS`] ids, and the fitted map's shorter axis length (the local spacing); `None` with fewer
    /// than four nodes or a degenerate fit.
    pub(crate) fn affine_prediction(&self, id: GridId) -> Option<([f64; 2], f64)> {
        // Normal equations of [i j 1] -> x and -> y, ids relative to `id`.
        let mut m = [[0.0f64; 3]; 3];
        let mut bx = [0.0f64; 3];
        let mut by = [0.0f64; 3];
        let mut n = 0;
        for dj in -AFFINE_RADIUS..=AFFINE_RADIUS {
            for di in -AFFINE_RADIUS..=AFFINE_RADIUS {
                if (di, dj) == (0, 0) {
                    continue;
                }
                let Some(p) = self.nodes.get(&(id.0 + di, id.1 + dj)) else {
                    continue;
                };
                let f = [di as f64, dj as f64, 1.0];
                for r in 0..3 {
                    for c in 0..3 {
                        m[r][c] += f[r] * f[c];
                    }
                    bx[r] += f[r] * p[0];
                    by[r] += f[r] * p[1];
                }
                n += 1;
            }
        }
        if n < 4 {
            return None;
        }
        let det = |a: &[[f64; 3]; 3]| {
            a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
                - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
        };
        let d = det(&m);
        if !(d.abs() > 1e-9) {
            return None;
        }
        // Cramer's rule.
        let solve = |b: &[f64; 3]| {
            let mut out = [0.0; 3];
            for (k, o) in out.iter_mut().enumerate() {
                let mut a = m;
                for r in 0..3 {
                    a[r][k] = b[r];
                }
                *o = det(&a) / d;
            }
            out
        };
        let (sx, sy) = (solve(&bx), solve(&by));
        let spacing = (len2d(sx[0], sy[0])).min(len2d(sx[1], sy[1]));
        Some(([sx[2], sy[2]], spacing))
    }

    /// Removes, worst first, nodes that miss the affine prediction from their neighbours (see
    /// [`Grid::affine_prediction`]) by more than [`MAX_AFFINE_MISFIT`] of the local spacing. A node on the wrong
    /// corner misses by about one spacing; lens distortion and perspective over two squares by far less.
    pub(crate) fn drop_misfits(&mut self) -> usize {
        let mut dropped = 0;
        loop {
            let worst = self
                .nodes
                .iter()
                .filter_map(|(&id, p)| {
                    let (pred, spacing) = self.affine_prediction(id)?;
                    Some((
                        id,
                        len2d(pred[0] - p[0], pred[1] - p[1]) / spacing.max(1e-9),
                    ))
                })
                .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)));
            match worst {
                Some((id, misfit)) if misfit > MAX_AFFINE_MISFIT => {
                    self.nodes.remove(&id);
                    dropped += 1;
                }
                _ => return dropped,
            }
        }
    }

    /// Drops nodes whose second difference along a row or column is too large (see [`MAX_SECOND_DIFFERENCE`]).
    /// Returns how many were dropped.
    pub(crate) fn drop_inconsistent(&mut self) -> usize {
        let mut bad = Vec::new();
        for (&(i, j), p) in &self.nodes {
            for (di, dj) in [(1, 0), (0, 1)] {
                if let (Some(a), Some(b)) = (
                    self.nodes.get(&(i - di, j - dj)),
                    self.nodes.get(&(i + di, j + dj)),
                ) {
                    let dd = [a[0] - 2.0 * p[0] + b[0], a[1] - 2.0 * p[1] + b[1]];
                    let spacing = 0.5 * ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                    if (dd[0] * dd[0] + dd[1] * dd[1]).sqrt() > MAX_SECOND_DIFFERENCE * spacing {
                        bad.push((i, j));
                    }
                }
            }
        }
        bad.sort_unstable();
        bad.dedup();
        for id in &bad {
            self.nodes.remove(id);
        }
        bad.len()
    }
}

/// Checks that `pos` (pixels) is an X-junction whose edges run along the grid axes `ai`, `aj` (unit image vectors):
/// returns the ring contrast. The ring radius is capped at a quarter of the local spacing for small squares.
pub(crate) fn confirm_saddle(
    map: &ResponseMap,
    pos: [f64; 2],
    ai: [f32; 2],
    aj: [f32; 2],
    spacing: f64,
) -> Option<f32> {
    let radius = RING_RADIUS_PX
        .min(0.3 * spacing as f32)
        .max(1.5 * map.scale as f32);
    ring_contrast(map, pos[0] as f32, pos[1] as f32, &[ai, aj], radius)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prediction_is_exact_on_a_quadratic_row() {
        let mut g = Grid::default();
        for k in 0..3 {
            let t = k as f64;
            g.nodes.insert((k, 0), [10.0 * t + 0.5 * t * t, 3.0 * t]);
        }
        let p = g.predict((3, 0)).unwrap();
        assert!(
            (p[0] - 34.5).abs() < 1e-9 && (p[1] - 9.0).abs() < 1e-9,
            "{p:?}"
        );
        assert!(g.predict((10, 10)).is_none());
    }
}
