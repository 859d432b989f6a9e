//! Writing OpenCV FileStorage YAML (`%YAML:1.0`, `!!opencv-matrix`) with an emitter of our own.
//!
//! A camera file holds `image_width`, `image_height`, `camera_matrix` (3x3), `distortion_coefficients` (1x5,
//! `k1 k2 p1 p2 k3`) as OpenCV's `calibration.cpp` sample writes them, then what is known of the fit:
//! `avg_reprojection_error`, `nr_of_frames`, `nr_of_points`, `intrinsic_sigmas` (1x10, Bouguet order: **not** the
//! order of OpenCV's `stdDeviationsIntrinsics`, which has no skew), `intrinsic_covariance` (10x10), `provenance`.
//! A rig file holds the names `stereo_calib.cpp` writes: `M1 D1 M2 D2 R T E F` (and `R1 R2 P1 P2 Q` when the rig
//! has a rectification, with `rectified_tx`), plus the same statistics per camera with suffixes `1`/`2`,
//! `pose_sigmas` (1x6) and `pose_covariance` (6x6) of `[rx, ry, rz, tx, ty, tz]`.
//!
//! Numbers are written as Rust's shortest round-trip text (`{:?}`: `532.8`, `-1e-5`), which YAML's core schema and
//! OpenCV's parser (strtod) both read back to the same `f64`. Strings are double-quoted with `\\` and `\"` escaped
//! and line breaks written as `\n`.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::SMatrix;

use super::atomic::write_atomic;
use super::matrix::row_major;
use super::record::{CalibratedCamera, CalibratedRig};
use crate::error::Result;

/// Builds the text of a FileStorage YAML file.
#[derive(Debug)]
struct Emitter {
    out: String,
}

/// Values per line in a matrix's `data` (OpenCV writes 4 per line too).
const VALUES_PER_LINE: usize = 4;

fn real(v: f64) -> String {
    // Validated finite before writing; `{:?}` is the shortest text that reads back to the same bits.
    format!("{v:?}")
}

fn quoted(s: &str) -> String {
    let mut q = String::with_capacity(s.len() + 2);
    q.push('"');
    for ch in s.chars() {
        match ch {
            '\\' => q.push_str("\\\\"),
            '"' => q.push_str("\\\""),
            '\n' => q.push_str("\\n"),
            '\r' => q.push_str("\\r"),
            '\t' => q.push_str("\\t"),
            c if c.is_control() => q.push(' '),
            c => q.push(c),
        }
    }
    q.push('"');
    q
}

impl Emitter {
    fn new() -> Self {
        Emitter {
            out: "%YAML:1.0\n---\n".to_string(),
        }
    }

    fn int(&mut self, key: &str, v: impl std::fmt::Display) {
        let _ = writeln!(self.out, "{key}: {v}");
    }

    fn real(&mut self, key: &str, v: f64) {
        let _ = writeln!(self.out, "{key}: {}", real(v));
    }

    fn string(&mut self, key: &str, s: &str) {
        let _ = writeln!(self.out, "{key}: {}", quoted(s));
    }

    fn matrix<const R: usize, const C: usize>(&mut self, key: &str, m: &SMatrix<f64, R, C>) {
        self.data(key, R, C, &row_major(m));
    }

    fn data(&mut self, key: &str, rows: usize, cols: usize, data: &[f64]) {
        let _ = writeln!(
            self.out,
            "{key}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d"
        );
        let lines: Vec<String> = data
            .chunks(VALUES_PER_LINE)
            .map(|c| c.iter().map(|v| real(*v)).collect::<Vec<_>>().join(", "))
            .collect();
        let _ = writeln!(self.out, "   data: [ {} ]", lines.join(",\n       "));
    }

