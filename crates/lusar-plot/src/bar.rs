//! Bar charts: one bar per named category (per-view RMS, per-parameter σ, ...).

use plotters::prelude::*;

use crate::chart::{Chart, FONT, LABEL_PX, MARGIN_PX, TICK_PX, TITLE_PX, X_AXIS_PX, Y_AXIS_PX};
use crate::chart::{buffer, into_image, widen};
use crate::colour::{Rgb, palette};
use crate::error::{PlotError, Result, drawing};
use image::RgbImage;

/// Width of a bar as a fraction of the category spacing.
const BAR_WIDTH: f64 = 0.8;
/// At most this many category names are printed under the axis; past it every k-th one.
const MAX_CATEGORY_LABELS: usize = 20;
/// A tick closer than this (in categories) to a bar's centre is that bar's.
const TICK_ON_BAR: f64 = 1e-6;
/// Fraction of the largest bar added above it.
const HEADROOM: f64 = 0.08;

/// One bar.
#[derive(Debug, Clone, PartialEq)]
pub struct Bar {
    /// Category name printed under the bar.
    pub label: String,
    /// Height (finite; negative bars go down from zero).
    pub value: f64,
    /// Colour; `None` is the first palette colour.
    pub colour: Option<Rgb>,
}

impl Bar {
    /// A bar of the default colour.
    pub fn new(label: impl Into<String>, value: f64) -> Self {
        Bar {
            label: label.into(),
            value,
            colour: None,
        }
    }
}

/// A bar chart, bars in the order given, the value axis including zero. A horizontal line is drawn at `reference`
/// (e.g. the overall RMS) when given.
pub fn bar_chart(chart: &Chart, bars: &[Bar], reference: Option<f64>) -> Result<RgbImage> {
    if bars.is_empty() {
        return Err(PlotError::InvalidData {
            what: "bar chart".into(),
            reason: "no bars".into(),
        });
    }
    if let Some((i, b)) = bars.iter().enumerate().find(|(_, b)| !b.value.is_finite()) {
        return Err(PlotError::InvalidData {
            what: format!("bar {i} ({})", b.label),
            reason: format!("value {} is not finite", b.value),
        });
    }
    let lo = bars
        .iter()
        .map(|b| b.value)
        .fold(0.0f64, f64::min)
        .min(reference.unwrap_or(0.0));
    let hi = bars
        .iter()
        .map(|b| b.value)
        .fold(0.0f64, f64::max)
        .max(reference.unwrap_or(0.0));
    let (y0, y1) = if hi > lo {
        let d = (hi - lo) * HEADROOM;
        (
            if lo < 0.0 { lo - d } else { 0.0 },
            if hi > 0.0 { hi + d } else { 0.0 },
        )
    } else {
        widen(lo, hi, 0.0)
    };
    let n = bars.len();
    let mut buf = buffer(chart)?;
    {
        let root =
            BitMapBackend::with_buffer(&mut buf, (chart.width, chart.height)).into_drawing_area();
        let x_axis = -0.5..(n as f64 - 0.5);
        let mut ctx = ChartBuilder::on(&root)
            .caption(&chart.title, (FONT, TITLE_PX))
            .margin(MARGIN_PX)
            .x_label_area_size(X_AXIS_PX)
            .y_label_area_size(Y_AXIS_PX)
            .build_cartesian_2d(x_axis, y0..y1)
            .map_err(drawing)?;
        let name = |x: &f64| {
            // plotters places ticks at round numbers; only those on a bar's centre get its name.
            let i = x.round();
            let on_bar = (x - i).abs() < TICK_ON_BAR && i >= 0.0 && (i as usize) < n;
            if on_bar {
                bars[i as usize].label.clone()
            } else {
                String::new()
            }
        };
        ctx.configure_mesh()
            .disable_x_mesh()
            .x_desc(&chart.x_label)
            .y_desc(&chart.y_label)
            .axis_desc_style((FONT, LABEL_PX))
            .label_style((FONT, TICK_PX))
            .x_labels(n.min(MAX_CATEGORY_LABELS))
            .x_label_formatter(&name)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(drawing)?;
        ctx.draw_series(bars.iter().enumerate().map(|(i, b)| {
            let c = b.colour.unwrap_or_else(|| palette(0));
            let x = i as f64;
            Rectangle::new(
                [(x - BAR_WIDTH / 2.0, 0.0), (x + BAR_WIDTH / 2.0, b.value)],
                RGBColor(c[0], c[1], c[2]).filled(),
            )
        }))
        .map_err(drawing)?;
        if let Some(r) = reference.filter(|r| r.is_finite()) {
            ctx.draw_series(std::iter::once(PathElement::new(
                vec![(-0.5, r), (n as f64 - 0.5, r)],
                BLACK.stroke_width(1),
            )))
            .map_err(drawing)?;
        }
        root.present().map_err(drawing)?;
    }
    into_image(chart, buf)
}
