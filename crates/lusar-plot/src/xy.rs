//! Charts of point series on two value axes: scatter plots, line plots and point coverage over an image.
//!
//! Coverage plots use image coordinates: x to the right, y **down**, `(0, 0)` the centre of the top-left pixel, and
//! the frame drawn is the image area `[-0.5, w - 0.5] x [-0.5, h - 0.5]`. plotters has no reversed axis, so the chart
//! is built on `-v` and its tick labels print `-y`.

use plotters::prelude::*;

use crate::chart::{Chart, FONT, LABEL_PX, MARGIN_PX, TICK_PX, TITLE_PX, X_AXIS_PX, Y_AXIS_PX};
use crate::chart::{buffer, check_finite, into_image, padded_range};
use crate::colour::{Rgb, palette};
use crate::error::{Result, drawing};
use image::RgbImage;

/// Fraction of the data span added on each side of an automatic axis range.
const RANGE_PAD: f64 = 0.05;

/// How a series' points are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marker {
    /// A filled disc.
    #[default]
    Dot,
    /// An open circle.
    Circle,
    /// A diagonal cross (for outliers, rejected points).
    Cross,
    /// No marker (lines only).
    None,
}

/// A named set of points.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text; an empty label is left out of the legend.
    pub label: String,
    /// The points `[x, y]` (all finite).
    pub points: Vec<[f64; 2]>,
    /// Colour; `None` takes the palette colour of the series' index ([`crate::palette`]).
    pub colour: Option<Rgb>,
    /// Marker shape.
    pub marker: Marker,
    /// Marker size in pixels (radius); 0 means the default of 3.
    pub size: u32,
    /// Join consecutive points with a line.
    pub line: bool,
}

impl Series {
    /// A scatter series with the default marker and colour.
    pub fn points(label: impl Into<String>, points: Vec<[f64; 2]>) -> Self {
        Series {
            label: label.into(),
            points,
            colour: None,
            marker: Marker::Dot,
            size: 0,
            line: false,
        }
    }

    /// A line series without markers.
    pub fn line(label: impl Into<String>, points: Vec<[f64; 2]>) -> Self {
        Series {
            line: true,
            marker: Marker::None,
            ..Series::points(label, points)
        }
    }

    /// The same series with a fixed colour.
    pub fn with_colour(mut self, colour: Rgb) -> Self {
        self.colour = Some(colour);
        self
    }

    /// The same series with another marker.
    pub fn with_marker(mut self, marker: Marker) -> Self {
        self.marker = marker;
        self
    }
}

/// Default marker radius in pixels.
const DEFAULT_MARKER_PX: u32 = 3;

/// Axis ranges of an x-y chart.
#[derive(Debug, Clone, Copy)]
struct Axes {
    x: (f64, f64),
    y: (f64, f64),
    /// Image coordinates (y down): the chart is built on `-y`.
    y_down: bool,
}

