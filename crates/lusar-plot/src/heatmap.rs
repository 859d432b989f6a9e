//! Heat maps of a scalar on a regular grid, with a colour bar (viridis, [`crate::viridis`]).
//!
//! The grid has `cols x rows` cells, values row-major. Cell `(row, col)` covers
//! `x ∈ [x0 + col·dx, x0 + (col+1)·dx]`, `y ∈ [y0 + row·dy, y0 + (row+1)·dy]` with `dx = (x1 - x0) / cols`,
//! `dy = (y1 - y0) / rows`. With `image_axes` the y axis points down (row 0 at the top, as an image; use it for values
//! over an image, e.g. `x_range = [-0.5, w - 0.5]`), otherwise up (row 0 at the bottom). Non-finite cells are drawn
//! grey and left out of the colour range.

use plotters::prelude::*;

use crate::chart::{Chart, FONT, LABEL_PX, MARGIN_PX, TICK_PX, TITLE_PX, X_AXIS_PX, Y_AXIS_PX};
use crate::chart::{buffer, into_image, widen};
use crate::colour::viridis;
use crate::error::{PlotError, Result, drawing};
use image::RgbImage;

/// Width in pixels of the area right of the map that holds the colour bar and its labels.
const COLOUR_BAR_AREA_PX: u32 = 120;
/// Steps the colour bar is drawn in (more than the 8-bit colour map can show).
const COLOUR_BAR_STEPS: u32 = 256;
/// Colour of cells without a value.
const MISSING: RGBColor = RGBColor(200, 200, 200);

/// A scalar field on a regular grid; see the module documentation for the layout.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    /// Number of columns (cells along x).
    pub cols: usize,
    /// Number of rows (cells along y).
    pub rows: usize,
    /// `rows * cols` values, row-major.
    pub values: Vec<f64>,
    /// `[x0, x1]`: the left edge of column 0 and the right edge of the last column.
    pub x_range: [f64; 2],
    /// `[y0, y1]`: the edge of row 0 and the far edge of the last row.
    pub y_range: [f64; 2],
    /// y down, row 0 at the top (image coordinates).
    pub image_axes: bool,
    /// Text beside the colour bar (the quantity and its unit).
    pub colour_bar_label: String,
    /// Colour range `[low, high]`; `None` spans the finite values.
    pub value_range: Option<[f64; 2]>,
}

impl HeatMap {
    fn check(&self) -> Result<()> {
        let bad = |reason: String| {
            Err(PlotError::InvalidData {
                what: "heat map".into(),
                reason,
            })
        };
        if self.cols == 0 || self.rows == 0 {
            return bad(format!("empty grid {}x{}", self.cols, self.rows));
        }
        if self.rows.checked_mul(self.cols) != Some(self.values.len()) {
            return bad(format!(
                "{} values for a {}x{} grid",
                self.values.len(),
                self.cols,
                self.rows
            ));
        }
        let r = [self.x_range, self.y_range];
        if r.iter()
            .any(|r| !(r[0].is_finite() && r[1].is_finite() && r[1] > r[0]))
        {
            return bad(format!(
                "ranges must be finite and increasing: x {:?}, y {:?}",
                self.x_range, self.y_range
            ));
        }
        if let Some(v) = self.value_range
            && !(v[0].is_finite() && v[1].is_finite() && v[1] > v[0])
        {
            return bad(format!("value range {v:?} must be finite and increasing"));
        }
        if !self.values.iter().any(|v| v.is_finite()) {
            return bad("no finite value".into());
        }
        Ok(())
    }

    /// The colour range: `value_range`, or the finite values' span (widened when they are all equal).
    pub fn colour_range(&self) -> [f64; 2] {
        if let Some(v) = self.value_range {
            return v;
        }
        let (lo, hi) = self
            .values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            widen(lo, hi, 0.0)
        };
        [lo, hi]
    }
}

