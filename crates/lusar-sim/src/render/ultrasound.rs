//! The ultrasound renderer: B-mode frames of the N-wire phantom and the pinhead.
//!
//! ## Geometry
//! The image frame (`docs/conventions.md`): x along the array (columns), y down into the tissue (rows), z = x × y,
//! in mm; pixel `(i, j)` is at `(i sx, j sy, 0)`. [`probe_from_image`] places it in the probe frame: nominally
//! image x = probe x, image y = probe z (the beam), the first pixel's centre half a pixel inside the array's end,
//! then the mounting error `probe_from_image = (offset, R_xyz(mount)) · nominal`.
//!
//! ## Echo model
//! The beam is a slab: its elevation profile is a Gaussian `w(z)` of FWHM `elevation_fwhm`. A wire (a line in the
//! image frame) is sampled at elevations `z_k` across `±1.5` FWHM; each sample at `(x_k, y_k)` adds a coherent
//! echo `A w(z_k) exp(−α d) P(x − x_k, y − y_k)` with the point-spread function `P` a Gaussian of the axial and
//! lateral FWHMs, `α` the uncompensated round-trip attenuation at depth `d`. The pinhead (a sphere) echoes from its
//! upper surface: for lateral and elevation samples over its disc the surface point facing the transducer at depth
//! `y_c − sqrt(R² − dx² − dz²)` adds `A w(z) cos^m θ`, `θ` the angle of the surface normal from the beam. Speckle is
//! a complex Gaussian scatterer field convolved with `P` (a fully developed, Rayleigh envelope with the PSF's
//! grain), at `speckle_db` below a wire echo, with electronic noise on top. The envelope is log-compressed over
//! `dynamic_range_db` to 8 bits (a wire echo's peak near 255).
//!
//! The true echo position of a wire is where it crosses the plane `z = 0` (the slab's centre): the elevation
//! profile is symmetric, so the echo's centroid is there for a straight wire.

use lusar_geometry::rotation::{EulerOrder, rotation_from_euler};
use lusar_ultrasound::config::PhantomDefinition;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::apparatus::Transducer;
use crate::error::Result;
use crate::frame::GreyFrame;
use crate::render::threads::for_each_row_chunk;

/// FWHM of a Gaussian over its standard deviation: `2 sqrt(2 ln 2)`.
const FWHM_PER_SIGMA: f64 = 2.354_820_045_030_949;
/// Elevation samples across the slab per wire.
const ELEVATION_SAMPLES: usize = 13;
/// The slab is sampled over ±this many FWHMs.
const SLAB_HALF_WIDTH_FWHM: f64 = 1.5;
/// Lateral sampling step over the pinhead's disc (mm).
const PINHEAD_STEP_MM: f64 = 0.04;
/// The PSF is evaluated out to this many standard deviations.
const PSF_REACH_SIGMA: f64 = 3.5;
/// Amplitude of a wire echo (the reference of the dB levels).
const WIRE_AMPLITUDE: f64 = 1.0;
/// Amplitude of the pinhead's specular echo at normal incidence, relative to a wire: a 2.5 mm plastic sphere
/// reflects more than a 0.3 mm wire.
const PINHEAD_AMPLITUDE: f64 = 1.5;

/// `probe_from_image` of a transducer (see the module doc).
pub fn probe_from_image(t: &Transducer) -> Isometry3<f64> {
    let nominal_rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        Vector3::x(),
        Vector3::z(),
        -Vector3::y(),
    ]));
    let nominal = Isometry3::from_parts(
        Translation3::new(
            -t.width_mm / 2.0 + t.spacing_mm[0] / 2.0,
            0.0,
            t.spacing_mm[1] / 2.0,
        ),
        UnitQuaternion::from_rotation_matrix(&nominal_rot),
    );
    let mount = Isometry3::from_parts(
        Translation3::from(Vector3::from(t.mount_offset_mm)),
        UnitQuaternion::from_rotation_matrix(&rotation_from_euler(
            EulerOrder::Xyz,
            t.mount_rotation_deg.map(f64::to_radians),
        )),
    );
    mount * nominal
}

/// Where one wire crosses the image plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WireCrossing {
    /// Pattern index (phantom definition order).
    pub(crate) pattern: usize,
    /// Wire index in the pattern (0 = wire 1).
    pub(crate) wire: usize,
    /// The crossing in the image frame (mm; z = 0).
    pub(crate) image_mm: [f64; 2],
    /// The crossing in pixels (`x / sx`, `y / sy`).
    pub(crate) px: [f64; 2],
    /// The crossing in the phantom frame (mm).
    pub(crate) phantom_mm: [f64; 3],
}

