//! Sub-pixel refinement of a saddle point, with a window tied to the local square size.
//!
//! Two refiners, compared on rendered ground truth by `tests/ground_truth.rs`:
//!
//! - [`RefineMethod::GradientOrthogonality`] (Förstner 1987; the criterion of OpenCV's `cornerSubPix`): at the true
//!   corner `q`, every image gradient `g_k` at a pixel `p_k` near it is orthogonal to `p_k - q` (on an edge through `q`
//!   the gradient is normal to the edge; inside a square it is zero). Minimising `Σ w_k (g_kᵀ (q - p_k))²` gives the
//!   normal equations `(Σ w_k g_k g_kᵀ) q = Σ w_k g_k g_kᵀ p_k`, solved and iterated with the weights
//!   `w_k = exp(-|p_k - q|² / h²)` re-centred on the new `q` (`h` the half window). Gradients are central
//!   differences of the raw image.
//! - [`RefineMethod::SaddleFit`]: the image smoothed by a Gaussian of `σ = max(1, h/2)` is sampled on a unit lattice
//!   centred at the current `q`, a quadratic `z = a x² + b xy + c y² + d x + e y + f` is fitted by weighted least
//!   squares (weights as above), and `q` moves to its saddle point, `[2a b; b 2c] s = -[d e]ᵀ`, until it settles. An
//!   ideal smoothed X-junction is even about its centre, so a window centred on it has no odd terms to bias the fit.
//!
//! The half window `h` is `clamp(ratio · s, min, max)` with `s` the shortest distance to a grid neighbour (the local
//! square size): a fixed window smears 10-20 px squares (it reaches the neighbouring corners' parallel edges, which do
//! not pass through `q`) and wastes information on large ones.
//!
//! Positions are pixels, `(0, 0)` the centre of the top-left pixel.

use crate::image::GreyImage;

/// Iterations allowed before giving up (both refiners settle in 2-6 on real corners).
pub(crate) const MAX_ITERATIONS: usize = 25;
/// Convergence: the step below which the estimate is considered settled (pixels); far below the accuracy reached.
pub(crate) const CONVERGED_STEP_PX: f64 = 5e-3;

/// Which sub-pixel refiner to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RefineMethod {
    /// Gradient orthogonality (`cornerSubPix`-style), see the module documentation.
    GradientOrthogonality,
    /// Quadratic saddle fit to a smoothed patch, see the module documentation.
    SaddleFit,
}

/// A refined corner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Refined {
    /// x (pixels).
    pub x: f64,
    /// y (pixels).
    pub y: f64,
    /// Iterations used.
    pub iterations: usize,
}

/// Refines the saddle near `(x, y)` with half window `half` (pixels); `None` if the refiner fails (flat patch,
/// no saddle, or the estimate leaves the window).
pub(crate) fn refine(
    image: &GreyImage,
    x: f64,
    y: f64,
    half: f64,
    method: RefineMethod,
) -> Option<Refined> {
    if !(x.is_finite() && y.is_finite() && half.is_finite() && half >= 1.0) {
        return None;
    }
    let r = match method {
        RefineMethod::GradientOrthogonality => gradient_orthogonality(image, x, y, half),
        RefineMethod::SaddleFit => saddle_fit(image, x, y, half),
    }?;
    let moved = ((r.x - x).powi(2) + (r.y - y).powi(2)).sqrt();
    let inside = r.x >= -0.5
        && r.y >= -0.5
        && r.x <= image.width() as f64 - 0.5
        && r.y <= image.height() as f64 - 0.5;
    (moved <= half.max(2.0) && inside).then_some(r)
}

