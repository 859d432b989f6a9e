//! The paper preset's triple N-wire phantom, built from [`PhantomDesign`] with `lusar_ultrasound`'s phantom types.
//!
//! ## Geometry (phantom frame, mm)
//! The frame is `lusar_models::PhantomFiducials::paper`'s: fiducial centres on an 80 x 60 mm
//! frame, `z` pointing down into the phantom (the raised fiducial is at `z = −10`). Each N lies in a horizontal
//! plane `z = depth`; its wires run along `y` from the front wall (`y = wall_y[0]`) to the back wall, each through
//! its own pair of holes (9 wires, 18 holes). Wire 1 is at `x = centre + width/2` (the transducer's marked side:
//! the probe's x axis is the phantom's at the nominal pose, and PLUS labels wires from the marked side), wire 3 at
//! `centre − width/2`; the diagonal runs from one parallel wire's side at the front to the other's at the back,
//! set in by `diagonal_inset` so that no two wires share a hole, alternating direction from one N to the next.
//! The phantom's fiducials are listed as its landmarks. Every N is checked with PLUS's rules
//! (`lusar_ultrasound::config::check_n_wire`).

use lusar_models::PhantomFiducials;
use lusar_ultrasound::config::{
    Landmark, NWirePattern, PhantomDefinition, PhantomDescription, Wire,
};
use nalgebra::Point3;

use crate::apparatus::PhantomDesign;
use crate::error::{Result, invalid};

/// The phantom definition of a design (patterns from the shallowest N down; each N's wires from the marked side).
pub fn phantom_definition(
    design: &PhantomDesign,
    fiducials: &PhantomFiducials,
) -> Result<PhantomDefinition> {
    let c = design.centre_x_mm;
    let h = design.n_width_mm / 2.0;
    let [y0, y1] = design.wall_y_mm;
    let mut patterns = Vec::new();
    for (k, &z) in design.depths_mm.iter().enumerate() {
        let (x1, x3) = (c + h, c - h);
        let inset = design.diagonal_inset_mm;
        let (d_front, d_back) = if k % 2 == 0 {
            (x3 + inset, x1 - inset)
        } else {
            (x1 - inset, x3 + inset)
        };
        let n = 3 * k;
        let wire = |i: usize, xf: f64, xb: f64| Wire {
            id: None,
            name: format!("{}:F{xf:.1}_B{xb:.1}_Z{z:.1}", n + i),
            front: Point3::new(xf, y0, z),
            back: Point3::new(xb, y1, z),
        };
        patterns.push(NWirePattern {
            wires: [wire(1, x1, x1), wire(2, d_front, d_back), wire(3, x3, x3)],
        });
    }
    let phantom = PhantomDefinition {
        description: PhantomDescription {
            name: Some("lusar virtual lab triple N-wire phantom".into()),
            kind: Some("Multi-N".into()),
            version: Some("1.0".into()),
            wiring_version: Some("1.0".into()),
            institution: Some("lusar-sim".into()),
        },
        patterns,
        landmarks: fiducials
            .fiducials
            .iter()
            .map(|f| Landmark {
                name: f.name.clone(),
                position: f.position,
            })
            .collect(),
    };
    phantom.validate().map_err(|(i, m)| {
        invalid(
            format!("phantom (pattern {i})"),
            format!("breaks PLUS's N-wire rules: {m}"),
        )
    })?;
    Ok(phantom)
}

/// The pinhead's centre (phantom frame).
pub fn pinhead_centre(design: &PhantomDesign) -> Point3<f64> {
    Point3::from(design.pinhead_mm)
}
