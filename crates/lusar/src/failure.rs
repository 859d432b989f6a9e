//! How a failed run is reported: one line on stderr and an exit code.

use std::process::ExitCode;

/// Exit code of a job that ran and failed (did not converge, found nothing, ...).
pub const EXIT_JOB_FAILED: u8 = 1;
/// Exit code of bad usage or bad input (unknown flag, unreadable or malformed file, refused overwrite).
pub const EXIT_BAD_INPUT: u8 = 2;

/// A failure with its exit code.
#[derive(Debug)]
pub enum Failure {
    /// Bad usage or bad input: exit code 2.
    BadInput(anyhow::Error),
    /// The job itself failed: exit code 1.
    Job(anyhow::Error),
}

impl Failure {
    /// Prints the one-line message and returns the exit code.
    pub fn report(self) -> ExitCode {
        let (code, err) = match self {
            Failure::BadInput(e) => (EXIT_BAD_INPUT, e),
            Failure::Job(e) => (EXIT_JOB_FAILED, e),
        };
        // `{:#}` joins the context chain with ": " on one line; newlines inside messages are flattened.
        let line = format!("{err:#}").replace('\n', " ");
        eprintln!("lusar: error: {line}");
        ExitCode::from(code)
    }
}

/// Shorthand: turns any error into a bad-input failure.
pub trait BadInput<T> {
    /// Marks the error as bad input (exit code 2).
    fn bad_input(self) -> Result<T, Failure>;
}

impl<T, E: Into<anyhow::Error>> BadInput<T> for Result<T, E> {
    fn bad_input(self) -> Result<T, Failure> {
        self.map_err(|e| Failure::BadInput(e.into()))
    }
}

/// Shorthand: turns any error into a job failure.
pub trait JobFailed<T> {
    /// Marks the error as a failed job (exit code 1).
    fn job_failed(self) -> Result<T, Failure>;
}

impl<T, E: Into<anyhow::Error>> JobFailed<T> for Result<T, E> {
    fn job_failed(self) -> Result<T, Failure> {
        self.map_err(|e| Failure::Job(e.into()))
    }
}

/// Reports a clap parse result: help and version go to stdout with code 0; usage errors are one line with code 2.
pub fn report_clap(err: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match err.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = err.print();
            if err.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                ExitCode::from(EXIT_BAD_INPUT)
            } else {
                ExitCode::SUCCESS
            }
        }
        _ => {
            // clap's message runs until the first blank line (then comes the usage): fold it onto one line.
            let rendered = err.render().to_string();
            let message: Vec<&str> = rendered
                .lines()
                .map(str::trim)
                .skip_while(|l| l.is_empty())
                .take_while(|l| !l.is_empty())
                .collect();
            let joined = message.join(" ");
            let first = joined.trim_start_matches("error: ");
            eprintln!("lusar: error: {first} (see 'lusar --help')");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}