fn gradient_orthogonality(image: &GreyImage, x0: f64, y0: f64, half: f64) -> Option<Refined> {
    let hw = half.ceil() as i64;
    let side = (2 * hw + 1) as usize;
    let inv_h2 = 1.0 / (half * half);
    let at = |x: i64, y: i64| image.get_clamped(x, y) as f64;
    let (mut qx, mut qy) = (x0, y0);
    // Per-pixel structure tensor entries of the window around the integer centre, recomputed only when the centre
    // moves; row-major, so the weighted sums vectorise.
    let mut centre = (i64::MIN, i64::MIN);
    let n = side * side;
    // One allocation for the window's buffers: three tensor planes of n, then five rows of `side`.
    let mut buf = vec![0.0f64; 3 * n + 5 * side];
    let (txx, rest) = buf.split_at_mut(n);
    let (txy, rest) = rest.split_at_mut(n);
    let (tyy, rest) = rest.split_at_mut(n);
    let (rel, rest) = rest.split_at_mut(side);
    let (gauss, rest) = rest.split_at_mut(side);
    let (wx, rest) = rest.split_at_mut(side);
    let (wy, wxr) = rest.split_at_mut(side);
    // Offsets from the window centre, and the Gaussian exp(-d² / h²) of each.
    for (k, (r, g)) in rel.iter_mut().zip(gauss.iter_mut()).enumerate() {
        *r = (k as i64 - hw) as f64;
        *g = (-*r * *r * inv_h2).exp();
    }
    let (iw, ih) = (image.width() as i64, image.height() as i64);
    let d = image.data();
    let stride = iw as usize;
    for it in 0..MAX_ITERATIONS {
        let (cx, cy) = (qx.round() as i64, qy.round() as i64);
        if (cx, cy) != centre {
            centre = (cx, cy);
            let interior = cx - hw >= 1 && cy - hw >= 1 && cx + hw < iw - 1 && cy + hw < ih - 1;
            for j in 0..side {
                let py = cy - hw + j as i64;
                let r = j * side..(j + 1) * side;
                let (rxx, rxy, ryy) = (&mut txx[r.clone()], &mut txy[r.clone()], &mut tyy[r]);
                if interior {
                    let o = py as usize * stride + (cx - hw) as usize;
                    let (left, right) = (&d[o - 1..o - 1 + side], &d[o + 1..o + 1 + side]);
                    let (up, down) = (
                        &d[o - stride..o - stride + side],
                        &d[o + stride..o + stride + side],
                    );
                    for i in 0..side {
                        let gx = 0.5 * (right[i] as f64 - left[i] as f64);
                        let gy = 0.5 * (down[i] as f64 - up[i] as f64);
                        rxx[i] = gx * gx;
                        rxy[i] = gx * gy;
                        ryy[i] = gy * gy;
                    }
                } else {
                    for i in 0..side {
                        let px = cx - hw + i as i64;
                        let gx = 0.5 * (at(px + 1, py) - at(px - 1, py));
                        let gy = 0.5 * (at(px, py + 1) - at(px, py - 1));
                        rxx[i] = gx * gx;
                        rxy[i] = gx * gy;
                        ryy[i] = gy * gy;
                    }
                }
            }
        }
        // The weight exp(-|p - q|² / h²) factors into x and y parts, and each part, with f = q - centre, into
        // exp(-d² / h²) exp(2 d f / h²) exp(-f² / h²): the last factor is common to every pixel and cancels in the
        // solution (and in the conditioning test), the middle one is a power of one exponential.
        let weights = |f: f64, w: &mut [f64]| {
            let r = (2.0 * f * inv_h2).exp();
            let c = hw as usize;
            w[c] = gauss[c];
            let (mut up, mut dn) = (1.0, 1.0);
            for k in 1..=c {
                up *= r;
                dn /= r;
                w[c + k] = gauss[c + k] * up;
                w[c - k] = gauss[c - k] * dn;
            }
        };
        weights(qx - cx as f64, wx);
        weights(qy - cy as f64, wy);
        for ((a, w), r) in wxr.iter_mut().zip(wx.iter()).zip(rel.iter()) {
            *a = w * r;
        }
        // Σ w g gᵀ (p - c) with p - c = (rel_i, rel_j): the x part through wxr, the y part by the row's offset.
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (j, (&w, &ry)) in wy.iter().zip(rel.iter()).enumerate() {
            let r = j * side..(j + 1) * side;
            let (rxx, rxy, ryy) = (&txx[r.clone()], &txy[r.clone()], &tyy[r]);
            let (mut sxx, mut sxy, mut syy, mut sxxr, mut sxyr) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for i in 0..side {
                sxx += wx[i] * rxx[i];
                sxy += wx[i] * rxy[i];
                syy += wx[i] * ryy[i];
                sxxr += wxr[i] * rxx[i];
                sxyr += wxr[i] * rxy[i];
            }
            a11 += w * sxx;
            a12 += w * sxy;
            a22 += w * syy;
            b1 += w * (sxxr + ry * sxy);
            b2 += w * (sxyr + ry * syy);
        }
        let det = a11 * a22 - a12 * a12;
        let trace = a11 + a22;
        // Both gradient directions must be present (a corner, not an edge or a flat patch).
        if !(det > 1e-6 * trace * trace) || !(trace > 0.0) {
            return None;
        }
        let nx = cx as f64 + (a22 * b1 - a12 * b2) / det;
        let ny = cy as f64 + (a11 * b2 - a12 * b1) / det;
        let step = ((nx - qx).powi(2) + (ny - qy).powi(2)).sqrt();
        qx = nx;
        qy = ny;
        if !(qx - x0).is_finite() || (qx - x0).abs() > half + 2.0 || (qy - y0).abs() > half + 2.0 {
            return None;
        }
        if step < CONVERGED_STEP_PX {
            return Some(Refined {
                x: qx,
                y: qy,
                iterations: it + 1,
            });
        }
    }
    Some(Refined {
        x: qx,
        y: qy,
        iterations: MAX_ITERATIONS,
    })
}

