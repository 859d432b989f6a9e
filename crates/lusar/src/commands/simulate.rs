//! `lusar simulate`: the virtual lab's dataset.

use std::io::IsTerminal;
use std::path::Path;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lusar_sim::{Apparatus, DatasetOptions, Kind, Lab, Models, SimError, write_dataset};

use crate::cli::{SimKind, SimulateArgs};
use crate::failure::{BadInput, Failure, JobFailed};

fn kind(k: SimKind) -> Kind {
    match k {
        SimKind::Board => Kind::Board,
        SimKind::Calibration => Kind::Calibration,
        SimKind::Reconstruction => Kind::Reconstruction,
        SimKind::Focus => Kind::Focus,
    }
}

pub fn run(args: &SimulateArgs) -> Result<(), Failure> {
    crate::io::check_folder_to_create(&args.out).bad_input()?;
    let apparatus = if args.apparatus == "paper" {
        Apparatus::paper()
    } else if args.apparatus == "hd" {
        Apparatus::hd_laparoscope()
    } else {
        Apparatus::read_toml(Path::new(&args.apparatus)).bad_input()?
    };
    let lab = Lab::new(apparatus, Models::paper()).bad_input()?;
    let options = DatasetOptions {
        force: args.force,
        only: args.only.iter().copied().map(kind).collect(),
        max_frames: args.max_frames,
    };
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    if let Ok(style) = ProgressStyle::with_template("{prefix:>22} [{bar:30}] {pos}/{len}") {
        bar.set_style(style.progress_chars("=> "));
    }
    let mut progress = |part: &str, done: usize, total: usize| {
        bar.set_prefix(part.to_string());
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let summary = write_dataset(&lab, &args.out, args.seed, &options, &mut progress);
    bar.finish_and_clear();
    let summary = match summary {
        Ok(s) => s,
        Err(
            e @ (SimError::Exists { .. }
            | SimError::InvalidParameter { .. }
            | SimError::InvalidCamera { .. }
            | SimError::Config { .. }),
        ) => {
            return Err(e).bad_input();
        }
        // Everything the dataset writer reads is in memory: an I/O error is the output folder refusing a file
        // (missing permission, read-only or full file system), a usage problem like any unwritable output.
        Err(SimError::Io { path, source }) => {
            return Err(anyhow::anyhow!("cannot write {}: {source}", path.display())).bad_input();
        }
        Err(e) => return Err(e).job_failed(),
    };
    let parts: Vec<String> = summary
        .frames
        .iter()
        .map(|(k, n)| format!("{k}: {n}"))
        .collect();
    say!(
        "wrote {} files ({:.1} MB) to {}; frames per part: {}",
        summary.files,
        summary.bytes as f64 / 1e6,
        args.out.display(),
        parts.join(", ")
    );
    Ok(())
}
