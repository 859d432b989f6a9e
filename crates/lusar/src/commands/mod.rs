//! One module per subcommand.

mod calibrate_ultrasound;
mod register;
mod triangulate;

use crate::cli::{CalibrateCommand, Cli, Command};
use crate::failure::Failure;

/// Runs the parsed command.
pub fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Register(args) => register::run(&args),
        Command::Triangulate(args) => triangulate::run(&args),
        Command::Calibrate(CalibrateCommand::Ultrasound(args)) => calibrate_ultrasound::run(&args),
    }
}
