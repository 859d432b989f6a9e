//! The apparatus as built, and the apparatus as the pipeline knows it.
//!
//! A real apparatus differs from its drawings, and the pipeline has only the drawings. Each trial draws its
//! manufacturing and setting errors once ([`ErrorModel`] holds their standard deviations; `docs/virtual-lab.md`
//! their reasons); the lab renders the built apparatus, the pipeline calibrates, tracks and registers with the
//! nominal one:
//!
//! - **the board's print scale** `ε_b ~ N(0, σ_b²)`: the boards are rendered with squares `s (1 + ε_b)` and
//!   calibrated as `s`;
//! - **the board's bow** `w ~ U(−w_max, w_max)`: the board's surface is `z = w ρ² / R²` (`lusar_sim`'s
//!   `BoardTarget::bow_mm`), calibrated as flat;
//! - **the marker's print scale** `ε_m ~ N(0, σ_m²)`: both strips (one print) are rendered with squares
//!   `s_m (1 + ε_m)` and tracked as `s_m`;
//! - **each face's placement** on its flat: the built face is
//!   `probe_from_face · T(c) · T(δ) · exp([ω]×) · T(−c)`, with `c` the strip's centre in the face frame,
//!   `δ = (δx, δy, 0)`, `δx, δy ~ N(0, σ_t²)` (the tape slid on the flat) and `ω ~ N(0, σ_ω² I₃)` (its rotation in
//!   the flat and the flat's own angle): so the pose between the two faces is off by about `√2` of either;
//! - **each wire hole**: the front and back hole of every wire moved across the wire (phantom `x` and `z`) by
//!   `N(0, σ_h²)` each; the phantom's frame stays the nominal fiducials' (a fiducial's error relative to the holes
//!   is the same as the holes' relative to it);
//! - **the refocused rig's focus setting** `z_f + Δ`, `Δ ~ N(0, σ_f²)`: the focus ring is turned by hand to the
//!   sharpest image, so each refocus lands elsewhere; the intrinsics follow the lab's focus model
//!   (`lusar_sim::RigSpec::refocused_to`). The refocused rig's board calibration and its probe recordings share the
//!   setting (it is calibrated after being refocused); only Table 3's stale rows see `Δ`;
//! - **the drift of the narrow rig's right channel** `d ~ N(0, σ_d²)` px along `x`, after its board calibration
//!   and before the probe recordings.
//!
//! Every draw has its own random stream (named by what it draws), so switching one source off leaves the others'
//! draws as they were.

use lusar_sim::{Apparatus, Lab, Models};
use lusar_ultrasound::config::PhantomDefinition;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand_distr::{Distribution, Normal};
use serde::Serialize;

use crate::error::{ExperimentError, Result};
use crate::study::config::{ErrorModel, Protocol};

/// One face's placement error, as drawn.
#[derive(Clone, Debug, Serialize)]
pub struct FacePlacement {
    /// The face.
    pub face: String,
    /// In-plane offset of the strip's centre (mm, face x and y).
    pub offset_mm: [f64; 2],
    /// Rotation about the face's x, y and z axes at the strip's centre (degrees; z is the face normal).
    pub rotation_deg: [f64; 3],
}

/// One trial's draws of the built apparatus.
#[derive(Clone, Debug, Serialize)]
pub struct BuiltDraws {
    /// Relative error of the board's print scale.
    pub board_scale_error: f64,
    /// The board's bow (mm, its outline's corners out of the plane of its centre).
    pub board_bow_mm: f64,
    /// Relative error of the marker's print scale.
    pub marker_scale_error: f64,
    /// Each face's placement.
    pub faces: Vec<FacePlacement>,
    /// RMS of the wire holes' position errors (mm, over the holes' two axes).
    pub wire_hole_rms_mm: f64,
    /// The refocused rig's focus as set (mm; its nominal setting plus the draw).
    pub refocused_focus_mm: Option<f64>,
    /// The narrow rig's right-channel drift (px).
    pub narrow_channel_drift_px: f64,
}

/// The trial's labs.
#[derive(Clone, Debug)]
pub struct Labs {
    /// The world during the board calibrations (the printed board, before the drift).
    pub boards: Lab,
    /// The world during the probe recordings (the built marker and phantom, after the drift).
    pub world: Lab,
    /// What the pipeline knows: the nominal marker, fiducials and phantom (its apparatus is the world's, for the
    /// ultrasound's and the board's settings).
    pub known: Lab,
    /// The draws.
    pub draws: BuiltDraws,
    /// The board's nominal square (mm): what the calibrations assume.
    pub nominal_square_mm: f64,
}

