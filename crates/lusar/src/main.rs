//! The `lusar` command-line tool: one binary, one subcommand per job. It parses arguments, reads and writes files,
//! shows progress and maps errors to exit codes; every algorithm lives in the library crates.
//!
//! Exit codes: 0 the job is done, 1 the job failed, 2 bad usage or bad input. Every error is one line on stderr that
//! says what was wrong and where (file, line).

mod cli;
mod failure;
#[macro_use]
mod io;
mod commands;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(err) => return failure::report_clap(err),
    };
    match commands::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => f.report(),
    }
}
