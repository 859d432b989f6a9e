//! The second stage of a camera render: vignetting, the in-focus point-spread function, sensor noise, 8 bits.
//!
//! ## Model
//! With `s₀(u, v)` the [`Radiance`], the expected signal is `s = G_σ * (V · s₀)`: vignetting `V = 1 − v ρ²`
//! (`ρ` the distance from the principal point over the half diagonal, `ρ²` capped at 1.5), then a Gaussian of
//! `σ = optical_blur_px` (separable, truncated at 3σ, edges clamped). The recorded value is
//! `round(s + z · sqrt(s / g + (read / g)²))` clamped to 0..255, `z` standard normal, `g = full_well / 255`
//! electrons per grey level: shot noise (Poisson, in its Gaussian limit, which at 8000 e- full well is within
//! 0.1 grey level of it) plus read noise.
//!
//! ## Where the work is done
//! Beyond the radiance's cast region `s₀` is the constant background, so `V · s₀` is a quadratic whose blur is
//! itself to within `σ² v b / ρ_max²` (< 1e-5 grey levels for the paper's cameras; clamping at the image edge
//! adds at most `~σ |∇(V b)|`, < 0.05 grey levels, under the noise's 1.3): the blur is computed only over the
//! region widened by the kernel, and the plain `V · background` is used beyond it. Noise covers every pixel.
//!
//! ## Interlaced fields
//! With `field_jitter_px = σ_f > 0` each of the two interlaced fields (even rows, odd rows) is displaced along x by
//! its own `δ_f = σ_f · z_f` before noise: `s'(u, v) = s(u − δ_{v mod 2}, v)`, linearly interpolated (edges
//! clamped). This is the frame grabber's horizontal sync jitter of analog (NTSC) video: each field is sampled
//! from its own line-sync timing, so the whole field moves by a fraction of a pixel, along the rows, which for a
//! side-by-side stereo rig is the disparity direction. `z_f` is drawn from stream `height + f` of the same seed as
//! the rows' noise keys, so the offsets depend only on `(seed, f)`.
//!
//! ## Randomness
//! Row `v` takes a 64-bit key from `ChaCha8Rng::seed_from_u64(seed)` on stream `v`; pixel `u`'s `z` is
//! the `normal` module's draw `u` of that key (a counter-based SplitMix64 word through a tabulated inverse normal
//! CDF, within 0.03 grey levels of the exact quantile), so a pixel's noise depends only on `(seed, v, u)`, never
//! on the number of threads.
//!
//! ## Passes
//! Two row-parallel passes: `V · s₀` blurred along x over the widened region (each input row padded by clamping
//! once, then a straight convolution), then for every image row the blur along y (inside the region), the
//! vignetted background (outside it), noise and rounding, in one sweep over a row buffer.

use lusar_camera::CameraModel;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::Result;
use crate::frame::GreyFrame;
use crate::render::camera::Exposure;
use crate::render::normal::{NormalTable, word};
use crate::render::radiance::Radiance;
use crate::render::threads::for_each_row_chunk;

/// Smallest in-focus σ (px) that is applied: below it the kernel is a delta to 8-bit precision.
const MIN_BLUR_SIGMA_PX: f64 = 0.05;
/// The Gaussian kernel's reach in σ.
const BLUR_REACH_SIGMA: f64 = 3.0;
/// Largest `ρ²` of the vignetting model (the image corners are at 1).
const VIGNETTING_RHO2_CAP: f64 = 1.5;

/// The vignetting factor `V(u, v) = 1 − v min(ρ², cap)` of a camera, with `ρ²`'s column term per column.
#[derive(Clone, Debug)]
struct Vignetting {
    cy: f64,
    inv_half_diag2: f64,
    strength: f64,
    /// `(u − cx)² / half_diag²` per column.
    col: Vec<f64>,
}

impl Vignetting {
    fn new(camera: &CameraModel, strength: f64, width: usize) -> Self {
        let (w, h) = (f64::from(camera.width()), f64::from(camera.height()));
        let inv_half_diag2 = 1.0 / (0.25 * (w * w + h * h));
        let cx = camera.cx();
        Self {
            cy: camera.cy(),
            inv_half_diag2,
            strength,
            col: (0..width)
                .map(|u| {
                    let du = u as f64 - cx;
                    du * du * inv_half_diag2
                })
                .collect(),
        }
    }

