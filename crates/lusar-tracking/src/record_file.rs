//! What the record files of this crate share (`tracked_sequence`, `phantom_record`): this crate's errors for
//! [`lusar_io::record::Record`] (which writes and reads the `format` / `version` header and the file), and the
//! checks of matrices read back.
//!
//! ## Exactness
//! Matrices are kept in the records as the row-major arrays written to the files (an `Isometry3` stores a
//! quaternion, and matrix → quaternion → matrix changes the last bits), and numbers are written by serde_json with
//! `float_roundtrip` (the shortest text that reads back to the same bits), so write → read gives an equal record and
//! write → read → write the same bytes. NaN and infinities have no JSON text (serde_json would write `null`): the
//! writers validate the record first and refuse them.

use std::path::Path;

use lusar_geometry::transform::from_row_major;
use lusar_io::WriteError;
use lusar_io::record::RecordError;
use nalgebra::Isometry3;

use crate::error::{Result, TrackingError};

/// Largest `|C - Cᵀ|` element of a covariance read back, relative to its largest element: a covariance computed as
/// `(JᵀJ)⁻¹` is symmetric to rounding (~1e-16 relative), so 1e-9 only catches an edited or transposed element.
pub(crate) const COVARIANCE_SYMMETRY_TOLERANCE: f64 = 1e-9;

/// A record error naming the source and, when given, the frame.
pub(crate) fn record_error(source: &Path, frame: Option<usize>, message: String) -> TrackingError {
    TrackingError::Record {
        path: source.to_path_buf(),
        frame,
        message,
        source: None,
    }
}

/// A failure of a record file itself ([`lusar_io::record::Record::file_error`]) as this crate's error: the text
/// is not JSON or not the record's structure, the header is of another kind or version, or the file could not be
/// read or written.
pub(crate) fn file_error(source: &Path, what: &'static str, e: RecordError) -> TrackingError {
    let path = source.to_path_buf();
    match e {
        RecordError::Json(source) => TrackingError::Json { path, what, source },
        RecordError::Header(h) => record_error(&path, None, h.to_string()),
        RecordError::Read(source) => TrackingError::Io { path, source },
        RecordError::Write(WriteError::Exists { path }) => TrackingError::Exists { path },
        RecordError::Write(WriteError::Io { path, source }) => TrackingError::Io { path, source },
        RecordError::Write(WriteError::NotAFile { path }) => TrackingError::Io {
            path,
            source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path"),
        },
    }
}

/// The rigid transform of a row-major 4x4 read from a record: every element finite, the last row exactly
/// `0 0 0 1` (lusar writes it so), the rotation block a rotation within `lusar_geometry`'s tolerance.
pub(crate) fn rigid(
    rows: &[[f64; 4]; 4],
    source: &Path,
    frame: Option<usize>,
    field: &str,
) -> Result<Isometry3<f64>> {
    if rows[3] != [0.0, 0.0, 0.0, 1.0] {
        return Err(record_error(
            source,
            frame,
            format!("{field}: last row must be [0, 0, 0, 1], got {:?}", rows[3]),
        ));
    }
    from_row_major(rows).map_err(|e| TrackingError::Record {
        path: source.to_path_buf(),
        frame,
        message: format!("{field} is not a rigid transform"),
        source: Some(e),
    })
}

/// Checks a covariance read from a record: finite, symmetric within [`COVARIANCE_SYMMETRY_TOLERANCE`], with a
/// non-negative diagonal.
pub(crate) fn check_covariance<const N: usize>(
    rows: &[[f64; N]; N],
    source: &Path,
    frame: Option<usize>,
    field: &str,
) -> Result<()> {
    let fail = |message: String| Err(record_error(source, frame, format!("{field}: {message}")));
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return fail("non-finite element".into());
    }
    let scale = rows.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    for (r, row) in rows.iter().enumerate() {
        if row[r] < 0.0 {
            return fail(format!("negative variance {} at [{r}][{r}]", row[r]));
        }
        for (c, v) in row.iter().enumerate().skip(r + 1) {
            let w = rows[c][r];
            if (v - w).abs() > COVARIANCE_SYMMETRY_TOLERANCE * scale {
                return fail(format!("not symmetric: [{r}][{c}] = {v}, [{c}][{r}] = {w}"));
            }
        }
    }
    Ok(())
}

/// Checks that an optional number is finite and not negative.
pub(crate) fn check_non_negative(
    value: Option<f64>,
    source: &Path,
    frame: Option<usize>,
    field: &str,
) -> Result<()> {
    match value {
        Some(v) if !(v.is_finite() && v >= 0.0) => Err(record_error(
            source,
            frame,
            format!("{field} must be finite and >= 0, got {v}"),
        )),
        _ => Ok(()),
    }
}

/// Checks that every number of a pixel or point is finite.
pub(crate) fn check_finite(
    values: &[f64],
    source: &Path,
    frame: Option<usize>,
    field: &str,
) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(record_error(
            source,
            frame,
            format!("{field}: non-finite value in {values:?}"),
        ))
    }
}

/// A `Matrix6` as rows.
pub(crate) fn rows6(m: &nalgebra::Matrix6<f64>) -> [[f64; 6]; 6] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}
