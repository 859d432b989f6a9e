//! `lusar register`: corresponding-point registration of two point files.

use lusar_geometry::registration::{RegistrationKind, register};
use lusar_geometry::transform::to_row_major;
use nalgebra::Point3;
use serde::Serialize;

use crate::cli::RegisterArgs;
use crate::failure::{BadInput, Failure, JobFailed};
use crate::io::{check_output, read_table, write_atomic};

#[derive(Serialize)]
struct Output {
    kind: &'static str,
    /// Row-major 4x4: maps frame-b points into frame a (with `scale` applied to the rotation block for a similarity).
    a_from_b: [[f64; 4]; 4],
    scale: f64,
    rotation_deg: f64,
    translation_mm: [f64; 3],
    fre_mm: f64,
    residuals_mm: Vec<f64>,
    points: usize,
}

fn points(rows: Vec<Vec<f64>>) -> Vec<Point3<f64>> {
    rows.into_iter()
        .map(|r| Point3::new(r[0], r[1], r[2]))
        .collect()
}

pub fn run(args: &RegisterArgs) -> Result<(), Failure> {
    if let Some(o) = &args.out.output {
        check_output(o, args.out.force).bad_input()?;
    }
    let b = points(read_table(&args.from, 3).bad_input()?);
    let a = points(read_table(&args.to, 3).bad_input()?);
    let weights = match &args.weights {
        Some(p) => Some(
            read_table(p, 1)
                .bad_input()?
                .into_iter()
                .map(|r| r[0])
                .collect::<Vec<f64>>(),
        ),
        None => None,
    };
    let kind = if args.similarity {
        RegistrationKind::Similarity
    } else {
        RegistrationKind::Rigid
    };
    let reg = register(&b, &a, weights.as_deref(), kind)
        .map_err(|e| anyhow::anyhow!("{} onto {}: {e}", args.from.display(), args.to.display()))
        .bad_input()?;
    let mut m = to_row_major(&reg.a_from_b);
    for row in m.iter_mut().take(3) {
        for v in row.iter_mut().take(3) {
            *v *= reg.scale;
        }
    }
    let t = reg.a_from_b.translation.vector;
    let out = Output {
        kind: if args.similarity {
            "similarity"
        } else {
            "rigid"
        },
        a_from_b: m,
        scale: reg.scale,
        rotation_deg: reg.a_from_b.rotation.angle().to_degrees(),
        translation_mm: [t.x, t.y, t.z],
        fre_mm: reg.fre,
        residuals_mm: reg.residuals.clone(),
        points: b.len(),
    };
    let json = serde_json::to_string_pretty(&out).job_failed()?;
    if let Some(o) = &args.out.output {
        write_atomic(o, json.as_bytes(), args.out.force).bad_input()?;
    }
    if args.out.json {
        say!("{json}");
    } else {
        say!(
            "{} registration of {} points: FRE {:.4} mm",
            out.kind,
            out.points,
            out.fre_mm
        );
        say!("a_from_b (row-major):");
        for row in &out.a_from_b {
            say!(
                "  {:>14.9} {:>14.9} {:>14.9} {:>14.6}",
                row[0],
                row[1],
                row[2],
                row[3]
            );
        }
        if args.similarity {
            say!("scale {:.9}", out.scale);
        }
        let worst = out.residuals_mm.iter().cloned().fold(0.0, f64::max);
        say!(
            "rotation {:.4} deg, worst residual {:.4} mm",
            out.rotation_deg,
            worst
        );
    }
    Ok(())
}