    /// `V(u, v)` for `u` in `us` (columns of the image), times `x[k]`, written to `out[k]`.
    #[inline]
    fn apply(
        &self,
        v: usize,
        us: std::ops::Range<usize>,
        x: impl Iterator<Item = f32>,
        out: &mut [f32],
    ) {
        if !(self.strength > 0.0) {
            out.iter_mut().zip(x).for_each(|(o, x)| *o = x);
            return;
        }
        let dv = v as f64 - self.cy;
        let row = dv * dv * self.inv_half_diag2;
        for ((o, c), x) in out.iter_mut().zip(&self.col[us]).zip(x) {
            *o = x * (1.0 - self.strength * (c + row).min(VIGNETTING_RHO2_CAP)) as f32;
        }
    }
}

/// The normalised Gaussian kernel of `sigma` (px), `2r + 1` taps; the identity `[1]` below [`MIN_BLUR_SIGMA_PX`].
fn kernel(sigma: f64) -> Vec<f32> {
    if !(sigma > MIN_BLUR_SIGMA_PX) {
        return vec![1.0];
    }
    let radius = (BLUR_REACH_SIGMA * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let s: f32 = k.iter().sum();
    k.iter_mut().for_each(|x| *x /= s);
    k
}

/// `V · s₀` blurred along x over the region widened by the kernel's radius `r` (columns) and by `2r` (rows, the
/// input of the blur along y); the blur along y is done row by row in [`expose`].
#[derive(Debug)]
struct RowBlurred {
    /// Output columns `u0..u1` (the region widened by `r`).
    cols: [usize; 2],
    /// Output rows `v0..v1` (widened by `r`).
    rows: [usize; 2],
    /// First row held in `data` (the region widened by `2r`).
    first: usize,
    /// Rows `first..` of width `u1 − u0`.
    data: Vec<f32>,
    kernel: Vec<f32>,
}

impl RowBlurred {
    /// The blur along y of row `v` (inside `rows`) written into `out` (width `u1 − u0`).
    #[inline]
    fn column_blur(&self, v: usize, height: usize, out: &mut [f32]) {
        let ow = self.cols[1] - self.cols[0];
        let r = self.kernel.len() / 2;
        out.iter_mut().for_each(|o| *o = 0.0);
        for (t, kt) in self.kernel.iter().enumerate() {
            // Clamped to the image, which the held rows cover wherever they reach its edge.
            let vv = (v + t).saturating_sub(r).min(height - 1);
            let src = &self.data[(vv - self.first) * ow..(vv - self.first + 1) * ow];
            for (o, s) in out.iter_mut().zip(src) {
                *o += kt * s;
            }
        }
    }
}

/// Vignetting and the blur along x over the radiance's region (see [`RowBlurred`]); `None` for an empty region.
fn blur_rows(rad: &Radiance, vig: &Vignetting, sigma: f64) -> Result<Option<RowBlurred>> {
    let (w, h) = (rad.width(), rad.height());
    let [u0, u1, v0, v1] = rad.region();
    if u0 >= u1 || v0 >= v1 {
        return Ok(None);
    }
    let kernel = kernel(sigma);
    let r = kernel.len() / 2;
    let widen = |a: usize, b: usize, by: usize, hi: usize| (a.saturating_sub(by), (b + by).min(hi));
    let (ou0, ou1) = widen(u0, u1, r, w);
    let (ov0, ov1) = widen(v0, v1, r, h);
    let (iv0, iv1) = widen(v0, v1, 2 * r, h);
    let ow = ou1 - ou0;
    let bg = rad.background();
    let mut data = vec![0f32; ow * (iv1 - iv0)];
    let mut rows: Vec<&mut [f32]> = data.chunks_mut(ow).collect();
    let k = &kernel;
    for_each_row_chunk(&mut rows, |jj, out| {
        let v = iv0 + jj;
        // The padded line: column ou0 + j − r for j in 0..ow + 2r, clamped to the image.
        // Columns lo..hi are in the image; the padding beyond repeats the edge columns.
        let (lo, hi) = (ou0.saturating_sub(r), (ou1 + r).min(w));
        let mut line = vec![0f32; ow + 2 * r];
        let inner = &mut line[lo + r - ou0..hi + r - ou0];
        let region_row = rad.region_row(v);
        let values = (lo..hi).map(|u| match region_row {
            Some(row) if u >= u0 && u < u1 => row[u - u0],
            _ => bg,
        });
        vig.apply(v, lo..hi, values, inner);
        let (first, last) = (line[lo + r - ou0], line[hi + r - ou0 - 1]);
        line[..lo + r - ou0].iter_mut().for_each(|x| *x = first);
        line[hi + r - ou0..].iter_mut().for_each(|x| *x = last);
        for (t, kt) in k.iter().enumerate() {
            for (o, x) in out.iter_mut().zip(&line[t..]) {
                *o += kt * x;
            }
        }
        Ok(())
    })?;
    Ok(Some(RowBlurred {
        cols: [ou0, ou1],
        rows: [ov0, ov1],
        first: iv0,
        data,
        kernel,
    }))
}

/// `round(x)` clamped to 0..=255 (half away from zero, as `f64::round`, for the non-negative values left after
/// the clamp).
#[inline]
fn quantise(x: f64) -> u8 {
    (x.clamp(0.0, 255.0) + 0.5) as u8
}

/// The noise key of row `v`: the first word of `ChaCha8Rng::seed_from_u64(seed)` on stream `v`.
fn row_key(seed: u64, v: usize) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(v as u64);
    rng.next_u64()
}

