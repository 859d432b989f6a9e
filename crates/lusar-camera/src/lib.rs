//! # lusar-camera
//!
//! The camera model of lusar (work in progress).
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]
