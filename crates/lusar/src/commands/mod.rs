//! One module per subcommand.

mod calibrate_camera;
mod calibrate_ultrasound;
mod detect;
mod experiment;
mod overlay;
mod point_input;
mod reconstruct;
mod register;
mod sequence;
mod serve;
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
        Command::Overlay(args) => overlay::run(&args),
        Command::Experiment(ExperimentCommand::Paper(args)) => experiment::run_paper(&args),
        Command::Serve(args) => serve::run(&args),
    }
}

/// Parses `AxB` (`x` or `X` between) as two whole numbers, each in `range`: the one parser of every size option
/// (`--board`, `--image-size`). A number that does not fit is refused, never wrapped; the message names the option,
/// the number that is wrong and the range.
fn parse_pair(
    s: &str,
    flag: &str,
    form: &str,
    names: [&str; 2],
    range: std::ops::RangeInclusive<u32>,
) -> anyhow::Result<(u32, u32)> {
    let (a, b) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| anyhow::anyhow!("{flag} must be {form}, got {s:?}"))?;
    let mut out = [0u32; 2];
    for ((text, name), slot) in [a, b].iter().zip(names).zip(&mut out) {
        let text = text.trim();
        *slot = text
            .parse::<u64>()
            .ok()
            .filter(|v| (u64::from(*range.start())..=u64::from(*range.end())).contains(v))
            .and_then(|v| u32::try_from(v).ok())
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "{flag} {s}: the {name} {text:?} is not a whole number from {} to {} ({form})",
                    range.start(),
                    range.end()
                )
            })?;
    }
    Ok((out[0], out[1]))
}

/// Parses inner-corner counts `COLSxROWS` (e.g. `9x6`), each from
/// [`lusar_geometry::board::MIN_CORNERS_PER_AXIS`] to [`lusar_geometry::board::MAX_CORNERS_PER_AXIS`].
pub(crate) fn parse_board(s: &str) -> anyhow::Result<(usize, usize)> {
    use lusar_geometry::board::{MAX_CORNERS_PER_AXIS, MIN_CORNERS_PER_AXIS};
    let (c, r) = parse_pair(
        s,
        "--board",
        "COLSxROWS inner corners, e.g. 9x6",
        ["column count", "row count"],
        MIN_CORNERS_PER_AXIS..=MAX_CORNERS_PER_AXIS,
    )?;
    lusar_geometry::board::BoardSpec::new(c, r)
        .map_err(|e| anyhow::Error::new(e).context(format!("--board {s}")))?;
    Ok((c as usize, r as usize))
}

/// Parses an image size `WxH` (e.g. `640x480`), each side from 1 to [`lusar_vision::decode::MAX_IMAGE_SIDE`].
pub(crate) fn parse_image_size(s: &str) -> anyhow::Result<(u32, u32)> {
    parse_pair(
        s,
        "--image-size",
        "WxH in pixels, e.g. 640x480",
        ["width", "height"],
        1..=lusar_vision::decode::MAX_IMAGE_SIDE,
    )
}

/// Refuses a sequence whose frames hold no pixels (`DimSize = 0 0 N` is PLUS's tracking-only recording): the
/// jobs that segment echoes need the images.
pub(crate) fn require_images(
    sequence: &lusar_ultrasound::Sequence,
    path: &std::path::Path,
) -> Result<(), Failure> {
    if sequence.width() == 0 || sequence.height() == 0 {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "{}: the frames are {}x{} pixels (DimSize): an image sequence is needed",
            path.display(),
            sequence.width(),
            sequence.height()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{parse_board, parse_image_size};

    #[test]
    fn board_sizes_that_do_not_fit_are_refused_never_wrapped() {
        let e = parse_board("9223372036854775835x2")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--board") && e.contains("column count") && e.contains("from 2 to 1000"),
            "{e}"
        );
        let e = parse_board("4294967305x6").unwrap_err().to_string();
        assert!(e.contains("\"4294967305\""), "{e}");
        let e = parse_board("9x1").unwrap_err().to_string();
        assert!(e.contains("row count"), "{e}");
        assert_eq!(parse_image_size("640x480").unwrap(), (640, 480));
        for bad in [
            "0x480",
            "640x0",
            "99999x2",
            "640",
            "4294967936x480",
            "-640x480",
        ] {
            let e = parse_image_size(bad).unwrap_err().to_string();
            assert!(e.contains("--image-size"), "{bad}: {e}");
        }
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