/// Separable Gaussian smoothing of a `w x h` patch (edges repeated).
fn gaussian_patch(src: &[f64], w: usize, h: usize, sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let ks: f64 = k.iter().sum();
    let mut tmp = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (j, kv) in k.iter().enumerate() {
                let xx = (x as isize + j as isize - r).clamp(0, w as isize - 1) as usize;
                s += kv * src[y * w + xx];
            }
            tmp[y * w + x] = s / ks;
        }
    }
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (j, kv) in k.iter().enumerate() {
                let yy = (y as isize + j as isize - r).clamp(0, h as isize - 1) as usize;
                s += kv * tmp[yy * w + x];
            }
            out[y * w + x] = s / ks;
        }
    }
    out
}

/// Solves the symmetric positive 6x6 system `m s = v` by Gaussian elimination with partial pivoting.
fn solve6(mut m: [[f64; 6]; 6], mut v: [f64; 6]) -> Option<[f64; 6]> {
    for col in 0..6 {
        let piv = (col..6).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if !(m[piv][col].abs() > 1e-12) {
            return None;
        }
        m.swap(col, piv);
        v.swap(col, piv);
        let pivot_row = m[col];
        for row in col + 1..6 {
            let f = m[row][col] / pivot_row[col];
            for (a, b) in m[row][col..].iter_mut().zip(&pivot_row[col..]) {
                *a -= f * b;
            }
            v[row] -= f * v[col];
        }
    }
    let mut s = [0.0; 6];
    for row in (0..6).rev() {
        let mut acc = v[row];
        for k in row + 1..6 {
            acc -= m[row][k] * s[k];
        }
        s[row] = acc / m[row][row];
    }
    Some(s)
}

fn saddle_fit(image: &GreyImage, x0: f64, y0: f64, half: f64) -> Option<Refined> {
    let sigma = (0.5 * half).max(1.0);
    let hw = half.ceil() as i64;
    // A patch large enough for the window, its movement and the smoothing kernel.
    let margin = hw + 3 + (3.0 * sigma).ceil() as i64 + 2;
    let (ox, oy) = (x0.round() as i64 - margin, y0.round() as i64 - margin);
    let n = (2 * margin + 1) as usize;
    let raw: Vec<f64> = (0..n * n)
        .map(|i| image.get_clamped(ox + (i % n) as i64, oy + (i / n) as i64) as f64)
        .collect();
    let sm = gaussian_patch(&raw, n, n, sigma);
    let sample = |x: f64, y: f64| {
        let (lx, ly) = (
            (x - ox as f64).clamp(0.0, (n - 1) as f64),
            (y - oy as f64).clamp(0.0, (n - 1) as f64),
        );
        let (xi, yi) = (
            (lx.floor() as usize).min(n - 2),
            (ly.floor() as usize).min(n - 2),
        );
        let (fx, fy) = (lx - xi as f64, ly - yi as f64);
        let p = |a: usize, b: usize| sm[b * n + a];
        let top = p(xi, yi) + fx * (p(xi + 1, yi) - p(xi, yi));
        let bot = p(xi, yi + 1) + fx * (p(xi + 1, yi + 1) - p(xi, yi + 1));
        top + fy * (bot - top)
    };
    let inv_h2 = 1.0 / (half * half);
    let (mut qx, mut qy) = (x0, y0);
    for it in 0..MAX_ITERATIONS {
        let mut m = [[0.0; 6]; 6];
        let mut v = [0.0; 6];
        for j in -hw..=hw {
            for i in -hw..=hw {
                let (dx, dy) = (i as f64, j as f64);
                let w = (-(dx * dx + dy * dy) * inv_h2).exp();
                let z = sample(qx + dx, qy + dy);
                let f = [dx * dx, dx * dy, dy * dy, dx, dy, 1.0];
                for r in 0..6 {
                    for c in 0..6 {
                        m[r][c] += w * f[r] * f[c];
                    }
                    v[r] += w * f[r] * z;
                }
            }
        }
        let [a, b, c, d, e, _] = solve6(m, v)?;
        let det = 4.0 * a * c - b * b;
        if !(det < 0.0) {
            return None;
        }
        let sx = (-d * 2.0 * c + b * e) / det;
        let sy = (-2.0 * a * e + b * d) / det;
        if !(sx.is_finite() && sy.is_finite()) {
            return None;
        }
        // Damp large steps: the quadratic model is only local.
        let len = (sx * sx + sy * sy).sqrt();
        let scale = if len > 1.0 { 1.0 / len } else { 1.0 };
        qx += sx * scale;
        qy += sy * scale;
        if (qx - x0).abs() > half + 2.0 || (qy - y0).abs() > half + 2.0 {
            return None;
        }
        if len < CONVERGED_STEP_PX {
            return Some(Refined {
                x: qx,
                y: qy,
                iterations: it + 1,
            });
        }
    }
    Some(Refined {
        x: qx,
        y: qy,
        iterations: MAX_ITERATIONS,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_patch_fails_cleanly() {
        let img = GreyImage::filled(20, 20, 100).unwrap();
        for m in [RefineMethod::GradientOrthogonality, RefineMethod::SaddleFit] {
            assert!(refine(&img, 10.0, 10.0, 4.0, m).is_none());
            assert!(refine(&img, f64::NAN, 10.0, 4.0, m).is_none());
        }
    }
}
