//! What every chart shares: its size and texts, the bundled font, the pixel buffer and axis ranges.

use std::sync::OnceLock;

use image::RgbImage;
use plotters::style::FontStyle;

use crate::error::{PlotError, Result};

/// The family name the bundled font is registered under (plotters looks fonts up by name).
pub(crate) const FONT: &str = "sans-serif";

/// The bundled font, DejaVu Sans 2.37 (Bitstream Vera licence, `fonts/DejaVuSans-LICENSE.txt`): no system fonts.
static FONT_BYTES: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The smallest chart side accepted: below it the axes and labels leave no room for data.
pub const MIN_SIDE_PX: u32 = 200;

/// Caption font size in pixels.
pub(crate) const TITLE_PX: u32 = 22;
/// Axis description font size in pixels.
pub(crate) const LABEL_PX: u32 = 16;
/// Tick label font size in pixels.
pub(crate) const TICK_PX: u32 = 13;
/// Space kept for the x axis (ticks and description) in pixels.
pub(crate) const X_AXIS_PX: u32 = 50;
/// Space kept for the y axis (ticks and description) in pixels.
pub(crate) const Y_AXIS_PX: u32 = 70;
/// Margin around the plot in pixels.
pub(crate) const MARGIN_PX: u32 = 12;

/// Size and texts of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Title drawn above the plot.
    pub title: String,
    /// Description of the x axis (with its unit).
    pub x_label: String,
    /// Description of the y axis (with its unit).
    pub y_label: String,
    /// Width of the PNG in pixels (default 800: readable on a screen and in a report page).
    pub width: u32,
    /// Height of the PNG in pixels (default 600, a 4:3 page figure).
    pub height: u32,
}

impl Default for Chart {
    fn default() -> Self {
        Chart {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            width: 800,
            height: 600,
        }
    }
}

impl Chart {
    /// A chart of the default size with these texts.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Chart::default()
        }
    }

    /// The same chart with another size.
    pub fn with_size(mut self, width: u32, height: u32) -> Self {
        self.width = width;
        self.height = height;
        self
    }

    pub(crate) fn check_size(&self) -> Result<()> {
        if self.width < MIN_SIDE_PX || self.height < MIN_SIDE_PX {
            return Err(PlotError::TooSmall {
                width: self.width,
                height: self.height,
                min: MIN_SIDE_PX,
            });
        }
        Ok(())
    }
}

/// Registers the bundled font once; every drawing function calls this first.
pub(crate) fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// A white RGB buffer of the chart's size.
pub(crate) fn buffer(chart: &Chart) -> Result<Vec<u8>> {
    chart.check_size()?;
    ensure_font()?;
    let n = (chart.width as usize) * (chart.height as usize) * 3;
    Ok(vec![255u8; n])
}

/// The buffer as an image.
pub(crate) fn into_image(chart: &Chart, buf: Vec<u8>) -> Result<RgbImage> {
    RgbImage::from_raw(chart.width, chart.height, buf).ok_or(PlotError::BufferSize {
        width: chart.width,
        height: chart.height,
    })
}

/// `[min, max]` of finite values, widened to a non-empty range and padded by `pad` of its span on both sides.
/// Fails if there is no value.
pub(crate) fn padded_range(
    values: impl Iterator<Item = f64>,
    pad: f64,
    what: &str,
) -> Result<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(lo <= hi) {
        return Err(PlotError::InvalidData {
            what: what.to_string(),
            reason: "no data".into(),
        });
    }
    Ok(widen(lo, hi, pad))
}

/// A non-empty range around `[lo, hi]` padded by `pad` of its span (a single value gets `±max(|v|, 1) / 2`).
pub(crate) fn widen(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    if hi > lo {
        let d = (hi - lo) * pad;
        (lo - d, hi + d)
    } else {
        let d = 0.5 * lo.abs().max(1.0);
        (lo - d, hi + d)
    }
}

/// Checks that every point is finite, naming the series and the index of the first bad one.
pub(crate) fn check_finite(points: &[[f64; 2]], what: &str) -> Result<()> {
    if let Some(i) = points
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(PlotError::InvalidData {
            what: what.to_string(),
            reason: format!(
                "point {i} is not finite ({}, {})",
                points[i][0], points[i][1]
            ),
        });
    }
    Ok(())
}

/// Plotters places about this many ticks on an axis; the label precision follows from the tick step it implies.
const TICKS_PER_AXIS: f64 = 10.0;

/// Most decimals a tick label gets.
const MAX_TICK_DECIMALS: usize = 15;
/// A label may differ from its tick by this fraction of the tick step (rounding error, not a different tick).
const TICK_ROUNDING: f64 = 1e-6;

/// A tick label for `v` on an axis spanning `span`: as many decimals as the tick step needs and no more (plotters'
/// ticks are round numbers, but `{}` prints their rounding error: `0.19999999999999998`), and no sign on zero.
pub(crate) fn tick_label(v: f64, span: f64) -> String {
    let step = (span.abs() / TICKS_PER_AXIS).max(f64::MIN_POSITIVE);
    let mut decimals = (-step.log10().floor()).clamp(0.0, 12.0) as usize;
    // A tick between the decimal steps (0.025 on a 0.01 grid) gets the extra digits it needs.
    while decimals < MAX_TICK_DECIMALS {
        let scale = 10f64.powi(decimals as i32);
        if ((v * scale).round() / scale - v).abs() <= step * TICK_ROUNDING {
            break;
        }
        decimals += 1;
    }
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tick_tests {
    use super::tick_label;

    #[test]
    fn tick_labels_are_short_and_unsigned_at_zero() {
        assert_eq!(tick_label(0.19999999999999998, 1.0), "0.2");
        assert_eq!(tick_label(-0.39999999999999997, 1.0), "-0.4");
        assert_eq!(tick_label(-0.0, 1.0), "0.0");
        assert_eq!(tick_label(100.0, 640.0), "100");
        assert_eq!(tick_label(0.025, 0.1), "0.025");
    }
}