fn normal(name: &str, sd: f64) -> Result<Normal<f64>> {
    Normal::new(0.0, sd)
        .map_err(|e| ExperimentError::InvalidProtocol(format!("errors.{name}: {e}")))
}

/// The built marker: `nominal` with every square scaled by `1 + scale_error` and each face displaced as the module
/// doc states; the draws per face.
pub fn built_marker(
    nominal: &lusar_models::ProbeMarker,
    scale_error: f64,
    placement_sd_mm: f64,
    rotation_sd_deg: f64,
    rng: &mut impl rand::Rng,
) -> Result<(lusar_models::ProbeMarker, Vec<FacePlacement>)> {
    let t = normal("face_placement_mm", placement_sd_mm)?;
    let r = normal("face_rotation_deg", rotation_sd_deg)?;
    let mut marker = nominal.clone();
    let mut placements = Vec::new();
    for f in &mut marker.faces {
        let [len, wid] = f.size_mm();
        let c = Vector3::new(len / 2.0, wid / 2.0, 0.0);
        let offset = [t.sample(rng), t.sample(rng)];
        let rotation_deg = [r.sample(rng), r.sample(rng), r.sample(rng)];
        let omega = Vector3::from(rotation_deg.map(f64::to_radians));
        let delta = Isometry3::from_parts(
            Translation3::new(offset[0], offset[1], 0.0),
            UnitQuaternion::from_scaled_axis(omega),
        );
        // With nothing drawn the face stays exactly as drawn (the composition would round).
        if offset != [0.0; 2] || rotation_deg != [0.0; 3] {
            f.probe_from_face =
                f.probe_from_face * Translation3::from(c) * delta * Translation3::from(-c);
        }
        f.square_mm *= 1.0 + scale_error;
        placements.push(FacePlacement {
            face: f.name.clone(),
            offset_mm: offset,
            rotation_deg,
        });
    }
    Ok((marker, placements))
}

/// The built phantom: every wire's two holes moved across the wire (x and z) by `N(0, sd²)` each; the RMS of the
/// moves.
pub fn built_phantom(
    nominal: &PhantomDefinition,
    sd_mm: f64,
    rng: &mut impl rand::Rng,
) -> Result<(PhantomDefinition, f64)> {
    let h = normal("wire_hole_mm", sd_mm)?;
    let mut phantom = nominal.clone();
    let (mut sum, mut n) = (0.0, 0usize);
    for p in &mut phantom.patterns {
        for w in &mut p.wires {
            for hole in [&mut w.front, &mut w.back] {
                let (dx, dz) = (h.sample(rng), h.sample(rng));
                hole.x += dx;
                hole.z += dz;
                sum += dx * dx + dz * dz;
                n += 2;
            }
        }
    }
    let rms = if n > 0 { (sum / n as f64).sqrt() } else { 0.0 };
    Ok((phantom, rms))
}

