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
//! ## Randomness
//! Row `v` draws its `z` in pixel order from `ChaCha8Rng::seed_from_u64(seed)` on stream `v`
//! (`rand_distr::StandardNormal`, a ziggurat), so the image does not depend on the number of threads.

use lusar_camera::CameraModel;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::Result;
use crate::frame::GreyFrame;
use crate::render::camera::Exposure;
use crate::render::radiance::Radiance;
use crate::render::threads::for_each_row_chunk;

/// Smallest in-focus σ (px) that is applied: below it the kernel is a delta to 8-bit precision.
const MIN_BLUR_SIGMA_PX: f64 = 0.05;
/// The Gaussian kernel's reach in σ.
const BLUR_REACH_SIGMA: f64 = 3.0;
/// Largest `ρ²` of the vignetting model (the image corners are at 1).
const VIGNETTING_RHO2_CAP: f64 = 1.5;

/// The vignetting factor `V(u, v)` of a camera.
#[derive(Clone, Copy, Debug)]
struct Vignetting {
    cx: f64,
    cy: f64,
    inv_half_diag2: f64,
    strength: f64,
}

impl Vignetting {
    fn new(camera: &CameraModel, strength: f64) -> Self {
        let (w, h) = (f64::from(camera.width()), f64::from(camera.height()));
        Self {
            cx: camera.cx(),
            cy: camera.cy(),
            inv_half_diag2: 1.0 / (0.25 * (w * w + h * h)),
            strength,
        }
    }

    /// `V(u, v)` as `f32`.
    #[inline]
    fn at(&self, u: usize, v: usize) -> f32 {
        if !(self.strength > 0.0) {
            return 1.0;
        }
        let (du, dv) = (u as f64 - self.cx, v as f64 - self.cy);
        let r2 = (du * du + dv * dv) * self.inv_half_diag2;
        (1.0 - self.strength * r2.min(VIGNETTING_RHO2_CAP)) as f32
    }
}

