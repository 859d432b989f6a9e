//! Reading number tables and writing outputs safely.
//!
//! Tables are text files with one record per line, fields separated by whitespace or commas; blank lines and
//! everything after `#` are ignored; a first line that does not parse as numbers is taken as a header. Errors name the
//! file and line. Outputs are written to a temporary file in the same folder and renamed into place, so a failed run
//! never leaves half a file, and an existing file is only replaced with `--force`.
//!
//! Outputs are checked before any work ([`check_output`], [`Outputs`]): a file that exists (without `--force`), a
//! folder that does not exist, two outputs with one name. A job with several outputs plans them all in an
//! [`Outputs`], which removes the ones this run wrote if a later one fails, so a failed run leaves none of its files.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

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

/// The message of a refused overwrite, the same for every command.
pub fn exists_message(path: &Path) -> String {
    format!("{} exists; pass --force to overwrite it", path.display())
}

/// The folder a file path is in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Refuses to run a job whose output file exists (unless `force`), is a folder, or is to go into a folder that does
/// not exist: checked before any work is done.
pub fn check_output(path: &Path, force: bool) -> anyhow::Result<()> {
    if path.is_dir() {
        bail!("cannot write {}: it is a folder", path.display());
    }
    if path.exists() && !force {
        bail!("{}", exists_message(path));
    }
    let folder = folder_of(path);
    if !folder.is_dir() {
        bail!(
            "cannot write {}: the folder {} does not exist",
            path.display(),
            folder.display()
        );
    }
    Ok(())
}

/// Refuses a folder the job is to create (with its parents) when something in the way is not a folder: the nearest
/// existing ancestor must be a folder.
pub fn check_folder_to_create(dir: &Path) -> anyhow::Result<()> {
    let mut at = dir;
    loop {
        if at.exists() {
            if at.is_dir() {
                return Ok(());
            }
            bail!(
                "cannot create the folder {}: {} is not a folder",
                dir.display(),
                at.display()
            );
        }
        match at.parent() {
            Some(p) if !p.as_os_str().is_empty() => at = p,
            _ => return Ok(()),
        }
    }
}

/// A file's identity for comparing two output paths: its folder's canonical path and its name (`./a.json` and
/// `a.json` are one file). Falls back to the path as given when the folder cannot be resolved.
fn identity(path: &Path) -> PathBuf {
    let canonical = path.parent().map(|p| {
        if p.as_os_str().is_empty() {
            Path::new(".")
        } else {
            p
        }
    });
    match (
        canonical.and_then(|p| fs::canonicalize(p).ok()),
        path.file_name(),
    ) {
        (Some(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

/// The files one run writes: each planned (and checked) before any work, each recorded when written. If the run
/// ends without [`Outputs::keep`] (an error returned after some files were written), the files this run wrote, and
/// any planned file that did not exist before and exists now (half of a group written by a library call), are
/// removed: a failed run leaves none of its outputs. Files that existed before and were not replaced stay.
#[derive(Debug)]
pub struct Outputs {
    force: bool,
    /// Planned files: path, identity, whether it existed when planned.
    planned: Vec<(PathBuf, PathBuf, bool)>,
    written: Vec<PathBuf>,
    /// Folders this run created (outermost first).
    folders: Vec<PathBuf>,
    kept: bool,
}

impl Outputs {
    /// No outputs yet; `force` allows replacing existing files.
    pub fn new(force: bool) -> Self {
        Self {
            force,
            planned: Vec::new(),
            written: Vec::new(),
            folders: Vec::new(),
            kept: false,
        }
    }

    /// Plans a file in a folder that must exist: see [`check_output`]; also refused when another output of this
    /// run has the same name (`what` and the other's role name both in the message).
    pub fn file(&mut self, path: &Path, what: &str) -> anyhow::Result<()> {
        check_output(path, self.force)?;
        self.add(path, what)
    }

    /// Plans a file in a folder the job creates: the nearest existing ancestor of its folder must be a folder.
    pub fn file_in_new_folder(&mut self, path: &Path, what: &str) -> anyhow::Result<()> {
        if path.is_dir() {
            bail!("cannot write {}: it is a folder", path.display());
        }
        if path.exists() && !self.force {
            bail!("{}", exists_message(path));
        }
        check_folder_to_create(folder_of(path))?;
        self.add(path, what)
    }

    fn add(&mut self, path: &Path, what: &str) -> anyhow::Result<()> {
        let id = identity(path);
        if let Some((other, _, _)) = self.planned.iter().find(|(_, i, _)| *i == id) {
            bail!(
                "{what} {} is the same file as another output ({}): give them different names",
                path.display(),
                other.display()
            );
        }
        self.planned.push((path.to_path_buf(), id, path.exists()));
        Ok(())
    }

    /// Creates `dir` and its missing parents, remembering the ones it made: a failed run removes them again (when
    /// empty), so it leaves no folder either.
    pub fn create_folder(&mut self, dir: &Path) -> anyhow::Result<()> {
        let mut missing: Vec<PathBuf> = dir
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .map(Path::to_path_buf)
            .collect();
        fs::create_dir_all(dir)
            .map_err(|e| anyhow::anyhow!("cannot create the folder {}: {e}", dir.display()))?;
        missing.reverse();
        self.folders.extend(missing);
        Ok(())
    }

    /// Records a file this run wrote (planned or not).
    pub fn wrote(&mut self, path: &Path) {
        self.written.push(path.to_path_buf());
    }

    /// The run succeeded (or failed in a way that keeps its outputs): nothing is removed.
    pub fn keep(&mut self) {
        self.kept = true;
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        if self.kept {
            return;
        }
        // Best effort: the run is failing already and its error is the one to report.
        for p in &self.written {
            let _ = fs::remove_file(p);
        }
        for (p, _, existed) in &self.planned {
            if !existed && p.is_file() {
                let _ = fs::remove_file(p);
            }
        }
        for d in self.folders.iter().rev() {
            let _ = fs::remove_dir(d);
        }
    }
}

/// Writes `bytes` to `path` atomically (`lusar_io::write_atomic`: a temporary file in the same folder, then moved
/// into place); an existing file only with `force`.
pub fn write_atomic(path: &Path, bytes: &[u8], force: bool) -> anyhow::Result<()> {
    check_output(path, force)?;
    lusar_io::write_atomic(path, bytes, force).map_err(|e| match e {
        lusar_io::WriteError::Exists { path } => anyhow!("{}", exists_message(&path)),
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