/// The two fields' x offsets (px, see the module doc): zero without jitter.
fn field_shifts(seed: u64, height: usize, sigma_px: f64, normal: &NormalTable) -> [f64; 2] {
    if sigma_px <= 0.0 {
        return [0.0; 2];
    }
    std::array::from_fn(|f| sigma_px * normal.z(row_key(seed, height + f)))
}

/// `s'(u) = s(u − shift)` by linear interpolation, the ends clamped (see the module doc).
fn shift_row(s: &mut [f32], shift: f64) {
    if shift == 0.0 || s.is_empty() {
        return;
    }
    let src = s.to_vec();
    let last = (src.len() - 1) as f64;
    for (u, o) in s.iter_mut().enumerate() {
        let x = (u as f64 - shift).clamp(0.0, last);
        let i = (x.floor() as usize).min(src.len() - 1);
        let j = (i + 1).min(src.len() - 1);
        let t = (x - i as f64) as f32;
        *o = src[i] * (1.0 - t) + src[j] * t;
    }
}

/// Applies vignetting, blur, noise and quantisation to `rad` (see the module doc); `seed` drives the noise.
pub fn expose(
    rad: &Radiance,
    camera: &CameraModel,
    exposure: &Exposure,
    seed: u64,
) -> Result<GreyFrame> {
    let (w, h) = (rad.width(), rad.height());
    let vig = Vignetting::new(camera, exposure.vignetting, w);
    let signal = blur_rows(rad, &vig, exposure.optical_blur_px)?;
    let gain = exposure.full_well_e / 255.0;
    let inv_gain = 1.0 / gain;
    let read_var = (exposure.read_noise_e / gain).powi(2);
    let bg = rad.background();
    let normal = NormalTable::new();
    let field_shift = field_shifts(seed, h, exposure.field_jitter_px, &normal);
    let mut data = vec![0u8; w * h];
    let mut rows: Vec<&mut [u8]> = data.chunks_mut(w).collect();
    for_each_row_chunk(&mut rows, |v, out| {
        // The expected signal of the row: blurred inside the widened region, the vignetted background beyond.
        let mut s = vec![0f32; w];
        vig.apply(v, 0..w, std::iter::repeat(bg), &mut s);
        if let Some(b) = signal
            .as_ref()
            .filter(|b| (b.rows[0]..b.rows[1]).contains(&v))
        {
            b.column_blur(v, h, &mut s[b.cols[0]..b.cols[1]]);
        }
        shift_row(&mut s, field_shift[v % 2]);
        if exposure.noise {
            let key = row_key(seed, v);
            for (u, (o, s)) in out.iter_mut().zip(&s).enumerate() {
                let s = f64::from(*s).max(0.0);
                let z = normal.z(word(key, u as u64));
                *o = quantise(s + z * (s * inv_gain + read_var).sqrt());
            }
        } else {
            for (o, s) in out.iter_mut().zip(&s) {
                *o = quantise(f64::from(*s).max(0.0));
            }
        }
        Ok(())
    })?;
    GreyFrame::new(w as u32, h as u32, data)
}
