//! The marker model's vertex ids (`lusar_models::MarkerFace`) and the strip detector's (`lusar_vision::StripSpec`)
//! are the same layout: the same count, and every id at the same position on the board. The tracker turns a
//! detected strip point into a marker point by `face.id_offset + id` alone, so if the two ever disagreed every pose
//! would be registered to the wrong points.

use lusar_models::{FaceColour, MarkerFace, ProbeMarker};
use lusar_tracking::detect::strip_spec;
use nalgebra::Isometry3;

fn face(squares_long: u32, square_mm: f64, first_square: FaceColour) -> MarkerFace {
    MarkerFace {
        name: format!("{squares_long}x2"),
        squares_long,
        squares_short: 2,
        square_mm,
        first_square,
        id_offset: 0,
        probe_from_face: Isometry3::identity(),
    }
}

#[test]
fn model_and_detector_number_the_vertices_alike() {
    let mut faces = ProbeMarker::paper().faces;
    for n in 3..=12 {
        faces.push(face(n, 2.5, FaceColour::Dark));
        faces.push(face(n, 4.0, FaceColour::Light));
    }
    let mut checked = 0;
    for f in &faces {
        let spec = strip_spec(f).unwrap();
        assert_eq!(spec.len(), f.num_points() as usize, "face {}", f.name);
        assert_eq!(spec.vertex_cols(), f.vertex_cols(), "face {}", f.name);
        for id in 0..f.num_points() + 2 {
            let model = f.face_point(id).map(|p| [p.x, p.y]);
            assert_eq!(spec.model_point(id), model, "face {} id {id}", f.name);
            if let Some((c, r)) = f.vertex(id) {
                assert_eq!(f.local_id_of(c, r), Some(id));
                checked += 1;
            }
        }
    }
    // Every vertex of 2 paper faces and 20 others was compared.
    assert_eq!(
        checked,
        21 + 24 + (3..=12).map(|n| 2 * 3 * (n + 1)).sum::<u32>()
    );
}
