//! Every chart renders at the asked size, decodes as PNG, and puts its data where it belongs.

use lusar_plot::{
    Bar, Chart, HeatMap, Marker, PlotError, Series, bar_chart, coverage, heat_map, line_plot,
    scatter, write_png,
};

const YELLOW: [u8; 3] = [253, 231, 37];

fn out_dir(name: &str) -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Bounding box (x0, y0, x1, y1) of the pixels of exactly this colour.
fn bbox(img: &image::RgbImage, colour: [u8; 3]) -> Option<(u32, u32, u32, u32)> {
    let mut b: Option<(u32, u32, u32, u32)> = None;
    for (x, y, p) in img.enumerate_pixels() {
        if p.0 == colour {
            b = Some(match b {
                None => (x, y, x, y),
                Some((a, c, d, e)) => (a.min(x), c.min(y), d.max(x), e.max(y)),
            });
        }
    }
    b
}

#[test]
fn all_charts_render_write_and_decode() {
    let dir = out_dir("all_charts");
    let chart = Chart::new("t", "x (px)", "y (px)").with_size(640, 480);
    let pts: Vec<[f64; 2]> = (0..50)
        .map(|i| [f64::from(i).sin(), f64::from(i).cos() * 0.5])
        .collect();
    let imgs = vec![
        (
            "scatter",
            scatter(
                &chart,
                &[
                    Series::points("a", pts.clone()),
                    Series::points("b", vec![[2.0, 2.0]]).with_marker(Marker::Cross),
                ],
                true,
            )
            .unwrap(),
        ),
        (
            "line",
            line_plot(
                &chart,
                &[Series::line(
                    "l",
                    (0..20).map(|i| [f64::from(i), f64::from(i * i)]).collect(),
                )],
            )
            .unwrap(),
        ),
        (
            "bars",
            bar_chart(
                &chart,
                &(0..7)
                    .map(|i| Bar::new(format!("v{i}"), f64::from(i) * 0.1))
                    .collect::<Vec<_>>(),
                Some(0.3),
            )
            .unwrap(),
        ),
        (
            "coverage",
            coverage(
                &chart,
                640,
                480,
                &[Series::points("v0", vec![[10.0, 10.0], [600.0, 400.0]])],
            )
            .unwrap(),
        ),
    ];
    for (name, img) in imgs {
        assert_eq!(img.dimensions(), (640, 480), "{name}");
        let path = dir.join(format!("{name}.png"));
        write_png(&path, &img, false).unwrap();
        let back = image::open(&path).unwrap().to_rgb8();
        assert_eq!(back, img, "{name}: PNG round trip");
        // something was drawn: not a blank page
        let non_white = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        assert!(
            non_white > 1000,
            "{name}: only {non_white} non-white pixels"
        );
        // no silent overwrite
        assert!(matches!(
            write_png(&path, &img, false),
            Err(PlotError::Exists { .. })
        ));
        write_png(&path, &img, true).unwrap();
    }
}

