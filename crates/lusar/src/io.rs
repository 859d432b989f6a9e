//! Reading number tables and writing outputs safely.
//!
//! Tables are text files with one record per line, fields separated by whitespace or commas; blank lines and
//! everything after `#` are ignored; a first line that does not parse as numbers is taken as a header. Errors name the
//! file and line. Outputs are written to a temporary file in the same folder and renamed into place, so a failed run
//! never leaves half a file, and an existing file is only replaced with `--force`.

use std::fs;
use std::io::Write;
use std::path::Path;

use anyhow::{Context, anyhow, bail};

/// Reads a table of `columns` numbers per record.
pub fn read_table(path: &Path, columns: usize) -> anyhow::Result<Vec<Vec<f64>>> {
    let text =
        fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut rows = Vec::new();
    let mut first = true;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let fields = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|f| !f.is_empty());
        let parsed: Result<Vec<f64>, _> = fields.map(str::parse::<f64>).collect();
        let is_header = first && parsed.is_err();
        first = false;
        let values = match parsed {
            Ok(v) => v,
            Err(_) if is_header => continue,
            Err(_) => bail!("{}:{}: not a number in {:?}", path.display(), i + 1, line),
        };
        if values.len() != columns {
            bail!(
                "{}:{}: expected {columns} numbers, found {}",
                path.display(),
                i + 1,
                values.len()
            );
        }
        if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
            bail!("{}:{}: non-finite value {bad}", path.display(), i + 1);
        }
        rows.push(values);
    }
    if rows.is_empty() {
        return Err(anyhow!("{}: no data rows", path.display()));
    }
    Ok(rows)
}

/// Refuses to run a job whose output file exists, unless `force`: checked before any work is done.
pub fn check_output(path: &Path, force: bool) -> anyhow::Result<()> {
    if path.exists() && !force {
        bail!("{} exists; pass --force to overwrite it", path.display());
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically (`lusar_io::write_atomic`: a temporary file in the same folder, then moved
/// into place); an existing file only with `force`.
pub fn write_atomic(path: &Path, bytes: &[u8], force: bool) -> anyhow::Result<()> {
    check_output(path, force)?;
    lusar_io::write_atomic(path, bytes, force).map_err(|e| match e {
        lusar_io::WriteError::Exists { path } => {
            anyhow!("{} exists; pass --force to overwrite it", path.display())
        }
        e => anyhow!(e),
    })
}

/// Writes one line to stdout. A closed pipe (`lusar ... | head`) ends the process quietly with code 0: everything
/// written to files is complete by then, and the reader asked for no more. Any other write error is exit code 1.
pub fn print_line(line: &str) {
    use std::io::ErrorKind;
    let mut out = std::io::stdout().lock();
    if let Err(e) = writeln!(out, "{line}").and_then(|()| out.flush()) {
        if e.kind() == ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("lusar: error: cannot write to stdout: {e}");
        std::process::exit(i32::from(crate::failure::EXIT_JOB_FAILED));
    }
}

/// `println!` that ends quietly on a closed pipe instead of panicking (see [`print_line`]).
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::io::print_line(&format!($($arg)*))
    };
}
