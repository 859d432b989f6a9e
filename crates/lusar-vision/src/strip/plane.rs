//! Points and vectors of the image plane as `[x, y]` pixel pairs, and the few line operations the strip detector
//! needs (distance to a line, intersection of two lines, total-least-squares line fit).

/// A point or vector of the image plane, `[x, y]` in pixels.
pub(crate) type P = [f64; 2];

/// Fewest points for a fitted line (one clean edge segment gives up to 5, see `edges::EDGE_SAMPLES`).
const MIN_LINE_FIT_POINTS: usize = 3;

pub(crate) fn add(a: P, b: P) -> P {
    [a[0] + b[0], a[1] + b[1]]
}

pub(crate) fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1]]
}

pub(crate) fn mul(a: P, s: f64) -> P {
    [a[0] * s, a[1] * s]
}

pub(crate) fn norm(a: P) -> f64 {
    a[0].hypot(a[1])
}

/// The perpendicular giving the board's chirality: `u.x * v.y - u.y * v.x > 0`.
pub(crate) fn perp(u: P) -> P {
    [-u[1], u[0]]
}

/// Distance of `p` from the line through `c` with direction `d` (any length).
pub(crate) fn line_dist(p: P, c: P, d: P) -> f64 {
    let w = sub(p, c);
    (w[0] * d[1] - w[1] * d[0]).abs() / norm(d).max(1e-12)
}

/// Intersection of line (a1, a2) with line (b1, b2); `None` for (nearly) parallel lines.
pub(crate) fn intersect(a1: P, a2: P, b1: P, b2: P) -> Option<P> {
    let (da, db) = (sub(a2, a1), sub(b2, b1));
    let den = da[0] * db[1] - da[1] * db[0];
    if den.abs() < 1e-9 * norm(da) * norm(db) {
        return None;
    }
    let w = sub(b1, a1);
    let t = (w[0] * db[1] - w[1] * db[0]) / den;
    Some(add(a1, mul(da, t)))
}

/// Total-least-squares line through points: (centroid, unit direction); `None` for fewer than
/// [`MIN_LINE_FIT_POINTS`]. The direction is the principal axis of the scatter, `θ = atan2(2 Sxy, Sxx - Syy) / 2`.
pub(crate) fn fit_line(pts: &[P]) -> Option<(P, P)> {
    if pts.len() < MIN_LINE_FIT_POINTS {
        return None;
    }
    let n = pts.len() as f64;
    let c = mul(pts.iter().fold([0.0, 0.0], |a, &p| add(a, p)), 1.0 / n);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = sub(*p, c);
        sxx += d[0] * d[0];
        sxy += d[0] * d[1];
        syy += d[1] * d[1];
    }
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some((c, [theta.cos(), theta.sin()]))
}
