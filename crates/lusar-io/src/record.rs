//! What every lusar record file shares (the tracked pose sequence, the phantom registration, the ultrasound
//! calibration, the point reconstruction): a JSON object whose first keys are `format` (the record's kind) and
//! `version`, then `units` and `conventions` for people, then the record's own fields.
//!
//! - [`check_header`] reads `format` and `version` before the rest is parsed, so that a file of another kind or a
//!   later version is refused by name rather than by its first unknown field.
//! - [`to_pretty_json`] writes the text with a final newline; with serde_json's `float_roundtrip` every `f64` is
//!   written as the shortest text that reads back to the same bits, so write → read → write gives the same bytes.
//!
//! - [`Record`]: a record type names its header (`FORMAT`, `VERSION`, `UNITS`, `CONVENTIONS`), its checks and how
//!   its crate's error names a file; the provided methods then write the text (`format`, `version`, `units`,
//!   `conventions`, then the record's own fields), read it (header first, then the fields, then the checks), and
//!   write or read the file (atomically, through [`crate::write_atomic`]). The writer checks the record before
//!   anything is written: NaN and infinities have no JSON text (serde_json would write `null`).
//!
//! Callers wrap [`HeaderError`] and [`RecordError`] in their own crate's error, naming the file.

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::WriteError;

/// Why a record file's header was refused.
#[derive(Debug, thiserror::Error)]
pub enum HeaderError {
    /// The text is not JSON, or has no `format` / `version`.
    #[error("{0}")]
    Json(#[source] serde_json::Error),
    /// The file is a record of another kind.
    #[error("format is {found:?}, not {expected:?} (the {what} format)")]
    Format {
        /// The `format` found.
        found: String,
        /// The `format` expected.
        expected: &'static str,
        /// What the record is, for the message (`"tracked pose sequence"`).
        what: &'static str,
    },
    /// The file's version is not the one this reader knows.
    #[error("{what} version {found} is not supported (this reader knows version {known})")]
    Version {
        /// The version found.
        found: u32,
        /// The version this reader reads.
        known: u32,
        /// What the record is.
        what: &'static str,
    },
}

#[derive(Deserialize)]
struct Header {
    format: String,
    version: u32,
}

/// Checks the `format` and `version` keys of a record file's text (see the module documentation).
pub fn check_header(
    text: &str,
    what: &'static str,
    format: &'static str,
    version: u32,
) -> Result<(), HeaderError> {
    let h: Header = serde_json::from_str(text).map_err(HeaderError::Json)?;
    if h.format != format {
        return Err(HeaderError::Format {
            found: h.format,
            expected: format,
            what,
        });
    }
    if h.version != version {
        return Err(HeaderError::Version {
            found: h.version,
            known: version,
            what,
        });
    }
    Ok(())
}

/// The value as indented JSON text with a final newline.
pub fn to_pretty_json<T: Serialize + ?Sized>(value: &T) -> Result<String, serde_json::Error> {
    let mut s = serde_json::to_string_pretty(value)?;
    s.push('\n');
    Ok(s)
}

/// Why a record file could not be written, read or parsed ([`Record`]); the record's crate turns it into its own
/// error naming the file ([`Record::file_error`]).
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The text is not JSON, has no `format` / `version`, or does not have the record's structure (serde_json's
    /// message gives the line and column); or, when writing, a value serde_json cannot write.
    #[error(transparent)]
    Json(serde_json::Error),
    /// The file is a record of another kind or version ([`HeaderError::Format`], [`HeaderError::Version`]).
    #[error(transparent)]
    Header(HeaderError),
    /// The file could not be read.
    #[error(transparent)]
    Read(std::io::Error),
    /// The file could not be written.
    #[error(transparent)]
    Write(WriteError),
}

impl From<HeaderError> for RecordError {
    fn from(e: HeaderError) -> Self {
        match e {
            HeaderError::Json(e) => RecordError::Json(e),
            other => RecordError::Header(other),
        }
    }
}

