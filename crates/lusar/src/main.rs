//! The `lusar` command-line tool: one binary, one subcommand per job. It parses arguments, reads and writes files,
//! shows progress and maps errors to exit codes; every algorithm lives in the library crates.
//!
//! Exit codes: 0 the job is done, 1 the job failed, 2 bad usage or bad input. Every error is one line on stderr that
//! says what was wrong and where (file, line).
//!
//! SIGINT and SIGTERM end the run without leaving temporary files: a thread waits for either signal, removes every
//! temporary file in flight (`lusar_io::remove_temporaries`; each output is written to a temporary file and moved
//! into place, so the files already complete are whole), says so on stderr, and ends the process as the signal
//! would have (the shell sees it killed by the signal).

mod cli;
mod failure;
#[macro_use]
mod io;
mod commands;

use std::process::ExitCode;

use clap::Parser;

/// Installs the SIGINT/SIGTERM handler (see the crate documentation). If it cannot be installed the run goes on
/// with the default behaviour (a signal ends the process at once).
fn install_signal_cleanup() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let removed = lusar_io::remove_temporaries();
            let name = if signal == SIGINT {
                "SIGINT"
            } else {
                "SIGTERM"
            };
            eprintln!(
                "lusar: interrupted by {name}: {removed} unfinished output file(s) removed; the outputs already \
                 written are complete"
            );
            if signal_hook::low_level::emulate_default_handler(signal).is_err() {
                std::process::exit(128 + signal);
            }
        }
    });
}

fn main() -> ExitCode {
    install_signal_cleanup();
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(err) => return failure::report_clap(err),
    };
    match commands::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => f.report(),
    }
}
