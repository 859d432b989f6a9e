//! Byte-level fuzzing of every parser lusar runs on a user's files and on the network, on stable Rust.
//!
//! cargo-fuzz needs a nightly compiler, which the project's CI machines do not have; this crate does what its
//! campaigns do that matters here, without one: many inputs per second, each a seed file under a few stacked
//! byte-level edits ([`mutate`]), run through the same parser calls the CLI makes ([`targets`]), with panics
//! caught and kept, hangs and runaway allocations turned into findings ([`runner`]). It is not coverage-guided: the
//! inputs stay close to the seeds, so the seeds (valid files of every format, [`seeds`]) and the format
//! dictionaries decide how deep it reaches.
//!
//! - `cargo run --release -p lusar-fuzz -- run --seconds 600` runs every target for ten minutes each, in child
//!   processes under an address-space limit (an allocation beyond it aborts the child: a finding), and writes what
//!   it finds, with a summary, under `target/fuzz/`.
//! - `cargo test -p lusar-fuzz` runs every target briefly and replays `regressions/` (inputs that once failed).
//!
//! Reproducible: the input of iteration `i` depends only on the campaign seed, `i` and the seed files.

#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod mutate;
pub mod runner;
pub mod seeds;
pub mod targets;

pub use runner::{CampaignConfig, CampaignReport, PanicFinding, execute, run_campaign};
pub use targets::{TARGETS, Target, find};
