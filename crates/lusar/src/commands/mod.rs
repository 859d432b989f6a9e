//! One module per subcommand.

mod register;
mod triangulate;

use crate::cli::{Cli, Command};
use crate::failure::Failure;

/// Runs the parsed command.
pub fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Register(args) => register::run(&args),
        Command::Triangulate(args) => triangulate::run(&args),
    }
}