fn draw_xy(
    chart: &Chart,
    series: &[Series],
    axes: Axes,
    frame: Option<[f64; 4]>,
) -> Result<RgbImage> {
    for (i, s) in series.iter().enumerate() {
        check_finite(&s.points, &format!("series {i} ({})", s.label))?;
    }
    let mut buf = buffer(chart)?;
    {
        let root =
            BitMapBackend::with_buffer(&mut buf, (chart.width, chart.height)).into_drawing_area();
        let flip = |y: f64| if axes.y_down { -y } else { y };
        let (y0, y1) = if axes.y_down {
            (-axes.y.1, -axes.y.0)
        } else {
            axes.y
        };
        let mut ctx = ChartBuilder::on(&root)
            .caption(&chart.title, (FONT, TITLE_PX))
            .margin(MARGIN_PX)
            .x_label_area_size(X_AXIS_PX)
            .y_label_area_size(Y_AXIS_PX)
            .build_cartesian_2d(axes.x.0..axes.x.1, y0..y1)
            .map_err(drawing)?;
        let y_span = y1 - y0;
        let x_span = axes.x.1 - axes.x.0;
        let y_fmt = |y: &f64| {
            let v = if axes.y_down { -*y } else { *y };
            crate::chart::tick_label(v, y_span)
        };
        let x_fmt = |x: &f64| crate::chart::tick_label(*x, x_span);
        ctx.configure_mesh()
            .x_desc(&chart.x_label)
            .y_desc(&chart.y_label)
            .axis_desc_style((FONT, LABEL_PX))
            .label_style((FONT, TICK_PX))
            .y_label_formatter(&y_fmt)
            .x_label_formatter(&x_fmt)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(drawing)?;
        if let Some([x0, fy0, x1, fy1]) = frame {
            ctx.draw_series(std::iter::once(Rectangle::new(
                [(x0, flip(fy0)), (x1, flip(fy1))],
                ShapeStyle::from(&BLACK).stroke_width(1),
            )))
            .map_err(drawing)?;
        }
        let mut any_label = false;
        for (i, s) in series.iter().enumerate() {
            let c = s.colour.unwrap_or_else(|| palette(i));
            let colour = RGBColor(c[0], c[1], c[2]);
            let r = if s.size == 0 {
                DEFAULT_MARKER_PX
            } else {
                s.size
            };
            let pts: Vec<(f64, f64)> = s.points.iter().map(|p| (p[0], flip(p[1]))).collect();
            if s.line && pts.len() > 1 {
                ctx.draw_series(std::iter::once(PathElement::new(
                    pts.clone(),
                    colour.stroke_width(2),
                )))
                .map_err(drawing)?;
            }
            let anno = match s.marker {
                Marker::Dot => ctx
                    .draw_series(pts.iter().map(|p| Circle::new(*p, r, colour.filled())))
                    .map_err(drawing)?,
                Marker::Circle => ctx
                    .draw_series(
                        pts.iter()
                            .map(|p| Circle::new(*p, r, colour.stroke_width(1))),
                    )
                    .map_err(drawing)?,
                Marker::Cross => ctx
                    .draw_series(
                        pts.iter()
                            .map(|p| Cross::new(*p, r + 1, colour.stroke_width(2))),
                    )
                    .map_err(drawing)?,
                Marker::None => ctx
                    .draw_series(std::iter::empty::<Circle<(f64, f64), u32>>())
                    .map_err(drawing)?,
            };
            if !s.label.is_empty() {
                any_label = true;
                anno.label(&s.label).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
                });
            }
        }
        if any_label {
            ctx.configure_series_labels()
                .label_font((FONT, TICK_PX))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(drawing)?;
        }
        root.present().map_err(drawing)?;
    }
    into_image(chart, buf)
}

fn data_axes(series: &[Series], symmetric: bool) -> Result<Axes> {
    let all = || series.iter().flat_map(|s| s.points.iter());
    let x = padded_range(
        all().map(|p| p[0]).filter(|v| v.is_finite()),
        RANGE_PAD,
        "scatter",
    )?;
    let y = padded_range(
        all().map(|p| p[1]).filter(|v| v.is_finite()),
        RANGE_PAD,
        "scatter",
    )?;
    if symmetric {
        let m = [x.0, x.1, y.0, y.1]
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        return Ok(Axes {
            x: (-m, m),
            y: (-m, m),
            y_down: false,
        });
    }
    Ok(Axes {
        x,
        y,
        y_down: false,
    })
}

/// A scatter plot of the series, axes fitted to the data. With `symmetric`, both axes span the same `[-m, m]` (for
/// residuals: a square chart then shows them at equal scale).
pub fn scatter(chart: &Chart, series: &[Series], symmetric: bool) -> Result<RgbImage> {
    let axes = data_axes(series, symmetric)?;
    draw_xy(chart, series, axes, None)
}

/// A line plot: like [`scatter`] but each series is drawn as it is given (use [`Series::line`] for lines).
pub fn line_plot(chart: &Chart, series: &[Series]) -> Result<RgbImage> {
    let axes = data_axes(series, false)?;
    draw_xy(chart, series, axes, None)
}

/// Points over an image of `image_width x image_height` pixels, in image coordinates (y down; see the module docs),
/// with the image area framed. Points outside the image are drawn where they fall, if within the padded frame.
pub fn coverage(
    chart: &Chart,
    image_width: u32,
    image_height: u32,
    series: &[Series],
) -> Result<RgbImage> {
    let (w, h) = (f64::from(image_width), f64::from(image_height));
    if image_width == 0 || image_height == 0 {
        return Err(crate::PlotError::InvalidData {
            what: "coverage image size".into(),
            reason: format!("{image_width}x{image_height} is empty"),
        });
    }
    let pad = RANGE_PAD * w.max(h);
    let axes = Axes {
        x: (-0.5 - pad, w - 0.5 + pad),
        y: (-0.5 - pad, h - 0.5 + pad),
        y_down: true,
    };
    draw_xy(chart, series, axes, Some([-0.5, -0.5, w - 0.5, h - 0.5]))
}
