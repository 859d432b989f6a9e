//! The calibration report writes its PNGs, they decode at the right sizes, and the heat map is hot where the
//! uncertainty is high.

use lusar_camera::CameraError;
use lusar_camera::report::{CalibrationReportData, ReportView, UncertaintyGrid, write_report};

const YELLOW: [u8; 3] = [253, 231, 37];
const PURPLE: [u8; 3] = [68, 1, 84];

fn data() -> CalibrationReportData {
    let views = (0..5)
        .map(|v| {
            let corners: Vec<[f64; 2]> = (0..54)
                .map(|i| {
                    [
                        60.0 + f64::from(i % 9) * 50.0 + f64::from(v) * 20.0,
                        50.0 + f64::from(i / 9) * 60.0,
                    ]
                })
                .collect();
            // view 3 is worse; corner 7 of view 1 is an outlier
            let scale = if v == 3 { 0.6 } else { 0.2 };
            let residuals = (0..54)
                .map(|i| {
                    let a = f64::from(i * 7 + v) * 0.9;
                    if v == 1 && i == 7 {
                        [4.0, -3.0]
                    } else {
                        [scale * a.sin(), scale * a.cos()]
                    }
                })
                .collect();
            let kept = (0..54).map(|i| !(v == 1 && i == 7)).collect();
            ReportView {
                name: format!("left{v:02}"),
                corners,
                residuals,
                kept,
            }
        })
        .collect();
    // Uncertainty grows towards the lower left corner (few corners there).
    let (cols, rows) = (16, 12);
    let values_px = (0..rows)
        .flat_map(|r| (0..cols).map(move |c| (r, c)))
        .map(|(r, c): (i32, i32)| {
            let du = 1.0 - f64::from(c) / 15.0;
            let dv = f64::from(r) / 11.0;
            0.05 + 0.5 * (du * du + dv * dv).sqrt()
        })
        .collect();
    CalibrationReportData {
        title: "left".into(),
        image_size: (640, 480),
        views,
        uncertainty: Some(UncertaintyGrid {
            cols: cols as usize,
            rows: rows as usize,
            values_px,
        }),
        epipolar_errors_px: Some((0..100).map(|i| f64::from(i) * 0.003).collect()),
    }
}

fn bbox(img: &image::RgbImage, colour: [u8; 3]) -> Option<(u32, u32, u32, u32)> {
    img.enumerate_pixels()
        .filter(|(_, _, p)| p.0 == colour)
        .fold(None, |b, (x, y, _)| {
            Some(match b {
                None => (x, y, x, y),
                Some((a, c, d, e)) => (a.min(x), c.min(y), d.max(x), e.max(y)),
            })
        })
}

#[test]
fn report_pngs_exist_decode_and_show_the_data() {
    let dir = lusar_testdata::scratch("report_write").join("report");
    let d = data();
    let files = write_report(&dir, &d, false).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "residuals.png",
            "view_rms.png",
            "coverage.png",
            "uncertainty.png",
            "epipolar.png"
        ]
    );
    for f in &files {
        let img = image::open(f).unwrap().to_rgb8();
        let expected = if f.ends_with("residuals.png") {
            (700, 700)
        } else {
            (800, 600)
        };
        assert_eq!(img.dimensions(), expected, "{}", f.display());
    }
    // the outlier is drawn in the outlier colour
    let res = image::open(dir.join("residuals.png")).unwrap().to_rgb8();
    assert!(
        bbox(&res, [214, 39, 40]).is_some(),
        "rejected residual drawn"
    );
    // per-view RMS: view 3 is three times the others
    let rms = d.view_rms_px();
    assert!(rms[3] > 2.5 * rms[0] && rms[3] < 3.5 * rms[0], "{rms:?}");
    // heat map: the hottest cells are in the lower left of the map, the coldest in the upper right
    let heat = image::open(dir.join("uncertainty.png")).unwrap().to_rgb8();
    let map = image::imageops::crop_imm(&heat, 0, 0, 800 - 120, 600).to_image();
    let hot = bbox(&map, YELLOW).expect("hottest colour in the map");
    let cold = bbox(&map, PURPLE).expect("coldest colour in the map");
    assert!(
        hot.0 < cold.0 && hot.1 > cold.1,
        "hot {hot:?} must be left of and below cold {cold:?}"
    );
    // no silent overwrite; with overwrite it works
    assert!(matches!(
        write_report(&dir, &d, false),
        Err(CameraError::FileExists { .. })
    ));
    write_report(&dir, &d, true).unwrap();
}

#[test]
fn inconsistent_data_is_refused() {
    let mut d = data();
    d.views[2].kept.pop();
    let e = write_report(
        lusar_testdata::scratch("never-written").join("report"),
        &d,
        true,
    )
    .unwrap_err();
    assert!(e.to_string().contains("view 'left02'"), "{e}");
}
