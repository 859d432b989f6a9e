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
        let message = match refused_overwrite(&err) {
            Some(path) => crate::io::exists_message(&path),
            None => one_line(&err),
        };
        eprintln!("lusar: error: {message}");
        ExitCode::from(code)
    }
}

/// The path of a refused overwrite anywhere in the error's chain (each library words its own "exists" error for
/// its callers; the CLI's answer is always `--force`).
fn refused_overwrite(err: &anyhow::Error) -> Option<std::path::PathBuf> {
    fn exists(e: &(dyn std::error::Error + 'static)) -> Option<std::path::PathBuf> {
        if let Some(lusar_io::WriteError::Exists { path }) = e.downcast_ref() {
            return Some(path.clone());
        }
        if let Some(lusar_camera::CameraError::FileExists { path }) = e.downcast_ref() {
            return Some(path.clone());
        }
        if let Some(lusar_plot::PlotError::Exists { path }) = e.downcast_ref() {
            return Some(path.clone());
        }
        if let Some(lusar_sim::SimError::Exists { path }) = e.downcast_ref() {
            return Some(path.clone());
        }
        if let Some(lusar_tracking::TrackingError::Exists { path }) = e.downcast_ref() {
            return Some(path.clone());
        }
        if let Some(lusar_ultrasound::UltrasoundError::Exists { path }) = e.downcast_ref() {
            return Some(path.clone());
        }
        if let Some(lusar_models::ModelsError::Exists { path }) = e.downcast_ref() {
            return Some(path.clone());
        }
        None
    }
    err.chain().find_map(|cause| {
        exists(cause).or_else(|| {
            cause
                .downcast_ref::<lusar_io::Cause>()
                .and_then(|c| exists(c.0.as_ref()))
        })
    })
}

/// The error's chain on one line: the context the CLI added, then the library error, then each cause the library
/// kept (`#[source]`), joined with ": ". A cause whose text its parent's message already shows (library messages
/// often end with their cause's text) is not repeated. Newlines inside messages are flattened.
pub fn one_line(err: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for cause in err.chain() {
        let text = cause.to_string().replace('\n', " ");
        if text.is_empty() || parts.last().is_some_and(|p| p.contains(&text)) {
            continue;
        }
        parts.push(text);
    }
    parts.join(": ")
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

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug)]
    struct Wrapped(std::io::Error, bool);
    impl std::fmt::Display for Wrapped {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            if self.1 {
                write!(f, "cannot read a.png: {}", self.0)
            } else {
                write!(f, "cannot read a.png")
            }
        }
    }
    impl std::error::Error for Wrapped {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    #[test]
    fn causes_are_shown_once_on_one_line() {
        let io = || std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let shown = anyhow::Error::new(Wrapped(io(), true)).context("frame 3");
        assert_eq!(one_line(&shown), "frame 3: cannot read a.png: no such file");
        let kept = anyhow::Error::new(Wrapped(io(), false)).context("frame 3");
        assert_eq!(one_line(&kept), "frame 3: cannot read a.png: no such file");
        let multi = anyhow::anyhow!("line one\nline two");
        assert_eq!(one_line(&multi), "line one line two");
    }
}
