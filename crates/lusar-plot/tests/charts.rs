//! Every chart renders at the asked size, decodes as PNG, and puts its data where it belongs.

use lusar_plot::{
    Bar, Chart, HeatMap, Marker, PlotError, Series, bar_chart, coverage, heat_map, line_plot,
    scatter, write_png,
};

const YELLOW: [u8; 3] = [253, 231, 37];

/// Series colours the charts below are drawn in (none of them occurs in axes, grid, text or the white page).
const SCATTER_A: [u8; 3] = [200, 30, 160];
const SCATTER_B: [u8; 3] = [20, 170, 60];
const LINE: [u8; 3] = [230, 120, 10];
const BAR: [u8; 3] = [40, 90, 220];
const COVER: [u8; 3] = [250, 0, 0];
const COVER_MID: [u8; 3] = [0, 200, 200];

/// The radius of a default dot marker (lusar-plot's default marker size).
const DOT_RADIUS_PX: u32 = 3;

/// The pixels of exactly this colour.
fn pixels_of(img: &image::RgbImage, colour: [u8; 3]) -> Vec<(u32, u32)> {
    img.enumerate_pixels()
        .filter(|(_, _, p)| p.0 == colour)
        .map(|(x, y, _)| (x, y))
        .collect()
}

/// Mean row of the pixels of `colour` in the columns `x0..x1`.
fn mean_row(img: &image::RgbImage, colour: [u8; 3], x0: u32, x1: u32) -> f64 {
    let rows: Vec<f64> = pixels_of(img, colour)
        .into_iter()
        .filter(|(x, _)| (x0..x1).contains(x))
        .map(|(_, y)| f64::from(y))
        .collect();
    assert!(
        !rows.is_empty(),
        "no pixel of {colour:?} in columns {x0}..{x1}"
    );
    rows.iter().sum::<f64>() / rows.len() as f64
}