    fn optional_stats(&mut self, c: &CalibratedCamera, suffix: &str) {
        if let Some(v) = c.rms_px {
            self.real(&format!("avg_reprojection_error{suffix}"), v);
        }
        if let Some(v) = c.num_views {
            self.int(&format!("nr_of_frames{suffix}"), v);
        }
        if let Some(v) = c.num_points {
            self.int(&format!("nr_of_points{suffix}"), v);
        }
        if let Some(s) = &c.intrinsic_sigmas {
            self.matrix(&format!("intrinsic_sigmas{suffix}"), &s.transpose());
        }
        if let Some(m) = &c.intrinsic_covariance {
            self.matrix(&format!("intrinsic_covariance{suffix}"), m);
        }
        if !c.provenance.is_empty() {
            self.string(&format!("provenance{suffix}"), &c.provenance);
        }
    }
}

impl CalibratedCamera {
    /// The camera as OpenCV FileStorage YAML text (see [`crate::formats::opencv_writer`]).
    pub fn to_opencv_yaml_string(&self) -> Result<String> {
        self.validate()?;
        let m = &self.model;
        let mut e = Emitter::new();
        e.int("image_width", m.width());
        e.int("image_height", m.height());
        e.matrix("camera_matrix", &m.k_matrix());
        e.data("distortion_coefficients", 1, 5, &m.distortion().to_array());
        e.optional_stats(self, "");
        Ok(e.out)
    }

    /// Writes the camera as an OpenCV FileStorage YAML file, atomically; never replaces a file unless `overwrite`.
    pub fn write_opencv_yaml(&self, path: impl AsRef<Path>, overwrite: bool) -> Result<()> {
        write_atomic(
            path.as_ref(),
            self.to_opencv_yaml_string()?.as_bytes(),
            overwrite,
        )
    }
}

impl CalibratedRig {
    /// The rig as OpenCV FileStorage YAML text (see [`crate::formats::opencv_writer`]). Both cameras must have the
    /// same image size (the format holds one).
    pub fn to_opencv_yaml_string(&self) -> Result<String> {
        self.validate()?;
        let (l, r) = (&self.left.model, &self.right.model);
        if (l.width(), l.height()) != (r.width(), r.height()) {
            return Err(crate::CameraError::InvalidImageSize {
                width: r.width(),
                height: r.height(),
            });
        }
        let rig = self.stereo_rig()?;
        let mut e = Emitter::new();
        e.int("image_width", l.width());
        e.int("image_height", l.height());
        e.matrix("M1", &l.k_matrix());
        e.data("D1", 1, 5, &l.distortion().to_array());
        e.matrix("M2", &r.k_matrix());
        e.data("D2", 1, 5, &r.distortion().to_array());
        e.matrix(
            "R",
            self.right_from_left.rotation.to_rotation_matrix().matrix(),
        );
        e.matrix("T", &self.right_from_left.translation.vector);
        e.matrix("E", &rig.essential());
        e.matrix("F", &rig.fundamental());
        if let Some(x) = &self.rectification {
            e.matrix("R1", x.rectified_from_left.matrix());
            e.matrix("R2", x.rectified_from_right.matrix());
            e.matrix("P1", &x.p1);
            e.matrix("P2", &x.p2);
            e.matrix("Q", &x.q);
            e.real("rectified_tx", x.rectified_tx);
        }
        if let Some(v) = self.rms_px {
            e.real("avg_reprojection_error", v);
        }
        if let Some(v) = self.num_views {
            e.int("nr_of_frames", v);
        }
        if let Some(s) = &self.pose_sigmas {
            e.matrix("pose_sigmas", &s.transpose());
        }
        if let Some(m) = &self.pose_covariance {
            e.matrix("pose_covariance", m);
        }
        if !self.provenance.is_empty() {
            e.string("provenance", &self.provenance);
        }
        e.optional_stats(&self.left, "1");
        e.optional_stats(&self.right, "2");
        Ok(e.out)
    }

    /// Writes the rig as an OpenCV FileStorage YAML file, atomically; never replaces a file unless `overwrite`.
    pub fn write_opencv_yaml(&self, path: impl AsRef<Path>, overwrite: bool) -> Result<()> {
        write_atomic(
            path.as_ref(),
            self.to_opencv_yaml_string()?.as_bytes(),
            overwrite,
        )
    }
}