#[test]
fn heat_map_hottest_cells_are_where_the_data_peaks() {
    // A 640x480 "image" with a bump at (500, 100): upper right in image coordinates (y down).
    let (cols, rows) = (32, 24);
    let values: Vec<f64> = (0..rows)
        .flat_map(|r| (0..cols).map(move |c| (r, c)))
        .map(|(r, c)| {
            let u = (f64::from(c) + 0.5) * 20.0 - 0.5;
            let v = (f64::from(r) + 0.5) * 20.0 - 0.5;
            (-((u - 500.0).powi(2) + (v - 100.0).powi(2)) / (2.0 * 60.0f64.powi(2))).exp()
        })
        .collect();
    let map = HeatMap {
        cols: cols as usize,
        rows: rows as usize,
        values,
        x_range: [-0.5, 639.5],
        y_range: [-0.5, 479.5],
        image_axes: true,
        colour_bar_label: "σ (px)".into(),
        value_range: None,
    };
    let chart = Chart::new("uncertainty", "u (px)", "v (px)");
    let img = heat_map(&chart, &map).unwrap();
    img.save(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("heat_map_test.png"))
        .unwrap();
    assert_eq!(img.dimensions(), (800, 600));
    // The hottest colour appears in the map (the top cell) and at the top of the colour bar (right of the map).
    // Among map pixels (left of the colour bar area), the yellow ones must sit in the upper right of the map.
    let map_part = image::imageops::crop_imm(&img, 0, 0, 800 - 120, 600).to_image();
    let (x0, y0, x1, y1) = bbox(&map_part, YELLOW).expect("hottest colour drawn in the map");
    let (cx, cy) = (f64::from(x0 + x1) / 2.0, f64::from(y0 + y1) / 2.0);
    // Map frame: find it from the dark purple of the coldest cells (lower left corner is far from the bump).
    let (fx0, fy0, fx1, fy1) = bbox(&map_part, [68, 1, 84]).expect("coldest colour drawn");
    let rel_u = (cx - f64::from(fx0)) / f64::from(fx1 - fx0);
    let rel_v = (cy - f64::from(fy0)) / f64::from(fy1 - fy0);
    // The bump's cell centre (500, 100) is at 0.78 across and 0.21 down the 640x480 image.
    assert!(
        (rel_u - 500.0 / 640.0).abs() < 0.05,
        "hot spot at {rel_u} across"
    );
    assert!(
        (rel_v - 100.0 / 480.0).abs() < 0.05,
        "hot spot at {rel_v} down"
    );
    // and the colour bar shows it too, right of the map
    let bar_part = image::imageops::crop_imm(&img, 800 - 120, 0, 120, 600).to_image();
    let (_, by0, _, by1) = bbox(&bar_part, YELLOW).expect("colour bar top is yellow");
    let (_, py0, _, _) = bbox(&bar_part, [68, 1, 84]).expect("colour bar bottom is purple");
    assert!(by1 < py0, "yellow ({by0}-{by1}) above purple ({py0})");
}

#[test]
fn coverage_puts_points_at_image_positions() {
    let chart = Chart::new("coverage", "u (px)", "v (px)");
    let red = [255, 0, 0];
    let s = |p: [f64; 2]| Series::points("", vec![p]).with_colour(red);
    // One point near the top-left, one near the bottom-right of the image: y is down.
    let img_tl = coverage(&chart, 640, 480, &[s([20.0, 20.0])]).unwrap();
    let img_br = coverage(&chart, 640, 480, &[s([620.0, 460.0])]).unwrap();
    let (a, b) = (bbox(&img_tl, red).unwrap(), bbox(&img_br, red).unwrap());
    assert!(
        a.0 < b.0 && a.1 < b.1,
        "top-left {a:?} must be left of and above bottom-right {b:?}"
    );
}

#[test]
fn bad_data_is_a_typed_error() {
    let chart = Chart::default();
    let err = scatter(
        &chart,
        &[Series::points("views", vec![[0.0, 1.0], [f64::NAN, 0.0]])],
        false,
    )
    .unwrap_err();
    assert!(
        matches!(&err, PlotError::InvalidData { what, reason } if what.contains("views") && reason.contains("point 1")),
        "{err}"
    );
    assert!(matches!(
        scatter(&chart, &[], false),
        Err(PlotError::InvalidData { .. })
    ));
    assert!(matches!(
        bar_chart(&chart, &[Bar::new("a", f64::INFINITY)], None),
        Err(PlotError::InvalidData { .. })
    ));
    let map = HeatMap {
        cols: 2,
        rows: 2,
        values: vec![1.0; 3],
        x_range: [0.0, 1.0],
        y_range: [0.0, 1.0],
        image_axes: false,
        colour_bar_label: String::new(),
        value_range: None,
    };
    assert!(matches!(
        heat_map(&chart, &map),
        Err(PlotError::InvalidData { .. })
    ));
    assert!(matches!(
        scatter(
            &Chart::default().with_size(50, 50),
            &[Series::points("a", vec![[0.0, 0.0]])],
            false
        ),
        Err(PlotError::TooSmall { .. })
    ));
}
