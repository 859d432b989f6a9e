//! Renderers: camera images ([`camera`]) of planar patterns ([`pattern`]) through per-pixel rays ([`rays`]), and
//! ultrasound B-mode frames ([`ultrasound`]); [`threads`] runs rows in parallel.

pub mod camera;
pub mod pattern;
pub mod rays;
pub mod threads;
pub mod ultrasound;
