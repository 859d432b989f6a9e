//! What every lusar record file shares (the tracked pose sequence, the phantom registration, the ultrasound
//! calibration, the point reconstruction): a JSON object whose first keys are `format` (the record's kind) and
//! `version`, then `units` and `conventions` for people, then the record's own fields.
//!
//! - [`check_header`] reads `format` and `version` before the rest is parsed, so that a file of another kind or a
//!   later version is refused by name rather than by its first unknown field.
//! - [`to_pretty_json`] writes the text with a final newline; with serde_json's `float_roundtrip` every `f64` is
//!   written as the shortest text that reads back to the same bits, so write → read → write gives the same bytes.
//!
//! Callers wrap [`HeaderError`] in their own crate's error, naming the file.

use serde::{Deserialize, Serialize};

/// Why a record file's header was refused.
#[derive(Debug, thiserror::Error)]
pub enum HeaderError {
    /// The text is not JSON, or has no `format` / `version`.
    #[error("{0}")]
    Json(#[source] serde_json::Error),
    /// The file is a record of another kind.
    #[error("format is {found:?}, not {expected:?} (a {what} file)")]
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
}