/// The crossings of every wire with the plane `z = 0` of the image (wires parallel to the plane are skipped).
pub(crate) fn wire_crossings(
    phantom: &PhantomDefinition,
    image_from_phantom: &Isometry3<f64>,
    t: &Transducer,
) -> Vec<WireCrossing> {
    let mut out = Vec::new();
    for (pi, p) in phantom.patterns.iter().enumerate() {
        for (wi, w) in p.wires.iter().enumerate() {
            let a = image_from_phantom * w.front;
            let b = image_from_phantom * w.back;
            let dz = b.z - a.z;
            if dz.abs() < 1e-12 {
                continue;
            }
            let s = -a.z / dz;
            let q = a + (b - a) * s;
            let ph = w.front + (w.back - w.front) * s;
            out.push(WireCrossing {
                pattern: pi,
                wire: wi,
                image_mm: [q.x, q.y],
                px: [q.x / t.spacing_mm[0], q.y / t.spacing_mm[1]],
                phantom_mm: [ph.x, ph.y, ph.z],
            });
        }
    }
    out
}

/// What an ultrasound frame shows: the wires and the pinhead, in the image frame.
#[derive(Clone, Debug)]
pub struct UsScene<'a> {
    /// The phantom.
    pub phantom: &'a PhantomDefinition,
    /// Maps phantom coordinates to the image frame.
    pub image_from_phantom: Isometry3<f64>,
    /// Pinhead centre (phantom frame) and radius (mm), if present.
    pub pinhead: Option<(Point3<f64>, f64)>,
}

struct Psf {
    sx: f64,
    sy: f64,
    sig_x: f64,
    sig_y: f64,
    w: usize,
    h: usize,
}

impl Psf {
    /// Adds `amp · P(x − x0, y − y0)` (mm) to the real field.
    fn splat(&self, field: &mut [f64], x0: f64, y0: f64, amp: f64) {
        let (cx, cy) = (x0 / self.sx, y0 / self.sy);
        let rx = PSF_REACH_SIGMA * self.sig_x / self.sx;
        let ry = PSF_REACH_SIGMA * self.sig_y / self.sy;
        let (i0, i1) = ((cx - rx).floor().max(0.0), (cx + rx).ceil());
        let (j0, j1) = ((cy - ry).floor().max(0.0), (cy + ry).ceil());
        if i1 < 0.0 || j1 < 0.0 || i0 >= self.w as f64 || j0 >= self.h as f64 {
            return;
        }
        let (i0, i1) = (i0 as usize, (i1 as usize).min(self.w - 1));
        let (j0, j1) = (j0 as usize, (j1 as usize).min(self.h - 1));
        for j in j0..=j1 {
            let dy = (j as f64 - cy) * self.sy / self.sig_y;
            let gy = (-0.5 * dy * dy).exp();
            for i in i0..=i1 {
                let dx = (i as f64 - cx) * self.sx / self.sig_x;
                field[j * self.w + i] += amp * gy * (-0.5 * dx * dx).exp();
            }
        }
    }
}

/// Separable convolution of a field with a Gaussian of `sigma_px` per axis (edges clamped).
fn convolve(field: &mut [f64], w: usize, h: usize, sigma_px: [f64; 2]) -> Result<()> {
    let kernel = |s: f64| -> Vec<f64> {
        let r = (PSF_REACH_SIGMA * s).ceil() as isize;
        (-r..=r)
            .map(|i| (-0.5 * (i as f64 / s).powi(2)).exp())
            .collect()
    };
    let (kx, ky) = (kernel(sigma_px[0]), kernel(sigma_px[1]));
    let (rx, ry) = (kx.len() / 2, ky.len() / 2);
    // Along x, each row through a line padded with its edge values (the clamp), in parallel.
    let mut tmp = vec![0.0; w * h];
    {
        let field = &*field;
        let mut rows: Vec<&mut [f64]> = tmp.chunks_mut(w).collect();
        for_each_row_chunk(&mut rows, |y, out| {
            let row = &field[y * w..(y + 1) * w];
            let line: Vec<f64> = (0..w + 2 * rx)
                .map(|i| row[i.saturating_sub(rx).min(w - 1)])
                .collect();
            for (x, o) in out.iter_mut().enumerate() {
                let mut a = 0.0;
                for (c, v) in kx.iter().zip(&line[x..x + kx.len()]) {
                    a += c * v;
                }
                *o = a;
            }
            Ok(())
        })?;
    }
    // Along y: every output row accumulates the kernel's rows in order (the sums of the clamped loop, term by term).
    let tmp = &tmp;
    let mut rows: Vec<&mut [f64]> = field.chunks_mut(w).collect();
    for_each_row_chunk(&mut rows, |y, out| {
        out.iter_mut().for_each(|o| *o = 0.0);
        for (k, c) in ky.iter().enumerate() {
            let yy = (y + k).saturating_sub(ry).min(h - 1);
            for (o, v) in out.iter_mut().zip(&tmp[yy * w..(yy + 1) * w]) {
                *o += c * v;
            }
        }
        Ok(())
    })
}