/// A lusar record file: what is specific to one kind of record. The provided methods write and read every record
/// the same way (see the module documentation); a crate keeps its own error type through [`Record::file_error`].
pub trait Record: Sized {
    /// `format`: the record's kind.
    const FORMAT: &'static str;
    /// `version`: the one this crate writes and reads.
    const VERSION: u32;
    /// `units`, written for people (not read).
    const UNITS: &'static str;
    /// `conventions`, written for people (not read).
    const CONVENTIONS: &'static str;
    /// What the record is, for messages (`"tracked pose sequence"`); also the source named by errors of records
    /// that did not come from a file.
    const WHAT: &'static str;

    /// The error of the record's crate.
    type Error;
    /// The fields written after the header (`&'a Self` for a record that serializes as it is).
    type Body<'a>: Serialize
    where
        Self: 'a;
    /// What the text is parsed into (`Self` for a record that deserializes as it is: the header keys are ignored
    /// fields).
    type Parsed: DeserializeOwned;

    /// The fields written after the header.
    fn body(&self) -> Self::Body<'_>;

    /// The record from what was parsed, before [`Record::validate`]; `source` names the file in errors.
    fn from_parsed(parsed: Self::Parsed, source: &Path) -> Result<Self, Self::Error>;

    /// Checks the record (every writer and reader calls it); `source` names the file in errors.
    fn validate(&self, source: &Path) -> Result<(), Self::Error>;

    /// A failure of the file itself as the crate's error, naming `source`.
    fn file_error(source: &Path, error: RecordError) -> Self::Error;

    /// The record as the file's JSON text; refuses an invalid record.
    fn to_json_string(&self) -> Result<String, Self::Error> {
        let source = Path::new(Self::WHAT);
        self.validate(source)?;
        json_text(self, source)
    }

    /// Reads the record from JSON text: the header, then the fields, then the checks; `source` names it in errors.
    fn from_json_str(text: &str, source: &Path) -> Result<Self, Self::Error> {
        check_header(text, Self::WHAT, Self::FORMAT, Self::VERSION)
            .map_err(|e| Self::file_error(source, e.into()))?;
        let parsed: Self::Parsed = serde_json::from_str(text)
            .map_err(|e| Self::file_error(source, RecordError::Json(e)))?;
        let record = Self::from_parsed(parsed, source)?;
        record.validate(source)?;
        Ok(record)
    }

    /// Writes the record to `path` atomically; an existing file is replaced only if `overwrite`. An invalid record
    /// is refused (naming `path`) and nothing is written.
    fn write_file(&self, path: &Path, overwrite: bool) -> Result<(), Self::Error> {
        self.validate(path)?;
        let text = json_text(self, path)?;
        crate::write_atomic(path, text.as_bytes(), overwrite)
            .map_err(|e| Self::file_error(path, RecordError::Write(e)))
    }

    /// Reads the record file at `path` (see [`Record::from_json_str`]).
    fn read_file(path: &Path) -> Result<Self, Self::Error> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Self::file_error(path, RecordError::Read(e)))?;
        Self::from_json_str(&text, path)
    }
}

#[derive(Serialize)]
struct FileOut<B> {
    format: &'static str,
    version: u32,
    units: &'static str,
    conventions: &'static str,
    #[serde(flatten)]
    body: B,
}

