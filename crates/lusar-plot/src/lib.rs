//! # lusar-plot
//!
//! Small charts rendered to PNG for lusar's reports and experiments: scatter plots ([`scatter`]), line plots
//! ([`line_plot`]), bar charts ([`bar_chart`]), heat maps with a colour bar ([`heat_map`]) and point coverage over an
//! image rectangle ([`coverage`]). Each function returns the chart as an [`image::RgbImage`]; [`write_png`] encodes it
//! and writes it atomically.
//!
//! ## Conventions
//! - **No system fonts:** text uses DejaVu Sans, bundled in the crate (`fonts/`, Bitstream Vera licence), through
//!   plotters' `ab_glyph` backend; the output does not depend on the machine.
//! - **Image coordinates** (coverage plots, heat maps with `image_axes`): x to the right, y down, `(0, 0)` the centre
//!   of the top-left pixel; the image area is `[-0.5, w - 0.5] x [-0.5, h - 0.5]`.
//! - **Colours:** series take the tab10 palette in order ([`palette`]); heat maps use viridis
//!   ([`viridis`]): low values dark purple, high values yellow.
//! - **Errors:** empty or non-finite data gives a [`PlotError`] naming the series and point, never a panic or an
//!   empty chart. Files are never overwritten unless asked.
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

mod bar;
mod chart;
mod colour;
mod error;
mod heatmap;
mod png;
mod xy;

pub use bar::{Bar, bar_chart};
pub use chart::{Chart, MIN_SIDE_PX};
pub use colour::{PALETTE, Rgb, palette, viridis};
pub use error::{Cause, PlotError, Result};
pub use heatmap::{HeatMap, heat_map};
pub use image::RgbImage;
pub use png::{encode_png, write_png};
pub use xy::{Marker, Series, coverage, line_plot, scatter};