/// Renders one B-mode frame (see the module doc); `seed` drives speckle and noise.
pub fn render_us(t: &Transducer, scene: &UsScene<'_>, seed: u64) -> Result<GreyFrame> {
    let [w, h] = t.image_size();
    let (sx, sy) = (t.spacing_mm[0], t.spacing_mm[1]);
    let psf = Psf {
        sx,
        sy,
        sig_x: t.lateral_fwhm_mm / FWHM_PER_SIGMA,
        sig_y: t.axial_fwhm_mm / FWHM_PER_SIGMA,
        w,
        h,
    };
    let sig_z = t.elevation_fwhm_mm / FWHM_PER_SIGMA;
    // Uncompensated round-trip attenuation (amplitude, per mm of depth).
    let alpha = t.attenuation_db_cm_mhz * t.frequency_mhz / 10.0
        * 2.0
        * (1.0 - t.tgc_fraction)
        * std::f64::consts::LN_10
        / 20.0;
    let atten = |y: f64| (-alpha * y.max(0.0)).exp();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Speckle: complex white scatterers convolved with the PSF (normalised to unit mean power), scaled.
    let mut re = vec![0.0; w * h];
    let mut im = vec![0.0; w * h];
    for v in re.iter_mut().chain(im.iter_mut()) {
        *v = StandardNormal.sample(&mut rng);
    }
    let sig_px = [psf.sig_x / sx, psf.sig_y / sy];
    convolve(&mut re, w, h, sig_px)?;
    convolve(&mut im, w, h, sig_px)?;
    let power: f64 = re.iter().zip(&im).map(|(a, b)| a * a + b * b).sum::<f64>() / (w * h) as f64;
    let speckle = 10f64.powf(t.speckle_db / 20.0) / power.max(1e-300).sqrt();
    for j in 0..h {
        let a = speckle * atten(j as f64 * sy);
        for i in 0..w {
            re[j * w + i] *= a;
            im[j * w + i] *= a;
        }
    }
    // Wires.
    let zs: Vec<f64> = (0..ELEVATION_SAMPLES)
        .map(|k| {
            (k as f64 / (ELEVATION_SAMPLES - 1) as f64 - 0.5)
                * 2.0
                * SLAB_HALF_WIDTH_FWHM
                * t.elevation_fwhm_mm
        })
        .collect();
    let wz = |z: f64| (-0.5 * (z / sig_z).powi(2)).exp();
    let norm: f64 = zs.iter().map(|&z| wz(z)).sum();
    for p in &scene.phantom.patterns {
        for wire in &p.wires {
            let a = scene.image_from_phantom * wire.front;
            let b = scene.image_from_phantom * wire.back;
            let dz = b.z - a.z;
            if dz.abs() < 1e-12 {
                continue;
            }
            for &z in &zs {
                let s = (z - a.z) / dz;
                if !(0.0..=1.0).contains(&s) {
                    continue;
                }
                let q = a + (b - a) * s;
                let amp = WIRE_AMPLITUDE * wz(z) / norm * atten(q.y);
                psf.splat(&mut re, q.x, q.y, amp);
            }
        }
    }
    // Pinhead: specular echoes from the upper surface, summed over the sphere's disc.
    if let Some((c, r)) = scene.pinhead {
        let c = scene.image_from_phantom * c;
        let n = (2.0 * r / PINHEAD_STEP_MM).ceil() as usize;
        let mut samples = Vec::new();
        for &z in &zs {
            let dz = z - c.z;
            if dz.abs() >= r {
                continue;
            }
            for k in 0..=n {
                let dx = -r + k as f64 * PINHEAD_STEP_MM;
                let rho2 = dx * dx + dz * dz;
                if rho2 >= r * r {
                    continue;
                }
                let depth = c.y - (r * r - rho2).sqrt();
                let cos = (c.y - depth) / r;
                samples.push((c.x + dx, depth, wz(z) * cos.powf(t.specular_exponent)));
            }
        }
        // Normalised so that a flat reflector under the whole PSF would echo PINHEAD_AMPLITUDE.
        let per_mm = PINHEAD_STEP_MM / (psf.sig_x * (2.0 * std::f64::consts::PI).sqrt());
        for (x, y, wgt) in samples {
            psf.splat(
                &mut re,
                x,
                y,
                PINHEAD_AMPLITUDE * wgt / norm * per_mm * atten(y),
            );
        }
    }
    // Envelope, noise, log compression.
    let noise = 10f64.powf(t.noise_db / 20.0);
    let dr = t.dynamic_range_db;
    let mut data = vec![0u8; w * h];
    for (k, px) in data.iter_mut().enumerate() {
        let nr: f64 = StandardNormal.sample(&mut rng);
        let ni: f64 = StandardNormal.sample(&mut rng);
        let env = (re[k] + noise * nr).hypot(im[k] + noise * ni);
        let db = 20.0 * env.max(1e-12).log10();
        *px = (255.0 * (db + dr) / dr).round().clamp(0.0, 255.0) as u8;
    }
    GreyFrame::new(w as u32, h as u32, data)
}