/// The normalised Gaussian kernel of `sigma` (px), `2r + 1` taps; `None` below [`MIN_BLUR_SIGMA_PX`].
fn kernel(sigma: f64) -> Option<Vec<f32>> {
    if !(sigma > MIN_BLUR_SIGMA_PX) {
        return None;
    }
    let radius = (BLUR_REACH_SIGMA * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let s: f32 = k.iter().sum();
    k.iter_mut().for_each(|x| *x /= s);
    Some(k)
}

/// `G_σ * (V · s₀)` over a rectangle: the expected signal where it differs from `V · background`.
#[derive(Debug)]
struct Blurred {
    rect: [usize; 4],
    data: Vec<f32>,
}

impl Blurred {
    /// The region's row `v`, if inside.
    #[inline]
    fn row(&self, v: usize) -> Option<&[f32]> {
        let [u0, u1, v0, v1] = self.rect;
        let w = u1 - u0;
        (v >= v0 && v < v1).then(|| &self.data[(v - v0) * w..(v - v0 + 1) * w])
    }
}

/// Vignetting and blur over the radiance's region widened by the kernel's radius.
fn blurred(rad: &Radiance, vig: &Vignetting, sigma: f64) -> Result<Blurred> {
    let (w, h) = (rad.width(), rad.height());
    let [u0, u1, v0, v1] = rad.region();
    if u0 >= u1 || v0 >= v1 {
        return Ok(Blurred {
            rect: [0, 0, 0, 0],
            data: vec![],
        });
    }
    let Some(k) = kernel(sigma) else {
        let data = (v0..v1)
            .flat_map(|v| (u0..u1).map(move |u| (u, v)))
            .map(|(u, v)| rad.at(u, v) * vig.at(u, v))
            .collect();
        return Ok(Blurred {
            rect: [u0, u1, v0, v1],
            data,
        });
    };
    let r = k.len() / 2;
    // Output rectangle: the region widened by r; input: widened by 2r (both inside the image).
    let widen = |a: usize, b: usize, by: usize, hi: usize| (a.saturating_sub(by), (b + by).min(hi));
    let (ou0, ou1) = widen(u0, u1, r, w);
    let (ov0, ov1) = widen(v0, v1, r, h);
    let (iu0, iu1) = widen(u0, u1, 2 * r, w);
    let (iv0, iv1) = widen(v0, v1, 2 * r, h);
    let ow = ou1 - ou0;
    // V · s₀ over the input rectangle, row by row, blurred along x into the output columns.
    let mut tmp = vec![0f32; ow * (iv1 - iv0)];
    let mut rows: Vec<&mut [f32]> = tmp.chunks_mut(ow).collect();
    for_each_row_chunk(&mut rows, |jj, out| {
        let v = iv0 + jj;
        let line: Vec<f32> = (iu0..iu1).map(|u| rad.at(u, v) * vig.at(u, v)).collect();
        for (o, u) in out.iter_mut().zip(ou0..ou1) {
            let mut acc = 0f32;
            for (t, kt) in k.iter().enumerate() {
                // Clamped to the image, which the input rectangle covers wherever it reaches the edge.
                let uu = (u + t).saturating_sub(r).min(w - 1);
                acc += kt * line[uu - iu0];
            }
            *o = acc;
        }
        Ok(())
    })?;
    // Along y.
    let oh = ov1 - ov0;
    let mut data = vec![0f32; ow * oh];
    let tmp = &tmp;
    let mut rows: Vec<&mut [f32]> = data.chunks_mut(ow).collect();
    for_each_row_chunk(&mut rows, |jj, out| {
        let v = ov0 + jj;
        for (t, kt) in k.iter().enumerate() {
            let vv = (v + t).saturating_sub(r).min(h - 1);
            let src = &tmp[(vv - iv0) * ow..(vv - iv0 + 1) * ow];
            for (o, s) in out.iter_mut().zip(src) {
                *o += kt * s;
            }
        }
        Ok(())
    })?;
    Ok(Blurred {
        rect: [ou0, ou1, ov0, ov1],
        data,
    })
}

/// `round(x)` clamped to 0..=255 (half away from zero, as `f64::round`, for the non-negative values left after
/// the clamp).
#[inline]
fn quantise(x: f64) -> u8 {
    (x.clamp(0.0, 255.0) + 0.5) as u8
}

/// Applies vignetting, blur, noise and quantisation to `rad` (see the module doc); `seed` drives the noise.
pub fn expose(
    rad: &Radiance,
    camera: &CameraModel,
    exposure: &Exposure,
    seed: u64,
) -> Result<GreyFrame> {
    let (w, h) = (rad.width(), rad.height());
    let vig = Vignetting::new(camera, exposure.vignetting);
    let signal = blurred(rad, &vig, exposure.optical_blur_px)?;
    let gain = exposure.full_well_e / 255.0;
    let inv_gain = 1.0 / gain;
    let read_var = (exposure.read_noise_e / gain).powi(2);
    let bg = rad.background();
    let mut data = vec![0u8; w * h];
    let mut rows: Vec<&mut [u8]> = data.chunks_mut(w).collect();
    for_each_row_chunk(&mut rows, |v, out| {
        let [su0, su1, ..] = signal.rect;
        let row = signal.row(v);
        let expected = |u: usize| -> f64 {
            let s = match row {
                Some(r) if u >= su0 && u < su1 => r[u - su0],
                _ => bg * vig.at(u, v),
            };
            f64::from(s).max(0.0)
        };
        if exposure.noise {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(v as u64);
            for (u, o) in out.iter_mut().enumerate() {
                let s = expected(u);
                let z: f64 = StandardNormal.sample(&mut rng);
                *o = quantise(s + z * (s * inv_gain + read_var).sqrt());
            }
        } else {
            for (u, o) in out.iter_mut().enumerate() {
                *o = quantise(expected(u));
            }
        }
        Ok(())
    })?;
    GreyFrame::new(w as u32, h as u32, data)
}