/// Draws the heat map and its colour bar.
pub fn heat_map(chart: &Chart, map: &HeatMap) -> Result<RgbImage> {
    map.check()?;
    let [vlo, vhi] = map.colour_range();
    let mut buf = buffer(chart)?;
    {
        let root =
            BitMapBackend::with_buffer(&mut buf, (chart.width, chart.height)).into_drawing_area();
        let title_area = root
            .titled(&chart.title, (FONT, TITLE_PX))
            .map_err(drawing)?;
        let split = chart.width.saturating_sub(COLOUR_BAR_AREA_PX);
        let (main, side) = title_area.split_horizontally(split);
        let [x0, x1] = map.x_range;
        let [y0, y1] = map.y_range;
        let flip = |y: f64| if map.image_axes { -y } else { y };
        let (cy0, cy1) = if map.image_axes { (-y1, -y0) } else { (y0, y1) };
        let mut ctx = ChartBuilder::on(&main)
            .margin(MARGIN_PX)
            .x_label_area_size(X_AXIS_PX)
            .y_label_area_size(Y_AXIS_PX)
            .build_cartesian_2d(x0..x1, cy0..cy1)
            .map_err(drawing)?;
        let (x_span, y_span) = (x1 - x0, y1 - y0);
        let y_fmt = |y: &f64| crate::chart::tick_label(flip(*y), y_span);
        let x_fmt = |x: &f64| crate::chart::tick_label(*x, x_span);
        let (dx, dy) = ((x1 - x0) / map.cols as f64, (y1 - y0) / map.rows as f64);
        ctx.draw_series(
            (0..map.rows)
                .flat_map(|r| (0..map.cols).map(move |c| (r, c)))
                .map(|(r, c)| {
                    let v = map.values[r * map.cols + c];
                    let colour = if v.is_finite() {
                        let k = viridis((v - vlo) / (vhi - vlo));
                        RGBColor(k[0], k[1], k[2])
                    } else {
                        MISSING
                    };
                    let xa = x0 + c as f64 * dx;
                    let ya = y0 + r as f64 * dy;
                    Rectangle::new([(xa, flip(ya)), (xa + dx, flip(ya + dy))], colour.filled())
                }),
        )
        .map_err(drawing)?;
        ctx.configure_mesh()
            .disable_mesh()
            .x_desc(&chart.x_label)
            .y_desc(&chart.y_label)
            .axis_desc_style((FONT, LABEL_PX))
            .label_style((FONT, TICK_PX))
            .y_label_formatter(&y_fmt)
            .x_label_formatter(&x_fmt)
            .draw()
            .map_err(drawing)?;

        let mut bar = ChartBuilder::on(&side)
            .margin(MARGIN_PX)
            .x_label_area_size(X_AXIS_PX)
            .y_label_area_size(0)
            .right_y_label_area_size(COLOUR_BAR_AREA_PX / 2 + 10)
            .build_cartesian_2d(0.0..1.0, vlo..vhi)
            .map_err(drawing)?
            .set_secondary_coord(0.0..1.0, vlo..vhi);
        let step = (vhi - vlo) / f64::from(COLOUR_BAR_STEPS);
        bar.draw_series((0..COLOUR_BAR_STEPS).map(|i| {
            let a = vlo + f64::from(i) * step;
            // The end steps show the exact end colours (the value range's low and high).
            let k = viridis(f64::from(i) / f64::from(COLOUR_BAR_STEPS - 1));
            Rectangle::new(
                [(0.0, a), (1.0, a + step)],
                RGBColor(k[0], k[1], k[2]).filled(),
            )
        }))
        .map_err(drawing)?;
        let v_span = vhi - vlo;
        let v_fmt = |v: &f64| crate::chart::tick_label(*v, v_span);
        bar.configure_secondary_axes()
            .y_desc(&map.colour_bar_label)
            .axis_desc_style((FONT, LABEL_PX))
            .label_style((FONT, TICK_PX))
            .y_label_formatter(&v_fmt)
            .x_labels(0)
            .draw()
            .map_err(drawing)?;
        root.present().map_err(drawing)?;
    }
    into_image(chart, buf)
}
