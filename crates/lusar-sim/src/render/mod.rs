//! Renderers: camera images ([`camera`]: [`radiance`] by ray casting (`cast`) of planar patterns ([`pattern`])
//! through per-pixel rays ([`rays`]), then the [`sensor`]), and ultrasound B-mode frames ([`ultrasound`]);
//! `threads` runs rows in parallel.

pub mod camera;
mod cast;
mod normal;
pub mod pattern;
pub mod radiance;
pub mod rays;
pub mod sensor;
pub(crate) mod threads;
pub mod ultrasound;