/// The text of a record already checked.
fn json_text<R: Record>(record: &R, source: &Path) -> Result<String, R::Error> {
    to_pretty_json(&FileOut {
        format: R::FORMAT,
        version: R::VERSION,
        units: R::UNITS,
        conventions: R::CONVENTIONS,
        body: record.body(),
    })
    .map_err(|e| R::file_error(source, RecordError::Json(e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_of_another_kind_or_version_are_refused_by_name() {
        let ok = r#"{"format": "lusar-x", "version": 1, "rest": [1, 2]}"#;
        check_header(ok, "x record", "lusar-x", 1).unwrap();
        let e = check_header(ok, "y record", "lusar-y", 1).unwrap_err();
        assert!(
            e.to_string().contains("\"lusar-x\"") && e.to_string().contains("y record"),
            "{e}"
        );
        let e = check_header(ok, "x record", "lusar-x", 2).unwrap_err();
        assert!(
            matches!(
                e,
                HeaderError::Version {
                    found: 1,
                    known: 2,
                    ..
                }
            ),
            "{e}"
        );
        assert!(matches!(
            check_header(r#"{"format": "lusar-x""#, "x", "lusar-x", 1),
            Err(HeaderError::Json(_))
        ));
        assert!(matches!(
            check_header(r#"{"version": 1}"#, "x", "lusar-x", 1),
            Err(HeaderError::Json(_))
        ));
    }

    #[test]
    fn pretty_json_ends_with_a_newline_and_round_trips_floats() {
        let v = [0.1 + 0.2, 1e-300, -0.0];
        let text = to_pretty_json(&v).unwrap();
        assert!(text.ends_with("]\n"));
        let back: [f64; 3] = serde_json::from_str(&text).unwrap();
        assert_eq!(back.map(f64::to_bits), v.map(f64::to_bits));
    }

    /// A record with one checked field (finite, below 1000), for the provided methods.
    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Demo {
        x: f64,
    }

    #[derive(Debug)]
    enum DemoError {
        Invalid(String),
        File(String, RecordError),
    }

    impl Record for Demo {
        const FORMAT: &'static str = "lusar-demo";
        const VERSION: u32 = 3;
        const UNITS: &'static str = "mm";
        const CONVENTIONS: &'static str = "none";
        const WHAT: &'static str = "demo record";
        type Error = DemoError;
        type Body<'a> = &'a Self;
        type Parsed = Self;

        fn body(&self) -> &Self {
            self
        }
        fn from_parsed(parsed: Self, _source: &Path) -> Result<Self, DemoError> {
            Ok(parsed)
        }
        fn validate(&self, source: &Path) -> Result<(), DemoError> {
            if self.x.is_finite() && self.x < 1000.0 {
                Ok(())
            } else {
                Err(DemoError::Invalid(source.display().to_string()))
            }
        }
        fn file_error(source: &Path, error: RecordError) -> DemoError {
            DemoError::File(source.display().to_string(), error)
        }
    }

    #[test]
    fn records_write_the_header_first_and_read_back_bit_for_bit() {
        let r = Demo { x: 0.1 + 0.2 };
        let text = r.to_json_string().unwrap();
        assert_eq!(
            text,
            "{\n  \"format\": \"lusar-demo\",\n  \"version\": 3,\n  \"units\": \"mm\",\n  \"conventions\": \"none\",\n  \"x\": 0.30000000000000004\n}\n"
        );
        let back = Demo::from_json_str(&text, Path::new("d.json")).unwrap();
        assert_eq!(back.x.to_bits(), r.x.to_bits());
        let v4 = text.replacen("\"version\": 3", "\"version\": 4", 1);
        assert!(matches!(
            Demo::from_json_str(&v4, Path::new("d.json")),
            Err(DemoError::File(p, RecordError::Header(HeaderError::Version { found: 4, .. }))) if p == "d.json"
        ));
        assert!(matches!(
            Demo::from_json_str(&text[..text.len() / 2], Path::new("d.json")),
            Err(DemoError::File(_, RecordError::Json(_)))
        ));
        let no_x = text.replacen("\"x\"", "\"y\"", 1);
        assert!(matches!(
            Demo::from_json_str(&no_x, Path::new("d.json")),
            Err(DemoError::File(_, RecordError::Json(_)))
        ));
        let big = text.replacen("0.30000000000000004", "1e6", 1);
        assert!(matches!(
            Demo::from_json_str(&big, Path::new("d.json")),
            Err(DemoError::Invalid(p)) if p == "d.json"
        ));
    }

    #[test]
    fn record_files_are_checked_before_writing_and_never_overwritten_unasked() {
        let d = std::env::temp_dir().join(format!("lusar-io-record-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("d.json");
        assert!(matches!(
            Demo { x: f64::NAN }.write_file(&p, false),
            Err(DemoError::Invalid(_))
        ));
        assert!(!p.exists(), "nothing is written for an invalid record");
        let r = Demo { x: -0.0 };
        r.write_file(&p, false).unwrap();
        assert!(Demo::read_file(&p).unwrap().x.is_sign_negative());
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            r.to_json_string().unwrap()
        );
        assert!(matches!(
            r.write_file(&p, false),
            Err(DemoError::File(
                _,
                RecordError::Write(WriteError::Exists { .. })
            ))
        ));
        assert!(matches!(
            Demo::read_file(&d.join("absent.json")),
            Err(DemoError::File(p, RecordError::Read(_))) if p.ends_with("absent.json")
        ));
    }
}