/// The trial's labs: `apparatus` (the error model's rendered parts already applied) as built, with the draws seeded
/// by `rng(what)`.
pub fn build(
    apparatus: &Apparatus,
    errors: &ErrorModel,
    protocol: &Protocol,
    rng: &dyn Fn(&str) -> rand_chacha::ChaCha8Rng,
) -> Result<Labs> {
    let mut apparatus = apparatus.clone();
    let focus_error =
        normal("focus_setting_mm", errors.focus_setting_mm)?.sample(&mut rng("focus-setting"));
    let mut refocused_focus_mm = None;
    if let Some(r) = apparatus
        .rigs
        .iter_mut()
        .find(|r| r.name == protocol.refocused_rig)
    {
        let to = r.focus_mm + focus_error;
        *r = r.refocused_to(to).map_err(|e| {
            ExperimentError::InvalidProtocol(format!("errors.focus_setting_mm: {e}"))
        })?;
        refocused_focus_mm = Some(to);
    }
    let board_scale_error =
        normal("board_scale_sd", errors.board_scale_sd)?.sample(&mut rng("board-scale"));
    let nominal_square_mm = apparatus.board.square_mm;
    let bow = errors.board_bow_mm;
    let board_bow_mm = if bow > 0.0 {
        rand_distr::Uniform::new_inclusive(-bow, bow)
            .map_err(|e| ExperimentError::InvalidProtocol(format!("errors.board_bow_mm: {e}")))?
            .sample(&mut rng("board-bow"))
    } else {
        0.0
    };
    let mut printed = apparatus.clone();
    printed.board.square_mm *= 1.0 + board_scale_error;
    printed.board.bow_mm = board_bow_mm;
    let boards = Lab::new(printed, Models::paper())?;
    let drift = normal("channel_drift_px", errors.channel_drift_px)?.sample(&mut rng("drift"));
    let mut drifted = apparatus;
    if let Some(r) = drifted
        .rigs
        .iter_mut()
        .find(|r| r.name == protocol.narrow_rig)
    {
        r.right.cx += drift;
    }
    let known = Lab::new(drifted, Models::paper())?;
    let marker_scale_error =
        normal("marker_scale_sd", errors.marker_scale_sd)?.sample(&mut rng("marker-scale"));
    let (marker, faces) = built_marker(
        &known.models.marker,
        marker_scale_error,
        errors.face_placement_mm,
        errors.face_rotation_deg,
        &mut rng("marker-faces"),
    )?;
    let (phantom, wire_hole_rms_mm) =
        built_phantom(&known.phantom, errors.wire_hole_mm, &mut rng("wire-holes"))?;
    // The built apparatus is not re-validated as a design: a face's tape may overhang its flat by the placement
    // error, and the built wires need not meet PLUS's design rules exactly.
    let mut world = known.clone();
    world.models.marker = marker;
    world.phantom = phantom;
    Ok(Labs {
        boards,
        world,
        known,
        draws: BuiltDraws {
            board_scale_error,
            board_bow_mm,
            marker_scale_error,
            faces,
            wire_hole_rms_mm,
            refocused_focus_mm,
            narrow_channel_drift_px: drift,
        },
        nominal_square_mm,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn stream(what: &str) -> rand_chacha::ChaCha8Rng {
        rand_chacha::ChaCha8Rng::seed_from_u64(lusar_sim::lab::seed_for(7, what))
    }

    #[test]
    fn with_no_error_the_world_is_the_drawing() -> Result<()> {
        let labs = build(
            &Apparatus::paper(),
            &ErrorModel::none(),
            &Protocol::default(),
            &stream,
        )?;
        assert_eq!(labs.world.models.marker, labs.known.models.marker);
        assert_eq!(labs.world.phantom, labs.known.phantom);
        assert_eq!(labs.boards.apparatus.board, labs.known.apparatus.board);
        assert_eq!(labs.draws.refocused_focus_mm, Some(160.0));
        Ok(())
    }

    #[test]
    fn the_built_marker_moves_each_face_by_its_draw_and_scales_its_squares() -> Result<()> {
        let nominal = lusar_models::ProbeMarker::paper();
        let (built, faces) = built_marker(&nominal, 0.01, 0.2, 0.5, &mut stream("m"))?;
        for ((b, n), d) in built.faces.iter().zip(&nominal.faces).zip(&faces) {
            assert!((b.square_mm - n.square_mm * 1.01).abs() < 1e-12);
            // The strip's centre (in the nominal face frame, before the scale) moves by the in-plane offset.
            let [len, wid] = n.size_mm();
            let c = nalgebra::Point3::new(len / 2.0, wid / 2.0, 0.0);
            let moved = n.probe_from_face.inverse() * (b.probe_from_face * c);
            assert!((moved.x - c.x - d.offset_mm[0]).abs() < 1e-9);
            assert!((moved.y - c.y - d.offset_mm[1]).abs() < 1e-9);
            assert!(moved.z.abs() < 1e-9);
            let angle = (n.probe_from_face.rotation.inverse() * b.probe_from_face.rotation).angle();
            let drawn = Vector3::from(d.rotation_deg).norm().to_radians();
            assert!((angle - drawn).abs() < 1e-9);
            assert!(drawn > 0.0);
        }
        Ok(())
    }

    #[test]
    fn the_built_phantom_moves_the_holes_across_the_wires_only() -> Result<()> {
        let labs = build(
            &Apparatus::paper(),
            &ErrorModel::none(),
            &Protocol::default(),
            &stream,
        )?;
        let (built, rms) = built_phantom(&labs.known.phantom, 0.1, &mut stream("h"))?;
        assert!(rms > 0.05 && rms < 0.2, "RMS {rms}");
        for (b, n) in built.wires().zip(labs.known.phantom.wires()) {
            assert_eq!(b.front.y, n.front.y);
            assert_eq!(b.back.y, n.back.y);
            assert!(b.front != n.front && b.back != n.back);
        }
        Ok(())
    }
}
