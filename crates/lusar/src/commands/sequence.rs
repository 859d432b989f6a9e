//! `lusar sequence merge`: a PLUS sequence whose per-frame poses come from `lusar track` and `lusar track phantom`
//! (`lusar_ultrasound::merge`).
//!
//! Exit codes: 0 written, 1 the phantom record says "not registered", 2 bad usage or bad input (unreadable or invalid
//! file, frame counts that differ, refused overwrite).

use lusar_tracking::{read_phantom_registration, read_tracked_sequence};
use lusar_ultrasound::sequence::SequenceFormat;
use lusar_ultrasound::{
    HomogeneousMatrix, MergeOptions, WriteOptions, merge_tracking, read_sequence, write_sequence,
};

use crate::cli::MergeArgs;
use crate::failure::{BadInput, Failure};
use crate::io::check_output;

/// Runs `lusar sequence merge`.
pub fn run_merge(args: &MergeArgs) -> Result<(), Failure> {
    check_output(&args.output, args.force).bad_input()?;
    if SequenceFormat::from_path(&args.output).is_none() {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "{}: the merged sequence must be a .mha or .nrrd file",
            args.output.display()
        )));
    }
    let track = read_tracked_sequence(&args.track).bad_input()?;
    let phantom = read_phantom_registration(&args.phantom).bad_input()?;
    let Some(camera_from_phantom) = phantom.camera_from_phantom else {
        return Err(Failure::Job(anyhow::anyhow!(
            "{}: the phantom was not registered ({})",
            args.phantom.display(),
            phantom.reason.unwrap_or_default()
        )));
    };
    let sequence = read_sequence(&args.sequence).bad_input()?;
    let poses: Vec<Option<HomogeneousMatrix>> = track
        .camera_from_probe_rows()
        .into_iter()
        .map(|m| m.map(|rows| HomogeneousMatrix { rows }))
        .collect();
    let options = MergeOptions {
        probe_transform: args.probe_transform.clone(),
        reference_transform: args.reference_transform.clone(),
    };
    let (merged, summary) = merge_tracking(
        sequence,
        &poses,
        &HomogeneousMatrix {
            rows: camera_from_phantom,
        },
        &options,
    )
    .map_err(|e| {
        anyhow::Error::new(e).context(format!(
            "{} and {}",
            args.sequence.display(),
            args.track.display()
        ))
    })
    .bad_input()?;
    write_sequence(
        &args.output,
        &merged,
        &WriteOptions {
            compress: true,
            overwrite: args.force,
        },
    )
    .bad_input()?;
    say!(
        "{} frames: {} tracked ({} OK), {} not tracked (INVALID); written to {}",
        summary.frames,
        summary.tracked,
        options.probe_transform,
        summary.invalid,
        args.output.display()
    );
    Ok(())
}
