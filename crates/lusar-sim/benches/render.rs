//! One 720x486 narrow-rig frame: a board view and a probe view (rays precomputed, as the dataset writer does), and
//! one ultrasound frame.

use criterion::{Criterion, criterion_group, criterion_main};
use lusar_sim::apparatus::{Job, Kind};
use lusar_sim::lab::{Lab, RigRays};

fn bench(c: &mut Criterion) {
    let lab = Lab::paper().unwrap();
    for kind in [Kind::Board, Kind::Calibration] {
        let plan = lab
            .plan(
                &Job {
                    rig: "narrow-100".into(),
                    kind,
                },
                1,
            )
            .unwrap();
        let rays = RigRays::new(&plan.cams).unwrap();
        if kind == Kind::Board {
            let scene = lusar_sim::scene::board_scene(&lab.apparatus.board, &plan.board_poses[0]);
            let rig = &plan.rig;
            let i = &lab.apparatus.imaging;
            let exposure = lusar_sim::render::camera::Exposure {
                white_dn: i.white_dn,
                falloff: i.light_falloff,
                reference_mm: rig.working_distance_mm,
                background_dn: i.background_dn,
                full_well_e: i.full_well_e,
                read_noise_e: i.read_noise_e,
                supersampling: i.supersampling,
                aperture_mm: rig.aperture_mm,
                focus_mm: rig.focus_mm,
                optical_blur_px: rig.optical_blur_px,
                vignetting: rig.vignetting,
                noise: true,
            };
            c.bench_function("one 720x486 board frame", |b| {
                b.iter(|| {
                    lusar_sim::render::camera::render(
                        &scene,
                        &plan.cams.left,
                        &rays.left,
                        &exposure,
                        3,
                    )
                    .unwrap()
                })
            });
        }
        let scene_name = format!(
            "narrow-100 {} stereo pair (+ ultrasound for probe views)",
            kind.name()
        );
        c.bench_function(&scene_name, |b| {
            b.iter(|| lab.render_frame(&plan, &rays, 0).unwrap())
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
