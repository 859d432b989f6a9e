//! One module per subcommand.

mod calibrate_camera;
mod calibrate_ultrasound;
mod detect;
mod experiment;
mod reconstruct;
mod register;
mod sequence;
mod simulate;
mod track;
mod triangulate;

use crate::cli::{CalibrateCommand, Cli, Command, ExperimentCommand, SequenceCommand};
use crate::failure::Failure;

/// Runs the parsed command.
pub fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Detect(args) => detect::run(&args),
        Command::Register(args) => register::run(&args),
        Command::Triangulate(args) => triangulate::run(&args),
        Command::Track(args) => track::run(&args),
        Command::Calibrate(CalibrateCommand::Ultrasound(args)) => calibrate_ultrasound::run(&args),
        Command::Calibrate(CalibrateCommand::Camera(args)) => calibrate_camera::run_camera(&args),
        Command::Calibrate(CalibrateCommand::Stereo(args)) => calibrate_camera::run_stereo(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Sequence(SequenceCommand::Merge(args)) => sequence::run_merge(&args),
        Command::Reconstruct(args) => reconstruct::run(&args),
        Command::Experiment(ExperimentCommand::Paper(args)) => experiment::run_paper(&args),
    }
}

/// Parses inner-corner counts `COLSxROWS` (e.g. `9x6`).
pub(crate) fn parse_board(s: &str) -> anyhow::Result<(usize, usize)> {
    let (c, r) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| anyhow::anyhow!("--board must be COLSxROWS (e.g. 9x6), got {s:?}"))?;
    // Parsed as u32 (the detector's type): a count that does not fit is refused, never wrapped.
    let c: u32 = c
        .trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("--board: bad column count in {s:?}"))?;
    let r: u32 = r
        .trim()
        .parse()
        .map_err(|_| anyhow::anyhow!("--board: bad row count in {s:?}"))?;
    if c < 2 || r < 2 {
        anyhow::bail!("--board needs at least 2x2 inner corners, got {s:?}");
    }
    lusar_geometry::board::BoardSpec::new(c, r)
        .map_err(|e| anyhow::Error::new(e).context(format!("--board {s}")))?;
    Ok((c as usize, r as usize))
}

#[cfg(test)]
mod tests {
    use super::parse_board;

    #[test]
    fn board_sizes_that_do_not_fit_are_refused_never_wrapped() {
        assert_eq!(parse_board("9x6").unwrap(), (9, 6));
        assert_eq!(parse_board("7X9").unwrap(), (7, 9));
        for bad in [
            "4294967305x6",
            "9223372036854775835x2",
            "1001x2",
            "0x0",
            "1x1",
            "-3x4",
            "9",
        ] {
            assert!(parse_board(bad).is_err(), "{bad} was accepted");
        }
    }
}