/// Runs of consecutive columns holding `colour`: (first column, last column, pixel count in the run).
fn column_runs(img: &image::RgbImage, colour: [u8; 3]) -> Vec<(u32, u32, usize)> {
    let counts: Vec<usize> = (0..img.width())
        .map(|x| {
            (0..img.height())
                .filter(|&y| img.get_pixel(x, y).0 == colour)
                .count()
        })
        .collect();
    let mut runs = Vec::new();
    let mut start = None;
    for (x, &c) in counts.iter().enumerate() {
        match (start, c > 0) {
            (None, true) => start = Some(x),
            (Some(s), false) => {
                runs.push((s as u32, x as u32 - 1, counts[s..x].iter().sum()));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        runs.push((s as u32, img.width() - 1, counts[s..].iter().sum()));
    }
    runs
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
    let dir = lusar_testdata::scratch("all_charts");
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
                    // unlabelled, so that its colour is only in the data (no legend swatch)
                    Series::points("", pts.clone()).with_colour(SCATTER_A),
                    Series::points("", vec![[2.0, 2.0]])
                        .with_marker(Marker::Cross)
                        .with_colour(SCATTER_B),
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
                    "",
                    (0..20).map(|i| [f64::from(i), f64::from(i * i)]).collect(),
                )
                .with_colour(LINE)],
            )
            .unwrap(),
        ),
        (
            "bars",
            bar_chart(
                &chart,
                &(0..7)
                    .map(|i| Bar {
                        colour: Some(BAR),
                        ..Bar::new(format!("v{i}"), f64::from(i) * 0.1)
                    })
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
                &[
                    Series::points("", vec![[10.0, 10.0], [600.0, 400.0]]).with_colour(COVER),
                    Series::points("", vec![[305.0, 205.0]]).with_colour(COVER_MID),
                ],
            )
            .unwrap(),
        ),
    ];
    for (name, img) in &imgs {
        let name = *name;
        assert_eq!(img.dimensions(), (640, 480), "{name}");
        let path = dir.join(format!("{name}.png"));
        write_png(&path, img, false).unwrap();
        let back = image::open(&path).unwrap().to_rgb8();
        assert_eq!(&back, img, "{name}: PNG round trip");
        // no silent overwrite
        assert!(matches!(
            write_png(&path, img, false),
            Err(PlotError::Exists { .. })
        ));
        write_png(&path, img, true).unwrap();
    }
    let img = |n: &str| &imgs.iter().find(|(name, _)| *name == n).unwrap().1;

    // The data are drawn, where they belong: each series' colour covers the span its data cover.
    // Scatter: 50 points (sin i, cos i / 2) fill x in [-1, 1] and y in [-0.5, 0.5] (to 1e-4) around the origin;
    // the cross at (2, 2) sits right of and above them, 2 half-widths right of the cloud's centre and 4 half-heights
    // above it (the map from data to pixels is affine on each axis). Both series are unlabelled: no legend swatch
    // shares their colours.
    let scatter = img("scatter");
    let (ax0, ay0, ax1, ay1) = bbox(scatter, SCATTER_A).expect("scatter series drawn");
    let (bx0, by0, bx1, by1) = bbox(scatter, SCATTER_B).expect("cross drawn");
    println!("scatter: cloud ({ax0}, {ay0})-({ax1}, {ay1}); cross ({bx0}, {by0})-({bx1}, {by1})");
    // The dots' radius widens the cloud's box by one marker on each side.
    let dot = 2.0 * f64::from(DOT_RADIUS_PX);
    let half_w = (f64::from(ax1 - ax0) - dot) / 2.0;
    let half_h = (f64::from(ay1 - ay0) - dot) / 2.0;
    assert!(half_w > 50.0 && half_h > 20.0, "cloud {half_w}x{half_h} px");
    let centre = |a: u32, b: u32| f64::from(a + b) / 2.0;
    let right = (centre(bx0, bx1) - centre(ax0, ax1)) / half_w;
    let up = (centre(ay0, ay1) - centre(by0, by1)) / half_h;
    println!("cross: {right:.3} half-widths right, {up:.3} half-heights up");
    assert!(
        (right - 2.0).abs() < 0.05,
        "cross {right} half-widths right of the cloud, not 2"
    );
    assert!(
        (up - 4.0).abs() < 0.1,
        "cross {up} half-heights above the cloud, not 4"
    );

    // Line: y = x² over x in [0, 19] spans the plot; it rises to the right, and at mid-range it runs far below the
    // chord between its ends (x = 9.5: 90 against 180).
    let line = img("line");
    let (lx0, ly0, lx1, ly1) = bbox(line, LINE).expect("line drawn");
    println!("line: ({lx0}, {ly0})-({lx1}, {ly1})");
    assert!(
        lx1 - lx0 > 400 && ly1 - ly0 > 250,
        "line spans {}x{} px",
        lx1 - lx0,
        ly1 - ly0
    );
    let left = mean_row(line, LINE, lx0, lx0 + 5);
    let right = mean_row(line, LINE, lx1 - 5, lx1 + 1);
    let mid_x = (lx0 + lx1) / 2;
    let mid = mean_row(line, LINE, mid_x - 2, mid_x + 3);
    println!("line rows: left {left:.1}, mid {mid:.1}, right {right:.1}");
    assert!(left > right + 250.0, "rises to the right (image y is down)");
    let chord = 0.5 * (left + right);
    let parabola = right + (left - right) * (1.0 - (9.5f64 / 19.0).powi(2));
    assert!(
        (mid - parabola).abs() < 10.0 && mid > chord + 50.0,
        "mid row {mid}: y = x² puts it near {parabola}, well below the chord {chord}"
    );

    // Bars: values 0, 0.1, ..., 0.6 in order; the zero bar has no height, the other six grow in proportion.
    let bars = img("bars");
    let runs = column_runs(bars, BAR);
    println!("bars: {runs:?}");
    assert_eq!(runs.len(), 6, "six bars of non-zero height: {runs:?}");
    let heights: Vec<f64> = runs
        .iter()
        .map(|(x0, x1, n)| *n as f64 / f64::from(x1 - x0 + 1))
        .collect();
    for (i, h) in heights.iter().enumerate() {
        let expected = heights[5] * (i + 1) as f64 / 6.0;
        assert!(
            (h - expected).abs() < 2.0,
            "bar {} is {h} px high, expected {expected}",
            i + 1
        );
    }
    assert!(
        runs.windows(2).all(|w| w[0].1 < w[1].0),
        "bars left to right"
    );

    // Coverage: the points (10, 10) and (600, 400) of a 640x480 image span most of the plot, and the point
    // (305, 205) halfway between them in the image is drawn halfway between them on the chart (the map from image
    // to chart pixels is affine; y down is checked in `coverage_puts_points_at_image_positions`).
    let cover = img("coverage");
    let (cx0, cy0, cx1, cy1) = bbox(cover, COVER).expect("coverage points drawn");
    let (mx0, my0, mx1, my1) = bbox(cover, COVER_MID).expect("middle point drawn");
    println!(
        "coverage: points ({cx0}, {cy0})-({cx1}, {cy1}); middle ({mx0}, {my0})-({mx1}, {my1})"
    );
    assert!(
        cx1 - cx0 > 300 && cy1 - cy0 > 200,
        "points span {}x{} px",
        cx1 - cx0,
        cy1 - cy0
    );
    let mid = |a: u32, b: u32| f64::from(a + b) / 2.0;
    assert!(
        (mid(mx0, mx1) - mid(cx0, cx1)).abs() <= 1.0
            && (mid(my0, my1) - mid(cy0, cy1)).abs() <= 1.0,
        "middle point not halfway"
    );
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
    img.save(lusar_testdata::scratch("heat_map").join("heat_map_test.png"))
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

#[test]
fn a_failed_write_keeps_the_file_systems_error_as_its_source() {
    use std::error::Error as _;
    let dir = lusar_testdata::scratch("write_cause");
    let path = dir.join("no-such-folder").join("chart.png");
    let img = lusar_plot::RgbImage::new(4, 4);
    let err = write_png(&path, &img, false).unwrap_err();
    assert!(matches!(&err, PlotError::Io { .. }), "{err:?}");
    let cause = err
        .source()
        .and_then(|s| s.downcast_ref::<lusar_plot::Cause>())
        .expect("the write error is kept as the source");
    // The system's error itself (lusar_io's WriteError would name the path a second time).
    let io = cause
        .downcast_ref::<std::io::Error>()
        .expect("the system's error is the cause");
    assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
    // The message names the file once, then the system's reason.
    let text = err.to_string();
    assert!(
        text.ends_with(&io.to_string()) && text.matches("chart.png").count() == 1,
        "{text}"
    );
}
